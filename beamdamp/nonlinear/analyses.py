"""Analyses of a hysteretic (granular) core: what ``modal`` and ``frf`` (beamdamp.analyses, which
call these when the core law is amplitude-dependent) do for it, and the ``sweep`` analysis.

- ``nonlinear_modal``: with ``amplitudes`` (m, ``beam.peak_deflection``: tip of a cantilever, else
  the mode's largest deflection) each mode gets ``curve`` = [{amplitude, frequency_hz,
  loss_factor}] from the model ``[model] fidelity`` picks (beamdamp.nonlinear.fidelity): the
  small-amplitude perturbation, the equivalent-linear iteration
  (beamdamp.nonlinear.equivalent_linear) or transient free decays.  Without amplitudes: the
  modes at the small-amplitude modulus.
- ``nonlinear_frf``: at the force ``force`` (N), the equivalent-linear harmonic response at
  that force level, (K(G*(|B U|)) - Omega^2 M) U = F b iterated to consistency at each frequency
  (continuation from the previous frequency), half-power peaks of |U|/F, and at the frequencies
  ``transient_check`` (Hz) the steady amplitude of the transient solver for comparison.
- ``sweep``: ``parameter`` (a dotted key of the scene, e.g. "materials.core.P") over ``values``,
  the loss factor of ``mode`` at ``target_amplitude``, and the value that maximises it (parabola
  through the best three points in log(value)).

Example::

    summary = beamdamp.run("examples/granular_cantilever.toml", "out")
    summary["modes"][0]["curve"][0]        # {"amplitude": ..., "frequency_hz": ..., "loss_factor": ...}
"""

from __future__ import annotations

import copy
import csv
import math
from pathlib import Path

import numpy as np

from beamdamp.analyses.modal import linear_modal
from beamdamp.nonlinear import pressure_coupling
from beamdamp.scene import MODELS, Key, at_least, positive, register_analysis, scene_from_dict
from beamdamp.materials import describe_law
from beamdamp.nonlinear.fidelity import choose, expected_equivalent_linear_error, is_nonlinear
from beamdamp.nonlinear.fidelity import xi as xi_of


def core_strain_amplitudes(core, shapes, amplitudes) -> np.ndarray:
    """(n_modes, n_amp) largest core strain amplitude of each linear shape scaled to amplitude A
    (``beam.peak_deflection``)."""
    beam = core.beam
    out = []
    for phi in np.atleast_2d(shapes.T):
        w_ref = beam.peak_deflection(phi)[1]
        g = np.abs(core.strain_operator @ phi).max() / abs(w_ref) if w_ref != 0 else np.inf
        out.append(g * np.asarray(amplitudes, dtype=float))
    return np.array(out)


# ------------------------------------------------------------------------------ modal
def transient_curve(core, mode: int, amplitudes, steps_per_period: int = 200, theta: float = 0.005,
                    max_periods: int = 60, settle_periods: float = 3.0, band: float = 5.0):
    """eta and f versus amplitude for one mode from transient free decays (peak envelope,
    beamdamp.damping.envelope_decay).

    Decays start at 1.3 x the largest amplitude and then every factor ``band`` below, so that each
    requested amplitude is read on a decay started just above it, at least ``settle_periods``
    after its release (the first cycles remember the virgin start); each decay runs until it has
    covered its band or ``max_periods``.  Amplitudes no decay reached are left out of the result.
    Returns (all envelope rows, rows at the requested amplitudes)."""
    from beamdamp.damping import envelope_decay
    from beamdamp.nonlinear.transient import linear_shape, simulate

    beam, law = core.beam, core.law
    shape, f_lin = linear_shape(beam, law, mode)
    A = np.sort(np.asarray(amplitudes, dtype=float))
    dt = 1.0 / (f_lin * steps_per_period)
    probes = beam.deflection_operator([beam.peak_deflection(shape)[0]])     # where the amplitude is read
    starts = []
    s0 = 1.3 * A[-1]
    while True:
        starts.append(s0)
        if s0 / band < A[0]:
            break
        s0 /= band
    all_rows, picked = [], {}
    for s0 in starts:
        wanted = [a for a in A if s0 / (1.3 * band) < a <= s0 / 1.3 and a not in picked]
        if not wanted:
            continue
        res = simulate(core, shape * s0, np.zeros(beam.n), None, dt, max_periods * steps_per_period,
                       theta=theta, probes=probes)
        decay = [d for d in envelope_decay(res["t"], res["w"][:, 0], min_relative=0.5 / (1.3 * band))
                 if d["time"] * d["frequency_hz"] >= settle_periods]
        all_rows += decay
        if len(decay) < 2:
            continue
        amp = np.array([d["amplitude"] for d in decay])[::-1]
        eta = np.array([d["loss_factor"] for d in decay])[::-1]
        freq = np.array([d["frequency_hz"] for d in decay])[::-1]
        for a in wanted:
            if amp[0] <= a <= amp[-1]:
                picked[a] = {"amplitude": float(a),
                             "frequency_hz": float(np.interp(np.log(a), np.log(amp), freq)),
                             "loss_factor": float(np.interp(np.log(a), np.log(amp), eta))}
    return all_rows, [picked[a] for a in A if a in picked]


