"""Material files (``material.toml``): the calibrated law's parameters, fit quality and provenance.

Layout (format ``beamdamp-material/1``, all values SI)::

    format = "beamdamp-material/1"

    [law]
    model = "dahl"          # "dahl" | "dahl-cubic" (DahlLaw) | "dahl-pressure" (PressureDahlLaw,
                            #  keys G_E G_D mu_D P0 R n_D G_NL nonlinear_elasticity
                            #  max_threshold_change max_substeps instead of P)
    G_E = 2.3e9             # Pa
    G_D = 9.7e9             # Pa
    mu_D = 0.24             # -
    P = 9.29e8              # Pa, the confining pressure the parameters refer to
    n_D = 1.0               # -
    G_NL = 0.0              # Pa

    [fit]                   # optional: written by `beamdamp calibrate`
    rmse = 0.012            # cost C of the paper's Eq. A3_RMSE
    ...                     # stderr, correlation, cycles used, xi, Psi, G_T, metrics, warnings

    [provenance]            # optional: input file, its sha256, date, beamdamp version, command

Optional additions (written by ``constitutive.fit_amplitudes.CampaignFit.write_material``; files
without them read as before)::

    density = 4710.0        # top level: bulk density phi rho_p (kg/m^3)
    [law]                   # also model = "masing" (constitutive.masing.MasingLaw: G_max, gamma_r, a,
                            #  nodes_per_decade, node_min, node_max; optional b, G_E, gamma_E,
                            #  written only when set: a file without them is the MKZ law)
    [validity]              # gamma_min, gamma_max (strain amplitudes), pressure_min, pressure_max (Pa)
    [uncertainty]           # seed scatter per parameter (free table)
    [pressure_dependence]   # P_ref (Pa); [pressure_dependence.parameters.NAME] a, b:
                            #  NAME = a (P/P_ref)^b; the [law] table holds the law at P_ref
    [calibration]           # model choice, misfits (free table)

Example::

    from constitutive import DahlLaw, write_material, read_material
    write_material("material.toml", DahlLaw(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=929e6))
    law, info = read_material("material.toml")
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import tomli_w

from constitutive.files import write_atomic

FORMAT = "beamdamp-material/1"

# model name -> (law class name in constitutive.laws, its constructor parameters in file order)
_DAHL_KEYS = ("G_E", "G_D", "mu_D", "P", "n_D", "G_NL")
_PRESSURE_KEYS = ("G_E", "G_D", "mu_D", "P0", "R", "n_D", "G_NL", "nonlinear_elasticity",
                  "max_threshold_change", "max_substeps")
_MASING_KEYS = ("G_max", "gamma_r", "a", "nodes_per_decade", "node_min", "node_max")
_MODELS = {
    "dahl": ("DahlLaw", _DAHL_KEYS),
    "dahl-cubic": ("DahlLaw", _DAHL_KEYS),
    "dahl-pressure": ("PressureDahlLaw", _PRESSURE_KEYS),
    "masing": ("MasingLaw", _MASING_KEYS),
}
#: optional [law] keys per model with the value a file without them means (written only when set)
_OPTIONAL = {"masing": {"b": None, "G_E": 0.0, "gamma_E": math.inf}}
_BOOL_KEYS = ("nonlinear_elasticity",)
_INT_KEYS = ("max_substeps", "nodes_per_decade")
_VALIDITY_KEYS = ("gamma_min", "gamma_max", "pressure_min", "pressure_max")

__all__ = ["FORMAT", "write_material", "read_material", "law_table", "law_from_table",
           "law_at_pressure", "validity_warnings"]


class _LawClasses:
    """Law classes by name (constitutive.laws and constitutive.masing), imported on first use."""

    def __getattr__(self, name):
        from constitutive import laws, masing

        return getattr(laws, name, None) or getattr(masing, name)


def _law_classes():
    return _LawClasses()


def law_table(law, model: str | None = None) -> dict:
    """The ``[law]`` table of a law object: ``model`` and its constructor parameters (SI floats).

    ``model`` defaults to "dahl" for a DahlLaw with G_NL = 0, "dahl-cubic" for one with G_NL > 0.
    Example: ``law_table(DahlLaw(G_E=1e9, G_D=5e9, mu_D=0.3, P=1e8))["model"]`` -> ``"dahl"``
    """
    laws = _law_classes()
    if model is None:
        if isinstance(law, laws.DahlLaw):
            model = "dahl-cubic" if law.G_NL > 0.0 else "dahl"
        else:
            model = next((m for m, (cls, _) in _MODELS.items() if type(law).__name__ == cls), None)
    if model not in _MODELS:
        raise ValueError(f"model: material files hold one of {', '.join(_MODELS)}, got {model!r} ({type(law).__name__})")
    cls, names = _MODELS[model]
    if type(law).__name__ != cls:
        raise ValueError(f"model: {model!r} is stored from a {cls}, got a {type(law).__name__}")
    optional = {name: _typed(name, getattr(law, name)) for name, default in _OPTIONAL.get(model, {}).items()
                if getattr(law, name) != default}
    return {"model": model, **{name: _typed(name, getattr(law, name)) for name in names}, **optional}


def _typed(name, value):
    if name in _BOOL_KEYS:
        return bool(value)
    if name in _INT_KEYS:
        return int(value)
    return float(value)


def _plain(value):
    """Convert numpy scalars/arrays to TOML-serialisable Python values; drop None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def _finite_only(value, where="fit"):
    """TOML has no NaN-free guarantee for readers; replace non-finite floats by strings saying so."""
    if isinstance(value, dict):
        return {k: _finite_only(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_only(v, where) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def write_material(path, law, fit: dict | None = None, provenance: dict | None = None,
                   model: str | None = None, overwrite: bool = False, density: float | None = None,
                   validity: dict | None = None, uncertainty: dict | None = None,
                   pressure_dependence: dict | None = None, calibration: dict | None = None) -> Path:
    """Write a material file (format ``beamdamp-material/1``) atomically.

    ``law``: a DahlLaw, PressureDahlLaw or MasingLaw; ``fit``: the ``[fit]`` table (e.g.
    ``FitResult.fit_table()``); ``provenance``: the ``[provenance]`` table. Optional (a campaign
    fit, ``constitutive.fit_amplitudes``): ``density`` (kg/m^3, the bulk density phi rho_p),
    ``validity`` (gamma_min, gamma_max, pressure_min, pressure_max: the calibrated strain
    amplitudes and pressures), ``uncertainty`` (free table: per-parameter scatter),
    ``pressure_dependence`` ({"P_ref": Pa, "parameters": {name: {"a": .., "b": ..}}}: each named
    ``[law]`` parameter is a (P/P_ref)^b, see ``law_at_pressure``), ``calibration`` (free table).
    Raises FileExistsError when ``path`` exists and ``overwrite`` is False. Returns the path written.

    Example: ``write_material("m.toml", DahlLaw(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=929e6))``
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(17, "output exists (use --force to overwrite)", str(path))
    document = {"format": FORMAT}
    if density is not None:
        document["density"] = _check_density(density, "density")
    document["law"] = law_table(law, model)
    if validity:
        _check_validity(validity, "validity")
        document["validity"] = _plain(validity)
    if pressure_dependence:
        _check_pressure_dependence(pressure_dependence, document["law"], "pressure_dependence")
        document["pressure_dependence"] = _finite_only(_plain(pressure_dependence), "pressure_dependence")
    if uncertainty:
        document["uncertainty"] = _finite_only(_plain(uncertainty), "uncertainty")
    if fit:
        document["fit"] = _finite_only(_plain(fit))
    if calibration:
        document["calibration"] = _finite_only(_plain(calibration), "calibration")
    if provenance:
        document["provenance"] = _finite_only(_plain(provenance), "provenance")
    text = tomli_w.dumps(document)
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_atomic(path, text)      # an interrupted write never leaves half a material file


def _number(value, where) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: must be a finite number (SI), got {value!r}")
    return float(value)


def _check_density(value, where) -> float:
    v = _number(value, where)
    if v < 0.0:
        raise ValueError(f"{where}: must be >= 0 kg/m^3, got {v}")
    return v


def _check_validity(table, where) -> dict:
    """The [validity] table: gamma_min <= gamma_max (> 0), pressure_min <= pressure_max (> 0); others kept."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: must be a table")
    out = dict(table)
    for lo, hi in (("gamma_min", "gamma_max"), ("pressure_min", "pressure_max")):
        if lo in table or hi in table:
            if lo not in table or hi not in table:
                raise ValueError(f"{where}: {lo} and {hi} go together")
            a, b = _number(table[lo], f"{where}.{lo}"), _number(table[hi], f"{where}.{hi}")
            if not 0.0 < a <= b:
                raise ValueError(f"{where}: needs 0 < {lo} <= {hi}, got {a}, {b}")
            out[lo], out[hi] = a, b
    return out


def _check_pressure_dependence(table, law, where) -> dict:
    """The [pressure_dependence] table: P_ref > 0, parameters {name: {a, b}} over numeric [law] keys."""
    if not isinstance(table, dict):
        raise ValueError(f"{where}: must be a table")
    P_ref = _number(table.get("P_ref"), f"{where}.P_ref")
    if P_ref <= 0.0:
        raise ValueError(f"{where}.P_ref: must be > 0 Pa, got {P_ref}")
    params = table.get("parameters")
    if not isinstance(params, dict) or not params:
        raise ValueError(f"{where}.parameters: must be a table of {{a, b}} per law parameter")
    for name, coef in params.items():
        if name not in law or name in ("model", "P") or name in _BOOL_KEYS or name in _INT_KEYS:
            raise ValueError(f"{where}.parameters.{name}: not a numeric parameter of law model {law.get('model')!r}")
        if not isinstance(coef, dict):
            raise ValueError(f"{where}.parameters.{name}: must be a table with a and b")
        _number(coef.get("a"), f"{where}.parameters.{name}.a")
        _number(coef.get("b"), f"{where}.parameters.{name}.b")
    return table


def law_from_table(table: dict, where: str = "law"):
    """The law object of a ``[law]`` table (model + constructor parameters); ValueError naming the key."""
    model = table.get("model")
    if model not in _MODELS:
        raise ValueError(f"{where}.model: must be one of {', '.join(_MODELS)}, got {model!r}")
    cls_name, names = _MODELS[model]
    optional = tuple(n for n in _OPTIONAL.get(model, {}) if n in table)
    unknown = sorted(set(table) - set(names) - set(_OPTIONAL.get(model, {})) - {"model"})
    if unknown:
        allowed = ", ".join(names + tuple(_OPTIONAL.get(model, {})))
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)} for model {model!r} (allowed: {allowed})")
    missing = [n for n in names if n not in table]
    if missing:
        raise ValueError(f"{where}: missing key(s) {', '.join(missing)} for model {model!r}")
    names = names + optional
    for name in names:
        value = table[name]
        if name in _BOOL_KEYS:
            if not isinstance(value, bool):
                raise ValueError(f"{where}.{name}: must be true or false, got {value!r}")
        elif name in _INT_KEYS:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{where}.{name}: must be an integer, got {value!r}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"{where}.{name}: must be a number (SI), got {value!r}")
    kwargs = {n: _typed(n, table[n]) for n in names}
    if kwargs.get("nonlinear_elasticity"):
        # the law derives G_NL = R G_T / (3 P0) itself; the file's value is informative only
        stored = kwargs.pop("G_NL")
        derived = kwargs["R"] * (kwargs["G_D"] + kwargs["G_E"]) / (3.0 * kwargs["P0"]) if kwargs["P0"] > 0 else None
        if derived is not None and not math.isclose(stored, derived, rel_tol=1e-9, abs_tol=0.0):
            raise ValueError(f"{where}.G_NL: {stored!r} contradicts nonlinear_elasticity = true "
                             f"(G_NL = R G_T / 3 P0 = {derived!r})")
        kwargs["G_NL"] = 0.0
    cls = getattr(_law_classes(), cls_name)
    try:
        return cls(**kwargs)
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


