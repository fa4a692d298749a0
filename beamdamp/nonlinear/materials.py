"""Granular core materials of scenes: ``dahl``, ``file`` and ``granular`` (SI units).

- ``dahl``: the reduced law tau = tau_D + G_E gamma + G_NL gamma^3,
  d tau_D/d gamma = G_D [1 - tau_D sign(gamma_dot)/(mu_D P)]^n_D (``constitutive.DahlLaw``):
  ``G_E``, ``G_D`` (Pa), ``mu_D`` (-), ``P`` (Pa), ``n_D`` (default 1), ``G_NL`` (Pa, default 0),
  ``density`` (kg/m^3; for a granular layer the bulk density phi rho_p).
- ``file``: ``file = "material.toml"`` written by ``beamdamp calibrate`` or
  ``constitutive.fit_amplitudes`` (path relative to the scene), ``density`` (optional when the
  file holds one), ``P`` (optional, Pa: the confining pressure at which a pressure-dependent
  material's law is evaluated, ``constitutive.material.law_at_pressure``). A file with a
  ``[validity]`` table makes the run warn (summary.json ``warnings``) when P or the core strain
  amplitudes the analysis reports leave it.
- ``granular``: particle properties ``E_p`` (Pa), ``nu_p``, ``mu_p``, ``rho_p`` (kg/m^3), the
  confining pressure ``P`` (Pa), optional ``phi`` (volume fraction; default from the
  effective-medium scaling), ``gamma_design`` (the design shear-strain amplitude, which sets Psi = G_E/G_T through
  xi), ``calibration`` ("emt", the default: the law is ``constitutive.predict_details(...)`` of
  the effective-medium theory with the paper's constants, work-conjugate stresses; "dem": the law
  of a DEM campaign at P over the scene's strain range, ``beamdamp.nonlinear.grains``, with its
  ``dem_*`` keys), the density phi rho_p. The paper fitted its
  constants at P/E_p ~ 1e-3..1e-2 and gamma_m ~ 1e-2..1e-1 (``PAPER_CALIBRATED``): the summary's
  ``core_material.extrapolation`` says by how many decades the scene lies outside, with a warning.

Each built material records the parameters actually used in ``params["law"]`` (copied to the
summary by the analyses).

Example::

    from beamdamp.scene import build_material
    core = build_material({"model": "dahl", "G_E": 2e6, "G_D": 8e6, "mu_D": 0.25, "P": 3e4,
                           "density": 1500}, "materials.core")
    core.law.G_T        # 1e7 Pa
"""

from __future__ import annotations

import math
from pathlib import Path

from beamdamp.materials import Material, describe_law, register_law_model
from beamdamp.scene import Key, at_least, in_range, nonnegative, one_of, positive, register_material_model

LAW_KEYS = ("G_E", "G_D", "mu_D", "P", "n_D", "G_NL")


def _pressure_check(value) -> str | None:
    # P = 0 leaves the Dahl element without a threshold: the core is the elastic G_E at every
    # amplitude, while the small-amplitude modes and the fidelity choice assume G_T below mu_D P
    return None if value > 0 else ("must be > 0 (at P = 0 the Dahl element carries no stress: for a frictionless "
                                   'core use model = "elastic" with G = G_E)')


def _gamma_range_check(value) -> str | None:
    ok = len(value) == 2 and 0 < value[0] < value[1] < 1
    return None if ok else "must be [min, max] with 0 < min < max < 1"


def build_dahl(params: dict, path: str, base_dir=None) -> Material:
    """``dahl`` core: DahlLaw from the scene's parameters."""
    from constitutive import DahlLaw

    try:
        law = DahlLaw(**{k: params[k] for k in LAW_KEYS})
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    return Material("dahl", law, params["density"], None, {**params, "law": describe_law(law)})


