"""Scenes: the TOML description of a sandwich-beam job, validated with messages naming the key path.

A scene (``format = 1``) holds the beam geometry and support, the three layers, the materials, the
model and the analysis (docs/beam.md has the full reference)::

    format = 1
    name = "aluminium-elastomer-ss"
    [beam]      length = 0.3, width = 0.02, support = "simply-supported"     (m)
    [layers.bottom] / [layers.core] / [layers.top]   thickness (m), material (name or inline table)
    [materials.NAME]   model = "elastic" | "viscoelastic" | ...  + that model's keys
    [model]     kind = "beam1d", elements = 80
    [analysis]  type = "modal" | "frf" | ...  + that analysis's keys
    [output]    vtk = true, plots = true

Three registries make the schema extensible without editing this file's logic: material models
(``register_material_model``), model kinds (``register_model``) and analyses (``register_analysis``,
``add_analysis_keys``). Each entry declares its keys (``Key``); ``scene_from_dict`` checks every
table against them. Modules that register entries are listed in ``PLUGIN_MODULES`` and imported on
first use.

Example::

    scene = load_scene("examples/ss_benchmark.toml")
    scene.analysis["modes"]            # -> 6
"""

from __future__ import annotations

import importlib
import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

FORMAT = 1

# Modules whose import registers material models, model kinds and analyses.
PLUGIN_MODULES: list[str] = [
    "beamdamp.materials",
    "beamdamp.analyses.modal",
    "beamdamp.analyses.frf",
    "beamdamp.nonlinear.materials",
    "beamdamp.nonlinear.transient",
    "beamdamp.nonlinear.analyses",
    "beamdamp.plane2d.scene",
    "beamdamp.plane2d.auto",
]

REQUIRED = object()


# ------------------------------------------------------------------------------ keys
@dataclass(frozen=True)
class Key:
    """One key of a scene table: ``kind`` in {"float", "int", "str", "bool", "floats"} (a list of
    numbers), ``default`` (``REQUIRED`` when it must be given, ``None`` when optional without a
    default), ``check(value) -> message or None`` (e.g. ``positive``), ``doc`` one line with units."""

    kind: str
    default: Any = REQUIRED
    check: Callable[[Any], str | None] | None = None
    doc: str = ""


def positive(value) -> str | None:
    values = value if isinstance(value, list) else [value]
    return None if all(v > 0 for v in values) else "must be > 0"


def nonnegative(value) -> str | None:
    values = value if isinstance(value, list) else [value]
    return None if all(v >= 0 for v in values) else "must be >= 0"


def at_least(bound: float) -> Callable[[Any], str | None]:
    return lambda value: None if value >= bound else f"must be >= {bound}"


def in_range(lo: float, hi: float, lo_open: bool = False, hi_open: bool = False):
    def check(value):
        ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
        return None if ok else f"must be in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"

    return check


def one_of(*choices: str) -> Callable[[Any], str | None]:
    return lambda value: None if value in choices else f"must be one of {', '.join(map(repr, choices))}"


def _coerce(value, key: Key, where: str):
    def bad(expected):
        return ValueError(f"{where} must be {expected} (got {value!r})")

    if key.kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise bad("a finite number")
        return float(value)
    if key.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
        return value
    if key.kind == "str":
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if key.kind == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if key.kind == "floats":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value]
        if not isinstance(value, list) or not value or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value
        ):
            raise bad("a non-empty list of finite numbers")
        return [float(v) for v in value]
    if key.kind == "any":
        return value
    raise AssertionError(f"unknown key kind {key.kind}")


