"""Transient cost of a Masing/Iwan core against a Dahl core: a free decay of a 30-element cantilever
(1 mm tip release, 100 steps per period, energy-consistent, compiled chunks through
``beamdamp.nonlinear.transient.simulate``), ms per step of each law in the same process (compare
the ratios only: absolute times depend on the machine and its load).

    python benchmarks/bench_iwan.py [--steps 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from beamdamp.beam1d import Beam1D
from beamdamp.nonlinear.core import CoreBeam
from beamdamp.nonlinear.transient import linear_shape, simulate
from constitutive import DahlLaw
from constitutive.masing import MasingLaw


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000)
    args = parser.parse_args(argv)
    beam = Beam1D(length=0.3, width=0.03, h_bottom=1e-3, h_core=10e-3, h_top=1e-3, E_bottom=70e9, E_top=70e9,
                  rho_bottom=2700.0, rho_core=1490.0, rho_top=2700.0, support="cantilever", n_elements=30)
    laws = {"dahl": DahlLaw(G_E=18e6, G_D=39e6, mu_D=0.14, P=3e4),
            "iwan (24 per decade)": MasingLaw(57e6, 1e-4, 0.9),
            "iwan (8 per decade)": MasingLaw(57e6, 1e-4, 0.9, nodes_per_decade=8)}
    out = {}
    for name, law in laws.items():
        core = CoreBeam(beam, law)
        shape, f = linear_shape(beam, law, 1)
        run = (core, shape * 1e-3, np.zeros(beam.n), None, 1.0 / (100 * f))
        simulate(*run, 5, theta=0.005)                 # compiles (or loads) the law's stepper
        t = time.perf_counter()
        res = simulate(*run, args.steps, theta=0.005)
        out[name] = 1e3 * (time.perf_counter() - t) / args.steps
        print(f"{name:22s} {out[name]:7.3f} ms/step  ({out[name] / out['dahl']:.1f} x dahl), "
              f"Newton iterations/step {res['newton'].mean():.2f}")
    return out


if __name__ == "__main__":
    main()
