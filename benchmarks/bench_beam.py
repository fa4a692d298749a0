"""Benchmarks of the 1D sandwich-beam solver (figures in docs/beam.md and docs/validation-beam.md).

    python benchmarks/bench_beam.py --timing        # targets: modal 200 el / 10 modes < 1 s,
                                                    # FRF 1000 frequencies < 5 s; scaling table
    python benchmarks/bench_beam.py --convergence   # docs/figures/beam_convergence.png + orders
    python benchmarks/bench_beam.py --rao           # Rao (1978) geometry, all supports, converged
    python benchmarks/bench_beam.py --validation    # simply supported sandwich vs the exact solution
    python benchmarks/bench_beam.py --build /work/wt/baseline /work/wt/base6   # build time vs other trees

``--build TREE ...``: CPU time (``time.process_time``) of ``Beam1D(...).M_transverse`` for the examples' beams and a
fine mesh, this tree against each TREE (a checkout whose ``beamdamp.beam1d.Beam1D`` takes the same
arguments), in subprocesses that alternate between the trees round by round; per process the median
of a few builds after one warm-up, over rounds the median of those, printed as ratios to the first
TREE.

Timings are wall-clock medians of a few repetitions on the machine at hand, printed next to a
dense-matrix baseline measured in the same run (scipy.linalg on the same matrices), as ratios, with
the load average (the machine may be shared).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg

from beamdamp.analyses.frf import solve_frf
from beamdamp.analyses.modal import solve_modes
from beamdamp.beam1d import SUPPORTS, Beam1D

ROOT = Path(__file__).resolve().parents[1]
SANDWICH = dict(length=0.3, width=0.02, h_bottom=1e-3, h_core=0.5e-3, h_top=1e-3,
                E_bottom=70e9, E_top=70e9, rho_bottom=2700.0, rho_core=1000.0, rho_top=2700.0)
G_SANDWICH = 1e6 * (1 + 0.5j)
RAO = dict(length=0.1778, width=0.0127, h_bottom=1.524e-3, h_core=0.127e-3, h_top=1.524e-3,
           E_bottom=68.9e9, E_top=68.9e9, rho_bottom=2740.0, rho_core=999.0, rho_top=2740.0)
G_RAO = 0.896e6 * (1 + 1.0j)


def best_of(fun, repeat=3):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fun()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def timing() -> None:
    print(f"load average: {os.getloadavg()}")
    freqs = np.linspace(10.0, 2000.0, 1000)
    beam = Beam1D(support="cantilever", n_elements=200, **SANDWICH)
    t_modal, _ = best_of(lambda: solve_modes(beam, G_SANDWICH, 10))
    t_dense_modal, _ = best_of(lambda: scipy.linalg.eigvals(beam.stiffness(G_SANDWICH).toarray(),
                                                            beam.M.toarray()), repeat=1)
    load, out = beam.point_force(0.3), beam.deflection_operator([0.3])
    t_frf, _ = best_of(lambda: solve_frf(beam, G_SANDWICH, freqs, load, out), repeat=1)
    K, M = beam.stiffness(G_SANDWICH).toarray(), beam.M.toarray()
    t_dense_frf20, _ = best_of(lambda: [np.linalg.solve(K - (2 * np.pi * f) ** 2 * M, load)
                                        for f in freqs[:20]], repeat=1)
    t_dense_frf = 50 * t_dense_frf20
    print("\n| task (200 elements, 1200 dofs, cantilever) | target | time (s) | dense baseline (s) | "
          "baseline / time |")
    print("|---|---|---|---|---|")
    print(f"| complex modal, 10 modes | < 1 s | {t_modal:.3f} | {t_dense_modal:.2f} (all modes) | "
          f"{t_dense_modal / t_modal:.0f} |")
    print(f"| FRF, 1000 frequencies | < 5 s | {t_frf:.2f} | {t_dense_frf:.2f} (50 x 20 solves) | "
          f"{t_dense_frf / t_frf:.1f} |")
    print("\n| elements | dofs | assembly (s) | modal 10 modes (s) | FRF per frequency (ms) |")
    print("|---|---|---|---|---|")
    for n in (25, 50, 100, 200, 400, 800, 1600):
        t_asm, beam = best_of(lambda: Beam1D(support="cantilever", n_elements=n, **SANDWICH), repeat=1)
        t_m, _ = best_of(lambda: solve_modes(beam, G_SANDWICH, 10))
        t_f, _ = best_of(lambda: solve_frf(beam, G_SANDWICH, freqs[:200], beam.point_force(0.3),
                                           beam.deflection_operator([0.3])), repeat=1)
        print(f"| {n} | {beam.n} | {t_asm:.3f} | {t_m:.3f} | {1e3 * t_f / 200:.2f} |")
    print(f"\nload average after: {os.getloadavg()}")


# what a --build child runs under PYTHONPATH=<tree>: only Beam1D's constructor is imported
_BUILD_CHILD = """
import json, statistics, sys, time
import beamdamp.beam1d
from beamdamp.beam1d import Beam1D
cases, repeat = json.loads(sys.argv[1]), int(sys.argv[2])
out = []
for kwargs in cases:
    Beam1D(**kwargs).M_transverse
    times = []
    for _ in range(repeat):
        t = time.process_time()
        Beam1D(**kwargs).M_transverse       # all that a build made eagerly before it was made on demand
        times.append(time.process_time() - t)
    out.append(statistics.median(times))
