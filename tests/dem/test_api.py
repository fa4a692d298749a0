"""Engine API: input validation, checkpoints, serial/parallel agreement, VTK snapshots."""

import numpy as np
import pytest

import dem
from helpers import STEEL, lattice_gas  # noqa: E402  (tests/dem is on sys.path via conftest)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(E=-1.0, nu=0.3, rho=1.0), "E"),
        (dict(E=1.0, nu=0.5, rho=1.0), "nu"),
        (dict(E=1.0, nu=-1.0, rho=1.0), "nu"),
        (dict(E=1.0, nu=0.3, rho=0.0), "rho"),
        (dict(E=1.0, nu=0.3, rho=1.0, mu=-0.1), "mu"),
    ],
)
def test_material_rejects_bad_input(kwargs, word):
    with pytest.raises(ValueError, match=rf"^{word} must"):
        dem.Material(**kwargs)


def test_particles_reject_bad_input():
    x = np.array([[0.0, 0, 0], [3e-3, 0, 0]])
    with pytest.raises(ValueError, match="^r"):
        dem.Particles.from_positions(x, [1e-3, 0.0], STEEL)
    with pytest.raises(ValueError, match="^m "):
        dem.Particles(x, [1e-3, 1e-3], [1.0, -1.0])
    with pytest.raises(ValueError, match="overlap"):
        dem.Particles.from_positions(x, [1e-3, 2.5e-3], STEEL)
    dem.Particles.from_positions(x, [1e-3, 2.5e-3], STEEL, allow_overlap=True)


def test_time_step_above_stable_bound_rejected():
    p = dem.Particles.from_positions([[1e-3, 1e-3, 1e-3]], [1e-3], STEEL)
    walls = dem.Walls.box([0, 0, 0], [1e-2] * 3)
    with pytest.raises(ValueError, match=r"^dt_factor must be in \(0, 6.08\]"):
        dem.Simulation(p, walls, STEEL, dt_factor=7.0)
    with pytest.raises(ValueError, match="^dt_factor"):
        dem.Simulation(p, walls, STEEL, dt_factor=0.0)
    with pytest.raises(ValueError, match="^local_damping"):
        dem.Simulation(p, walls, STEEL, local_damping=1.0)


def test_paper_time_step():
    """dt = min r / sqrt(M_p / rho): 1 mm steel -> 1.731e-7 s."""
    sim = lattice_gas(n_side=2)
    M_p = 210e9 * 0.73 / (1.27 * 0.46)
    assert sim.dt == pytest.approx(sim.r.min() / np.sqrt(M_p / 7850.0), rel=1e-14)


def test_checkpoint_resumes_bit_identically(tmp_path):
    sim = lattice_gas(mu=0.3, wall_mu=0.2)
    sim.local_damping = 0.1
    sim.set_wall_motion(1, theta_m=0.05, omega=2e4)
    sim.run(1500)
    path = sim.save_checkpoint(tmp_path / "ck.npz", extra={"rng": np.arange(3)})
    with pytest.raises(FileExistsError):
        sim.save_checkpoint(path)
    resumed = dem.Simulation.load_checkpoint(path)
    assert np.array_equal(resumed.extra["rng"], np.arange(3))
    sim.run(1500)
    resumed.run(1500)
    for name in ("x", "v", "w", "xi", "xiw", "acc", "wall_moment", "counters"):
        assert np.array_equal(getattr(sim, name), getattr(resumed, name)), name
    assert sim.n_rebuilds > 0


# on numba's threads (two on a 2-core machine: one private buffer; Yade's conventions:
# test_yade_serial_and_parallel_agree); the compilation is the one the fast suite pays anyway
# (test_parallel_on_one_thread_is_the_serial_kernel), so the run costs ~0.2 s
def test_serial_and_parallel_agree():
    a = lattice_gas(mu=0.3, wall_mu=0.2, speed=3.0)
    b = lattice_gas(mu=0.3, wall_mu=0.2, speed=3.0, parallel=True)
    a.run(800)
    b.run(800)
    scale = np.abs(a.v).max()
    assert np.abs(a.v - b.v).max() <= 1e-9 * scale
    assert np.abs(a.x - b.x).max() <= 1e-12
    ma, mb = a.measure(), b.measure()
    assert ma["n_wall_contacts"] > 0 or a.acc[3] == 0.0
    assert np.allclose(ma["wall_force"], mb["wall_force"], rtol=1e-9, atol=1e-9 * np.abs(ma["wall_force"]).max())
    assert mb["dissipated_friction"] == pytest.approx(ma["dissipated_friction"], rel=1e-9)
    assert not b.fb.any() and not b.tb.any()  # the per-sphere pass zeroes the chunk buffers it adds


