"""plane2d: mesh convergence against the exact strip, and the cost of a modal solve.

    python benchmarks/bench_plane2d.py --convergence     # table of docs/plane2d.md "Convergence"
    python benchmarks/bench_plane2d.py --timing          # 200 x (2 + 6 + 2) elements, 10 modes

Convergence: simply supported sandwiches (the issue's thick one: aluminium faces 1 mm, core 20 mm,
G = 0.2 MPa (1 + 0.3 i), nu_c = 0.45, rho_c = 1000 kg/m^3, L = 0.2 m; and a thin one, core 2 mm)
against ``beamdamp.plane2d.exact.strip_modes``; the error is the largest over the lowest 10 modes
(every kind), relative, in f and in eta. Timing: assembly, factorisation (one sparse LU of
K - sigma M) and eigensolve (ARPACK iterations), wall and process CPU seconds, complex and real core.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from beamdamp.plane2d.exact import Layer, strip_modes
from beamdamp.plane2d.model import Plane2D, solve_modes

AL = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)


def sandwich(h_core: float, G=0.2e6 * (1 + 0.3j), nu=0.45, rho=1000.0):
    return [AL, Layer(h_core, G, nu, rho), AL]


def errors(layers, length, n_elements, layer_elements, n_modes=10, exact=None):
    exact = exact or strip_modes(layers, length, "stress", n_modes=n_modes)
    model = Plane2D(length=length, width=0.01, layers=layers, support="simply-supported",
                    n_elements=n_elements, layer_elements=layer_elements)
    modes = solve_modes(model, n_modes)
    f_ex = np.array([m.frequency_hz for m in exact])
    e_ex = np.array([m.loss_factor for m in exact])
    df = np.abs(modes.frequency_hz / f_ex - 1)
    de = np.abs(modes.loss_factor / e_ex - 1)
    return df.max(), de.max(), model.n


def convergence() -> None:
    print("| sandwich | elements | layer_elements | dofs | max f error | max eta error |")
    print("|---|---|---|---|---|---|")
    for name, h_core, length in (("thick (h_c = 20 mm)", 20e-3, 0.2), ("thin (h_c = 2 mm)", 2e-3, 0.2)):
        layers = sandwich(h_core)
        exact = strip_modes(layers, length, "stress", n_modes=10)
        cases = [(n, (2, 4, 2)) for n in (25, 50, 100, 200)] + [(200, le) for le in ((1, 2, 1), (1, 4, 1),
                                                                                   (2, 2, 2), (2, 6, 2))]
        for n, le in cases:
            df, de, dofs = errors(layers, length, n, le, exact=exact)
            print(f"| {name} | {n} | {'+'.join(map(str, le))} | {dofs} | {df:.2e} | {de:.2e} |")


def timing(repeats: int = 3) -> None:
    print(f"load average {os.getloadavg()[0]:.1f}, OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    print("| core | dofs | assembly (s) | factorisation (s) | eigensolve (s) | total wall (s) | total CPU (s) |")
    print("|---|---|---|---|---|---|---|")
    for label, G in (("complex G(1 + 0.3i)", 0.2e6 * (1 + 0.3j)), ("real G", 0.2e6)):
        rows = []
        for _ in range(repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            model = Plane2D(length=0.2, width=0.01, layers=sandwich(20e-3, G=G), support="simply-supported",
                            n_elements=200, layer_elements=(2, 6, 2))
            solve_modes(model, 10)
            t = model.timings
            rows.append((t["assembly_s"], t["factorisation_s"], t["eigensolve_s"],
                         time.perf_counter() - w0, time.process_time() - c0))
        best = min(rows, key=lambda r: r[3])
        print(f"| {label} | {model.n} | " + " | ".join(f"{v:.2f}" for v in best) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--convergence", action="store_true")
    parser.add_argument("--timing", action="store_true")
    args = parser.parse_args()
    if args.convergence:
        convergence()
    if args.timing or not args.convergence:
        timing()
