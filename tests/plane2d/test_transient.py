"""plane2d transient (beamdamp.plane2d.transient): the 2D section through the shared Newmark driver.

Oracles: the elastic free decay's frequency against the model's own modes (the trapezoidal rule's
period elongation (N/pi) arctan(pi/N) - 1 is the only difference) and its loss factor against the
scheme's booked 2 pi theta / N; second order in dt (theta = 0); the energy account closed; the tensor
Dahl element equal to the 1D law in simple shear; a granular core's balance closed to round-off of
the point energies; refusals in one line."""

from __future__ import annotations

import math
import sys
import tomllib
import copy
from pathlib import Path

import numpy as np
import pytest

from constitutive import DahlLaw
from constitutive.continuum import (contract, dahl_tensor_increment, dahl_tensor_increment_pressure,
                                    deviator_plane_strain, equivalent_increment)
from constitutive.pressure import stress_under_pressure

import beamdamp
from beamdamp.newmark import Newmark, energy_consistent
from beamdamp.nonlinear.transient import frequency_error
from beamdamp.plane2d.exact import Layer
from beamdamp.plane2d.model import Plane2D, solve_modes
from beamdamp.plane2d.transient import Plane2DCore

sys.path.insert(0, str(Path(__file__).parent))
from example_scene import example_scene  # noqa: E402

DECAY = Path(__file__).resolve().parents[2] / "examples" / "granular_cantilever_decay.toml"


def _thick(n=20, layer_elements=(1, 2, 1), plane="stress"):
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    core = Layer(20e-3, G=0.2e6, nu=0.45, density=1000)
    return Plane2D(length=0.2, width=0.01, layers=[al, core, al], support="simply-supported", plane=plane,
                   n_elements=n, layer_elements=layer_elements)


def _free_decay(model, core, steps_per_period, periods, theta, amplitude=1e-4):
    modes = solve_modes(model, 1)
    phi = np.real(modes.vectors[:, 0])
    phi *= amplitude / model.peak_deflection(phi)[1].real
    f = float(modes.frequency_hz[0])
    dt = 1.0 / (steps_per_period * f)
    nm = Newmark(core.structure(), phi, 0 * phi, state0=core.initial_state(), scheme=energy_consistent(theta))
    x_ref = model.peak_deflection(phi)[0]
    P = model.deflection_operator([x_ref])
    t, w = [0.0], [float((P @ nm.u)[0])]
    for _ in range(int(periods * steps_per_period)):
        nm.step(dt)
        t.append(nm.t)
        w.append(float((P @ nm.u)[0]))
    return np.array(t), np.array(w), f, nm


def test_elastic_free_decay_frequency_and_loss_factor_are_the_modes_and_the_schemes():
    from beamdamp.damping import envelope_decay

    model = _thick()
    N, theta = 50, 0.005
    t, w, f, nm = _free_decay(model, Plane2DCore(model), N, 8, theta)
    decay = envelope_decay(t, w)
    f_decay = np.median([d["frequency_hz"] for d in decay])
    eta = np.median([d["loss_factor"] for d in decay])
    # the discrete mode's frequency, with the trapezoidal rule's period elongation (-0.13 % at N = 50)
    assert f_decay / f - 1 == pytest.approx(frequency_error(N), abs=2e-4)
    assert abs(f_decay / f - 1) < 5e-3
    assert eta == pytest.approx(2 * math.pi * theta / N, rel=0.03)
    E = nm.energy()
    assert E.balance_error < 1e-6          # the round-off of K u (eps ||abs(K) abs(u)|| ~ 1e-6 ||K u||)
    assert E.algorithmic / E.work_in == pytest.approx(1 - math.exp(-2 * math.pi * eta * 8), rel=0.05)


