"""Validity map of the 1D layerwise model: beam1d against the exact plane-stress strip.

    python benchmarks/validity_beam1d.py            # beamdamp/plane2d/validity_map.json, table (stdout),
                                                    # docs/figures/plane2d_validity_map.png
    python benchmarks/validity_beam1d.py --hf 0.005 # one face thickness only
    python benchmarks/validity_beam1d.py --resume   # keep the points the map file already has
    python benchmarks/validity_beam1d.py --holdout [--resume]   # the held-out points instead:
                                                    # beamdamp/plane2d/validity_holdout.json

Simply supported three-layer sandwich (``beamdamp.plane2d.validity.MAP_SETTINGS``): aluminium faces
h_f (E_f = 70 GPa, nu = 0.33, 2700 kg/m^3), L = 0.2 m, viscoelastic core G_c (1 + 0.3 i), density
1000 kg/m^3. Varied: h_c/L, G_c/E_f, nu_c, h_f/L. For flexural modes n = 1..4 (the lowest root of
wavenumber n pi/L of ``beamdamp.plane2d.exact.strip_modes``; the 1D model's n-th bending mode): the
relative errors f_1D/f - 1 and eta_1D/eta - 1 of ``beamdamp.plane2d.validity.map_point``
(docs/plane2d.md, "Validity map of beam1d"). The map file records the command, the commit and the
date of each run that computed its points; ``fidelity = "auto"`` reads it (``load_map``).

``--holdout``: the same errors at random points that the grid does not hold (``HOLDOUT_SETS``:
per set a seed and a count; log-uniform in h_c/L, G_c/E_f, h_f/L over the map's range, nu_c
uniform), written to ``validity_holdout.json``; they fix the factor by which the map's reading
may be low (``ValidityMap.margin``) and test that bound (tests/plane2d/test_validity_map.py).
"""

from __future__ import annotations

import argparse
import datetime
import itertools
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from beamdamp.plane2d.validity import (HOLDOUT_FILE, HOLDOUT_FORMAT, MAP_AXES, MAP_FILE, MAP_FORMAT, MAP_SETTINGS,
                                       load_map, map_point)

H_RATIOS = (0.0025, 0.005, 0.01, 0.02, 0.04, 0.063, 0.1)
G_RATIOS = (1e-6, 3e-6, 1e-5, 3e-5, 1e-4)
NUS = (0.3, 0.49)
HF_RATIOS = (0.0025, 0.0035, 0.005, 0.007, 0.01)
HOLDOUT_SETS = {"seed1": (1, 40), "seed2": (2, 40)}      # name: (seed, points)
ROOT = Path(__file__).resolve().parents[1]


def _commit() -> tuple[str, bool]:
    def git(*args):
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    # dirty: uncommitted changes to the code (docs edited alongside do not change the numbers)
    return git("rev-parse", "HEAD"), bool(git("status", "--porcelain", "--untracked-files=no", "--",
                                              "beamdamp", "constitutive", "benchmarks"))


