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

import bisect
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beamdamp.newmark import ENERGY_FIELDS, NewtonDivergence
from beamdamp.nonlinear.recorders import RECORDED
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

    modes = solve_modes(beam, small_amplitude_modulus(law, beam.x_core.size), mode)
    phi = np.real(modes.vectors[:, mode - 1])
    w_ref = beam.peak_deflection(phi)[1].real
    if modes.kind[mode - 1] != "bending" or abs(w_ref) < 1e-12 * np.max(np.abs(phi)):
        raise ValueError(f"analysis.excitation.mode = {mode} is an axial mode ({modes.frequency_hz[mode - 1]:.4g} Hz): it has no "
                         "transverse amplitude; choose a bending mode")
    return phi / w_ref, float(modes.frequency_hz[mode - 1])


def build_excitation(beam, law, exc: dict, duration: float):
    """(u0, v0, force(t) or None, excitation frequency Hz, description) of an excitation table
    (``check_excitation``); ``duration`` (s): the time over which a sweep spans its frequencies."""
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
        rate = (f1s - f0) / duration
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


def substep_warnings(halvings: int, steps: int, error_tol: float | None) -> list[str]:
    """The warning (list of 0 or 1 str) for a run that halved at least every other step.

    A halving replaces one trial step by two (beamdamp.newmark.Newmark.step), so the run solved
    ``steps + 2 halvings`` steps: cost ratio = 1 + 2 halvings / steps against fixed steps. The
    line says so when that ratio is >= 2 and names the cause: ``error_tol`` (each step may halve up
    to 8 times, 256 Python-driven substeps) or, without it, Newton failures (the time step).

    Example: ``substep_warnings(2550, 10, 1e-6)`` is one line saying ~511x.
    """
    if steps < 1 or 2 * halvings < steps:
        return []
    ratio = 1.0 + 2.0 * halvings / steps
    cause = (f"analysis.error_tol = {error_tol:g} halves a step up to 8 times: raise error_tol or lower time_step"
             if error_tol is not None else "Newton failed at the full step: lower time_step")
    return [f"{halvings} step halvings in {steps} steps: ~{ratio:.0f}x the steps of a fixed-step run ({cause})"]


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

    n = load.size                   # the free dofs (beam1d's CoreBeam or plane2d's Plane2DCore)
    res = simulate(core, np.zeros(n), np.zeros(n), f, 1.0 / (steps_per_period * f_hz),
                   periods * steps_per_period, theta=theta, probes=out_op)
    t, w = res["t"], res["w"][:, 0]
    last = (t >= t[-1] - 6.0 / f_hz)
    a = 2.0 * np.mean(w[last][:-1] * np.exp(-1j * W * t[last][:-1]))
    st = steady_cycle(t, w, res["dissipated"], res["elastic"], res["kinetic"], f_hz)
    return {"amplitude": float(abs(a)), "phase_deg": float(np.degrees(np.angle(a))),
            "loss_factor": st["loss_factor"], "balance_error": res["newmark"].energy().balance_error}


# ----------------------------------------------------------------------------- run
# the longest run of steps in one compiled call: the recorders and the progress advance per chunk
CHUNK_STEPS = 500


@dataclass
class History:
    """What ``simulate`` records, row j at step j (time t_j): ``t`` (s), ``w`` (n+1, k) the probes'
    deflections (m), ``energy`` (n+1, 5) the accounts of RECORDED (J), ``gamma_point`` and
    ``tau_point`` (Pa) at the core point followed (0 without one), ``newton`` (n,) iterations of
    each step."""

    t: np.ndarray
    w: np.ndarray
    energy: np.ndarray
    gamma_point: np.ndarray
    tau_point: np.ndarray
    newton: np.ndarray

    @classmethod
    def empty(cls, n_steps: int, k: int) -> "History":
        return cls(np.empty(n_steps + 1), np.empty((n_steps + 1, k)), np.empty((n_steps + 1, len(RECORDED))),
                   np.zeros(n_steps + 1), np.zeros(n_steps + 1), np.zeros(n_steps, dtype=np.int32))

    def arrays(self) -> dict:
        """The arrays by their checkpoint names."""
        return {"T": self.t, "W": self.w, "E": self.energy, "gp": self.gamma_point, "tp": self.tau_point,
                "newton": self.newton}


