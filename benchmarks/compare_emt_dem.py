"""The example cantilever's loss factor versus amplitude with the core law from the effective-medium
theory (``calibration = "emt"``, instant) and from a DEM campaign (a ``beamdamp material from-grains``
material.toml), side by side: the trade between minutes of DEM and the difference in eta.

    python benchmarks/compare_emt_dem.py MATERIAL.toml [--campaign-s SECONDS] [-o docs/figures/emt-vs-dem-cantilever.png]

Both scenes are examples/granular_cantilever.toml with the grains of the campaign (mu_p from the
material's provenance spec); the DEM one reads MATERIAL.toml through ``model = "file"``. Prints a table
per mode (amplitude, core strain, eta and f for each, relative difference, whether the DEM law is
inside its calibrated strain range) and the wall time of each analysis.
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def scenes(material: Path) -> tuple[dict, dict, dict]:
    """(emt scene, dem scene, campaign spec) as dicts of TOML tables."""
    base = tomllib.loads((ROOT / "examples" / "granular_cantilever.toml").read_text())
    document = tomllib.loads(material.read_text())
    spec = json.loads(document["provenance"]["spec"])
    grains = spec["grains"]
    emt = copy.deepcopy(base)
    core = emt["materials"]["glass-beads"]
    core.update(E_p=grains["E"], nu_p=grains["nu"], mu_p=grains["mu"], rho_p=grains["rho"], P=spec["state"]["pressure"][0])
    dem = copy.deepcopy(base)
    dem["materials"]["glass-beads"] = {"model": "file", "file": str(material.resolve())}
    for scene in (emt, dem):
        scene["output"] = {"vtk": False, "plots": False}
    return emt, dem, spec


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("material", type=Path, help="material.toml written by beamdamp material from-grains")
    parser.add_argument("--campaign-s", type=float, help="wall time of the campaign that wrote it (for the trade line)")
    parser.add_argument("-o", "--output", type=Path, help="figure to write (PNG)")
    args = parser.parse_args(argv)
    import beamdamp

    emt_scene, dem_scene, spec = scenes(args.material)
    results = {}
    for name, scene in (("emt", emt_scene), ("dem", dem_scene)):
        t0 = time.perf_counter()
        results[name] = beamdamp.run(scene)
        results[name]["wall_s"] = time.perf_counter() - t0
    validity = results["dem"]["core_material"]["validity"]
    print(f"grains: {spec['grains']}, P = {spec['state']['pressure'][0]:g} Pa; DEM law valid for gamma_m "
          f"{validity['gamma_min']:g}..{validity['gamma_max']:g}")
    for k, (me, md) in enumerate(zip(results["emt"]["modes"], results["dem"]["modes"]), 1):
        print(f"mode {k}: amplitude m | gamma emt  eta emt  f emt Hz | gamma dem  eta dem  f dem Hz | eta emt/dem-1 | in range")
        for ce, cd in zip(me["curve"], md["curve"]):
            inside = validity["gamma_min"] <= cd["gamma_max"] <= validity["gamma_max"]
            print(f"  {ce['amplitude']:9.3g} | {ce['gamma_max']:9.3g} {ce['loss_factor']:8.4f} {ce['frequency_hz']:9.4g} | "
                  f"{cd['gamma_max']:9.3g} {cd['loss_factor']:8.4f} {cd['frequency_hz']:9.4g} | "
                  f"{ce['loss_factor'] / cd['loss_factor'] - 1:+13.0%} | {'yes' if inside else 'no'}")
    trade = f"analysis wall time: emt {results['emt']['wall_s']:.1f} s, dem-law {results['dem']['wall_s']:.1f} s"
    if args.campaign_s:
        trade += f"; the campaign: {args.campaign_s / 60:.1f} min"
    print(trade)
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 4))
        for k, (me, md) in enumerate(zip(results["emt"]["modes"], results["dem"]["modes"])):
            a = [c["amplitude"] for c in me["curve"]]
            axes[0].loglog(a, [c["loss_factor"] for c in me["curve"]], "--", color=f"C{k}", label=f"mode {k + 1} emt")
            axes[0].loglog(a, [c["loss_factor"] for c in md["curve"]], "-o", ms=3, color=f"C{k}", label=f"mode {k + 1} dem")
            axes[1].semilogx(a, [c["frequency_hz"] for c in me["curve"]], "--", color=f"C{k}")
            axes[1].semilogx(a, [c["frequency_hz"] for c in md["curve"]], "-o", ms=3, color=f"C{k}")
            inside = [c["amplitude"] for c in md["curve"] if validity["gamma_min"] <= c["gamma_max"] <= validity["gamma_max"]]
            if inside and k == 0:
                axes[0].axvspan(min(inside), max(inside), color="0.9", zorder=0, label="mode 1: DEM law in range")
        axes[0].set(xlabel="tip amplitude (m)", ylabel="loss factor", title="eta: effective medium (--) vs DEM (o)")
        axes[1].set(xlabel="tip amplitude (m)", ylabel="frequency (Hz)", title="frequency")
        axes[0].legend(fontsize=7)
        for ax in axes:
            ax.grid(True, which="both", alpha=0.3)
        fig.suptitle(f"glass beads at {spec['state']['pressure'][0] / 1e3:g} kPa, mu_p {spec['grains']['mu']:g}: {trade}",
                     fontsize=8)
        fig.tight_layout()
        args.output.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.output, dpi=120)
        print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
