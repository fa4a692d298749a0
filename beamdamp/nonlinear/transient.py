"""The ``transient`` analysis: nonlinear time response of the beam with its core law.

M a + f_int(u, history) = f(t), f_int = K_faces u + B_core^T (w_core tau_q), integrated by
an implicit energy-consistent trapezoidal scheme (or HHT-alpha) with Newton iterations and
the law's consistent tangent
(beamdamp.newmark, beamdamp.nonlinear.core).  Excitations (``[analysis.excitation]``, SI):

- ``initial-deflection``: u(0) = the linear (G_T) shape of mode ``mode`` scaled so that its
  amplitude (``beam.peak_deflection``: the tip deflection of a cantilever, else the mode's largest
  deflection over the span) is ``amplitude`` (m), v(0) = 0 (free decay);
- ``initial-velocity``: v(0) = that shape scaled to ``amplitude`` (m/s, the same point);
- ``harmonic-force``: F sin(2 pi f t) (N) at ``x`` (m), run to steady state;
- ``base-acceleration``: a_g sin(2 pi f t) (m/s^2) of the supports (relative coordinates);
- ``sine-sweep``: F sin(phase(t)) at ``x``, frequency linear from ``f_start`` to ``f_end`` (Hz);
- ``impulse``: a half-sine force pulse of impulse ``impulse`` (N s) and length ``pulse`` (s) at ``x``.

Energy bookkeeping (J, summary ``energy``): work_in = initial energy + trapezoidal work of the
load = kinetic + elastic + dissipated (core hysteresis) + numerical; ``balance_error`` =
|numerical| / work_in.  For a free decay ``decay`` lists {amplitude, frequency_hz, loss_factor}
from the peak envelope of the reference deflection (beamdamp.damping.envelope_decay); forced
runs report the last steady cycle (amplitude, energy-per-cycle loss factor).

Scheme (``scheme``, docs/granular-core.md has the measurements): the default
``energy-consistent`` one (beamdamp.newmark.energy_consistent) uses the exact mean of the law's
stress over each increment, so work_in = kinetic + elastic + dissipated + algorithmic closes to
round-off even when the Dahl stress saturates within one step (HHT's trapezoidal internal work
then creates energy: 2-7 % at 1 mm tip amplitude).  Its ``theta`` = 0.005 damps the mesh modes far
above the time step (omega dt >> 1): without it each step-scale strain zigzag closes a fat Dahl
minor loop and the computed dissipation keeps growing as dt shrinks.  The price is a loss-factor
bias of 2 pi theta / steps_per_period on the resolved mode (1.6e-4 at the default 200 steps per
period; measured within 2 % on an elastic core), reported as ``energy.algorithmic``.  With a Dahl
core that holds from ~6 periods after a release (theta 0.005 -> 0.02 at 200 steps per period:
eta +1.7 to +2.8 %, 1-2x the formula); in the first 3 periods eta moves by 5-9 % (theta also
damps the mesh modes the release excites, which load the core), and those windows also carry the
virgin Dahl state: read decays from 3 periods on (docs/granular-core.md, "theta").

Example::

    import beamdamp
    summary = beamdamp.run("examples/granular_cantilever_decay.toml", "out-decay")
    summary["energy"]["balance_error"], summary["decay"][0]["loss_factor"]
"""

from __future__ import annotations

import csv
import math
import sys
import time
import zipfile
from pathlib import Path

import numpy as np

from constitutive.files import write_atomic

from beamdamp.newmark import ENERGY_FIELDS, NewtonDivergence
from beamdamp.signals import StopSignal
from beamdamp.scene import Key, at_least, check_table, in_range, one_of, positive, register_analysis

EXCITATION_KEYS = {
    "initial-deflection": {
        "mode": Key("int", 1, at_least(1), "mode whose linear shape is imposed"),
        "amplitude": Key("float", check=positive, doc="tip deflection (cantilever) or the mode's largest deflection, m"),
    },
    "initial-velocity": {
        "mode": Key("int", 1, at_least(1), "mode whose linear shape gives the velocity field"),
        "amplitude": Key("float", check=positive, doc="velocity at the point of the mode's amplitude, m/s"),
    },
    "harmonic-force": {
        "x": Key("float", None, doc="position of the force, m (default: reference point)"),
        "force": Key("float", check=positive, doc="force amplitude, N"),
        "frequency": Key("float", check=positive, doc="Hz"),
    },
    "base-acceleration": {
        "acceleration": Key("float", check=positive, doc="base acceleration amplitude, m/s^2"),
        "frequency": Key("float", check=positive, doc="Hz"),
    },
    "sine-sweep": {
        "x": Key("float", None, doc="position of the force, m (default: reference point)"),
        "force": Key("float", check=positive, doc="force amplitude, N"),
        "f_start": Key("float", check=positive, doc="Hz"),
        "f_end": Key("float", check=positive, doc="Hz"),
    },
    "impulse": {
        "x": Key("float", None, doc="position of the force, m (default: reference point)"),
        "impulse": Key("float", check=positive, doc="N s"),
        "pulse": Key("float", check=positive, doc="half-sine pulse length, s"),
    },
}
FREE = ("initial-deflection", "initial-velocity", "impulse")