def check_table(table: Any, keys: dict[str, Key], path: str) -> dict[str, Any]:
    """Validate ``table`` against ``keys``: unknown keys, missing required keys, wrong types and
    failed checks raise ValueError naming ``path.key``; returns the table with defaults filled in."""
    if not isinstance(table, dict):
        raise ValueError(f"{path or 'scene'} must be a table (got {table!r})")
    unknown = sorted(set(table) - set(keys))
    if unknown:
        allowed = ", ".join(sorted(keys)) or "none"
        where = f"{path}.{unknown[0]}" if path else unknown[0]
        raise ValueError(f"{where} is not a known key (allowed: {allowed})")
    out: dict[str, Any] = {}
    for name, key in keys.items():
        where = f"{path}.{name}" if path else name
        if name not in table:
            if key.default is REQUIRED:
                raise ValueError(f"{where} is required ({key.doc})" if key.doc else f"{where} is required")
            out[name] = key.default
            continue
        value = _coerce(table[name], key, where)
        if key.check is not None:
            message = key.check(value)
            if message:
                raise ValueError(f"{where} {message} (got {table[name]!r})")
        out[name] = value
    return out


# ------------------------------------------------------------------------ registries
@dataclass(frozen=True)
class MaterialModel:
    """``build(params, path, base_dir) -> Material``; ``params`` already checked against ``keys``
    (the key ``model`` excluded); ``path`` is the key path of the table (for error messages).
    ``keys`` may be a function returning them, called when a scene uses the model (a law's own
    declaration, imported only then: ``beamdamp.materials.register_law_model``)."""

    keys: dict[str, Key] | Callable[[], dict[str, Key]]
    build: Callable[..., Any]
    doc: str = ""


@dataclass(frozen=True)
class ModelKind:
    """``build(scene) -> beam`` (a ``beamdamp.model.BeamModel``); ``keys`` of the ``[model]`` table
    besides ``kind``; ``choose(scene) -> (scene, record, warnings)`` for a kind that picks another
    (``auto``): the scene with the chosen kind's ``[model]`` table, what was chosen and why."""

    keys: dict[str, Key]
    build: Callable[..., Any]
    doc: str = ""
    choose: Callable[..., Any] | None = None


@dataclass
class Analysis:
    """``run(scene, beam, outdir) -> dict`` (the analysis part of summary.json); ``keys`` of the
    ``[analysis]`` table besides ``type``. Mutable so that other modules can add keys."""

    keys: dict[str, Key]
    run: Callable[..., dict]
    doc: str = ""


MATERIAL_MODELS: dict[str, MaterialModel] = {}
MODELS: dict[str, ModelKind] = {}
ANALYSES: dict[str, Analysis] = {}


def register_material_model(name: str, keys: dict[str, Key], build, doc: str = "") -> None:
    MATERIAL_MODELS[name] = MaterialModel(keys, build, doc)


def register_model(name: str, keys: dict[str, Key], build, doc: str = "", choose=None) -> None:
    MODELS[name] = ModelKind(keys, build, doc, choose)


def register_analysis(name: str, keys: dict[str, Key], run, doc: str = "") -> None:
    ANALYSES[name] = Analysis(dict(keys), run, doc)


def add_analysis_keys(name: str, keys: dict[str, Key]) -> None:
    """Add keys to a registered analysis (e.g. ``amplitudes`` to ``modal``)."""
    load_plugins()
    ANALYSES[name].keys.update(keys)


_loaded: set[str] = set()


def load_plugins() -> None:
    for module in list(PLUGIN_MODULES):
        if module not in _loaded:
            _loaded.add(module)
            importlib.import_module(module)


# ----------------------------------------------------------------------------- scene
@dataclass
class Layer:
    thickness: float  # m
    material: str  # key into Scene.materials


@dataclass
class Scene:
    """A validated scene: every table checked, defaults filled in, materials built (SI units).

    ``materials`` maps names to ``beamdamp.materials.Material``; ``model`` and ``analysis`` are
    the checked tables (with ``kind`` / ``type``); ``source`` the TOML file, if any."""

    name: str
    beam: dict[str, Any]
    layers: dict[str, Layer]
    materials: dict[str, Any]
    model: dict[str, Any]
    analysis: dict[str, Any]
    output: dict[str, Any]
    description: str = ""
    source: Path | None = None
    raw: dict[str, Any] = field(default_factory=dict)

    @property
    def core(self):
        return self.materials[self.layers["core"].material]

    def face(self, which: str):
        return self.materials[self.layers[which].material]


SUPPORT_NAMES = ("cantilever", "simply-supported", "clamped-clamped", "free-free")

