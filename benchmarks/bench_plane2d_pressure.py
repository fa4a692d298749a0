"""plane2d granular transient with and without ``model.pressure_coupling`` against the
equivalent-linear curves of the same model, coupled and not (docs/plane2d.md, "Transient",
pressure coupling).

The scene of ``bench_plane2d_transient.py`` (examples/granular_cantilever_decay.toml, faces nu = 0,
plane2d in plane strain, ``--elements`` x (1 + 2 + 1)): a free decay of mode 1 from ``--amplitude``
at the tip, ``--steps-per-period`` steps per period, ``--periods`` periods, energy-consistent theta =
0.005, once with p = P0 and once with p = P0 - K tr eps at every core point; then the
equivalent-linear eta(amplitude) of mode 1 (``GranularCore2D.amplitude_curves``, coupled and not)
at the decay windows' amplitudes. Prints one JSON document.

    python benchmarks/bench_plane2d_pressure.py                      # 1 mm: the docs' table
    python benchmarks/bench_plane2d_pressure.py --amplitude 3e-3      # p reaches zero: unjammed
"""

from __future__ import annotations

import argparse
import copy
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_plane2d_transient import scene_dict  # noqa: E402


def main(argv=None) -> int:
    import beamdamp
    from beamdamp.plane2d.granular import granular_core
    from beamdamp.scene import MODELS, as_scene

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--elements", type=int, default=30)
    ap.add_argument("--amplitude", type=float, default=1e-3, help="tip release amplitude, m")
    ap.add_argument("--steps-per-period", type=int, default=100)
    ap.add_argument("--periods", type=float, default=6.5)
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)
    base = scene_dict("granular", "plane2d", args.elements, (1, 2, 1))
    base["analysis"].update(duration=args.periods / 78.0, steps_per_period=args.steps_per_period, progress=False,
                            checkpoint_every=0, vtk_frames=0)
    base["analysis"]["excitation"]["amplitude"] = args.amplitude
    out = {"settings": vars(args) | {"json": None}}
    for coupled in (False, True):
        sc = copy.deepcopy(base)
        sc["model"]["pressure_coupling"] = coupled
        s = beamdamp.run(sc)
        key = "coupled" if coupled else "uncoupled"
        out[key] = {"decay": s["decay"], "energy": s["energy"], "pressure_coupling": s["pressure_coupling"],
                    "warnings": s.get("warnings", []), "newton_iterations_mean": s["newton_iterations_mean"],
                    "ms_per_step": s["ms_per_step"]}
    amps = [d["amplitude"] for d in out["uncoupled"]["decay"]]
    for coupled in (False, True):
        sc = copy.deepcopy(base)
        sc["model"]["pressure_coupling"] = coupled
        sc["analysis"] = {"type": "modal", "modes": 1}
        scene = as_scene(sc)
        core = granular_core(scene, MODELS["plane2d"].build(scene))
        rows = core.amplitude_curves(sorted(amps))[0]
        out["equivalent_linear_" + ("coupled" if coupled else "uncoupled")] = [
            {k: r[k] for k in ("amplitude", "frequency_hz", "loss_factor", "pressure_amplitude_max")} for r in rows]
    text = json.dumps(out, indent=1)
    if args.json:
        args.json.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
