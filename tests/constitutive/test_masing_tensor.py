"""The tensor Iwan law (constitutive.masing_tensor) against oracles outside its closed forms.

- simple shear at constant pressure: the 1D law ``MasingLaw.update`` (clip of each slider), stress
  and dissipation history to round-off, over nested cycles across gamma_r (with and without the
  memory branch G_E(A));
- a proportional path of another direction (pure shear in xx-zz): the same 1D law in
  (gamma_eq, tau_eq), i.e. the law is isotropic;
- a non-proportional path (a circle in the (xx - zz, xz) plane): radial return (backward Euler,
  the classical von Mises projection) on 2000 substeps converges to the exact straight-path update;
  the cap holds and the dissipation is >= 0;
- the tangents against central differences; one increment equals the same increment in 16 equal
  substeps (the straight-path solution is exact, so composing it is the identity), its mean too.
"""

import math

import numpy as np
import pytest

from constitutive.continuum import contract
from constitutive.masing import MasingLaw
from constitutive.masing_tensor import tensor_free_energy, tensor_increment, tensor_initial_state

MKZ = MasingLaw(G_max=4e7, gamma_r=1e-4, a=0.9)
SPLIT = MasingLaw(G_max=4e7, gamma_r=1e-4, a=1.3, b=1.0, G_E=1.8e7, gamma_E=3e-4)
SMALL = MasingLaw(G_max=4e7, gamma_r=1e-4, a=1.3, b=1.0, G_E=1.8e7, gamma_E=3e-4, nodes_per_decade=6, node_min=1e-7)


def _path():
    """Nested cycles with amplitudes from 0.2 gamma_r to 3 gamma_r and back down."""
    t = np.linspace(0.0, 1.0, 801)
    return 3e-4 * np.sin(2 * np.pi * 5 * t) * np.sin(np.pi * t) ** 0.5 + 1e-5 * np.sin(2 * np.pi * 37 * t)


def _walk(law, direction, g):
    """The tensor law along e = g N (N : N = 1/2, so gamma_eq = |g|): (tau_eq-signed history, D)."""
    z, e = tensor_initial_state(law, 1), np.zeros((1, 4))
    tau, D = [0.0], 0.0
    for k in range(1, g.size):
        de = (g[k] - g[k - 1]) * direction[None, :]
        step = tensor_increment(law, z, e, de)
        z, e, D = step.z1, e + de, D + step.dissipation[0]
        tau.append(contract(step.s1[0], direction))      # s = 2 tau N: s : N = tau
    return np.array(tau), D


@pytest.mark.parametrize("law", [MKZ, SPLIT], ids=["mkz", "split-memory"])
@pytest.mark.parametrize("direction", [np.array([0.0, 0.0, 0.0, 0.5]), np.array([0.5, 0.0, -0.5, 0.0])],
                         ids=["simple-shear", "pure-shear-xx-zz"])
def test_proportional_paths_are_the_1d_law(law, direction):
    g = _path()
    state, tau_1d = law.initial_state(()), [0.0]
    for gk in g[1:]:
        tau, _, state = law.update(state, np.array(gk))
        tau_1d.append(float(tau))
    tau_1d = np.array(tau_1d)
    tau, D = _walk(law, direction, g)
    assert np.max(np.abs(tau - tau_1d)) < 1e-13 * np.max(np.abs(tau_1d))
    assert D == pytest.approx(float(state.dissipated), rel=1e-12)
    assert D > 0.1 * np.max(np.abs(tau_1d)) * 3e-4        # the path dissipates (loops across gamma_r)


def _radial_return(law, z, e, de, n):
    """Backward-Euler von Mises projection of every element (and the branch at its end point) over n substeps."""
    k, R = law._k, math.sqrt(2.0) * law._k * law._gy
    s = z[0, :4 * k.size].reshape(-1, 4).copy()
    A = z[0, -1] if law._memory else 0.0
    for i in range(n):
        s = s + 2.0 * k[:, None] * (de[0] / n)[None, :]
        r = np.sqrt(contract(s, s))
        s = np.where((r > R)[:, None], s * (R / np.where(r > 0, r, 1.0))[:, None], s)
        e1 = e[0] + (i + 1) * de[0] / n
        A = max(A, math.sqrt(2 * contract(e1, e1)))
    GA = law.G_E / (1 + A / law.gamma_E) if law._memory else law.G_E
    return s.sum(axis=0) + 2 * GA * (e[0] + de[0])


