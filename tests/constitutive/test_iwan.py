"""The Masing/Iwan material point (constitutive.masing.MasingLaw) against its closed-form Masing loop.

Oracles that do not come from the law's Jenkins elements:
- the backbone tau_b(gamma) = G_max gamma / (1 + (|gamma|/gamma_r)^a) and the Masing rules (a branch
  from the reversal (gamma_rev, tau_rev) is tau_rev + 2 tau_b((gamma - gamma_rev)/2); a branch that
  meets the branch of an older cycle follows it; one that meets the backbone follows it), written
  below as a stack of reversal points (``masing_rules``);
- the law's backbone is the piecewise-linear interpolant of tau_b through its node strains
  (documented in the module): ``np.interp`` of the closed form there gives the exact discrete
  backbone, and the continuous closed forms are approached at second order in the node spacing;
- the steady loop at amplitude gamma_m: E_diss = 8 int_0^gamma_m tau_b - 4 gamma_m tau_b(gamma_m), in
  closed form for the hyperbolic backbone (a = 1, x = gamma_m / gamma_r):
  E_diss = 4 G_max gamma_r^2 [2 (x - ln(1 + x)) - x^2 / (1 + x)], eta = E_diss / (pi tau_m gamma_m);
- the first harmonic of the closed-form loop by scipy quadrature (complex modulus);
- small strains: the loop area grows like gamma_m^(2 + a), so G'' ~ gamma_m^a.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from constitutive.masing import MasingLaw

G_MAX, GAMMA_R = 5e8, 1e-3


def tau_b(g, a):
    """The closed-form backbone (Pa)."""
    g = np.asarray(g, dtype=float)
    return G_MAX * g / (1.0 + (np.abs(g) / GAMMA_R) ** a)


def nodes(law):
    """The node strains the module docstring states: geomspace(node_min, node_max, n), n per decade."""
    n = max(2, int(round(law.nodes_per_decade * math.log10(law.node_max / law.node_min))) + 1)
    return np.geomspace(law.node_min, law.node_max, n)


def interpolated_backbone(law):
    """The piecewise-linear interpolant of the law's closed-form backbone
    G_max gamma / (1 + (|gamma|/gamma_r)^a) through its nodes, flat beyond the last one."""
    gy = nodes(law)
    xs = np.concatenate([[0.0], gy])
    ys = np.concatenate([[0.0], law.G_max * gy / (1.0 + (gy / law.gamma_r) ** law.a)])
    return lambda g: np.sign(g) * np.interp(np.abs(g), xs, ys)


def masing_rules(path, F):
    """Stress along a strain path from the virgin state by the extended Masing rules on backbone F."""
    rev = []            # reversal points (gamma, tau), oldest first
    out = np.empty(len(path))
    g_prev, t_prev, direction = 0.0, 0.0, 0.0
    for i, g in enumerate(path):
        d = math.copysign(1.0, g - g_prev) if g != g_prev else 0.0
        if d != 0.0:
            if direction != 0.0 and d != direction:
                rev.append((g_prev, t_prev))
            direction = d
            # a branch that reaches the strain of the reversal before its own start closes that loop
            while len(rev) >= 2 and (g - rev[-2][0]) * direction >= 0.0:
                del rev[-2:]
            # the first branch after virgin loading rejoins the backbone at the mirrored amplitude
            if len(rev) == 1 and g * direction >= abs(rev[0][0]):
                rev.clear()
        if rev:
            g_r, t_r = rev[-1]
            t = t_r + 2.0 * F(0.5 * (g - g_r))
        else:
            t = F(g)
        out[i] = t
        g_prev, t_prev = g, t
    return out


def law_path(law, path):
    """Stress along the path from the Python material point, one update per sample."""
    state = law.initial_state(())
    out = []
    for g in path:
        tau, _, state = law.update(state, np.array(g))
        out.append(float(tau))
    return np.array(out), state


def nested_path():
    """Virgin loading, a cycle, an inner cycle inside it, its closure, a larger excursion, reversals."""
    turns = [0.0, 2e-3, -1e-3, 1e-3, 2e-4, 1.5e-3, -2.5e-3, -5e-4, -1.8e-3, 3e-3, 6e-5, 4e-5, 2.9e-3, -3e-3]
    return np.concatenate([np.linspace(a, b, 41)[1:] for a, b in zip(turns[:-1], turns[1:])])


@pytest.mark.parametrize("a", [1.0, 0.7])
def test_law_follows_the_masing_rules_on_its_backbone(a):
    # exact: the Iwan assembly obeys the Masing rules for every path, on the interpolated backbone
    law = MasingLaw(G_MAX, GAMMA_R, a)
    path = nested_path()
    tau, _ = law_path(law, path)
    expected = masing_rules(path, interpolated_backbone(law))
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-10 * np.abs(expected).max())
    assert law.stress_history(path) == pytest.approx(expected, rel=0, abs=1e-10 * np.abs(expected).max())


def test_branches_converge_to_the_continuous_closed_form_at_second_order():
    # tau_rev + 2 tau_b((gamma - gamma_rev)/2) of the continuous backbone: the error of the
    # piecewise-linear backbone falls like (node spacing)^2
    path = nested_path()
    exact = masing_rules(path, lambda g: float(tau_b(g, 0.8)))
    errors = []
    for npd in (12, 24, 48, 96):
        tau, _ = law_path(MasingLaw(G_MAX, GAMMA_R, 0.8, nodes_per_decade=npd), path)
        errors.append(np.abs(tau - exact).max() / np.abs(exact).max())
    # the largest error moves with the nodes' alignment to the path: fit the order over four spacings
    order = -np.polyfit(np.log([12, 24, 48, 96]), np.log(errors), 1)[0]
    assert 1.9 < order < 2.2, (errors, order)
    assert errors[1] < 2e-3   # the default discretisation, 24 per decade


def hyperbolic_loop_energy(gm):
    x = gm / GAMMA_R
    return 4.0 * G_MAX * GAMMA_R**2 * (2.0 * (x - math.log1p(x)) - x * x / (1.0 + x))


@pytest.mark.parametrize("gm", [3e-5, 1e-3, 2e-2])
def test_steady_loop_energy_and_loss_factor_against_the_hyperbolic_closed_form(gm):
    # the dissipation the material point accumulates over a steady cycle (third of three) against
    # the closed-form Masing loop of the continuous hyperbolic backbone, second order in the spacing
    path = gm * np.sin(np.linspace(0.0, 6.0 * np.pi, 6 * 64 + 1))
    E, tau_m = hyperbolic_loop_energy(gm), float(tau_b(gm, 1.0))
    errors = []
    for npd in (24, 48):
        law = MasingLaw(G_MAX, GAMMA_R, 1.0, nodes_per_decade=npd)
        state, D = law.initial_state(()), []
        for g in path:
            _, _, state = law.update(state, np.array(g))
            D.append(float(state.dissipated))
        cycle = D[-1] - D[-129]
        errors.append(abs(cycle / E - 1.0))
        eta = cycle / (math.pi * tau_m * gm)
        assert eta == pytest.approx(E / (math.pi * tau_m * gm), rel=4e-3)
    assert errors[1] < errors[0] / 3.0


def test_secant_modulus_and_loss_factor_curves_against_the_closed_forms():
    law = MasingLaw(G_MAX, GAMMA_R, 0.8, nodes_per_decade=96)
    for gm in (1e-6, 1e-4, 1e-3, 1e-2, 1e-1):
        F = lambda g: float(tau_b(g, 0.8))
        tau_m = F(gm)
        E = 8.0 * quad(F, 0.0, gm, epsabs=0.0, epsrel=1e-12, limit=200)[0] - 4.0 * gm * tau_m
        assert law.secant_modulus(gm) == pytest.approx(G_MAX / (1.0 + (gm / GAMMA_R) ** 0.8), rel=2e-4)
        assert law.loss_factor(gm) == pytest.approx(E / (math.pi * tau_m * gm), rel=2e-3)


def first_harmonic(F, ga, kinks):
    """G' + i G'' of the steady Masing loop on backbone F at amplitude ga, by quadrature of
    (1/(pi ga)) int tau(theta) (sin, cos) over the loading half (the other half is its mirror),
    piece by piece between the angles where the branch passes a kink of F (strains ``kinks``)."""
    tau_m = F(ga)
    up = lambda th: -tau_m + 2.0 * F(0.5 * (ga * math.sin(th) + ga))
    s = 2.0 * np.asarray(kinks) / ga - 1.0          # sin(theta) at the kinks of the branch
    edges = np.concatenate([[-0.5 * math.pi], np.arcsin(s[(s > -1.0) & (s < 1.0)]), [0.5 * math.pi]])
    Gp = Gpp = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        Gp += quad(lambda t: up(t) * math.sin(t), lo, hi, epsabs=0.0, epsrel=1e-13)[0]
        Gpp += quad(lambda t: up(t) * math.cos(t), lo, hi, epsabs=0.0, epsrel=1e-13)[0]
    return 2.0 * (Gp + 1j * Gpp) / (math.pi * ga)


@pytest.mark.parametrize("ga", [1e-7, 2e-5, 1e-3, 3e-2])
def test_complex_modulus_is_the_first_harmonic_of_the_masing_loop(ga):
    law = MasingLaw(G_MAX, GAMMA_R, 0.8)
    F = interpolated_backbone(law)
    G = law.complex_modulus(ga)
    ref = first_harmonic(lambda g: float(F(g)), ga, nodes(law))
    assert G.real == pytest.approx(ref.real, rel=1e-10)
    assert G.imag == pytest.approx(ref.imag, rel=1e-8, abs=1e-12 * abs(ref))
    # and G'' is the loop's energy: E_diss / (pi ga^2)
    assert G.imag == pytest.approx(law.steady_loop_energy(ga)[1] / (math.pi * ga * ga), rel=1e-12)


def test_small_strain_loss_grows_like_gamma_to_the_a():
    # MKZ backbone at gamma << gamma_r: tau_b ~ G_max gamma (1 - (gamma/gamma_r)^a), loop area
    # ~ gamma^(2+a), so G''/G' ~ gamma^a (the Dahl law gives exponent 1 whatever its parameters)
    for a in (1.0, 0.6):
        law = MasingLaw(G_MAX, GAMMA_R, a, nodes_per_decade=96)
        g = np.array([1e-7, 2e-7])
        G = law.complex_modulus(g)
        slope = math.log2((G.imag / G.real)[1] / (G.imag / G.real)[0])
        assert slope == pytest.approx(a, abs=0.02)
        x = g[0] / GAMMA_R
        # leading term: E_diss = 4 G_max gamma^2 x^a a / (2 + a), eta = 4 a x^a / (pi (2 + a)) (x -> 0;
        # 4 x / (3 pi) at a = 1, Darendeli's limit); the next term is O(x^a) relative
        assert law.loss_factor(g[0]) == pytest.approx(4 * a * x**a / (math.pi * (2 + a)), rel=3 * x**a + 2e-3)


def test_parameter_errors_name_the_parameter_and_range():
    for kwargs, text in [({"a": 1.5}, "a must be in (0, 1]"), ({"a": 0.0}, "a must be in (0, 1]"),
                         ({"gamma_r": -1e-3}, "gamma_r (> 0) must be > 0"),
                         ({"G_max": 0.0}, "G_max (Pa, > 0) must be > 0"),
                         ({"nodes_per_decade": 1}, "nodes_per_decade must be an integer >= 2"),
                         ({"node_min": 1e-2, "node_max": 1e-3}, "node_max must be > node_min"),
                         ({"nodes_per_decade": 1000}, "at most 4096 Jenkins elements")]:
        params = {"G_max": G_MAX, "gamma_r": GAMMA_R} | kwargs
        with pytest.raises(ValueError) as info:
            MasingLaw(**params)
        assert text in str(info.value) and "\n" not in str(info.value)


def numpy_update(law, state, g1):
    """The Jenkins assembly's increment written with numpy (a reference for the compiled point
    kernel, which the law's update calls): sliders clipped to [g1 - gamma_j, g1 + gamma_j]."""
    k, gy = law._k, nodes(law)
    p0 = state.slip
    p1 = np.clip(p0, g1[..., None] - gy, g1[..., None] + gy)
    e = g1[..., None] - p1
    tau = e @ k
    d = np.abs(p1 - p0) @ (k * gy)
    psi = (e * e) @ (0.5 * k)
    s = np.sign(g1 - state.gamma)
    tol = 1e-12 * gy + 8.0 * np.finfo(float).eps * (np.abs(g1)[..., None] + np.abs(p1))
    up = (~((p1 > p0) | (e >= gy - tol))) @ k
    down = (~((p1 < p0) | (e <= -gy + tol))) @ k
    tangent = np.where(s > 0, up, np.where(s < 0, down, 0.5 * (up + down)))
    return tau, tangent, psi, d, p1