def nonlinear_modal(scene, beam, outdir: Path) -> dict:
    """``modal`` of a hysteretic core: the modes at the small-amplitude modulus, and with
    ``amplitudes`` each mode's amplitude curve from the model ``[model] fidelity`` picks."""
    from beamdamp.analyses.modal import solve_modes
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves, small_amplitude_curves
    from beamdamp.nonlinear.transient import small_amplitude_modulus

    amplitudes = scene.analysis["amplitudes"]
    law = scene.core.law
    summary = linear_modal(scene, beam, outdir)
    if not amplitudes:
        summary["fidelity"] = {
            "choice": "linear", "requested": scene.model.get("fidelity", "auto"), "xi_range": None,
            "reason": "no amplitudes asked: the modes of the core at its small-amplitude modulus (the loss "
                      "factor -> 0 there); analysis.amplitudes gives the curves versus amplitude",
            "expected_error": {"source": "exact in the limit of a vanishing amplitude"}}
        return summary
    n_modes = scene.analysis["modes"]
    coupling = None
    if beam.model_kind == "plane2d":     # its own core: the continuum law at the core points
        from beamdamp.plane2d.granular import granular_core

        core = granular_core(scene, beam)
        strains, el_curves, sa_curves = core.strain_amplitudes, core.amplitude_curves, core.small_amplitude_curves
    else:
        core = CoreBeam(beam, law)
        coupling = pressure_coupling.from_scene(scene)
        modulus = None if coupling is None else coupling.modulus(core)
        strains = lambda shapes, amps: core_strain_amplitudes(core, shapes, amps)       # noqa: E731
        el_curves = lambda amps, **kw: amplitude_curves(core, amps, modulus=modulus, **kw)            # noqa: E731
        sa_curves = lambda amps, shapes: small_amplitude_curves(core, amps, shapes, modulus=modulus)  # noqa: E731
    linear = solve_modes(beam, small_amplitude_modulus(law, core.w.size), n_modes)
    # an axial mode has no transverse amplitude: its curve is left empty (a deflection of ~0 would
    # scale it to absurd strains)
    modes = [m for m in range(1, n_modes + 1) if linear.kind[m - 1] == "bending"]
    if not modes:
        raise ValueError(f"analysis.amplitudes: none of the {n_modes} lowest modes is a bending mode; "
                         "amplitudes (deflections) apply to bending modes only")
    gamma = strains(linear.vectors.real[:, [m - 1 for m in modes]], amplitudes)
    decision = choose(law, gamma.ravel(), "modal", scene.model.get("fidelity", "auto"))
    choice = decision["choice"]
    if coupling is not None and choice in ("linear", "transient"):
        raise ValueError(f"{coupling.key}: model.fidelity = \"{choice}\" has no pressure coupling (it is in the "
                         "equivalent-linear and small-amplitude models); use \"auto\" or \"equivalent-linear\"")
    if choice == "linear":
        curves = [[{"amplitude": a, "frequency_hz": float(linear.frequency_hz[m - 1]), "loss_factor": 0.0}
                   for a in amplitudes] for m in modes]
    elif choice == "small-amplitude":
        curves = sa_curves(amplitudes, linear.vectors[:, [m - 1 for m in modes]])
    elif choice == "equivalent-linear":
        curves = el_curves(amplitudes, modes=modes, start=linear)
        if beam.model_kind == "plane2d":
            summary.setdefault("warnings", []).extend(core.curve_warnings(curves))
        # trade.json is keyed by the xi of the iterated (equivalent-linear) strain, not the
        # linear shape's (2.3x apart at 1 mm tip amplitude): look the expected error up there
        g_el = np.array([r["gamma_max"] for rows in curves for r in rows])
        xi_el = xi_of(law, g_el)
        if np.any(np.isfinite(xi_el)):
            decision["xi_range_linear_shape"] = decision["xi_range"]
            decision["xi_range"] = [float(np.nanmin(xi_el)), float(np.nanmax(xi_el))]
            decision["expected_error"] = expected_equivalent_linear_error(*decision["xi_range"])
    elif beam.model_kind == "plane2d":
        raise ValueError(f"model.fidelity = {choice!r}: plane2d has no transient analysis yet; use beam1d")
    else:
        curves = [transient_curve(core, m, amplitudes)[1] for m in modes]
    by_mode = dict(zip(modes, curves))
    curves = [by_mode.get(i + 1, []) for i in range(n_modes)]
    for i, entry in enumerate(summary["modes"]):
        if i + 1 not in by_mode:
            entry["curve_note"] = "axial mode: no transverse amplitude, no amplitude curve"
        entry["curve"] = [{k: r[k] for k in ("amplitude", "frequency_hz", "loss_factor")} | (
            {"gamma_max": r["gamma_max"]} if "gamma_max" in r else {}) | (
            {"pressure_amplitude_max": r["pressure_amplitude_max"]} if "pressure_amplitude_max" in r else {})
            for r in curves[i]]
        if entry["curve"]:
            top = max(entry["curve"], key=lambda r: r["loss_factor"])
            entry["peak_loss_factor"] = {k: top[k] for k in ("loss_factor", "amplitude", "frequency_hz")} | {
                "at_range_end": top["amplitude"] in (min(amplitudes), max(amplitudes))}
    summary["modes_note"] = ("modes[i].frequency_hz and loss_factor are the linear core at G_T, the "
                             "small-amplitude limit (loss factor -> 0); the answer at each amplitude is "
                             f"modes[i].curve ({choice}), its largest loss factor modes[i].peak_loss_factor")
    summary["amplitude_definition"] = beam.amplitude_definition
    if beam.deflection_warnings(amplitudes):
        summary.setdefault("warnings", []).extend(beam.deflection_warnings(amplitudes))
    summary["fidelity"] = decision
    if beam.model_kind == "beam1d":
        summary["pressure_coupling"] = pressure_coupling.summary(coupling, law, by_mode)
        coupling_warnings = summary["pressure_coupling"].pop("warnings", [])
        if coupling_warnings:
            summary.setdefault("warnings", []).extend(coupling_warnings)
    summary["law"] = describe_law(law)
    summary["core_material"] = {k: v for k, v in scene.core.params.items() if isinstance(v, (int, float, str, dict))}
    files = list(summary.get("files", []))
    outdir = Path(outdir)
    with (outdir / "amplitude_curves.csv").open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(["mode", "amplitude_m", "frequency_hz", "loss_factor"])
        for i, rows in enumerate(curves):
            for r in rows:
                writer.writerow([i + 1, f"{r['amplitude']:.9g}", f"{r['frequency_hz']:.9g}", f"{r['loss_factor']:.9g}"])
    files.append("amplitude_curves.csv")
    if beam.model_kind == "plane2d" and scene.output["vtk"] and choice == "equivalent-linear":
        from beamdamp.plane2d.granular import write_amplitude_series

        files += [str(Path(f).relative_to(outdir)) for f in write_amplitude_series(outdir, core, by_mode)]
    if scene.output["plots"]:
        from beamdamp.nonlinear.plots import plot_amplitude_curves

        plot_amplitude_curves(outdir / "amplitude_curves.png",
                              {f"mode {i + 1} ({choice})": rows for i, rows in enumerate(curves) if rows},
                              title="loss factor and frequency versus amplitude")
        files.append("amplitude_curves.png")
    summary["files"] = files
    return summary