TOP_KEYS = {
    "format": Key("int", doc="scene format version, 1"),
    "name": Key("str", doc="name of the scene, copied into summary.json"),
    "description": Key("str", ""),
    "beam": Key("any"),
    "layers": Key("any"),
    "materials": Key("any", {}),
    "model": Key("any", {}),
    "analysis": Key("any"),
    "output": Key("any", {}),
}
# Outside these scales the beam's matrices over- or underflow in double precision (stiffness terms go
# like E b h^3 / L^3): the factorisations turn singular. Both are far beyond any laboratory beam.
SIZE_RANGE_M = (1e-6, 1e3)
FACE_E_RANGE_PA = (1e3, 1e13)
CORE_G_MAX_PA = 1e15          # the rigid-core limit is reached long before (no locking at 1e15)
DENSITY_RANGE = (1e-3, 1e5)   # kg/m^3, or exactly 0 (a massless layer)


def size_in_range(value) -> str | None:
    lo, hi = SIZE_RANGE_M
    if value <= 0:
        return "must be > 0"
    return None if lo <= value <= hi else (f"must be in [{lo:g}, {hi:g}] m (outside, the beam's matrices "
                                           "are singular in double precision)")


BEAM_KEYS = {
    "length": Key("float", check=size_in_range, doc="m"),
    "width": Key("float", check=size_in_range, doc="m"),
    "support": Key("str", check=one_of(*SUPPORT_NAMES), doc="cantilever: clamped at x = 0"),
}
LAYER_KEYS = {
    "thickness": Key("float", check=size_in_range, doc="m"),
    "material": Key("any", doc="name of a [materials.NAME] table, or an inline table"),
}
OUTPUT_KEYS = {
    "vtk": Key("bool", True, doc="write .vtu/.pvd of the three-layer section"),
    "plots": Key("bool", True, doc="write PNG plots"),
}


def build_material(table: Any, path: str, base_dir: Path | None = None):
    """Check a material table against its model's keys and build it."""
    load_plugins()
    if not isinstance(table, dict):
        raise ValueError(f"{path} must be a table (got {table!r})")
    model = table.get("model")
    if not isinstance(model, str) or model not in MATERIAL_MODELS:
        allowed = ", ".join(map(repr, sorted(MATERIAL_MODELS)))
        raise ValueError(f"{path}.model must be one of {allowed} (got {model!r})")
    spec = MATERIAL_MODELS[model]
    keys = spec.keys() if callable(spec.keys) else spec.keys
    params = check_table({k: v for k, v in table.items() if k != "model"}, keys, path)
    return spec.build(params, path=path, base_dir=base_dir)


def _dispatch_table(table: Any, path: str, selector: str, registry: dict, default=None) -> dict:
    if not isinstance(table, dict):
        raise ValueError(f"{path} must be a table (got {table!r})")
    choice = table.get(selector, default)
    if not isinstance(choice, str) or choice not in registry:
        allowed = ", ".join(map(repr, sorted(registry)))
        raise ValueError(f"{path}.{selector} must be one of {allowed} (got {choice!r})")
    params = check_table({k: v for k, v in table.items() if k != selector}, registry[choice].keys, path)
    return {selector: choice, **params}