@dataclass
class Run:
    """The loop's state as recorders see it (beamdamp.nonlinear.recorders): ``step`` steps done,
    ``start_step`` the step the run started from (a checkpoint's on a resume)."""

    nm: object
    dt: float
    n_steps: int
    history: History
    point: int | None
    step: int = 0
    start_step: int = 0


class Interrupted(KeyboardInterrupt):
    """A run stopped by SIGINT or SIGTERM between two chunks of steps: ``step`` (the last step
    done), ``checkpoint`` (the file written there, or None); the message says how to resume."""

    def __init__(self, message: str, step: int, checkpoint):
        super().__init__(message)
        self.step, self.checkpoint = step, checkpoint


def simulate(core, u0, v0, force, dt: float, n_steps: int, alpha: float = -0.05, theta: float | None = None,
             rtol: float = 1e-7, error_tol: float | None = None, probes=None, point: int | None = None,
             recorders=(), resume=None) -> dict:
    """Integrate M a + f_int(u, history) = f(t) over ``n_steps`` steps of ``dt`` (s) from (u0, v0)
    and return the histories: the energy-consistent scheme with numerical damping ``theta``, or
    HHT-alpha (``alpha``) when ``theta`` is None; Newton to ``rtol``; ``error_tol``: adaptive
    sub-stepping on the Zienkiewicz-Xie local error estimate (beamdamp.newmark).

    ``probes``: sparse (k, n) operator of the recorded deflections; ``point``: the core quadrature
    point whose (gamma, tau) history is kept; ``recorders``: observers told of every new row
    (beamdamp.nonlinear.recorders: CSV, VTK frames, checkpoint, progress); ``resume``: a checkpoint
    (``recorders.Checkpoint``'s file, same dt and n_steps) to continue from instead of t = 0.
    SIGINT/SIGTERM stop the run between two chunks: the recorders are told (a checkpoint is
    written) and ``Interrupted`` is raised.
    The stepper runs compiled chunks of steps (``Newmark.advance``, ending at the recorders'
    stops) where it can, and single ``Newmark.step`` calls elsewhere (a step that needs halving).

    Returns {t, w (n+1, k), work_in, kinetic, elastic, dissipated, algorithmic, gamma_point,
    tau_point, newton, newmark (the final Newmark), wall_s, resumed_from_step, first_call_s,
    first_call_steps}.

    Example::

        res = simulate(core, shape * 1e-3, 0 * shape, None, 1 / (200 * f), 4000, theta=0.005, probes=P)
        envelope_decay(res["t"], res["w"][:, 0])
    """
    from beamdamp.newmark import Newmark, energy_consistent, hht

    scheme = hht(alpha) if theta is None else energy_consistent(theta)
    nm = Newmark(core.structure(), u0, v0, state0=core.initial_state(), force=force,
                 scheme=scheme, rtol=rtol, error_tol=error_tol)
    k = 0 if probes is None else probes.shape[0]
    h = History.empty(n_steps, k)
    run = Run(nm, dt, n_steps, h, point)
    if resume is not None:
        from beamdamp.nonlinear.recorders import load_checkpoint

        run.step, run.dt = load_checkpoint(resume, nm, dt, n_steps, h)
        run.start_step = run.step
    dt, j0 = run.dt, run.step
    energy_columns = [ENERGY_FIELDS.index(x) for x in RECORDED]

    def fill(j):                        # row j of the histories from the current state
        h.t[j] = nm.t
        if k:
            h.w[j] = probes @ nm.u
        h.energy[j] = [getattr(nm.acc, x) for x in RECORDED]
        if point is not None:
            h.gamma_point[j], h.tau_point[j] = core.point_values(nm.state, point)

    marks = sorted(set().union(*(r.stops(n_steps) for r in recorders)) | {n_steps})
    at_mark = set(marks)
    stop_signal = StopSignal()
    completed = False
    t0 = time.perf_counter()
    j = j0
    try:
        stop_signal.install()
        fill(j0)
        for r in recorders:
            r.start(run)
        if j0 in at_mark:
            for r in recorders:
                r.mark(run)
        first = None                    # (seconds, steps) of the first call: compiles on a first run
        while j < n_steps:
            if stop_signal.received:
                written = [c for c in (r.interrupt(run) for r in recorders) if c is not None]
                where = (f"checkpoint {written[0]} written" if written
                         else "no checkpoint (checkpoint_every = 0): the run starts again from t = 0")
                raise Interrupted(f"interrupted ({stop_signal.received}) at step {j} of {n_steps} "
                                  f"(t = {nm.t:.6g} s); {where}", j, written[0] if written else None)
            j_before = j
            stop = min(marks[bisect.bisect_right(marks, j)], j + CHUNK_STEPS)
            if nm.compiled:             # steps j+1 .. stop in one compiled call (or fewer)
                rec = nm.advance(dt, stop - j, point=-1 if point is None else point)
                d = rec["newton"].size
                rows = slice(j + 1, j + 1 + d)
                h.t[rows] = rec["t"]
                if k:
                    h.w[rows] = (probes @ rec["u"].T).T
                h.energy[rows] = rec["energy"][:, energy_columns]
                if point is not None:
                    h.gamma_point[rows], h.tau_point[rows] = rec["gamma"], rec["tau"]
                h.newton[j:j + d] = rec["newton"]
                j += d
            if j < stop:                # no compiled path, or a step that needs halving
                h.newton[j] = nm.step(dt)
                fill(j + 1)
                j += 1
            run.step = j
            for r in recorders:
                r.record(run, j_before + 1, j)
            if j in at_mark:
                for r in recorders:
                    r.mark(run)
            if first is None:
                first = (time.perf_counter() - t0, j - j0)
        completed = True
    finally:
        stop_signal.restore()
        for r in recorders:
            r.close(run, completed)
    wall = time.perf_counter() - t0
    return {"t": h.t, "w": h.w, **{x: h.energy[:, i] for i, x in enumerate(RECORDED)},
            "gamma_point": h.gamma_point, "tau_point": h.tau_point, "newton": h.newton,
            "newmark": nm, "wall_s": wall, "resumed_from_step": j0,
            "first_call_s": first[0] if first else 0.0, "first_call_steps": first[1] if first else 0}


