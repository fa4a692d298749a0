"""DahlLaw against oracles: the closed-form steady loop of docs/design.md, an independent ODE solver
(scipy solve_ivp), finite differences, re-sampled paths and the energy balance."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import solve_ivp

from constitutive import DahlLaw, LawState, loop_metrics
from constitutive import integrate

PAPER = dict(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=929e6)


def design_oracle(c, G_D, gamma_m):
    """docs/design.md, verbatim: tau_a = c tanh(G_D gamma_m / c),
    E_diss = 2[2 gamma_m c - (c + tau_a)(c/G_D)(1 - exp(-2 G_D gamma_m/c))]."""
    tau_a = c * math.tanh(G_D * gamma_m / c)
    e = 2 * (2 * gamma_m * c - (c + tau_a) * (c / G_D) * (-math.expm1(-2 * G_D * gamma_m / c)))
    return tau_a, e


def steady_cycle(law, gamma_m, tau_a):
    """One steady cycle -gm -> +gm -> -gm from the cusp state; returns (tau at +gm, state after)."""
    s = LawState(np.array([-gamma_m]), np.array([-tau_a]), np.zeros(1))
    _, _, s = law.update(s, np.array([gamma_m]))
    tau_top = s.tau_D[0]
    _, _, s = law.update(s, np.array([-gamma_m]))
    return tau_top, s


@pytest.mark.parametrize("gamma_m", [1e-7, 1e-4, 1e-2, 0.15, 0.5])
@pytest.mark.parametrize("ratio", [1e-4, 1e-2, 1.0, 30.0, 1e3])  # G_D gamma_m / (mu_D P)
@pytest.mark.parametrize("G_E,G_NL", [(0.0, 0.0), (2.3e9, 0.0), (2.3e9, 5e10)])
def test_steady_loop_closed_form(gamma_m, ratio, G_E, G_NL):
    G_D, mu_D = 9.7e9, 0.24
    P = G_D * gamma_m / (ratio * mu_D)
    law = DahlLaw(G_E=G_E, G_D=G_D, mu_D=mu_D, P=P, G_NL=G_NL)
    tau_a, e_diss = design_oracle(mu_D * P, G_D, gamma_m)
    tau_top, s = steady_cycle(law, gamma_m, tau_a)
    # the cusp is a fixed point of the half cycle; elastic parts are conservative
    assert tau_top == pytest.approx(tau_a, rel=1e-12, abs=1e-14 * mu_D * P)
    assert s.tau_D[0] == pytest.approx(-tau_a, rel=1e-12, abs=1e-14 * mu_D * P)
    # dissipation over the cycle; the oracle itself loses ~eps/ratio^2 to cancellation
    rel = 1e-9 + 1e-15 / ratio ** 2
    assert s.dissipated[0] == pytest.approx(e_diss, rel=rel)


def test_loop_metrics_converge_second_order_to_closed_form():
    law = DahlLaw(**PAPER)
    gm = 0.15
    tau_a, e_exact = design_oracle(law.mu_D * law.P, law.G_D, gm)
    errors = []
    for n in (200, 400, 800):
        t = np.linspace(0.0, 4.0, 4 * n + 1)
        g = gm * np.sin(2 * np.pi * t)
        tau = law.stress_history(g)
        keep = t >= 1.0  # drop the virgin first cycle
        m = loop_metrics(g[keep], tau[keep])
        assert m.n_cycles == 3
        errors.append(abs(m.e_diss - e_exact) / e_exact)
        assert m.gamma_m == pytest.approx(gm, rel=1e-12)
        assert m.tau_m == pytest.approx(tau_a + law.G_E * gm, rel=1e-4)
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(order > 1.8), (errors, order)


def test_paper_nominal_triplet_energy():
    """Paper Sec. energy dissipation: the nominal triplet, in the paper's (doubled) stress
    convention, goes with E_diss ~ 114 J/cm^3, E_stored ~ 45 J/cm^3, eta ~ 0.40 (from DEM loops)."""
    law = DahlLaw(**PAPER)
    t = np.linspace(0.0, 3.0, 3 * 2000 + 1)
    g = 0.15 * np.sin(2 * np.pi * t)
    m = loop_metrics(g[t >= 1], law.stress_history(g)[t >= 1])
    assert m.e_diss / 1e6 == pytest.approx(114.0, rel=0.03)   # found: 113.3 J/cm^3
    assert m.e_stored / 1e6 == pytest.approx(45.0, rel=0.08)  # found: 42.6 J/cm^3
    assert m.eta == pytest.approx(0.40, rel=0.08)             # found: 0.42


def ode_oracle(gamma0, tau_D0, gamma1, c, G_D, n_D):
    s = math.copysign(1.0, gamma1 - gamma0)

    def rhs(_, y):
        u = 1.0 - s * y[0] / c
        return [G_D * math.copysign(abs(u) ** n_D, u)]

    def plateau(_, y):  # u -> 0: the rate is not Lipschitz there for n_D < 1; stop just before
        return 1.0 - s * y[0] / c - 1e-11

    plateau.terminal = True
    sol = solve_ivp(rhs, (gamma0, gamma1), [tau_D0], method="DOP853", rtol=1e-12, atol=1e-12 * c,
                    events=plateau if n_D < 1 else None)
    return s * c if sol.status == 1 else sol.y[0, -1]


@pytest.mark.parametrize("n_D", [0.05, 0.3, 0.5, 0.9, 1.0, 1.0 + 1e-9, 1.5, 2.0, 2.0 + 1e-10, 3.0, 4.0])
@pytest.mark.parametrize("tau_D0_over_c", [-0.99, -0.3, 0.0, 0.7])
@pytest.mark.parametrize("dg", [2e-3, -5e-3, 0.3])
def test_increment_matches_ode(n_D, tau_D0_over_c, dg):
    c, G_D = 0.24 * 929e6, 9.7e9
    law = DahlLaw(G_E=0.0, G_D=G_D, mu_D=0.24, P=929e6, n_D=n_D)
    g0 = 0.01
    s = LawState(np.array([g0]), np.array([tau_D0_over_c * c]), np.zeros(1))
    tau, _, _ = law.update(s, np.array([g0 + dg]))
    ref = ode_oracle(g0, tau_D0_over_c * c, g0 + dg, c, G_D, n_D)
    assert tau[0] == pytest.approx(ref, rel=1e-8, abs=1e-8 * c)


def test_n_below_one_reaches_plateau_in_finite_strain():
    c, G_D, n = 0.24 * 929e6, 9.7e9, 0.5
    law = DahlLaw(G_E=0.0, G_D=G_D, mu_D=0.24, P=929e6, n_D=n)
    x_star = c / ((1 - n) * G_D)  # from u0 = 1: u^(1-n) = 1 - (1-n) k x
    s = law.initial_state(2)
    tau, tangent, _ = law.update(s, np.array([0.999 * x_star, 1.001 * x_star]))
    assert tau[0] < c and tangent[0] > 0
    assert tau[1] == c and tangent[1] == 0.0


@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.5])
def test_tangent_is_finite_difference(n_D):
    law = DahlLaw(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=929e6, n_D=n_D, G_NL=3e10)
    c = law.threshold
    g0 = np.array([0.0, 0.01, -0.02, 0.05])
    t0 = np.array([0.0, 0.5 * c, -0.9 * c, 0.99 * c])
    g1 = g0 + np.array([0.01, -0.013, 0.004, -0.05])
    s = LawState(g0, t0, np.zeros(4))
    _, K, _ = law.update(s, g1)
    h = 1e-7
    fd = (law.update(s, g1 + h)[0] - law.update(s, g1 - h)[0]) / (2 * h)
    np.testing.assert_allclose(K, fd, rtol=1e-6)


# ---------------------------------------------------------------- properties (hypothesis)
law_params = st.fixed_dictionaries(dict(
    G_E=st.floats(0.0, 1e10), G_D=st.floats(1e6, 1e11), mu_D=st.floats(0.01, 2.0),
    P=st.floats(1e3, 2e9), n_D=st.sampled_from([0.3, 1.0, 1.7, 3.0])))
paths = st.lists(st.floats(-0.3, 0.3), min_size=1, max_size=12)


@settings(max_examples=60, deadline=None)
@given(law_params, paths)
def test_bound_and_closed_cycle_dissipation(params, path):
    law = DahlLaw(**params)
    c = law.threshold
    g = np.array([0.0] + path + [0.0])
    s = law.initial_state(())
    lo = hi = 0.0  # tau is monotone along a monotone step: Riemann sums bracket the work
    tau_prev = 0.0
    for g0, g1 in zip(g[:-1], g[1:]):
        for gf in np.linspace(g0, g1, 129)[1:]:  # re-sampled increment (exact)
            tau, _, s_new = law.update(s, np.asarray(gf))
            dg = gf - float(s.gamma)
            lo += min(tau_prev * dg, float(tau) * dg)
            hi += max(tau_prev * dg, float(tau) * dg)
            tau_prev, s = float(tau), s_new
            assert abs(float(s.tau_D)) <= c * (1 + 1e-12)
    # closed strain cycle: work = stored + dissipated, dissipation >= 0
    slack = 1e-9 * (abs(lo) + abs(hi)) + 1e-300
    stored_plus_diss = float(law.free_energy(s) + s.dissipated)
    assert lo - slack <= stored_plus_diss <= hi + slack
    assert float(s.dissipated) >= 0.0 and hi >= 0.0


@settings(max_examples=60, deadline=None)
@given(law_params, st.floats(-0.2, 0.2), st.floats(-1, 1), st.floats(-0.3, 0.3),
       st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8))
def test_resampling_monotone_path_is_exact(params, g0, t0, dg, cuts):
    law = DahlLaw(**params)
    s0 = LawState(np.array(g0), np.array(t0 * law.threshold), np.array(0.0))
    one = law.update(s0, np.array(g0 + dg))
    s = s0
    for f in sorted(cuts) + [1.0]:
        out = law.update(s, np.array(g0 + f * dg))
        s = out[2]
    assert float(out[0]) == pytest.approx(float(one[0]), rel=1e-9, abs=1e-9 * law.threshold)
    assert float(s.dissipated) == pytest.approx(float(one[2].dissipated), rel=1e-7,
                                                abs=1e-9 * law.threshold * abs(dg) + 1e-300)


# ---------------------------------------------------------------- extremes
def test_pressure_to_zero_hysteresis_vanishes():
    g = 0.1 * np.sin(np.linspace(0, 4 * np.pi, 101))
    for P in (0.0, 1e-300, 1e-10):
        law = DahlLaw(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=P)
        tau = law.stress_history(g)
        assert np.all(np.isfinite(tau))
        np.testing.assert_allclose(tau, 2.3e9 * g, atol=1e-9 + 0.24 * P)
        _, K, s = law.update(law.initial_state(3), np.array([0.0, 1e-3, -1e-3]))
        assert np.all(np.isfinite(K)) and np.all(np.isfinite(s.dissipated))


def test_above_threshold_relaxes_back_without_nan():
    """tau_D above mu_D P (the state of a law at a higher pressure, then the pressure drops)."""
    high = DahlLaw(G_E=0.0, G_D=9.7e9, mu_D=0.24, P=929e6)
    for n_D in (0.5, 1.0, 2.0):
        low = DahlLaw(G_E=0.0, G_D=9.7e9, mu_D=0.24, P=100e6, n_D=n_D)
        s = LawState(np.zeros(2), np.full(2, 0.9 * high.threshold), np.zeros(2))
        g = np.zeros(2)
        for _ in range(200):
            g = g + np.array([1e-2, -1e-2])
            tau, K, s = low.update(s, g)
            assert np.all(np.isfinite(tau)) and np.all(np.isfinite(K))
        # n_D <= 1: exponential or finite-strain return; n_D = 2: |u| ~ 1/(k x), k x = 808 here
        rel = 2e-3 if n_D > 1 else 1e-6
        assert tau[0] == pytest.approx(low.threshold, rel=rel)
        assert tau[1] == pytest.approx(-low.threshold, rel=rel)
        assert np.all(s.dissipated >= 0)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs,match", [
    (dict(G_E=-1.0), r"G_E \(Pa, >= 0\) must be >= 0"),
    (dict(G_D=0.0), r"G_D \(Pa, > 0\) must be > 0"),
    (dict(G_D=float("inf")), r"G_D .* must be finite"),
    (dict(mu_D=0.0), r"mu_D \(> 0\) must be > 0"),
    (dict(P=-1.0), r"P \(Pa, >= 0\)"),
    (dict(P=float("nan")), r"P .* must be finite"),
    (dict(n_D=0.0), r"n_D \(> 0\) must be > 0"),
    (dict(n_D=-1.0), r"n_D"),
    (dict(G_NL=-1.0), r"G_NL"),
    (dict(G_E="abc"), r"G_E .* must be a real number"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DahlLaw(**{**PAPER, **kwargs})


def test_bad_arrays():
    law = DahlLaw(**PAPER)
    with pytest.raises(ValueError, match=r"gamma_new: shape \(3,\) does not match the state shape \(4,\)"):
        law.update(law.initial_state(4), np.zeros(3))
    with pytest.raises(ValueError, match="gamma_new must be finite"):
        law.update(law.initial_state(2), np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="gamma must be a 1D array"):
        law.stress_history(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="backend must be"):
        law.update(law.initial_state(2), np.zeros(2), backend="cuda")
    with pytest.raises(ValueError, match="state must be a LawState"):
        law.update((np.zeros(2),) * 3, np.zeros(2))


# ---------------------------------------------------------------- implementations agree
def _dahl_points(n=5000):
    rng = np.random.default_rng(0)
    c, G_D, G_E, G_NL = 2.2e8, 9.7e9, 2.3e9, 1e10
    g0 = rng.uniform(-0.1, 0.1, n)
    t0 = rng.uniform(-1, 1, n) * c
    t0[:50] = 1.5 * c  # above the threshold
    d0 = rng.uniform(0, 1e6, n)
    g1 = g0 + rng.normal(0, 0.01, n)
    g1[50:60] = g0[50:60]  # zero increments
    return (g0, t0, d0, g1), (G_E, G_D, c, G_NL)


def _run(kernel, points, args):
    bufs = [np.empty(points[0].size) for _ in range(4)]
    kernel(*points, *args, *bufs)
    return bufs


@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.0, 3.3])
def test_serial_kernel_matches_numpy(n_D):
    (g0, t0, d0, g1), (G_E, G_D, c, G_NL) = _dahl_points()
    out = _run(integrate.dahl_update_serial, (g0, t0, d0, g1), (G_E, G_D, c, n_D, G_NL))
    tD, KD, dD = integrate.dahl_increment_numpy(g0, t0, g1, c, G_D, n_D)
    ref = [tD + (G_E + G_NL * g1 ** 2) * g1, KD + G_E + 3 * G_NL * g1 ** 2, tD, d0 + dD]
    for a, b in zip(out, ref):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-6)


def _loop(kernel) -> str:
    """A kernel's source after its docstring, prange read as range."""
    import inspect

    return inspect.getsource(kernel.py_func).split('"""')[2].replace("numba.prange(", "range(")