def test_point_kernel_matches_the_numpy_jenkins_update():
    # random increments, including zero ones and reversals, at 50 points for 60 steps
    law = MasingLaw(G_MAX, GAMMA_R, 0.8)
    rng = np.random.default_rng(3)
    state = law.initial_state(50)
    for step in range(60):
        g1 = state.gamma + rng.normal(scale=1e-3, size=50) * (rng.random(50) > 0.2)
        tau, tangent, new = law.update(state, g1)
        ref = numpy_update(law, state, g1)
        scale = G_MAX * np.maximum(np.abs(g1), 1e-3)
        np.testing.assert_allclose(tau, ref[0], rtol=0, atol=1e-13 * scale.max())
        np.testing.assert_allclose(tangent, ref[1], rtol=1e-13)        # the same elements counted
        np.testing.assert_allclose(law.free_energy(new), ref[2], rtol=1e-12, atol=1e-18 * G_MAX)
        np.testing.assert_allclose(new.dissipated - state.dissipated, ref[3], rtol=1e-11, atol=1e-13 * ref[3].max())
        np.testing.assert_allclose(new.slip, ref[4], rtol=0, atol=1e-18)
        state = new


def test_point_kernel_contract():
    # what the steppers rely on (docs/design.md, "Law point kernels"): z0 read only, z1 written;
    # at g1 == g0 the committed stress and free energy and D = 0; the state converts both ways
    from constitutive.masing import IwanParams, iwan_point

    law = MasingLaw(G_MAX, GAMMA_R, 0.8)
    p = IwanParams(law._k, nodes(law))
    state = law.initial_state(2)
    _, _, state = law.update(state, np.array([2e-3, -4e-4]))
    _, _, state = law.update(state, np.array([1e-3, 5e-4]))
    g, z0, diss = law.internal_variables(state)
    assert z0.shape == (2, law.n_elements)
    z_before, z1 = z0.copy(), np.empty_like(z0)
    tau, tangent, psi, D = iwan_point(p, 1, g[1], g[1], z0, z1)
    assert D == 0.0 and np.array_equal(z1[1], z0[1]) and np.array_equal(z0, z_before)
    assert tau == pytest.approx(float(law.stress(state)[1]), rel=1e-14)
    assert psi == pytest.approx(float(law.free_energy(state)[1]), rel=1e-14)
    t2, _, psi2, D2 = iwan_point(p, 1, g[1], 3e-3, z0, z1)
    assert np.array_equal(z0, z_before) and D2 > 0
    assert t2 == pytest.approx(float(masing_rules([2e-3, 1e-3, 3e-3], interpolated_backbone(law))[-1]), rel=1e-12)
    back = law.state_from(g, z0, diss, (2,))
    for a, b in zip(back, state):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=0)


