"""Extremes through the scene route (issue 14): a near-incompressible core in plane stress and
plane strain, very thin faces, a core a million times softer than the faces; finite answers
against the exact strip, or one line naming the parameter and its limit."""

import copy

import numpy as np
import pytest

import beamdamp
from .example_scene import example_scene
from beamdamp.plane2d.exact import Layer, strip_modes, strip_response



def scene(**analysis) -> dict:
    data = example_scene(analysis={"type": "modal", "modes": 4, **analysis})
    data["model"]["elements"] = 40
    return data


def layers(data) -> list[Layer]:
    f, c = data["materials"]["aluminium"], data["materials"]["foam"]
    face = [Layer.from_E(data["layers"][w]["thickness"], E=f["E"], nu=f["nu"], density=f["density"])
            for w in ("bottom", "top")]
    core = Layer(data["layers"]["core"]["thickness"], c["G"] * (1 + 1j * c["eta"]), c["nu"], c["density"])
    return [face[0], core, face[1]]


@pytest.mark.parametrize("nu", [0.49999, 0.4999999])
def test_plane_stress_core_near_nu_half_does_not_lock(nu):
    """Plane stress: lam = 2 G nu/(1 - nu) -> 2 G as nu -> 0.5, so the element cannot lock; nu_c up
    to 0.5 (exclusive) gives the exact strip's modes (measured at 40 elements: f within 1.2e-3, eta
    within 8.8e-4, the same at both nu)."""
    data = scene()
    data["materials"]["foam"]["nu"] = nu
    summary = beamdamp.run(data)
    exact = strip_modes(layers(data), 0.2, "stress", n_modes=4)
    assert [m["frequency_hz"] for m in summary["modes"]] == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert [m["loss_factor"] for m in summary["modes"]] == pytest.approx([m.loss_factor for m in exact], rel=2e-2)


@pytest.mark.parametrize("nu, plane", [(0.4995, "strain"), (0.5, "stress")])
def test_core_nu_at_the_limit_is_refused_naming_it(nu, plane):
    """Plane strain above nu_c = 0.499 (the element locks: 0.4 % at 0.499, 1.6 % at 0.4999) and
    nu_c = 0.5 in either plane (lam infinite in 3D): one line naming materials.foam.nu."""
    data = scene()
    data["materials"]["foam"]["nu"] = nu
    data["model"]["plane"] = plane
    with pytest.raises(ValueError) as info:
        beamdamp.run(data)
    message = str(info.value)
    assert "\n" not in message and "materials.foam.nu" in message
    assert ("0.499" in message) if plane == "strain" else ("0.5" in message)


def test_thin_faces_on_a_core_a_million_times_softer_frf(tmp_path):
    """h_f/L = 1e-3 (0.2 mm faces, elements 10 times longer than thick at the default mesh) on a
    core with G_c = G_f/1e6 (26.3 kPa): the receptance against the exact forced strip within 1 %
    over the first two flexural modes, and the modes within 0.5 % / 2 % (measured: receptance 7.4e-4,
    f 4.5e-4, eta 9.0e-4)."""
    data = scene()
    data["model"]["elements"] = 100
    G_f = 70e9 / (2 * 1.33)
    for w in ("bottom", "top"):
        data["layers"][w]["thickness"] = 0.2e-3
    data["layers"]["core"]["thickness"] = 5e-3
    data["materials"]["foam"].update(G=G_f * 1e-6, density=100.0)
    modal = beamdamp.run(copy.deepcopy(data))
    exact = strip_modes(layers(data), 0.2, "stress", n_modes=4)
    assert [m["frequency_hz"] for m in modal["modes"]] == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert [m["loss_factor"] for m in modal["modes"]] == pytest.approx([m.loss_factor for m in exact], rel=2e-2)
    f = sorted({0.5 * modal["modes"][0]["frequency_hz"]} | {m["frequency_hz"] for m in modal["modes"][:2]})
    data["analysis"] = {"type": "frf", "frequencies": f, "response_at": [0.1, 0.07], "refine_peaks": False}
    summary = beamdamp.run(data, tmp_path / "out")
    assert summary["model"]["kind"] == "plane2d"
    table = np.loadtxt(tmp_path / "out" / "frf.csv", delimiter=",", skiprows=1, usecols=range(9), ndmin=2)
    H = table[:, 1:9:4] + 1j * table[:, 2:9:4]
    ref = strip_response(layers(data), 0.2, 0.01, f, 0.1, [0.1, 0.07], 0.2e-3 + 2.5e-3)
    assert np.all(np.isfinite(H)) and np.max(np.abs(H / ref - 1)) < 1e-2