def _time_step_check(value):
    if value == "auto":
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 and math.isfinite(value):
        return None
    return 'must be "auto" or a time step > 0 in s'


def _excitation_check(value):
    try:
        check_excitation(value)
    except ValueError as error:
        return f"is invalid: {error}"
    return None


TRANSIENT_KEYS = {
    "duration": Key("float", check=positive, doc="simulated time, s"),
    "time_step": Key("any", "auto", _time_step_check, 's, or "auto" (steps_per_period of the excitation)'),
    "steps_per_period": Key("int", 200, at_least(8), "time steps per period for time_step = auto"),
    "scheme": Key("str", "energy-consistent", one_of("energy-consistent", "hht"),
                  "energy-consistent (exact energy balance) or hht"),
    "theta": Key("float", 0.005, in_range(0.0, 0.5), "energy-consistent: numerical damping of unresolved modes"),
    "alpha": Key("float", -0.05, in_range(-1.0 / 3.0, 0.0), "hht: alpha in [-1/3, 0]; 0 = average acceleration"),
    "rtol": Key("float", 1e-7, in_range(1e-14, 0.1),
                "Newton relative residual tolerance (below ~1e-14 round-off keeps Newton from converging)"),
    "error_tol": Key("float", None, positive,
                     "adaptive: halve a step while dt^2 |beta - 1/6| |a_n+1 - a_n| > error_tol max|u| "
                     "(off by default: fixed step, halved only if Newton fails)"),
    "response_at": Key("floats", None, doc="x of recorded deflections, m (default: where the initial "
                                           "mode's amplitude is defined, else the tip / mid-span)"),
    "vtk_frames": Key("int", 40, at_least(0), "number of VTK frames of the deformed section"),
    "progress": Key("bool", True, doc="show a progress bar"),
    "checkpoint_every": Key("int", 5000, at_least(0), "steps between checkpoints (0: none)"),
    "resume": Key("bool", False, doc="continue from OUTDIR/transient_checkpoint.npz (as `simulate --resume`)"),
    "excitation": Key("any", check=_excitation_check, doc="[analysis.excitation] table: kind = ... (see docs/granular-core.md)"),
}


# ----------------------------------------------------------------------------- pieces
def check_excitation(table) -> dict:
    """Validate ``[analysis.excitation]`` (keys named by their path)."""
    if not isinstance(table, dict):
        raise ValueError(f"analysis.excitation must be a table with kind = one of {', '.join(EXCITATION_KEYS)}")
    kind = table.get("kind")
    if not isinstance(kind, str) or kind not in EXCITATION_KEYS:
        raise ValueError(f"analysis.excitation.kind must be one of {', '.join(map(repr, EXCITATION_KEYS))} "
                         f"(got {kind!r})")
    params = check_table({k: v for k, v in table.items() if k != "kind"}, EXCITATION_KEYS[kind],
                         "analysis.excitation")
    if kind == "sine-sweep" and params["f_end"] == params["f_start"]:
        raise ValueError("analysis.excitation.f_end must differ from f_start")
    return {"kind": kind, **params}


def small_amplitude_modulus(law, n: int) -> np.ndarray:
    """Real small-amplitude shear modulus per point: G_T for the Dahl law (Pa)."""
    G = getattr(law, "G_T", None)
    if G is None:
        G = np.real(np.asarray(law.complex_modulus(np.zeros(n))))
    return np.broadcast_to(np.asarray(G, dtype=float), (n,)).copy()


def linear_shape(beam, law, mode: int):
    """(shape normalised to a unit amplitude, frequency Hz) of elastic mode ``mode`` at G_T; the
    amplitude is ``beam.peak_deflection``: the tip deflection of a cantilever, else the mode's largest
    deflection over the span."""
    from beamdamp.analyses.modal import solve_modes

    modes = solve_modes(beam, small_amplitude_modulus(law, beam.w_core.size), mode)
    phi = np.real(modes.vectors[:, mode - 1])
    w_ref = beam.peak_deflection(phi)[1].real
    if modes.kind[mode - 1] != "bending" or abs(w_ref) < 1e-12 * np.max(np.abs(phi)):
        raise ValueError(f"analysis.excitation.mode = {mode} is an axial mode ({modes.frequency_hz[mode - 1]:.4g} Hz): it has no "
                         "transverse amplitude; choose a bending mode")
    return phi / w_ref, float(modes.frequency_hz[mode - 1])