# ---------------------------------------------------------------------------------------------
# the large-strain exponent b and the parallel elastic branch G_E(A) = G_E / (1 + A/gamma_E)
# (oracles: the generalised hyperbola in closed form and its Masing rules, the elastic branch
# tau_E = G_E(A) gamma with A the running maximum of |gamma|, its dissipation by quadrature)
# ---------------------------------------------------------------------------------------------
SPLIT = dict(G_max=G_MAX, gamma_r=GAMMA_R, a=1.3, b=1.0, G_E=2e8, gamma_E=5e-4)


def gh_interpolated(law):
    """Piecewise-linear interpolant through the nodes of G_max gamma / (1 + x^a)^(b/a)."""
    gy = nodes(law)
    xs = np.concatenate([[0.0], gy])
    ys = np.concatenate([[0.0], law.G_max * gy / (1.0 + (gy / law.gamma_r) ** law.a) ** (law.b / law.a)])
    return lambda g: np.sign(g) * np.interp(np.abs(g), xs, ys)


def elastic_oracle(path, G_E, gamma_E):
    A = np.maximum.accumulate(np.abs(path))
    return G_E / (1.0 + A / gamma_E) * path


def test_b_equal_to_a_is_the_mkz_law_to_the_last_bit():
    path = nested_path()
    mkz, gen = MasingLaw(G_MAX, GAMMA_R, 0.8), MasingLaw(G_MAX, GAMMA_R, 0.8, b=0.8)
    # (1 + x^a)^(a/a) = (1 + x^a)^1 is exact in floating point: the same Jenkins elements
    assert np.array_equal(mkz.stress_history(path), gen.stress_history(path))
    assert mkz.n_internal == mkz.n_elements and MasingLaw(G_MAX, GAMMA_R, G_E=1e8).n_internal == mkz.n_elements