def _dense_contacts(seed=3, n_side=6):
    """A jittered cubic lattice of overlapping spheres (~6 contacts each) with random velocities,
    spins and tangential histories, as kernel arguments (x, v, w, r, start, js, xi)."""
    from dem.kernels import build_neighbour_list

    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    r = rng.uniform(0.98e-3, 1.02e-3, len(g))
    x = g * 1.99e-3 + rng.normal(0.0, 5e-6, g.shape)
    v = rng.normal(0.0, 1.0, x.shape)
    w = rng.normal(0.0, 1e3, x.shape)
    start, js, _ = build_neighbour_list(x, r, 1e-4, np.zeros(len(x) + 1, dtype=np.int64),
                                        np.zeros(0, dtype=np.int64), np.zeros((0, 3)))
    xi = rng.normal(0.0, 1e-7, (len(js), 3))
    return x, v, w, r, start, js, xi


@pytest.mark.parametrize("yade", [False, True])
def test_parallel_chunks_match_serial(yade):
    """The parallel kernel with T row chunks (T - 1 private buffers; independent of the thread
    count) gives the serial forces, torques, histories and dissipation: one chunk bit for bit, more
    chunks to round-off."""
    from dem import kernels

    x, v, w, r, start, js, xi0 = _dense_contacts()
    n = len(x)
    E, G = dem.effective_moduli(210e9, 0.27, 210e9, 0.27)
    mu = 0.15
    law = mu if yade else kernels.slip_ratio(mu, E, G)
    serial = kernels.pair_forces_serial_yade if yade else kernels.pair_forces_serial
    parallel = kernels.pair_forces_parallel_yade if yade else kernels.pair_forces_parallel

    def forces(chunks=None):
        f, tq, xi = np.zeros((n, 3)), np.zeros((n, 3)), xi0.copy()
        args = (x, v, w, r, start, js, xi, f, tq, E, G, law, 2e-6)
        if chunks is None:
            d = serial(*args)
        else:
            fb, tb = np.zeros((chunks - 1, n, 3)), np.zeros((chunks - 1, n, 3))
            d = parallel(*args, fb, tb)
            # the buffers are left zero for the next scatter (which does not zero them)
            assert not fb.any() and not tb.any()
        return f, tq, xi, np.atleast_1d(d)

    ref = forces()
    assert ref[3][0] > 0.0  # some contacts slide
    assert np.count_nonzero(ref[0].any(axis=1)) > 0.9 * n  # nearly every sphere is loaded
    for got, want in zip(forces(1), ref):
        assert np.array_equal(got, want)
    for chunks in (2, 3, 7):
        f, tq, xi, d = forces(chunks)
        assert np.array_equal(xi, ref[2])  # each pair is updated once, by its own chunk
        assert np.abs(f - ref[0]).max() <= 1e-13 * np.abs(ref[0]).max()
        assert np.abs(tq - ref[1]).max() <= 1e-13 * np.abs(ref[1]).max()
        assert np.allclose(d, ref[3], rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("given", [None, "ACTIVE"])
def test_openmp_threads_sleep_at_joins_unless_told(given):
    """import dem makes libgomp's waiting threads sleep (OMP_WAIT_POLICY=PASSIVE) before numba can
    load the OpenMP layer; a policy already set is kept."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    code = "import os, dem; print(os.environ['OMP_WAIT_POLICY'])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == (given or "PASSIVE")


@pytest.mark.parametrize("given", [None, "workqueue omp tbb"])
def test_parallel_kernels_run_on_openmp_unless_told(given):
    """import dem puts numba's OpenMP layer first (TBB's spinning workers cost two threads a quarter
    of their speed-up, docs/dem-engine.md); an order already in the environment is kept."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING_LAYER")}
    if given is not None:
        env["NUMBA_THREADING_LAYER_PRIORITY"] = given
    code = ("import numpy as np, numba, dem\n"
            "@numba.njit(parallel=True)\n"
            "def total(a):\n"
            "    s = 0.0\n"
            "    for i in numba.prange(a.size):\n"
            "        s += a[i]\n"
            "    return s\n"
            "total(np.ones(4)); print(numba.threading_layer())")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ("omp" if given is None else "workqueue")


def test_chunk_rows_balance_pairs():
    from dem.kernels import chunk_rows

    start = np.array([0, 3, 4, 4, 8])
    assert chunk_rows(start, 1).tolist() == [0, 4]
    assert chunk_rows(start, 2).tolist() == [0, 2, 4]  # rows 0-1 and 2-3: 4 pairs each
    start = np.cumsum(np.r_[0, np.random.default_rng(0).integers(0, 12, 999)])
    b = chunk_rows(start, 4)
    counts = np.diff(start[b])
    assert b[0] == 0 and b[-1] == 999 and np.all(np.diff(b) >= 0)
    assert counts.sum() == start[-1] and counts.max() - counts.min() <= 2 * 12


