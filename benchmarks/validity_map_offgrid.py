"""The validity map between its grid points: beam1d's directly measured errors against the map's interpolation.

    python benchmarks/validity_map_offgrid.py [--seed 0] [--points 16] [--map FILE]
    git show ca8898a:beamdamp/plane2d/validity_map.json > /tmp/map180.json   # the former 180-point map
    python benchmarks/validity_map_offgrid.py --map /tmp/map180.json

At the four off-grid points of docs/plane2d.md ("How the map is read between grid points") and
``--points`` random ones (each coordinate 30-70 % of the way across a random cell of
``TUNING_GRID``, the 180-point grid the reading was chosen on, in log h_c/L, log G_c/E_f,
log h_f/L; nu_c uniform in [0.3, 0.49]), ``map_point`` (beam1d against the exact strip) is
compared with the map's (``--map``, default the committed one) readings: ``expected`` (log x,
x = |error|/(1 - |error|), linear in the log parameters), the former linear log |error|, and a
monotone cubic (PCHIP) of log |error| along log h_c/L, log G_c/E_f and log h_f/L, linear in nu_c.
Prints, for every |eta error| above 1 %, the readings against the direct value, and the ratios'
minimum, median and maximum over the errors above 1 % and above 0.1 %. These points chose the
reading; the margin that makes it a bound is measured on other points (``validity_holdout.json``).
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.interpolate import PchipInterpolator

from scipy.interpolate import RegularGridInterpolator

from beamdamp.plane2d.validity import _FLOOR, load_map, map_point

TUNING_GRID = {"h_c/L": (0.0025, 0.005, 0.01, 0.02, 0.04, 0.1), "G_c/E_f": (1e-6, 3e-6, 1e-5, 3e-5, 1e-4),
               "h_f/L": (0.0025, 0.005, 0.01)}
DOC_POINTS = [(0.1, 2.9e-6, 0.45, 0.005), (0.02, 5e-6, 0.4, 0.004), (0.005, 2e-6, 0.45, 0.005),
              (0.06, 2e-5, 0.35, 0.003)]


def log_linear_reading(vmap, point, mode: int) -> float:
    """|eta error| at ``point`` by linear interpolation of log |error| in the logs (nu_c linear)."""
    coords = [np.log10(vmap.axes["h_c/L"]), np.log10(vmap.axes["G_c/E_f"]), vmap.axes["nu_c"],
              np.log10(vmap.axes["h_f/L"])]
    x = [np.log10(point[0]), np.log10(point[1]), point[2], np.log10(point[3])]
    v = np.log10(np.maximum(np.abs(vmap.loss_factor[..., mode - 1]), _FLOOR))
    return float(10 ** RegularGridInterpolator(coords, v)(x)[0])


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
    parser.add_argument("--map", default=None, help="a validity map file (default: the committed map)")
    args = parser.parse_args(argv)
    vmap = load_map(holdout=None) if args.map is None else load_map(args.map, holdout=None)
    rng = np.random.default_rng(args.seed)

    def inside(name):
        g = np.log10(TUNING_GRID[name])
        i = rng.integers(0, g.size - 1)
        return float(10 ** (g[i] + rng.uniform(0.3, 0.7) * (g[i + 1] - g[i])))

    points = DOC_POINTS + [(inside("h_c/L"), inside("G_c/E_f"), float(rng.uniform(0.3, 0.49)), inside("h_f/L"))
                           for _ in range(args.points)]
    names = ("reading (log x)", "log |error|", "PCHIP")
    rows = []
    print("| h_c/L | G_c/E_f | nu_c | h_f/L | mode | direct (%) | " + " | ".join(f"{n} (%)" for n in names) + " |")
    print("|---|---|---|---|---|---|---|---|---|")
    for p in points:
        err = map_point(*p)
        for n in range(1, vmap.n_modes + 1):
            direct = abs(err.loss_factor[n - 1])
            if direct < 1e-3:
                continue
            readings = (vmap.expected(*p, mode=n)["loss_factor"], log_linear_reading(vmap, p, n),
                        pchip_reading(vmap, p, n))
            rows.append([direct] + [r / direct for r in readings])
            if direct > 0.01:
                print(f"| {p[0]:.4g} | {p[1]:.3g} | {p[2]:.3g} | {p[3]:.4g} | {n} | {100 * direct:.2f} | "
                      + " | ".join(f"{100 * r:.2f} ({r / direct - 1:+.0%})" for r in readings) + " |", flush=True)
    r = np.array(rows)
    for level in (0.01, 1e-3):
        sel = r[r[:, 0] > level] if level == 0.01 else r
        for j, name in enumerate(names):
            v = sel[:, j + 1]
            print(f"{name}: reading/direct over {len(v)} errors {'> 1 %' if level == 0.01 else '>= 0.1 %'}: "
                  f"min {v.min():.3f}, median {np.median(v):.3f}, max {v.max():.3f}")


if __name__ == "__main__":
    main()