def test_elastic_response_is_second_order_in_dt():
    # theta = 0: from the mode shape, the exact semi-discrete motion is phi cos(omega t); the error at
    # t = 2.25 periods (a zero crossing: the phase error enters linearly, not squared) falls like dt^2
    model = _thick(n=10)
    errors = []
    for N in (16, 32, 64):
        t, w, f, _ = _free_decay(model, Plane2DCore(model), N, 2.25, 0.0)
        errors.append(abs(w[-1] / w[0] - math.cos(2 * math.pi * f * t[-1])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.15), orders


def _simple_shear_path():
    return 3e-4 * np.sin(np.linspace(0, 6 * np.pi, 301)) * np.linspace(0.2, 1.0, 301)


def test_tensor_dahl_element_is_the_1d_law_in_simple_shear():
    law = DahlLaw(G_E=18.1e6, G_D=39.4e6, mu_D=0.14, P=3e4)
    g = _simple_shear_path()
    tau_1d = law.stress_history(g)
    state = law.initial_state(())
    s, D, tau = np.zeros(4), 0.0, [0.0]
    for k in range(1, g.size):
        _, dev0 = deviator_plane_strain(0.0, 0.0, g[k - 1])
        _, dev1 = deviator_plane_strain(0.0, 0.0, g[k])
        step = dahl_tensor_increment(s, dev1 - dev0, law.G_D, law.threshold)
        s = step.s1
        D += step.dissipation
        tau.append(s[3] + law.G_E * g[k])
        state = law.update(state, np.array(g[k]))[2]
    assert np.max(np.abs(np.array(tau) - tau_1d)) < 1e-13 * np.max(np.abs(tau_1d))
    assert D == pytest.approx(float(state.dissipated), rel=1e-13)


def test_tensor_dahl_element_stays_within_its_von_mises_limit_and_dissipates():
    rng = np.random.default_rng(3)
    G_D, c = 40e6, 4e3
    s = np.zeros(4)
    for _ in range(200):
        de = rng.normal(size=4) * 2e-5
        de[:3] -= de[:3].mean()                        # a deviator
        s1, s_mean, d = dahl_tensor_increment(s, de, G_D, c)[:3]
        assert d >= -1e-12 * abs(contract(s_mean, de))
        assert math.sqrt(contract(s1, s1) / 2) <= c * (1 + 1e-12)
        # the tangents are the derivatives of s_mean and s1 (central differences)
        h = rng.normal(size=4) * 1e-10
        h[:3] -= h[:3].mean()
        plus, minus = dahl_tensor_increment(s, de + h, G_D, c), dahl_tensor_increment(s, de - h, G_D, c)
        for k, T in ((1, dahl_tensor_increment(s, de, G_D, c).mean_tangent),
                     (0, dahl_tensor_increment(s, de, G_D, c).end_tangent)):
            fd = 0.5 * (plus[k] - minus[k])
            assert np.linalg.norm(fd - T @ h) < 1e-7 * np.linalg.norm(fd)
        # the mean is the exact mean of the path: the midpoint rule on 64 sub-steps agrees
        sub, acc = s, np.zeros(4)
        for _ in range(64):
            nxt = dahl_tensor_increment(sub, de / 64, G_D, c).s1
            acc += 0.5 * (sub + nxt) / 64
            sub = nxt
        assert np.allclose(sub, s1, rtol=0, atol=1e-10 * c)
        assert np.allclose(acc, s_mean, rtol=0, atol=1e-4 * c)
        s = s1


def test_granular_core_balance_closes_to_the_newton_tolerance():
    model = _thick(n=10, plane="strain")
    law = DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3)
    K = 6e5
    core = Plane2DCore(model, law, bulk_modulus=K)
    t, w, f, nm = _free_decay(model, core, 50, 3, 0.005, amplitude=2e-3)
    E = nm.energy()
    assert E.dissipated > 0.05 * E.work_in             # the Dahl core damps at this amplitude
    # the exact mean stress closes the balance up to the Newton residual left (rtol 1e-7): 2.0e-8
    assert E.balance_error < 1e-7
    assert np.all(np.sqrt(contract(nm.state.s_D, nm.state.s_D) / 2) <= law.threshold * (1 + 1e-12))