def test_generalised_hyperbola_follows_the_masing_rules_and_plateaus():
    law = MasingLaw(G_MAX, GAMMA_R, a=1.3, b=1.0)
    path = nested_path()
    np.testing.assert_allclose(law_path(law, path)[0], masing_rules(path, gh_interpolated(law)),
                               rtol=1e-12, atol=1e-12 * G_MAX * GAMMA_R)
    # b = 1: tau -> G_max gamma_r, so G_sec -> G_max gamma_r / gamma_m (the discrete law to O(node spacing^2))
    assert law.secant_modulus(0.5) * 0.5 == pytest.approx(G_MAX * GAMMA_R / (1 + (GAMMA_R / 0.5) ** 1.3) ** (1 / 1.3),
                                                         rel=1e-3)
    assert law.loss_factor(0.5) == pytest.approx(4 / np.pi, rel=0.02)   # a rectangle at large strain


def test_split_law_is_the_masing_part_plus_the_secant_elastic_branch():
    law = MasingLaw(**SPLIT)
    path = nested_path()
    tau, state = law_path(law, path)
    ref = masing_rules(path, gh_interpolated(law)) + elastic_oracle(path, SPLIT["G_E"], SPLIT["gamma_E"])
    np.testing.assert_allclose(tau, ref, rtol=1e-12, atol=1e-12 * G_MAX * GAMMA_R)
    assert law.n_internal == law.n_elements + 1 and state.slip[-1] == np.max(np.abs(path))
    np.testing.assert_allclose(law.stress_history(path), tau, rtol=1e-13, atol=1e-9)
    # a linear branch (gamma_E = inf) keeps the Masing rules: the stress is shifted by G_E gamma
    lin = MasingLaw(G_MAX, GAMMA_R, 0.7, G_E=1e8)
    np.testing.assert_allclose(lin.stress_history(path), MasingLaw(G_MAX, GAMMA_R, 0.7).stress_history(path) + 1e8 * path,
                               rtol=1e-12, atol=1e-9)