def kernels_cached(where=None, scheme: str = "energy_consistent") -> bool:
    """Whether Numba's on-disk cache (the folder ``where``; default where Numba writes it:
    NUMBA_CACHE_DIR, else the kernels' __pycache__) holds a compiled transient run of ``scheme``
    ("energy_consistent" or "hht", beamdamp.nonlinear.kernels.make_stepper); if not, the first
    call compiles first."""
    import os

    if where is None:
        root = os.environ.get("NUMBA_CACHE_DIR")
        where = Path(root) if root else Path(__file__).parent / "__pycache__"
    where = Path(where)
    try:
        return any(where.rglob(f"kernels.{scheme}_run-*.nbi"))
    except OSError:
        return False


def _ms_per_step(res) -> float:
    """Wall ms per step of a ``simulate`` result, without its first call (see timing_note)."""
    steps = res["newton"].size - res["resumed_from_step"]
    rest = steps - res["first_call_steps"]
    if rest > 0:
        return 1e3 * (res["wall_s"] - res["first_call_s"]) / rest
    return 1e3 * res["wall_s"] / max(steps, 1)


def run_transient(scene, beam, outdir: Path) -> dict:
    """The ``transient`` analysis (module docstring): CSV, VTK frames, PNGs, summary dict."""
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.recorders import Checkpoint, ProgressBar, TransientCsv, VtkFrames

    from beamdamp.nonlinear.pressure_coupling import refuse

    plane2d = beam.model_kind == "plane2d"
    if not plane2d:         # plane2d couples the pressure at its core points (beamdamp.plane2d.transient)
        refuse(scene, "transient")
    p = scene.analysis
    exc = check_excitation(p["excitation"])
    law = scene.core.law
    if not hasattr(law, "update"):
        raise ValueError(f"materials.{scene.layers['core'].material}: the core law has no time-domain "
                         "update; a transient needs a dahl, file, granular or elastic core")
    if plane2d:             # the 2D section: sparse matrices, Python Newton loops (beamdamp.plane2d.transient)
        from beamdamp.plane2d.transient import plane2d_core

        core = plane2d_core(scene, beam)
    else:
        core = CoreBeam(beam, law)
    u0, v0, force, f_exc, what = build_excitation(beam, law, exc, p["duration"])
    dt = choose_time_step(p, f_exc)
    theta = p["theta"] if p["scheme"] == "energy-consistent" else None
    warnings = check_time_step(dt, p["duration"], f_exc, theta)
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
    # the core point with the largest strain in the excited shape (the loop worth looking at)
    shape = u0 if np.any(u0) else (v0 if np.any(v0) else linear_shape(beam, law, 1)[0])
    point = int(np.argmax(np.abs(core.gamma(shape))))
    outdir = Path(outdir)
    checkpoint = outdir / "transient_checkpoint.npz"
    if scene.output["vtk"] and p["vtk_frames"] > 0:
        if plane2d:
            from beamdamp.plane2d.transient import Plane2DFrames

            frames = Plane2DFrames(outdir, core, p["vtk_frames"])
        else:
            frames = VtkFrames(outdir, beam, law, p["vtk_frames"])
    else:
        frames = None
    recorders = [TransientCsv(outdir / "transient.csv")] + ([frames] if frames else []) + (
        [Checkpoint(checkpoint, p["checkpoint_every"])] if p["checkpoint_every"] else []) + (
        [ProgressBar()] if p["progress"] else [])
    try:
        res = simulate(core, u0, v0, force, dt, n_steps, alpha=p["alpha"], theta=theta, rtol=p["rtol"],
                       error_tol=p["error_tol"], probes=beam.deflection_operator(x_out), point=point,
                       recorders=recorders, resume=checkpoint if p["resume"] else None)
    except NewtonDivergence as error:     # the scene's step or tolerance, not a bug: one line naming them
        raise ValueError(f"analysis: {error} (analysis.time_step = {p['time_step']}, steps_per_period = "
                         f"{p['steps_per_period']}, rtol = {p['rtol']:g})") from None
    except Interrupted as stop:
        if stop.checkpoint is None:
            raise
        how = (f"`beamdamp simulate {scene.source} -o {outdir} --resume`" if scene.source is not None
               else f"beamdamp.run(scene, {str(outdir)!r}, resume=True)")
        raise Interrupted(f"{stop}; resume with {how}", stop.step, stop.checkpoint) from None
    summary = run_summary(scene, beam, res, exc, what, dt, f_exc, point, x_out)
    warnings += substep_warnings(res["newmark"].n_substeps, n_steps, p["error_tol"])   # counts from t = 0 when resumed
    if plane2d:
        summary["pressure_coupling"], more = core.transient_summary(res["newmark"].state)
        warnings += more
    if exc["kind"] == "initial-deflection":
        warnings += beam.deflection_warnings([exc["amplitude"]])
    elif exc["kind"] == "initial-velocity":        # deflection amplitude ~ v / omega
        warnings += beam.deflection_warnings([exc["amplitude"] / (2 * math.pi * f_exc)])
    if summary["energy"]["balance_error"] > 5e-3:
        warnings.append(f"energy balance error {summary['energy']['balance_error']:.2%} > 0.5 %: "
                        "reduce time_step (or raise steps_per_period)")
    summary |= POST_PROCESS[exc["kind"]](res, exc, f_exc, p["duration"], warnings)
    if warnings:
        summary["warnings"] = warnings
    files = [outdir / "transient.csv"]
    if p["checkpoint_every"]:
        files.append(checkpoint)
        summary["resumed_from_step"] = res["resumed_from_step"]
    if frames:
        files += frames.files
    if scene.output["plots"]:
        files += transient_plots(outdir, res, summary.get("decay", []), exc["kind"], float(beam.x_core[point]))
    summary["files"] = [str(Path(f).relative_to(outdir)) for f in files]
    return summary


