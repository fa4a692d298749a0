"""Energy balance, momentum conservation, Coulomb cap and the neighbour list of the full engine."""

import numpy as np
import pytest

import dem
from dem.kernels import build_neighbour_list
from helpers import lattice_gas, total_energy


def test_frictionless_gas_conserves_energy_fast():
    """125 elastic frictionless spheres in a closed box, 20 000 steps at the paper's time step."""
    sim = lattice_gas(n_side=5, speed=1.0)
    E0 = total_energy(sim.measure())
    drift = 0.0
    for _ in range(20):
        sim.run(1000)
        drift = max(drift, abs(total_energy(sim.measure()) - E0) / E0)
    m = sim.measure()
    assert m["dissipated_friction"] == 0.0 and m["work_walls"] == 0.0
    assert sim.n_rebuilds > 5
    assert drift < 1e-4


@pytest.mark.slow
def test_frictionless_gas_conserves_energy_1000_spheres_1e5_steps():
    sim = lattice_gas(n_side=10, speed=1.0)
    E0 = total_energy(sim.measure())
    drift = 0.0
    for _ in range(100):
        sim.run(1000)
        drift = max(drift, abs(total_energy(sim.measure()) - E0) / E0)
    assert drift < 1e-4


def test_frictional_gas_energy_balance_closes():
    """mu_p = 0.15, mu_w = 0.1: E_kin + E_el + D_friction stays constant within 1 % of D."""
    sim = lattice_gas(n_side=5, speed=1.0, mu=0.15, wall_mu=0.1)
    E0 = total_energy(sim.measure())
    sim.run(20000)
    m = sim.measure()
    assert m["dissipated_friction"] > 0.05 * E0
    assert m["kinetic_rotational"] > 0.0
    assert abs(total_energy(m) - E0) < 1e-2 * m["dissipated_friction"]


def test_compression_and_shear_by_walls_energy_balance():
    """Moving walls compress a frictional packing (with local damping), then the two x walls
    rotate (cyclic shear, damping off): W_walls = Delta E + D_friction + D_damping within 0.1 %
    (observed 4e-5)."""
    sim = lattice_gas(n_side=5, speed=0.0, mu=0.15)
    E0 = total_energy(sim.measure())
    sim.local_damping = 0.3
    lo, hi = 0.0, sim.wall_planes()[0][1, 0]
    for k in range(6):
        sim.set_wall_motion(k, velocity=sim.wall_planes()[1][k] * 1.0)  # 1 m/s inwards
    sim.run(12000)  # phi 0.26 -> 0.59, P ~ 0.3 GPa
    for k in range(6):
        sim.set_wall_motion(k)
    sim.run(2000)
    m = sim.measure()
    assert m["Z"] > 3.0 and m["dissipated_damping"] > 0 and m["dissipated_friction"] > 0
    W1 = m["work_walls"]
    assert abs(total_energy(m) - E0) < 1e-3 * W1
    sim.local_damping = 0.0
    omega = 2 * np.pi / (10000 * sim.dt)
    for k in (0, 1):
        sim.set_wall_motion(k, theta_m=0.05, omega=omega)
    D0 = m["dissipated_friction"] + m["dissipated_damping"]
    sim.run(10000)
    m = sim.measure()
    assert m["dissipated_damping"] + m["dissipated_friction"] > D0
    shear_work = abs(m["work_walls"] - W1)
    assert shear_work > 0.05 * W1
    assert abs(total_energy(m) - E0) < 1e-3 * (abs(W1) + shear_work)
    # moments on the rotating walls oppose the rotation in the mean (work is done on the grains)
    assert m["work_walls"] > W1 - 0.5 * shear_work


def coulomb_ratio(sim):
    """max over contacts of |k_t xi| / (mu F_n), from the state with the formulas of the paper."""
    i, j, _, _ = sim.contacts()
    rows = np.repeat(np.arange(sim.n), np.diff(sim.start))
    p = np.flatnonzero(np.isin(np.arange(len(sim.js)), np.flatnonzero(
        (np.linalg.norm(sim.x[sim.js] - sim.x[rows], axis=1) < sim.r[rows] + sim.r[sim.js]))))
    d = np.linalg.norm(sim.x[sim.js[p]] - sim.x[rows[p]], axis=1)
    delta = sim.r[rows[p]] + sim.r[sim.js[p]] - d
    Rs = sim.r[rows[p]] * sim.r[sim.js[p]] / (sim.r[rows[p]] + sim.r[sim.js[p]])
    E_star, G_star = dem.effective_moduli(210e9, 0.27, 210e9, 0.27)
    kt = 8 * G_star * np.sqrt(Rs * delta)
    xi2 = np.sum(sim.xi[p] ** 2, axis=1)
    fn = 4 / 3 * E_star * np.sqrt(Rs) * delta**1.5 + kt * xi2 / (4 * delta)
    assert len(p) == len(i)
    if len(p) == 0:
        return 0.0, 0
    return np.max(kt * np.sqrt(xi2) / (sim.material.mu * fn)), len(p)


