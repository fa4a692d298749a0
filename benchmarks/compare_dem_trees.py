"""Bit-for-bit comparison of the DEM engine of two source trees on a short compression and shear.

    python benchmarks/compare_dem_trees.py --other PATH_TO_OTHER_CHECKOUT
    python benchmarks/compare_dem_trees.py --other OTHER --n-side 5 --steps 3000

Each tree runs the same scene in its own process (PYTHONPATH = the tree): 125 polydisperse steel
spheres (r = 1 +- 0.25 mm, mu_p = 0.15, friction on the walls 0.1, gravity) compressed by moving
walls with local damping, then sheared by rotating the two x walls, for each of the four kernel
variants (default and Yade conventions, serial and parallel). Every `--every` steps it records
positions, velocities, spins, contact histories, wall forces and moments, the accumulators
(friction, damping, wall work, incremental-spring energy) and `Simulation.measure()`. The script
prints, per variant, the largest difference of each recorded quantity relative to its scale, and
exits 1 unless all are 0 (`--tol` accepts round-off instead).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

RUN = r"""
import json, sys
import numpy as np
import numba
numba.config.THREADING_LAYER = "workqueue"
import dem
n_side, steps, every, conventions, parallel, out = json.loads(sys.argv[1])
rng = np.random.default_rng(1)
g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
x = g * 2.6e-3 + 1.5e-3
r = rng.uniform(0.75e-3, 1.25e-3, len(x))
mat = dem.Material(E=210e9, nu=0.27, rho=7850.0, mu=0.15)
p = dem.Particles.from_positions(x, r, mat, v=rng.normal(0.0, 0.5, x.shape))
hi = (n_side - 1) * 2.6e-3 + 3.0e-3
sim = dem.Simulation(p, dem.Walls.box([0, 0, 0], [hi] * 3, mu=0.1), mat, parallel=parallel,
                     local_damping=0.2, gravity=(0.0, 0.0, -9.81), conventions=conventions)
for k in range(6):
    sim.set_wall_motion(k, velocity=sim.wall_planes()[1][k] * 2.0)
rec = {}
def record():
    m = sim.measure()
    vals = dict(x=sim.x, v=sim.v, w=sim.w, xiw=sim.xiw, wall_force=sim.wall_force,
                wall_moment=sim.wall_moment, acc=sim.acc, stress_sum=m["stress_sum"],
                scalars=np.array([m[k] for k in ("n_contacts", "n_wall_contacts", "n_sliding",
                                                 "elastic_normal", "elastic_tangential", "n_rebuilds")],
                                 dtype=float))
    # the pair history in a layout independent of the list: per contact (i, j) sorted
    i = np.repeat(np.arange(sim.n), np.diff(sim.start))
    vals["pairs"] = np.column_stack([i, sim.js, sim.xi])
    for key, val in vals.items():
        rec.setdefault(key, []).append(np.array(val, dtype=float))
half = steps // 2
for s in range(0, steps, every):
    if s == half:
        for k in range(6):
            sim.set_wall_motion(k)
        sim.local_damping = 0.0
        sim.set_friction(0.3)
        sim.set_wall_motion(0, theta_m=0.05, omega=2e3, axis=[0, 1, 0])
        sim.set_wall_motion(1, theta_m=0.05, omega=2e3, axis=[0, 1, 0])
    sim.run(every)
    record()
np.savez(out, **{k: np.array(v, dtype=object) if k == "pairs" else np.array(v) for k, v in rec.items()})
"""


def run_tree(tree: Path, args, conventions: str, parallel: bool, out: Path) -> None:
    # a compile cache per tree, outside both trees (the other one may be read-only)
    cache = Path(tempfile.gettempdir()) / "beamdamp-compare-dem" / hashlib.sha1(str(tree).encode()).hexdigest()[:12]
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    cfg = json.dumps([args.n_side, args.steps, args.every, conventions, parallel, str(out)])
    subprocess.run([sys.executable, "-c", RUN, cfg], check=True, env=env, cwd=str(out.parent))


def differences(a_path: Path, b_path: Path) -> dict:
    """Largest |a - b| / max|a| per recorded quantity (0 = bit-identical)."""
    a = np.load(a_path, allow_pickle=True)
    b = np.load(b_path, allow_pickle=True)
    out = {}
    for key in a.files:
        if key == "pairs":
            worst = 0.0
            for pa, pb in zip(a[key], b[key]):
                if pa.shape != pb.shape or not np.array_equal(pa[:, :2], pb[:, :2]):
                    worst = np.inf
                    break
                scale = np.abs(pa[:, 2:]).max() if pa.size else 0.0
                worst = max(worst, float(np.abs(pa[:, 2:] - pb[:, 2:]).max() / scale) if scale else 0.0)
            out[key] = worst
            continue
        va, vb = a[key], b[key]
        if va.shape != vb.shape:
            out[key] = np.inf
            continue
        scale = np.abs(va).max(axis=tuple(range(va.ndim - 1)) if va.ndim > 1 else None)
        scale = np.where(scale > 0, scale, 1.0)
        out[key] = float(np.max(np.abs(va - vb) / scale))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", type=Path, required=True, help="the other source tree (its root)")
    parser.add_argument("--tree", type=Path, default=ROOT, help="this tree (default: the script's)")
    parser.add_argument("--n-side", type=int, default=5)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--conventions", nargs="+", default=["default", "yade"], choices=["default", "yade"])
    parser.add_argument("--keep", type=Path, help="keep the recordings (.npz per tree and variant) here")
    parser.add_argument("--tol", type=float, default=0.0, help="accepted relative difference (default 0)")
    args = parser.parse_args(argv)
    if not (args.other / "dem" / "kernels.py").exists():
        raise SystemExit(f"--other: {args.other} has no dem/kernels.py")
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        if args.keep is not None:
            args.keep.mkdir(parents=True, exist_ok=True)
            tmp = str(args.keep)
        for conventions in args.conventions:
            for parallel in (False, True):
                paths = []
                for name, tree in (("this", args.tree), ("other", args.other)):
                    path = Path(tmp) / f"{name}_{conventions}_{parallel}.npz"
                    run_tree(tree.resolve(), args, conventions, parallel, path)
                    paths.append(path)
                diff = differences(*paths)
                worst = max(worst, max(diff.values()))
                label = f"{conventions:7s} {'parallel' if parallel else 'serial  '}"
                print(label, " ".join(f"{k}={v:.1e}" for k, v in diff.items()), flush=True)
    print(f"largest relative difference: {worst:.3g}")
    return 0 if worst <= args.tol else 1


if __name__ == "__main__":
    sys.exit(main())
