"""Material models of the scene's ``[materials.NAME]`` tables (SI units).

A built ``Material`` carries the core shear law (a ``constitutive`` law object: its
``complex_modulus(gamma_a)`` gives the core's complex shear modulus G' + iG'' in Pa), the density
(kg/m^3) and, for materials that can be faces, Young's modulus E (Pa).

Models registered here (others register theirs with ``beamdamp.scene.register_material_model``):

- ``elastic``: ``G`` (Pa), or ``E`` and ``nu`` (then G = E / (2 (1 + nu))); ``E`` also makes it
  usable as a face; ``density``. Law: ``constitutive.LinearElastic(G)``.
- ``viscoelastic``: constant complex shear modulus G* = G (1 + i eta): ``G`` (Pa), ``eta`` (loss
  factor, >= 0), ``density``, ``nu`` (Poisson's ratio, constant; required by ``plane2d``). Law: ``constitutive.Viscoelastic(G, eta)``. Core only.

Example::

    from beamdamp.scene import build_material
    core = build_material({"model": "viscoelastic", "G": 1e6, "eta": 0.5, "density": 1000},
                          "materials.core")
    core.law.complex_modulus(0.0)     # -> (1e6+5e5j)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from beamdamp.scene import REQUIRED, Key, in_range, nonnegative, positive, register_material_model


@dataclass
class Material:
    """A built material: ``model`` name, shear ``law`` (constitutive object or None), ``density``
    (kg/m^3), Young's modulus ``E`` (Pa, None if it cannot be a face), the checked ``params``."""

    model: str
    law: Any
    density: float
    E: float | None = None
    params: dict[str, Any] = field(default_factory=dict)


def describe_law(law) -> dict:
    """The core law's class, parameters and derived moduli (summary.json ``law``, every analysis):
    the law's own ``parameters()`` (constitutive.laws)."""
    return law.parameters()


def register_law_model(name: str, law: str, doc: str) -> None:
    """Register the scene material model ``name`` whose core law is the class ``law``
    ("module:Class", imported when a scene first uses the model).

    The class declares its parameters in ``PARAMETERS`` (name -> one line with units and range)
    as dataclass fields (kind and default from the field); it checks their ranges itself, and a
    ValueError it raises becomes one line naming the key path. The model adds ``density``
    (kg/m^3) and the optional bulk modulus ``K`` (Pa) that ``model.kind = "plane2d"`` needs.
    Example (``beamdamp.nonlinear.materials``)::

        register_law_model("iwan", "constitutive.masing:MasingLaw", "granular core, Masing/Iwan law")
    """
    import dataclasses
    import importlib

    def law_class():
        module, cls = law.split(":")
        return getattr(importlib.import_module(module), cls)

    def keys() -> dict[str, Key]:
        cls = law_class()
        fields = {f.name: f for f in dataclasses.fields(cls)}
        out = {}
        for key, text in cls.PARAMETERS.items():
            f = fields[key]
            default = f.default if f.default is not dataclasses.MISSING else REQUIRED
            # "float | None": an optional number whose None the law itself resolves
            out[key] = Key(str(f.type).removesuffix(" | None"), default, doc=text)
        return out | {"density": Key("float", check=nonnegative, doc="bulk density phi rho_p, kg/m^3"),
                      "K": Key("float", None, positive, "bulk modulus of the layer, Pa (model.kind = plane2d)")}

    def build(params: dict, path: str, base_dir=None) -> Material:
        cls = law_class()
        values = {k: params[k] for k in cls.PARAMETERS}
        try:
            built = cls(**values)
        except ValueError as error:
            named = str(error).split(" ")[0] in values
            raise ValueError(f"{path}{'.' if named else ': '}{error}") from None
        return Material(name, built, params["density"], None, {**params, "law": describe_law(built)})

    register_material_model(name, keys, build, doc)


def build_elastic(params: dict, path: str, base_dir=None) -> Material:
    """Elastic material: G, or E and nu (G = E / (2(1 + nu)))."""
    from constitutive import LinearElastic

    E, nu, G = params["E"], params["nu"], params["G"]
    if G is not None and nu is not None:
        raise ValueError(f"{path}: give G or nu, not both (G = E / (2 (1 + nu)))")
    if G is None:
        if E is None or nu is None:
            raise ValueError(f"{path}: give G (Pa), or E (Pa) and nu")
        G = E / (2.0 * (1.0 + nu))
    return Material("elastic", LinearElastic(G), params["density"], E, params)


def build_viscoelastic(params: dict, path: str, base_dir=None) -> Material:
    """Constant complex shear modulus G (1 + i eta)."""
    from constitutive import Viscoelastic

    return Material("viscoelastic", Viscoelastic(params["G"], params["eta"]), params["density"], None, params)


register_material_model(
    "elastic",
    {
        "E": Key("float", None, positive, "Young's modulus, Pa (needed for a face)"),
        "nu": Key("float", None, in_range(-1.0, 0.5, lo_open=True, hi_open=True), "Poisson's ratio"),
        "G": Key("float", None, positive, "shear modulus, Pa"),
        "density": Key("float", check=nonnegative, doc="kg/m^3"),
    },
    build_elastic,
    "linear elastic: G, or E and nu; E makes it usable as a face",
)
register_material_model(
    "viscoelastic",
    {
        "G": Key("float", check=positive, doc="storage shear modulus G', Pa"),
        "eta": Key("float", check=nonnegative, doc="loss factor G''/G'"),
        "nu": Key("float", None, in_range(-1.0, 0.5, lo_open=True, hi_open=True),
                  "Poisson's ratio, constant (required by model.kind = \"plane2d\")"),
        "density": Key("float", check=nonnegative, doc="kg/m^3"),
    },
    build_viscoelastic,
    "constant complex shear modulus G (1 + i eta), core only",
)
