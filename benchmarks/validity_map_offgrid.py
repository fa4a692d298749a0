"""The validity map between its grid points: beam1d's directly measured errors against the map's interpolation.

    python benchmarks/validity_map_offgrid.py [--seed 0] [--points 16]

At the four off-grid points of docs/plane2d.md ("Between grid points") and ``--points`` random ones
(each coordinate 30-70 % of the way across a random grid cell, in log h_c/L, log G_c/E_f, log h_f/L;
nu_c uniform in [0.3, 0.49]), ``map_point`` (beam1d against the exact strip) is compared with
``load_map().expected`` (its reading: log x, x = |error|/(1 - |error|), linear in the log
parameters) and, as the alternative measured, a monotone cubic (PCHIP) of log |error| along
log h_c/L, log G_c/E_f and log h_f/L, linear in nu_c. Prints, for every |eta error| above 1 %,
both readings against the direct value, and the ratios' minimum, median and maximum. These points
chose the reading; the margin that makes it a bound is measured on other points
(``validity_holdout.json``).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import PchipInterpolator

from beamdamp.plane2d.validity import _FLOOR, load_map, map_point

DOC_POINTS = [(0.1, 2.9e-6, 0.45, 0.005), (0.02, 5e-6, 0.4, 0.004), (0.005, 2e-6, 0.45, 0.005),
              (0.06, 2e-5, 0.35, 0.003)]


def pchip_reading(vmap, point, mode: int) -> float:
    """|eta error| at ``point`` by tensor-product PCHIP in the logs (nu_c linear)."""
    coords = [np.log10(vmap.axes["h_c/L"]), np.log10(vmap.axes["G_c/E_f"]), vmap.axes["nu_c"],
              np.log10(vmap.axes["h_f/L"])]
    x = [np.log10(point[0]), np.log10(point[1]), point[2], np.log10(point[3])]
    v = np.log10(np.maximum(np.abs(vmap.loss_factor[..., mode - 1]), _FLOOR))
    for j in range(4):              # one axis at a time: each step removes the leading axis
        if j != 2 and coords[j].size > 2:
            v = PchipInterpolator(coords[j], v, axis=0)(x[j])
        else:
            v = np.apply_along_axis(lambda y: np.interp(x[j], coords[j], y), 0, v)
    return float(10**v)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--points", type=int, default=16)
    args = parser.parse_args(argv)
    vmap = load_map()
    rng = np.random.default_rng(args.seed)

    def inside(name):
        g = np.log10(vmap.axes[name])
        i = rng.integers(0, g.size - 1)
        return float(10 ** (g[i] + rng.uniform(0.3, 0.7) * (g[i + 1] - g[i])))

    points = DOC_POINTS + [(inside("h_c/L"), inside("G_c/E_f"), float(rng.uniform(0.3, 0.49)), inside("h_f/L"))
                           for _ in range(args.points)]
    ratios = []
    print("| h_c/L | G_c/E_f | nu_c | h_f/L | mode | direct (%) | map, linear (%) | PCHIP (%) |")
    print("|---|---|---|---|---|---|---|---|")
    for p in points:
        err = map_point(*p)
        for n in range(1, vmap.n_modes + 1):
            direct = abs(err.loss_factor[n - 1])
            if direct <= 0.01:
                continue
            linear, cubic = vmap.expected(*p, mode=n)["loss_factor"], pchip_reading(vmap, p, n)
            ratios.append((linear / direct, cubic / direct))
            print(f"| {p[0]:.4g} | {p[1]:.3g} | {p[2]:.3g} | {p[3]:.4g} | {n} | {100 * direct:.2f} | "
                  f"{100 * linear:.2f} ({linear / direct - 1:+.0%}) | {100 * cubic:.2f} ({cubic / direct - 1:+.0%}) |",
                  flush=True)
    r = np.array(ratios)
    for j, name in enumerate(("linear", "PCHIP")):
        print(f"{name}: reading/direct over {len(r)} errors > 1 %: min {r[:, j].min():.3f}, "
              f"median {np.median(r[:, j]):.3f}, max {r[:, j].max():.3f}")


if __name__ == "__main__":
    main()
