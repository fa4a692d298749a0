"""Where the two-thread parallel step's time goes: a timeline of each parallel region, per thread.

    NUMBA_NUM_THREADS=2 python benchmarks/dem_parallel_timeline.py --n 8000 --steps 400

Runs the parallel step's two regions (the sphere-sphere scatter, dem.kernels.scatter_parallel, and
the per-sphere pass, dem.kernels.sphere_pass_parallel) on the sheared packing of
bench_dem_parallel.py, from copies of the two prange loops that read the clock around each thread's
chunk (the same chunk functions, dem.kernels._scatter_chunk and dem.kernels._sphere_rows, on the
same data). Per region and step: the region's wall time (from the call to its return), each
chunk's start after the call (the launch: numba's argument packing and OpenMP waking the thread),
its wall and thread-CPU duration (wall > CPU: the thread lost its core), and the time from its end
to the region's return (waiting for the other chunk, and the join); per chunk, the virtual CPUs it
ran on and the share of steps in which it took more than 1.3x the fastest chunk's median (the slow
steps of a host's slower vCPU: pin with GOMP_CPU_AFFINITY="0 1" or "1 0" to tell a vCPU from a
role, docs/dem-engine.md). Medians and 10th/90th percentiles over the steps after 20 of warm-up
(microseconds).

Read on an idle machine only; chunk durations of the two threads that differ with equal CPU and
wall time are a thread running slower, not waiting (the host's two virtual CPUs can differ).
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import bench_dem_parallel  # noqa: E402
import compare_liggghts  # noqa: E402

def build():
    """The instrumented step: (n_steps, dt, g, pairs, walls, par, acc, counters, R) fills R (steps,
    2 regions, 2 + 4 * chunks) with the region's call/return times and each chunk's start, end,
    thread-CPU seconds and the virtual CPU it ran on (sched_getcpu at its end)."""
    from numba import njit, prange

    from dem import kernels as K

    clock_gettime = ctypes.CDLL(None).clock_gettime
    clock_gettime.argtypes = [ctypes.c_int, ctypes.c_void_p]
    clock_gettime.restype = ctypes.c_int

    @njit
    def wall(buf):
        clock_gettime(1, buf.ctypes.data)  # CLOCK_MONOTONIC
        return buf[0] + 1e-9 * buf[1]

    sched_getcpu = ctypes.CDLL(None).sched_getcpu
    sched_getcpu.argtypes = []
    sched_getcpu.restype = ctypes.c_int

    @njit
    def cpu(buf):
        clock_gettime(3, buf.ctypes.data)  # CLOCK_THREAD_CPUTIME_ID
        return buf[0] + 1e-9 * buf[1]

    @njit(parallel=True)
    def scatter(x, v, w, r, start, js, hist, f, tq, fb, tb, rows, Estar, Gstar, law, dt_inc, T):
        for c in prange(rows.shape[0] - 1):
            buf = np.zeros(2, dtype=np.int64)
            T[c, 0] = wall(buf)
            u = cpu(buf)
            K._scatter_chunk(np.int64(c), rows, x, v, w, r, start, js, hist, f, tq, fb, tb, Estar, Gstar, law,
                             dt_inc, False)
            T[c, 1] = wall(buf)
            T[c, 2] = cpu(buf) - u
            T[c, 3] = sched_getcpu()

    @njit(parallel=True)
    def spheres(g, walls, par, pairs, rows, dt_inc, h, dt, T):
        n = g.x.shape[0]
        nchunks = pairs.fb.shape[0] + 1
        sums = np.empty((nchunks, walls.cur.shape[0], 8))  # as the kernel: np.zeros would be a region
        out = np.empty((nchunks, 3))
        bounds = K.sphere_ranges(rows, n)
        for c in prange(nchunks):
            buf = np.zeros(2, dtype=np.int64)
            T[c, 0] = wall(buf)
            u = cpu(buf)
            K._sphere_rows(bounds[c], bounds[c + 1], g, walls, par, pairs, rows, sums[c], out[c], dt_inc, h, dt,
                           np.bool_(True), np.bool_(True), np.bool_(True))
            T[c, 1] = wall(buf)
            T[c, 2] = cpu(buf) - u
            T[c, 3] = sched_getcpu()
        K._wall_totals(sums[0], walls.force, walls.moment)

    @njit
    def steps(n_steps, dt, g, pairs, walls, par, acc, counters, R):
        buf = np.zeros(2, dtype=np.int64)
        h = 0.5 * dt
        rows = K.chunk_rows(pairs.start, pairs.fb.shape[0] + 1)
        nch = rows.shape[0] - 1
        T = np.zeros((nch, 4))
        for s in range(n_steps):
            acc[0] = (counters[0] + 1) * dt
            K.wall_geometry(acc[0], walls)
            for region in range(2):
                t0 = wall(buf)
                if region == 0:
                    scatter(g.x, g.v, g.w, g.r, pairs.start, pairs.js, pairs.xi, g.f, g.tq, pairs.fb, pairs.tb, rows,
                            par.Estar, par.Gstar, par.slip, dt, T)
                else:
                    spheres(g, walls, par, pairs, rows, dt, h, dt, T)
                R[s, region, 0] = t0
                R[s, region, 1] = wall(buf)
                for c in range(nch):
                    for k in range(4):
                        R[s, region, 2 + 4 * c + k] = T[c, k]
            counters[0] += 1
        return pairs

    return steps


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=8000, help="particles (a cube, default 8000)")
    parser.add_argument("--steps", type=int, default=400, help="timed steps (default 400)")
    parser.add_argument("--phi", type=float, default=0.66)
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "beamdamp-bench-dem")
    args = parser.parse_args(argv)
    if args.steps < 30:
        raise SystemExit("--steps must be >= 30 (20 are warm-up)")
    import numba

    sim = bench_dem_parallel.sheared(compare_liggghts.cached_packing(args.n, args.phi, args.cache), parallel=True)
    sim.run(20)
    g, pairs, walls, params = sim.records()
    nch = pairs.fb.shape[0] + 1
    if params.yade or params.alpha > 0.0:
        raise SystemExit("the timeline copies the default-conventions, undamped shear step")
    steps = build()
    from dem import kernels as K

    R = np.zeros((args.steps, 2, 2 + 4 * nch))
    steps(3, sim.dt, g, pairs, walls, params, sim.acc, sim.counters, R)  # compiles
    R[:] = 0.0
    steps(args.steps, sim.dt, g, pairs, walls, params, sim.acc, sim.counters, R)
    R = R[20:]
    vcpus = R[:, :, 5::4].astype(int)
    R = 1e6 * R
    rows = K.chunk_rows(pairs.start, nch)
    print(f"N = {sim.n}, {numba.get_num_threads()} threads ({numba.threading_layer()}), {nch} chunks, "
          f"{args.steps - 20} steps: medians (p10-p90) in us; scatter rows {rows.tolist()}, per-sphere ranges "
          f"{K.sphere_ranges(rows, sim.n).tolist()}")

    def row(name, a):
        print(f"  {name:34s} {np.median(a):8.1f} ({np.percentile(a, 10):7.1f}-{np.percentile(a, 90):7.1f})")

    for region, title in enumerate(("sphere-sphere scatter", "per-sphere pass")):
        b, e = R[:, region, 0], R[:, region, 1]
        print(title)
        row("region, call to return", e - b)
        durations = [R[:, region, 3 + 4 * c] - R[:, region, 2 + 4 * c] for c in range(nch)]
        fastest = min(np.median(d) for d in durations)
        for c in range(nch):
            s0, s1, u = (R[:, region, 2 + 4 * c + k] for k in range(3))
            row(f"chunk {c}: start after the call", s0 - b)
            row(f"chunk {c}: duration, wall", s1 - s0)
            row(f"chunk {c}: duration, thread CPU", u)
            row(f"chunk {c}: end to the return", e - s1)
            ids, counts = np.unique(vcpus[:, region, c], return_counts=True)
            # slow steps: a chunk 1.3x the fastest chunk's median (a host's slower virtual CPU)
            print(f"  chunk {c}: on vCPU " + ", ".join(f"{i} ({k / len(b):.0%})" for i, k in zip(ids, counts))
                  + f"; steps over 1.3x the fastest chunk's median: {np.mean(durations[c] > 1.3 * fastest):.0%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
