"""The tensor Dahl element for any n_D and the tensor cubic term G_NL (constitutive.continuum) and the
plane2d transient of such a core (beamdamp.plane2d.transient).

Oracles: the 1D law's own integration (``DahlLaw.update`` / ``stress_history``, the prescribed-pressure
point of ``constitutive.pressure``) in simple shear, to round-off; central differences for the tangents;
sub-stepped paths for the exact means; the energy balance of the 2D transient (beam1d's transient of
a thin-core cantilever with n_D = 2 and G_NL: test_transient.py's thin granular core test)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from constitutive import DahlLaw
from constitutive.continuum import (contract, cubic_shear_energy, cubic_shear_increment, cubic_shear_stress,
                                    dahl_tensor_increment, dahl_tensor_increment_pressure)
from constitutive.pressure import stress_under_pressure

from beamdamp.newmark import Newmark, energy_consistent, hht
from beamdamp.plane2d.exact import Layer
from beamdamp.plane2d.model import Plane2D, solve_modes
from beamdamp.plane2d.transient import Plane2DCore

def _shear_path():
    # reversals at growing amplitude, up to 3 yield strains c / G_D
    return 3e-4 * np.sin(np.linspace(0, 6 * np.pi, 301)) * np.linspace(0.2, 1.0, 301)


def _shear(g):
    return np.array([0.0, 0.0, 0.0, 0.5 * g])


def _deviator(rng, scale):
    d = rng.normal(size=4) * scale
    d[:3] -= d[:3].mean()
    return d


@pytest.mark.parametrize("n_D", [0.5, 2.0])
def test_tensor_element_with_n_D_and_cubic_term_is_the_1d_law_in_simple_shear(n_D):
    law = DahlLaw(G_E=18.1e6, G_D=39.4e6, mu_D=0.14, P=3e4, n_D=n_D, G_NL=5e13)
    g = _shear_path()
    tau_1d = law.stress_history(g)
    assert np.max(np.abs(law.G_NL * g ** 3)) > 0.1 * np.max(np.abs(tau_1d))     # the cubic term matters
    state = law.initial_state(())
    s, D, tau, D_1d, W = np.zeros(4), 0.0, [0.0], [0.0], 0.0
    for k in range(1, g.size):
        step = dahl_tensor_increment(s, _shear(g[k] - g[k - 1]), law.G_D, law.threshold, n_D)
        nl = cubic_shear_increment(_shear(g[k - 1]), _shear(g[k]), law.G_NL)
        W += contract(step.s_mean + nl.s_mean, _shear(g[k] - g[k - 1]))
        s, D = step.s1, D + step.dissipation
        tau.append(s[3] + law.G_E * g[k] + nl.s1[3])
        state = law.update(state, np.array(g[k]))[2]
        D_1d.append(float(state.dissipated))
        assert step.dissipation >= -1e-12 * law.threshold * abs(g[k] - g[k - 1])
    assert np.max(np.abs(np.array(tau) - tau_1d)) < 1e-13 * np.max(np.abs(tau_1d))    # measured 2e-16
    assert D == pytest.approx(D_1d[-1], rel=1e-13)
    # the work of the exact means (Dahl and cubic) is the 1D law's free energy (less G_E gamma^2/2) + D
    psi = float(law.free_energy(state)) - law.G_E * g[-1] ** 2 / 2
    assert W == pytest.approx(psi + D, rel=1e-12)


@pytest.mark.parametrize("n_D", [0.5, 2.0])
def test_pressure_tensor_element_with_n_D_is_the_1d_prescribed_pressure_law(n_D):
    law = DahlLaw(G_E=18.1e6, G_D=39.4e6, mu_D=0.14, P=3e4, n_D=n_D)
    g = _shear_path()
    p = law.P * (0.4 + 0.9 * np.sin(1.3 * np.linspace(0, 6 * np.pi, g.size)))
    assert p.min() < 0 < p.max()                  # unjammed over part of the path
    for m in (1, 3):
        tau_D, D = stress_under_pressure(law, g, p, substeps=m)
        tau_D = tau_D - law.G_E * g
        s, acc, out = np.zeros(4), 0.0, [0.0]
        for k in range(1, g.size):
            step = dahl_tensor_increment_pressure(s, _shear(g[k] - g[k - 1]), law.G_D, law.mu_D, p[k - 1], p[k], m,
                                                  n_D)
            assert step.dissipation >= -1e-12 * law.threshold * abs(g[k] - g[k - 1])
            s, acc = step.s1, acc + step.dissipation
            out.append(s[3])
        assert np.max(np.abs(np.array(out) - tau_D)) < 1e-13 * np.max(np.abs(tau_D))      # measured 3e-15
        assert acc == pytest.approx(D[-1], rel=1e-13)


@pytest.mark.parametrize("n_D", [0.5, 2.0, 3.0])
def test_tensor_element_with_n_D_tangents_bound_and_exact_mean(n_D):
    rng = np.random.default_rng(7)
    G_D, c = 40e6, 4e3
    s = np.zeros(4)
    for i in range(150):
        de = _deviator(rng, 2e-5 * 10 ** rng.uniform(-1.5, 0.5))     # a = G_D dgamma/c from ~0.3 to ~30
        r = dahl_tensor_increment(s, de, G_D, c, n_D)
        assert r.dissipation >= -1e-12 * c * math.sqrt(2 * contract(de, de))
        assert math.sqrt(contract(r.s1, r.s1) / 2) <= c * (1 + 1e-12)
        h = _deviator(rng, 1e-6 * np.linalg.norm(de))
        plus, minus = dahl_tensor_increment(s, de + h, G_D, c, n_D), dahl_tensor_increment(s, de - h, G_D, c, n_D)
        for k, T in ((1, r.mean_tangent), (0, r.end_tangent)):
            fd = 0.5 * (plus[k] - minus[k])
            assert np.linalg.norm(fd - T @ h) < 1e-6 * np.linalg.norm(fd)        # measured <= 2e-8
        if i % 30 == 0:       # the closed forms against 64 sub-steps: the end, and the mean by Simpson's rule
            path = [s]
            for _ in range(64):
                path.append(dahl_tensor_increment(path[-1], de / 64, G_D, c, n_D).s1)
            weights = np.ones(65)
            weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
            assert np.allclose(path[-1], r.s1, rtol=0, atol=1e-13 * c)                   # measured 1e-15
            assert np.allclose(weights @ np.array(path) / 192, r.s_mean, rtol=0, atol=1e-8 * c)   # 2e-9
        s = r.s1
    # an increment far below the series threshold: the derivative of the mean still exact
    de = _deviator(rng, 1e-10)
    r = dahl_tensor_increment(s, de, G_D, c, n_D)
    h = _deviator(rng, 1e-4 * np.linalg.norm(de))
    fd = 0.5 * (dahl_tensor_increment(s, de + h, G_D, c, n_D).s_mean - dahl_tensor_increment(s, de - h, G_D, c,
                                                                                             n_D).s_mean)
    assert np.linalg.norm(fd - r.mean_tangent @ h) < 1e-5 * np.linalg.norm(fd)


@pytest.mark.parametrize("n_D", [0.5, 2.0])
def test_pressure_tensor_element_with_n_D_tangents(n_D):
    rng = np.random.default_rng(9)
    G_D, mu_D, P = 40e6, 0.14, 3e4
    s = np.zeros(4)
    for _ in range(40):
        de = _deviator(rng, 2e-5)
        p0, p1 = P * (1 + 0.4 * rng.normal(size=2))
        for m in (1, 4):
            r = dahl_tensor_increment_pressure(s, de, G_D, mu_D, p0, p1, m, n_D)
            h, hp = _deviator(rng, 1e-10), rng.normal() * 1e-3
            plus = dahl_tensor_increment_pressure(s, de + h, G_D, mu_D, p0, p1 + hp, m, n_D)
            minus = dahl_tensor_increment_pressure(s, de - h, G_D, mu_D, p0, p1 - hp, m, n_D)
            for k, (T, t_p) in ((1, r.mean_tangent), (0, r.end_tangent)):
                fd = 0.5 * (plus[k] - minus[k])
                assert np.linalg.norm(fd - (T @ h + t_p * hp)) <= 1e-6 * np.linalg.norm(fd)
        s = dahl_tensor_increment(s, de, G_D, mu_D * P, n_D).s1


def test_cubic_term_is_the_1d_cubic_in_simple_shear_and_its_mean_is_exact():
    G_NL = 5e13
    g = 3e-4
    assert cubic_shear_stress(_shear(g), G_NL)[3] == pytest.approx(G_NL * g ** 3, rel=1e-15)
    assert cubic_shear_energy(_shear(g), G_NL) == pytest.approx(G_NL * g ** 4 / 4, rel=1e-15)
    rng = np.random.default_rng(4)
    for _ in range(50):
        e0, e1 = _deviator(rng, 3e-4), _deviator(rng, 3e-4)
        r = cubic_shear_increment(e0, e1, G_NL)
        dpsi = cubic_shear_energy(e1, G_NL) - cubic_shear_energy(e0, G_NL)
        scale = cubic_shear_energy(e0, G_NL) + cubic_shear_energy(e1, G_NL)
        assert abs(contract(r.s_mean, e1 - e0) - dpsi) < 1e-14 * scale
        # Simpson's rule is exact for the cubic s(e0 + t de)
        mid = cubic_shear_stress(0.5 * (e0 + e1), G_NL)
        assert np.allclose(r.s_mean, (cubic_shear_stress(e0, G_NL) + 4 * mid + r.s1) / 6, rtol=0,
                           atol=1e-14 * np.abs(r.s1).max())
        h = _deviator(rng, 1e-9)
        plus, minus = cubic_shear_increment(e0, e1 + h, G_NL), cubic_shear_increment(e0, e1 - h, G_NL)
        for k, T in ((0, r.end_tangent), (1, r.mean_tangent)):
            fd = 0.5 * (plus[k] - minus[k])
            assert np.linalg.norm(fd - T @ h) < 1e-7 * np.linalg.norm(fd)


def _free_decay(model, core, steps_per_period, periods, scheme, amplitude=2e-3):
    modes = solve_modes(model, 1)
    phi = np.real(modes.vectors[:, 0])
    phi *= amplitude / model.peak_deflection(phi)[1].real
    dt = 1.0 / (steps_per_period * float(modes.frequency_hz[0]))
    nm = Newmark(core.structure(), phi, 0 * phi, state0=core.initial_state(), scheme=scheme)
    for _ in range(int(periods * steps_per_period)):
        nm.step(dt)
    return nm


@pytest.mark.parametrize("plane, coupled, n_D", [("strain", False, 0.5), ("strain", True, 2.0), ("stress", False, 2.0)])
def test_granular_core_with_n_D_and_cubic_term_closes_its_balance(plane, coupled, n_D):
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    model = Plane2D(length=0.2, width=0.01, layers=[al, Layer(20e-3, G=0.2e6, nu=0.45, density=1000), al],
                    support="simply-supported", plane=plane, n_elements=10, layer_elements=(1, 2, 1))
    law = DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3, n_D=n_D, G_NL=5e8)
    core = Plane2DCore(model, law, bulk_modulus=6e5, pressure_coupling=coupled)
    nm = _free_decay(model, core, 50, 1.5, energy_consistent(0.005))
    E, st = nm.energy(), nm.state
    g = np.max(np.abs(st.gamma))
    assert law.G_NL * g ** 3 > 0.05 * (law.G_E * g + law.threshold)        # the cubic term matters
    assert E.dissipated > 0.05 * E.work_in
    assert E.balance_error < 1e-7              # the exact means close it to the Newton tolerance
    assert np.all(np.sqrt(contract(st.s_D, st.s_D) / 2) <= law.threshold * (1 + 1e-12)) or coupled


def test_granular_core_with_n_D_and_cubic_term_under_hht_converges():
    # HHT takes the end tangents (Newton: the exact derivative of the discrete map, few iterations)
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    model = Plane2D(length=0.2, width=0.01, layers=[al, Layer(20e-3, G=0.2e6, nu=0.45, density=1000), al],
                    support="simply-supported", plane="strain", n_elements=10, layer_elements=(1, 2, 1))
    law = DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3, n_D=0.5, G_NL=5e8)
    core = Plane2DCore(model, law, bulk_modulus=6e5, pressure_coupling=True)
    nm = _free_decay(model, core, 50, 0.5, hht(-0.05))
    assert np.all(np.isfinite(nm.u)) and nm.energy().dissipated > 0
