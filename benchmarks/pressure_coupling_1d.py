"""Effect of the pressure coupling of the granular core on eta(A) and f(A) in the 1D model.

The example cantilever (examples/granular_cantilever.toml), equivalent-linear modes 1-2 at tip
amplitudes 1e-5 ... 1e-3 m (and 2e-3 m), uncoupled against coupled with the effective-medium bulk
modulus, narrow beam (plane = "stress", default) and wide plate ("strain"); the thickness mean's
convergence in its Gauss points at 1 mm. Writes a markdown table to stdout, the numbers to
docs/granular-core/pressure_coupling.json and the figure docs/figures/pressure_coupling_1d.png.

    python benchmarks/pressure_coupling_1d.py [--elements 40] [--out docs]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
AMPLITUDES = [1e-5, 2e-5, 5e-5, 1e-4, 2e-4, 5e-4, 1e-3, 2e-3]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, default=40)
    ap.add_argument("--out", default=str(ROOT / "docs"))
    ap.add_argument("--plot-only", action="store_true", help="redraw the figure from the stored numbers")
    args = ap.parse_args(argv)
    if args.plot_only:
        out = Path(args.out)
        return plot(json.loads((out / "granular-core" / "pressure_coupling.json").read_text()), out / "figures")

    import tomllib

    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves
    from beamdamp.nonlinear.pressure_coupling import PressureCoupling
    from beamdamp.scene import build_beam1d, scene_from_dict

    data = tomllib.loads((ROOT / "examples" / "granular_cantilever.toml").read_text())
    data["model"]["elements"] = args.elements
    scene = scene_from_dict(data, base_dir=ROOT / "examples")
    law = scene.core.law
    K = scene.core.params["prediction"]["K_EMT"]
    core = CoreBeam(build_beam1d(scene), law)
    runs, cost = {}, {}
    variants = {"uncoupled": None,
                "coupled, narrow (plane = stress)": PressureCoupling(K, "K_EMT", "stress"),
                "coupled, wide (plane = strain)": PressureCoupling(K, "K_EMT", "strain")}
    for name, coupling in variants.items():
        t0 = time.perf_counter()
        runs[name] = amplitude_curves(core, AMPLITUDES, modes=[1, 2],
                                      modulus=None if coupling is None else coupling.modulus(core))
        cost[name] = time.perf_counter() - t0
    conv = {}
    for n, panels in ((3, 16), (2, 16), (6, 16), (3, 64)):
        r = amplitude_curves(core, [1e-3], modes=[1, 2], modulus=PressureCoupling(
            K, "K_EMT", "stress", n, panels).modulus(core))
        conv[f"{n} points, {panels} panels"] = [(m[0]["frequency_hz"], m[0]["loss_factor"]) for m in r]

    base = runs["uncoupled"]
    print(f"law: G_T = {law.G_T:.4g} Pa, mu_D P = {law.threshold:.4g} Pa, K_EMT = {K:.4g} Pa, "
          f"K_1 narrow = {variants['coupled, narrow (plane = stress)'].K_1(law.G_T):.4g} Pa; "
          f"{args.elements} elements")
    print("\n| mode | tip A (m) | f uncoupled (Hz) | eta uncoupled | dp_max/P, narrow | f change, narrow | "
          "eta change, narrow | dp_max/P, wide | f change, wide | eta change, wide |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    rows = []
    for i, mode in enumerate((1, 2)):
        for k, A in enumerate(AMPLITUDES):
            b = base[i][k]
            n = runs["coupled, narrow (plane = stress)"][i][k]
            w = runs["coupled, wide (plane = strain)"][i][k]
            row = {"mode": mode, "amplitude": A, "f": b["frequency_hz"], "eta": b["loss_factor"],
                   "narrow": {"dp_over_P": n["pressure_amplitude_max"] / law.P, "f": n["frequency_hz"], "eta": n["loss_factor"]},
                   "wide": {"dp_over_P": w["pressure_amplitude_max"] / law.P, "f": w["frequency_hz"], "eta": w["loss_factor"]}}
            rows.append(row)
            print(f"| {mode} | {A:.0e} | {b['frequency_hz']:.3f} | {b['loss_factor']:.4f} | "
                  f"{row['narrow']['dp_over_P']:.2f} | {n['frequency_hz'] / b['frequency_hz'] - 1:+.2%} | "
                  f"{n['loss_factor'] / b['loss_factor'] - 1:+.1%} | {row['wide']['dp_over_P']:.2f} | "
                  f"{w['frequency_hz'] / b['frequency_hz'] - 1:+.2%} | {w['loss_factor'] / b['loss_factor'] - 1:+.1%} |")
    print("\nthickness points and loop panels (narrow, 1 mm): " + ", ".join(
        f"{n}: " + "; ".join(f"mode {j + 1} f {f:.5f} eta {e:.6f}" for j, (f, e) in enumerate(v)) for n, v in conv.items()))
    print("cost (s, this run, 2 modes x {} amplitudes): ".format(len(AMPLITUDES))
          + ", ".join(f"{k}: {v:.1f}" for k, v in cost.items()))

    out = Path(args.out)
    (out / "granular-core").mkdir(parents=True, exist_ok=True)
    (out / "granular-core" / "pressure_coupling.json").write_text(json.dumps(
        {"command": "python benchmarks/pressure_coupling_1d.py", "elements": args.elements, "K_EMT": K,
         "rows": rows, "thickness_points": conv, "cost_s": cost}, indent=1))

    plot(json.loads((out / "granular-core" / "pressure_coupling.json").read_text()), out / "figures")


def plot(data: dict, folder: Path) -> Path:
    """eta(A) of the uncoupled model and the relative change of eta with the coupling (both laterals)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for mode, color in ((1, "C0"), (2, "C1")):
        rows = [r for r in data["rows"] if r["mode"] == mode]
        A = [r["amplitude"] for r in rows]
        ax[0].semilogx(A, [r["eta"] for r in rows], "-", color=color, label=f"mode {mode}, uncoupled")
        for side, style in (("narrow", "--"), ("wide", ":")):
            ax[0].semilogx(A, [r[side]["eta"] for r in rows], style, color=color, label=f"mode {mode}, coupled, {side}")
            ax[1].semilogx(A, [100 * (r[side]["eta"] / r["eta"] - 1) for r in rows], style + "o", color=color, ms=3,
                           label=f"mode {mode}, {side} ({'plane = stress' if side == 'narrow' else 'plane = strain'})")
    ax[0].set_xlabel("tip amplitude (m)")
    ax[0].set_ylabel("loss factor")
    ax[0].legend(fontsize=7)
    ax[1].axhline(0.0, color="k", lw=0.5)
    ax[1].set_xlabel("tip amplitude (m)")
    ax[1].set_ylabel("eta coupled / eta uncoupled - 1 (%)")
    ax[1].legend(fontsize=7)
    fig.suptitle("granular cantilever: pressure coupling of the core (equivalent-linear, K = K_EMT)")
    fig.tight_layout()
    folder.mkdir(parents=True, exist_ok=True)
    fig.savefig(folder / "pressure_coupling_1d.png", dpi=110)
    return folder / "pressure_coupling_1d.png"


if __name__ == "__main__":
    main()
