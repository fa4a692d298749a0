"""plane2d: mesh convergence against the exact strip, and the cost of a modal solve.

    python benchmarks/bench_plane2d.py --convergence     # table of docs/plane2d.md "Convergence"
    python benchmarks/bench_plane2d.py --timing          # 200 x (2 + 6 + 2) elements, 10 modes
    python benchmarks/bench_plane2d.py --assembly        # one vector form vs the scalar forms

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
    print("| core | dofs | assembly wall / CPU (s) | factorisation wall / CPU (s) | eigensolve wall / CPU (s) "
          "| total wall / CPU (s) |")
    print("|---|---|---|---|---|---|")
    for label, G in (("complex G(1 + 0.3i)", 0.2e6 * (1 + 0.3j)), ("real G", 0.2e6)):
        rows = []
        for _ in range(repeats):
            w0, c0 = time.perf_counter(), time.process_time()
            model = Plane2D(length=0.2, width=0.01, layers=sandwich(20e-3, G=G), support="simply-supported",
                            n_elements=200, layer_elements=(2, 6, 2))
            solve_modes(model, 10)
            t = model.timings
            rows.append((t["assembly_s"], t["assembly_cpu_s"], t["factorisation_s"], t["factorisation_cpu_s"],
                         t["eigensolve_s"], t["eigensolve_cpu_s"], time.perf_counter() - w0, time.process_time() - c0))
        r = min(rows, key=lambda r: r[6])
        print(f"| {label} | {model.n} | " + " | ".join(f"{r[i]:.2f} / {r[i + 1]:.2f}" for i in (0, 2, 4, 6)) + " |")


def assembly() -> None:
    """The stiffness of one layer as one vector form (sym_grad) against the three scalar forms that
    Plane2D assembles, same mesh, same run (process CPU seconds), and that both give one matrix."""
    import scipy.sparse as sp
    from skfem import Basis, BilinearForm, ElementQuad2, ElementVector, MeshQuad, asm
    from skfem.helpers import ddot, sym_grad, trace

    from beamdamp.plane2d.model import _dxdx, _dxdz, _dzdz

    mesh = MeshQuad.init_tensor(np.linspace(0, 0.2, 201), np.linspace(0, 0.022, 11))
    a = 2 * 0.45 / (1 - 0.45)

    @BilinearForm
    def vector_form(u, v, w):
        return 2 * ddot(sym_grad(u), sym_grad(v)) + a * trace(sym_grad(u)) * trace(sym_grad(v))

    c0 = time.process_time()
    vb = Basis(mesh, ElementVector(ElementQuad2()), intorder=4)
    K_vec = asm(vector_form, vb)
    c1 = time.process_time()
    sb = Basis(mesh, ElementQuad2(), intorder=4)
    g = np.ones((sb.nelems, sb.X.shape[1]))
    Sxx, Szz, Sxz = asm(_dxdx, sb, g=g), asm(_dzdz, sb, g=g), asm(_dxdz, sb, g=g)
    K = sp.bmat([[(a + 2) * Sxx + Szz, a * Sxz.T + Sxz], [a * Sxz + Sxz.T, Sxx + (a + 2) * Szz]], format="csr")
    c2 = time.process_time()
    # the vector basis interleaves (u, w) per node; the scalar blocks are [u | w]
    order = np.concatenate(vb.split_indices())
    diff = abs(K_vec[order][:, order] - K).max() / abs(K).max()
    print(f"200 x 10 Quad2, one layer: vector form {c1 - c0:.2f} s CPU, scalar forms {c2 - c1:.2f} s CPU "
          f"(ratio {(c1 - c0) / (c2 - c1):.1f}); matrices differ by {diff:.1e} (relative)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--convergence", action="store_true")
    parser.add_argument("--timing", action="store_true")
    parser.add_argument("--assembly", action="store_true")
    args = parser.parse_args()
    if args.convergence:
        convergence()
    if args.assembly:
        assembly()
    if args.timing or not (args.convergence or args.assembly):
        timing()