def test_split_dissipation_balances_the_work_and_matches_quadrature():
    # a growing then decaying sine: the branch dissipates (1/2) int -G_E'(A) A^2 dA while A grows
    law = MasingLaw(**SPLIT)
    G_E, gE = SPLIT["G_E"], SPLIT["gamma_E"]
    t = np.linspace(0.0, 8 * np.pi, 8 * 400 + 1)
    path = 3e-3 * np.sin(t) * np.minimum(t / (4 * np.pi), 1.0) * np.where(t > 6 * np.pi, 0.5, 1.0)
    state = law.initial_state(())
    work, D_iwan = 0.0, 0.0
    for g0, g1 in zip(path[:-1], path[1:]):
        p0 = state.slip[:-1]
        # the Iwan part is piecewise linear in the increment (kinks at p0 +- gamma_j); the elastic
        # branch by quadrature of G_E(max(A0, |g|)) g
        kinks = np.concatenate([p0 - law._gy, p0 + law._gy])
        pts = np.sort(np.concatenate([[g0, g1], kinks[(kinks > min(g0, g1)) & (kinks < max(g0, g1))]]))
        work += np.trapezoid(np.clip(pts[:, None] - p0, -law._gy, law._gy) @ law._k, pts) * np.sign(g1 - g0)
        A0 = state.slip[-1]
        work += quad(lambda g: G_E / (1 + max(A0, abs(g)) / gE) * g, g0, g1, epsabs=0, epsrel=1e-13)[0]
        _, _, state = law.update(state, np.array(g1))
    A = np.max(np.abs(path))
    D_E = quad(lambda s: 0.5 * G_E / gE / (1 + s / gE) ** 2 * s * s, 0.0, A, epsabs=0, epsrel=1e-13)[0]
    assert float(law.free_energy(state)) + float(state.dissipated) == pytest.approx(work, rel=1e-10)
    # the branch's share: the same path with G_E = 0 dissipates D_E less
    iwan = MasingLaw(**{**SPLIT, "G_E": 0.0})
    _, s_iwan = law_path(iwan, path)
    assert float(state.dissipated) - float(s_iwan.dissipated) == pytest.approx(D_E, rel=1e-10)