def run_summary(scene, beam, res, exc, what, dt, f_exc, point, x_out) -> dict:
    """The summary entries every transient has: excitation, step, scheme, Newton, timing, energy
    accounts, core point, law and fidelity."""
    from beamdamp.materials import describe_law
    from beamdamp.nonlinear.fidelity import choose

    nm = res["newmark"]
    gamma_peak = float(np.max(np.abs(res["gamma_point"])))
    return {
        "excitation": exc,
        "excitation_description": what,
        "time_step_s": dt,
        "steps": int(res["newton"].size),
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
        "energy": nm.energy().as_dict(),
        "energy_note": "work_in = initial energy + work of the load; elastic = faces + core free energy; "
                       "dissipated = core hysteresis; algorithmic = the scheme's own damping of "
                       "unresolved modes (theta dv.M dv); balance_error = |work_in - (kinetic + elastic + "
                       "dissipated + algorithmic)| / work_in",
        "core_point": {"x": float(beam.x_core[point]), "index": point},
        "response_at": x_out,
        "law": describe_law(scene.core.law),
        "fidelity": choose(scene.core.law, [gamma_peak] if gamma_peak > 0 else [np.inf], "transient",
                           scene.model.get("fidelity", "auto")),
    }


# ------------------------------------------------------------ post-processing per excitation kind
# each takes (simulate's result, the excitation, its frequency Hz, the duration s, the warnings
# list it may extend) and returns its summary entries
def free_decay_summary(res, exc, f_exc, duration, warnings) -> dict:
    """Free vibration (initial deflection or velocity, impulse): ``decay``, the peak envelope of
    the reference deflection after the release (beamdamp.damping.envelope_decay)."""
    from beamdamp.damping import envelope_decay

    t, w = res["t"], res["w"][:, 0]
    start = t >= (exc["pulse"] if exc["kind"] == "impulse" else 0.0)
    try:
        decay = envelope_decay(t[start], w[start])
    except ValueError as error:
        warnings.append(f"decay envelope not available: {error}")
        decay = []
    return {"decay": [{k: d[k] for k in ("amplitude", "frequency_hz", "loss_factor", "time")} for d in decay],
            "decay_method": ("peaks of the reference deflection (maxima and minima fitted apart), "
                             "3-period windows one period apart (windows within 3 periods of the release carry "
                             "the release transient: virgin Dahl state, theta-dependent); "
                             "loss_factor = 2 sigma omega_d / (omega_d^2 - sigma^2) (Im/Re of lambda)")}


