"""The ``plane2d`` model kind of a scene: ``[model] kind = "plane2d"`` builds a ``Plane2D``.

Scene keys (``[model]``): ``plane`` = "stress" (default: a narrow beam, sigma_yy = 0) or "strain"
(a wide plate), ``elements`` along x (default 100) and ``layer_elements`` = [bottom, core, top]
(default [2, 4, 2]): the defaults of docs/plane2d.md's convergence study (f and eta within 0.07 % of
the exact strip on the lowest 10 modes of a thick and a thin sandwich, L = 0.2 m).

Layers (SI): faces isotropic elastic, G_f = E/2(1 + nu) from the face material's E and nu (nu =
E/2G - 1 when it gives E and G); the core elastic or viscoelastic, G* = G(1 + i eta) (the law's
``complex_modulus(0)``) with a constant Poisson's ratio ``materials.NAME.nu`` (required here).
A granular (amplitude-dependent: Dahl-family or Masing/Iwan) core: the law at its small-amplitude modulus G_T
with the bulk modulus K (``materials.NAME.K``, Pa; for ``model = "granular"`` the effective-medium
K_EMT by default) for the modes, nu = (3K - 2G_T)/2(3K + G_T), and with ``analysis.amplitudes``
the equivalent-linear curves of ``beamdamp.plane2d.granular`` (``pressure_coupling`` = false: p =
P0 at every point). Analyses: ``modal``, ``frf`` (a direct complex solve per frequency; a
granular core's at the force ``analysis.force``, equivalent-linear:
``GranularCore2D.harmonic_response``, with ``transient_check`` on the time-domain core) and
``transient`` for elastic and granular cores (``beamdamp.plane2d.transient``, either plane, with or
without ``pressure_coupling``). Refused in one line: another core law, another analysis, and the
beam1d-only modal option ``mse``.

Example (TOML)::

    [materials.foam]
    model = "viscoelastic"
    G = 0.2e6
    eta = 0.3
    nu = 0.45
    density = 1000
    [model]
    kind = "plane2d"
    plane = "stress"
"""

from __future__ import annotations

from beamdamp.plane2d.exact import PLANES, Layer
from beamdamp.plane2d.model import (DEFAULT_CORE_ELEMENTS, DEFAULT_ELEMENTS, DEFAULT_LAYER_ELEMENTS,
                                    NU_MAX_PLANE_STRAIN, Plane2D)
from beamdamp.scene import Key, _elements_check, _material_path, one_of, register_model

DEFAULT_SCENE_LAYER_ELEMENTS = [DEFAULT_LAYER_ELEMENTS, DEFAULT_CORE_ELEMENTS, DEFAULT_LAYER_ELEMENTS]
ANALYSES = ("modal", "frf", "transient")
LINEAR_CORES = ("elastic", "viscoelastic")


def _layer_elements_check(value) -> str | None:
    ok = (isinstance(value, list) and len(value) == 3
          and all(isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= 1000 for n in value))
    return None if ok else "must be a list of three integers in [1, 1000]: [bottom, core, top]"


def _poisson(material, path: str, role: str) -> float:
    nu = (material.params or {}).get("nu")
    if nu is None and role == "face" and material.E is not None and (material.params or {}).get("G"):
        nu = material.E / (2.0 * material.params["G"]) - 1.0           # E and G given
    if nu is None:
        how = " (an elastic material: give E and nu instead of G)" if material.model == "elastic" else ""
        raise ValueError(f"{path}.nu is required by model.kind = \"plane2d\" (Poisson's ratio of the {role}, "
                         f"in (-1, 0.5); constant){how}")
    return float(nu)


def core_bulk_modulus(scene, required_by: str = 'model.kind = "plane2d"') -> float:
    """Bulk modulus K (Pa) of a granular core: ``materials.NAME.K``, else the effective-medium
    K_EMT of a ``granular`` core's prediction; a ValueError naming the key (and ``required_by``) otherwise."""
    params = scene.core.params or {}
    K = params.get("K")
    if K is None:
        K = (params.get("prediction") or {}).get("K_EMT")
    if K is None:
        raise ValueError(f"materials.{scene.layers['core'].material}.K is required by {required_by} for a "
                         f"{scene.core.model!r} core (bulk modulus of the granular layer, Pa > 0)")
    return float(K)


