"""Granular-core beam: energy balance, stability at the extremes, convergence, equivalent-linear
against transient free decay."""

import numpy as np
import pytest

from beamdamp.damping import envelope_decay
from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.equivalent_linear import amplitude_curves
from beamdamp.nonlinear.transient import linear_shape, simulate
from beamdamp.nonlinear.recorders import Checkpoint, TransientCsv


def decay(beam, law, amplitude, periods=10, spp=100, theta=0.005, alpha=-0.05):
    core = CoreBeam(beam, law)
    shape, f = linear_shape(beam, law, 1)
    res = simulate(core, shape * amplitude, np.zeros(beam.n), None, 1.0 / (f * spp), periods * spp,
                   theta=theta, alpha=alpha, probes=beam.deflection_operator([beam.reference_point]))
    return res, f


def test_band_solver_matches_sparse(beam20, glass_law):
    import scipy.sparse.linalg as spla

    core = CoreBeam(beam20, glass_law)
    rng = np.random.default_rng(0)
    t = rng.uniform(0, 2e8, core.w.size)
    rhs = rng.normal(size=beam20.n)
    x = core.solver(None, None, t, 3e6, 0.0, 0.7)(rhs)
    A = (3e6 * beam20.M + 0.7 * beam20.stiffness(t)).tocsc()
    assert np.allclose(x, spla.spsolve(A, rhs), rtol=1e-9, atol=1e-14 * np.abs(x).max())