def law_at_pressure(law_table_: dict, pressure_dependence: dict, P: float, validity: dict | None = None,
                    extrapolate: bool = False):
    """The law of a pressure-dependent material at the confining pressure ``P`` (Pa).

    Each parameter named in ``pressure_dependence["parameters"]`` becomes a (P/P_ref)^b; a law
    with a ``P`` parameter (the Dahl family) gets ``P`` itself; the other ``[law]`` values stay.
    Outside ``validity``'s [pressure_min, pressure_max] a ValueError naming ``P`` and the range,
    unless ``extrapolate`` (the caller then warns, see ``validity_warnings``).
    Example: ``law_at_pressure(info["law_table"], info["pressure_dependence"], 2e6, info["validity"])``.
    """
    P = _number(P, "P")
    if P <= 0.0:
        raise ValueError(f"P: must be > 0 Pa, got {P}")
    if validity and "pressure_min" in validity and not extrapolate:
        lo, hi = float(validity["pressure_min"]), float(validity["pressure_max"])
        if not lo * (1.0 - 1e-9) <= P <= hi * (1.0 + 1e-9):
            raise ValueError(f"P: {P:.6g} Pa is outside the calibrated range [{lo:.6g}, {hi:.6g}] Pa")
    table = dict(law_table_)
    P_ref = float(pressure_dependence["P_ref"])
    for name, coef in pressure_dependence["parameters"].items():
        table[name] = float(coef["a"]) * (P / P_ref) ** float(coef["b"])
    if "P" in table:
        table["P"] = P
    return law_from_table(table)


