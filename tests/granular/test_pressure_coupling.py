"""Pressure coupling of the granular core in the 1D model (beamdamp.nonlinear.pressure_coupling):
the core's axial strain from the faces, the limits K -> 0 and coupling off (today's results, bit for
bit), the thickness mean, and an unjamming core (finite, warned)."""

import copy
from pathlib import Path

import numpy as np
import pytest

from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.equivalent_linear import amplitude_curves
from beamdamp.nonlinear.pressure_coupling import PressureCoupling
from constitutive import DahlLaw
from constitutive.pressure import harmonic_response

from tests.granular.conftest import cantilever

ROOT = Path(__file__).resolve().parents[2]
# the example cantilever's effective-medium law and bulk modulus (glass beads at 30 kPa)
LAW = DahlLaw(G_E=18.07e6, G_D=39.42e6, mu_D=0.14, P=30e3)
K_EMT = 121.0e6


@pytest.fixture(scope="module")
def core():
    return CoreBeam(cantilever(8), LAW)


def test_interface_strains_of_a_known_field():
    """w = c x^2 (w'' = 2c), u_b = a x, u_t = b x: eps_1 = a - h_b c, eps_2 = b + h_t c exactly
    (the fields are in the element spaces)."""
    beam = cantilever(5)
    a, b, c = 1e-4, -3e-4, 2e-3
    full = beam.interpolate(w=lambda x: c * x * x, dw=lambda x: 2 * c * x, u_b=lambda x: a * x, u_t=lambda x: b * x)
    u = full[beam.free_dofs]
    e1, e2 = beam.core_axial_strain_operators()
    np.testing.assert_allclose(e1 @ u, a - beam.h_bottom * c, rtol=1e-12)
    np.testing.assert_allclose(e2 @ u, b + beam.h_top * c, rtol=1e-12)


def test_lateral_assumption():
    G = LAW.G_T
    assert PressureCoupling(K_EMT, "test", "strain").K_1(G) == K_EMT
    narrow = PressureCoupling(K_EMT, "test", "stress").K_1(G)
    # sigma_yy = (K - 2G/3) eps_v + 2 G eps_yy = 0 with eps_v = eps_xx + eps_yy, eps_zz = 0
    eps_yy = -(K_EMT - 2 * G / 3) / (K_EMT + 4 * G / 3)
    assert narrow == pytest.approx(K_EMT * (1 + eps_yy), rel=1e-14)
    assert narrow == pytest.approx(70.4e6, rel=2e-3)


AMPS = [1e-5, 1e-4, 5e-4]


def test_zero_bulk_modulus_is_the_uncoupled_model(core):
    ref = amplitude_curves(core, AMPS, modes=[1, 2])
    zero = amplitude_curves(core, AMPS, modes=[1, 2], modulus=PressureCoupling(0.0, "test").modulus(core))
    for r_mode, z_mode in zip(ref, zero):
        for r, z in zip(r_mode, z_mode):
            assert z["pressure_amplitude_max"] == 0.0
            assert (z["frequency_hz"], z["loss_factor"], z["gamma_max"]) == (
                r["frequency_hz"], r["loss_factor"], r["gamma_max"])        # bit for bit
    tiny = amplitude_curves(core, AMPS, modes=[1], modulus=PressureCoupling(1.0, "test").modulus(core))
    for r, t in zip(ref[0], tiny[0]):
        assert t["loss_factor"] == pytest.approx(r["loss_factor"], rel=1e-9)
        assert t["frequency_hz"] == pytest.approx(r["frequency_hz"], rel=1e-12)


def test_thickness_mean_of_the_law(core):
    """The coupled modulus of a core point is the mean over the thickness of the law's harmonic
    response at the local pressure: against a 200-point midpoint rule in zeta."""
    from beamdamp.analyses.modal import solve_modes

    phi = solve_modes(core.beam, LAW.G_T, 1).vectors[:, 0].astype(complex)
    phi *= 1e-3 / core.beam.peak_deflection(phi)[1]
    gamma = np.abs(core.strain_operator @ phi)
    coupling = PressureCoupling(K_EMT, "test", "stress", thickness_points=8, n_panels=64)
    G_q, info = coupling.modulus(core)(phi, gamma)
    e1, e2 = core.beam.core_axial_strain_operators()
    q = int(np.argmax(gamma))
    zeta = (np.arange(200) + 0.5) / 200 - 0.5
    eps = (0.5 - zeta) * (e1 @ phi)[q] + (0.5 + zeta) * (e2 @ phi)[q]
    dp = -coupling.K_1(LAW.G_T) * eps
    phase = np.angle(dp) - np.angle((core.strain_operator @ phi)[q])
    ref = np.mean(harmonic_response(LAW, gamma[q], np.abs(dp), phase).G)
    assert complex(G_q[q]) == pytest.approx(ref, rel=1e-4)
    K_1 = coupling.K_1(LAW.G_T)
    assert info["pressure_amplitude_max"] == pytest.approx(K_1 * max(np.abs(e1 @ phi).max(), np.abs(e2 @ phi).max()), rel=1e-14)
    assert info["p_min"] == LAW.P - info["pressure_amplitude_max"]