def test_pressure_dahl_tensor_element_is_the_1d_prescribed_pressure_law_in_simple_shear():
    # oracle: constitutive's own prescribed-pressure integration (1D, substeps at the friction limit
    # of their midpoints), along a shear path whose p(t) crosses zero (unjammed part of the path)
    law = DahlLaw(G_E=18.1e6, G_D=39.4e6, mu_D=0.14, P=3e4)
    g = _simple_shear_path()
    p = law.P * (0.4 + 0.9 * np.sin(1.3 * np.linspace(0, 6 * np.pi, g.size)))
    assert p.min() < 0 < p.max()
    for m in (1, 3):
        tau_D, D = stress_under_pressure(law, g, p, substeps=m)
        tau_D = tau_D - law.G_E * g
        s, acc, out = np.zeros(4), 0.0, [0.0]
        for k in range(1, g.size):
            step = dahl_tensor_increment_pressure(s, np.array([0, 0, 0, 0.5 * (g[k] - g[k - 1])]), law.G_D, law.mu_D,
                                                  p[k - 1], p[k], m)
            assert step.dissipation >= -1e-12 * law.threshold * abs(g[k] - g[k - 1])
            s, acc = step.s1, acc + step.dissipation
            out.append(s[3])
        assert np.max(np.abs(np.array(out) - tau_D)) < 1e-12 * np.max(np.abs(tau_D))
        assert acc == pytest.approx(D[-1], rel=1e-12)


def test_pressure_dahl_tensor_element_tangents_and_its_constant_pressure_limit():
    rng = np.random.default_rng(5)
    G_D, mu_D, P = 40e6, 0.14, 3e4
    s = np.zeros(4)
    for _ in range(60):
        de = rng.normal(size=4) * 2e-5
        de[:3] -= de[:3].mean()
        fixed, moving = dahl_tensor_increment(s, de, G_D, mu_D * P), dahl_tensor_increment_pressure(s, de, G_D, mu_D,
                                                                                                  P, P)
        for k in range(3):
            assert np.allclose(moving[k], fixed[k], rtol=1e-13, atol=1e-13 * mu_D * P)
        p0, p1 = P * (1 + 0.4 * rng.normal(size=2))
        for m in (1, 4):
            r = dahl_tensor_increment_pressure(s, de, G_D, mu_D, p0, p1, m)
            h = rng.normal(size=4) * 1e-10
            h[:3] -= h[:3].mean()
            hp = rng.normal() * 1e-3
            plus = dahl_tensor_increment_pressure(s, de + h, G_D, mu_D, p0, p1 + hp, m)
            minus = dahl_tensor_increment_pressure(s, de - h, G_D, mu_D, p0, p1 - hp, m)
            for k, (T, t_p) in ((1, r.mean_tangent), (0, r.end_tangent)):
                fd = 0.5 * (plus[k] - minus[k])
                assert np.linalg.norm(fd - (T @ h + t_p * hp)) < 1e-6 * np.linalg.norm(fd)
        s = fixed.s1


def test_pressure_dahl_tensor_substeps_at_constant_pressure_compose_to_the_exact_step():
    # the exact solution along a straight path is a semigroup: m substeps of de/m at one friction
    # limit are the single exact step over de (to round-off of c); one substep is the same code path
    rng = np.random.default_rng(11)
    G_D, mu_D, P = 40e6, 0.14, 3e4
    c = mu_D * P
    s = np.zeros(4)
    for _ in range(100):
        de = rng.normal(size=4) * 10 ** rng.uniform(-7, -4)
        de[:3] -= de[:3].mean()
        exact = dahl_tensor_increment(s, de, G_D, c)
        one = dahl_tensor_increment_pressure(s, de, G_D, mu_D, P, P, 1)
        assert all(np.array_equal(x, y) for x, y in zip(exact[:3], one[:3]))
        for m in (3, 8):
            r = dahl_tensor_increment_pressure(s, de, G_D, mu_D, P, P, m)
            assert np.max(np.abs(r.s1 - exact.s1)) < 2e-15 * c
            assert np.max(np.abs(r.s_mean - exact.s_mean)) < 2e-15 * c
            # D = work - Delta psi: to the round-off of psi_D = s:s / 4 G_D and of c Delta gamma_eq
            scale = (contract(s, s) + contract(exact.s1, exact.s1)) / (4 * G_D) + c * equivalent_increment(de)
            assert abs(r.dissipation - exact.dissipation) < 1e-14 * scale
        s = exact.s1


