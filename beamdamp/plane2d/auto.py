"""``[model] kind = "auto"``: the validity map of beam1d picks beam1d or plane2d for a scene.

With ``kind = "auto"`` and ``fidelity = "auto"`` (its default) the runner asks ``choose_kind``
before building: beam1d's expected relative error on the loss factor, interpolated in the validity
map (``beamdamp.plane2d.validity.load_map``: measured errors of beam1d against the exact strip in
(h_c/L, G_c/E_f, nu_c, h_f/L) x flexural mode n) and lifted by the map's measured margin to a
bound (``ValidityMap.expected``: not below the directly measured error at any held-out point), is
compared with ``eta_tolerance`` (default 0.02):

    bound on |eta_1D/eta - 1| = margin * map estimate > eta_tolerance  ->  plane2d,   else  beam1d

at the scene's core thickness h_c/L, storage modulus G_c' over the faces' E_f (their mean), nu_c,
face thickness h_f/L (their mean) and the highest flexural mode the analysis covers (modal: mode n
= the ``modes`` count, since the errors grow with n and flexural mode n is at most the n-th mode;
frf: the number of beam1d modes below ``f_max``). An elastic core has no loss factor: the frequency
error decides. The error is that of the kinematics (the simply supported map whatever the support).
plane2d answers what it supports (``beamdamp.plane2d.scene.ANALYSES``, elastic and viscoelastic
cores, no ``mse``/``amplitudes``); otherwise beam1d, saying why (and warning when the map expects
beam1d to miss the tolerance). A scene outside the map's range gets the nearest grid value and a
warning. The other ``fidelity`` values (linear, equivalent-linear, transient: the granular-core
analyses) keep beam1d, as ``kind = "beam1d"`` does.

summary.json: ``model.kind`` is the chosen kind ("beam1d" or "plane2d"); ``fidelity.model_choice``
= {requested, choice, reason, expected_error: {loss_factor, frequency (the bounds, which decide),
estimate: {loss_factor, frequency} (the map's reading), margin, mode, source, map}, eta_tolerance,
parameters}.

Example (TOML)::

    [model]
    kind = "auto"
    eta_tolerance = 0.02       # largest expected relative error on eta accepted from beam1d
"""

from __future__ import annotations

import dataclasses

import numpy as np

from beamdamp.scene import MODELS, Key, check_table, in_range, one_of, register_model

DEFAULT_ETA_TOLERANCE = 0.02
ETA_TOLERANCE_RANGE = (1e-3, 0.5)    # below 0.1 % the map's interpolation is no better than the number


def _map_parameters(scene) -> tuple[dict, list[str]]:
    """(h_c/L, G_c/E_f, nu_c, h_f/L) of ``scene`` and the warnings on what the map does not hold."""
    L = scene.beam["length"]
    faces = [scene.face(w) for w in ("bottom", "top")]
    h_f = [scene.layers[w].thickness for w in ("bottom", "top")]
    E_f = [f.E for f in faces]
    law = scene.core.law
    G = complex(np.ravel(law.complex_modulus(np.zeros(1)))[0])      # the small-amplitude modulus
    nu = (scene.core.params or {}).get("nu")
    warnings = []
    if max(h_f) > 1.2 * min(h_f) or max(E_f) > 1.2 * min(E_f):
        warnings.append(f"the validity map holds symmetric faces; this scene's differ (h_f {h_f[0]:g}, {h_f[1]:g} m, "
                        f"E_f {E_f[0]:g}, {E_f[1]:g} Pa): the expected error uses their means")
    E = 0.5 * sum(E_f)
    params = {"h_c/L": scene.layers["core"].thickness / L, "G_c/E_f": G.real / E,
              "nu_c": None if nu is None else float(nu), "h_f/L": 0.5 * sum(h_f) / L,
              "eta_c": G.imag / G.real if G.real else 0.0}
    return params, warnings


def _expected_error(scene, mode: int | None = None) -> tuple[dict, dict, list[str]]:
    """beam1d's expected errors from the validity map at ``scene``'s sandwich (``_map_parameters``)
    and flexural ``mode`` (None: the map's highest): (parameters, ``ValidityMap.expected`` plus
    ``mode`` and ``settings``, warnings: the map's caveats on this scene, then one line when it lies
    outside the map). Which error decides (loss factor or frequency) is the caller's."""
    from beamdamp.plane2d.validity import load_map

    params, warnings = _map_parameters(scene)
    vmap = load_map()
    mode = vmap.n_modes if mode is None else mode
    expected = vmap.expected(params["h_c/L"], params["G_c/E_f"], params["nu_c"], params["h_f/L"], mode)
    expected.update(mode=mode, settings=vmap.settings, runs=vmap.provenance.get("runs", []))
    if expected["outside"]:
        warnings.append(_outside(expected) + ": the expected error of beam1d is the map's nearest value, an estimate")
    return params, expected, warnings


