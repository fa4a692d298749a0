"""Granular cores in the 2D section model (beamdamp.plane2d.granular): the continuum law reduces to
the 1D law in simple shear, the core's point assembly equals the model's forms, the equivalent-linear
iteration reaches the fixed point of plain eigen-solves, tends to the linear modes at small
amplitude, and agrees with beam1d on the example cantilever (docs/plane2d.md, "Granular cores")."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse.linalg as sla

from constitutive import DahlLaw

from beamdamp.plane2d.exact import Layer, lame_from_bulk
from beamdamp.plane2d.granular import GranularCore2D, equivalent_shear_strain
from beamdamp.plane2d.model import Plane2D, solve_modes

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "granular_cantilever.toml"


def test_equivalent_shear_strain_is_gamma_in_simple_shear_and_the_deviator_norm_otherwise():
    assert equivalent_shear_strain(0.0, 0.0, 0.0, 3e-4) == pytest.approx(3e-4, rel=1e-15)
    assert equivalent_shear_strain(0.0, 0.0, 0.0, -2e-4j) == pytest.approx(2e-4, rel=1e-15)
    # uniaxial strain e: deviator e diag(2/3, -1/3, -1/3), 2 e:e = (4/3) e^2
    assert equivalent_shear_strain(1e-3, 0.0, 0.0, 0.0) == pytest.approx(math.sqrt(4 / 3) * 1e-3, rel=1e-14)
    # a pure volume change has no deviator
    assert equivalent_shear_strain(1e-3, 1e-3, 1e-3, 0.0) == pytest.approx(0.0, abs=1e-18)
    # pure shear in the x-z axes rotated by 45 degrees: e_xx = -e_zz = gamma/2
    assert equivalent_shear_strain(5e-4, 0.0, -5e-4, 0.0) == pytest.approx(1e-3, rel=1e-14)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_lame_from_bulk_is_the_layers_lame_constant(plane):
    G, nu = 2e6 * (1 + 0.3j), 0.3
    K = 2 * G * (1 + nu) / (3 * (1 - 2 * nu))
    assert lame_from_bulk(K, G, plane) == pytest.approx(Layer(1.0, G, nu, 0.0).lame(plane), rel=1e-14)


def _sandwich(support="cantilever", n=12, layer_elements=(1, 2, 1), plane="stress", G=20e6, K=45e6):
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    nu = (3 * K - 2 * G) / (2 * (3 * K + G))
    core = Layer(10e-3, G=G, nu=nu, density=1500)
    return Plane2D(length=0.3, width=0.03, layers=[al, core, al], support=support, plane=plane,
                   n_elements=n, layer_elements=layer_elements), K


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_point_assembly_equals_the_models_forms(plane):
    model, K = _sandwich("simply-supported", plane=plane)
    law = DahlLaw(G_E=5e6, G_D=15e6, mu_D=0.2, P=3e4)
    core = GranularCore2D(model, law, K)
    G = 20e6 * (1 + 0.2j)
    nu = model.layers[1].nu
    # constant nu: lam = lam(nu) G, the forms' K_core(G) of Plane2D.stiffness
    lam = Layer(1.0, G, nu, 0.0).lame(plane)
    ref = model.stiffness(G)
    diff = core.stiffness(lam, G) - ref
    assert abs(diff).max() <= 1e-13 * abs(ref).max()
    # per point values (random): matrix-free product = assembled matrix
    rng = np.random.default_rng(3)
    lq = rng.random(core.w.size) * 1e7 * (1 + 0.1j)
    Gq = rng.random(core.w.size) * 2e7 * (1 + 0.3j)
    u = rng.standard_normal(model.n) + 1j * rng.standard_normal(model.n)
    Kc = core.stiffness(lq, Gq) - core.stiffness(0.0, 0.0)
    assert np.abs(core.core_product(lq, Gq, u) - Kc @ u).max() <= 1e-12 * np.abs(Kc @ u).max()
    # Rayleigh quotient as point energies = u^T K u / u^T M u
    Kq = core.stiffness(lq, Gq)
    assert core.rayleigh(u, lq, Gq) == pytest.approx((u @ (Kq @ u)) / (u @ (model.M @ u)), rel=1e-9)


def _law():
    return DahlLaw(G_E=6e6, G_D=14e6, mu_D=0.15, P=3e4)


def test_small_amplitude_is_the_linear_mode_with_the_small_strain_modulus():
    model, K = _sandwich()
    law = _law()
    core = GranularCore2D(model, law, K)
    linear = solve_modes(model, 2, G_core=law.G_T)
    A = [1e-10, 1e-9]
    curves = core.amplitude_curves(A, modes=[1, 2], start=linear)
    first = core.small_amplitude_curves(A, linear.vectors)
    for m in range(2):
        for k in range(2):
            r = curves[m][k]
            # 1e-7: ARPACK's eigenvalue of the assembled K carries ~eps lambda_max/lambda_1 ~ 1e-8 of round-off
            # (measured 8e-9 here); the iteration's Rayleigh quotient is summed as point energies
            assert r["frequency_hz"] == pytest.approx(linear.frequency_hz[m], rel=1e-7)
            # the loss factor is first order in the amplitude: the perturbation of the G_T shape
            assert r["loss_factor"] == pytest.approx(first[m][k]["loss_factor"], rel=1e-6)
        assert curves[m][1]["loss_factor"] / curves[m][0]["loss_factor"] == pytest.approx(10.0, rel=1e-4)


def test_iteration_reaches_the_fixed_point_of_plain_eigen_solves():
    """At amplitudes where the core softens by tens of per cent: the iterated mode is an eigenpair
    of K(G*(its own strains)) (Arnoldi on the assembled matrix, scipy.sparse.linalg.eigs)."""
    model, K = _sandwich(n=16)
    law = _law()
    core = GranularCore2D(model, law, K)
    curves = core.amplitude_curves([1e-5, 1e-4, 1e-3], modes=[1, 2])
    for rows in curves:
        for r in rows:
            phi = r["shape"]
            pm = core.point_moduli(phi)
            pm = core.point_moduli(phi, pm["G"])        # e_yy (plane stress) with the converged moduli
            Kq = core.stiffness(pm["lam"], pm["G"])
            lam = (2 * math.pi * r["frequency_hz"]) ** 2 * (1 + 1j * r["loss_factor"])
            mu, vec = sla.eigs(Kq, k=1, M=model.M, sigma=lam)
            assert np.sqrt(mu[0].real) / (2 * math.pi) == pytest.approx(r["frequency_hz"], rel=1e-7)
            assert mu[0].imag / mu[0].real == pytest.approx(r["loss_factor"], rel=1e-5)
            v = vec[:, 0] * (r["amplitude"] / model.peak_deflection(vec[:, 0])[1])
            assert np.linalg.norm(v - phi) <= 1e-4 * np.linalg.norm(phi)
        # the loss factor of the softened core is far from the small-amplitude one: a real test
        assert max(r["loss_factor"] for r in rows) > 0.02


def _example(kind: str, amplitudes, modes=2, **model):
    raw = tomllib.loads(EXAMPLE.read_text())
    raw["model"] = {"kind": kind, **model}
    raw["analysis"] = {"type": "modal", "modes": modes, "amplitudes": list(amplitudes)}
    return raw


@pytest.mark.slow
def test_thin_core_agrees_with_beam1d_on_the_example_cantilever():
    import beamdamp

    A = [1e-5, 1e-4, 1e-3]
    one = beamdamp.run(_example("beam1d", A, elements=40))
    two = beamdamp.run(_example("plane2d", A, elements=80, layer_elements=[2, 4, 2]))
    assert two["model"]["kind"] == "plane2d"
    for m1, m2 in zip(one["modes"], two["modes"]):
        for r1, r2 in zip(m1["curve"], m2["curve"]):
            assert r2["frequency_hz"] == pytest.approx(r1["frequency_hz"], rel=5e-3)
            assert r2["loss_factor"] == pytest.approx(r1["loss_factor"], rel=3e-2)


def test_scene_refusals_name_the_key():
    import beamdamp

    raw = _example("plane2d", [1e-4], modes=1, elements=10, layer_elements=[1, 2, 1])
    raw["materials"]["glass-beads"] = {"model": "dahl", "G_E": 6e6, "G_D": 14e6, "mu_D": 0.15, "P": 3e4,
                                       "density": 1500}
    with pytest.raises(ValueError, match=r"materials\.glass-beads\.K"):
        beamdamp.run(raw)
    raw["materials"]["glass-beads"]["K"] = 45e6
    summary = beamdamp.run(raw)
    assert summary["modes"][0]["curve"][0]["loss_factor"] > 0


def _coupled_run(coupling, P, amplitudes):
    import beamdamp

    raw = _example("plane2d", amplitudes, modes=1, elements=12, layer_elements=[1, 2, 1], pressure_coupling=coupling)
    raw["materials"]["glass-beads"] = {"model": "dahl", "G_E": 6e6, "G_D": 14e6, "mu_D": 0.15, "P": P,
                                       "density": 1500, "K": 45e6}
    return beamdamp.run(raw)


@pytest.mark.slow
def test_pressure_coupling_moves_the_loss_factor_at_second_order():
    """dp = -K tr eps in phase with the strain moves G* only at second order in dp/P (the loop under
    -dp is the point reflection of the loop under dp: constitutive.pressure)."""
    off, on = _coupled_run(False, 3e4, [1e-5, 1e-3]), _coupled_run(True, 3e4, [1e-5, 1e-3])
    eta = lambda s, k: s["modes"][0]["curve"][k]["loss_factor"]          # noqa: E731
    # 1e-5 m: dp/P ~ 1e-3, a change ~1e-6
    assert eta(on, 0) == pytest.approx(eta(off, 0), rel=1e-5)
    assert eta(on, 1) != eta(off, 1)


def test_pressure_reaching_zero_unjams_with_a_warning_and_finite_answers():
    """Where K |tr eps| reaches P0 the point unjams in part of the cycle (no friction limit there)."""
    low = _coupled_run(True, 1e3, [1e-3])
    assert any("unjams" in w for w in low["warnings"])
    r = low["modes"][0]["curve"][0]
    assert math.isfinite(r["loss_factor"]) and r["loss_factor"] > 0 and math.isfinite(r["frequency_hz"])


class _ConstantLaw:
    """A core law with one complex modulus at every amplitude (for checks of the continuum fields)."""

    def __init__(self, G, P=3e4):
        self.G, self.G_T, self.P, self.mu_D = complex(G), float(np.real(G)), P, 0.2

    def complex_modulus(self, gamma_a):
        return np.full(np.shape(gamma_a), self.G)


@pytest.mark.parametrize("plane", ["stress", "strain"])
def test_dissipation_density_of_gamma_eq_is_the_stiffness_loss(plane):
    """pi G'' gamma_eq^2 summed over the core points = pi u^H Im K u: gamma_eq is the deviator norm
    of the assembled energy (plane stress with its e_yy), the bulk part loss-free."""
    model, K = _sandwich("simply-supported", plane=plane)
    core = GranularCore2D(model, _ConstantLaw(2e7 * (1 + 0.3j)), K)
    rng = np.random.default_rng(5)
    u = 1e-5 * (rng.standard_normal(model.n) + 1j * rng.standard_normal(model.n))
    pm = core.point_moduli(u, np.full(core.w.shape, core.law.G))
    Kq = core.stiffness(pm["lam"], pm["G"])
    loss = math.pi * np.real(np.conj(u) @ ((Kq - Kq.conj()) / 2j @ u))
    assert np.sum(core.w * math.pi * pm["G"].imag * pm["gamma_eq"] ** 2) == pytest.approx(loss, rel=1e-10)
    cells = core.cell_fields(u, np.full(core.w.shape, core.law.G))
    assert cells["pressure_min"][model.element_layer == 1] == pytest.approx(3e4 - np.asarray(
        [np.average(d, weights=w) for d, w in zip(pm["dp"].reshape(-1, 9), core.w.reshape(-1, 9))]), rel=1e-12)


def _iwan(kind, amplitudes, K=120e6, **model):
    raw = tomllib.loads((EXAMPLE.parent / "iwan_cantilever.toml").read_text())
    raw["model"] = {"kind": kind, **model}
    if K is not None:
        raw["materials"]["beads"]["K"] = K
    raw["analysis"] = {"type": "modal", "modes": 2, "amplitudes": list(amplitudes)}
    raw["output"] = {"vtk": False, "plots": False}
    return raw


def test_a_masing_core_needs_k_and_tends_to_the_elastic_core_at_small_amplitude():
    """A Masing/Iwan core (``model = "iwan"``, the fitted law of ``material from-grains``) in
    plane2d: without a bulk modulus it is refused naming materials.beads.K; at 1e-12 m the
    equivalent-linear modes are those of an elastic core at G_T with nu from K (the model's own
    forms, ``Plane2D.solve_modes``) and damp by < 1e-3 (no Jenkins element slips there)."""
    import beamdamp
    from beamdamp.scene import MODELS, scene_from_dict

    with pytest.raises(ValueError, match=r"materials\.beads\.K"):
        beamdamp.run(_iwan("plane2d", [1e-4], K=None, elements=12, layer_elements=[1, 2, 1]))
    raw = _iwan("plane2d", [1e-12], elements=12, layer_elements=[1, 2, 1])
    summary = beamdamp.run(raw)
    scene = scene_from_dict(raw)
    # G_T: the Iwan assembly's small-strain modulus (its discretised backbone: G_max to 3e-5)
    G, K = float(np.real(scene.core.law.complex_modulus(0.0))), 120e6
    assert G == pytest.approx(57e6, rel=1e-4)
    elastic = MODELS["plane2d"].build(scene)          # the core at G_T with nu from K
    assert elastic.layers[1].G == pytest.approx(G, rel=1e-12)
    assert elastic.layers[1].nu == pytest.approx((3 * K - 2 * G) / (2 * (3 * K + G)), rel=1e-12)
    linear = solve_modes(elastic, 2)
    for mode, f in zip(summary["modes"], linear.frequency_hz):
        r = mode["curve"][0]
        assert r["frequency_hz"] == pytest.approx(f, rel=1e-6) and 0 <= r["loss_factor"] < 1e-3


@pytest.mark.slow
def test_a_masing_core_agrees_with_beam1d_on_the_iwan_example():
    """The Iwan cantilever (thin core) at 1e-5, 1e-4, 1e-3 m: plane2d 80 x (2, 4, 2) against beam1d
    40 elements, f within 1 % and eta within 3 % (measured: 0.57 % and 1.7 %, both at mode 2, 1 mm,
    where eta ~ 1)."""
    import beamdamp

    A = [1e-5, 1e-4, 1e-3]
    one = beamdamp.run(_iwan("beam1d", A, elements=40))
    two = beamdamp.run(_iwan("plane2d", A, elements=80, layer_elements=[2, 4, 2]))
    for m1, m2 in zip(one["modes"], two["modes"]):
        for r1, r2 in zip(m1["curve"], m2["curve"]):
            assert r2["frequency_hz"] == pytest.approx(r1["frequency_hz"], rel=1e-2)
            assert r2["loss_factor"] == pytest.approx(r1["loss_factor"], rel=3e-2)


def test_a_masing_core_transient_runs_in_plane2d_and_refuses_the_pressure_coupling():
    # the Iwan example's default law (217 Jenkins elements) through the scene route; the tensor
    # law's oracles are in tests/constitutive/test_masing_tensor.py and tests/plane2d/test_transient_iwan.py
    import beamdamp

    raw = _iwan("plane2d", [1e-4], elements=4, layer_elements=[1, 2, 1], plane="strain")
    raw["analysis"] = {"type": "transient", "duration": 0.003, "steps_per_period": 40, "progress": False,
                       "checkpoint_every": 0,
                       "excitation": {"kind": "initial-deflection", "mode": 1, "amplitude": 1e-4}}
    summary = beamdamp.run(raw)
    assert summary["model"]["kind"] == "plane2d"
    assert summary["energy"]["balance_error"] < 1e-7 and summary["energy"]["dissipated"] > 0.0
    assert summary["pressure_coupling"]["enabled"] is False
    raw["model"]["pressure_coupling"] = True
    with pytest.raises(ValueError, match=r"pressure_coupling = true needs a core law with a friction limit mu_D P.*"
                                         r"materials\.beads is MasingLaw"):
        beamdamp.run(raw)