def _coupled_decay(law, K, amplitude, coupled, periods=1):
    model = _thick(n=10, plane="strain")
    core = Plane2DCore(model, law, bulk_modulus=K, pressure_coupling=coupled)
    return core, _free_decay(model, core, 50, periods, 0.005, amplitude=amplitude)


def test_pressure_coupled_core_closes_its_balance_and_tends_to_the_uncoupled_core():
    # the same threshold mu_D P0 at growing P0 (mu_D P0 fixed): dp / P0 -> 0, so the coupled run
    # tends to the uncoupled one. Measured: the difference falls like (dp / P0)^2 (1.8e-4, 1.8e-6,
    # 1.7e-8 at F = 1, 10, 100: the loop under +dp and -dp is the same, as in the equivalent-linear
    # G*(dp) = G*(-dp)); first order would leave 1e-2 of it at F = 100
    K, amp = 6e5, 2e-3
    ref = _coupled_decay(DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3), K, amp, False)[1]
    diff = []
    for F in (1.0, 100.0):
        core, (t, w, f, nm) = _coupled_decay(DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15 / F, P=3e3 * F), K, amp, True)
        E = nm.energy()
        assert E.balance_error < 1e-7              # the exact mean of the discrete path: Newton tolerance
        assert E.dissipated > 0.05 * E.work_in
        diff.append(np.max(np.abs(w - ref[1])) / np.max(np.abs(ref[1])))
        if F == 1.0:
            swing = 1 - nm.state.p_min.min() / 3e3     # dp / P0 reached in this run
    assert 0.05 < swing < 1 and diff[0] > 1e-4        # the coupling moves the answer here
    assert diff[1] < 1e-3 * diff[0]


def test_pressure_coupled_scene_reports_the_unjammed_core_in_the_summary():
    with open(DECAY, "rb") as handle:
        gran = tomllib.load(handle)
    gran["output"] = {"vtk": False, "plots": False}
    gran["model"] = {"kind": "plane2d", "plane": "strain", "elements": 10, "layer_elements": [1, 2, 1],
                     "pressure_coupling": True}
    gran["analysis"].update(duration=0.5 / 78, steps_per_period=30, progress=False, checkpoint_every=0)
    gran["analysis"]["excitation"]["amplitude"] = 4e-3       # dp ~ 1.06 P0 at the clamp: unjammed there
    s = beamdamp.run(gran)
    pc = s["pressure_coupling"]
    assert pc["enabled"] and pc["p_min_pa"] < 0 < pc["unjammed_points"] < pc["points"]
    assert any("unjammed" in w for w in s["warnings"])
    assert s["energy"]["balance_error"] < 1e-7


def test_pressure_coupled_core_unjams_with_finite_answers_and_a_warning():
    law = DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3)
    core, (t, w, f, nm) = _coupled_decay(law, 6e5, 2e-2, True)
    assert np.all(np.isfinite(w)) and nm.state.p_min.min() < 0
    assert nm.energy().balance_error < 1e-7
    info, warnings = core.transient_summary(nm.state)
    assert info["enabled"] and info["unjammed_points"] > 0 and info["p_min_pa"] < 0
    assert len(warnings) == 1 and "unjammed" in warnings[0]


