"""A Masing/Iwan core in beam scenes: ``model = "iwan"`` (and a material.toml with a masing law,
``model = "file"``), its validation, and the equivalent-linear modal path."""

import math
from pathlib import Path

import numpy as np
import pytest

import beamdamp
from beamdamp.scene import build_material
from constitutive.masing import MasingLaw
from constitutive.material import write_material

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
IWAN = {"model": "iwan", "G_max": 57e6, "gamma_r": 1e-4, "a": 0.9, "density": 1490.0}


def scene(core: dict, analysis: dict, elements: int = 8) -> dict:
    return {
        "format": 1, "name": "iwan",
        "beam": {"length": 0.3, "width": 0.03, "support": "cantilever"},
        "layers": {"bottom": {"thickness": 1e-3, "material": "al"}, "core": {"thickness": 1e-2, "material": "core"},
                   "top": {"thickness": 1e-3, "material": "al"}},
        "materials": {"al": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700}, "core": core},
        "model": {"elements": elements},
        "output": {"vtk": False, "plots": False},
        "analysis": analysis,
    }


def test_iwan_material_builds_the_masing_law_with_its_defaults():
    core = build_material(IWAN, "materials.core")
    assert core.law == MasingLaw(G_max=57e6, gamma_r=1e-4, a=0.9)
    assert core.density == 1490.0
    assert core.params["law"]["G_max"] == 57e6 and core.params["law"]["nodes_per_decade"] == 24
    fine = build_material(IWAN | {"nodes_per_decade": 48, "node_min": 1e-8, "node_max": 0.1}, "materials.core")
    assert fine.law.n_elements == 48 * 7 + 1


@pytest.mark.parametrize("change, message", [
    ({"a": 1.5}, "materials.core.a must be in (0, 1] (concave backbone), got 1.5"),
    ({"gamma_r": 0.0}, "materials.core.gamma_r (> 0) must be > 0, got 0.0"),
    ({"G_max": -1.0}, "materials.core.G_max (Pa, > 0) must be > 0, got -1.0"),
    ({"G_max": None}, "materials.core.G_max is required (small-strain shear modulus G_max, Pa (> 0))"),
    ({"nodes_per_decade": 2.5}, "materials.core.nodes_per_decade must be an integer (got 2.5)"),
    ({"node_min": 1e-2, "node_max": 1e-3}, "materials.core.node_max must be > node_min, got 0.001 <= 0.01"),
    ({"G_T": 1e7}, "materials.core.G_T is not a known key (allowed: G_E, G_max, K, a, b, density, gamma_E, "
                   "gamma_r, node_max, node_min, nodes_per_decade)"),
    ({"density": None}, "materials.core.density is required"),
])
def test_iwan_errors_are_one_line_naming_the_key_and_range(change, message):
    table = {k: v for k, v in (IWAN | change).items() if v is not None}
    with pytest.raises(ValueError) as info:
        beamdamp.run(scene(table, {"type": "modal", "modes": 1}))
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_iwan_scene_and_masing_material_file_give_the_same_curves(tmp_path):
    analysis = {"type": "modal", "modes": 1, "amplitudes": [1e-5, 3e-4]}
    direct = beamdamp.run(scene(IWAN, analysis))
    path = write_material(tmp_path / "m.toml", MasingLaw(57e6, 1e-4, 0.9), density=1490.0)
    from_file = beamdamp.run(scene({"model": "file", "file": str(path)}, analysis))
    assert direct["modes"][0]["curve"] == from_file["modes"][0]["curve"]
    assert direct["law"]["class"] == from_file["law"]["class"] == "MasingLaw"
    assert from_file["law"]["gamma_r"] == 1e-4
    # softening and more damping with amplitude, equivalent-linear at 0.3 mm
    c = direct["modes"][0]["curve"]
    assert c[1]["frequency_hz"] < c[0]["frequency_hz"] and c[1]["loss_factor"] > 10 * c[0]["loss_factor"]
    assert direct["fidelity"]["choice"] == "equivalent-linear"


def test_small_amplitude_beam_loss_factor_grows_like_amplitude_to_the_a():
    # every core point's strain is proportional to A and the Masing G''/G' ~ gamma^a at small
    # strain (tests/constitutive/test_iwan.py), so the beam's loss factor ~ A^a (Dahl: ~ A)
    amplitudes = [1e-8, 4e-8]
    for a, fidelity in ((1.0, "auto"), (0.5, "equivalent-linear")):
        table = scene(IWAN | {"a": a, "gamma_r": 1e-2}, {"type": "modal", "modes": 2, "amplitudes": amplitudes})
        table["model"]["fidelity"] = fidelity
        s = beamdamp.run(table)
        assert s["fidelity"]["choice"] == {"auto": "small-amplitude"}.get(fidelity, fidelity)
        for mode in s["modes"]:
            eta = [r["loss_factor"] for r in mode["curve"]]
            assert math.log(eta[1] / eta[0]) / math.log(4.0) == pytest.approx(a, abs=0.01)


def test_iwan_cantilever_example(tmp_path):
    s = beamdamp.run(EXAMPLES / "iwan_cantilever.toml", tmp_path / "out")
    assert s["law"]["class"] == "MasingLaw" and s["law"]["material_model"] == "iwan"
    for mode in s["modes"]:
        f = [r["frequency_hz"] for r in mode["curve"]]
        assert np.all(np.diff(f) < 0)                       # softening with amplitude
    assert not s["modes"][0]["peak_loss_factor"]["at_range_end"]


def test_iwan_core_frf_softens_and_damps_more_with_force():
    # the equivalent-linear FRF at two force levels: the Masing core softens and dissipates more
    peaks = []
    for force in (0.005, 0.05):
        s = beamdamp.run(scene(IWAN, {"type": "frf", "f_min": 20.0, "f_max": 120.0, "n_frequencies": 40,
                                      "force": force}))
        assert s["fidelity"]["choice"] == "equivalent-linear" and s["law"]["class"] == "MasingLaw"
        peaks.append(s["peaks"][0])
    assert peaks[1]["frequency_hz"] < peaks[0]["frequency_hz"]
    assert peaks[1]["loss_factor"] > 2 * peaks[0]["loss_factor"]