def steady_summary(res, exc, f_exc, duration, warnings) -> dict:
    """Harmonic force or base acceleration: ``steady``, the last forcing cycles (steady_cycle),
    with a warning while the amplitude still changes."""
    if duration * f_exc < 4:
        warnings.append("duration < 4 forcing periods: no steady cycle reported")
        return {}
    steady = steady_cycle(res["t"], res["w"][:, 0], res["dissipated"], res["elastic"], res["kinetic"], f_exc)
    if not abs(steady["amplitude_change"]) <= 0.01:
        warnings.append(f"not steady yet: the amplitude changed by {steady['amplitude_change']:+.1%} over the last 2 "
                        "forcing periods; the steady amplitude and loss factor need a longer duration (free "
                        "vibration decays like exp(-pi eta f t))")
    return {"steady": steady}


def sweep_summary(res, exc, f_exc, duration, warnings, n_bins: int = 50) -> dict:
    """Sine sweep: ``sweep_response``, the largest |deflection| in each of ``n_bins`` time bins
    against the instantaneous frequency f0 + (f1 - f0) t / duration."""
    t, w = res["t"], res["w"][:, 0]
    f_inst = exc["f_start"] + (exc["f_end"] - exc["f_start"]) * t / duration
    edges = np.linspace(t[0], t[-1], n_bins + 1)
    rows = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = (t >= a) & (t < b)
        if sel.any():
            rows.append({"frequency_hz": float(f_inst[sel].mean()), "amplitude": float(np.abs(w[sel]).max())})
    return {"sweep_response": rows}


POST_PROCESS = {"initial-deflection": free_decay_summary, "initial-velocity": free_decay_summary,
                "impulse": free_decay_summary, "harmonic-force": steady_summary,
                "base-acceleration": steady_summary, "sine-sweep": sweep_summary}


def transient_plots(outdir: Path, res, decay, kind: str, x_point: float) -> list[Path]:
    """response.png (the reference deflection, with its decay envelope), decay_curves.png (a free
    decay's eta and f versus amplitude) and core_loop.png (tau versus gamma at the core point)."""
    from beamdamp.nonlinear import plots

    files = [plots.plot_time_history(outdir / "response.png", res["t"], res["w"][:, 0], decay, kind)]
    if decay:
        files.append(plots.plot_amplitude_curves(outdir / "decay_curves.png", {"transient (peak envelope)": decay}))
    files.append(plots.plot_loop(outdir / "core_loop.png", res["gamma_point"], res["tau_point"], x_point))
    return files


register_analysis("transient", TRANSIENT_KEYS, run_transient,
                  "nonlinear time response (HHT/Newmark + Newton): free decay, forced, sweep, impulse")
