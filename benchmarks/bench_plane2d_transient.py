"""plane2d transient against beam1d on the same scene: cost per step as a ratio, its breakdown, and
the free decay of both (docs/plane2d.md, "Transient").

The scene is examples/granular_cantilever_decay.toml (L = 0.3 m, aluminium 1 mm, glass beads 10 mm at
30 kPa) with the faces' nu = 0 (so that plane-strain faces bend like the 1D model's) and plane2d in
plane strain (the granular transient's plane); a free decay of mode 1 from ``--amplitude`` at the
tip, ``--steps-per-period`` steps per period, ``--periods`` periods, energy-consistent theta = 0.005.
Both models run in this process, one after the other (ratios measured in the same run); process CPU
seconds per step (the machine is shared: wall times are inflated by its load).

    python benchmarks/bench_plane2d_transient.py                       # granular core
    python benchmarks/bench_plane2d_transient.py --core elastic         # elastic core (G_T, nu from K)
    python benchmarks/bench_plane2d_transient.py --elements 30 --layer-elements 1 2 1 --periods 6
    python benchmarks/bench_plane2d_transient.py --json r.json --figure docs/figures/plane2d_transient.png
"""

from __future__ import annotations

import argparse
import copy
import json
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def scene_dict(core: str, kind: str, elements: int, layer_elements) -> dict:
    with open(ROOT / "examples" / "granular_cantilever_decay.toml", "rb") as handle:
        data = tomllib.load(handle)
    data["output"] = {"vtk": False, "plots": False}
    data["materials"]["aluminium"]["nu"] = 0.0
    if core == "elastic":          # the granular core's small-strain moduli, elastic
        from beamdamp.scene import as_scene
        from beamdamp.plane2d.scene import core_bulk_modulus

        s = as_scene(copy.deepcopy(data))
        G, K = s.core.law.G_T, core_bulk_modulus(s)
        nu = (3 * K - 2 * G) / (2 * (3 * K + G))
        data["materials"]["glass-beads"] = {"model": "elastic", "E": 2 * G * (1 + nu), "nu": nu,
                                            "density": s.core.density}
    data["model"] = ({"kind": "beam1d", "elements": elements} if kind == "beam1d" else
                     {"kind": "plane2d", "plane": "strain", "elements": elements, "layer_elements": list(layer_elements)})
    return data


def run(kind: str, args) -> dict:
    from beamdamp.damping import envelope_decay
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.transient import linear_shape, simulate
    from beamdamp.plane2d.transient import plane2d_core
    from beamdamp.scene import MODELS, as_scene

    scene = as_scene(scene_dict(args.core, kind, args.elements, args.layer_elements))
    t0 = time.process_time()
    model = MODELS[kind].build(scene)
    core = plane2d_core(scene, model) if kind == "plane2d" else CoreBeam(model, scene.core.law)
    shape, f = linear_shape(model, scene.core.law, 1)
    setup = time.process_time() - t0
    dt = 1.0 / (args.steps_per_period * f)
    n_steps = int(args.periods * args.steps_per_period)
    probes = model.deflection_operator([model.length])
    if kind == "beam1d":      # compile outside the timing: a short run first
        simulate(core, shape * args.amplitude, 0 * shape, None, dt, 5, theta=0.005, probes=probes)
    c0 = time.process_time()
    res = simulate(core, shape * args.amplitude, 0 * shape, None, dt, n_steps, theta=0.005, probes=probes)
    cpu = time.process_time() - c0
    decay = envelope_decay(res["t"], res["w"][:, 0])
    E = res["newmark"].energy()
    out = {"kind": kind, "dofs": int(model.n), "core_points": int(model.x_core.size), "f_mode1_hz": f,
           "setup_cpu_s": setup, "steps": n_steps, "cpu_s": cpu, "cpu_ms_per_step": 1e3 * cpu / n_steps,
           "newton_mean": float(res["newton"].mean()), "balance_error": E.balance_error,
           "dissipated_over_work_in": E.dissipated / E.work_in,
           "decay": [{k: d[k] for k in ("time", "amplitude", "frequency_hz", "loss_factor")} for d in decay]}
    if kind == "plane2d":
        out["breakdown_wall_s"] = dict(core.timings)
        out["factorisations"] = core.factorisations
    else:
        out["factorisations"] = core.factorisations
    return out