def test_coulomb_cap_never_exceeded_and_newton_third_law():
    """An isolated frictional cluster (initially overlapping, spinning): |F_t| <= mu F_n at every
    contact, total force and total moment vanish, momentum and angular momentum are conserved."""
    rng = np.random.default_rng(3)
    g = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = g * 1.999e-3 + 0.05
    r = rng.uniform(0.999e-3, 1.001e-3, len(x))
    mat = dem.Material(E=210e9, nu=0.27, rho=7850.0, mu=0.15)
    p = dem.Particles.from_positions(x, r, mat, v=rng.normal(0, 0.5, x.shape),
                                     w=rng.normal(0, 500, x.shape), allow_overlap=True)
    sim = dem.Simulation(p, dem.Walls.box([0, 0, 0], [0.1, 0.1, 0.1]), mat)
    I = sim.I

    def momenta(s):
        P = (s.m[:, None] * s.v).sum(0)
        L = (s.m[:, None] * np.cross(s.x, s.v)).sum(0) + (I[:, None] * s.w).sum(0)
        return P, L

    P0, L0 = momenta(sim)
    p_scale = np.sum(sim.m * np.linalg.norm(sim.v, axis=1))
    l_scale = np.sum(sim.m * np.linalg.norm(np.cross(sim.x, sim.v), axis=1)) + np.sum(I * np.linalg.norm(sim.w, axis=1))
    worst, n_sliding = 0.0, 0
    for _ in range(40):
        sim.run(3)
        f_scale = np.abs(sim.f).sum()
        assert np.abs(sim.f.sum(0)).max() <= 1e-12 * f_scale
        moment = np.cross(sim.x, sim.f).sum(0) + sim.tq.sum(0)
        assert np.abs(moment).max() <= 1e-12 * f_scale * 0.06
        ratio, n_contacts = coulomb_ratio(sim)
        worst = max(worst, ratio)
        n_sliding += sim.measure()["n_sliding"]
    assert n_sliding > 0
    # 1e-9: delta = r_i + r_j - d loses digits at grazing contacts (delta / r ~ 1e-6), and the
    # engine's d (fused multiply-adds) differs from numpy's in the last bit
    assert worst <= 1.0 + 1e-9
    P, L = momenta(sim)
    assert np.abs(P - P0).max() < 1e-12 * p_scale
    assert np.abs(L - L0).max() < 1e-12 * l_scale


def test_neighbour_list_matches_brute_force_and_keeps_history():
    rng = np.random.default_rng(1)
    n = 1500  # dense enough that many pairs sit near the cut-off, across cell faces
    x = rng.uniform(0, 1.5e-2, (n, 3))
    r = rng.uniform(1.2e-3, 1.25e-3, n)  # cut-offs close to the cell size
    skin = 2e-4
    empty = (np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    start, js, xi = build_neighbour_list(x, r, skin, *empty)
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    ii, jj = np.nonzero(np.triu(d < r[:, None] + r[None] + skin, 1))
    got = set(zip(np.repeat(np.arange(n), np.diff(start)).tolist(), js.tolist()))
    assert got == set(zip(ii.tolist(), jj.tolist()))
    # history: give each pair a label, move particles, rebuild: surviving pairs keep their label
    rows = np.repeat(np.arange(n), np.diff(start))
    xi[:, 0] = rows * 1000 + js
    x2 = x + rng.normal(0, 1e-4, x.shape)
    start2, js2, xi2 = build_neighbour_list(x2, r, skin, start, js, xi)
    rows2 = np.repeat(np.arange(n), np.diff(start2))
    old = dict(zip(zip(rows.tolist(), js.tolist()), xi[:, 0].tolist()))
    for a, b, label in zip(rows2.tolist(), js2.tolist(), xi2[:, 0].tolist()):
        assert label == old.get((a, b), 0.0)
    assert np.count_nonzero(xi2[:, 0]) > 0.8 * len(js)