def build_file(params: dict, path: str, base_dir=None) -> Material:
    """``file`` core: the law of a material.toml (relative to the scene's folder), at ``P`` for a
    pressure-dependent material; ``params["validity"]`` and ``params["warnings"]`` for the run."""
    from constitutive.material import law_at_pressure, read_material, validity_warnings

    file = Path(params["file"])
    if not file.is_absolute() and base_dir is not None:
        file = Path(base_dir) / file
    if not file.is_file():
        raise FileNotFoundError(2, f"{path}.file: no such material file", str(file))
    law, info = read_material(file)
    density = params["density"] if params.get("density") is not None else info.get("density")
    if density is None:
        raise ValueError(f"{path}.density: required (kg/m^3): the material file {file.name} holds no density")
    validity = info.get("validity") or {}
    P = params.get("P")
    if P is not None:
        if info.get("pressure_dependence"):
            law = law_at_pressure(info["law_table"], info["pressure_dependence"], P, validity, extrapolate=True)
        elif not math.isclose(P, getattr(law, "P", P), rel_tol=1e-9):
            raise ValueError(f"{path}.P: the material file {file.name} holds its law at one pressure "
                             f"(P = {getattr(law, 'P', float('nan')):.6g} Pa) and no [pressure_dependence]; "
                             "leave P out or use a file calibrated over pressures")
    P_used = P if P is not None else getattr(law, "P", None)
    warnings = validity_warnings(validity, None, P_used, f"the calibration in {file.name}")
    # what the fit itself said of its law (a misfit above its limit, one seed only, offset loops)
    # holds for every result computed with it
    warnings += [f"{file.name}: {w}" for w in (info.get("calibration") or {}).get("warnings", [])]
    return Material("file", law, density, None,
                    {**params, "law": describe_law(law), "source": str(file), "density_used": density,
                     "fit": info.get("fit", {}), "provenance": info.get("provenance", {}),
                     "validity": dict(validity), "validity_source": f"the calibration in {file.name}",
                     "warnings": warnings})


def emt_extrapolation(E_p: float, P: float, gamma_m: float) -> dict:
    """How far a granular scene lies outside the paper's calibration (``PAPER_CALIBRATED``).

    Returns P/E_p, gamma_m, the calibrated ranges and the decades outside each (0 inside).
    Example: ``emt_extrapolation(70e9, 3e4, 1e-4)["P_over_E_decades"]`` -> 4.4.
    """
    from constitutive.constants import PAPER_CALIBRATED

    def decades(v, lo, hi):
        return math.log10(lo / v) if v < lo else (math.log10(v / hi) if v > hi else 0.0)

    lo_p, hi_p = PAPER_CALIBRATED["P_over_E"]
    lo_g, hi_g = PAPER_CALIBRATED["gamma_m"]
    return {"P_over_E": P / E_p, "P_over_E_calibrated": [lo_p, hi_p],
            "P_over_E_decades": decades(P / E_p, lo_p, hi_p),
            "gamma_m": gamma_m, "gamma_m_calibrated": [lo_g, hi_g],
            "gamma_m_decades": decades(gamma_m, lo_g, hi_g),
            "phi_note": PAPER_CALIBRATED["phi_note"]}


def build_granular(params: dict, path: str, base_dir=None) -> Material:
    """``granular`` core: DahlLaw from the effective-medium ``constitutive.predict_details``
    (``calibration = "emt"``), with the extrapolation beyond the paper's calibration stated."""
    from constitutive import predict_details
    from constitutive.constants import PAPER_CALIBRATED

    # calibration = "dem": the effective-medium law stands in until the runner replaces it by the
    # campaign's (beamdamp.nonlinear.grains.calibrate_scene); it only sizes the strain range
    try:
        pred = predict_details(params["E_p"], params["nu_p"], params["mu_p"], params["rho_p"],
                               params["P"], phi=params["phi"], gamma_m=params["gamma_design"])
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
    density = pred.phi * params["rho_p"]
    prediction = {k: float(getattr(pred, k)) for k in
                  ("phi", "Z", "K_EMT", "G0_EMT", "Ginf_EMT", "G_T", "xi", "Psi", "eta")}
    extra = emt_extrapolation(params["E_p"], params["P"], params["gamma_design"])
    warnings = []
    if extra["P_over_E_decades"] > 0 or extra["gamma_m_decades"] > 0:
        warnings.append(
            f"{path}: the effective-medium law (calibration = \"emt\") uses the paper's constants, fitted at "
            f"P/E_p ~ {extra['P_over_E_calibrated'][0]:g}..{extra['P_over_E_calibrated'][1]:g} and "
            f"gamma_m ~ {extra['gamma_m_calibrated'][0]:g}..{extra['gamma_m_calibrated'][1]:g}; this scene has "
            f"P/E_p = {extra['P_over_E']:.3g} ({extra['P_over_E_decades']:.1f} decade(s) outside) and "
            f"gamma_design = {extra['gamma_m']:.3g} ({extra['gamma_m_decades']:.1f} decade(s) outside): "
            "an extrapolation, not a calibration (phi near jamming adds to it)")
    lo_g, hi_g = PAPER_CALIBRATED["gamma_m"]
    lo_p, hi_p = PAPER_CALIBRATED["P_over_E"]
    return Material("granular", pred.law, density, None,
                    {**params, "law": describe_law(pred.law), "prediction": prediction,
                     "prediction_notes": list(pred.notes), "density_used": density,
                     "convention": pred.convention, "extrapolation": extra,
                     "validity": {"gamma_min": lo_g, "gamma_max": hi_g,
                                  "pressure_min": lo_p * params["E_p"], "pressure_max": hi_p * params["E_p"]},
                     "validity_source": "the paper's calibration of the effective-medium constants",
                     "warnings": warnings})


