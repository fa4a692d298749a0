"""Serial against parallel DEM step of several source trees, alternating, optionally beside a busy process.

    python benchmarks/compare_parallel_trees.py --trees . OTHER_CHECKOUT [...] [--competitor]
    python benchmarks/compare_parallel_trees.py --trees . OTHER --passes 3 --rounds 2 --json out.json
    python benchmarks/compare_parallel_trees.py --trees . --layers omp omp-passive workqueue --competitor
    python benchmarks/compare_parallel_trees.py --trees . OTHER --compile

Each pass runs, for every tree in turn, that tree's own benchmarks/bench_dem_parallel.py in its own
process (PYTHONPATH = the tree, NUMBA_NUM_THREADS = 2, each threading layer of --layers in turn:
omp (what `import dem` chooses for libgomp), omp-passive (OMP_WAIT_POLICY=PASSIVE,
GOMP_SPINCOUNT=0: waiting threads sleep at once), omp-spinK (PASSIVE with GOMP_SPINCOUNT=K: a
waiting thread spins K pause instructions, then sleeps), omp-active (OMP_WAIT_POLICY=ACTIVE:
waiting threads spin), workqueue, tbb; a Numba
cache directory per tree under --numba-cache, so that no tree recompiles after its first pass):
`--rounds` interleaved rounds of `--steps` shear steps at N = `--n` of the serial variant and
of the parallel one on one and on two threads. The ratios that matter are per process and round
(two threads / serial, one thread / serial, wall clock), so a load that changes between
processes does not enter them; alternating the trees pass by pass spreads what it does to the
ratios. `--competitor` runs one `while True: pass` Python process at `--competitor-nice` for the
whole comparison: what a shared core does to each tree's two threads. Prints per tree the ratios of
all its rounds (median, min-max) and the load averages; `--json` keeps every round.

`--compile` instead measures the parallel step's first compilation: every tree at the same time
(so under the same load), each in its own process with an empty Numba cache, builds a 125-sphere
frictional gas with `parallel=True` and runs two steps; printed: that process's CPU time.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


COMPILE = r"""
import time
c0 = time.process_time()
import numpy as np
import dem
rng = np.random.default_rng(0)
g = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3)
x = g * 2.6e-3 + 1.5e-3
mat = dem.Material(E=210e9, nu=0.27, rho=7850.0, mu=0.3)
p = dem.Particles.from_positions(x, rng.uniform(0.75e-3, 1.25e-3, len(x)), mat, v=rng.normal(0.0, 3.0, x.shape))
sim = dem.Simulation(p, dem.Walls.box([0, 0, 0], [4 * 2.6e-3 + 3e-3] * 3, mu=0.2), mat, parallel=True)
sim.run(2)
print(time.process_time() - c0)
"""


def compile_times(trees) -> None:
    """Process CPU of a first parallel run with an empty Numba cache, every tree at the same time."""
    with tempfile.TemporaryDirectory() as tmp:
        procs = []
        for k, t in enumerate(trees):
            env = dict(os.environ, PYTHONPATH=str(t), NUMBA_NUM_THREADS="2", NUMBA_CACHE_DIR=f"{tmp}/{k}")
            env.setdefault("NUMBA_THREADING_LAYER", "workqueue")
            procs.append(subprocess.Popen([sys.executable, "-c", COMPILE], env=env, cwd=t, stdout=subprocess.PIPE,
                                          stderr=subprocess.PIPE, text=True))
        load0 = os.getloadavg()[0]
        for t, proc in zip(trees, procs):
            out, err = proc.communicate()
            if proc.returncode != 0:
                raise SystemExit(f"{t}: {err[-2000:]}")
            print(f"  {t}: first parallel run {float(out.split()[-1]):.1f} s CPU", flush=True)
        print(f"  load {load0:.1f} at the start, {os.getloadavg()[0]:.1f} at the end")


def _bench(tree: Path, layer: str, args, cache: Path) -> dict:
    script = tree / "benchmarks" / "bench_dem_parallel.py"
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.json"
        cmd = [sys.executable, str(script), "--n", str(args.n), "--steps", str(args.steps), "--rounds",
               str(args.rounds), "--json", str(out)]
        if "--profile-steps" in script.read_text():
            cmd += ["--profile-steps", "0"]
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS="2",
                   NUMBA_THREADING_LAYER=layer.split("-")[0], NUMBA_CACHE_DIR=str(cache))
        if layer == "omp-passive":
            env["OMP_WAIT_POLICY"] = "PASSIVE"
            env["GOMP_SPINCOUNT"] = "0"
        elif layer == "omp-active":
            env["OMP_WAIT_POLICY"] = "ACTIVE"
        elif layer.startswith("omp-spin"):
            env["OMP_WAIT_POLICY"] = "PASSIVE"
            env["GOMP_SPINCOUNT"] = layer[len("omp-spin"):]
        proc = subprocess.run(cmd, env=env, cwd=tree, capture_output=True, text=True)
        if proc.returncode != 0:
            raise SystemExit(f"{script} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
        return json.loads(out.read_text())["cases"][0]


def _layer(name: str) -> str:
    if name in ("omp", "omp-passive", "omp-active", "workqueue", "tbb"):
        return name
    if name.startswith("omp-spin") and name[len("omp-spin"):].isdigit():
        return name
    raise argparse.ArgumentTypeError(f"{name!r}: omp, omp-passive, omp-active, omp-spinK (K an integer), workqueue "
                                     "or tbb")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--trees", type=Path, nargs="+", required=True, help="source trees (checkouts) to compare")
    parser.add_argument("--passes", type=int, default=2, help="passes over the trees (default 2)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds per process (default 3)")
    parser.add_argument("--steps", type=int, default=300, help="steps per round and variant (default 300)")
    parser.add_argument("--n", type=int, default=8000, help="particles (a cube, default 8000)")
    parser.add_argument("--layers", nargs="+", default=["omp"], type=_layer,
                        help="threading layers: omp, omp-passive, omp-active, omp-spinK, workqueue, tbb "
                        "(default omp)")
    parser.add_argument("--competitor", action="store_true", help="run one busy Python process meanwhile")
    parser.add_argument("--competitor-nice", type=int, default=10, help="its niceness (default 10)")
    parser.add_argument("--numba-cache", type=Path, default=Path(tempfile.gettempdir()) / "beamdamp-tree-caches")
    parser.add_argument("--json", type=Path, help="write every round here (refuses to overwrite)")
    parser.add_argument("--compile", action="store_true", help="measure the first compilation instead")
    args = parser.parse_args(argv)
    if min(args.passes, args.rounds, args.steps) < 1:
        raise SystemExit("--passes, --rounds, --steps must be >= 1")
    if args.json is not None and args.json.exists():
        raise SystemExit(f"--json: {args.json} exists; give a new path")
    trees = [t.resolve() for t in args.trees]
    for t in trees:
        if not (t / "benchmarks" / "bench_dem_parallel.py").is_file():
            raise SystemExit(f"--trees: {t} has no benchmarks/bench_dem_parallel.py")
    if args.compile:
        compile_times(trees)
        return 0
    competitor = None
    if args.competitor:
        competitor = subprocess.Popen([sys.executable, "-c", "while True: pass"],
                                      preexec_fn=lambda: os.nice(args.competitor_nice))
    cases = [(t, layer) for t in trees for layer in args.layers]
    rows = {f"{t} {layer}": [] for t, layer in cases}
    try:
        for k in range(args.passes):
            for t, layer in cases:
                cache = args.numba_cache / hashlib.sha1(str(t).encode()).hexdigest()[:12]
                res = _bench(t, layer, args, cache)
                name = f"{t} {layer}"
                for r in res["rounds"]:
                    r = dict(r, pass_=k, two=r["serial_wall"] / r["parallel_2_wall"],
                             one=r["serial_wall"] / r["parallel_1_wall"])
                    rows[name].append(r)
                last = rows[name][-len(res["rounds"]):]
                print(f"pass {k} {name}: 2 threads / serial " + ", ".join(f"{r['two']:.2f}" for r in last)
                      + "; 1 thread / serial " + ", ".join(f"{r['one']:.2f}" for r in last)
                      + f"; load {min(r['load'] for r in last):.1f}-{max(r['load'] for r in last):.1f}", flush=True)
    finally:
        if competitor is not None:
            competitor.kill()
            competitor.wait()
    print(f"N = {args.n}, competitor: "
          + (f"one busy process at nice {args.competitor_nice}" if args.competitor else "none"))
    for t, rs in rows.items():
        two = [r["two"] for r in rs]
        one = [r["one"] for r in rs]
        print(f"  {t}: 2 threads / serial {statistics.median(two):.2f} ({min(two):.2f}-{max(two):.2f}), "
              f"1 thread / serial {statistics.median(one):.2f} ({min(one):.2f}-{max(one):.2f}), "
              f"{len(rs)} rounds, load {min(r['load'] for r in rs):.1f}-{max(r['load'] for r in rs):.1f}")
    if args.json is not None:
        with open(args.json, "x") as fh:
            json.dump(dict(date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), layers=args.layers,
                           competitor=args.competitor, n=args.n, steps=args.steps, rows=rows), fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
