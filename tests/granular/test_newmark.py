"""Newmark / HHT against closed forms: linear SDOF/MDOF, forced damped SDOF, elastoplastic SDOF."""

import numpy as np
import pytest
import scipy.sparse as sp

from beamdamp.newmark import Newmark, NewtonDivergence, average_acceleration, hht, integrate

from .reference_newmark import Structure   # the Python Newton loops (the compiled steps' reference)


def linear(K, C=None, M=None):
    K = np.atleast_2d(np.asarray(K, dtype=float))
    M = np.eye(K.shape[0]) if M is None else M
    return Structure(M=M, C=C, internal=lambda u, s: (K @ u, K, s),
                     energy=lambda u, s: (0.5 * u @ (K @ u), 0.0))


def test_average_acceleration_is_exact_discrete_cosine():
    # trapezoidal rule: |amplification| = 1 and discrete frequency tan(w_h dt/2) = w dt/2
    w, dt = 2 * np.pi, 0.05
    r = integrate(linear([[w * w]]), [1.0], [0.0], dt=dt, n_steps=400)
    w_h = 2.0 / dt * np.arctan(w * dt / 2.0)
    assert np.allclose(r.u[:, 0], np.cos(w_h * r.t), atol=1e-10)
    period_error = w / w_h - 1.0
    assert period_error == pytest.approx((w * dt) ** 2 / 12, rel=0.02)   # leading term
    assert r.energy.balance_error < 1e-12
    assert np.ptp(r.kinetic + r.elastic) < 1e-12 * r.work_in[0]


