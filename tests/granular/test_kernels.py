"""The banded Newton machinery of CoreBeam against scipy's sparse assembly and direct solve."""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from beamdamp.nonlinear.core import CoreBeam
from constitutive import DahlLaw
from constitutive.laws import LinearElastic, PressureDahlLaw

from .conftest import cantilever
from .reference_newmark import reference


@pytest.fixture(scope="module")
def core():
    return CoreBeam(cantilever(n_elements=12), DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4),
                    C=1e-3 * sp.identity(cantilever(n_elements=12).n))


def newton_matrix(core, tangent_q, c_m, c_c, c_k):
    b = core.beam
    K_t = b.K_faces + b.B_core.T @ sp.diags(b.w_core * tangent_q) @ b.B_core
    return (c_m * b.M + c_c * core._C + c_k * K_t).tocsc()


def test_banded_solve_matches_sparse_lu(core):
    rng = np.random.default_rng(1)
    tangent_q = rng.uniform(0.0, 1e7, core.w.size)   # any non-negative tangents, point by point
    c_m, c_c, c_k = 4e8, 2e4, 0.5
    rhs = rng.normal(size=core.beam.n)
    solve = core.solver(None, None, tangent_q, c_m, c_c, c_k)
    A = newton_matrix(core, tangent_q, c_m, c_c, c_k)
    for rhs in (rhs, rng.normal(size=core.beam.n)):            # one factorisation, several solves
        x, x_ref = solve(rhs), spla.spsolve(A, rhs)
        assert np.max(np.abs(x - x_ref)) <= 1e-10 * np.max(np.abs(x_ref))


def test_band_is_the_newton_matrix(core):
    rng = np.random.default_rng(2)
    tangent_q = rng.uniform(0.0, 1e7, core.w.size)
    ab = core.band(tangent_q, 3.0, 0.7, 0.5)
    A = newton_matrix(core, tangent_q, 3.0, 0.7, 0.5)[core.perm][:, core.perm].toarray()
    u = core.bw
    i, j = np.triu_indices(A.shape[0])
    inside = j - i <= u
    assert np.all(A[i[~inside], j[~inside]] == 0.0)            # the band holds the whole matrix
    got = ab[j[inside], u + i[inside] - j[inside]]
    assert np.max(np.abs(got - A[i[inside], j[inside]])) <= 1e-12 * np.max(np.abs(A))


def test_not_positive_definite_is_reported(core):
    # a negative "mass" coefficient makes the Newton matrix indefinite: a clear error, no NaN
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        core.solver(None, None, np.zeros(core.w.size), -1e12, 0.0, 0.5)


# ---------------------------------------------------------------------------------------------
# the compiled band Cholesky against LAPACK (scipy), and the compiled Newton step against the
# Python Newton loop of newmark (the generic path, CoreBeam.internal_mean + CoreBeam.solver)

def spd_band(n, u, rng):
    """A random SPD band matrix (diagonally dominant) and its transposed upper band storage."""
    A = np.zeros((n, n))
    for k in range(1, u + 1):
        d = rng.normal(size=n - k)
        A += np.diag(d, k) + np.diag(d, -k)
    A += np.diag(np.abs(A).sum(axis=1) + rng.uniform(0.1, 1.0, n))
    abt = np.zeros((n, u + 1))
    for j in range(n):
        for i in range(max(0, j - u), j + 1):
            abt[j, u + i - j] = A[i, j]
    return A, abt


@pytest.mark.parametrize("n, u", [(1, 0), (7, 0), (12, 1), (40, 9), (9, 8)])
def test_band_cholesky_matches_lapack(n, u):
    from scipy.linalg import cholesky_banded, solveh_banded

    from beamdamp.nonlinear.kernels import band_cholesky, band_solve

    rng = np.random.default_rng(n + 10 * u)
    A, abt = spd_band(n, u, rng)
    b = rng.normal(size=n)
    x_ref = solveh_banded(abt.T.copy(), b)              # LAPACK's upper band layout is abt.T
    U_ref = cholesky_banded(abt.T.copy())
    assert band_cholesky(abt) == 0
    assert np.max(np.abs(abt.T - U_ref)) <= 1e-13 * np.max(np.abs(U_ref))
    x = b.copy()
    band_solve(abt, x)
    assert np.max(np.abs(x - x_ref)) <= 1e-12 * np.max(np.abs(x_ref))