def _key(row) -> tuple:
    return tuple(round(float(row[n]), 12) for n in MAP_AXES)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hf", type=float, nargs="+", default=list(HF_RATIOS), help="h_f/L values")
    parser.add_argument("--resume", action="store_true", help="keep the points already in the map file")
    parser.add_argument("--holdout", action="store_true", help="the held-out random points (validity_holdout.json)")
    parser.add_argument("--out", type=Path, default=None, help="default: the map file (or the holdout file)")
    args = parser.parse_args(argv)
    commit, dirty = _commit()
    run = {"command": "python benchmarks/validity_beam1d.py " + " ".join(sys.argv[1:] if argv is None else argv),
           "commit": commit, "dirty": dirty, "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}
    if args.holdout:
        return _holdout(args.out or HOLDOUT_FILE, args.resume, run)
    args.out = args.out or MAP_FILE
    axes = {"h_c/L": list(H_RATIOS), "G_c/E_f": list(G_RATIOS), "nu_c": list(NUS), "h_f/L": sorted(args.hf)}
    known, runs = {}, []
    if args.resume and args.out.is_file():
        old = json.loads(args.out.read_text())
        if old.get("format") == MAP_FORMAT and old.get("settings") == MAP_SETTINGS:
            known = {_key(r): r for r in old["rows"]}
            runs = old["provenance"]["runs"]
    rows, c0 = [], time.process_time()
    # h_f/L = 0.005 first (the map's middle slice), then the others
    order = sorted(axes["h_f/L"], key=lambda v: abs(np.log(v / 0.005)))
    for hf, h, g, nu in itertools.product(order, axes["h_c/L"], axes["G_c/E_f"], axes["nu_c"]):
        point = {"h_c/L": h, "G_c/E_f": g, "nu_c": nu, "h_f/L": hf}
        if _key(point) in known:
            rows.append(known[_key(point)])
            continue
        rows.append(_row(point))
        print(f"| {h:g} | {g:g} | {nu:g} | {hf:g} | " + ", ".join(f"{100 * v:+.2f}" for v in rows[-1]["frequency_error"])
              + " | " + ", ".join(f"{100 * v:+.1f}" for v in rows[-1]["loss_factor_error"]) + " |", flush=True)
        run["points"] = run.get("points", 0) + 1
        run["cpu_s"] = round(time.process_time() - c0, 1)
        seen = {_key(r) for r in rows}          # an interrupted run keeps the points not yet visited
        _write(args.out, axes, rows + [r for k, r in known.items() if k not in seen], runs + [run])
    _write(args.out, axes, rows, runs + ([run] if run.get("points") else []))
    vmap = load_map(args.out)
    rows.sort(key=_key)
    print("\n| h_c/L | G_c/E_f | nu_c | h_f/L | f error, modes 1-4 (%) | eta error, modes 1-4 (%) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['h_c/L']:g} | {r['G_c/E_f']:g} | {r['nu_c']:g} | {r['h_f/L']:g} | "
              + ", ".join(f"{100 * v:+.2f}" for v in r["frequency_error"]) + " | "
              + ", ".join(f"{100 * v:+.1f}" for v in r["loss_factor_error"]) + " |")
    _figure(vmap)


def _row(point: dict) -> dict:
    err = map_point(*(point[n] for n in MAP_AXES))
    return {**point, "frequency_error": [float(v) for v in err.frequency],
            "loss_factor_error": [float(v) for v in err.loss_factor],
            "exact": [list(m) for m in err.exact], "beam1d": [list(m) for m in err.beam1d]}


def holdout_points(seed: int, n: int) -> list[dict]:
    """``n`` random points of the map's range (log-uniform in h_c/L, G_c/E_f, h_f/L; nu_c uniform)."""
    rng = np.random.default_rng(seed)
    ranges = {"h_c/L": H_RATIOS, "G_c/E_f": G_RATIOS, "nu_c": NUS, "h_f/L": HF_RATIOS}
    points = []
    for _ in range(n):
        p = {}
        for name in MAP_AXES:
            lo, hi = min(ranges[name]), max(ranges[name])
            p[name] = float(rng.uniform(lo, hi) if name == "nu_c" else 10 ** rng.uniform(np.log10(lo), np.log10(hi)))
        points.append(p)
    return points


def _holdout(path: Path, resume: bool, run: dict) -> None:
    known, runs = {}, []
    if resume and path.is_file():
        old = json.loads(path.read_text())
        if old.get("format") == HOLDOUT_FORMAT and old.get("settings") == MAP_SETTINGS:
            known = {_key(r): r for rows in old["sets"].values() for r in rows["rows"]}
            runs = old["provenance"]["runs"]
    sets, c0 = {name: {"seed": seed, "rows": []} for name, (seed, _) in HOLDOUT_SETS.items()}, time.process_time()
    for name, (seed, n) in HOLDOUT_SETS.items():
        for point in holdout_points(seed, n):
            if _key(point) in known:
                sets[name]["rows"].append(known[_key(point)])
                continue
            row = _row(point)
            sets[name]["rows"].append(row)
            print(f"| {name} | " + " | ".join(f"{point[k]:.4g}" for k in MAP_AXES) + " | "
                  + ", ".join(f"{100 * v:+.2f}" for v in row["loss_factor_error"]) + " |", flush=True)
            run["points"] = run.get("points", 0) + 1
            run["cpu_s"] = round(time.process_time() - c0, 1)
            _write_holdout(path, sets, runs + [run])
    _write_holdout(path, sets, runs + ([run] if run.get("points") else []))


def _write_holdout(path: Path, sets: dict, runs: list) -> None:
    from constitutive.files import write_atomic

    data = {"format": HOLDOUT_FORMAT, "provenance": {"runs": runs}, "settings": MAP_SETTINGS,
            "quantities": "as the map's rows, at random points (benchmarks/validity_beam1d.py holdout_points) "
                          "that neither build nor tune the map",
            "sets": sets}
    write_atomic(path, json.dumps(data, indent=1) + "\n")


def _write(path: Path, axes, rows, runs) -> None:
    from constitutive.files import write_atomic

    data = {"format": MAP_FORMAT, "provenance": {"runs": runs}, "settings": MAP_SETTINGS, "axes": axes,
            "quantities": "relative errors of beam1d against the exact strip, f_1D/f - 1 and eta_1D/eta - 1, "
                          "flexural modes 1..modes; exact and beam1d: (f Hz, eta) per mode",
            "rows": rows}
    write_atomic(path, json.dumps(data, indent=1) + "\n")


def _figure(vmap) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = vmap.axes
    hf = int(np.argmin(np.abs(a["h_f/L"] - 0.005)))
    G = a["G_c/E_f"]
    cols = [j for j in range(G.size) if j % 2 == 0]            # every other G_c/E_f
    fig, axes = plt.subplots(2, len(cols), figsize=(4 * len(cols), 6.5), sharex=True, sharey="row")
    for col, jg in enumerate(cols):
        for row, (label, table) in enumerate((("|f error| (%)", vmap.frequency), ("|eta error| (%)", vmap.loss_factor))):
            ax = axes[row, col]
            for jn, (nu, style) in enumerate(zip(a["nu_c"], ("-", "--", ":"))):
                for n, color in zip(range(vmap.n_modes), ("C0", "C1", "C2", "C3")):
                    y = np.maximum(100 * np.abs(table[:, jg, jn, hf, n]), 1e-4)
                    ax.loglog(a["h_c/L"], y, style, marker="o", ms=3, color=color,
                              label=f"mode {n + 1}, nu_c = {nu:g}")
            ax.axhline(2.0, color="k", ls=":", lw=0.8)
            ax.grid(True, which="both", alpha=0.3)
            if row == 0:
                ax.set_title(f"G_c/E_f = {G[jg]:g}, h_f/L = {a['h_f/L'][hf]:g}")
            else:
                ax.set_xlabel("h_c / L")
            if col == 0:
                ax.set_ylabel(f"beam1d vs exact: {label}")
    axes[0, 0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    out = ROOT / "docs" / "figures" / "plane2d_validity_map.png"
    fig.savefig(out, dpi=120)
    print(f"\nfigure: {out.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