@pytest.mark.parametrize("name", ["dahl_update", "pressure_dahl_update"])
def test_parallel_kernels_are_the_serial_loop_over_prange(name):
    """The parallel kernels run the serial ones' loop body unchanged (the compiled agreement, which
    compiles the prange kernels: ~20 s each, is the slow test below); same Numba options but parallel."""
    serial, parallel = getattr(integrate, f"{name}_serial"), getattr(integrate, f"{name}_parallel")
    import inspect

    assert "numba.prange(" in inspect.getsource(parallel.py_func) and _loop(parallel) == _loop(serial)
    assert {**parallel.targetoptions, "parallel": False} == {**serial.targetoptions, "parallel": False}
    assert parallel.targetoptions["parallel"] is True


@pytest.mark.slow
@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.0, 3.3])
def test_parallel_kernel_repeats_the_serial_one(n_D):
    points, (G_E, G_D, c, G_NL) = _dahl_points()
    args = (G_E, G_D, c, n_D, G_NL)
    for a, b in zip(_run(integrate.dahl_update_serial, points, args), _run(integrate.dahl_update_parallel, points, args)):
        np.testing.assert_array_equal(a, b)


def test_state_shape_preserved():
    law = DahlLaw(**PAPER)
    s = law.initial_state((3, 4))
    tau, K, s2 = law.update(s, np.full((3, 4), 1e-3))
    assert tau.shape == K.shape == s2.gamma.shape == s2.tau_D.shape == s2.dissipated.shape == (3, 4)
    tau_np, K_np, s_np = law.update(s, np.full((3, 4), 1e-3), backend="numpy")
    np.testing.assert_allclose(tau, tau_np, rtol=1e-14)
    assert law.G_T == pytest.approx(12.0e9)