@pytest.mark.parametrize("n, u", [(1, 0), (7, 0), (12, 1), (40, 9), (9, 8)])
def test_band_product_and_general_band_match_dense(n, u):
    from beamdamp.nonlinear.kernels import band_matvec, general_band

    rng = np.random.default_rng(7 * n + u)
    A, abt = spd_band(n, u, rng)
    x, y = rng.normal(size=n), np.full(n, np.nan)
    band_matvec(abt, x, y)
    assert np.max(np.abs(y - A @ x)) <= 1e-13 * np.max(np.abs(A @ x))
    Ac = A + 1j * np.where(A != 0, rng.normal(size=(n, n)), 0.0)
    Ac = 0.5 * (Ac + Ac.T)                                # complex symmetric, as K(G*) - sigma M
    abtc = np.zeros((n, u + 1), dtype=complex)
    for j in range(n):
        for i in range(max(0, j - u), j + 1):
            abtc[j, u + i - j] = Ac[i, j]
    ab = np.full((2 * u + 1, n), np.nan, dtype=complex)
    general_band(abtc, ab)
    for i in range(n):
        for j in range(n):
            expect = Ac[i, j] if abs(i - j) <= u else 0.0
            assert (ab[u + i - j, j] if abs(i - j) <= u else 0.0) == expect


def test_core_band_groups_are_the_core_stiffness(core):
    # the element-by-element core band (add_core_band) is B^T diag(w G) B assembled by scipy, real and complex
    from beamdamp.nonlinear.kernels import add_core_band

    rng = np.random.default_rng(5)
    assert core.scatter[0].size - 1 < core.w.size          # points do share entries (one group per element)
    b, u = core.beam, core.bw
    for G in (rng.uniform(0, 1e7, core.w.size), rng.uniform(0, 1e7, core.w.size) * (1 + 0.3j)):
        out = np.zeros(core.band_M.size, dtype=G.dtype)
        add_core_band(*core.scatter, 1.0, G, out)
        A = (b.B_core.T @ sp.diags(b.w_core * G) @ b.B_core)[core.perm][:, core.perm].toarray()
        i, j = np.triu_indices(A.shape[0])
        inside = j - i <= u
        got = out.reshape(core.band_M.shape)[j[inside], u + i[inside] - j[inside]]
        assert np.all(A[i[~inside], j[~inside]] == 0.0)
        assert np.max(np.abs(got - A[i[inside], j[inside]])) <= 1e-13 * np.max(np.abs(A))


def test_band_cholesky_reports_the_first_bad_pivot():
    from beamdamp.nonlinear.kernels import band_cholesky

    A, abt = spd_band(10, 2, np.random.default_rng(3))
    abt[6, 2] = -abt[6, 2]                               # A[6, 6] < 0: pivot 6 fails
    assert band_cholesky(abt) == 7
    abt[:] = np.nan
    assert band_cholesky(abt) == 1


def free_decay(structure, core, n_steps=150, **newton):
    from beamdamp.newmark import energy_consistent, integrate
    from beamdamp.nonlinear.transient import linear_shape

    shape, f = linear_shape(core.beam, core.law, 1)
    u0 = 3e-3 * shape / np.max(np.abs(shape))
    tip = core.beam.deflection_operator([core.beam.reference_point])
    return integrate(structure, u0, 0 * u0, dt=1.0 / (60 * f), n_steps=n_steps, state0=core.initial_state(),
                     scheme=energy_consistent(0.01), observe=lambda nm: float((tip @ nm.u)[0]), **newton)


