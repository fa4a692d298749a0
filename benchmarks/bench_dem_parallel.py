"""Serial against parallel DEM kernels on the same sheared packing, interleaved in one process.

    python benchmarks/bench_dem_parallel.py --n 8000 --steps 300 --rounds 5
    python benchmarks/bench_dem_parallel.py --n 8000 --json /tmp/bench_parallel.json
    python benchmarks/bench_dem_parallel.py --n 8000 --ceiling --rounds 5   # what two cores can give
    python benchmarks/bench_dem_parallel.py --n 8000 --paired --rounds 40 --steps 100   # both at once

Three simulations of the same packing (bench_dem.make_packing, sheared as in
compare_liggghts.start_shear): `parallel=False`, and `parallel=True` run on 1 and on `--threads`
threads (numba.set_num_threads between runs, NUMBA_NUM_THREADS >= --threads). Each round runs
`--steps` steps of each in turn (serial, parallel 1, parallel 2, serial, ...), so that a loaded
machine disturbs all three alike. Per round: wall time, CPU time (serial: this thread; parallel:
the whole process, i.e. all its threads, spin-waiting included) and the load average. Ratios are
per round, then min/median. A shared machine cannot show the 2-thread wall-clock gain of an idle
one; the 1-thread parallel/serial ratio (the price of the race-free arrangement) is load-robust.

Then a per-phase profile of each variant (`--profile-steps` steps, 0: none): the phases of
dem.kernels.run_steps_* timed inside one compiled loop that calls the same kernels in the same order,
with the wall clock and this thread's CPU clock (clock_gettime, about 1 us a reading) around each
phase. On one thread the CPU column is the phase's cost (coarse phases: the parallel variant has only two
parallel regions per step); the phases that stay serial in the parallel variant (the
neighbour-list build, the wall planes) bound its speed-up (Amdahl), printed as
1 / (s + (1 - s) / T) from their share s of the one-thread parallel step. On T threads only the wall
column means anything (the other threads' CPU is not this thread's), and only on an idle machine.

`--ceiling` measures instead what the machine's two cores give this very workload with no
threading at all: two processes each run the serial variant on their own copy of the packing,
in rounds that alternate one process alone (the other blocked on a semaphore) and both at once.
ceiling = t_alone (1/t_A + 1/t_B): the throughput of two independent serial runs over one, i.e.
the two-thread speed-up a perfectly parallel step could reach here (shared caches, memory
bandwidth and the host's scheduling of the two virtual CPUs included; 2.0 on two free physical
cores). The parallel step's two-thread ratio is to be read against it, not against 2.

`--paired` measures the two-thread speed-up and the ceiling in the same iterations, for a host whose
speed drifts from minute to minute (a ceiling and a speed-up taken minutes apart differed by more
than the gap between them): a second process runs the serial step without pause and is stopped
(SIGSTOP) or let run (SIGCONT); each iteration times `--steps` serial steps with it stopped
(t_alone), the two-thread parallel step with it stopped (t_2), and serial steps beside it
(t_beside), while the second process reports its own steps and times (t_other: its time for
`--steps` steps over the same window). Per iteration: ceiling t_alone (1/t_beside + 1/t_other)
(both processes' throughput), ceiling_slower 2 t_alone / max(t_beside, t_other) (twice the slower
process: what threads that wait for each other at every join can reach where one virtual CPU runs
slower than the other), speed-up t_alone / t_2, and the shares of both ceilings the threads reach;
medians and quartiles over `--rounds` iterations. (Until 2026-12-18 the ceiling was 2 t_alone /
t_beside, the first process only.)
With spinning waits (OMP_WAIT_POLICY=ACTIVE) the idle worker thread spins beside the serial runs,
so the ceiling is not valid there (the speed-up is).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import bench_dem  # noqa: E402
import compare_liggghts  # noqa: E402


def sheared(packing, parallel: bool = False):
    """A fresh Simulation of the packing (a checkpoint path) with its x walls turning as in
    compare_liggghts.start_shear: the workload of every measurement here."""
    import dem

    sim = dem.Simulation.load_checkpoint(Path(packing), parallel=parallel)
    compare_liggghts.start_shear(sim, compare_liggghts.shear_omega(sim))
    return sim


def interleaved(packing: Path, steps: int, rounds: int, threads: int, warmup: int = 100) -> dict:
    import numba

    cases = {"serial": (False, 1), "parallel_1": (True, 1), f"parallel_{threads}": (True, threads)}
    sims = {}
    for name, (par, nt) in cases.items():
        sim = sheared(packing, par)
        numba.set_num_threads(nt)
        sim.run(warmup)
        sims[name] = sim
    rows = []
    for k in range(rounds):
        row = dict(round=k, load=os.getloadavg()[0])
        for name, (par, nt) in cases.items():
            numba.set_num_threads(nt)
            clock = time.process_time if par else time.thread_time
            t0, c0 = time.perf_counter(), clock()
            sims[name].run(steps)
            row[name + "_wall"] = time.perf_counter() - t0
            row[name + "_cpu"] = clock() - c0
        rows.append(row)
        n = sims["serial"].n
        print(f"  round {k}: load {row['load']:.1f}  " + "  ".join(
            f"{name} {n * steps / row[name + '_wall'] / 1e6:.2f} wall {n * steps / row[name + '_cpu'] / 1e6:.2f} CPU"
            for name in cases) + "  (M particle-steps/s)", flush=True)
    s = sims["serial"]
    out = dict(n=s.n, steps=steps, threads=threads, rounds=rows,
               rebuilds={name: sim.n_rebuilds for name, sim in sims.items()})
    summ = {}
    for name in cases:
        summ[name + "_wall_Mps_median"] = statistics.median(s.n * steps / r[name + "_wall"] / 1e6 for r in rows)
        summ[name + "_cpu_Mps_median"] = statistics.median(s.n * steps / r[name + "_cpu"] / 1e6 for r in rows)
        if name != "serial":
            rw = [r["serial_wall"] / r[name + "_wall"] for r in rows]
            summ[name + "_speedup_wall_min"] = min(rw)
            summ[name + "_speedup_wall_median"] = statistics.median(rw)
            summ[name + "_speedup_wall_max"] = max(rw)
    summ["load_min"] = min(r["load"] for r in rows)
    summ["load_max"] = max(r["load"] for r in rows)
    out["summary"] = summ
    # the variants must agree (same physics, different summation order)
    import numpy as np

    out["max_position_difference_m"] = float(max(np.abs(sim.x - s.x).max() for sim in sims.values()))
    return out


PHASES = ("neighbour list", "wall planes", "sphere-sphere", "per-sphere", "bookkeeping")
SERIAL_PHASES = ("neighbour list", "wall planes", "bookkeeping")  # serial in the parallel variant too


def _profiler(parallel: bool):
    """A compiled copy of dem.kernels.run_steps_* (the default conventions) with clock readings
    between its phases: (n_steps, dt, g, pairs, walls, par, acc, counters, out (2, len(PHASES)))
    adds each phase's wall and thread-CPU seconds to out[0], out[1]; returns the pairs.
    'sphere-sphere' is the pair scatter (parallel: its region, without the buffers' sum);
    'per-sphere' the rest of the force evaluation and the kicks and drift (serial: zeroing, walls,
    gravity/damping and both half kicks and the drift; parallel: the one per-sphere pass)."""
    import ctypes

    from numba import njit

    from dem import kernels as K

    clock_gettime = ctypes.CDLL(None).clock_gettime
    clock_gettime.argtypes = [ctypes.c_int, ctypes.c_void_p]
    clock_gettime.restype = ctypes.c_int
    MONOTONIC, THREAD_CPU = 1, 3
    LIST, PLANES, PAIRS, SPHERES, BOOK = range(5)

    @njit
    def now(buf):
        clock_gettime(MONOTONIC, buf.ctypes.data)
        t = buf[0] + 1e-9 * buf[1]
        clock_gettime(THREAD_CPU, buf.ctypes.data)
        return t, buf[0] + 1e-9 * buf[1]

    @njit
    def tick(buf, out, k, t):
        w, c = now(buf)
        out[0, k] += w - t[0]
        out[1, k] += c - t[1]
        return w, c

    @njit
    def serial_steps(n_steps, dt, g, pairs, walls, par, acc, counters, out):
        buf = np.zeros(2, dtype=np.int64)
        h = 0.5 * dt
        half_skin2 = 0.25 * par.skin * par.skin
        damped = par.alpha > 0.0
        loaded = par.alpha > 0.0 or par.gravity[0] != 0.0 or par.gravity[1] != 0.0 or par.gravity[2] != 0.0
        t = now(buf)
        for _ in range(n_steps):
            work, dmax2 = K.kick_drift_serial(g, h, dt, damped)
            t = tick(buf, out, SPHERES, t)
            acc[2] -= work
            acc[0] = (counters[0] + 1) * dt
            if dmax2 > half_skin2:
                pairs = K.rebuild_pairs(g, pairs, par)
                counters[1] += 1
            t = tick(buf, out, LIST, t)
            K.wall_geometry(acc[0], walls)
            t = tick(buf, out, PLANES, t)
            K.zero_forces_serial(g)
            t = tick(buf, out, SPHERES, t)
            diss = K.pair_forces_serial(g.x, g.v, g.w, g.r, pairs.start, pairs.js, pairs.xi, g.f, g.tq, par.Estar,
                                        par.Gstar, par.slip, dt)
            t = tick(buf, out, PAIRS, t)
            dw, power, _ = K.wall_forces_serial(g, walls, par, dt)
            if loaded:
                K.gravity_and_damping_serial(g, par.alpha, par.gravity)
            t = tick(buf, out, SPHERES, t)
            acc[1] += diss + dw
            acc[3] += h * (acc[4] + power)
            acc[4] = power
            t = tick(buf, out, BOOK, t)
            acc[2] -= K.kick_serial(g, h, damped)
            counters[0] += 1
            t = tick(buf, out, SPHERES, t)
        return pairs

    @njit
    def parallel_steps(n_steps, dt, g, pairs, walls, par, acc, counters, out):
        buf = np.zeros(2, dtype=np.int64)
        h = 0.5 * dt
        half_skin2 = 0.25 * par.skin * par.skin
        rows = K.chunk_rows(pairs.start, pairs.fb.shape[0] + 1)
        _, _, _, _, work, dmax2 = K.sphere_pass_parallel(g, walls, par, pairs, rows, dt, h, dt, False, False, True)
        t = now(buf)
        for s in range(n_steps):
            acc[2] -= work
            acc[0] = (counters[0] + 1) * dt
            if dmax2 > half_skin2:
                pairs = K.rebuild_pairs(g, pairs, par)
                rows = K.chunk_rows(pairs.start, pairs.fb.shape[0] + 1)
                counters[1] += 1
            t = tick(buf, out, LIST, t)
            K.wall_geometry(acc[0], walls)
            t = tick(buf, out, PLANES, t)
            diss, _ = K.scatter_parallel(g.x, g.v, g.w, g.r, pairs.start, pairs.js, pairs.xi, g.f, g.tq, pairs.fb,
                                         pairs.tb, rows, par.Estar, par.Gstar, par.slip, dt, False)
            t = tick(buf, out, PAIRS, t)
            dw, power, _, work2, work, dmax2 = K.sphere_pass_parallel(g, walls, par, pairs, rows, dt, h, dt, True,
                                                                      True, s + 1 < n_steps)
            t = tick(buf, out, SPHERES, t)
            acc[1] += diss + dw
            acc[3] += h * (acc[4] + power)
            acc[4] = power
            acc[2] -= work2
            counters[0] += 1
            t = tick(buf, out, BOOK, t)
        return pairs

    return parallel_steps if parallel else serial_steps


def phase_profile(packing: Path, steps: int, threads: int) -> dict:
    """Per-phase wall and thread-CPU time per step (s) of the serial variant and of the parallel one
    on 1 and `threads` threads, after a warm-up; the Amdahl bound from the one-thread parallel run."""
    import numba

    out = {}
    for name, par, nt in (("serial", False, 1), ("parallel_1", True, 1), (f"parallel_{threads}", True, threads)):
        numba.set_num_threads(nt)
        sim = sheared(packing, par)
        sim.run(20)
        assert not sim.yade and sim.local_damping == 0.0
        run = _profiler(par)
        for n_steps in (5, steps):  # the first call compiles
            times = np.zeros((2, len(PHASES)))
            g, pairs, walls, params = sim.records()
            pairs = run(n_steps, sim.dt, g, pairs, walls, params, sim.acc, sim.counters, times)
            sim.start, sim.js, sim.xi = pairs.start, pairs.js, pairs.xi
        out[name] = {ph: dict(wall=times[0, k] / steps, cpu=times[1, k] / steps) for k, ph in enumerate(PHASES)}
    one = out["parallel_1"]
    s = sum(one[ph]["cpu"] for ph in SERIAL_PHASES) / sum(v["cpu"] for v in one.values())
    out["serial_share"] = s
    out["amdahl_speedup_bound"] = 1.0 / (s + (1.0 - s) / threads)
    return out


def print_profile(prof: dict, threads: int) -> None:
    names = [k for k in prof if isinstance(prof[k], dict)]
    print("  per-phase time per step (us); CPU: this thread's; the parallel-1/serial CPU ratio per phase")
    print("  " + f"{'phase':20s}" + "".join(f"{n + ' CPU':>16s}{n + ' wall':>16s}" for n in names) + f"{'par1/ser':>10s}")
    for ph in PHASES + ("total",):
        row = {n: ((sum(v["cpu"] for v in prof[n].values()), sum(v["wall"] for v in prof[n].values()))
                   if ph == "total" else (prof[n][ph]["cpu"], prof[n][ph]["wall"])) for n in names}
        ratio = row["parallel_1"][0] / row["serial"][0] if row["serial"][0] > 0 else float("nan")
        mark = " (serial)" if ph in SERIAL_PHASES else ""
        print("  " + f"{ph + mark:20s}" + "".join(f"{1e6 * c:16.1f}{1e6 * w:16.1f}" for c, w in row.values())
              + f"{ratio:10.3f}", flush=True)
    print(f"  serial share of the one-thread parallel step {100 * prof['serial_share']:.1f} %: "
          f"Amdahl bound on {threads} threads {prof['amdahl_speedup_bound']:.2f}x", flush=True)


def _ceiling_worker(packing: str, steps: int, rounds: int, index: int, barrier, queue) -> None:
    sim = sheared(packing)
    sim.run(100)
    for k in range(rounds):
        barrier.wait()
        if k % 2 == index:  # alone: the partner waits at the next barrier
            t0 = time.perf_counter()
            sim.run(steps)
            queue.put(("alone", k, index, time.perf_counter() - t0))
        barrier.wait()
        t0 = time.perf_counter()
        sim.run(steps)
        queue.put(("pair", k, index, time.perf_counter() - t0))


def ceiling(packing: Path, steps: int, rounds: int) -> dict:
    """Two serial processes, alone and side by side: the two-core ceiling of this workload."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    barrier, queue = ctx.Barrier(2), ctx.Queue()
    procs = [ctx.Process(target=_ceiling_worker, args=(str(packing), steps, rounds, i, barrier, queue))
             for i in (0, 1)]
    for p in procs:
        p.start()
    times = [queue.get() for _ in range(3 * rounds)]
    for p in procs:
        p.join()
    rows = []
    for k in range(rounds):
        alone = next(t for kind, kk, _, t in times if kind == "alone" and kk == k)
        pair = [t for kind, kk, _, t in times if kind == "pair" and kk == k]
        rows.append(dict(round=k, alone=alone, pair=pair, ceiling=alone * sum(1.0 / t for t in pair)))
        print(f"  round {k}: alone {alone:.2f} s, side by side {pair[0]:.2f} / {pair[1]:.2f} s: "
              f"ceiling {rows[-1]['ceiling']:.2f}x  (load {os.getloadavg()[0]:.1f})", flush=True)
    c = [r["ceiling"] for r in rows]
    return dict(steps=steps, rounds=rows, ceiling_median=statistics.median(c), ceiling_min=min(c),
                ceiling_max=max(c))


def _busy_worker(packing: str, ready, progress) -> None:
    """--paired's second process: the serial step without pause (stopped and resumed by signals),
    writing its step count and the time (time.perf_counter: CLOCK_MONOTONIC, shared by the
    processes) into progress after every 10 steps."""
    sim = sheared(packing)
    sim.run(5)
    ready.set()
    while True:
        sim.run(10)
        progress[0] += 10
        progress[1] = time.perf_counter()


def paired(packing: Path, steps: int, iterations: int, threads: int) -> dict:
    """Ceiling and two-thread speed-up in the same iterations (see --paired)."""
    import multiprocessing as mp
    import signal

    import numba

    if not hasattr(signal, "SIGSTOP"):
        raise SystemExit("--paired needs SIGSTOP/SIGCONT (POSIX)")
    ctx = mp.get_context("spawn")
    ready = ctx.Event()
    progress = ctx.RawArray("d", 2)
    busy = ctx.Process(target=_busy_worker, args=(str(packing), ready, progress), daemon=True)
    busy.start()
    try:
        if not ready.wait(600):
            raise SystemExit("--paired: the second serial process did not start")
        sims = {}
        for par in (False, True):
            numba.set_num_threads(threads if par else 1)
            sims[par] = sheared(packing, par)
            sims[par].run(20)

        def timed(par):
            numba.set_num_threads(threads if par else 1)
            t0 = time.perf_counter()
            sims[par].run(steps)
            return time.perf_counter() - t0

        def next_report(progress):
            n = progress[0]
            t_end = time.perf_counter() + 5.0
            while progress[0] == n and time.perf_counter() < t_end:
                time.sleep(0.0005)
            return progress[0], progress[1]

        rows = []
        for _ in range(iterations):
            os.kill(busy.pid, signal.SIGSTOP)
            time.sleep(0.005)
            t_alone, t_2 = timed(False), timed(True)
            os.kill(busy.pid, signal.SIGCONT)
            n0, s0 = next_report(progress)  # its first report since it was stopped
            t_beside = timed(False)
            n1, s1 = next_report(progress)
            # the second process's own step time over (about) the same window
            t_other = steps * (s1 - s0) / (n1 - n0) if n1 > n0 else float("inf")
            rows.append(dict(t_alone=t_alone, t_2=t_2, t_beside=t_beside, t_other=t_other))
    finally:
        busy.kill()
        busy.join()
    out = dict(steps=steps, iterations=rows)
    # ceiling: both processes' throughput over one alone; ceiling_slower: twice the slower one's
    # (what a step whose threads wait for each other at every join can reach)
    for name, values in (("ceiling", [r["t_alone"] * (1 / r["t_beside"] + 1 / r["t_other"]) for r in rows]),
                         ("ceiling_slower", [2 * r["t_alone"] / max(r["t_beside"], r["t_other"]) for r in rows]),
                         ("speedup", [r["t_alone"] / r["t_2"] for r in rows]),
                         ("share_of_ceiling", [1 / (r["t_2"] * (1 / r["t_beside"] + 1 / r["t_other"])) for r in rows]),
                         ("share_of_ceiling_slower", [max(r["t_beside"], r["t_other"]) / (2 * r["t_2"]) for r in rows])):
        q = statistics.quantiles(values, n=4) if len(values) > 1 else values * 3
        out[name] = dict(median=statistics.median(values), q1=q[0], q3=q[-1])
        print(f"  {name:17s} median {out[name]['median']:.3f} (quartiles {q[0]:.3f}-{q[-1]:.3f})", flush=True)
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, nargs="+", default=[8000], help="particle counts (cubes)")
    parser.add_argument("--steps", type=int, default=300, help="steps per round and variant (default 300)")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    parser.add_argument("--threads", type=int, default=2, help="threads of the second parallel case")
    parser.add_argument("--profile-steps", type=int, default=200,
                        help="steps of the per-phase profile per variant (default 200; 0: none)")
    parser.add_argument("--phi", type=float, default=0.66)
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "beamdamp-bench-dem")
    parser.add_argument("--json", type=Path, help="write the figures here (refuses to overwrite)")
    parser.add_argument("--ceiling", action="store_true",
                        help="measure the two-core ceiling (two serial processes) instead of the variants")
    parser.add_argument("--paired", action="store_true",
                        help="ceiling and two-thread speed-up in the same iterations (--rounds of --steps)")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1 or args.threads < 1:
        raise SystemExit("--steps, --rounds, --threads must be >= 1")
    if args.json is not None and args.json.exists():
        raise SystemExit(f"--json: {args.json} exists; give a new path")
    import numba

    if numba.config.NUMBA_NUM_THREADS < args.threads:
        raise SystemExit(f"--threads {args.threads} > NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}")
    report = dict(date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), machine=os.uname().nodename,
                  cores=os.cpu_count(), threading_layer=os.environ.get("NUMBA_THREADING_LAYER", "default"),
                  uptime_before=os.getloadavg(), cases=[])
    for n in args.n:
        packing = compare_liggghts.cached_packing(n, args.phi, args.cache)
        if args.paired:
            print(f"N = {n}: {args.rounds} iterations of {args.steps} steps: serial alone, {args.threads} threads, "
                  f"serial beside a second serial process", flush=True)
            report["cases"].append(paired(packing, args.steps, args.rounds, args.threads))
            continue
        if args.ceiling:
            print(f"N = {n}: two-core ceiling, {args.rounds} rounds of {args.steps} serial steps", flush=True)
            res = ceiling(packing, args.steps, args.rounds)
            print(f"  ceiling {res['ceiling_median']:.2f}x (median; {res['ceiling_min']:.2f}-"
                  f"{res['ceiling_max']:.2f})", flush=True)
            report["cases"].append(res)
            continue
        print(f"N = {n}: {args.rounds} rounds of {args.steps} shear steps per variant", flush=True)
        res = interleaved(packing, args.steps, args.rounds, args.threads)
        print("  " + json.dumps({k: round(v, 3) for k, v in res["summary"].items()}), flush=True)
        if args.profile_steps > 0:
            res["profile"] = phase_profile(packing, args.profile_steps, args.threads)
            print_profile(res["profile"], args.threads)
        report["cases"].append(res)
    report["uptime_after"] = os.getloadavg()
    if args.json is not None:
        with open(args.json, "x") as fh:
            json.dump(report, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