# -------------------------------------------------------------------------------- frf
def equivalent_linear_frf(core, f_hz, load, out_op, force: float, tol: float = 1e-8,
                          max_iter: int = 300, relax: float = 0.5):
    """Harmonic response U(Omega) at force amplitude ``force`` (N) with G* from |B U| per point.

    ``load``: (n,) unit load vector; ``out_op``: sparse (k, n) outputs. Returns (H (n_f, k)
    complex receptance U/F at the outputs, gamma_max (n_f,), iterations (n_f,))."""
    from beamdamp.nonlinear.equivalent_linear import shift_solve

    law = core.law
    b = np.asarray(load, dtype=complex) * force
    G = np.asarray(law.complex_modulus(np.zeros_like(core.w)), dtype=complex) * np.ones_like(core.w)
    H = np.empty((len(f_hz), out_op.shape[0]), dtype=complex)
    gmax = np.empty(len(f_hz))
    its = np.zeros(len(f_hz), dtype=int)
    for i, f in enumerate(f_hz):
        lam = (2 * math.pi * f) ** 2
        for it in range(1, max_iter + 1):
            U = shift_solve(core, G, lam, b)
            g = np.abs(core.strain_operator @ U)
            G_new = np.asarray(law.complex_modulus(g), dtype=complex)
            change = np.max(np.abs(G_new - G)) / np.max(np.abs(G_new))
            G = G + relax * (G_new - G)
            if change < tol:
                break
        H[i] = (out_op @ U) / force
        gmax[i] = g.max()
        its[i] = it
    return H, gmax, its


