"""CPU time of one sphere-sphere force evaluation: serial kernel against the parallel one on one thread.

    NUMBA_NUM_THREADS=2 NUMBA_THREADING_LAYER=workqueue python benchmarks/bench_dem_pair_kernel.py --reps 15
    PYTHONPATH=OTHER_TREE python benchmarks/bench_dem_pair_kernel.py   # the kernels of another tree

Loads the bench packing (bench_dem.make_packing through compare_liggghts.cached_packing, N = 8000,
phi = 0.66) and calls `pair_forces_serial` and `pair_forces_parallel` (numba.set_num_threads(1))
alternately, `--calls` evaluations per repetition, re-evaluating the same state (dt_inc = 0).
Clock: the process CPU time, because numba runs a parallel region on a pool thread even with one
thread (the calling thread's own clock would miss the work). Prints min and median per kernel and
the median of the per-repetition ratios. Works with the kernels of 6c7a269 too (per-pair buffers
and the transposed list), so two trees can be compared in side-by-side processes.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import compare_liggghts  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=8000, help="particle count (a cube, default 8000)")
    parser.add_argument("--reps", type=int, default=15, help="repetitions (default 15)")
    parser.add_argument("--calls", type=int, default=20, help="evaluations per repetition and kernel (default 20)")
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "beamdamp-bench-dem")
    args = parser.parse_args(argv)
    if args.reps < 1 or args.calls < 1:
        raise SystemExit("--reps, --calls must be >= 1")
    import numba

    import dem
    from dem import kernels as K

    numba.set_num_threads(1)
    sim = dem.Simulation.load_checkpoint(compare_liggghts.cached_packing(args.n, 0.66, args.cache), parallel=True)
    n, npairs = sim.n, sim.js.shape[0]
    state = (sim.x, sim.v, sim.w, sim.r, sim.start, sim.js)
    f, tq, xi = np.zeros((n, 3)), np.zeros((n, 3)), sim.xi.copy()
    law = (sim.Estar, sim.Gstar, sim.slip, 0.0)
    if "fb" in K.Pairs._fields:  # private accumulators: no buffers on one thread
        extra = (np.zeros((0, n, 3)), np.zeros((0, n, 3)))
    else:  # 6c7a269: per-pair buffers, gathered through the transposed list
        extra = (sim.tr_start, sim.tr_pair, np.zeros((npairs, 3)), np.zeros((npairs, 6)), np.zeros(npairs))
    kernels = {"serial": lambda: K.pair_forces_serial(*state, xi, f, tq, *law),
               "parallel_1": lambda: K.pair_forces_parallel(*state, xi, f, tq, *law, *extra)}
    times = {name: [] for name in kernels}
    for call in kernels.values():
        call()
    for _ in range(args.reps):
        for name, call in kernels.items():
            c0 = time.process_time()
            for _ in range(args.calls):
                call()
            times[name].append((time.process_time() - c0) / args.calls)
    ratios = [p / s for s, p in zip(times["serial"], times["parallel_1"])]
    print(f"N = {n}, {npairs} list pairs, kernels of {Path(K.__file__).parents[1]}")
    for name, t in times.items():
        print(f"  {name}: {min(t) * 1e3:.3f} ms min, {statistics.median(t) * 1e3:.3f} ms median")
    print(f"  parallel_1 / serial: {statistics.median(ratios):.3f} (median of {args.reps}), "
          f"{min(times['parallel_1']) / min(times['serial']):.3f} (ratio of minima)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
