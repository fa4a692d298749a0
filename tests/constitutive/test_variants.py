"""PressureDahlLaw, LinearElastic, Viscoelastic against oracles (ODE solver, DahlLaw limit, energy)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from constitutive import DahlLaw, LawState, LinearElastic, PressureDahlLaw, Viscoelastic

BASE = dict(G_E=1.0e9, G_D=4.0e9, mu_D=0.24, P0=250e6, R=4.5e9)


def ode_tau_D(law, gamma0, tau_D0, gamma1):
    s = math.copysign(1.0, gamma1 - gamma0)

    def rhs(g, y):
        u = 1.0 - s * y[0] / float(law.threshold_at(g))
        return [law.G_D * math.copysign(abs(u) ** law.n_D, u)]

    sol = solve_ivp(rhs, (gamma0, gamma1), [tau_D0], method="DOP853", rtol=1e-12, atol=1e-3)
    return sol.y[0, -1]


def test_zero_reynolds_coefficient_is_dahl_law():
    g = 0.15 * np.sin(np.linspace(0, 6 * np.pi, 301))
    p = PressureDahlLaw(**{**BASE, "R": 0.0}, n_D=1.7)
    d = DahlLaw(G_E=BASE["G_E"], G_D=BASE["G_D"], mu_D=BASE["mu_D"], P=BASE["P0"], n_D=1.7)
    np.testing.assert_allclose(p.stress_history(g), d.stress_history(g), rtol=1e-12, atol=1e-3)


@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.0])
@pytest.mark.parametrize("g0,t0,g1", [(-0.15, -0.9, 0.15), (0.15, 0.99, -0.05), (0.0, 0.0, 0.1)])
def test_increment_matches_ode(n_D, g0, t0, g1):
    law = PressureDahlLaw(**BASE, n_D=n_D)
    s = LawState(np.array([g0]), np.array([t0 * float(law.threshold_at(g0))]), np.zeros(1))
    _, _, s1 = law.update(s, np.array([g1]))
    ref = ode_tau_D(law, g0, float(s.tau_D[0]), g1)
    # documented accuracy at the default max_threshold_change: ~1e-6 of the threshold
    assert s1.tau_D[0] == pytest.approx(ref, rel=2e-6, abs=2e-6 * law.mu_D * law.P0)


def test_substep_convergence_is_second_order():
    errs = []
    for tol in (4e-2, 2e-2, 1e-2):
        law = PressureDahlLaw(**BASE, max_threshold_change=tol)
        s = LawState(np.array([-0.15]), np.array([-50e6]), np.zeros(1))
        _, _, s1 = law.update(s, np.array([0.15]))
        errs.append(abs(s1.tau_D[0] - ode_tau_D(law, -0.15, -50e6, 0.15)))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(order > 1.8), (errs, order)


def test_energy_balance_and_bound_on_a_loop():
    law = PressureDahlLaw(**BASE, nonlinear_elasticity=True)
    assert law.G_NL == pytest.approx(BASE["R"] * 5e9 / (3 * BASE["P0"]))
    g = 0.15 * np.sin(np.linspace(0, 4 * np.pi, 2001))
    s = law.initial_state(())
    lo = hi = 0.0
    tau_prev = 0.0
    for gi in g[1:]:
        tau, _, s1 = law.update(s, np.asarray(gi))
        dg = gi - float(s.gamma)
        lo += min(tau_prev * dg, float(tau) * dg)
        hi += max(tau_prev * dg, float(tau) * dg)
        tau_prev, s = float(tau), s1
    total = float(law.free_energy(s) + s.dissipated)
    assert lo <= total * (1 + 1e-12) and total <= hi * (1 + 1e-12)
    assert float(s.dissipated) > 0


def test_pressure_drop_relaxes_back_without_nan():
    """A state from a higher pressure (|tau_D| = 3 mu_D P~, u < 0) relaxes back to the threshold."""
    for n_D in (0.5, 1.0, 2.0):
        law = PressureDahlLaw(**{**BASE, "G_D": 2e10}, n_D=n_D)
        c0 = float(law.threshold_at(0.01))
        s = LawState(np.array([0.01, 0.01]), np.array([3 * c0, -3 * c0]), np.zeros(2))
        excess = []
        for g in np.linspace(0.01, 0.2, 200)[1:]:
            _, K, s = law.update(s, np.array([g, 0.02 - g]))
            assert np.all(np.isfinite(K)) and np.all(np.isfinite(s.tau_D))
            excess.append(s.tau_D[0] / float(law.threshold_at(g)) - 1.0)
        excess = np.array(excess)
        above = excess[: np.argmax(excess < 1e-3) + 1]  # then it follows the rising threshold
        assert np.all(np.diff(above) < 0)
        # the exact return path (it then lags slightly below the rising threshold)
        ref = ode_tau_D(law, 0.01, 3 * c0, 0.2)
        assert s.tau_D[0] == pytest.approx(ref, rel=1e-5)
        if n_D <= 1:  # n_D = 2 returns algebraically (|u| ~ 1/(k x)) and lags more
            assert s.tau_D[0] == pytest.approx(float(law.threshold_at(0.2)), rel=3e-2)  # lag ~ (dc/dgamma)/G_D
        assert np.all(s.dissipated > 0)


def test_tangent_close_to_finite_difference():
    law = PressureDahlLaw(**BASE)
    s = LawState(np.array([0.02, -0.05]), np.array([10e6, -40e6]), np.zeros(2))
    g1 = np.array([0.04, -0.08])
    _, K, _ = law.update(s, g1)
    h = 1e-7
    fd = (law.update(s, g1 + h)[0] - law.update(s, g1 - h)[0]) / (2 * h)
    np.testing.assert_allclose(K, fd, rtol=1e-3)  # end-point slope vs algorithmic derivative: O(h^2)


def _pressure_points(law, n=3000):
    rng = np.random.default_rng(0)
    g0 = rng.uniform(-0.1, 0.1, n)
    t0 = rng.uniform(-1, 1, n) * law.threshold_at(g0)
    t0[:30] = 1.5 * law.threshold_at(g0[:30])  # above the threshold
    d0 = rng.uniform(0, 1e6, n)
    g1 = g0 + rng.normal(0, 0.003, n)
    g1[30:40] = g0[30:40]  # zero increments
    args = (law.G_E, law.G_D, law.mu_D, law.P0, law.R, law.n_D, law.G_NL, law.max_threshold_change,
            int(law.max_substeps))
    return (g0, t0, d0, g1), args


def _run(kernel, points, args):
    bufs = [np.empty(points[0].size) for _ in range(4)]
    kernel(*points, *args, *bufs)
    return bufs


@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.0])
def test_pressure_kernel_matches_numpy(n_D):
    """The serial kernel against the numpy reference (the parallel one runs its loop body:
    test_dahl.test_parallel_kernels_are_the_serial_loop_over_prange; compiled: the slow test below)."""
    from constitutive import integrate

    law = PressureDahlLaw(**BASE, n_D=n_D, G_NL=1e10)
    (g0, t0, d0, g1), args = _pressure_points(law)
    out = _run(integrate.pressure_dahl_update_serial, (g0, t0, d0, g1), args)
    tau, K, s1 = law.update(LawState(g0, t0, d0), g1, backend="numpy")
    for a, b in zip(out, (tau, K, s1.tau_D, s1.dissipated)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-6)
    m = integrate.pressure_substeps(g0, g1, law.P0, law.R, law.max_threshold_change, int(law.max_substeps))
    np.testing.assert_array_equal(
        m, integrate.pressure_substeps_numpy(g0, g1, law.P0, law.R, law.max_threshold_change, law.max_substeps))
    assert m.max() > 1 and m.min() == 1  # the points really have different substep counts


@pytest.mark.slow
@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.0])
def test_pressure_parallel_kernel_repeats_the_serial_one(n_D):
    from constitutive import integrate

    points, args = _pressure_points(PressureDahlLaw(**BASE, n_D=n_D, G_NL=1e10))
    for a, b in zip(_run(integrate.pressure_dahl_update_serial, points, args),
                    _run(integrate.pressure_dahl_update_parallel, points, args)):
        np.testing.assert_array_equal(a, b)


def test_pressure_point_does_not_depend_on_the_other_points():
    """A point's update is the same alone as in a call with points needing many more substeps."""
    law = PressureDahlLaw(**BASE, n_D=0.5)
    g0 = np.array([0.01, -0.12, 0.05])
    g1 = np.array([0.0105, 0.12, 0.049])  # the second point crosses zero over a large increment
    t0 = 0.5 * law.threshold_at(g0)
    together = law.update(LawState(g0, t0, np.zeros(3)), g1)
    for backend in ("numba", "numpy"):
        for i in (0, 2):
            alone = law.update(LawState(g0[i:i + 1], t0[i:i + 1], np.zeros(1)), g1[i:i + 1], backend=backend)
            np.testing.assert_allclose(alone[0], together[0][i:i + 1], rtol=1e-13)
            np.testing.assert_allclose(alone[2].dissipated, together[2].dissipated[i:i + 1], rtol=1e-13)


