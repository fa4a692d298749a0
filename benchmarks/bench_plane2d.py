"""plane2d: mesh convergence against the exact strip, and the cost of a modal solve.

    python benchmarks/bench_plane2d.py --convergence     # table of docs/plane2d.md "Convergence"
    python benchmarks/bench_plane2d.py --timing          # 200 x (2 + 6 + 2) elements, 10 modes
    python benchmarks/bench_plane2d.py --assembly        # one vector form vs the scalar forms
    python benchmarks/bench_plane2d.py --granular        # equivalent-linear curves, 10 amplitudes x 2 modes

Convergence: simply supported sandwiches (the issue's thick one: aluminium faces 1 mm, core 20 mm,
G = 0.2 MPa (1 + 0.3 i), nu_c = 0.45, rho_c = 1000 kg/m^3, L = 0.2 m; and a thin one, core 2 mm)
against ``beamdamp.plane2d.exact.strip_modes``; the error is the largest over the lowest 10 modes
(every kind), relative, in f and in eta. Timing: assembly, factorisation (one sparse LU of
K - sigma M) and eigensolve (ARPACK iterations), wall and process CPU seconds, complex and real core.
Granular: the example cantilever's core (examples/granular_cantilever.toml: glass beads at 30 kPa,
effective-medium law and K_EMT) on 200 x (2 + 6 + 2) elements, equivalent-linear curves of modes 1-2
at 10 tip amplitudes 1e-6..5e-3 m (``beamdamp.plane2d.granular``), the parts' CPU seconds, the passes
and factorisations, against beam1d (40 elements) on the same scene.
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


def granular(n_elements: int = 200, layer_elements=(2, 6, 2), pressure_coupling: bool = False) -> None:
    from pathlib import Path

    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves
    from beamdamp.plane2d.granular import granular_core
    from beamdamp.scene import MODELS, load_scene

    print(f"load average {' '.join(f'{x:.1f}' for x in os.getloadavg())}, "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    scene = load_scene(Path(__file__).resolve().parents[1] / "examples" / "granular_cantilever.toml")
    A = np.geomspace(1e-6, 5e-3, 10)
    t0, c0 = time.perf_counter(), time.process_time()
    raw = dict(scene.raw)
    raw["model"] = {"kind": "plane2d", "elements": n_elements, "layer_elements": list(layer_elements),
                    "pressure_coupling": pressure_coupling}
    from beamdamp.scene import scene_from_dict

    scene2 = scene_from_dict(raw, base_dir=Path(__file__).resolve().parents[1] / "examples")
    model = MODELS["plane2d"].build(scene2)
    t1, c1 = time.perf_counter(), time.process_time()
    core = granular_core(scene2, model)
    t2, c2 = time.perf_counter(), time.process_time()
    linear = solve_modes(model, 2, G_core=float(scene2.core.law.G_T))
    t3, c3 = time.perf_counter(), time.process_time()
    curves = core.amplitude_curves(A, modes=[1, 2], start=linear)
    t4, c4 = time.perf_counter(), time.process_time()
    beam = MODELS["beam1d"].build(scene)
    one = amplitude_curves(CoreBeam(beam, scene.core.law), A, modes=[1, 2])
    t5, c5 = time.perf_counter(), time.process_time()
    print(f"plane2d {n_elements} x ({' + '.join(map(str, layer_elements))}): {model.n} dofs, {core.w.size} core points, "
          f"pressure_coupling = {pressure_coupling}")
    print("| part | wall (s) | CPU (s) |")
    print("|---|---|---|")
    for name, w, c in (("model (assembly)", t1 - t0, c1 - c0), ("granular core setup (point operators, pattern)",
                                                                  t2 - t1, c2 - c1),
                       ("linear modes (G_T, 2 modes)", t3 - t2, c3 - c2),
                       ("equivalent-linear curves (10 amplitudes x 2 modes)", t4 - t3, c4 - c3),
                       ("total plane2d", t4 - t0, c4 - c0), ("beam1d (40 elements), same curves", t5 - t4, c5 - c4)):
        print(f"| {name} | {w:.2f} | {c:.2f} |")
    print("curve parts (CPU s): " + ", ".join(f"{k[7:-6]} {v:.2f}" for k, v in core.timings.items()
                                             if k.startswith("curves_")))
    passes = sum(r["iterations"] for rows in curves for r in rows)
    facts = sum(r["factorisations"] for rows in curves for r in rows)
    print(f"passes {passes}, factorisations {facts}")
    print("| mode | amplitude (m) | f 2D (Hz) | eta 2D | f 1D (Hz) | eta 1D | f 2D/1D - 1 | eta 2D/1D - 1 | passes |")
    print("|---|---|---|---|---|---|---|---|---|")
    for m, (rows2, rows1) in enumerate(zip(curves, one), start=1):
        for r2, r1 in zip(rows2, rows1):
            print(f"| {m} | {r2['amplitude']:.3g} | {r2['frequency_hz']:.4f} | {r2['loss_factor']:.5f} | "
                  f"{r1['frequency_hz']:.4f} | {r1['loss_factor']:.5f} | "
                  f"{r2['frequency_hz'] / r1['frequency_hz'] - 1:+.2e} | {r2['loss_factor'] / r1['loss_factor'] - 1:+.2e} "
                  f"| {r2['iterations']} |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--convergence", action="store_true")
    parser.add_argument("--timing", action="store_true")
    parser.add_argument("--assembly", action="store_true")
    parser.add_argument("--granular", action="store_true")
    parser.add_argument("--elements", type=int, default=200, help="--granular: elements along x")
    parser.add_argument("--layer-elements", default="2,6,2", help="--granular: elements through the layers")
    parser.add_argument("--pressure-coupling", action="store_true", help="--granular: p = P0 - K tr eps")
    args = parser.parse_args()
    if args.granular:
        granular(args.elements, tuple(int(n) for n in args.layer_elements.split(",")), args.pressure_coupling)
    if args.convergence:
        convergence()
    if args.assembly:
        assembly()
    if args.timing or not (args.convergence or args.assembly or args.granular):
        timing()