def test_granular_core_at_a_large_friction_limit_is_the_elastic_core_in_either_plane():
    # mu_D P -> infinity: s_D = 2 G_D e, the core elastic with G_T = G_E + G_D and K; the elastic
    # core's own path (the plane's Lame constant from G_T and nu(K, G_T)) is the oracle, and in
    # plane stress it checks the local sigma_yy = 0 iteration and the condensed tangent
    G_E, G_D, K = 6e4, 1.4e5, 6e5
    G_T = G_E + G_D
    nu = (3 * K - 2 * G_T) / (2 * (3 * K + G_T))
    out = {}
    for plane in ("strain", "stress"):
        al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
        model = Plane2D(length=0.2, width=0.01, layers=[al, Layer(20e-3, G=G_T, nu=nu, density=1000), al],
                        support="simply-supported", plane=plane, n_elements=10, layer_elements=(1, 2, 1))
        w_el = _free_decay(model, Plane2DCore(model), 50, 1, 0.005, amplitude=2e-3)[1]
        core = Plane2DCore(model, DahlLaw(G_E=G_E, G_D=G_D, mu_D=0.15, P=3e12), bulk_modulus=K)
        _, w, _, nm = _free_decay(model, core, 50, 1, 0.005, amplitude=2e-3)
        assert np.max(np.abs(w - w_el)) < 1e-6 * np.max(np.abs(w_el))     # measured 1.0e-8, 1.5e-8
        out[plane] = np.max(np.abs(nm.state.e_yy)) / np.max(np.abs(nm.state.e_xx))
    # the lateral strain is there in plane stress: -nu/(1 - nu) (e_xx + e_zz) for the elastic core
    assert out["strain"] == 0.0 and out["stress"] > 0.1


def _sigma_yy(core, state):
    from constitutive.continuum import deviator

    tr, dev = deviator(state.e_xx, state.e_yy, state.e_zz, state.gamma)
    return core.K * tr + 2 * core.G_E * dev[:, 1] + state.s_D[:, 1]


def hht_release(model, core, steps: int, steps_per_period: int, amplitude: float = 2e-3):
    """The Newmark run (HHT, alpha = -0.05) of ``core`` released from the first mode scaled to
    ``amplitude`` (m), after ``steps`` steps of 1/``steps_per_period`` of its period."""
    from beamdamp.newmark import hht

    modes = solve_modes(model, 1)
    phi = np.real(modes.vectors[:, 0])
    phi *= amplitude / model.peak_deflection(phi)[1].real
    nm = Newmark(core.structure(), phi, 0 * phi, state0=core.initial_state(), scheme=hht(-0.05))
    for _ in range(steps):
        nm.step(1.0 / (steps_per_period * float(modes.frequency_hz[0])))
    return nm


def test_plane_stress_granular_core_closes_its_balance_with_sigma_yy_zero():
    model = _thick(n=10, plane="stress")
    law = DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3)
    core = Plane2DCore(model, law, bulk_modulus=6e5)
    t, w, f, nm = _free_decay(model, core, 50, 1, 0.005, amplitude=2e-3)
    E, st = nm.energy(), nm.state
    tau = np.max(np.abs(core.G_E * st.gamma + st.s_D[:, 3]))
    assert E.dissipated > 0.05 * E.work_in and E.balance_error < 1e-7
    assert np.max(np.abs(st.e_yy)) > 1e-5                       # the lateral strain is free
    # the energy-consistent step zeroes the step's mean sigma_yy (no work): the end's is O(dt^2)
    assert np.max(np.abs(_sigma_yy(core, st))) < 1e-2 * tau     # measured 1.2e-3 after 2 periods
    # HHT zeroes the end's, here with the pressure coupling
    core = Plane2DCore(model, law, bulk_modulus=6e5, pressure_coupling=True)
    st = hht_release(model, core, 15, 50).state
    assert np.max(np.abs(_sigma_yy(core, st))) < 1e-11 * np.max(np.abs(core.G_E * st.gamma + st.s_D[:, 3]))


@pytest.mark.slow
def test_thin_elastic_core_agrees_with_beam1d_in_time():
    # faces nu = 0: plane strain and plane stress faces bend alike, and like Euler-Bernoulli faces
    base = example_scene(analysis={"type": "transient", "duration": 4 / 42.0, "steps_per_period": 50,
                                   "progress": False, "checkpoint_every": 0,
                                   "excitation": {"kind": "initial-deflection", "amplitude": 1e-4}})
    base["layers"]["core"]["thickness"] = 0.5e-3
    base["materials"]["foam"] = {"model": "elastic", "E": 2.6e6, "nu": 0.3, "density": 1000}
    out = {}
    for kind, model in (("beam1d", {"kind": "beam1d", "elements": 40}),
                        ("plane2d", {"kind": "plane2d", "elements": 40, "layer_elements": [1, 2, 1]})):
        sc = copy.deepcopy(base)
        sc["model"] = model
        out[kind] = beamdamp.run(sc)
    d1, d2 = out["beam1d"]["decay"], out["plane2d"]["decay"]
    assert d2[0]["frequency_hz"] == pytest.approx(d1[0]["frequency_hz"], rel=2e-3)
    assert out["plane2d"]["energy"]["balance_error"] < 1e-6