def test_pressure_path_is_the_update_walk():
    """stress_history (path kernel) = one single-point update per sample, exactly; shapes kept."""
    law = PressureDahlLaw(**BASE, n_D=1.5, nonlinear_elasticity=True)
    g = 0.15 * np.sin(np.linspace(0, 4 * np.pi, 401)) * np.linspace(1.0, 0.5, 401)
    s = law.initial_state(())
    walk = np.empty(g.size)
    for i, gi in enumerate(g):
        walk[i], _, s = law.update(s, np.asarray(gi))
    np.testing.assert_array_equal(law.stress_history(g), walk)
    s2 = law.initial_state((3, 4))
    tau, K, s3 = law.update(s2, np.full((3, 4), 0.01))
    assert tau.shape == K.shape == s3.gamma.shape == s3.tau_D.shape == s3.dissipated.shape == (3, 4)
    np.testing.assert_allclose(tau, law.update(s2, np.full((3, 4), 0.01), backend="numpy")[0], rtol=1e-14)
    with pytest.raises(ValueError, match="backend must be"):
        law.update(s2, np.zeros((3, 4)), backend="cuda")


def test_bad_pressure_law_input():
    with pytest.raises(ValueError, match=r"R \(Pa, >= 0\)"):
        PressureDahlLaw(**{**BASE, "R": -1.0})
    with pytest.raises(ValueError, match="G_NL must be 0 when nonlinear_elasticity"):
        PressureDahlLaw(**BASE, G_NL=1.0, nonlinear_elasticity=True)
    with pytest.raises(ValueError, match=r"P0 \(Pa, >= 0\)"):
        PressureDahlLaw(**{**BASE, "P0": float("nan")})