# at a = 1e-7, u0 = 1 the oracle's integrand (1 - u)^2 ~ 1e-14 is itself at round-off: quad warns
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("n_D", [0.5, 1.0, 2.0, 3.0])
@pytest.mark.parametrize("a", [1e-7, 5e-4, 0.9999e-3, 1.0001e-3, 0.019, 0.021, 0.3, 5.0])
@pytest.mark.parametrize("u0", [0.01, 0.5, 1.0, 1.5, 1.99, -0.5])
def test_increment_dissipation_matches_quadrature(n_D, a, u0):
    """D = int c (1 - u)(1 - sgn(u)|u|^n_D) dx along the increment (scipy quad of the rate),
    across the switches between the series / Gauss / closed-form evaluations."""
    from scipy.integrate import quad

    c, G_D = 2.2e8, 9.7e9
    k = G_D / c
    dx = a / k
    law = DahlLaw(G_E=0.0, G_D=G_D, mu_D=0.22, P=1e9, n_D=n_D)
    s = LawState(np.array([0.0]), np.array([(1.0 - u0) * c]), np.zeros(1))  # loading: u = 1 - tau_D/c
    # u(x) from the ODE du/dx = -k sgn(u)|u|^n, integrated by the law itself on a fine sub-path
    xs = np.linspace(0.0, dx, 4001)
    many = LawState(np.zeros(xs.size), np.full(xs.size, (1.0 - u0) * c), np.zeros(xs.size))
    u = 1.0 - law.update(many, xs)[2].tau_D / c

    from scipy.interpolate import CubicSpline

    spline = CubicSpline(xs, u)

    def rate(x):
        ux = float(spline(x))
        return c * (1.0 - ux) * (1.0 - math.copysign(abs(ux) ** n_D, ux))

    ref, _ = quad(rate, 0.0, dx, epsabs=0.0, epsrel=1e-12, limit=500, points=xs[1:-1:100])
    D = float(law.update(s, np.array([dx]))[2].dissipated[0])
    # cubic interpolation of u on 4000 intervals: ~1e-10 relative where u is smooth, ~1e-8 across
    # the kink where n_D < 1 reaches the plateau
    assert D == pytest.approx(ref, rel=1e-7, abs=1e-300)


