"""Both model kinds implement beamdamp.model.BeamModel, and the runner refuses a kind that does not."""

import pytest

from beamdamp.beam1d import Beam1D
from beamdamp.model import BeamModel
from beamdamp.plane2d.exact import Layer
from beamdamp.plane2d.model import Plane2D


def _beam1d():
    return Beam1D(length=0.2, width=0.01, h_bottom=1e-3, h_core=1e-3, h_top=1e-3, E_bottom=70e9, E_top=70e9,
                  rho_bottom=2700, rho_core=1000, rho_top=2700, support="simply-supported", n_elements=10)


def _plane2d():
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    return Plane2D(length=0.2, width=0.01, layers=[al, Layer(1e-3, 1e6, 0.4, 1000), al],
                   support="simply-supported", n_elements=10, layer_elements=1)


@pytest.mark.parametrize("build, kind", [(_beam1d, "beam1d"), (_plane2d, "plane2d")])
def test_models_are_beam_models(build, kind):
    model = build()
    assert isinstance(model, BeamModel) and model.model_kind == kind
    modes = model.solve_modes(1e6, 2)
    assert modes.frequency_hz.size == 2 and modes.frequency_hz[0] > 0
    assert model.summary_model()["support"] == "simply-supported" and "dofs" in model.description()
    shape = model.normalise_shape(modes.vectors[:, 0])
    assert abs(abs(model.expand(shape)).max() - 1) < 1e-12 if kind == "plane2d" else True
    assert model.rigid_description != "none"           # simply supported: the axial translation


def test_runner_refuses_a_model_without_the_protocol(monkeypatch):
    import beamdamp.scene as scene_module
    from beamdamp.runner import run

    class Partial:          # a model kind that forgot solve_modes and the rest
        model_kind, length, support = "partial", 0.2, "simply-supported"

    scene_module.load_plugins()
    monkeypatch.setitem(scene_module.MODELS, "partial", scene_module.ModelKind({}, lambda scene: Partial(), "test"))
    data = {"format": 1, "name": "p", "beam": {"length": 0.2, "width": 0.01, "support": "simply-supported"},
            "materials": {"al": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700},
                          "c": {"model": "viscoelastic", "G": 1e6, "eta": 0.3, "density": 1000}},
            "layers": {"bottom": {"thickness": 1e-3, "material": "al"}, "core": {"thickness": 1e-3, "material": "c"},
                       "top": {"thickness": 1e-3, "material": "al"}},
            "model": {"kind": "partial"}, "analysis": {"type": "modal", "modes": 2}}
    with pytest.raises(TypeError, match="BeamModel"):
        run(data)
