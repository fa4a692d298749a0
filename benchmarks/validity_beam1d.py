"""Validity map of the 1D layerwise model: beam1d against the exact plane-stress strip.

    python benchmarks/validity_beam1d.py            # table (stdout) + docs/figures/plane2d_validity_map.png

Simply supported three-layer sandwich, aluminium faces h_f = 1 mm (E_f = 70 GPa, nu = 0.33,
2700 kg/m^3), L = 0.2 m, viscoelastic core G_c (1 + 0.3 i), density 1000 kg/m^3. Varied: h_c/L,
G_c/E_f, nu_c. For flexural modes n = 1..4 (the lowest root of wavenumber n pi/L of
``beamdamp.plane2d.exact.strip_modes``; the 1D model's n-th bending mode): the relative errors
f_1D/f - 1 and eta_1D/eta - 1 of ``beamdamp.plane2d.validity.beam1d_errors`` (docs/plane2d.md,
"Validity map of beam1d").
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

from beamdamp.plane2d.exact import Layer
from beamdamp.plane2d.validity import beam1d_errors

E_F, NU_F, RHO_F, H_F, L, ETA, RHO_C = 70e9, 0.33, 2700.0, 1e-3, 0.2, 0.3, 1000.0
H_RATIOS = (0.0025, 0.01, 0.04, 0.1)
G_RATIOS = (1e-6, 1e-5, 1e-4)
NUS = (0.3, 0.45)
N_FLEX = 4


def errors(h_ratio: float, g_ratio: float, nu_c: float) -> tuple[np.ndarray, np.ndarray]:
    face = Layer.from_E(H_F, E=E_F, nu=NU_F, density=RHO_F)
    core = Layer(h_ratio * L, g_ratio * E_F * (1 + 1j * ETA), nu_c, RHO_C)
    err = beam1d_errors([face, core, face], L, N_FLEX)
    return err.frequency, err.loss_factor


def main() -> None:
    rows = {}
    print("| h_c/L | G_c/E_f | nu_c | f error, modes 1-4 (%) | eta error, modes 1-4 (%) |")
    print("|---|---|---|---|---|")
    for h, g, nu in itertools.product(H_RATIOS, G_RATIOS, NUS):
        df, de = errors(h, g, nu)
        rows[h, g, nu] = (df, de)
        print(f"| {h:g} | {g:g} | {nu:g} | " + ", ".join(f"{100 * v:+.2f}" for v in df) + " | "
              + ", ".join(f"{100 * v:+.1f}" for v in de) + " |", flush=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(G_RATIOS), figsize=(12, 6.5), sharex=True, sharey="row")
    for col, g in enumerate(G_RATIOS):
        for row, label in enumerate(("|f error| (%)", "|eta error| (%)")):
            ax = axes[row, col]
            for nu, style in zip(NUS, ("-", "--")):
                for n, color in zip(range(N_FLEX), ("C0", "C1", "C2", "C3")):
                    y = [max(100 * abs(rows[h, g, nu][row][n]), 1e-4) for h in H_RATIOS]
                    ax.loglog(H_RATIOS, y, style, marker="o", ms=3, color=color,
                              label=f"mode {n + 1}, nu_c = {nu:g}")
            ax.axhline(2.0, color="k", ls=":", lw=0.8)
            ax.grid(True, which="both", alpha=0.3)
            if row == 0:
                ax.set_title(f"G_c/E_f = {g:g}")
            else:
                ax.set_xlabel("h_c / L")
            if col == 0:
                ax.set_ylabel(f"beam1d vs exact: {label}")
    axes[0, 0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    out = Path(__file__).resolve().parents[1] / "docs" / "figures" / "plane2d_validity_map.png"
    fig.savefig(out, dpi=120)
    print(f"\nfigure: {out.relative_to(out.parents[2])}")


if __name__ == "__main__":
    main()