def plane2d_layers(scene) -> list[Layer]:
    """[bottom, core, top] ``Layer`` of ``scene`` (module docstring for what each takes)."""
    from beamdamp.nonlinear.fidelity import is_nonlinear
    from beamdamp.nonlinear.transient import small_amplitude_modulus

    tables = {which: scene.raw.get("layers", {}).get(which, {}) for which in ("bottom", "core", "top")}
    core_path = _material_path(scene.layers, "core", tables)
    # amplitude-dependent laws (the Dahl family, Masing/Iwan): the materials that take a bulk modulus K
    granular = is_nonlinear(scene.core.law)
    if scene.core.model not in LINEAR_CORES and not granular:
        raise ValueError(f"{core_path}: plane2d supports elastic, viscoelastic and granular (Dahl-family or "
                         f"Masing/Iwan) cores (model = {scene.core.model!r}: beam1d)")
    layers = []
    for which in ("bottom", "core", "top"):
        material, path = scene.materials[scene.layers[which].material], _material_path(scene.layers, which, tables)
        h = scene.layers[which].thickness
        if which == "core" and granular:        # small-amplitude modulus G_T with the bulk modulus K
            G, K = float(small_amplitude_modulus(scene.core.law, 1)[0]), core_bulk_modulus(scene)
            layers.append(Layer(h, G, (3 * K - 2 * G) / (2 * (3 * K + G)), material.density))
        elif which == "core":
            G = complex(scene.core.law.complex_modulus(0.0))
            layers.append(Layer(h, G if G.imag else G.real, _poisson(material, path, "core"), material.density))
        else:
            layers.append(Layer.from_E(h, E=material.E, nu=_poisson(material, path, "face"),
                                       density=material.density))
    return layers


def build_plane2d(scene) -> Plane2D:
    """The ``plane2d`` model of ``scene``: ``Plane2D`` with the scene's geometry, support, layers
    (``plane2d_layers``), ``plane``, ``elements`` and ``layer_elements``."""
    analysis = scene.analysis
    if analysis["type"] not in ANALYSES:
        raise ValueError(f"analysis.type = {analysis['type']!r}: model.kind = \"plane2d\" supports "
                         f"{', '.join(map(repr, ANALYSES))} for now; use beam1d")
    if analysis.get("mse"):
        raise ValueError("analysis.mse: beam1d only for now (plane2d gives the complex modes themselves)")
    model = scene.model
    layers = plane2d_layers(scene)
    tables = {which: scene.raw.get("layers", {}).get(which, {}) for which in ("bottom", "core", "top")}
    for which, layer in zip(("bottom", "core", "top"), layers):
        if model["plane"] == "strain" and layer.nu > NU_MAX_PLANE_STRAIN:
            raise ValueError(f"{_material_path(scene.layers, which, tables)}.nu = {layer.nu:g} must be <= "
                             f"{NU_MAX_PLANE_STRAIN} with model.plane = \"strain\": the displacement element locks "
                             "volumetrically as nu -> 0.5 (docs/plane2d.md, Limits); plane stress does not lock")
    return Plane2D(length=scene.beam["length"], width=scene.beam["width"], layers=layers,
                   support=scene.beam["support"], plane=model["plane"], n_elements=model["elements"],
                   layer_elements=model["layer_elements"], core=1)


register_model(
    "plane2d",
    {
        "plane": Key("str", "stress", one_of(*PLANES), "stress (narrow beam, default) or strain (wide plate)"),
        "elements": Key("int", DEFAULT_ELEMENTS, _elements_check, "biquadratic elements along the length"),
        "layer_elements": Key("any", DEFAULT_SCENE_LAYER_ELEMENTS, _layer_elements_check,
                              "elements through [bottom, core, top]"),
        "pressure_coupling": Key("bool", False, doc="granular core: the law's pressure follows the local volumetric "
                                 "strain, p = P0 - K tr eps (default false: p = P0)"),
    },
    build_plane2d,
    "plane x-z section, every layer meshed through its thickness (9-node quadrilaterals, scikit-fem)",
)
