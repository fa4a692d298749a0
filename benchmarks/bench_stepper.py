"""First-run compilation and HHT speed of the compiled steppers, against another copy of the code.

    python benchmarks/bench_stepper.py --other PATH [--steps 2000] [--rounds 2] [--skip-compile | --skip-speed]

PATH is another checkout of the repository (e.g. the code before the law point kernels). Every
figure comes from fresh subprocesses of this machine, the two trees interleaved, so only the ratios
are to be compared (a loaded machine drifts):

- compilation: the decay example (examples/granular_cantilever_decay.toml, a Dahl core, 0.02 s)
  run by ``beamdamp.run`` with an empty Numba cache (NUMBA_CACHE_DIR a fresh folder), then again
  with that cache filled; the difference is the compilation, in wall seconds and in CPU seconds
  (user + sys of the subprocess: the figure that a loaded machine distorts least);
- speed: ms per step of ``simulate`` on the example's beam at 100 elements, energy-consistent
  (theta = 0.005) and HHT (alpha = -0.05), after a warm-up run, the best of ``rounds``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCENE = r'''
import sys, time, tomllib
t0 = time.perf_counter()
import beamdamp
data = tomllib.loads(open(sys.argv[1] + "/examples/granular_cantilever_decay.toml").read())
data["analysis"]["duration"] = 0.02
data["analysis"]["vtk_frames"] = 0
data["output"] = {"vtk": False, "plots": False}
beamdamp.run(data, sys.argv[2])
print(time.perf_counter() - t0)
'''

SPEED = r'''
import sys, time, json
import numpy as np
from beamdamp.scene import MODELS, load_scene
from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.transient import linear_shape, simulate
scene = load_scene(sys.argv[1] + "/examples/granular_cantilever.toml")
scene.model["elements"] = 100
beam, law = MODELS["beam1d"].build(scene), scene.core.law
core = CoreBeam(beam, law)
shape, f = linear_shape(beam, law, 1)
dt, n, rounds = 1.0 / (200 * f), int(sys.argv[2]), int(sys.argv[3])
out = {}
for name, kw in (("energy-consistent", {"theta": 0.005}), ("hht", {"theta": None, "alpha": -0.05})):
    simulate(core, 1e-3 * shape, 0 * shape, None, dt, 20, rtol=1e-7, **kw)        # compile / warm up
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        r = simulate(core, 1e-3 * shape, 0 * shape, None, dt, n, rtol=1e-7, **kw)
        best = min(best, (time.perf_counter() - t) / n * 1e3)
    out[name] = {"ms_per_step": best, "newton_mean": float(r["newton"].mean()),
                 "balance_error": r["newmark"].energy().balance_error}
print(json.dumps(out))
'''


def _python(tree: Path, code: str, *args, env=None) -> str:
    env = {**os.environ, **(env or {}), "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", code, str(tree), *map(str, args)], env=env, check=True,
                         capture_output=True, text=True, cwd=tree)
    return out.stdout.strip().splitlines()[-1]


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def compilation(tree: Path) -> dict:
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        env = {"NUMBA_CACHE_DIR": cache}
        c0 = _children_cpu()
        first = float(_python(tree, SCENE, Path(out) / "a", env=env))
        c1 = _children_cpu()
        second = float(_python(tree, SCENE, Path(out) / "b", env=env))
        c2 = _children_cpu()
    return {"first_run_s": first, "cached_run_s": second, "compilation_s": first - second,
            "first_run_cpu_s": c1 - c0, "cached_run_cpu_s": c2 - c1, "compilation_cpu_s": (c1 - c0) - (c2 - c1)}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", type=Path, required=True, help="another checkout to compare with")
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--skip-compile", action="store_true")
    parser.add_argument("--skip-speed", action="store_true")
    args = parser.parse_args(argv)
    trees = {"this": ROOT, "other": args.other.resolve()}
    res = {k: {"compile": [], "speed": []} for k in trees}
    load = os.getloadavg()
    for _ in range(args.rounds):
        for name, tree in trees.items():
            if not args.skip_compile:
                res[name]["compile"].append(compilation(tree))
            if not args.skip_speed:
                res[name]["speed"].append(json.loads(_python(tree, SPEED, args.steps, 1)))
    summary = {"load_average": [load, os.getloadavg()], "runs": res}
    for name in trees:
        for key in ("compilation_s", "compilation_cpu_s") if res[name]["compile"] else ():
            summary[f"{name}_{key}"] = min(r[key] for r in res[name]["compile"])
        for scheme in ("energy-consistent", "hht") if res[name]["speed"] else ():
            summary[f"{name}_{scheme}_ms_per_step"] = min(r[scheme]["ms_per_step"] for r in res[name]["speed"])
    for scheme in ("energy-consistent", "hht") if not args.skip_speed else ():
        summary[f"speedup_{scheme}"] = summary[f"other_{scheme}_ms_per_step"] / summary[f"this_{scheme}_ms_per_step"]
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