def test_non_proportional_path_converges_from_radial_return_stays_in_the_cap_and_dissipates():
    law = SMALL
    k, R = law._k, math.sqrt(2.0) * law._k * law._gy
    z, e = tensor_initial_state(law, 1), np.zeros((1, 4))
    th = np.linspace(0.0, 4 * np.pi, 97)
    # a circle of radius 2 gamma_r in gamma_eq, started from the virgin state along xz
    path = np.stack([np.sin(th) / 2, 0 * th, -np.sin(th) / 2, (1 - np.cos(th)) / 2], axis=1) * 2e-4
    rr = []
    for i in range(1, th.size):
        de = (path[i] - path[i - 1])[None, :]
        step = tensor_increment(law, z, e, de)
        s = step.z1[0, :4 * k.size].reshape(-1, 4)
        assert np.all(np.sqrt(contract(s, s)) <= R * (1 + 1e-13))
        assert step.dissipation[0] >= -1e-13 * abs(contract(step.s_mean[0], de[0]))
        assert step.dissipation[0] > 0.0
        if i % 12 == 0:      # backward Euler: first order in the substep, towards the exact update
            err = [np.max(np.abs(_radial_return(law, z, e, de, n) - step.s1[0])) for n in (250, 1000)]
            rr.append((err[1] / np.max(np.abs(step.s1[0])), err[0] / err[1]))
        z, e = step.z1, e + de
    rel, ratio = np.array(rr).T
    assert np.all(rel < 3e-5) and np.all(rel > 1e-8), rel         # measured 0.6e-5 .. 1.9e-5 at 1000 substeps
    assert np.all(np.abs(ratio - 4.0) < 0.05), ratio                # the error falls like 1/n (measured 3.997)


@pytest.mark.parametrize("law", [SMALL, MasingLaw(G_max=4e7, gamma_r=1e-4, nodes_per_decade=6, node_min=1e-7)],
                         ids=["split-memory", "mkz"])
def test_tangents_are_the_derivatives_and_substeps_compose_to_the_step(law):
    rng = np.random.default_rng(3)
    z, e = tensor_initial_state(law, 1), np.zeros((1, 4))
    worst_mean, worst_end = 0.0, 0.0
    for it in range(60):
        de = rng.normal(size=(1, 4)) * 4e-5
        de[:, :3] -= de[:, :3].mean()
        step = tensor_increment(law, z, e, de)
        h = rng.normal(size=(1, 4)) * 1e-10
        h[:, :3] -= h[:, :3].mean()
        p, m = tensor_increment(law, z, e, de + h), tensor_increment(law, z, e, de - h)
        fd = 0.5 * (p.s_mean - m.s_mean)[0]
        worst_mean = max(worst_mean, np.linalg.norm(fd - step.mean_tangent[0] @ h[0]) / np.linalg.norm(fd))
        fd = 0.5 * (p.s1 - m.s1)[0]
        worst_end = max(worst_end, np.linalg.norm(fd - step.end_tangent[0] @ h[0]) / np.linalg.norm(fd))
        # the energy identity of the step, and 16 substeps compose to the step (s1, A, mean, D)
        psi0 = tensor_free_energy(law, z, e)
        assert contract(step.s_mean[0], de[0]) == pytest.approx(step.psi1[0] - psi0[0] + step.dissipation[0],
                                                                rel=1e-12)
        assert step.psi1[0] == pytest.approx(tensor_free_energy(law, step.z1, e + de)[0], rel=1e-13)
        zz, ee, acc, D = z, e, np.zeros(4), 0.0
        for _ in range(16):
            sub = tensor_increment(law, zz, ee, de / 16)
            acc, D = acc + sub.s_mean[0] / 16, D + sub.dissipation[0]
            zz, ee = sub.z1, ee + de / 16
        scale = np.max(np.abs(step.s1))
        assert np.max(np.abs(sub.s1 - step.s1)) < 1e-10 * scale
        assert np.max(np.abs(zz - step.z1)) < 1e-10 * max(np.max(np.abs(step.z1)), 1e-30)
        # the branch's mean normal to de is an 8-point quadrature: 1e-9 of the stress
        assert np.max(np.abs(acc - step.s_mean[0])) < 1e-9 * scale
        assert D == pytest.approx(step.dissipation[0], rel=1e-8, abs=1e-12 * scale * np.abs(de).max())
        z, e = step.z1, e + de
    assert worst_mean < 1e-6 and worst_end < 1e-6, (worst_mean, worst_end)
