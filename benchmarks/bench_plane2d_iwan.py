"""plane2d transient: cost per step of a Masing/Iwan core against a Dahl core on the same model, as
ratios measured in one process (docs/plane2d.md, "Transient", Masing/Iwan core).

The thick sandwich of tests/plane2d/test_transient.py (aluminium 1 mm, core 20 mm, L = 0.2 m,
simply supported), 10 x (1 + 2 + 1) elements in plane strain (180 core points), a free decay of
mode 1 from 2 mm, 40 steps per period, 20 steps, energy-consistent theta = 0.005: the Dahl law of
the balance test, and the masing-split form of the Iwan law (b = 1, an elastic branch with memory)
on 4 nodes per decade from 1e-6 (25 Jenkins elements) and on the default 24 per decade from 1e-9
(217). Each core runs once to compile, then ``--rounds`` times; the median wall per step and the
point kernels' share (``Plane2DCore.timings``) are printed, with the ratio to the Dahl core.

    python benchmarks/bench_plane2d_iwan.py
    python benchmarks/bench_plane2d_iwan.py --rounds 5
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STEPS = 20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT / "tests" / "plane2d"))
    from test_transient import _free_decay, _thick

    from constitutive import DahlLaw
    from constitutive.masing import MasingLaw
    from beamdamp.plane2d.transient import Plane2DCore

    model = _thick(n=10, plane="strain")
    split = dict(G_max=1.4e5, gamma_r=2e-3, a=1.3, b=1.0, G_E=6e4, gamma_E=3e-3)
    laws = {"dahl": DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3),
            "iwan, 25 elements": MasingLaw(**split, nodes_per_decade=4, node_min=1e-6),
            "iwan, 217 elements": MasingLaw(**split)}
    walls = {name: [] for name in laws}
    kernels = {name: [] for name in laws}
    for rnd in range(args.rounds + 1):
        for name, law in laws.items():
            core = Plane2DCore(model, law, bulk_modulus=6e5)
            t0 = time.perf_counter()
            _free_decay(model, core, 40, STEPS / 40, 0.005, amplitude=2e-3)
            if rnd:                        # round 0 compiles
                walls[name].append((time.perf_counter() - t0) / STEPS)
                kernels[name].append(core.timings["point_kernels"] / STEPS)
    base = np.median(walls["dahl"])
    for name in laws:
        w, k = np.median(walls[name]), np.median(kernels[name])
        print(f"{name:20s} {1e3 * w:8.1f} ms/step ({w / base:5.2f}x dahl), point kernels {1e3 * k:8.1f} ms/step")


if __name__ == "__main__":
    main()