def nonlinear_frf(scene, beam, outdir: Path) -> dict:
    """``frf`` of a hysteretic core: the equivalent-linear receptance at the force ``force`` (N),
    its half-power peaks and the ``transient_check`` comparisons (module docstring)."""
    pressure_coupling.refuse(scene, "frf")
    p = scene.analysis
    law = scene.core.law
    if p.get("force") is None:
        raise ValueError("analysis.force (N) is required for the FRF of a nonlinear core: the "
                         "response depends on the force level")
    if p["excitation"] != "force":
        raise ValueError("analysis.excitation must be 'force' for a nonlinear core (base excitation: "
                         "use a transient with kind = 'base-acceleration')")
    from beamdamp.analyses.frf import FrfCsv, frequency_grid
    from beamdamp.damping import half_power
    from beamdamp.nonlinear.core import CoreBeam

    if beam.model_kind == "plane2d":     # its own core: the continuum law at the core points
        from beamdamp.plane2d.granular import granular_core
        from beamdamp.plane2d.transient import plane2d_core

        core = granular_core(scene, beam)
        harmonic_response = core.harmonic_response
        # the time-domain core of the checks (beamdamp.plane2d.transient; its refusals name the key)
        time_core = (lambda: plane2d_core(scene, beam)) if p.get("transient_check") else None
    else:
        core = CoreBeam(beam, law)
        harmonic_response = lambda *args: equivalent_linear_frf(core, *args)       # noqa: E731
        time_core = lambda: core       # noqa: E731
    f = frequency_grid(p)
    x_f = p["force_at"] if p["force_at"] is not None else beam.reference_point
    x_out = p["response_at"] if p["response_at"] is not None else [beam.reference_point]
    for x in [x_f, *x_out]:
        if not 0 <= x <= beam.length:
            raise ValueError(f"analysis.force_at / response_at must lie in [0, {beam.length}] m (got {x})")
    load = beam.point_force(x_f)
    out_op = beam.deflection_operator(x_out)
    F = p["force"]
    H, gmax, its = harmonic_response(f, load, out_op, F)
    outdir = Path(outdir)
    with FrfCsv(outdir / "frf.csv", x_out) as table:
        table.write(f, H, gmax)
    peaks = [{"response_at": x_out[0], **pk} for pk in half_power(f, np.abs(H[:, 0]), n_peaks=len(f))]
    check = []
    if p.get("transient_check"):
        from beamdamp.nonlinear.transient import forced_response

        stepped = time_core()
        for fc in p["transient_check"]:
            tr = forced_response(stepped, load, out_op, F, fc, periods=p["transient_periods"])
            Hel, _, _ = harmonic_response([fc], load, out_op, F)
            a_el = abs(Hel[0, 0]) * F
            check.append({"frequency_hz": fc, "amplitude_transient": tr["amplitude"],
                          "amplitude_equivalent_linear": a_el,
                          "difference": tr["amplitude"] / a_el - 1.0,
                          "loss_factor_energy_per_cycle": tr["loss_factor"],
                          "balance_error": tr["balance_error"], "periods": p["transient_periods"]})
    files = ["frf.csv"]
    if scene.output["plots"]:
        from beamdamp.output.plots import plot_frf

        plot_frf(outdir / "frf.png", f, H, x_out, "receptance", "m/N", peaks)
        files.append("frf.png")
    decision = choose(law, gmax, "frf", scene.model.get("fidelity", "auto"))
    from beamdamp.analyses.frf import peak_resolution_warnings

    summary_warnings = peak_resolution_warnings(f, peaks)      # no re-sampling of nonlinear peaks
    stuck = f[its >= 300]
    if stuck.size:
        summary_warnings.append(
            f"the equivalent-linear iteration did not settle at {stuck.size} frequencies "
            f"({stuck.min():g}-{stuck.max():g} Hz): near a softening peak the harmonic response can "
            "have several branches; check them with transient_check")
    return {
        "warnings": summary_warnings,
        "excitation": "force", "force_n": F, "force_at": x_f, "response_at": x_out,
        "quantity": "receptance U/F at the force level", "unit": "m/N",
        "n_frequencies": int(len(f)), "frequency_range_hz": [float(f[0]), float(f[-1])],
        "peaks": peaks, "transient_check": check,
        "peak_loss_factor_method": "half-power of the equivalent-linear |U|/F, eta = (f2^2 - f1^2)/(2 f0^2)",
        "fidelity": decision | {"choice": "equivalent-linear",
                                "note": "the frf of a nonlinear core is always equivalent-linear; "
                                        "transient_check compares it with the time domain"},
        "law": describe_law(law), "files": files,
        "iterations_max": int(its.max()),
    }