def test_scene_route_writes_the_csv_summary_and_2d_frames(tmp_path):
    import meshio

    sc = example_scene(model={"kind": "plane2d", "elements": 10, "layer_elements": [1, 2, 1]},
                       analysis={"type": "transient", "duration": 2 / 42.0, "steps_per_period": 20, "progress": False,
                                 "vtk_frames": 3, "excitation": {"kind": "initial-deflection", "amplitude": 1e-4}})
    sc["materials"]["foam"] = {"model": "elastic", "E": 0.58e6, "nu": 0.45, "density": 1000}
    sc["output"] = {"vtk": True, "plots": False}
    s = beamdamp.run(sc, tmp_path)
    assert s["model"]["kind"] == "plane2d"
    assert {"transient.csv", "transient.pvd"} <= set(s["files"])
    frames = sorted((tmp_path / "transient").glob("frame_*.vtu"))
    assert len(frames) == 3
    mesh = meshio.read(frames[-1])
    assert mesh.cells[0].type == "quad9" and "displacement" in mesh.point_data
    assert {"stress_xz", "mean_stress", "dissipation_density"} <= set(mesh.cell_data)
    rows = (tmp_path / "transient.csv").read_text().splitlines()
    assert len(rows) == s["steps"] + 2                   # header, t = 0 and one row per step


def test_refusals_name_the_key():
    ve = example_scene(analysis={"type": "transient", "duration": 0.01,
                                 "excitation": {"kind": "initial-deflection", "amplitude": 1e-4}},
                       model={"kind": "plane2d", "elements": 10, "layer_elements": [1, 2, 1]})
    with pytest.raises(ValueError, match="materials.foam.model = 'viscoelastic'.*no point kernel"):
        beamdamp.run(ve)
    el = example_scene(analysis={"type": "transient", "duration": 0.01,
                                 "excitation": {"kind": "initial-deflection", "amplitude": 1e-4}},
                       model={"kind": "plane2d", "elements": 10, "layer_elements": [1, 2, 1], "pressure_coupling": True})
    el["materials"]["foam"] = {"model": "elastic", "E": 0.58e6, "nu": 0.45, "density": 1000}
    with pytest.raises(ValueError, match="model.pressure_coupling = true needs a core law with a friction limit"):
        beamdamp.run(el)


# a Dahl core with n_D = 2 and a cubic term (G_NL gamma^3 = 0.2 kPa at gamma = 1e-4 against G_E gamma =
# 1.8 kPa): the power-law tensor element and the cubic potential against the 1D kernels, the same
# tolerances; measured amplitude -0.02 .. +0.09 %, f +0.24 .. +0.29 %, eta -1.3 .. +0.1 %, balance 1.5e-11
_DAHL_N2_CUBIC = {"model": "dahl", "G_E": 18.1e6, "G_D": 39.4e6, "mu_D": 0.14, "P": 3e4, "n_D": 2.0, "G_NL": 2e14,
                  "density": 1500, "K": 1.21e8}


@pytest.mark.slow
@pytest.mark.parametrize("plane, core", [("strain", None), ("stress", None), ("strain", _DAHL_N2_CUBIC)],
                         ids=["strain", "stress", "strain-n_D-2-G_NL"])
def test_thin_granular_core_decay_agrees_with_beam1d(plane, core):
    # plane stress (the local sigma_yy = 0 iteration) measured: eta -1.0, -0.24, +0.04 % against
    # beam1d, +0.05, +0.05, +0.01 % against plane strain (faces nu = 0, thin core: nu-effects small)
    # the example cantilever (h_c/L = 0.033) with faces nu = 0, plane strain, 30 elements, 100 steps per
    # period (benchmarks/bench_plane2d_transient.py's settings): free decay from 1 mm at the tip; the equivalent-linear 2D and 1D models agree within 0.25-1.8 % in eta there, the 1D
    # equivalent-linear model is 0.4-12 % from its transient (docs/granular-core.md): the two
    # transients must agree within the first, measured -1.1 % .. 0 % (bench_plane2d_transient.py)
    decay_against_beam1d(plane, core)