def validity_warnings(validity: dict | None, gamma_amplitudes=None, P: float | None = None,
                      what: str = "the material's calibration") -> list[str]:
    """Warnings (sentences) for core strain amplitudes or a pressure outside ``validity``.

    ``gamma_amplitudes``: strain amplitudes the analysis met (any iterable; zeros ignored);
    ``P`` (Pa). Returns [] when ``validity`` is empty or everything lies inside.
    Example: ``validity_warnings({"gamma_min": 1e-5, "gamma_max": 1e-2}, [3e-2])`` -> one warning.
    """
    if not validity:
        return []
    out = []
    if gamma_amplitudes is not None and "gamma_min" in validity:
        g = np.abs(np.asarray(list(gamma_amplitudes), dtype=float).ravel())
        g = g[np.isfinite(g) & (g > 0)]
        lo, hi = float(validity["gamma_min"]), float(validity["gamma_max"])
        if g.size and (g.min() < lo * (1 - 1e-9) or g.max() > hi * (1 + 1e-9)):
            out.append(f"core strain amplitudes {g.min():.3g}..{g.max():.3g} leave the strain range of {what}, "
                       f"gamma_m in [{lo:.3g}, {hi:.3g}] ({_decades(g.min(), g.max(), lo, hi)}): "
                       "the law is extrapolated there")
    if P is not None and "pressure_min" in validity:
        lo, hi = float(validity["pressure_min"]), float(validity["pressure_max"])
        if not lo * (1 - 1e-9) <= P <= hi * (1 + 1e-9):
            out.append(f"P = {P:.4g} Pa is outside the pressure range of {what}, "
                       f"[{lo:.4g}, {hi:.4g}] Pa ({_decades(P, P, lo, hi)}): the law is extrapolated")
    return out