def _outside(expected: dict) -> str:
    return "the scene lies outside the validity map (" + "; ".join(expected["outside"]) + ")"


def _mode_number(scene) -> tuple[int, str]:
    """The highest flexural mode number the analysis covers, and how it was counted."""
    a = scene.analysis
    if a["type"] == "modal":
        return int(a["modes"]), f"modes = {a['modes']}: flexural mode n <= {a['modes']}"
    if a["type"] == "frf":
        from beamdamp.analyses import core_modulus
        from beamdamp.analyses.frf import frequency_grid
        from beamdamp.analyses.modal import solve_modes

        f_max = float(frequency_grid(a)[-1])
        beam = MODELS["beam1d"].build(_resolved(scene, "beam1d"))
        G_q = core_modulus(scene, beam)
        n = 4
        while True:       # the beam1d modes below f_max (the 1D frequencies are within 1 % where it matters)
            modes = solve_modes(beam, G_q, n)
            if modes.frequency_hz[-1] > f_max or n >= 40:
                break
            n *= 2
        below = int((modes.frequency_hz <= f_max).sum())
        return max(below, 1), f"{below} beam1d modes below f_max = {f_max:g} Hz"
    return 1, "mode 1"


def _resolved(scene, kind: str, extra: dict | None = None):
    """``scene`` with the ``[model]`` table of ``kind`` (its defaults, plus ``extra``)."""
    table = check_table(dict(extra or {}), MODELS[kind].keys, "model")
    return dataclasses.replace(scene, model={"kind": kind, **table})


def _plane2d_refusal(scene) -> str | None:
    """Why plane2d cannot answer ``scene`` (None when it can)."""
    from beamdamp.plane2d.scene import ANALYSES, LINEAR_CORES

    if scene.core.model not in LINEAR_CORES:
        return (f"the validity map holds linear (elastic, viscoelastic) cores and the core is "
                f"{scene.core.model!r} (kind = \"plane2d\" asks for the 2D model explicitly)")
    if scene.analysis["type"] not in ANALYSES:
        return f"plane2d answers {', '.join(ANALYSES)} analyses (analysis.type = {scene.analysis['type']!r})"
    if scene.analysis.get("mse"):
        return "analysis.mse is a beam1d option"
    return None


def choose_kind(scene):
    """(resolved scene, model_choice record, warnings) for a ``kind = "auto"`` scene (module docstring)."""
    m = scene.model
    tol = m["eta_tolerance"]
    record = {"requested": "auto", "eta_tolerance": tol}
    beam1d_extra = {"fidelity": m["fidelity"]}
    if m["fidelity"] != "auto":
        record.update(choice="beam1d", reason=f"fidelity = {m['fidelity']!r} asks for a granular-core model of "
                                              "beam1d (fidelity = \"auto\" lets the validity map choose)",
                      expected_error=None)
        return _resolved(scene, "beam1d", beam1d_extra), record, []
    mode, counted = _mode_number(scene)
    params, expected, warnings = _expected_error(scene, mode)
    elastic = params["eta_c"] == 0
    decisive = "frequency" if elastic else "loss_factor"
    error, estimate, margin = expected[decisive + "_bound"], expected[decisive], expected["margin"][decisive]
    record["parameters"] = {k: v for k, v in params.items()}
    record["expected_error"] = {
        "loss_factor": None if elastic else expected["loss_factor_bound"], "frequency": expected["frequency_bound"],
        "estimate": {"loss_factor": None if elastic else expected["loss_factor"], "frequency": expected["frequency"]},
        "margin": expected["margin"], "mode": mode, "counted": counted,
        "source": (f"validity map of beam1d against the exact simply supported strip (plane stress), "
                   f"interpolated at h_c/L = {params['h_c/L']:.3g}, G_c/E_f = {params['G_c/E_f']:.3g}, "
                   + (f"nu_c = {params['nu_c']:.3g}" if params["nu_c"] is not None else
                      "nu_c not given (the largest over the map's nu_c)")
                   + f", h_f/L = {params['h_f/L']:.3g}, flexural mode {mode} (the error of the kinematics, "
                   f"whatever the support; measured at eta_c = {expected['settings']['eta_c']:g}); bound = "
                   f"{margin:.3g} x the map's reading, the margin measured on held-out points"),
        "map": {"file": "beamdamp/plane2d/validity_map.json", "runs": expected["runs"]},
    }
    what = "frequency" if elastic else "loss factor"
    need_2d = error > tol
    summary = (f"beam1d's expected {what} error at flexural mode {mode} is at most {error:.2%} "
               f"(map {estimate:.2%} x margin {margin:.3g}) {'>' if need_2d else '<='} eta_tolerance {tol:.2%}"
               + (" (elastic core: no loss factor, the frequency error decides)" if elastic else ""))
    refusal = _plane2d_refusal(scene)
    if need_2d and refusal is None:
        if params["nu_c"] is None:
            core = scene.layers["core"].material
            raise ValueError(f"materials.{core}.nu is required: model.kind = \"auto\" picked plane2d ({summary}), "
                             "which needs the core's Poisson's ratio (in (-1, 0.5))")
        record.update(choice="plane2d", reason=summary)
        return _resolved(scene, "plane2d"), record, warnings
    if need_2d:
        record.update(choice="beam1d", reason=f"{summary}, but {refusal}: beam1d")
        warnings.append(f"model.kind = \"auto\" kept beam1d ({refusal}) although its expected {what} error "
                        f"{error:.1%} exceeds eta_tolerance {tol:.1%}")
    else:
        record.update(choice="beam1d", reason=summary)
    return _resolved(scene, "beam1d", beam1d_extra), record, warnings