@pytest.mark.parametrize("law, damped", [
    (DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4), False),
    (DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4, n_D=0.6, G_NL=5e9), True),
    (PressureDahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P0=3e4, R=1e10), False),
    (LinearElastic(G=5e6), True),
], ids=["dahl", "dahl-nD-GNL-viscous", "pressure-dahl", "linear-viscous"])
def test_compiled_step_is_the_python_newton_loop(law, damped):
    import dataclasses

    beam = cantilever(n_elements=12)
    core = CoreBeam(beam, law, C=(2e-2 * beam.M if damped else None))
    fast = core.structure()
    assert fast.run is not None
    calls = []

    def counting_solver(*args):
        calls.append(1)
        return core.solver(*args)

    # Newmark's own loop around internal_mean and the band solver
    slow = reference(fast, solver=counting_solver)
    count = core.factorisations
    a = free_decay(fast, core)
    factorisations = core.factorisations - count
    b = free_decay(slow, core)
    w_a, w_b = np.array(a.observed), np.array(b.observed)
    assert np.max(np.abs(w_a - w_b)) <= 1e-9 * np.max(np.abs(w_b))
    e_a, e_b = a.energy, b.energy
    for k in ("kinetic", "elastic", "dissipated", "viscous"):
        assert abs(getattr(e_a, k) - getattr(e_b, k)) <= 1e-9 * e_b.work_in, k
    assert e_a.balance_error <= 1e-10
    if isinstance(law, LinearElastic):
        # one correction solves a linear step; a second happens only where the residual after it
        # lands on the round-off floor, a tie that the two codes' last bits decide differently
        assert a.newton.max() <= 2 and b.newton.max() <= 2 and a.newton.mean() < 1.1
    else:
        assert np.array_equal(a.newton, b.newton)                 # the same Newton iterations
        assert factorisations == len(calls) < a.newton.sum()      # and the same chord corrections
        assert e_b.dissipated > 0.05 * e_b.work_in                # the core does yield here


def test_compiled_step_failures_are_reported_like_the_python_loop():
    import dataclasses

    from beamdamp.newmark import NewtonDivergence

    beam = cantilever(n_elements=12)
    core = CoreBeam(beam, DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4))
    fast = core.structure()
    for s in (fast, reference(fast)):
        with pytest.raises(NewtonDivergence, match="did not converge"):
            free_decay(s, core, n_steps=5, max_iter=1, max_halvings=2)
    # a strongly negative damping matrix makes the Newton matrix indefinite
    bad = CoreBeam(beam, core.law, C=-1e6 * sp.identity(beam.n))
    fast = bad.structure()
    for s in (fast, reference(fast)):
        with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
            free_decay(s, bad, n_steps=2)


def test_chord_corrections_keep_the_answer_with_fewer_factorisations():
    import dataclasses

    beam = cantilever(n_elements=12)
    core = CoreBeam(beam, DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4))
    calls = []

    def counting_solver(*args):
        calls.append(1)
        return core.solver(*args)

    s = reference(core.structure(), solver=counting_solver)
    runs = {}
    for rate in (0.0, 0.03):
        calls.clear()
        r = free_decay(s, core, reuse_rate=rate)
        runs[rate] = (np.array(r.observed), len(calls), int(r.newton.sum()), r.energy)
    (w0, f0, n0, e0), (w1, f1, n1, e1) = runs[0.0], runs[0.03]
    assert f0 == n0                      # full Newton: one factorisation per correction
    assert f1 < 0.8 * f0 and n1 >= n0    # chord corrections: fewer factorisations, a few more solves
    assert np.max(np.abs(w1 - w0)) <= 1e-6 * np.max(np.abs(w0))     # both converged to rtol = 1e-9
    assert abs(e1.dissipated - e0.dissipated) <= 1e-6 * e0.dissipated
    assert e1.balance_error <= 1e-10
    with pytest.raises(ValueError, match="reuse_rate"):
        free_decay(s, core, reuse_rate=1.0)