def test_sphere_ranges_balance_the_buffer_additions():
    from dem.kernels import BUFFER_ROW_COST, sphere_ranges

    assert sphere_ranges(np.array([0, 8000]), 8000).tolist() == [0, 8000]
    for rows in ([0, 4000, 8000], [0, 3904, 8000], [0, 100, 2000, 7000, 8000], [0, 0, 0, 8000], [0, 8000, 8000]):
        rows = np.array(rows)
        s = sphere_ranges(rows, 8000)
        assert s[0] == 0 and s[-1] == 8000 and np.all(np.diff(s) >= 0)
        # a sphere of scatter chunk c costs 1 + c BUFFER_ROW_COST (it adds c buffers)
        cost = np.cumsum(np.r_[0.0, 1.0 + BUFFER_ROW_COST * (np.searchsorted(rows, np.arange(8000), "right") - 1)])
        share = np.diff(cost[s])
        assert np.abs(share - cost[-1] / (len(rows) - 1)).max() <= 1.0 + BUFFER_ROW_COST * len(rows)


def test_parallel_on_one_thread_is_the_serial_kernel():
    import numba

    a = lattice_gas(mu=0.3, wall_mu=0.2, speed=3.0)
    b = lattice_gas(mu=0.3, wall_mu=0.2, speed=3.0, parallel=True)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        a.run(300)
        b.run(300)
    finally:
        numba.set_num_threads(threads)
    for name in ("x", "v", "w", "xi", "xiw", "acc"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_snapshot_series_opens_in_pyvista(tmp_path):
    pv = pytest.importorskip("pyvista")
    sim = lattice_gas(n_side=3)
    series = dem.SnapshotSeries(tmp_path / "snap")
    series.write(sim)
    sim.run(50)
    series.write(sim)
    reader = pv.get_reader(str(tmp_path / "snap" / "series.pvd"))
    assert len(reader.time_values) == 2
    reader.set_active_time_value(reader.time_values[-1])
    blocks = reader.read()
    grains, walls = blocks[0], blocks[1]
    assert grains.n_points == sim.n
    assert np.allclose(grains.point_data["radius"], sim.r)
    assert walls.n_cells == 6
    glyphs = grains.glyph(geom=pv.Sphere(), scale="radius", factor=2.0, orient=False)
    # the glyphs are spheres of the grains' radii
    assert glyphs.bounds[1] == pytest.approx((sim.x[:, 0] + sim.r).max(), rel=0.01)
    with pytest.raises(FileExistsError):
        dem.write_snapshot(sim, tmp_path / "snap" / "particles_000000.vtu")


def test_set_friction_changes_the_coulomb_limit():
    sim = lattice_gas(n_side=2, mu=0.0)
    assert sim.slip == 0.0
    sim.set_friction(0.15)
    assert sim.material.mu == 0.15 and sim.slip > 0.0
    with pytest.raises(ValueError, match="^mu must"):
        sim.set_friction(-1.0)
    with pytest.raises(ValueError, match="^mu must"):
        sim.set_friction(5.0)
    assert sim.material.mu == 0.15


def test_rattler_rule_follows_the_friction():
    """One rattler rule for every measurement: 8 spheres on the corners of a cube, each touching its 3
    edge neighbours (12 contacts, Z = 3), no wall contact. With friction a sphere carries force on 2
    contacts, so none is a rattler and Z without rattlers is 3; without friction a sphere needs
    d + 1 = 4 and the peeling removes all 8 (Agnolin & Roux 2007). measure() and the protocol's
    jammed-grain energies (which read the same rule) agree."""
    from dem.protocol import _jammed_energies, _z_no_rattlers
    from dem.simulation import RATTLER_RULE, rattler_min_contacts

    r = 1e-3
    corners = np.stack(np.meshgrid(*[[0.0, 1.0]] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = 5e-3 + corners * 1.99 * r                      # overlap 1 % of r with each edge neighbour
    material = dem.Material(E=210e9, nu=0.27, rho=7850.0, mu=0.3)
    particles = dem.Particles.from_positions(x, np.full(8, r), material, v=np.full((8, 3), 1e-3),
                                             allow_overlap=True)
    sim = dem.Simulation(particles, dem.Walls.box([0, 0, 0], [1.5e-2] * 3), material)
    m = sim.measure()
    assert m["Z"] == 3.0 and m["n_wall_contacts"] == 0
    assert (m["Z_no_rattlers"], m["n_rattlers"], m["rattler_min_contacts"]) == (3.0, 0, 2)
    assert _z_no_rattlers(sim) == 3.0
    # with friction all 8 grains are jammed: their whole kinetic energy counts
    assert _jammed_energies(sim)[0] == pytest.approx(0.5 * np.sum(sim.m) * 3e-6, rel=1e-12)
    sim.set_friction(0.0)
    m = sim.measure()
    assert (m["Z_no_rattlers"], m["n_rattlers"], m["rattler_min_contacts"]) == (0.0, 8, 4)
    assert _z_no_rattlers(sim) == 0.0
    assert rattler_min_contacts(0.3) == 2 and "fewer than 2" in RATTLER_RULE