def _decades(vmin, vmax, lo, hi) -> str:
    below = math.log10(lo / vmin) if vmin < lo else 0.0
    above = math.log10(vmax / hi) if vmax > hi else 0.0
    parts = ([f"{below:.2g} decade(s) below"] if below > 0 else []) + ([f"{above:.2g} decade(s) above"] if above > 0 else [])
    return ", ".join(parts) or "inside"


def read_material(path) -> tuple[object, dict]:
    """Read a material file; returns ``(law, info)``.

    ``info`` holds ``format``, ``model``, ``path``, the ``fit`` and ``provenance`` tables (empty
    dicts when absent), ``density`` (kg/m^3 or None), ``validity``, ``uncertainty``,
    ``pressure_dependence``, ``calibration`` (empty dicts when absent) and ``law_table`` (the raw
    ``[law]`` table, for ``law_at_pressure``). The law is the ``[law]`` table's (for a
    pressure-dependent material: at its P_ref). Raises FileNotFoundError, or ValueError for an
    unknown format version, an unknown model, a missing, unknown or invalid parameter (the
    message names the key).

    Example: ``law, info = read_material("material.toml"); law.G_T, info["fit"]["rmse"]``
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "no such material file", str(path))
    try:
        document = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not a valid TOML file ({error})") from None
    fmt = document.get("format")
    if fmt != FORMAT:
        raise ValueError(f"{path}: format: unknown material file format {fmt!r}; this beamdamp reads {FORMAT!r}")
    table = document.get("law")
    if not isinstance(table, dict):
        raise ValueError(f"{path}: missing [law] table")
    law = law_from_table(table, f"{path}: law")
    density = document.get("density")
    if density is not None:
        density = _check_density(density, f"{path}: density")
    validity = _check_validity(document.get("validity", {}), f"{path}: validity")
    pressure_dependence = document.get("pressure_dependence", {})
    if pressure_dependence:
        _check_pressure_dependence(pressure_dependence, table, f"{path}: pressure_dependence")
    info = {
        "format": fmt,
        "model": table["model"],
        "path": str(path),
        "fit": document.get("fit", {}),
        "provenance": document.get("provenance", {}),
        "density": density,
        "validity": validity,
        "uncertainty": document.get("uncertainty", {}),
        "pressure_dependence": pressure_dependence,
        "calibration": document.get("calibration", {}),
        "law_table": dict(table),
    }
    return law, info