def test_compiled_step_rebuilds_its_constant_matrix_for_a_new_time_step():
    # one CoreBeam, damped, integrated with two (dt, theta) pairs of the same c_m = 1/(dt^2 (1/2 + theta))
    # but different c_c: each run must match a fresh CoreBeam's
    import dataclasses

    from beamdamp.newmark import energy_consistent, integrate
    from beamdamp.nonlinear.transient import linear_shape

    beam = cantilever(n_elements=8)
    law = DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4)
    shared = CoreBeam(beam, law, C=2e-2 * beam.M)
    shape, f = linear_shape(beam, law, 1)
    u0 = 3e-3 * shape / np.max(np.abs(shape))
    # dt = 5 and 4 units of 2^-14 s (~50 and 60 steps per period), theta 0 and 0.28125: the same
    # c_m to the last bit (asserted below), c_c 25 % apart
    dt1, th1, dt2, th2 = 5 * 2.0 ** -14, 0.0, 4 * 2.0 ** -14, 0.28125
    c_v = [1.0 / (dt * (0.5 + th)) for dt, th in ((dt1, th1), (dt2, th2))]
    assert c_v[0] / dt1 == c_v[1] / dt2 and c_v[0] != c_v[1]
    for dt, th in ((dt1, th1), (dt2, th2), (dt1, th1)):
        got = integrate(shared.structure(), u0, 0 * u0, dt, 30, state0=shared.initial_state(),
                        scheme=energy_consistent(th))
        fresh = CoreBeam(beam, law, C=2e-2 * beam.M)
        ref = integrate(fresh.structure(), u0, 0 * u0, dt, 30, state0=fresh.initial_state(),
                        scheme=energy_consistent(th))
        assert np.array_equal(got.u, ref.u)


def _pair(core, u0, v0, force, theta, **newton):
    from beamdamp.newmark import Newmark, energy_consistent

    return [Newmark(core.structure(), u0, v0, state0=core.initial_state(), force=force,
                    scheme=energy_consistent(theta), **newton) for _ in range(2)]


@pytest.mark.parametrize("law, damped, forced", [
    (DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4, n_D=0.6, G_NL=5e9), True, True),
    # slow: its own compiled run (~10 s of compilation); the fast suite checks the pressure-Dahl step
    pytest.param(PressureDahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P0=3e4, R=1e10), False, False, marks=pytest.mark.slow),
    (LinearElastic(G=5e6), True, True),
], ids=["dahl-nD-GNL-viscous-forced", "pressure-dahl-free", "linear-viscous-forced"])
def test_compiled_run_is_step_by_step(law, damped, forced):
    # Newmark.advance (many steps in one compiled call, energy accounts included) against the
    # same number of Newmark.step calls: states, accounts and the records of every step
    from beamdamp.nonlinear.transient import linear_shape

    beam = cantilever(n_elements=12)
    core = CoreBeam(beam, law, C=(2e-2 * beam.M if damped else None))
    shape, f = linear_shape(beam, law, 1)
    load = beam.point_force(beam.reference_point)
    force = (lambda t: 5.0 * np.sin(2 * np.pi * f * t) * load) if forced else None
    u0 = 0 * shape if forced else 3e-3 * shape / np.max(np.abs(shape))
    dt, n, point = 1.0 / (60 * f), 90, int(np.argmax(np.abs(core.gamma(shape))))
    run, ref = _pair(core, u0, 0 * u0, force, 0.01)
    assert run.compiled
    rec = run.advance(dt, 40, point=point)
    rec2 = run.advance(dt, n - 40, point=point)             # a second chunk continues the first
    rec = {k: np.concatenate([rec[k], rec2[k]]) for k in rec}
    steps = [ref.step(dt) for _ in range(n)]
    assert rec["newton"].tolist() == steps if not isinstance(law, LinearElastic) else max(steps) <= 2
    scale = np.max(np.abs(rec["u"]))
    assert np.max(np.abs(run.u - ref.u)) <= 1e-9 * scale
    assert np.max(np.abs(run.state.tau_D - ref.state.tau_D)) <= 1e-9 * max(np.max(np.abs(ref.state.tau_D)), 1.0)
    assert run.t == ref.t
    e, e_ref = run.energy(), ref.energy()
    for k in ("work_in", "kinetic", "elastic", "dissipated", "viscous", "algorithmic"):
        assert abs(getattr(e, k) - getattr(e_ref, k)) <= 1e-9 * e_ref.work_in, k
    assert e.balance_error <= 1e-10
    assert np.allclose(rec["energy"][-1], [getattr(e, k) for k in
                       ("work_in", "kinetic", "elastic", "dissipated", "viscous", "algorithmic")], rtol=0, atol=0)
    tau_ref = ref.state.tau_D[point] + (getattr(law, "G_E", getattr(law, "G", 0.0))
                                        + getattr(law, "G_NL", 0.0) * ref.state.gamma[point] ** 2) * ref.state.gamma[point]
    assert rec["gamma"][-1] == pytest.approx(ref.state.gamma[point], rel=1e-9)
    assert rec["tau"][-1] == pytest.approx(tau_ref, rel=1e-8)
    assert rec["t"][-1] == run.t and rec["u"].shape == (n, beam.n)
    if damped:
        assert e.viscous > 0.0
    if forced:
        assert e.work_in > 0.0


