"""Simulation(conventions="yade"): Yade's Hertz–Mindlin variant against closed forms (sphere–wall
Hertz radius r/2; incremental shear force dF_s = -k_s(delta) du_s, not rescaled with the overlap,
turned with the contact including the twist, capped at mu F_n) and the energy balance of a sheared
box with the engine's accounts."""

import math

import numpy as np
import pytest

import dem
from dem.kernels import pair_forces_serial_yade
from helpers import STEEL, lattice_gas, total_energy

E_STAR = 210e9 / (2 * (1 - 0.27**2))            # two steel bodies
G_STAR = 210e9 / (2 * (1 + 0.27)) / (4 * (2 - 0.27))
MU = 0.15


def test_conventions_are_validated_and_checkpointed(tmp_path):
    p = dem.Particles.from_positions([[5e-3, 5e-3, 5e-3]], [1e-3], STEEL)
    walls = dem.Walls.box([0, 0, 0], [1e-2] * 3)
    with pytest.raises(ValueError, match=r"^conventions must be one of default, yade, got 'lammps'"):
        dem.Simulation(p, walls, STEEL, conventions="lammps")
    sim = lattice_gas(n_side=3, speed=1.0, mu=MU, wall_mu=0.1, conventions="yade")
    sim.run(300)
    sim.save_checkpoint(tmp_path / "c.npz")
    sim.run(700)
    back = dem.Simulation.load_checkpoint(tmp_path / "c.npz")
    assert back.conventions == "yade"
    back.run(700)
    assert np.array_equal(back.x, sim.x) and np.array_equal(back.xi, sim.xi)
    assert back.measure()["dissipated_incremental"] == sim.measure()["dissipated_incremental"]


@pytest.mark.parametrize("conventions, R", [("yade", 0.5e-3), ("default", 1e-3)])
def test_sphere_wall_hertz_radius(conventions, R):
    """A sphere (r = 1 mm) pressed by delta into a wall: F = 4/3 E* sqrt(R delta) delta with
    R = r/2 (Yade's box–sphere contact counts the box as a sphere of radius r) or r (half-space)."""
    r, delta = 1e-3, 2e-6
    p = dem.Particles.from_positions([[5e-3, 5e-3, r - delta]], [r], STEEL)
    sim = dem.Simulation(p, dem.Walls([[0, 0, 0]], [[0, 0, 1]]), STEEL, conventions=conventions)
    expected = 4 / 3 * E_STAR * math.sqrt(R * delta) * delta
    assert sim.wall_force[0, 2] == pytest.approx(-expected, rel=1e-9)
    assert sim.measure()["elastic_normal"] == pytest.approx(0.4 * expected * delta, rel=1e-9)


def two_spheres(delta, r=1e-3):
    """Arrays of two spheres along x with overlap delta, history of the one pair."""
    x = np.array([[0.0, 0.0, 0.0], [2 * r - delta, 0.0, 0.0]])
    return dict(x=x, v=np.zeros((2, 3)), w=np.zeros((2, 3)), r=np.array([r, r]),
                start=np.array([0, 1, 1]), js=np.array([1]), fs=np.zeros((1, 3)))


def step(s, dt):
    """One force update of the pair; returns (force on sphere 1, D_slip, D_nc)."""
    f, tq = np.zeros((2, 3)), np.zeros((2, 3))
    ds, dn = pair_forces_serial_yade(s["x"], s["v"], s["w"], s["r"], s["start"], s["js"], s["fs"], f, tq,
                                     E_STAR, G_STAR, MU, dt)
    return f[1], ds, dn


def test_incremental_shear_force_accumulates_then_caps():
    """Constant overlap, sphere 0 spinning about y: the shear increment is r_0 w dt per step (Yade's
    full-radius lever), F_s = k_s(delta) sum du until |F_s| = mu F_n^Hertz, then sliding with
    D_slip = mu F_n r_0 w dt per step; D_slip + D_nc is the work of the bodies over the torque
    lever r_0 - delta/2."""
    r, delta, dt, wy = 1e-3, 2e-6, 1e-8, 50.0
    s = two_spheres(delta, r)
    s["w"][0, 1] = wy
    R = r / 2
    ks = 8 * G_STAR * math.sqrt(R * delta)
    fn = 4 / 3 * E_STAR * math.sqrt(R * delta) * delta
    du = r * wy * dt                        # contact point of sphere 0 moves by -du along z
    n_stick = int(MU * fn / (ks * du))
    D = Dnc = 0.0
    for k in range(1, n_stick + 1):
        force, ds, dn = step(s, dt)
        assert force[2] == pytest.approx(-ks * k * du, rel=1e-9)   # j moves by +du relative to i
        assert force[0] == pytest.approx(fn, rel=1e-12)
        assert ds == 0.0
    step(s, dt)                             # the step that reaches the cap slips part of du
    for k in range(200):
        force, ds, dn = step(s, dt)
        D += ds
        Dnc += dn
    assert abs(force[2]) == pytest.approx(MU * fn, rel=1e-12)
    assert D == pytest.approx(200 * MU * fn * du, rel=1e-6)
    assert D + Dnc == pytest.approx(200 * MU * fn * (r - delta / 2) * wy * dt, rel=1e-6)