register_material_model(
    "dahl",
    {
        "G_E": Key("float", check=nonnegative, doc="elastic shear modulus G_E, Pa"),
        "G_D": Key("float", check=positive, doc="Dahl modulus G_D, Pa"),
        "mu_D": Key("float", check=positive, doc="Dahl friction coefficient mu_D"),
        "P": Key("float", check=_pressure_check, doc="confining pressure P, Pa"),
        "n_D": Key("float", 1.0, positive, "Dahl exponent n_D (default 1)"),
        "G_NL": Key("float", 0.0, nonnegative, "cubic modulus G_NL, Pa (default 0)"),
        "density": Key("float", check=nonnegative, doc="bulk density phi rho_p, kg/m^3"),
        "K": Key("float", None, positive, "bulk modulus of the layer, Pa (model.kind = plane2d)"),
    },
    build_dahl,
    "granular core, reduced Dahl law (core only)",
)
register_material_model(
    "file",
    {
        "file": Key("str", doc="material.toml written by `beamdamp calibrate` (relative to the scene)"),
        "density": Key("float", None, nonnegative, "bulk density phi rho_p, kg/m^3 (default: the file's)"),
        "P": Key("float", None, positive, "confining pressure, Pa, for a pressure-dependent material file"),
        "K": Key("float", None, positive, "bulk modulus of the layer, Pa (model.kind = plane2d)"),
    },
    build_file,
    "core law read from a material file (core only)",
)
register_material_model(
    "granular",
    {
        "E_p": Key("float", check=positive, doc="particle Young's modulus, Pa"),
        "nu_p": Key("float", check=in_range(-1.0, 0.5, lo_open=True, hi_open=True), doc="particle Poisson's ratio"),
        "mu_p": Key("float", check=nonnegative, doc="inter-particle friction coefficient"),
        "rho_p": Key("float", check=positive, doc="particle density, kg/m^3"),
        "P": Key("float", check=positive, doc="confining pressure, Pa"),
        "phi": Key("float", None, in_range(0.0, 1.0, lo_open=True, hi_open=True), "volume fraction (optional)"),
        "gamma_design": Key("float", check=positive, doc="design shear-strain amplitude"),
        "calibration": Key("str", "emt", one_of("emt", "dem"),
                           "emt (effective-medium law, paper constants, instant) | dem (a DEM campaign at P over "
                           "the scene's strain range, cached: minutes the first time)"),
        "dem_n": Key("int", 250, at_least(8), "calibration = dem: grains per packing (default 250)"),
        "dem_seeds": Key("int", 2, at_least(1), "calibration = dem: packings, their scatter is the uncertainty "
                         "(default 2)"),
        "dem_cycles": Key("int", 3, at_least(2), "calibration = dem: shear cycles per run (default 3)"),
        "dem_radius": Key("float", 0.5e-3, positive, "calibration = dem: mean grain radius, m (default 0.5e-3)"),
        "dem_polydispersity": Key("float", 0.2, in_range(0.0, 1.0, hi_open=True),
                                  "calibration = dem: radii uniform in radius (1 +- this) (default 0.2)"),
        "dem_gamma_range": Key("floats", None, _gamma_range_check,
                               "calibration = dem: [min, max] core strain amplitude to calibrate over (default: "
                               "from an effective-medium pre-pass of the analysis)"),
        "dem_cache": Key("str", None, doc="calibration = dem: cache folder of campaigns (default $BEAMDAMP_CACHE "
                         "or ~/.cache/beamdamp)"),
        "dem_workers": Key("int", None, at_least(1), "calibration = dem: dask workers (default: the cores)"),
        "K": Key("float", None, positive, "bulk modulus of the layer, Pa (model.kind = plane2d; default: the "
                 "effective-medium K_EMT)"),
    },
    build_granular,
    "granular core, law predicted by effective-medium theory (core only)",
)
register_law_model("iwan", "constitutive.masing:MasingLaw", "granular core, Masing/Iwan law (parallel Jenkins elements)")