# ------------------------------------------------------------------------------ sweep
def _set_path(data: dict, path: str, value) -> None:
    keys = path.split(".")
    node = data
    for k in keys[:-1]:
        if not isinstance(node, dict) or k not in node:
            raise ValueError(f"analysis.parameter {path!r}: no table {k!r} in the scene")
        node = node[k]
    if not isinstance(node, dict) or keys[-1] not in node:
        raise ValueError(f"analysis.parameter {path!r}: the scene has no key {keys[-1]!r} there")
    node[keys[-1]] = value


def best_value(values, eta) -> float:
    """Maximiser of eta over values: parabola in log(value) through the best sample and its two
    neighbours (the best sample itself at the ends of the range)."""
    v = np.asarray(values, dtype=float)
    e = np.asarray(eta, dtype=float)
    order = np.argsort(v)
    v, e = v[order], e[order]
    k = int(np.argmax(e))
    if k == 0 or k == v.size - 1 or np.any(v <= 0):
        return float(v[k])
    x = np.log(v[k - 1:k + 2])
    c = np.polyfit(x, e[k - 1:k + 2], 2)
    if c[0] >= 0:
        return float(v[k])
    return float(np.exp(np.clip(-c[1] / (2 * c[0]), x[0], x[2])))


def run_sweep(scene, beam, outdir: Path) -> dict:
    """``sweep``: loss factor of ``mode`` at ``target_amplitude`` versus a scene parameter."""
    pressure_coupling.refuse(scene, "sweep")
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves

    p = scene.analysis
    values = p["values"]
    if values is None:
        if p["min"] is None or p["max"] is None:
            raise ValueError("analysis.values, or analysis.min and analysis.max, are required")
        if not 0 < p["min"] < p["max"]:
            raise ValueError(f"analysis.min and max must satisfy 0 < min < max (got {p['min']}, {p['max']})")
        values = list(np.geomspace(p["min"], p["max"], p["n"]))
    rows = []
    from tqdm import tqdm

    for value in tqdm(values, desc="sweep", unit="value", leave=False, disable=None):
        data = copy.deepcopy(scene.raw)
        _set_path(data, p["parameter"], float(value))
        data["analysis"] = {"type": "modal", "modes": p["mode"], "amplitudes": [p["target_amplitude"]]}
        base = scene.source.parent if scene.source is not None else None
        sub = scene_from_dict(data, base_dir=base)
        sub_beam = MODELS[sub.model["kind"]].build(sub)
        law = sub.core.law
        if is_nonlinear(law):
            from beamdamp.analyses.modal import solve_modes
            from beamdamp.nonlinear.transient import small_amplitude_modulus

            core = CoreBeam(sub_beam, law)
            start = solve_modes(sub_beam, small_amplitude_modulus(law, core.w.size), p["mode"])
            if start.kind[p["mode"] - 1] != "bending":
                raise ValueError(f"analysis.mode = {p['mode']} is an axial mode at {p['parameter']} = {value:g}: "
                                 "it has no transverse amplitude; choose a bending mode")
            r = amplitude_curves(core, [p["target_amplitude"]], modes=[p["mode"]], start=start)[0][0]
        else:
            from beamdamp.analyses import core_modulus
            from beamdamp.analyses.modal import solve_modes

            m = solve_modes(sub_beam, core_modulus(sub, sub_beam), p["mode"])
            r = {"frequency_hz": float(m.frequency_hz[-1]), "loss_factor": float(m.loss_factor[-1])}
        rows.append({"value": float(value), "frequency_hz": r["frequency_hz"], "loss_factor": r["loss_factor"],
                     **({"gamma_max": r["gamma_max"]} if "gamma_max" in r else {})})
        if "gamma_max" in r and is_nonlinear(law) and np.isfinite(xi_of(law, r["gamma_max"])):
            rows[-1]["xi"] = float(xi_of(law, r["gamma_max"]))      # mu_D P / (G_T gamma_max)
    eta = [r["loss_factor"] for r in rows]
    best = best_value([r["value"] for r in rows], eta)
    xis = [r["xi"] for r in rows if "xi" in r]
    nonlinear = bool(xis) or is_nonlinear(scene.core.law)
    requested = scene.model.get("fidelity", "auto")
    fidelity = {"requested": requested,
                "choice": "equivalent-linear" if nonlinear else "linear",
                "reason": ("each value's modal loss factor at target_amplitude from the equivalent-linear "
                           "iteration" if nonlinear else "the core law is linear: the complex modes are exact"),
                "xi_range": [min(xis), max(xis)] if xis else None,
                "expected_error": (expected_equivalent_linear_error(min(xis), max(xis)) if xis else
                                   {"loss_factor": 0.0, "frequency": 0.0, "source": "exact"})}
    if requested not in ("auto", fidelity["choice"]):
        fidelity["reason"] += f" (fidelity = {requested!r} does not apply to a sweep)"
    outdir = Path(outdir)
    with (outdir / "sweep.csv").open("w", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow([p["parameter"], "frequency_hz", "loss_factor"])
        for r in rows:
            writer.writerow([f"{r['value']:.9g}", f"{r['frequency_hz']:.9g}", f"{r['loss_factor']:.9g}"])
    files = ["sweep.csv"]
    if scene.output["plots"]:
        from beamdamp.nonlinear.plots import plot_sweep

        plot_sweep(outdir / "sweep.png", [r["value"] for r in rows], eta, p["parameter"], p["target_amplitude"])
        files.append("sweep.png")
    k = int(np.argmax(eta))
    sweep_warnings = beam.deflection_warnings([p["target_amplitude"]])
    return {**({"warnings": sweep_warnings} if sweep_warnings else {}),
            "parameter": p["parameter"], "mode": p["mode"], "target_amplitude": p["target_amplitude"],
            "sweep": rows, "best": {"value": best, "sampled_value": rows[k]["value"],
                                    "loss_factor": rows[k]["loss_factor"],
                                    "at_range_end": k in (0, len(rows) - 1)},
            "method": "equivalent-linear modal loss factor at the target amplitude", "files": files,
            "fidelity": fidelity,
            "law": describe_law(scene.core.law) | {
                "note": f"the scene's own law; it is rebuilt at each value of {p['parameter']} (sweep rows)"}}


register_analysis("sweep", {
    "parameter": Key("str", "materials.core.P", doc='dotted scene key to vary, e.g. "materials.core.P"'),
    "values": Key("floats", None, doc="values of the parameter"),
    "min": Key("float", None, positive, "smallest value (log spacing, with max and n)"),
    "max": Key("float", None, positive, "largest value"),
    "n": Key("int", 15, at_least(3), "number of values from min to max"),
    "mode": Key("int", 1, at_least(1), "mode whose loss factor is reported"),
    "target_amplitude": Key("float", check=positive, doc="vibration amplitude, m (reference point)"),
}, run_sweep, "loss factor at a target amplitude versus a scene parameter (e.g. the confining pressure)")