def test_shear_force_is_not_rescaled_when_the_overlap_changes():
    """A stuck shear force stays as it is when the spheres approach along the normal (the default
    law, F_t = k_t(delta) xi, would scale it by sqrt(delta)); the spring energy |F_s|^2 / (2 k_s)
    changes without work, which D_nc books exactly."""
    r, delta0, dt = 1e-3, 2e-6, 1e-8
    s = two_spheres(delta0, r)
    s["fs"][0] = [0.0, 0.0, 0.3 * MU * 4 / 3 * E_STAR * math.sqrt(r / 2 * delta0) * delta0]
    F0 = s["fs"][0].copy()
    speed = 1e-3
    Dnc = 0.0
    for _ in range(100):
        s["v"][1, 0] = -speed
        s["x"][1, 0] -= speed * dt
        force, ds, dn = step(s, dt)
        Dnc += dn
    delta1 = 2 * r - s["x"][1, 0]
    assert s["fs"][0] == pytest.approx(F0, rel=1e-12, abs=1e-12 * F0[2])
    k0, k1 = (8 * G_STAR * math.sqrt(r / 2 * d) for d in (delta0, delta1))
    assert Dnc == pytest.approx(0.5 * F0 @ F0 * (1 / k0 - 1 / k1), rel=1e-6)


def test_shear_force_turns_with_the_twist_about_the_normal():
    """Spheres at rest, sphere 1 spinning about the normal at w: Yade turns F_s by the mean spin,
    angle atan(w dt / 2) per step (first-order rotation, |F_s| grows by sqrt(1 + (w dt/2)^2))."""
    r, delta, dt, wx = 1e-3, 2e-6, 1e-7, 2000.0
    s = two_spheres(delta, r)
    s["w"][1, 0] = wx
    F = 0.2 * MU * 4 / 3 * E_STAR * math.sqrt(r / 2 * delta) * delta
    s["fs"][0] = [0.0, F, 0.0]
    n = 500
    for _ in range(n):
        step(s, dt)
    a = 0.5 * wx * dt
    angle = n * math.atan(a)
    growth = (1 + a * a) ** (n / 2)
    assert s["fs"][0] == pytest.approx([0.0, F * growth * math.cos(angle), F * growth * math.sin(angle)],
                                       rel=1e-9, abs=1e-12 * F)


def test_rigid_rotation_of_a_stuck_pair_carries_the_shear_force():
    """The pair turning rigidly about z (orbiting and spinning at W): Yade's increment vanishes
    (the (r_i + r_j)/d factor makes it objective) and the stored force follows the normal."""
    r, delta, dt, W = 1e-3, 2e-6, 1e-7, 300.0
    s = two_spheres(delta, r)
    d = 2 * r - delta
    F = 0.2 * MU * 4 / 3 * E_STAR * math.sqrt(r / 2 * delta) * delta
    s["fs"][0] = [0.0, F, 0.0]          # along z x n
    s["w"][:, 2] = W
    n = int(round(0.5 * math.pi / (W * dt)))
    for k in range(1, n + 1):
        phi = W * dt * k
        s["x"][1] = [d * math.cos(phi), d * math.sin(phi), 0.0]
        s["v"][1] = [-d * W * math.sin(phi), d * W * math.cos(phi), 0.0]
        step(s, dt)
    nrm = s["x"][1] / d
    Fs = s["fs"][0]
    assert abs(Fs @ nrm) < 1e-3 * F
    assert np.linalg.norm(Fs) == pytest.approx(F, rel=1e-3)
    assert Fs @ np.cross([0, 0, 1], nrm) == pytest.approx(F, rel=1e-3)


def test_compression_and_shear_energy_balance_with_yade_conventions():
    """Frictional grains (mu_p = 0.15) and frictional walls (mu_w = 0.1) compressed by moving walls
    with damping, then sheared by the rotating x walls: W_walls = Delta E + D_friction + D_damping
    + D_incremental within 3e-4 (observed 7e-5), while D_incremental alone is several times that."""
    sim = lattice_gas(n_side=5, speed=0.0, mu=MU, wall_mu=0.1, conventions="yade")
    E0 = total_energy(sim.measure())
    sim.local_damping = 0.3
    for k in range(6):
        sim.set_wall_motion(k, velocity=sim.wall_planes()[1][k] * 1.0)
    sim.run(12000)
    for k in range(6):
        sim.set_wall_motion(k)
    sim.run(2000)
    m = sim.measure()
    W1 = m["work_walls"]
    assert m["Z"] > 3.0 and m["dissipated_friction"] > 0
    assert abs(total_energy(m) - E0) < 3e-4 * W1
    sim.local_damping = 0.0
    for k in (0, 1):
        sim.set_wall_motion(k, theta_m=0.05, omega=2 * np.pi / (10000 * sim.dt))
    sim.run(10000)
    m = sim.measure()
    scale = abs(W1) + abs(m["work_walls"] - W1)
    assert m["n_sliding"] > 0 and m["elastic_tangential"] > 0
    assert abs(total_energy(m) - E0) < 3e-4 * scale
    assert abs(m["dissipated_incremental"]) > 3 * 3e-4 * scale


def test_yade_serial_and_parallel_agree():
    sims = [lattice_gas(n_side=4, speed=1.0, mu=MU, wall_mu=0.1, parallel=par, conventions="yade")
            for par in (False, True)]
    for sim in sims:
        sim.run(800)
    a, b = (s.measure() for s in sims)
    assert np.allclose(sims[0].x, sims[1].x, rtol=0, atol=1e-9 * 1e-2)
    for key in ("dissipated_friction", "dissipated_incremental", "elastic_tangential"):
        assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-15)
    assert not sims[1].fb.any() and not sims[1].tb.any()  # the per-sphere pass zeroes what it adds