def test_linear_elastic():
    law = LinearElastic(G=1e8)
    tau, K, s = law.update(law.initial_state(3), np.array([0.0, 1e-3, -2e-3]))
    np.testing.assert_array_equal(tau, [0.0, 1e5, -2e5])
    assert np.all(K == 1e8) and np.all(s.dissipated == 0)
    assert law.free_energy(s)[2] == pytest.approx(0.5 * 1e8 * 4e-6)
    assert law.complex_modulus(0.01) == 1e8 + 0j
    assert np.shape(law.complex_modulus(np.ones((2, 3)))) == (2, 3)
    with pytest.raises(ValueError, match=r"G \(Pa, > 0\)"):
        LinearElastic(G=0.0)


def test_viscoelastic_is_frequency_domain_only():
    law = Viscoelastic(G=1e6, eta=0.5)
    assert law.complex_modulus(0.01) == 1e6 + 5e5j
    np.testing.assert_array_equal(law.complex_modulus([0.1, 0.2]), [1e6 + 5e5j] * 2)
    with pytest.raises(ValueError, match="frequency-domain law"):
        law.update(law.initial_state(2), np.zeros(2))
    with pytest.raises(ValueError, match="frequency-domain law"):
        law.stress_history(np.zeros(3))
    with pytest.raises(ValueError, match=r"eta \(loss factor, >= 0\)"):
        Viscoelastic(G=1e6, eta=-0.1)
