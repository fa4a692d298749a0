"""The Dahl law under a prescribed mean-stress path (constitutive.pressure) against oracles that do
not come from its integrator: the closed-form steady loop at constant p, an ODE solve (scipy) of
the periodic loop under an oscillating p, the rigid-plastic limit, the symmetry of the loop."""

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from constitutive import DahlLaw, dahl_steady_loop
from constitutive.pressure import harmonic_response, pressure_complex_modulus, stress_under_pressure

# the example cantilever's effective-medium law (glass beads at 30 kPa, work-conjugate)
LAW = dict(G_E=18.07e6, G_D=39.42e6, mu_D=0.14, P=30e3)
GAMMA = np.geomspace(1e-7, 0.1, 13)   # G_D gamma / (mu_D P) from 1e-3 to 1e3


@pytest.mark.parametrize("n_D,G_NL", [(1.0, 0.0), (1.0, 5e9), (0.6, 0.0), (2.0, 1e9)])
def test_constant_pressure_is_the_law_complex_modulus(n_D, G_NL):
    law = DahlLaw(**LAW, n_D=n_D, G_NL=G_NL)
    r = harmonic_response(law, GAMMA, 0.0)
    np.testing.assert_allclose(r.G, law.complex_modulus(GAMMA), rtol=1e-10)
    # and the wrapper is the law's own modulus, bit for bit, where dp_m = 0
    G = pressure_complex_modulus(law, GAMMA, np.where(GAMMA > 1e-4, 0.0, 1.0))
    assert np.array_equal(G[GAMMA > 1e-4], law.complex_modulus(GAMMA[GAMMA > 1e-4]))


def test_constant_pressure_loop_closed_form():
    law = DahlLaw(**LAW)
    r = harmonic_response(law, GAMMA, 0.0)
    tau_a, e_diss = dahl_steady_loop(law.threshold, law.G_D, GAMMA)
    np.testing.assert_allclose(r.E_diss, e_diss, rtol=1e-9)
    np.testing.assert_allclose(r.tau_m, tau_a + law.G_E * GAMMA, rtol=1e-12)
    np.testing.assert_allclose(r.loss_factor, e_diss / (np.pi * (tau_a + law.G_E * GAMMA) * GAMMA), rtol=1e-9)
    assert np.all(r.passes <= 3)      # the cycle map is affine for n_D = 1


def _ode_loop(law, ga, dp, phase):
    """Periodic steady loop by scipy (LSODA, rtol 1e-12) of d tau_D / d theta = G_D gamma' rate, with
    the periodic start from two solves (the cycle map is affine for n_D = 1). Returns G', G''."""
    c = lambda th: law.mu_D * max(law.P + dp * np.sin(th + phase), 0.0)  # noqa: E731

    def rhs(th, y):
        gdot = ga * np.cos(th)
        s = np.sign(gdot)
        ci = c(th)
        if ci <= 0.0:
            return [0.0]
        return [law.G_D * gdot * (1.0 - s * y[0] / ci)]

    def cycle(t0):
        sols = []
        y = t0
        for a, b in ((-np.pi / 2, np.pi / 2), (np.pi / 2, 3 * np.pi / 2)):
            sol = solve_ivp(rhs, (a, b), [y], method="LSODA", rtol=1e-12, atol=1e-9 * law.mu_D * law.P,
                            dense_output=True)
            sols.append(sol)
            y = sol.y[0, -1]
        return y, sols

    f0, _ = cycle(0.0)
    f1, _ = cycle(1.0)
    t_star = f0 / (1.0 - (f1 - f0))
    _, sols = cycle(t_star)
    tau_D = lambda th: sols[0].sol(th)[0] if th <= np.pi / 2 else sols[1].sol(th)[0]  # noqa: E731
    opts = dict(limit=400, epsabs=0.0, epsrel=1e-11)
    sin_part = sum(quad(lambda th: tau_D(th) * np.sin(th), a, b, **opts)[0]
                   for a, b in ((-np.pi / 2, np.pi / 2), (np.pi / 2, 3 * np.pi / 2)))
    cos_part = sum(quad(lambda th: tau_D(th) * np.cos(th), a, b, **opts)[0]
                   for a, b in ((-np.pi / 2, np.pi / 2), (np.pi / 2, 3 * np.pi / 2)))
    return law.G_E + sin_part / (np.pi * ga), cos_part / (np.pi * ga)


@pytest.mark.parametrize("ga,dp,phase", [(1e-4, 15e3, 0.0), (3e-4, 24e3, 0.4), (2e-5, -20e3, 1.2)])
def test_oscillating_pressure_against_ode(ga, dp, phase):
    """dp_m up to 0.8 P (an unjamming p path makes the ODE infinitely stiff as c -> 0: that case is
    checked in the saturated limit and by refinement below)."""
    law = DahlLaw(**LAW)
    G = complex(harmonic_response(law, ga, dp, phase, n_panels=128).G)
    Gp, Gpp = _ode_loop(law, ga, dp, phase)
    assert G.real == pytest.approx(Gp, rel=2e-6)
    assert G.imag == pytest.approx(Gpp, rel=2e-6)


