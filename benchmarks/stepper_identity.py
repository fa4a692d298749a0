"""Whether the compiled steppers of this tree repeat another copy of the code bit for bit.

    python benchmarks/stepper_identity.py --other PATH [--steps 200]

Runs ``simulate`` on the decay example's beam (examples/granular_cantilever_decay.toml, 2 mm in the
first mode's shape, 200 steps per period) with the energy-consistent scheme (theta = 0.005) and
HHT (alpha = -0.05) in fresh subprocesses of both trees (each with an empty Numba cache), and
compares every history exactly: deflection of every dof, the energy accounts, the core point's
(gamma, tau), Newton iterations, the final u and the energy balance error. For changes meant to
alter compilation only (exit status 1 and the differing fields otherwise).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

RUN = r'''
import sys
import numpy as np, scipy.sparse as sp
from beamdamp.scene import MODELS, load_scene
from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.transient import linear_shape, simulate
scene = load_scene(sys.argv[1] + "/examples/granular_cantilever_decay.toml")
beam, law = MODELS["beam1d"].build(scene), scene.core.law
core = CoreBeam(beam, law)
shape, f = linear_shape(beam, law, 1)
out = {}
for name, kw in (("ec", {"theta": 0.005}), ("hht", {"theta": None, "alpha": -0.05})):
    r = simulate(core, 2e-3 * shape, 0 * shape, None, 1.0 / (200 * f), int(sys.argv[3]), rtol=1e-7, point=3,
                 probes=sp.eye(shape.size, format="csr"), **kw)
    for k in ("t", "w", "work_in", "kinetic", "elastic", "dissipated", "algorithmic", "gamma_point", "tau_point",
              "newton"):
        out[f"{name}_{k}"] = np.asarray(r[k])
    out[f"{name}_u"] = np.asarray(r["newmark"].u)
    out[f"{name}_balance"] = np.asarray(r["newmark"].energy().balance_error)
np.savez(sys.argv[2], **out)
'''


def histories(tree: Path, steps: int, folder: Path) -> dict:
    """The histories of RUN in ``tree`` (a fresh subprocess, an empty Numba cache)."""
    path = folder / f"{tree.name}.npz"
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "PYTHONPATH": str(tree), "NUMBA_CACHE_DIR": cache}
        subprocess.run([sys.executable, "-c", RUN, str(tree), str(path), str(steps)], env=env, check=True, cwd=tree,
                       capture_output=True)
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--other", type=Path, required=True, help="another checkout to compare with")
    parser.add_argument("--steps", type=int, default=200)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        mine = histories(ROOT, args.steps, Path(folder))
        (Path(folder) / "other").mkdir()
        other = histories(args.other.resolve(), args.steps, Path(folder) / "other")
    differ = sorted(k for k in set(mine) | set(other)
                    if k not in mine or k not in other or not np.array_equal(mine[k], other[k]))
    print("bit-identical" if not differ else "differ: " + ", ".join(differ), f"({len(mine)} histories)")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