def build_excitation(beam, law, exc: dict):
    """(u0, v0, force(t) or None, excitation frequency Hz, description) of an excitation table."""
    n = beam.n
    L = beam.length
    kind = exc["kind"]
    zero = np.zeros(n)
    if kind in ("initial-deflection", "initial-velocity"):
        shape, f_mode = linear_shape(beam, law, exc["mode"])
        if kind == "initial-deflection":
            return shape * exc["amplitude"], zero, None, f_mode, f"mode {exc['mode']} shape, w_ref = {exc['amplitude']:g} m"
        return zero, shape * exc["amplitude"], None, f_mode, f"mode {exc['mode']} shape, v_ref = {exc['amplitude']:g} m/s"
    _, f1 = linear_shape(beam, law, 1)
    x = exc.get("x")
    x = beam.reference_point if x is None else x
    if not 0.0 <= x <= L:
        raise ValueError(f"analysis.excitation.x must lie in [0, {L}] m (got {x})")
    if kind == "harmonic-force":
        load = beam.point_force(x) * exc["force"]
        W = 2 * math.pi * exc["frequency"]
        return zero, zero, lambda t: load * math.sin(W * t), exc["frequency"], f"{exc['force']:g} N at x = {x:g} m"
    if kind == "base-acceleration":
        if beam.support == "free-free":
            raise ValueError("analysis.excitation.kind = 'base-acceleration' needs supports (beam is free-free)")
        load = beam.base_acceleration_load() * exc["acceleration"]
        W = 2 * math.pi * exc["frequency"]
        return zero, zero, lambda t: load * math.sin(W * t), exc["frequency"], f"base {exc['acceleration']:g} m/s^2"
    if kind == "sine-sweep":
        load = beam.point_force(x) * exc["force"]
        f0, f1s = exc["f_start"], exc["f_end"]
        T = exc["_duration"]
        rate = (f1s - f0) / T
        return (zero, zero, lambda t: load * math.sin(2 * math.pi * (f0 * t + 0.5 * rate * t * t)),
                max(f0, f1s), f"sweep {f0:g} -> {f1s:g} Hz, {exc['force']:g} N at x = {x:g} m")
    # impulse: half-sine pulse of area `impulse`
    load = beam.point_force(x)
    tp, J = exc["pulse"], exc["impulse"]
    peak = J * math.pi / (2 * tp)
    return (zero, zero, lambda t: load * (peak * math.sin(math.pi * t / tp) if t < tp else 0.0),
            max(f1, 1.0 / tp), f"impulse {J:g} N s over {tp:g} s at x = {x:g} m")


# Steps per period of the excitation (or excited mode): below MIN_STEPS_PER_PERIOD a run is refused,
# below WARN_STEPS_PER_PERIOD it carries a warning with the expected error (frequency_error).
MIN_STEPS_PER_PERIOD = 8       # frequency error -4.7 %
WARN_STEPS_PER_PERIOD = 20     # frequency error -0.8 %


def frequency_error(steps_per_period: float) -> float:
    """Relative frequency error of the trapezoidal (energy-consistent, theta -> 0) scheme on a
    resolved mode: its period elongation, f_num/f - 1 = (N/pi) arctan(pi/N) - 1 ~ -(pi/N)^2/3.

    Measured on a 10-element cantilever with an elastic core (docs/granular-core.md, "Time step and
    scheme"): -22.8 %, -4.71 %, -0.81 %, -0.131 %, -0.0082 % at N = 3, 8, 20, 50, 200, equal to this
    formula to 1e-3 of itself; theta = 0.005 adds a loss factor 2 pi theta / N on the same mode.
    Example: ``frequency_error(20)`` is -0.0081.
    """
    N = float(steps_per_period)
    return N / math.pi * math.atan(math.pi / N) - 1.0


def check_time_step(dt: float, duration: float, f_exc: float, theta: float | None) -> list[str]:
    """Refuse a time step longer than the duration or with fewer than MIN_STEPS_PER_PERIOD steps per
    period of ``f_exc`` (ValueError naming ``analysis.time_step``); the warnings (list of str) for
    fewer than WARN_STEPS_PER_PERIOD, with the expected frequency error and loss-factor bias."""
    if dt > duration:
        raise ValueError(f"analysis.time_step = {dt:g} s is longer than analysis.duration = {duration:g} s")
    N = 1.0 / (f_exc * dt)
    err = frequency_error(N)
    if N < MIN_STEPS_PER_PERIOD:
        raise ValueError(f"analysis.time_step = {dt:g} s gives {N:.3g} steps per period of {f_exc:.4g} Hz "
                         f"(frequency error {err:.1%}); at least {MIN_STEPS_PER_PERIOD} are needed "
                         f"(time_step <= {1.0 / (MIN_STEPS_PER_PERIOD * f_exc):.3g} s)")
    if N < WARN_STEPS_PER_PERIOD:
        bias = f", loss factor bias +{2 * math.pi * theta / N:.2g} (2 pi theta / N)" if theta else ""
        return [f"time_step = {dt:g} s gives {N:.3g} steps per period of {f_exc:.4g} Hz: expected frequency "
                f"error {err:.1%}{bias}; use >= {WARN_STEPS_PER_PERIOD} steps per period for < 1 %"]
    return []


def choose_time_step(params: dict, f_exc: float) -> float:
    """dt (s): the scene's value, or period / steps_per_period of the excitation frequency."""
    dt = params["time_step"]
    if dt == "auto":
        dt = 1.0 / (f_exc * params["steps_per_period"])
    return float(dt)


