"""How much the tangential-spring formulation changes the loop (issue: DEM protocol, subtleties).

The engine's contact law derives from a potential (docs/dem-engine.md): F_t = -k_t(delta) xi with xi
stored, and F_n = Hertz + k_t |xi|^2 / (4 delta), the dU/d(delta) of the tangential spring. The
classical shortcut drops that normal term (F_n = Hertz, Coulomb limit mu F_n_Hertz): the stored force
still rescales with k_t, but a stuck contact cycled in overlap then creates or destroys energy
(tests/dem/test_contact_law.py). This script shears the *same relaxed grains* with both laws and
compares the loop metrics, the fitted law parameters and the energy-balance check:

    python benchmarks/bench_tangential.py --packing RUN/I1e-3/packing.csv --out /tmp/tangential

(the packing of bench_protocol.py's `I1e-3` case; N = 1000, phi = 0.70, I = 1e-3, c_dt = 1, 5 cycles).
The shortcut variant is a patched copy of the `dem` package in OUT/variant_src (the production
engine is not changed, and the patch fails loudly if the kernel's source lines move).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (source line, replacement): the normal term dropped, and the Coulomb limit on the Hertz force only
PATCHES = [
    ("    return fn_hertz + 0.25 * kt * xi2 / delta\n", "    return fn_hertz\n", 1),  # kernels.normal_force
    ("    return (2.0 / mu) * q / (1.0 + math.sqrt(1.0 - q))\n", "    return mu * Estar / (6.0 * Gstar)\n", 1),
]

RUN_CASE = """
import json, sys
sys.path.insert(0, {bench!r})
from pathlib import Path
import dem
assert Path(dem.__file__).resolve().is_relative_to(Path({src!r}).resolve()), dem.__file__
import bench_protocol as b
from dem.protocol import ShearInputs, run_shear
inputs = ShearInputs(**{{**b.NOMINAL, "packing": {packing!r}, "dt_factor": 1.0}})
run_shear(inputs, Path({folder!r}), progress=False)
print("FIT", json.dumps(b.fit_paper_convention(Path({folder!r}))))
"""


def make_variant(dest: Path) -> Path:
    """A copy of the dem package with PATCHES applied; returns the folder to put on sys.path."""
    src = dest / "variant_src"
    if src.exists():
        shutil.rmtree(src)
    shutil.copytree(ROOT / "dem", src / "dem", ignore=shutil.ignore_patterns("__pycache__"))
    kernels = src / "dem" / "kernels.py"
    text = kernels.read_text()
    for old, new, count in PATCHES:
        if text.count(old) != count:
            raise RuntimeError(f"dem/kernels.py changed: expected {count} x {old.strip()!r}; update PATCHES")
        text = text.replace(old, new)
    kernels.write_text(text)
    return src


def shear(name: str, src: Path, packing: Path, out: Path, force: bool) -> dict:
    folder = out / name
    if folder.exists():
        if not force:
            raise SystemExit(f"{folder} exists: choose another --out, or --force to rerun it from scratch")
        shutil.rmtree(folder)
    code = RUN_CASE.format(bench=str(ROOT / "benchmarks"), src=str(src), packing=str(packing), folder=str(folder))
    env = dict(os.environ, PYTHONPATH=str(src) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=str(out))
    if res.returncode:
        raise RuntimeError(f"{name} failed:\n{res.stderr[-3000:]}")
    fit = json.loads(next(line for line in res.stdout.splitlines() if line.startswith("FIT"))[4:])
    run = json.loads((folder / "run.json").read_text())
    m, c = run["metrics"], run["checks"]
    return {"P (MPa)": m["P_mean"] / 1e6, "eta": m["eta"], "tau_m (MPa)": m["tau_m"] / 1e6,
            "E_diss* (J/cm3)": m["paper"]["e_diss"] / 1e6, "mu_D*": fit.get("mu_D", float("nan")),
            "G_D* (GPa)": fit.get("G_D", float("nan")) / 1e9, "G_E* (GPa)": fit.get("G_E", float("nan")) / 1e9,
            "energy balance error": c["energy_balance_error"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--packing", type=Path, required=True, help="packing.csv of a relaxed run (x, y, z, r, box)")
    ap.add_argument("--out", type=Path, required=True, help="folder for the two runs and the patched copy")
    ap.add_argument("--force", action="store_true", help="delete and rerun the two run folders under --out")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    packing = args.packing.resolve()
    rows = {"potential (engine)": shear("potential", ROOT, packing, args.out, args.force),
            "no normal term (shortcut)": shear("shortcut", make_variant(args.out), packing, args.out, args.force)}
    keys = list(next(iter(rows.values())))
    print("| formulation | " + " | ".join(keys) + " |")
    print("|" + "---|" * (len(keys) + 1))
    for name, row in rows.items():
        print(f"| {name} | " + " | ".join(f"{row[k]:.4g}" for k in keys) + " |")
    ref, alt = rows.values()
    print("| difference | " + " | ".join(
        f"{alt[k] - ref[k]:+.2g}" if k == "energy balance error" else f"{100 * (alt[k] / ref[k] - 1):+.2f} %"
        for k in keys) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