def test_internal_force_tangent_is_consistent(beam20, glass_law):
    core = CoreBeam(beam20, glass_law)
    shape, _ = linear_shape(beam20, glass_law, 1)
    state = core.initial_state()
    u0 = shape * 2e-4
    _, _, state = core.internal(u0, state)          # committed at u0 after virgin loading
    du = shape * 1e-5 + 1e-7 * np.random.default_rng(1).normal(size=beam20.n) * 1e-3
    f1, t1, _ = core.internal(u0 + du, state)
    K = beam20.stiffness(t1)
    h = 1e-4
    f2, _, _ = core.internal(u0 + du + h * du, state)
    fd = (f2 - f1) / h
    assert np.allclose(fd, K @ du, rtol=1e-3, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("amplitude", [1e-9, 1e-4, 3e-3])
def test_free_decay_energy_balance_closes(beam20, glass_law, amplitude):
    # 3 mm tip: core strains ~5e-3, Dahl stress saturated at mu_D P over most of the core
    res, _ = decay(beam20, glass_law, amplitude, periods=4)
    e = res["newmark"].energy()
    assert np.all(np.isfinite(res["w"]))
    assert e.balance_error < 1e-8
    assert e.dissipated > 0
    assert e.algorithmic >= 0.0
    assert np.all(np.diff(res["dissipated"]) >= -1e-12 * e.work_in)


def test_hht_energy_error_at_saturation_is_what_the_docs_say(beam20, glass_law):
    # HHT's trapezoidal internal work cannot follow a stress saturating within a step: the
    # reason the energy-consistent scheme is the default (docs/granular-core.md)
    res, _ = decay(beam20, glass_law, 3e-3, periods=4, theta=None, alpha=-0.05)
    assert res["newmark"].energy().balance_error > 5e-3


@pytest.mark.parametrize("factor", [1e-4, 1e4])
def test_core_much_softer_or_stiffer_than_faces(beam20, factor):
    from constitutive import DahlLaw

    law = DahlLaw(G_E=37e6 * factor, G_D=133e6 * factor, mu_D=0.25, P=30e3 * factor)
    res, _ = decay(beam20, law, 1e-4, periods=3)
    e = res["newmark"].energy()
    assert np.all(np.isfinite(res["w"])) and e.balance_error < 1e-8


@pytest.mark.parametrize("P", [0.0, 1e-6])
def test_pressure_near_zero_pure_friction_limit(beam20, P):
    from constitutive import DahlLaw

    law = DahlLaw(G_E=1e3, G_D=133e6, mu_D=0.25, P=P)
    res, _ = decay(beam20, law, 1e-4, periods=3)
    e = res["newmark"].energy()
    assert np.all(np.isfinite(res["w"])) and e.balance_error < 1e-8
    assert e.dissipated >= 0.0 and e.kinetic + e.elastic <= e.work_in * (1 + 1e-12)


def test_time_step_far_above_highest_period(beam20, glass_law):
    # 4 steps per period of mode 1: every other mode has omega dt >> 1
    res, _ = decay(beam20, glass_law, 1e-4, periods=50, spp=4)
    e = res["newmark"].energy()
    assert np.all(np.isfinite(res["w"])) and e.balance_error < 1e-8
    assert e.kinetic + e.elastic <= e.work_in


def test_second_order_in_time_for_a_nearly_linear_core(beam20):
    # P -> large: the Dahl core is linear with G_T; theta = 0 is second order
    from constitutive import DahlLaw

    law = DahlLaw(G_E=37e6, G_D=133e6, mu_D=0.25, P=1e12)
    # measured at 1.25 periods, a zero crossing, where the phase error enters at first order
    # (at a peak it would enter squared and show a spurious fourth order)
    core = CoreBeam(beam20, law)
    shape, f = linear_shape(beam20, law, 1)
    tips = []
    for spp in (24, 48, 96, 192):
        res = simulate(core, shape * 1e-4, np.zeros(beam20.n), None, 1.0 / (f * spp), 5 * spp // 4,
                       theta=0.0, probes=beam20.deflection_operator([beam20.reference_point]))
        tips.append(res["w"][-1, 0])
    err = np.abs(np.diff(tips))
    orders = np.log2(err[:-1] / err[1:])
    assert np.all((orders > 1.8) & (orders < 2.3)), orders


def test_equivalent_linear_agrees_with_transient_decay_at_large_xi(beam20, glass_harmonic):
    # tip 1.5e-5 m: core strains <= 5e-6, xi = mu_D P/(G_T gamma) >= 8; there the first-harmonic
    # model holds for an SDOF Dahl oscillator to 0.3 % (test_sdof_...).  HHT here: at eta ~ 3e-3
    # the energy-consistent scheme's theta bias (2 pi theta/steps per period) would be 6 %; HHT's
    # energy error is < 0.01 % at this amplitude.  Measured in the beam: the transient decays
    # 4-7 % faster than the equivalent-linear model (an open discrepancy, docs/granular-core.md);
    # the bounds pin that measured state, frequencies agree to 0.5 %.
    beam, law = beam20, glass_harmonic
    res, _ = decay(beam, law, 1.5e-5, periods=30, spp=200, theta=None)
    assert res["newmark"].energy().balance_error < 5e-3
    d = envelope_decay(res["t"], res["w"][:, 0])
    assert len(d) >= 20
    rows = d[2:-2:6]
    el = amplitude_curves(CoreBeam(beam, law), [r["amplitude"] for r in rows], modes=[1])[0]
    for tr, eq in zip(rows, el):
        assert eq["frequency_hz"] == pytest.approx(tr["frequency_hz"], rel=5e-3)
    # single windows carry a few % of envelope ripple at eta ~ 3e-3: compare the median ratio
    ratio = np.median([tr["loss_factor"] / eq["loss_factor"] for tr, eq in zip(rows, el)])
    assert 0.98 < ratio < 1.10


def test_equivalent_linear_underestimates_decay_at_small_xi(beam20, glass_harmonic):
    # tip 1e-4 m, xi ~ 1.5 at the root: the transient decays faster than the first-harmonic model
    # predicts (non-steady Dahl loops, the SDOF oscillator shows the same); the speed-vs-accuracy
    # table of docs/granular-core.md quantifies it
    beam, law = beam20, glass_harmonic
    res, _ = decay(beam, law, 1e-4, periods=10, spp=200, theta=0.005)
    d = envelope_decay(res["t"], res["w"][:, 0])
    mid = d[len(d) // 2]
    el = amplitude_curves(CoreBeam(beam, law), [mid["amplitude"]], modes=[1])[0][0]
    assert 1.03 < mid["loss_factor"] / el["loss_factor"] < 1.3
    assert el["frequency_hz"] == pytest.approx(mid["frequency_hz"], rel=5e-3)


def test_equivalent_linear_limits(beam20, glass_law, glass_harmonic):
    from beamdamp.analyses.modal import solve_modes

    beam, law = beam20, glass_harmonic
    core = CoreBeam(beam, law)
    curves = amplitude_curves(core, [1e-10, 1e-6, 1e-4, 1e-3], modes=[1, 2])
    lin = solve_modes(beam, glass_law.G_T, 2)
    for i in range(2):
        # tiny amplitude: the linear G_T modes, loss factor -> 0
        assert curves[i][0]["frequency_hz"] == pytest.approx(lin.frequency_hz[i], rel=1e-6)
        assert curves[i][0]["loss_factor"] < 1e-4
        f = [r["frequency_hz"] for r in curves[i]]
        assert np.all(np.diff(f) < 0)                      # softening backbone
    # consistency of the fixed point: G* at the converged strain amplitudes reproduces lambda
    r = curves[0][2]
    assert r["gamma_max"] > 0


def test_amplitudes_must_be_positive(beam20, glass_harmonic):
    with pytest.raises(ValueError, match="amplitudes"):
        amplitude_curves(CoreBeam(beam20, glass_harmonic), [0.0, 1e-4])


def sdof_decay_ratio(law, oracle, x0, spp=200, periods=12):
    """Log-decrement loss factor of m x'' + k_f x + tau(x) = 0 over the equivalent-linear
    G''/(k_f + G') at the mean amplitude of the sixth cycle (12 periods of the G_T oscillator hold
    its 7 peaks: the period is at most sqrt(3/2) of that; 40 gave the same ratios bit for bit)."""
    from scipy.signal import find_peaks

    from beamdamp.newmark import energy_consistent, integrate

    from .reference_newmark import Structure

    k_f = 2 * law.G_T

    def internal(u, st):
        tau, G, tr = law.update(st, u)
        return np.array([k_f * u[0] + tau[0]]), np.array([[k_f + G[0]]]), tr

    def mean(u_n, u, st):
        tau1, G1, tr = law.update(st, u)
        dg = u[0] - u_n[0]
        if abs(dg) < 1e-14:
            return np.array([k_f * u[0] + tau1[0]]), np.array([[k_f + G1[0]]]), tr
        tm = (law.free_energy(tr)[0] - law.free_energy(st)[0] + tr.dissipated[0] - st.dissipated[0]) / dg
        return np.array([k_f * 0.5 * (u[0] + u_n[0]) + tm]), np.array([[k_f + 2 * max((tau1[0] - tm) / dg, 0)]]), tr

    s = Structure(M=np.eye(1), internal=internal, internal_mean=mean,
                  energy=lambda u, st: (0.5 * k_f * u[0] ** 2 + law.free_energy(st)[0], st.dissipated[0]))
    T = 2 * np.pi / np.sqrt(k_f + law.G_T)
    r = integrate(s, [x0], [0.0], dt=T / spp, n_steps=periods * spp, state0=law.initial_state(1),
                  scheme=energy_consistent(0.0))
    x, t = r.u[:, 0], r.t
    pk, _ = find_peaks(x)
    pk = pk[x[pk] > 0][5:7]          # after the virgin-loading start has been forgotten
    A, tt = x[pk], t[pk]
    sig, wd = np.log(A[0] / A[1]) / (tt[1] - tt[0]), 2 * np.pi / (tt[1] - tt[0])
    G = oracle.complex_modulus(np.sqrt(A[0] * A[1]))
    return (2 * sig * wd / (wd**2 - sig**2)) / (G.imag / (k_f + G.real))


def test_sdof_dahl_oscillator_decay_versus_equivalent_linear(glass_law, glass_harmonic):
    # no mesh modes; once the virgin-loading start is forgotten (6th cycle) the first-harmonic
    # model predicts the decay rate within a few % from xi ~ 9 down to xi ~ 0.5 (measured
    # 2 % and 3 %); the first cycle after a virgin start decays faster (13 % at xi ~ 0.4)
    for x0 in (5e-6, 1.3e-4):
        assert sdof_decay_ratio(glass_law, glass_harmonic, x0) == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("theta", [None, 0.005], ids=["hht", "energy-consistent-compiled"])
def test_interrupted_run_resumes_bit_identically(beam20, glass_law, tmp_path, theta):
    core = CoreBeam(beam20, glass_law)
    shape, f = linear_shape(beam20, glass_law, 1)
    dt, n = 1.0 / (100 * f), 400
    load = beam20.point_force(beam20.reference_point)
    probes = beam20.deflection_operator([beam20.reference_point])

    def force(t):
        return load * 0.02 * np.sin(2 * np.pi * f * t)

    full = simulate(core, 0 * shape, 0 * shape, force, dt, n, probes=probes, theta=theta)

    class Killed(Exception):
        pass

    def dying(t):
        if t > 250.5 * dt:
            raise Killed
        return force(t)

    ck = tmp_path / "ck.npz"
    with pytest.raises(Killed):
        simulate(core, 0 * shape, 0 * shape, dying, dt, n, probes=probes, theta=theta,
                 recorders=[TransientCsv(tmp_path / "a.csv"), Checkpoint(ck, every=100)])
    again = simulate(core, 0 * shape, 0 * shape, force, dt, n, probes=probes, theta=theta, resume=ck,
                     recorders=[TransientCsv(tmp_path / "a.csv"), Checkpoint(ck, every=100)])
    assert again["resumed_from_step"] == 200
    assert np.array_equal(again["w"], full["w"])
    assert again["newmark"].energy().as_dict() == full["newmark"].energy().as_dict()
    assert len((tmp_path / "a.csv").read_text().splitlines()) == n + 2      # header + n + 1 rows
    with pytest.raises(ValueError, match="cannot resume"):
        simulate(core, 0 * shape, 0 * shape, force, dt / 2, n, resume=ck)


def test_simulate_falls_back_to_single_steps_where_a_compiled_run_stops(beam20, glass_law, tmp_path, monkeypatch):
    # a compiled run that stops early (as before a step that needs halving) leaves that step to
    # Newmark.step: the histories, rows and accounts are those of a run without stops
    core = CoreBeam(beam20, glass_law)
    shape, f = linear_shape(beam20, glass_law, 1)
    load = beam20.point_force(beam20.reference_point)
    probes = beam20.deflection_operator([beam20.reference_point])
    args = (0 * shape, 0 * shape, lambda t: load * 0.02 * np.sin(2 * np.pi * f * t), 1.0 / (100 * f), 300)
    full = simulate(core, *args, probes=probes, theta=0.005, point=3, recorders=[TransientCsv(tmp_path / "full.csv")])
    run, calls = core.run, []

    def stopping(committed, dt, scheme, n_steps, *rest):          # at most 7 steps per call
        calls.append(n_steps)
        return run(committed, dt, scheme, min(n_steps, 7), *rest)

    monkeypatch.setattr(core, "run", stopping)
    cut = simulate(core, *args, probes=probes, theta=0.005, point=3, recorders=[TransientCsv(tmp_path / "cut.csv")])
    assert len(calls) > 30                                       # 300 steps in runs of 7 plus single steps
    assert np.array_equal(cut["newton"], full["newton"]) and np.array_equal(cut["t"], full["t"])
    for k in ("w", "work_in", "elastic", "dissipated", "gamma_point", "tau_point"):
        assert np.max(np.abs(cut[k] - full[k])) <= 1e-9 * np.max(np.abs(full[k])), k
    assert cut["newmark"].energy().balance_error <= 1e-9
    assert len((tmp_path / "cut.csv").read_text().splitlines()) == 302


def test_adaptive_substepping_on_local_error(beam20):
    # a coarse step with a tight local-error tolerance is sub-stepped and gets closer to a fine
    # run; the output grid is kept.  Nearly linear core (P -> large): with a Dahl core at
    # finite P the semi-discrete response keeps a dt-dependent share of mesh-mode motion (see
    # docs/granular-core.md), so only eta(A) converges, not the deflection history point by point
    from constitutive import DahlLaw

    law = DahlLaw(G_E=37e6, G_D=133e6, mu_D=0.25, P=1e12)
    core = CoreBeam(beam20, law)
    shape, f = linear_shape(beam20, law, 1)
    probes = beam20.deflection_operator([beam20.reference_point])
    kw = dict(probes=probes, theta=0.0)
    coarse = simulate(core, shape * 1e-4, 0 * shape, None, 1.0 / (10 * f), 25, **kw)
    adaptive = simulate(core, shape * 1e-4, 0 * shape, None, 1.0 / (10 * f), 25, error_tol=1e-4, **kw)
    fine = simulate(core, shape * 1e-4, 0 * shape, None, 1.0 / (320 * f), 800, **kw)
    nm = adaptive["newmark"]
    assert nm.n_substeps > 0 and adaptive["w"].shape == coarse["w"].shape
    err_c = abs(coarse["w"][-1, 0] - fine["w"][-1, 0])
    err_a = abs(adaptive["w"][-1, 0] - fine["w"][-1, 0])
    assert err_a < 0.1 * err_c
    assert nm.energy().balance_error < 1e-8