def steady_cycle(t, w, dissipated, elastic, kinetic, f_exc: float, n_cycles: int = 2) -> dict:
    """Amplitude and energy-per-cycle loss factor of the last ``n_cycles`` forcing periods.

    U_max is the peak of the stored (elastic) energy in the window: eta = E_diss/(2 pi U_max).
    ``amplitude_change``: relative change of the amplitude from the ``n_cycles`` periods before
    (a response that has not settled yet: its energy per cycle is not the steady one)."""
    from beamdamp.damping import steady_cycle_loss_factor

    T = 1.0 / f_exc
    res = steady_cycle_loss_factor(t, dissipated, elastic, T, n_cycles)
    window = t >= t[-1] - n_cycles * T
    before = (t >= t[-1] - 2 * n_cycles * T) & ~window
    amp = float(0.5 * np.ptp(w[window]))
    change = amp / float(0.5 * np.ptp(w[before])) - 1.0 if np.ptp(w[before]) > 0 else float("nan")
    return {"amplitude": amp, "frequency_hz": f_exc, "amplitude_change": change, **res}


def forced_response(core, load, out_op, force: float, f_hz: float, periods: int = 40,
                    steps_per_period: int = 200, ramp_periods: int = 10, theta: float = 0.005) -> dict:
    """Steady response to F sin(2 pi f t) b started with a half-cosine ramp over ``ramp_periods``
    (so that little free vibration is left): first-harmonic amplitude (m) of the first output over
    the last 6 periods, and the energy-per-cycle loss factor of the last 2 (steady_cycle)."""
    W = 2 * math.pi * f_hz
    T_ramp = ramp_periods / f_hz
    if periods < ramp_periods + 8:
        raise ValueError(f"periods = {periods} must be >= ramp_periods + 8 = {ramp_periods + 8}")

    def f(t):
        ramp = 0.5 * (1.0 - math.cos(math.pi * t / T_ramp)) if t < T_ramp else 1.0
        return load * (force * ramp * math.sin(W * t))

    n = core.beam.n
    res = simulate(core, np.zeros(n), np.zeros(n), f, 1.0 / (steps_per_period * f_hz),
                   periods * steps_per_period, theta=theta, probes=out_op)
    t, w = res["t"], res["w"][:, 0]
    last = (t >= t[-1] - 6.0 / f_hz)
    a = 2.0 * np.mean(w[last][:-1] * np.exp(-1j * W * t[last][:-1]))
    st = steady_cycle(t, w, res["dissipated"], res["elastic"], res["kinetic"], f_hz)
    return {"amplitude": float(abs(a)), "phase_deg": float(np.degrees(np.angle(a))),
            "loss_factor": st["loss_factor"], "balance_error": res["newmark"].energy().balance_error}


# ----------------------------------------------------------------------------- run
_NM_FIELDS = ("t", "u", "v", "a", "f_ext", "f_int", "dissipated0", "n_newton_total", "n_substeps")
# the longest run of steps in one compiled call: the progress bar and the CSV advance per chunk
CHUNK_STEPS = 500
# the accounts recorded at every step (simulate's "E" columns and the CSV's energy columns)
_RECORDED = ("work_in", "kinetic", "elastic", "dissipated", "algorithmic")


def save_checkpoint(path, nm, j: int, dt: float, n_steps: int, arrays: dict) -> None:
    """Everything needed to continue a run after step j (npz, written atomically)."""
    data = {f"nm_{k}": np.asarray(getattr(nm, k)) for k in _NM_FIELDS}
    data.update({f"acc_{k}": np.asarray(getattr(nm.acc, k)) for k in ENERGY_FIELDS})
    data.update({f"state_{k}": np.asarray(v) for k, v in nm.state._asdict().items()})
    data.update({f"rec_{k}": v[: j + 1] if k != "newton" else v[:j] for k, v in arrays.items()})
    data.update(step=np.asarray(j), dt=np.asarray(dt), n_steps=np.asarray(n_steps))
    write_atomic(path, lambda handle: np.savez(handle, **data))


def load_checkpoint(path, nm, dt: float, n_steps: int, arrays: dict) -> tuple[int, float]:
    """Restore nm and the recorded arrays from a checkpoint; returns (the step it ended at, its
    time step).  The time step must agree to 1e-9 (an "auto" step comes from an eigensolver whose
    last digits may differ with another scipy or LAPACK; the checkpoint's own value is then used,
    bit for bit).  A damaged file is a ValueError naming it."""
    try:
        with np.load(path) as archive:
            data = {k: archive[k] for k in archive.files}
        float(data["dt"]), int(data["n_steps"]), int(data["step"])
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError) as error:
        # a run killed while the file was copied, or another file: say which, not a zip traceback
        raise ValueError(f"{path}: damaged or not a transient checkpoint ({type(error).__name__}: {error}); "
                         "it cannot be resumed: run again with --force") from None
    if abs(float(data["dt"]) - dt) > 1e-9 * dt or int(data["n_steps"]) != n_steps:
        raise ValueError(f"{path}: cannot resume: the checkpoint has time_step = {float(data['dt']):g} s "
                         f"and {int(data['n_steps'])} steps, the scene {dt:g} s and {n_steps}")
    for k in _NM_FIELDS:
        v = data[f"nm_{k}"]
        setattr(nm, k, v.copy() if v.ndim else v.item())
    for k in ENERGY_FIELDS:
        setattr(nm.acc, k, float(data[f"acc_{k}"]))
    # M v of the restored velocity: the energy-consistent scheme books theta dv.M dv from it
    # (the same product as an uninterrupted run's, so the accounts repeat bit for bit)
    nm._Mv = nm.s.M @ nm.v
    fields = {k[len("state_"):]: data[k].copy() for k in data if k.startswith("state_")}
    nm.state = type(nm.state)(**fields)
    j = int(data["step"])
    for k, v in arrays.items():
        rec = data[f"rec_{k}"]
        v[: rec.shape[0]] = rec
    return j, float(data["dt"])