@pytest.mark.parametrize("gm", [1e-5, 4e-4, 3e-3])
def test_split_steady_loop_and_complex_modulus_against_sampled_loops(gm):
    from constitutive import loop_metrics

    law = MasingLaw(**SPLIT)
    theta = np.linspace(0, 2 * np.pi * 3, 3 * 4096 + 1)
    g = gm * np.sin(theta)
    tau = law.stress_history(g)
    m = loop_metrics(g[4096:], tau[4096:])
    tau_m, e_diss = law.steady_loop_energy(gm)
    # oracle: the Masing loop of the generalised hyperbola plus the branch's G_E(gm) gm
    F = gh_interpolated(law)
    pts = np.concatenate([[0.0], nodes(law)[nodes(law) < gm], [gm]])   # F is linear between them
    iwan_area = 8.0 * np.trapezoid(F(pts), pts) - 4.0 * gm * F(gm)
    assert tau_m == pytest.approx(F(gm) + SPLIT["G_E"] / (1 + gm / SPLIT["gamma_E"]) * gm, rel=1e-12)
    assert e_diss == pytest.approx(iwan_area, rel=1e-9)
    assert m.tau_m == pytest.approx(tau_m, rel=1e-9) and m.e_diss == pytest.approx(e_diss, rel=1e-4)
    assert law.loss_factor(gm) == pytest.approx(e_diss / (np.pi * tau_m * gm), rel=1e-12)
    th = theta[2 * 4096:]
    Gp = np.trapezoid(tau[2 * 4096:] * np.sin(th), th) / (np.pi * gm)
    Gpp = np.trapezoid(tau[2 * 4096:] * np.cos(th), th) / (np.pi * gm)
    G = law.complex_modulus(gm)
    assert G.real == pytest.approx(Gp, rel=1e-4) and G.imag == pytest.approx(Gpp, rel=1e-3)
    assert law.G_T == pytest.approx(law.complex_modulus(0.0).real) and law.G_T == pytest.approx(G_MAX + 2e8, rel=1e-3)


def test_split_kernel_tangent_and_contract():
    from constitutive.masing import iwan_point

    law = MasingLaw(**SPLIT)
    k = law.kernel()
    s0 = law.initial_state(4)
    _, _, s1 = law.update(s0, np.array([1e-4, 2e-3, -5e-4, 1e-3]))
    _, _, s1 = law.update(s1, np.array([1e-4, 2e-3, -5e-4, 4e-4]))      # point 3 unloaded inside A
    for h in (1e-10, -1e-10):                  # both directions: outwards on the envelope and back
        t1, K, s2 = law.update(s1, s1.gamma + h)
        t2, _, _ = law.update(s2, s2.gamma + h)
        np.testing.assert_allclose(K, (t2 - t1) / h, rtol=1e-5)
    g, z0, diss = law.internal_variables(s1)
    assert z0.shape == (4, k.n_internal) and k.n_internal == law.n_elements + 1
    z1, before = np.empty_like(z0), z0.copy()
    tau, _, psi, D = iwan_point(k.params, 1, g[1], g[1], z0, z1)
    assert D == 0.0 and np.array_equal(z1[1], z0[1]) and np.array_equal(z0, before)
    assert tau == pytest.approx(float(law.stress(s1)[1]), rel=1e-14)
    assert psi == pytest.approx(float(law.free_energy(s1)[1]), rel=1e-14)
    back = law.state_from(g, z0, diss, (4,))
    for x, y in zip(back, s1):
        np.testing.assert_allclose(x, y, rtol=1e-14, atol=0)


def test_b_and_elastic_branch_errors_name_the_parameter():
    for kwargs, match in [({"b": 1.5}, "b must be in"), ({"b": 0.0}, "b must be in"), ({"a": 11.0, "b": 1.0}, "a must be in"),
                          ({"a": 1.3}, "a must be in"), ({"G_E": -1.0}, "G_E"), ({"G_E": 1e8, "gamma_E": 0.0}, "gamma_E"),
                          ({"gamma_E": float("nan")}, "gamma_E")]:
        with pytest.raises(ValueError, match=match):
            MasingLaw(G_MAX, GAMMA_R, **kwargs)


def test_parameters_are_strict_json_for_every_variant():
    # summary.json "law": gamma_E = inf (a linear branch, the default) is left out, as in material files
    import json

    for law in (MasingLaw(G_MAX, GAMMA_R), MasingLaw(G_MAX, GAMMA_R, G_E=1e8), MasingLaw(**SPLIT)):
        record = json.loads(json.dumps(law.parameters(), allow_nan=False))
        assert ("gamma_E" in record) == math.isfinite(law.gamma_E) and record["G_T"] == pytest.approx(law.G_T)