def scene_from_dict(data: dict, base_dir: str | Path | None = None, source: Path | None = None) -> Scene:
    """Validate a scene given as a dict (the parsed TOML) and build its materials.

    ``base_dir`` resolves relative file names (material files); defaults to the current folder."""
    load_plugins()
    if isinstance(data, dict) and isinstance(data.get("format"), str) and "law" in data:
        where = f"{source}: " if source is not None else ""
        raise ValueError(
            f"{where}this is a material file (format = {data['format']!r}), not a scene: use it as the "
            'core of a scene, [materials.NAME] model = "file", file = "..." '
            "(examples/granular_material_file.toml)")
    top = check_table(data, TOP_KEYS, "")
    if top["format"] != FORMAT:
        raise ValueError(f"format must be {FORMAT} (got {top['format']}): this beamdamp reads scene format {FORMAT}")
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    beam = check_table(top["beam"], BEAM_KEYS, "beam")

    if not isinstance(top["materials"], dict):
        raise ValueError(f"materials must be a table (got {top['materials']!r})")
    materials = {
        name: build_material(table, f"materials.{name}", base) for name, table in top["materials"].items()
    }
    if not isinstance(top["layers"], dict):
        raise ValueError(f"layers must be a table (got {top['layers']!r})")
    layer_tables = check_table(
        top["layers"], {k: Key("any") for k in ("bottom", "core", "top")}, "layers"
    )
    layers = {}
    for which, table in layer_tables.items():
        path = f"layers.{which}"
        params = check_table(table, LAYER_KEYS, path)
        material = params["material"]
        if isinstance(material, dict):
            name = f"{which} (inline)"
            materials[name] = build_material(material, f"{path}.material", base)
            material = name
        elif not isinstance(material, str):
            raise ValueError(f"{path}.material must be a material name or a table (got {material!r})")
        elif material not in materials:
            known = ", ".join(map(repr, sorted(materials))) or "none defined"
            raise ValueError(f"{path}.material {material!r} is not defined under [materials] (known: {known})")
        if which != "core" and getattr(materials[material], "E", None) is None:
            raise ValueError(
                f"{path}.material {material!r} cannot be a face: faces need an elastic material with E"
            )
        layers[which] = Layer(params["thickness"], material)
    _check_scales(layers, materials, layer_tables)

    model = _dispatch_table(top["model"], "model", "kind", MODELS, default="beam1d")
    analysis = _dispatch_table(top["analysis"], "analysis", "type", ANALYSES)
    _check_deflections(analysis, beam["length"])
    output = check_table(top["output"], OUTPUT_KEYS, "output")
    return Scene(
        name=top["name"], beam=beam, layers=layers, materials=materials, model=model,
        analysis=analysis, output=output, description=top["description"], source=source, raw=data,
    )


def _material_path(layers: dict, which: str, tables: dict) -> str:
    """Key path of a layer's material (for messages): materials.NAME, or layers.WHICH.material."""
    name = layers[which].material
    return f"layers.{which}.material" if isinstance(tables[which].get("material"), dict) else f"materials.{name}"


def _check_scales(layers: dict, materials: dict, tables: dict) -> None:
    """Refuse moduli that make the beam singular in double precision and a beam without mass."""
    lo, hi = FACE_E_RANGE_PA
    for which in ("bottom", "top"):
        E = materials[layers[which].material].E
        if not lo <= E <= hi:
            raise ValueError(f"{_material_path(layers, which, tables)}.E = {E:g} Pa must be in [{lo:g}, {hi:g}] Pa "
                             "for a face (outside, the beam's matrices are singular in double precision)")
    law = materials[layers["core"].material].law
    G = getattr(law, "G_T", None)
    G = getattr(law, "G", None) if G is None else G
    if isinstance(G, (int, float)) and abs(G) > CORE_G_MAX_PA:
        raise ValueError(f"{_material_path(layers, 'core', tables)}: core shear modulus {G:g} Pa must be <= "
                         f"{CORE_G_MAX_PA:g} Pa (the rigid-core limit is reached long before)")
    for which, layer in layers.items():
        rho = materials[layer.material].density
        if rho != 0 and not DENSITY_RANGE[0] <= rho <= DENSITY_RANGE[1]:
            raise ValueError(f"{_material_path(layers, which, tables)}.density = {rho:g} kg/m^3 must be 0 or in "
                             f"[{DENSITY_RANGE[0]:g}, {DENSITY_RANGE[1]:g}] kg/m^3 (outside, the mass matrix is "
                             "singular in double precision)")
    if all(materials[layer.material].density * layer.thickness == 0 for layer in layers.values()):
        raise ValueError("materials: the density of every layer is 0, so the beam has no mass: give the faces' "
                         "(or the core's) density, kg/m^3")