def decay_against_beam1d(plane: str, core: dict | None = None) -> dict:
    """The summaries {"beam1d", "plane2d"} of the example cantilever's free decay from 1 mm at the
    tip (faces nu = 0, 30 elements, 100 steps per period, 6.5 periods) with ``core`` (a materials
    table; default the example's granular Dahl core) in both models, asserted to agree per decay
    window: amplitude 1 %, f 0.5 %, eta 3 %; the plane2d balance < 1e-7."""
    with open(DECAY, "rb") as handle:
        base = tomllib.load(handle)
    base["output"] = {"vtk": False, "plots": False}
    base["materials"]["aluminium"]["nu"] = 0.0
    if core is not None:
        base["materials"]["glass-beads"] = core
    base["analysis"].update(duration=6.5 / 78.0, steps_per_period=100, progress=False, checkpoint_every=0)
    base["analysis"]["excitation"]["amplitude"] = 1e-3
    out = {}
    for kind, model in (("beam1d", {"kind": "beam1d", "elements": 30}),
                        ("plane2d", {"kind": "plane2d", "plane": plane, "elements": 30, "layer_elements": [1, 2, 1]})):
        sc = copy.deepcopy(base)
        sc["model"] = model
        out[kind] = beamdamp.run(sc)
    d1, d2 = out["beam1d"]["decay"], out["plane2d"]["decay"]
    assert len(d1) == len(d2) >= 2
    for a, b in zip(d1, d2):
        assert b["amplitude"] == pytest.approx(a["amplitude"], rel=0.01)
        assert b["frequency_hz"] == pytest.approx(a["frequency_hz"], rel=5e-3)
        assert b["loss_factor"] == pytest.approx(a["loss_factor"], rel=0.03)
    assert out["plane2d"]["energy"]["balance_error"] < 1e-7
    return out


def test_elastic_forced_response_is_the_frf():
    # F sin(Omega t) at mid-span, Omega = half the first mode, started with a half-cosine ramp over 8
    # periods; the first harmonic of w(L/2) over the last 6 periods against the direct harmonic solve
    # (K - Omega^2 M) U = F of the same model. The free vibration left is at ~2 Omega: orthogonal to
    # the first harmonic over whole periods. The scheme's frequency warping at 200 steps per forcing
    # period moves the response by ~1e-3 here.
    model = _thick()
    f1 = float(solve_modes(model, 1).frequency_hz[0])
    f = 0.5 * f1
    W = 2 * math.pi * f
    load = model.point_force(0.1)
    T_ramp = 8 / f

    def force(t):
        ramp = 0.5 * (1.0 - math.cos(math.pi * t / T_ramp)) if t < T_ramp else 1.0
        return load * (ramp * math.sin(W * t))

    core = Plane2DCore(model)
    zero = np.zeros(model.n)
    nm = Newmark(core.structure(), zero, zero, state0=core.initial_state(), force=force, scheme=energy_consistent(0.0))
    P = model.deflection_operator([0.1])
    N, periods = 200, 14
    dt = 1.0 / (N * f)
    t, w = [], []
    for _ in range(N * periods):
        nm.step(dt)
        t.append(nm.t)
        w.append(float((P @ nm.u)[0]))
    t, w = np.array(t[-6 * N:]), np.array(w[-6 * N:])
    a = 2.0 * np.mean(w * np.exp(-1j * W * t))              # w ~ Im(a e^{i W t}) -> |a| the amplitude
    U = model.harmonic_solver(model.stiffness(), model.M)(W ** 2)(load)
    H = float((P @ U)[0])
    assert abs(a) == pytest.approx(abs(H), rel=3e-3)
    assert nm.energy().balance_error < 1e-6