def test_compiled_run_hands_a_failing_step_back():
    # a step that Newton cannot do within max_iter: advance stops before it with the state of the
    # last good step; step() then halves it, as the step-by-step run does
    from beamdamp.nonlinear.transient import linear_shape

    beam = cantilever(n_elements=12)
    core = CoreBeam(beam, DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4))
    shape, f = linear_shape(beam, core.law, 1)
    u0 = 3e-3 * shape / np.max(np.abs(shape))
    dt = 1.0 / (60 * f)
    run, ref = _pair(core, u0, 0 * u0, None, 0.01, max_iter=6)
    ref_iters = [ref.step(dt) for _ in range(30)]
    done, iters = 0, []
    while done < 30:
        rec = run.advance(dt, 30 - done)
        iters += rec["newton"].tolist()
        done += rec["newton"].size
        if done < 30:
            iters.append(run.step(dt))
            done += 1
    assert ref.n_substeps > 0 and run.n_substeps == ref.n_substeps
    assert iters == ref_iters
    assert np.max(np.abs(run.u - ref.u)) <= 1e-9 * np.max(np.abs(ref.u))
    assert abs(run.energy().dissipated - ref.energy().dissipated) <= 1e-9 * ref.energy().work_in


@pytest.mark.parametrize("law, damped", [
    (DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4, n_D=0.6, G_NL=5e9), True),
    # slow: its own compiled HHT step (~19 s of compilation); the fast suite checks the pressure-Dahl
    # energy-consistent step and the HHT path of the Dahl law
    pytest.param(PressureDahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P0=3e4, R=1e10), False, marks=pytest.mark.slow),
], ids=["dahl-nD-GNL-viscous", "pressure-dahl"])
def test_compiled_hht_is_the_python_hht_loop(law, damped):
    # HHT-alpha on the compiled path: its step against the Python loop (same iterations, same
    # answer to the tolerance), and its compiled run against the step-by-step one
    from beamdamp.newmark import Newmark, hht, integrate
    from beamdamp.nonlinear.transient import linear_shape

    beam = cantilever(n_elements=12)
    core = CoreBeam(beam, law, C=(2e-2 * beam.M if damped else None))
    shape, f = linear_shape(beam, law, 1)
    u0 = 3e-3 * shape / np.max(np.abs(shape))
    dt, n = 1.0 / (60 * f), 150
    runs = [integrate(s, u0, 0 * u0, dt=dt, n_steps=n, state0=core.initial_state(), scheme=hht(-0.05))
            for s in (core.structure(), reference(core.structure()))]
    (a, b) = runs
    assert np.max(np.abs(a.u - b.u)) <= 1e-9 * np.max(np.abs(b.u))
    assert np.array_equal(a.newton, b.newton)
    for k in ("kinetic", "elastic", "dissipated", "viscous"):
        assert abs(getattr(a.energy, k) - getattr(b.energy, k)) <= 1e-9 * b.energy.work_in, k
    assert b.energy.dissipated > 0.05 * b.energy.work_in
    run, ref = (Newmark(core.structure(), u0, 0 * u0, state0=core.initial_state(), scheme=hht(-0.05))
                for _ in range(2))
    assert run.compiled
    rec = run.advance(dt, n, point=3)
    steps = [ref.step(dt) for _ in range(n)]
    assert rec["newton"].tolist() == steps
    assert np.max(np.abs(run.u - ref.u)) <= 1e-12 * np.max(np.abs(ref.u))
    e, e_ref = run.energy(), ref.energy()
    for k in ("work_in", "kinetic", "elastic", "dissipated", "viscous"):
        assert abs(getattr(e, k) - getattr(e_ref, k)) <= 1e-12 * e_ref.work_in, k
    assert e.algorithmic == 0.0
    assert rec["tau"][-1] == pytest.approx(float(law.stress(ref.state)[3]), rel=1e-12)