def beam1d_kinematics_warnings(scene) -> list[str]:
    """For a scene that runs beam1d by its own choice (``kind = "beam1d"``, the default): a warning
    when the validity map expects beam1d's kinematics (shear-only core, one common deflection) to
    miss ``DEFAULT_ETA_TOLERANCE`` on the loss factor (on the frequency for an elastic core) at the
    highest flexural mode the analysis covers (``_mode_number``), naming the kinds that model the
    core's thickness motion. No warning where the map's bound (``ValidityMap.expected``: its reading
    times the measured margin) is within the tolerance. A scene whose core has no Poisson's ratio is
    read at the map's worst nu_c.

    Example: ``beam1d_kinematics_warnings(load_scene("examples/plane2d_thick_core.toml"))``."""
    elastic = scene.core.model == "elastic"
    decisive = "frequency" if elastic else "loss_factor"
    what = "frequency" if elastic else "loss factor"
    # the errors grow with the mode number: where the map's highest mode holds, every mode does, and
    # the modes an frf covers need not be counted (a beam1d eigen-solve)
    if _expected_error(scene)[1][decisive + "_bound"] <= DEFAULT_ETA_TOLERANCE:
        return []
    mode, counted = _mode_number(scene)
    params, expected, _ = _expected_error(scene, mode)
    error = expected[decisive + "_bound"]
    if error <= DEFAULT_ETA_TOLERANCE:
        return []
    where = (f"h_c/L = {params['h_c/L']:.3g}, G_c/E_f = {params['G_c/E_f']:.3g}, flexural mode {mode} ({counted})"
             + (f"; {_outside(expected)}: its nearest value" if expected["outside"] else ""))
    return [f"model beam1d past its kinematics: the validity map expects a {what} error of up to {error:.1%} "
            f"(> {DEFAULT_ETA_TOLERANCE:.0%}) at {where}; model.kind = \"plane2d\" (or \"auto\") models the "
            "core's thickness motion (docs/plane2d.md, validity map)"]


def _build_auto(scene):
    resolved, _, _ = choose_kind(scene)
    return MODELS[resolved.model["kind"]].build(resolved)


def _keys():
    from beamdamp.nonlinear.fidelity import FIDELITIES

    return {
        "fidelity": Key("str", "auto", one_of(*FIDELITIES),
                        "auto: the validity map picks beam1d or plane2d (and, for a granular core, beam1d's "
                        "fidelity); linear | equivalent-linear | transient: beam1d with that fidelity"),
        "eta_tolerance": Key("float", DEFAULT_ETA_TOLERANCE, in_range(*ETA_TOLERANCE_RANGE),
                             "largest expected relative error on the loss factor accepted from beam1d"),
    }


register_model("auto", _keys(), _build_auto,
               "beam1d or plane2d, whichever the validity map of beam1d says meets eta_tolerance",
               choose=choose_kind)