def _check_deflections(analysis: dict, length: float) -> None:
    """Refuse a deflection amplitude (m) larger than the beam itself: no beam theory covers it (and
    the law's strains overflow). Warnings for the range between ~10 % of the length and this come
    from the beam (``deflection_warnings``)."""
    excitation = analysis.get("excitation")
    asked = [("analysis.amplitudes", a) for a in analysis.get("amplitudes") or []]
    asked.append(("analysis.target_amplitude", analysis.get("target_amplitude")))
    if isinstance(excitation, dict) and excitation.get("kind") == "initial-deflection":
        asked.append(("analysis.excitation.amplitude", excitation.get("amplitude")))
    for key, value in asked:
        if isinstance(value, (int, float)) and value > length:
            raise ValueError(f"{key} = {value:g} m exceeds the beam length {length:g} m: a deflection larger than "
                             "the beam (small-deflection theory ends near 10 % of the length)")


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene TOML file (relative material files resolve next to it)."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(21, "the scene must be a TOML file, not a folder", str(path))
    with path.open("rb") as handle:
        try:
            data = tomllib.load(handle)
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
            raise ValueError(f"{path}: not valid TOML ({error})") from None
    return scene_from_dict(data, base_dir=path.parent, source=path)


def as_scene(scene: Scene | dict | str | Path) -> Scene:
    """A Scene from a Scene, a dict (parsed TOML) or a path."""
    if isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict):
        return scene_from_dict(scene)
    if not isinstance(scene, (str, Path)):
        raise ValueError(f"scene must be a Scene, a dict of TOML tables or a file path (got {type(scene).__name__})")
    return load_scene(scene)


# ------------------------------------------------------------------------ beam1d model
def build_beam1d(scene: Scene):
    """The ``beam1d`` model: ``Beam1D`` from the scene's geometry, faces and core density."""
    from beamdamp.beam1d import Beam1D

    bottom, top = scene.face("bottom"), scene.face("top")
    return Beam1D(
        length=scene.beam["length"], width=scene.beam["width"],
        h_bottom=scene.layers["bottom"].thickness, h_core=scene.layers["core"].thickness,
        h_top=scene.layers["top"].thickness, E_bottom=bottom.E, E_top=top.E,
        rho_bottom=bottom.density, rho_core=scene.core.density, rho_top=top.density,
        support=scene.beam["support"], n_elements=scene.model["elements"],
        rotary_inertia=scene.model["rotary_inertia"],
    )


# an allocation guard checked before anything is built (1e9 elements took > 20 GB before failing);
# round-off limits the useful mesh far below this (beamdamp.analyses.modal.check_roundoff)
MAX_ELEMENTS = 100_000


def _elements_check(value) -> str | None:
    if value < 1:
        return "must be >= 1"
    return None if value <= MAX_ELEMENTS else (f"must be <= {MAX_ELEMENTS} (memory grows with it, and round-off "
                                               "limits a useful mesh to a few thousand elements)")


from beamdamp.nonlinear.fidelity import FIDELITIES  # noqa: E402  (the models a scene may ask for)

register_model(
    "beam1d",
    {
        "elements": Key("int", 80, _elements_check, "number of beam elements along the length"),
        "rotary_inertia": Key("bool", False, doc="include the faces' rotary inertia"),
        "plane": Key("str", "stress", one_of("stress", "strain"),
                     "stress (narrow beam, sigma_yy = 0) | strain (wide plate, eps_yy = 0): the core's lateral "
                     "condition for a pressure-coupled core (docs/theory-law.md, Sec. 12)"),
        "pressure_coupling": Key("bool", False, doc="granular (Dahl-law) core: the friction limit at the core's "
                                 "local mean stress P0 - K_1 eps_xx, moved by the faces' axial strain "
                                 "(equivalent-linear modal curves; K: materials.NAME.K or K_EMT)"),
        "fidelity": Key("str", "auto", one_of(*FIDELITIES),
                        "auto | linear | equivalent-linear | transient (nonlinear cores; beamdamp.nonlinear."
                        "fidelity, docs/granular-core.md)"),
    },
    build_beam1d,
    "layerwise Mead–Markus 1D beam: Hermite w, quadratic face u, 3 core Gauss points per element",
)