print(json.dumps({"file": beamdamp.beam1d.__file__, "times": out}))
"""
_BEAM_ARGS = ("length", "width", "h_bottom", "h_core", "h_top", "E_bottom", "E_top", "rho_bottom", "rho_core",
              "rho_top", "support", "n_elements", "rotary_inertia")


def build_cases(fine: tuple[int, ...] = (400, 1600)) -> dict[str, dict]:
    """Beam1D arguments of each beam1d example scene (one per distinct beam) and of the sandwich of
    ss_benchmark.toml as a cantilever on ``fine`` element counts."""
    from beamdamp.scene import MODELS, load_scene

    cases = {}
    for path in sorted((ROOT / "examples").glob("*.toml")):
        try:
            scene = load_scene(path)
        except ValueError:          # campaigns and material files are not scenes
            continue
        if scene.model["kind"] != "beam1d":
            continue
        beam = MODELS["beam1d"].build(scene)
        kwargs = {k: getattr(beam, k) for k in _BEAM_ARGS}
        if kwargs not in cases.values():
            cases[path.stem] = kwargs
    for n in fine:
        cases[f"cantilever, {n} el"] = dict(support="cantilever", n_elements=n, rotary_inertia=False, **SANDWICH)
    return cases


def build_time(trees: list[str], rounds: int = 7, repeat: int = 5) -> None:
    """Median CPU time of building each case's Beam1D in this tree and in ``trees`` (alternating
    subprocesses), as a table of times and ratios to ``trees[0]``."""
    cases = build_cases()
    names, args = list(cases), json.dumps(list(cases.values()))
    labels = ["this tree"] + [str(t) for t in trees]
    paths = [str(ROOT)] + [str(Path(t).resolve()) for t in trees]
    print(f"load average before: {os.getloadavg()}")
    times = {label: [] for label in labels}
    for r in range(rounds):
        order = list(range(len(labels)))
        order = order[r % len(order):] + order[:r % len(order)]      # who goes first rotates
        for i in order:
            # run in the tree: "-c" puts the working directory before PYTHONPATH on sys.path
            env = {**os.environ, "PYTHONPATH": paths[i]}
            out = json.loads(subprocess.run([sys.executable, "-c", _BUILD_CHILD, args, str(repeat)], env=env,
                                            cwd=paths[i], capture_output=True, text=True, check=True).stdout)
            if not out["file"].startswith(paths[i] + os.sep):
                raise RuntimeError(f"{labels[i]}: imported {out['file']}")
            times[labels[i]].append(out["times"])
    print(f"load average after: {os.getloadavg()}  ({rounds} rounds x {repeat} builds per tree and case, "
          "CPU time, median)")
    med = {label: np.median(np.array(t), axis=0) for label, t in times.items()}
    ref = labels[1] if len(labels) > 1 else labels[0]
    head = " | ".join(f"{label} (ms)" for label in labels)
    ratios = " | ".join(f"{label} / {ref}" for label in labels if label != ref)
    print(f"\n| beam | elements | {head} | {ratios} |")
    print("|---|---" + "|---" * (2 * len(labels) - 1) + "|")
    for j, name in enumerate(names):
        cells = " | ".join(f"{1e3 * med[label][j]:.1f}" for label in labels)
        rcells = " | ".join(f"{med[label][j] / med[ref][j]:.2f}" for label in labels if label != ref)
        print(f"| {name} | {cases[name]['n_elements']} | {cells} | {rcells} |")


def convergence() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    meshes = np.array([4, 8, 16, 32, 64, 128])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    print("| support | mode | meshes | order of f | order of eta |")
    print("|---|---|---|---|---|")
    for support in SUPPORTS:
        ref = solve_modes(Beam1D(support=support, n_elements=1024, **SANDWICH), G_SANDWICH, 4)
        err_f, err_eta = [], []
        for n in meshes:
            m = solve_modes(Beam1D(support=support, n_elements=int(n), **SANDWICH), G_SANDWICH, 4)
            err_f.append(np.abs(m.frequency_hz / ref.frequency_hz - 1))
            err_eta.append(np.abs(m.loss_factor / ref.loss_factor - 1))
        err_f, err_eta = np.array(err_f), np.array(err_eta)
        axes[0].loglog(meshes, err_f[:, 3], "o-", label=support)
        axes[1].loglog(meshes, err_eta[:, 3], "o-", label=support)
        # mode 1 reaches the eigen-solver's tolerance (~1e-9) beyond 8 elements
        for mode, n0 in ((0, 4), (3, 16)):
            i = list(meshes).index(n0)
            of = np.log2(err_f[i, mode] / err_f[i + 1, mode])
            oe = np.log2(err_eta[i, mode] / err_eta[i + 1, mode])
            print(f"| {support} | {mode + 1} | {n0} -> {2 * n0} | {of:.2f} | {oe:.2f} |")
    for ax, what in zip(axes, ("frequency", "loss factor")):
        ax.loglog(meshes, 0.3 * (meshes / 4.0) ** -4.0, "k--", label="slope -4")
        ax.set_xlabel("elements")
        ax.set_ylabel(f"relative error of the mode-4 {what}")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle("Mesh convergence, sandwich of examples/ss_benchmark.toml, reference 1024 elements")
    fig.tight_layout()
    out = ROOT / "docs" / "figures" / "beam_convergence.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    print(f"\nwrote {out.relative_to(ROOT)}")


def _oracle():
    import importlib.util

    spec = importlib.util.spec_from_file_location("oracle", ROOT / "tests" / "beam" / "conftest.py")
    oracle = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(oracle)
    return oracle


def rao() -> None:
    exact = _oracle().layerwise_exact_eigenvalue
    faces = {k: v for k, v in RAO.items() if k != "rho_core"}
    print("Rao (1978) geometry: L = 177.8 mm, b = 12.7 mm, faces 1.524 mm (E = 68.9 GPa, "
          "rho = 2740), core 0.127 mm, G* = 0.896 MPa (1 + i)")
    print("\n| support | mode | exact f (Hz), massless core | exact eta | FE 60 el: diff f, eta | "
          "FE 200 el, core rho = 999: f (Hz) | eta |")
    print("|---|---|---|---|---|---|---|")
    for support in SUPPORTS:
        fe0 = solve_modes(Beam1D(support=support, n_elements=60, **{**RAO, "rho_core": 0.0}), G_RAO, 5)
        fe = solve_modes(Beam1D(support=support, n_elements=200, **RAO), G_RAO, 5)
        for i in range(5):
            lam = exact(support, fe0.eigenvalues[i] * (1 + 1e-3), **faces)(G_RAO)
            f, eta = np.sqrt(lam.real) / (2 * np.pi), lam.imag / lam.real
            df, de = fe0.frequency_hz[i] / f - 1, fe0.loss_factor[i] / eta - 1
            print(f"| {support} | {i + 1} | {f:.2f} | {eta:.4f} | {df:.1e}, {de:.1e} | "
                  f"{fe.frequency_hz[i]:.2f} | {fe.loss_factor[i]:.4f} |")


def validation() -> None:
    exact = _oracle().mead_markus_ss_exact
    print("Simply supported sandwich of examples/ss_benchmark.toml, G* = 1 MPa (1 + 0.5 i)")
    print("\n| n | f exact (Hz) | eta exact | f, 20 el: rel. diff | eta, 20 el: rel. diff | "
          "f, 80 el: rel. diff | eta, 80 el: rel. diff |")
    print("|---|---|---|---|---|---|---|")
    res = {}
    for n_el in (20, 80):
        m = solve_modes(Beam1D(support="simply-supported", n_elements=n_el, **SANDWICH), G_SANDWICH, 8)
        idx = [i for i, k in enumerate(m.kind) if k == "bending"][:6]
        res[n_el] = (m.frequency_hz[idx], m.loss_factor[idx])
    for n in range(1, 7):
        lam = exact(n, G_SANDWICH, **SANDWICH)
        f, eta = np.sqrt(lam.real) / (2 * np.pi), lam.imag / lam.real
        cells = []
        for n_el in (20, 80):
            cells += [f"{res[n_el][0][n - 1] / f - 1:.1e}", f"{res[n_el][1][n - 1] / eta - 1:.1e}"]
        print(f"| {n} | {f:.3f} | {eta:.5f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timing", action="store_true")
    parser.add_argument("--convergence", action="store_true")
    parser.add_argument("--rao", action="store_true")
    parser.add_argument("--validation", action="store_true")
    parser.add_argument("--build", nargs="+", metavar="TREE", help="build time against these checkouts")
    parser.add_argument("--rounds", type=int, default=7, help="--build: alternating rounds")
    args = parser.parse_args()
    if args.build:
        build_time(args.build, rounds=args.rounds)
        sys.exit()
    if not (args.timing or args.convergence or args.rao or args.validation):
        args.timing = args.convergence = args.rao = args.validation = True
    if args.timing:
        timing()
    if args.convergence:
        convergence()
    if args.rao:
        rao()
    if args.validation:
        validation()