def test_second_order_in_the_step():
    law = DahlLaw(**LAW, n_D=1.0)
    ref = complex(harmonic_response(law, 1e-4, 20e3, 0.3, n_panels=512).G)
    errors = [abs(complex(harmonic_response(law, 1e-4, 20e3, 0.3, n_panels=n).G) - ref) for n in (8, 16, 32)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.8), orders


def test_unjamming_cycle_converges():
    """dp_m = 1.5 P: p < 0 over a third of the cycle; finite, and the step refinement converges
    (at least first order: the threshold has a kink where p crosses 0)."""
    law = DahlLaw(**LAW)
    G = [complex(harmonic_response(law, 1e-4, 45e3, 0.0, n_panels=n).G) for n in (16, 32, 64, 512)]
    assert all(np.isfinite(g) for g in G)
    errors = [abs(g - G[-1]) for g in G[:-1]]
    assert errors[2] < 0.6 * errors[1] < 0.36 * errors[0]
    assert errors[2] < 1e-4 * abs(G[-1])


def test_even_in_the_pressure_amplitude():
    """Under -dp the loop is the point reflection of the loop under +dp half a period later: G* is even
    in dp_m and pi-periodic in the phase (module docstring of constitutive.pressure)."""
    law = DahlLaw(**LAW, n_D=0.8, G_NL=2e9)
    ga, dp, ph = 1e-4, 12e3, 0.7
    a = complex(harmonic_response(law, ga, dp, ph).G)
    assert complex(harmonic_response(law, ga, -dp, ph).G) == pytest.approx(a, rel=1e-10)
    assert complex(harmonic_response(law, ga, dp, ph + np.pi).G) == pytest.approx(a, rel=1e-10)
    # and it is a second-order effect: halving dp_m quarters the change
    g0 = complex(law.complex_modulus(ga))
    d1 = complex(harmonic_response(law, ga, 2e3, ph).G) - g0
    d2 = complex(harmonic_response(law, ga, 1e3, ph).G) - g0
    assert abs(d1 / d2) == pytest.approx(4.0, rel=0.01)


@pytest.mark.parametrize("dp_over_P,phase", [(0.5, 0.0), (0.8, 1.0), (1.5, 0.0), (2.0, 0.6)])
def test_rigid_plastic_limit(dp_over_P, phase):
    """G_D gamma_m >> mu_D P: tau_D = mu_D max(p, 0) sign(gamma_dot) nearly all the cycle, so
    E_diss -> mu_D gamma_m int max(p, 0) |cos theta| d theta: 4 mu_D P gamma_m while p > 0 throughout,
    whatever dp_m and the phase. The approach is O(1/a), a = G_D gamma_m / (mu_D P) (the Dahl
    spring's c/G_D at each reversal and re-jamming): ten times closer at ten times the strain."""
    law = DahlLaw(**LAW)
    dp = dp_over_P * law.P
    p = lambda th: max(law.P + dp * np.sin(th + phase), 0.0)  # noqa: E731
    per_strain = law.mu_D * quad(lambda th: p(th) * abs(np.cos(th)), -np.pi / 2, 3 * np.pi / 2,
                                 points=[np.pi / 2], limit=200)[0]
    if dp_over_P < 1:
        assert per_strain == pytest.approx(4 * law.mu_D * law.P, rel=1e-9)
    dev = []
    for ga in (0.1, 1.0):      # a ~ 1e3, 1e4
        r = harmonic_response(law, ga, dp, phase, n_panels=256)
        assert np.isfinite(r.G)
        dev.append(abs(r.E_diss / (per_strain * ga) - 1))
    assert dev[1] < 0.15 * dev[0] and dev[1] < 5e-4, dev


def test_path_at_constant_pressure_is_the_law():
    law = DahlLaw(**LAW, n_D=1.3)
    g = 2e-4 * np.sin(np.linspace(0, 6 * np.pi, 601)) * np.linspace(0.2, 1, 601)
    tau, D = stress_under_pressure(law, g, np.full(g.size, law.P))
    np.testing.assert_allclose(tau, law.stress_history(g), rtol=1e-13, atol=1e-12 * law.threshold)
    assert np.all(np.diff(D) >= 0)


def test_unjammed_path_is_finite_and_stress_free():
    law = DahlLaw(**LAW)
    t = np.linspace(0, 4 * np.pi, 801)
    g = 1e-3 * np.sin(t)
    p = law.P * (1 - 2 * np.sin(t))             # negative over part of each cycle
    tau, D = stress_under_pressure(law, g, p)
    assert np.all(np.isfinite(tau)) and np.all(np.isfinite(D))
    off = p <= 0
    np.testing.assert_allclose(tau[off], law.G_E * g[off], rtol=1e-12)


def test_refuses_laws_without_a_friction_limit():
    from constitutive import LinearElastic

    with pytest.raises(ValueError, match="friction limit"):
        harmonic_response(LinearElastic(1e6), 1e-4, 1e3)