@pytest.mark.parametrize("scheme", [average_acceleration(), hht(-0.1)])
def test_second_order_convergence(scheme):
    w = 2 * np.pi
    errors = []
    for n in (50, 100, 200, 400):
        dt = 1.0 / n
        r = integrate(linear([[w * w]]), [1.0], [0.0], dt=dt, n_steps=n, scheme=scheme)
        errors.append(abs(r.u[-1, 0] - np.cos(w * 1.0)) + abs(r.v[-1, 0] + w * np.sin(w)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9) and np.all(orders < 2.2), orders


def test_hht_spectral_radius_at_infinity():
    # HHT: rho_inf = (1 + alpha)/(1 - alpha) for w dt -> infinity (Hilber et al. 1977)
    alpha = -0.2
    r = integrate(linear([[1e12]]), [1.0], [0.0], dt=1.0, n_steps=200, scheme=hht(alpha))
    E = r.kinetic + r.elastic
    # a double root at infinity (Jordan block): energy ~ n^2 rho^(2n)
    rho = ((E[200] / 200**2) / (E[100] / 100**2)) ** (1.0 / 200)
    assert rho == pytest.approx((1 + alpha) / (1 - alpha), rel=1e-3)


def test_unconditionally_stable_mdof_far_above_highest_period():
    # chain of 30 springs, w_max dt ~ 1e4: average acceleration keeps the energy exactly
    n = 30
    k = 1e10
    K = sp.diags([2 * k * np.ones(n), -k * np.ones(n - 1), -k * np.ones(n - 1)], [0, 1, -1]).tocsc()
    M = sp.identity(n, format="csc")
    s = Structure(M=M, internal=lambda u, st: (K @ u, K, st), energy=lambda u, st: (0.5 * u @ (K @ u), 0.0))
    rng = np.random.default_rng(1)
    w_max = np.sqrt(4 * k)
    r = integrate(s, rng.normal(size=n), rng.normal(size=n), dt=1e4 / w_max, n_steps=500)
    assert np.all(np.isfinite(r.u))
    assert r.energy.balance_error < 1e-10
    assert np.ptp(r.kinetic + r.elastic) < 1e-10 * r.work_in[0]


def test_forced_damped_sdof_steady_amplitude_and_energy():
    m, k, c, F, Om = 1.0, (2 * np.pi * 10) ** 2, 2.0, 3.0, 2 * np.pi * 8
    s = linear([[k]], C=np.array([[c]]))
    dt = 1.0 / (8 * 400)
    r = integrate(s, [0.0], [0.0], dt=dt, n_steps=8 * 400 * 6, force=lambda t: np.array([F * np.sin(Om * t)]))
    X = F / np.hypot(k - m * Om**2, c * Om)
    last = r.u[-400:, 0]
    assert 0.5 * np.ptp(last) == pytest.approx(X, rel=2e-3)
    e = r.energy
    assert e.balance_error < 1e-10
    assert e.viscous > 0


class ElastoPlastic:
    """Elastic-perfectly plastic spring k, yield force F_y; state (u_p, dissipated); exact return map."""

    def __init__(self, k, F_y):
        self.k, self.F_y = k, F_y

    def internal(self, u, st):
        u_p, D = st
        f = self.k * (u[0] - u_p)
        if abs(f) <= self.F_y:
            return np.array([f]), np.array([[self.k]]), st
        u_p_new = u[0] - np.sign(f) * self.F_y / self.k
        return np.array([np.sign(f) * self.F_y]), np.array([[0.0]]), (u_p_new, D + self.F_y * abs(u_p_new - u_p))

    def energy(self, u, st):
        return 0.5 * self.k * (u[0] - st[0]) ** 2, st[1]


def test_elastoplastic_sdof_dissipation_matches_closed_form():
    # from rest at u=0 with v0: yields once, dissipates 1/2 m v0^2 - 1/2 k u_y^2 exactly
    m, k, F_y, v0 = 1.0, 1e4, 1.0, 0.05
    law = ElastoPlastic(k, F_y)
    s = Structure(M=np.eye(1), internal=law.internal, energy=law.energy)
    T = 2 * np.pi / np.sqrt(k / m)
    r = integrate(s, [0.0], [v0], state0=(0.0, 0.0), dt=T / 400, n_steps=4000)
    exact = 0.5 * m * v0**2 - 0.5 * F_y**2 / k
    assert r.energy.dissipated == pytest.approx(exact, rel=2e-3)
    assert r.energy.balance_error < 5e-3
    assert np.all(np.diff(r.dissipated) >= -1e-15)
    assert r.newton.max() <= 6
    # elastic oscillation afterwards about the offset u_p, amplitude u_y
    assert 0.5 * np.ptp(r.u[-800:, 0]) == pytest.approx(F_y / k, rel=1e-3)


def test_bad_input_messages():
    s = linear([[1.0]])
    with pytest.raises(ValueError, match="alpha"):
        hht(-0.5)
    with pytest.raises(ValueError, match="dt"):
        Newmark(s, [1.0], [0.0]).step(0.0)
    with pytest.raises(ValueError, match="n_steps"):
        integrate(s, [1.0], [0.0], dt=0.1, n_steps=0)


def test_newton_failure_is_reported():
    def internal(u, st):
        return np.array([np.nan]), np.eye(1), st
    s = Structure(M=np.eye(1), internal=lambda u, st: (u * 0 + (np.nan if abs(u[0]) > 0.5 else 0.0), np.eye(1), st),
                  energy=lambda u, st: (0.0, 0.0))
    with pytest.raises(NewtonDivergence, match="Newton"):
        integrate(s, [0.4], [10.0], dt=0.1, n_steps=5, max_halvings=2)


# ---------------------------------------------------------------- energy-consistent scheme
def with_mean(structure, K=None, law=None):
    """Add internal_mean to a Structure: linear K, or an elastoplastic law (exact path mean)."""
    if K is not None:
        structure.internal_mean = lambda u_n, u, st: (K @ (0.5 * (u_n + u)), K, st)
    else:
        def mean(u_n, u, st):
            f1, k1, trial = law.internal(u, st)
            du = u[0] - u_n[0]
            if abs(du) < 1e-300:
                return f1, k1, trial
            psi0, D0 = law.energy(u_n, st)
            psi1, D1 = law.energy(u, trial)
            fm = (psi1 - psi0 + D1 - D0) / du
            return np.array([fm]), np.array([[2 * max((f1[0] - fm) / du, 0.0)]]), trial
        structure.internal_mean = mean
    return structure


def test_energy_consistent_equals_average_acceleration_for_linear():
    from beamdamp.newmark import energy_consistent

    w = 2 * np.pi
    K = np.array([[w * w]])
    a = integrate(linear(K), [1.0], [0.3], dt=0.05, n_steps=200)
    b = integrate(with_mean(linear(K), K=K), [1.0], [0.3], dt=0.05, n_steps=200, scheme=energy_consistent())
    assert np.allclose(a.u, b.u, atol=1e-12)
    assert b.energy.balance_error < 1e-12


def test_energy_consistent_theta_damps_unresolved_mode_and_books_it():
    # for 1 << omega dt << 1/theta the amplitude falls by sqrt((1 - 2 theta)/(1 + 2 theta)) a step
    # (eigenvalues of the recurrence); the energy lost is booked exactly as `algorithmic`
    from beamdamp.newmark import energy_consistent

    theta = 0.02
    K = np.array([[1e4]])          # omega dt = 100
    r = integrate(with_mean(linear(K), K=K), [1.0], [0.0], dt=1.0, n_steps=400, scheme=energy_consistent(theta))
    E = r.kinetic + r.elastic
    # nearly double root: energy ~ n^2 rho^(2n)
    rho = ((E[400] / 400**2) / (E[300] / 300**2)) ** (1 / 100)
    assert rho == pytest.approx((1 - 2 * theta) / (1 + 2 * theta), rel=1e-3)
    assert r.energy.balance_error < 1e-10
    assert r.energy.algorithmic == pytest.approx(r.work_in[0] - E[-1], rel=1e-9)


def test_energy_consistent_elastoplastic_closes_to_roundoff():
    from beamdamp.newmark import energy_consistent

    m, k, F_y, v0 = 1.0, 1e4, 1.0, 0.05
    law = ElastoPlastic(k, F_y)
    s = with_mean(Structure(M=np.eye(1), internal=law.internal, energy=law.energy), law=law)
    T = 2 * np.pi / np.sqrt(k / m)
    r = integrate(s, [0.0], [v0], state0=(0.0, 0.0), dt=T / 50, n_steps=500, scheme=energy_consistent())
    assert r.energy.balance_error < 1e-10
    assert r.energy.dissipated == pytest.approx(0.5 * m * v0**2 - 0.5 * F_y**2 / k, rel=1e-2)


def test_energy_consistent_second_order():
    from beamdamp.newmark import energy_consistent

    w = 2 * np.pi
    K = np.array([[w * w]])
    errors = []
    for n in (50, 100, 200):
        r = integrate(with_mean(linear(K), K=K), [1.0], [0.0], dt=1.0 / n, n_steps=n, scheme=energy_consistent())
        errors.append(abs(r.u[-1, 0] - 1.0))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9), orders