@settings(max_examples=80, deadline=None)
@given(law_params, st.floats(-0.3, 0.3), st.floats(-1.0, 1.0), st.lists(st.floats(-0.1, 0.1), min_size=1, max_size=10))
def test_bound_from_any_state_inside(params, g0, t0, steps):
    law = DahlLaw(**params)
    c = law.threshold
    s = LawState(np.array([g0]), np.array([t0 * c]), np.zeros(1))
    g = g0
    for dg in steps:
        g += dg
        _, _, s = law.update(s, np.array([g]))
        assert abs(s.tau_D[0]) <= c * (1 + 1e-12)
        assert s.dissipated[0] >= 0.0


@settings(max_examples=60, deadline=None)
@given(law_params, st.floats(0.0, 1e11), st.floats(-0.2, 0.2), st.floats(-0.95, 0.95),
       st.floats(1e-4, 0.1), st.sampled_from([1.0, -1.0]))
def test_tangent_is_finite_difference_property(params, G_NL, g0, t0, dg, sign):
    law = DahlLaw(**params, G_NL=G_NL)
    s = LawState(np.array([g0]), np.array([t0 * law.threshold]), np.zeros(1))
    g1 = g0 + sign * dg
    _, K, _ = law.update(s, np.array([g1]))

    def fd(h):
        return float((law.update(s, np.array([g1 + h]))[0] - law.update(s, np.array([g1 - h]))[0])[0] / (2 * h))

    h = 1e-5 * dg
    fd_h, fd_h2 = fd(h), fd(h / 2)
    # truncation error of fd(h/2) ~ |fd(h) - fd(h/2)| / 3 (Richardson); round-off ~ eps |tau| / h
    tau = abs(float(law.update(s, np.array([g1]))[0][0]))
    bound = 2.0 * abs(fd_h - fd_h2) + 8 * 2.2e-16 * (tau + law.threshold) / h + 1e-9 * abs(K[0])
    assert abs(K[0] - fd_h2) <= bound
