"""Does a packing remember its largest strain amplitude? DEM amplitude sequences on one packing
against fresh packings, and against the memory rule of the fitted masing-split law.

    python benchmarks/mullins_memory.py CAMPAIGN -o OUT [--seeds 0 1 2] [--sequence 1e-3 1e-4 1e-5] [--json r.json]

CAMPAIGN is an OUTDIR of ``beamdamp material from-grains`` (its runs/ and preparations/, and its
material.toml when the fit chose masing-split). For each seed the preparation's relaxed grains
(``preparations/p<P>_seed<s>/prepared.npz``) are sheared at each amplitude of ``--sequence`` in
turn, each run starting from the last one's ``sheared.npz`` (the grains after its last cycle), with
the campaign case's own inputs (cycles, inertial number, shear control). Printed per amplitude of
the sequence: G_secant and eta after the larger amplitudes, the fresh packings' (the campaign's
runs of the same seeds, which started from prepared.npz), their ratio, and the law's ratio: the
masing-split law keeps the parallel branch at G_E(A), A = the largest |gamma| so far (a secant,
Mullins-type memory), while its Iwan part follows the Masing rules (no memory of a closed loop).
A DEM ratio near 1 says the packing recovers; the law's ratio is what a beam's free decay assumes.
Each run folder is kept under OUT (resumable: a finished run is read back, not rerun).
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from constitutive.masing import MasingLaw  # noqa: E402
from dem.protocol import ShearInputs, resume_shear, run_shear  # noqa: E402
from dem.runfolder import read_run  # noqa: E402


def _case_inputs(campaign: Path, seed: int, gamma_m: float) -> dict:
    """The campaign case's ShearInputs fields at (seed, gamma_m), read from its run.json."""
    for run in sorted((campaign / "runs").glob(f"*_seed{seed}_gm*/run.json")):
        inputs = json.loads(run.read_text())["inputs"]
        if np.isclose(inputs["gamma_m"], gamma_m, rtol=1e-9):
            return inputs
    raise SystemExit(f"mullins_memory: no finished case seed {seed}, gamma_m {gamma_m:g} in {campaign / 'runs'}")


def _metrics(run: dict) -> dict:
    m = run["metrics"]
    return {"G_secant": m["tau_m"] / run["inputs"]["gamma_m"], "eta": m["eta"], "P_mean": m["P_mean"]}


def _shear(inputs: dict, folder: Path) -> dict:
    if (folder / "run.json").exists():
        run = read_run(folder)
        return run if run["status"] == "done" else resume_shear(folder, progress=False).run
    return run_shear(ShearInputs(**inputs), folder, progress=False).run


def law_ratio(law: MasingLaw, gamma_m: float, largest: float, cycles: int = 3, samples: int = 400) -> dict:
    """G_secant and eta of the law's last loop at gamma_m after ``cycles`` at ``largest``, over
    those of a fresh point (the same loops without the larger amplitude first)."""
    theta = np.linspace(0.0, 2.0 * np.pi * cycles, cycles * samples + 1)

    def last_loop(path):
        g, tau = path[-(samples + 1):], law.stress_history(path)[-(samples + 1):]
        tau_m = 0.5 * np.ptp(tau)
        e_diss = np.sum(0.5 * (tau[1:] + tau[:-1]) * np.diff(g))      # closed loop: the area
        return tau_m / gamma_m, e_diss / (np.pi * tau_m * gamma_m)      # eta = E_diss / (2 pi E_stored)

    small = gamma_m * np.sin(theta)
    g_fresh, eta_fresh = last_loop(small)
    g_after, eta_after = last_loop(np.concatenate([largest * np.sin(theta), small[1:]]))
    return {"G_ratio": g_after / g_fresh, "eta_ratio": eta_after / eta_fresh}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("campaign", type=Path)
    ap.add_argument("-o", "--output", type=Path, required=True)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--sequence", type=float, nargs="+", default=[1e-3, 1e-4, 1e-5])
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    camp = json.loads((args.campaign / "campaign.json").read_text())
    law = None
    material = args.campaign / "material.toml"
    if material.exists():
        spec = tomllib.loads(material.read_text())["law"]
        if spec.get("model") == "masing" and "G_E" in spec:
            law = MasingLaw(**{k: v for k, v in spec.items() if k != "model"})
    rows = []
    for seed in args.seeds:
        cases = [c for c in camp["cases"] if c["seed"] == seed and c["status"] == "done"]
        packing = Path(_case_inputs(args.campaign, seed, cases[0]["gamma_m"])["packing"])
        largest = 0.0
        for k, gamma_m in enumerate(args.sequence):
            inputs = {**_case_inputs(args.campaign, seed, gamma_m), "packing": str(packing)}
            folder = args.output / f"seed{seed}_{k}_gm{gamma_m:g}"
            after = _metrics(_shear(inputs, folder))
            fresh = _metrics(read_run(args.campaign / "runs" / Path(
                next(c["folder"] for c in cases if np.isclose(c["gamma_m"], gamma_m, rtol=1e-9))).name))
            largest = max(largest, *(h["gamma_m"] for h in read_run(folder)["derived"].get("shear_history", [])), 0.0)
            row = {"seed": seed, "step": k, "gamma_m": gamma_m, "largest_before": largest,
                   "after": after, "fresh": fresh,
                   "G_ratio": after["G_secant"] / fresh["G_secant"], "eta_ratio": after["eta"] / fresh["eta"]}
            if law is not None and largest > gamma_m:
                row["law"] = law_ratio(law, gamma_m, largest)
            rows.append(row)
            packing = folder / "sheared.npz"
            lw = row.get("law", {})
            print(f"seed {seed} gamma_m {gamma_m:.0e} after {largest:.0e}: G {after['G_secant'] / 1e6:.3f} MPa "
                  f"(fresh {fresh['G_secant'] / 1e6:.3f}, x{row['G_ratio']:.3f}; law x{lw.get('G_ratio', 1.0):.3f})  "
                  f"eta {after['eta']:.4f} (fresh {fresh['eta']:.4f}, x{row['eta_ratio']:.3f}; law "
                  f"x{lw.get('eta_ratio', 1.0):.3f})  P_mean {after['P_mean']:.0f} Pa", flush=True)
    for gamma_m in args.sequence[1:]:
        g = np.array([r["G_ratio"] for r in rows if r["gamma_m"] == gamma_m])
        e = np.array([r["eta_ratio"] for r in rows if r["gamma_m"] == gamma_m])
        sd = (lambda a: float(np.std(a, ddof=1)) if a.size > 1 else float("nan"))
        print(f"gamma_m {gamma_m:.0e}: G after / fresh {g.mean():.3f} +- {sd(g):.3f}, eta {e.mean():.3f} +- {sd(e):.3f} "
              f"over {g.size} seeds")
    if args.json:
        args.json.write_text(json.dumps({"campaign": str(args.campaign), "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