def _scene(tmp_path, coupling=None, amplitudes=(1e-5, 1e-4, 1e-3), elements=10, modes=2, core=None):
    import tomllib

    from beamdamp.scene import scene_from_dict

    data = tomllib.loads((ROOT / "examples" / "granular_cantilever.toml").read_text())
    data = copy.deepcopy(data)
    data["model"]["elements"] = elements
    data["model"]["fidelity"] = "equivalent-linear"
    data["analysis"]["modes"] = modes
    data["analysis"]["amplitudes"] = list(amplitudes)
    data["output"] = {"vtk": False, "plots": False}
    if coupling is not None:
        data["model"]["pressure_coupling"] = coupling
    if core is not None:
        data["materials"]["glass-beads"] = core
    return scene_from_dict(data, base_dir=ROOT / "examples")


def test_coupling_off_is_today(tmp_path):
    import beamdamp.runner

    default = beamdamp.runner.run(_scene(tmp_path), tmp_path / "a")
    off = beamdamp.runner.run(_scene(tmp_path, False), tmp_path / "b")
    assert off["pressure_coupling"] == {"enabled": False, "model": default["pressure_coupling"]["model"]}
    for m0, m1 in zip(default["modes"], off["modes"]):
        assert m0["curve"] == m1["curve"]
    assert "pressure_amplitude_max" not in default["modes"][0]["curve"][0]


def test_coupled_scene_states_the_model_and_warns_when_unjammed(tmp_path):
    import beamdamp.runner

    s = beamdamp.runner.run(_scene(tmp_path, True, amplitudes=(1e-5, 1e-3, 3e-3)), tmp_path / "c")
    pc = s["pressure_coupling"]
    assert pc["enabled"] and pc["plane"] == "stress" and "K_EMT" in pc["K_source"]
    assert pc["K"] == pytest.approx(s["core_material"]["prediction"]["K_EMT"], rel=1e-12)
    # dp grows with the amplitude (faster than it: the softened core changes the shape); mode 2 takes
    # the core past p = 0
    ratios = pc["dp_max_over_P0"]["2"]
    assert ratios[0] < 0.02 and ratios[1] > 100 * ratios[0] and ratios[-1] > ratios[1] > 1
    assert any("reaches zero" in w and "mode 2" in w for w in s["warnings"])
    for mode in s["modes"]:
        for row in mode["curve"]:
            assert np.isfinite(row["loss_factor"]) and np.isfinite(row["frequency_hz"]) and row["loss_factor"] > 0


def test_coupling_needs_a_bulk_modulus_for_a_dahl_core(tmp_path):
    from beamdamp.nonlinear.pressure_coupling import from_scene

    dahl = {"model": "dahl", "G_E": 18e6, "G_D": 39e6, "mu_D": 0.14, "P": 3e4, "density": 1500}
    with pytest.raises(ValueError, match=r"materials.glass-beads.K is required by model.pressure_coupling = true"):
        from_scene(_scene(tmp_path, True, core=dahl))
    coupling = from_scene(_scene(tmp_path, True, core={**dahl, "K": 5e7}))
    assert coupling.K == 5e7 and coupling.K_source == "materials.glass-beads.K"


def test_analyses_without_coupling_refuse_it(tmp_path):
    import tomllib

    import beamdamp.runner
    from beamdamp.scene import scene_from_dict

    data = tomllib.loads((ROOT / "examples" / "granular_cantilever_decay.toml").read_text())
    core = data["layers"]["core"]["material"]
    data["model"]["pressure_coupling"] = True
    data["output"] = {"vtk": False, "plots": False}
    with pytest.raises(ValueError, match=r"model.pressure_coupling: .* transient: not yet"):
        beamdamp.runner.run(scene_from_dict(data, base_dir=ROOT / "examples"), tmp_path / "t")


def test_small_amplitude_model_takes_the_coupling(tmp_path):
    """fidelity = "auto" at tiny amplitudes picks the first-order (small-amplitude) model: it gets the
    coupled modulus too, and at 1e-8 m the coupling changes eta by far less than 1e-6 (second order)."""
    import beamdamp.runner

    scene = _scene(tmp_path, True, amplitudes=(1e-9, 1e-8), modes=1)
    scene.model["fidelity"] = "auto"
    s = beamdamp.runner.run(scene, tmp_path / "s")
    assert s["fidelity"]["choice"] == "small-amplitude"
    off = _scene(tmp_path, False, amplitudes=(1e-9, 1e-8), modes=1)
    off.model["fidelity"] = "auto"
    r = beamdamp.runner.run(off, tmp_path / "o")
    for m_on, m_off in zip(s["modes"], r["modes"]):
        for a, b in zip(m_on["curve"], m_off["curve"]):
            assert 0 < a["pressure_amplitude_max"] < 1e-3 * 30e3
            assert a["loss_factor"] == pytest.approx(b["loss_factor"], rel=1e-6)