def simulate(core, u0, v0, force, dt: float, n_steps: int, alpha: float = -0.05, theta: float | None = None,
             rtol: float = 1e-7, probes=None, point: int | None = None, frames: int = 0, on_frame=None,
             csv_path=None, progress: bool = False, checkpoint=None, checkpoint_every: int = 0,
             resume: bool = False, error_tol: float | None = None) -> dict:
    """Run the time integration and collect histories (the numerical core of ``run_transient``).

    ``probes``: sparse (k, n) operator of recorded deflections; ``point``: index of the core
    quadrature point whose (gamma, tau, dissipation) history is kept; ``on_frame(step, t, u, state)``
    called at ``frames`` evenly spaced steps; ``csv_path``: rows are written as the run goes
    (flushed every 1000); ``checkpoint``: npz path written every ``checkpoint_every`` steps and at
    the end; ``resume``: continue from that checkpoint (same dt and n_steps) instead of t = 0;
    ``error_tol``: adaptive sub-stepping on the Zienkiewicz-Xie local error estimate (newmark).
    Returns dict of arrays t, w (n_rec, k), energies, gamma_point, tau_point, newton, the final
    Newmark, wall time and the step the run started from.
    The energy-consistent scheme with fixed steps on a Dahl-family or linear core runs in compiled
    chunks of steps (``Newmark.advance``, chunks end at frames and checkpoints); other cases, and
    a step that needs halving, step by step.
    """
    from beamdamp.newmark import Newmark, energy_consistent, hht

    scheme = hht(alpha) if theta is None else energy_consistent(theta)
    nm = Newmark(core.structure(), u0, v0, state0=core.initial_state(), force=force,
                 scheme=scheme, rtol=rtol, error_tol=error_tol)
    k = 0 if probes is None else probes.shape[0]
    arrays = {"T": np.empty(n_steps + 1), "W": np.empty((n_steps + 1, k)), "E": np.empty((n_steps + 1, len(_RECORDED))),
              "gp": np.zeros(n_steps + 1), "tp": np.zeros(n_steps + 1),
              "newton": np.zeros(n_steps, dtype=np.int32)}
    T, Wt, E, gp, tp, newton = (arrays[x] for x in ("T", "W", "E", "gp", "tp", "newton"))
    frames = min(frames, n_steps + 1)   # more frames than steps is one per step (not a 1e9-entry grid)
    frame_steps = set(np.linspace(0, n_steps, frames).round().astype(int).tolist()) if frames > 0 else set()
    j0 = 0
    if resume:
        if checkpoint is None or not Path(checkpoint).is_file():
            raise FileNotFoundError(2, "no checkpoint to resume from", str(checkpoint))
        j0, dt = load_checkpoint(checkpoint, nm, dt, n_steps, arrays)
    tau_fn = _point_stress(core, point)

    def row(j):
        return ([f"{T[j]:.9g}"] + [f"{x:.9g}" for x in Wt[j]] + [f"{x:.9g}" for x in E[j]]
                + ([f"{gp[j]:.9g}", f"{tp[j]:.9g}"] if point is not None else ["", ""]))

    handle = writer = None
    if csv_path is not None:
        handle = open(csv_path, "w", newline="")
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(["t_s"] + [f"w_{j}_m" for j in range(k)] +
                        [f"{x}_J" for x in _RECORDED] + ["gamma_point", "tau_point_Pa"])
        for j in range(j0):             # the rows of the run resumed from
            writer.writerow(row(j))

    def fill(j):                        # row j of the histories from the current state
        T[j] = nm.t
        if k:
            Wt[j] = probes @ nm.u
        a = nm.acc
        E[j] = [getattr(a, x) for x in _RECORDED]
        if point is not None:
            gp[j] = nm.state.gamma[point]
            tp[j] = tau_fn(nm.state)

    def emit(j):                        # row j (filled) to the CSV; a frame if j is the current step
        if writer is not None:
            writer.writerow(row(j))
            if j % 1000 == 0:
                handle.flush()
        if j in frame_steps and on_frame is not None:
            on_frame(j, nm.t, nm.u, nm.state)

    # the compiled path runs chunks of steps that end at every frame and checkpoint
    marks = set(frame_steps) | {n_steps}
    if checkpoint is not None and checkpoint_every:
        marks |= set(range(checkpoint_every, n_steps, checkpoint_every))
    marks = np.array(sorted(marks))
    energy_columns = [ENERGY_FIELDS.index(x) for x in _RECORDED]

    def compiled_chunk(j):
        """Steps j+1 .. (the next mark, at most CHUNK_STEPS on) in one compiled call; steps done."""
        stop = min(int(marks[np.searchsorted(marks, j, side="right")]), j + CHUNK_STEPS)
        rec = nm.advance(dt, stop - j, point=-1 if point is None else point)
        d = rec["newton"].size
        rows = slice(j + 1, j + 1 + d)
        T[rows] = rec["t"]
        if k:
            Wt[rows] = (probes @ rec["u"].T).T
        E[rows] = rec["energy"][:, energy_columns]
        if point is not None:
            gp[rows], tp[rows] = rec["gamma"], rec["tau"]
        newton[j:j + d] = rec["newton"]
        for jj in range(j + 1, j + 1 + d):
            emit(jj)
        return d, stop

    from beamdamp.output.progress import Progress

    if progress and nm.compiled and not kernels_cached():
        print("transient: compiling kernels (first run, ~30 s)", file=sys.stderr, flush=True)
    bar = Progress(n_steps, "transient", "step", initial=j0, enabled=progress)
    stop_signal = StopSignal()
    t0 = time.perf_counter()
    j = j0
    try:
        stop_signal.install()
        fill(j0)
        emit(j0)
        first = None                    # (seconds, steps) of the first call: compiles on a first run
        while j < n_steps:
            if stop_signal.received:
                raise _interrupted(stop_signal.received, j, n_steps, nm.t, checkpoint,
                                   lambda: _checkpoint_now(checkpoint, handle, nm, j, dt, n_steps, arrays))
            j_before = j
            stop = j + 1
            if nm.compiled:
                d, stop = compiled_chunk(j)
                j += d
            if j < stop:                # no compiled path, or a step that needs halving
                newton[j] = nm.step(dt)
                fill(j + 1)
                emit(j + 1)
                j += 1
            if checkpoint is not None and checkpoint_every and j % checkpoint_every == 0:
                handle is not None and handle.flush()
                save_checkpoint(checkpoint, nm, j, dt, n_steps, arrays)
            if first is None:
                first = (time.perf_counter() - t0, j - j0)
            bar.update(j - j_before)
        if checkpoint is not None:
            save_checkpoint(checkpoint, nm, n_steps, dt, n_steps, arrays)
    finally:
        stop_signal.restore()
        bar.close()
        if handle is not None:
            handle.close()
    wall = time.perf_counter() - t0
    return {"t": T, "w": Wt, **{x: E[:, i] for i, x in enumerate(_RECORDED)},
            "gamma_point": gp, "tau_point": tp, "newton": newton,
            "newmark": nm, "wall_s": wall, "resumed_from_step": j0,
            "first_call_s": first[0] if first else 0.0, "first_call_steps": first[1] if first else 0}


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM between two chunks of steps: ``step`` (the last step
    done), ``checkpoint`` (the file written there, or None); the message says how to resume."""

    def __init__(self, message: str, step: int, checkpoint):
        super().__init__(message)
        self.step, self.checkpoint = step, checkpoint


def _checkpoint_now(checkpoint, handle, nm, j, dt, n_steps, arrays) -> None:
    if handle is not None:
        handle.flush()
    if checkpoint is not None:
        save_checkpoint(checkpoint, nm, j, dt, n_steps, arrays)


def _interrupted(name: str, j: int, n_steps: int, t: float, checkpoint, write) -> Interrupted:
    """Write the checkpoint at step j and the exception that reports it."""
    write()
    where = (f"checkpoint {checkpoint} written" if checkpoint is not None
             else "no checkpoint (checkpoint_every = 0): the run starts again from t = 0")
    return Interrupted(f"interrupted ({name}) at step {j} of {n_steps} (t = {t:.6g} s); {where}", j,
                       checkpoint)


def kernels_cached(where=None) -> bool:
    """Whether Numba's on-disk cache (the folder ``where``; default where Numba writes it:
    NUMBA_CACHE_DIR, else the kernels' __pycache__) holds the compiled transient run; if not, the
    first call compiles for ~30 s."""
    import os

    if where is None:
        root = os.environ.get("NUMBA_CACHE_DIR")
        where = Path(root) if root else Path(__file__).parent / "__pycache__"
    where = Path(where)
    try:
        return any(where.rglob("kernels.energy_consistent_run-*.nbi"))
    except OSError:
        return False


def _ms_per_step(res) -> float:
    """Wall ms per step of a ``simulate`` result, without its first call (see timing_note)."""
    steps = res["newton"].size - res["resumed_from_step"]
    rest = steps - res["first_call_steps"]
    if rest > 0:
        return 1e3 * (res["wall_s"] - res["first_call_s"]) / rest
    return 1e3 * res["wall_s"] / max(steps, 1)


def _point_stress(core, point):
    """tau(state) at one quadrature point: tau = tau_D + G_E gamma + G_NL gamma^3 for a Dahl law."""
    if point is None:
        return lambda state: 0.0
    law = core.law

    def tau(state):
        if not hasattr(law, "G_E"):     # any other law: its stress at the committed strain
            return float(np.ravel(law.update(state, state.gamma, check=False)[0])[point])
        g = state.gamma[point]
        return float(state.tau_D[point] + (law.G_E + getattr(law, "G_NL", 0.0) * g * g) * g)

    return tau


def write_frame(outdir: Path, beam, step: int, u, tau_q, diss_q) -> Path:
    """One VTK frame of the deformed section: displacement, core shear strain, the law's shear
    stress and the accumulated dissipation density (J/m^3) per core cell (the beam's section
    writer ``beamdamp.output.vtk.write_vtu`` with the quadrature-point values as ``core_data``)."""
    from beamdamp.output.vtk import write_vtu

    folder = Path(outdir) / "transient"
    folder.mkdir(parents=True, exist_ok=True)
    return write_vtu(folder / f"frame_{step:08d}.vtu", beam, u,
                     core_data={"core_shear_stress": tau_q, "core_dissipation_density": diss_q})


def write_frame_series(outdir: Path, dt: float) -> list[Path]:
    """transient.pvd over every frame file present (time = step x dt)."""
    from beamdamp.output.vtk import write_pvd

    files = sorted((Path(outdir) / "transient").glob("frame_*.vtu"))
    entries = [(int(f.stem.split("_")[1]) * dt, f"transient/{f.name}") for f in files]
    return files + [write_pvd(Path(outdir) / "transient.pvd", entries)]


def run_transient(scene, beam, outdir: Path) -> dict:
    """The ``transient`` analysis (module docstring): CSV, VTK frames, PNGs, summary dict."""
    from beamdamp.damping import envelope_decay
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.materials import describe_law

    p = dict(scene.analysis)
    exc = check_excitation(p["excitation"])
    exc["_duration"] = p["duration"]
    law = scene.core.law
    if not hasattr(law, "update"):
        raise ValueError(f"materials.{scene.layers['core'].material}: the core law has no time-domain "
                         "update; a transient needs a dahl, file, granular or elastic core")
    core = CoreBeam(beam, law)
    u0, v0, force, f_exc, what = build_excitation(beam, law, exc)
    dt = choose_time_step(p, f_exc)
    step_warnings = check_time_step(dt, p["duration"], f_exc,
                                    p["theta"] if p["scheme"] == "energy-consistent" else None)
    n_steps = int(math.ceil(p["duration"] / dt - 1e-9))
    if n_steps < 1:
        raise ValueError(f"analysis.duration = {p['duration']} s is shorter than one time step ({dt:g} s)")
    if n_steps > 5_000_000:
        raise ValueError(f"analysis.duration / time_step = {n_steps} steps: at most 5e6 per run")
    # default: where the excited mode's amplitude is defined (a node of mode 2 at mid-span otherwise)
    x_default = beam.peak_deflection(u0 if np.any(u0) else v0)[0] if exc["kind"] in (
        "initial-deflection", "initial-velocity") else beam.reference_point
    x_out = p["response_at"] if p["response_at"] is not None else [x_default]
    for x in x_out:
        if not 0.0 <= x <= beam.length:
            raise ValueError(f"analysis.response_at must lie in [0, {beam.length}] m (got {x})")
    probes = beam.deflection_operator(x_out)
    # the core point with the largest strain in the excited shape (the loop worth looking at)
    shape = u0 if np.any(u0) else (v0 if np.any(v0) else linear_shape(beam, law, 1)[0])
    point = int(np.argmax(np.abs(core.gamma(shape))))
    outdir = Path(outdir)
    vtk = scene.output["vtk"] and p["vtk_frames"] > 0

    def on_frame(step, t, u, state):
        tau = law.update(state, state.gamma)[0]
        write_frame(outdir, beam, step, u, np.asarray(tau), np.asarray(state.dissipated))

    theta = p["theta"] if p["scheme"] == "energy-consistent" else None
    checkpoint = outdir / "transient_checkpoint.npz"
    try:
        res = simulate(core, u0, v0, force, dt, n_steps, alpha=p["alpha"], theta=theta, rtol=p["rtol"],
                       probes=probes, point=point, frames=p["vtk_frames"] if vtk else 0, on_frame=on_frame,
                       csv_path=outdir / "transient.csv", progress=p["progress"],
                       checkpoint=checkpoint if p["checkpoint_every"] else None,
                       checkpoint_every=p["checkpoint_every"], resume=p["resume"], error_tol=p["error_tol"])
    except NewtonDivergence as error:     # the scene's step or tolerance, not a bug: one line naming them
        raise ValueError(f"analysis: {error} (analysis.time_step = {p['time_step']}, steps_per_period = "
                         f"{p['steps_per_period']}, rtol = {p['rtol']:g})") from None
    except Interrupted as stop:
        if stop.checkpoint is None:
            raise
        how = (f"`beamdamp simulate {scene.source} -o {outdir} --resume`" if scene.source is not None
               else f"beamdamp.run(scene, {str(outdir)!r}, resume=True)")
        raise Interrupted(f"{stop}; resume with {how}", stop.step, stop.checkpoint) from None
    nm = res["newmark"]
    energy = nm.energy().as_dict()
    t, w_ref = res["t"], res["w"][:, 0]
    summary = {
        "excitation": {k: v for k, v in exc.items() if not k.startswith("_")},
        "excitation_description": what,
        "time_step_s": dt,
        "steps": n_steps,
        "scheme": nm.scheme.name,
        "newton_iterations_mean": float(res["newton"].mean()),
        "newton_iterations_max": int(res["newton"].max()),
        "substeps": nm.n_substeps,
        "max_local_error": nm.max_local_error,
        "wall_s": res["wall_s"],
        "ms_per_step": _ms_per_step(res),
        "first_call_s": res["first_call_s"],
        "timing_note": "ms_per_step: wall time per step after the first call (a chunk of up to "
                       f"{CHUNK_STEPS} compiled steps, or one step), which also compiles the kernels on a "
                       "first run (first_call_s); wall_s: the whole run",
        "energy": energy,
        "energy_note": "work_in = initial energy + work of the load; elastic = faces + core free energy; "
                       "dissipated = core hysteresis; algorithmic = the scheme's own damping of "
                       "unresolved modes (theta dv.M dv); balance_error = |work_in - (kinetic + elastic + "
                       "dissipated + algorithmic)| / work_in",
        "core_point": {"x": float(beam.x_core[point]), "index": point},
        "response_at": x_out,
        "law": describe_law(law),
    }
    if exc["kind"] == "initial-deflection":
        step_warnings += beam.deflection_warnings([exc["amplitude"]])
    elif exc["kind"] == "initial-velocity":        # deflection amplitude ~ v / omega
        step_warnings += beam.deflection_warnings([exc["amplitude"] / (2 * math.pi * f_exc)])
    if step_warnings:
        summary["warnings"] = list(step_warnings)
    from beamdamp.nonlinear.fidelity import choose
    from beamdamp.runner import fidelity as model_description

    gamma_peak = float(np.max(np.abs(res["gamma_point"]))) if point is not None else 0.0
    summary["fidelity"] = choose(law, [gamma_peak] if gamma_peak > 0 else [np.inf], "transient",
                                 scene.model.get("fidelity", "auto")) | {"model": model_description(scene, beam)}
    if energy["balance_error"] > 5e-3:
        summary.setdefault("warnings", []).append(f"energy balance error {energy['balance_error']:.2%} > 0.5 %: "
                                                  "reduce time_step (or raise steps_per_period)")
    decay = []
    if exc["kind"] in FREE:
        start = t >= (exc["pulse"] if exc["kind"] == "impulse" else 0.0)
        try:
            decay = envelope_decay(t[start], w_ref[start])
        except ValueError as error:
            summary.setdefault("warnings", []).append(f"decay envelope not available: {error}")
        summary["decay"] = [{k: d[k] for k in ("amplitude", "frequency_hz", "loss_factor", "time")} for d in decay]
        summary["decay_method"] = ("peaks of the reference deflection (maxima and minima fitted apart), "
                                   "3-period windows one period apart (windows within 3 periods of the release carry the "
                                   "release transient: virgin Dahl state, theta-dependent); "
                                   "loss_factor = 2 sigma omega_d / (omega_d^2 - sigma^2) (Im/Re of lambda)")
    elif exc["kind"] in ("harmonic-force", "base-acceleration"):
        periods = p["duration"] * f_exc
        if periods >= 4:
            summary["steady"] = steady_cycle(t, w_ref, res["dissipated"], res["elastic"], res["kinetic"], f_exc)
            change = summary["steady"]["amplitude_change"]
            if not abs(change) <= 0.01:
                summary.setdefault("warnings", []).append(
                    f"not steady yet: the amplitude changed by {change:+.1%} over the last 2 forcing periods; the "
                    "steady amplitude and loss factor need a longer duration (free vibration decays like "
                    "exp(-pi eta f t))")
        else:
            summary.setdefault("warnings", []).append("duration < 4 forcing periods: no steady cycle reported")
    else:  # sweep: envelope of the response versus instantaneous frequency
        f0, f1 = exc["f_start"], exc["f_end"]
        f_inst = f0 + (f1 - f0) * t / p["duration"]
        n_bins = 50
        edges = np.linspace(t[0], t[-1], n_bins + 1)
        rows = []
        for a, b in zip(edges[:-1], edges[1:]):
            sel = (t >= a) & (t < b)
            if sel.any():
                rows.append({"frequency_hz": float(f_inst[sel].mean()), "amplitude": float(np.abs(w_ref[sel]).max())})
        summary["sweep_response"] = rows
    files = [outdir / "transient.csv"]
    if p["checkpoint_every"]:
        files.append(checkpoint)
        summary["resumed_from_step"] = res["resumed_from_step"]
    if vtk:
        files += write_frame_series(outdir, dt)
    if scene.output["plots"]:
        from beamdamp.nonlinear import plots

        files.append(plots.plot_time_history(outdir / "response.png", t, w_ref, decay, exc["kind"]))
        if decay:
            files.append(plots.plot_amplitude_curves(outdir / "decay_curves.png",
                                                     {"transient (peak envelope)": decay}))
        files.append(plots.plot_loop(outdir / "core_loop.png", res["gamma_point"], res["tau_point"],
                                     float(beam.x_core[point])))
    summary["files"] = [str(Path(f).relative_to(outdir)) for f in files]
    return summary


register_analysis("transient", TRANSIENT_KEYS, run_transient,
                  "nonlinear time response (HHT/Newmark + Newton): free decay, forced, sweep, impulse")
