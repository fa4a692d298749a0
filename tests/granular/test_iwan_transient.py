"""Transient runs of a beam with a Masing/Iwan core (constitutive.masing.MasingLaw) against the law's
closed-form Masing loop: the recorded (gamma, tau) of a core point follow the Masing rules on the
interpolated backbone (tests/constitutive/test_iwan.py), the energy balance closes, and over a
steady forced cycle the beam dissipates sum_q w_q E_diss(range_q / 2), the closed-form loop energy
of each point's strain range (a Masing loop's area depends only on its two reversal points)."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from beamdamp.beam1d import Beam1D
from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.transient import linear_shape, simulate
from constitutive.masing import MasingLaw

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "constitutive"))
from test_iwan import interpolated_backbone, masing_rules, nodes  # noqa: E402  (the closed-form oracles)

LAW = MasingLaw(G_max=57e6, gamma_r=1e-4, a=0.9)


def beam(n_elements=8):
    return Beam1D(length=0.3, width=0.03, h_bottom=1e-3, h_core=10e-3, h_top=1e-3, E_bottom=70e9, E_top=70e9,
                  rho_bottom=2700.0, rho_core=1490.0, rho_top=2700.0, support="cantilever", n_elements=n_elements)


def loop_energy(law, half_range):
    """E_diss = 8 int_0^A F - 4 A F(A) of the interpolated backbone F (trapezoid on its nodes: exact)."""
    F = interpolated_backbone(law)
    gy = nodes(law)
    x = np.concatenate([[0.0], gy[gy < half_range], [half_range]])
    return 8.0 * np.trapezoid(F(x), x) - 4.0 * half_range * F(half_range)


def test_free_decay_follows_the_masing_rules_and_balances_energy():
    b = beam()
    core = CoreBeam(b, LAW)
    shape, f = linear_shape(b, LAW, 1)
    q = int(np.argmax(np.abs(core.strain_operator @ shape)))   # the most strained core point
    spp, periods = 60, 6
    res = simulate(core, shape * 2e-3, np.zeros(b.n), None, 1.0 / (f * spp), periods * spp, theta=0.005, point=q)
    g, tau = res["gamma_point"], res["tau_point"]
    assert np.abs(g).max() > 3 * LAW.gamma_r                # well into the nonlinear range
    expected = masing_rules(g, interpolated_backbone(LAW))
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    e = res["newmark"].energy()
    assert abs(e.balance_error) < 1e-8
    assert res["dissipated"][-1] > 0.5 * res["work_in"][-1]  # most of the initial energy is gone
    # the vibration decays (about a residual strain: the core keeps slip where it yielded)
    assert np.ptp(g[-spp:]) < 0.2 * np.ptp(g[:spp])


def test_steady_forced_cycle_dissipates_the_closed_form_loop_energy():
    b = beam()
    core = CoreBeam(b, LAW)
    _, f1 = linear_shape(b, LAW, 1)
    f = 0.3 * f1                                         # well below the (softened) resonance
    spp, periods, T_ramp = 60, 14, 4.0 / f
    load = b.point_force(b.length) * 2.0                  # N at the tip

    def force(t):
        ramp = 0.5 * (1.0 - math.cos(math.pi * t / T_ramp)) if t < T_ramp else 1.0
        return load * ramp * math.sin(2 * math.pi * f * t)

    res = simulate(core, np.zeros(b.n), np.zeros(b.n), force, 1.0 / (f * spp), periods * spp, theta=0.005,
                   probes=core.strain_operator)            # records gamma at every core point
    last = res["w"][-spp - 1:]
    ranges = np.ptp(last, axis=0)
    assert ranges.max() > 20 * LAW.gamma_r                # deep in the nonlinear range
    expected = float(core.w.ravel() @ np.array([loop_energy(LAW, 0.5 * r) for r in ranges]))
    dissipated = res["dissipated"][-1] - res["dissipated"][-spp - 1]
    # measured 1.6e-6 after 14 periods (the free part still decays: 5.6e-5 after 10)
    assert dissipated == pytest.approx(expected, rel=1e-5)
    assert abs(res["newmark"].energy().balance_error) < 1e-8


def test_transient_scene_with_an_iwan_core():
    import beamdamp

    scene = {
        "format": 1, "name": "iwan-decay",
        "beam": {"length": 0.3, "width": 0.03, "support": "cantilever"},
        "layers": {"bottom": {"thickness": 1e-3, "material": "al"}, "core": {"thickness": 1e-2, "material": "core"},
                   "top": {"thickness": 1e-3, "material": "al"}},
        "materials": {"al": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700},
                      "core": {"model": "iwan", "G_max": 57e6, "gamma_r": 1e-4, "a": 0.9, "density": 1490.0}},
        "model": {"elements": 6},
        "output": {"vtk": False, "plots": False},
        "analysis": {"type": "transient", "duration": 0.05, "steps_per_period": 50, "progress": False,
                     "excitation": {"kind": "initial-deflection", "mode": 1, "amplitude": 1e-3}},
    }
    s = beamdamp.run(scene)
    assert s["law"]["class"] == "MasingLaw" and s["law"]["gamma_r"] == 1e-4
    e = s["energy"]
    assert abs(e["balance_error"]) < 1e-8 and e["dissipated"] > 0.5 * e["work_in"]


@pytest.mark.parametrize("scheme", ["energy-consistent", "hht"])
def test_compiled_step_is_the_python_newton_loop(scheme):
    # the stepper compiled from iwan_point (kernels.make_stepper) against the Python Newton loops of
    # tests/granular/reference_newmark.py around the law's update: same histories, energies, iterations
    from beamdamp.newmark import energy_consistent, hht, integrate
    from .reference_newmark import reference

    b = beam(12)
    core = CoreBeam(b, LAW)
    fast = core.structure()
    assert fast.run is not None and core.kernel.name == "iwan"
    slow = reference(fast)
    shape, f = linear_shape(b, LAW, 1)
    tip = b.deflection_operator([b.reference_point])
    runs = [integrate(s, 1e-3 * shape, 0 * shape, dt=1.0 / (60 * f), n_steps=150, state0=core.initial_state(),
                      scheme=energy_consistent(0.01) if scheme == "energy-consistent" else hht(-0.05),
                      observe=lambda nm: float((tip @ nm.u)[0])) for s in (fast, slow)]
    a, r = runs
    w_a, w_r = np.array(a.observed), np.array(r.observed)
    assert np.max(np.abs(w_a - w_r)) <= 1e-9 * np.max(np.abs(w_r))
    for k in ("kinetic", "elastic", "dissipated"):
        assert abs(getattr(a.energy, k) - getattr(r.energy, k)) <= 1e-9 * r.energy.work_in, k
    # the same Newton iterations, but for a step whose residual lands on the round-off floor, a tie
    # the two codes' last bits decide differently (measured: 1 step of 150, energy-consistent)
    assert np.sum(a.newton != r.newton) <= 2 and np.max(np.abs(a.newton - r.newton)) <= 1
    assert r.energy.dissipated > 0.3 * r.energy.work_in          # the core yields
    if scheme == "energy-consistent":
        assert abs(a.energy.balance_error) <= 1e-10


def test_compiled_run_in_chunks_repeats_the_uninterrupted_one_bit_for_bit(tmp_path):
    # a chunk boundary (here every 37 steps, where a checkpoint is written) restarts the compiled
    # run from the committed state, whose stress and free energy then come from the law's own
    # stress() and free_energy(): they must be the kernel's values to the last bit
    from beamdamp.nonlinear.recorders import Checkpoint

    b = beam()
    shape, f = linear_shape(b, LAW, 1)
    runs = [simulate(CoreBeam(b, LAW), shape * 1e-3, np.zeros(b.n), None, 1.0 / (f * 50), 150, theta=0.005,
                     point=3, recorders=rec) for rec in ((), (Checkpoint(tmp_path / "ck.npz", every=37),))]
    for key in ("w", "gamma_point", "tau_point", "dissipated", "elastic", "kinetic"):
        assert np.array_equal(runs[0][key], runs[1][key]), key


def test_free_decay_with_the_elastic_branch_keeps_its_memory_and_balances_energy():
    # the split law (b = 1 and the branch G_E(A)): its extra internal variable A travels through the
    # compiled stepper; the recorded (gamma, tau) of a core point are the Masing rules on the
    # generalised hyperbola plus G_E(max |gamma| so far) gamma, and the energy balance closes
    from test_iwan import elastic_oracle, gh_interpolated

    law = MasingLaw(G_max=30e6, gamma_r=1e-4, a=1.3, b=1.0, G_E=20e6, gamma_E=1e-4)
    b = beam()
    core = CoreBeam(b, law)
    shape, f = linear_shape(b, law, 1)
    q = int(np.argmax(np.abs(core.strain_operator @ shape)))
    spp, periods = 40, 4
    res = simulate(core, shape * 2e-3, np.zeros(b.n), None, 1.0 / (f * spp), periods * spp, theta=0.005, point=q)
    g, tau = res["gamma_point"], res["tau_point"]
    assert np.abs(g).max() > 3 * law.gamma_r
    expected = masing_rules(g, gh_interpolated(law)) + elastic_oracle(g, law.G_E, law.gamma_E)
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    assert abs(res["newmark"].energy().balance_error) < 1e-8
    assert res["dissipated"][-1] > 0.3 * res["work_in"][-1]