def figure(results: dict, path: Path) -> Path:
    """Two panels: eta and f of the decay windows versus amplitude (1D and 2D), and plane2d's cost
    breakdown per step against beam1d's CPU per step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(9, 3.6))
    for kind, style in (("beam1d", "o-"), ("plane2d", "s--")):
        d = results[kind]["decay"]
        ax.plot([r["amplitude"] for r in d], [r["loss_factor"] for r in d], style, label=kind)
    ax.set_xlabel("tip amplitude (m)")
    ax.set_ylabel("loss factor of the decay")
    ax.set_title("free decay, granular cantilever")
    ax.legend()
    two = results["plane2d"]
    parts = two["breakdown_wall_s"]
    scale = two["cpu_ms_per_step"] / sum(parts.values())      # wall shares scaled to the CPU per step
    left = 0.0
    for name, value in parts.items():
        width = value * scale
        bx.barh(["plane2d"], [width], left=left, label=name)
        left += width
    one = results["beam1d"]["cpu_ms_per_step"]
    bx.barh(["beam1d"], [one], color="k")
    bx.text(one, 1, f"  {one:.2f} ms (compiled, banded)", va="center", fontsize=8)
    bx.set_xlabel("CPU ms per step")
    bx.set_title(f"cost per step, ratio {results['cpu_per_step_ratio_plane2d_over_beam1d']:.0f}")
    bx.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--core", choices=("granular", "elastic"), default="granular")
    ap.add_argument("--elements", type=int, default=30)
    ap.add_argument("--layer-elements", type=int, nargs=3, default=(1, 2, 1))
    ap.add_argument("--amplitude", type=float, default=1e-3, help="tip release amplitude, m")
    ap.add_argument("--steps-per-period", type=int, default=100)
    ap.add_argument("--periods", type=float, default=6)
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    ap.add_argument("--figure", type=Path, default=None, help="write the figure (PNG) here")
    ap.add_argument("--from-json", type=Path, default=None, help="redraw the figure from a --json file, no run")
    args = ap.parse_args(argv)
    if args.from_json:
        figure(json.loads(args.from_json.read_text()), args.figure or Path("plane2d_transient.png"))
        return 0
    results = {k: run(k, args) for k in ("beam1d", "plane2d")}
    one, two = results["beam1d"], results["plane2d"]
    results["cpu_per_step_ratio_plane2d_over_beam1d"] = two["cpu_ms_per_step"] / one["cpu_ms_per_step"]
    results["settings"] = {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(args).items() if k != "json"}
    for r in (one, two):
        print(f"{r['kind']:8s} dofs {r['dofs']:6d}  {r['cpu_ms_per_step']:8.2f} ms CPU/step  newton {r['newton_mean']:.2f}"
              f"  factorisations {r['factorisations']}  balance {r['balance_error']:.1e}  D/W {r['dissipated_over_work_in']:.4f}")
    print(f"ratio plane2d / beam1d CPU per step: {results['cpu_per_step_ratio_plane2d_over_beam1d']:.1f}")
    if "breakdown_wall_s" in two:
        total = sum(two["breakdown_wall_s"].values())
        print("plane2d breakdown (wall s): " + ", ".join(f"{k} {v:.2f}" for k, v in two["breakdown_wall_s"].items())
              + f" (sum {total:.2f}, of {two['cpu_s']:.2f} CPU s)")
    print("decay windows (t s, amplitude m, f Hz, eta): beam1d | plane2d")
    for a, b in zip(one["decay"], two["decay"]):
        print(f"  {a['time']:.4f} {a['amplitude']:.3e} {a['frequency_hz']:.3f} {a['loss_factor']:.4f} | "
              f"{b['time']:.4f} {b['amplitude']:.3e} {b['frequency_hz']:.3f} {b['loss_factor']:.4f}  "
              f"(eta 2D/1D - 1 = {b['loss_factor'] / a['loss_factor'] - 1:+.3f})")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    if args.figure:
        figure(results, args.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
