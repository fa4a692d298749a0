"""The pressure servo update by update: the walls' P, their speed and the box's phi at every servo
update (every SERVO_EVERY steps), from a run folder's servo checkpoint, into a CSV.

preparation.csv samples P every 1000 steps, a multiple of the servo's update; a cycle of the walls at
the update's own period (or twice it) is invisible there, or aliased onto one of its phases. This
resumes a copy of the folder (the original is left alone) and records what the servo itself reads.

    python benchmarks/servo_trace.py RUN_FOLDER trace.csv --steps 30000

RUN_FOLDER must hold a checkpoint taken during the servo (e.g. a copy of a run's folder while it is
in the servo phase). Columns: step, P (Pa), phi, speed (m/s, inward positive), and summary lines
(mean, min, max of P per 1000 steps) on stdout.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dem import protocol  # noqa: E402


class _Done(Exception):
    pass


def trace(folder: Path, steps: int) -> np.ndarray:
    """Rows (step, P, phi, speed) of every servo update for ``steps`` steps from the folder's checkpoint."""
    work = Path(tempfile.mkdtemp()) / "run"
    shutil.copytree(folder, work)
    start = json.loads((work / "run.json").read_text())["progress"]["checkpoint_step"]
    rows = []
    orig = protocol._Driver.advance

    def advance(self, n):
        sim = self.sim
        if "servo_start_step" in self.derived and n == protocol.SERVO_EVERY:
            sides = protocol._box_sides(sim)
            _, P = protocol._wall_stress_state({"wall_force": sim.wall_force}, sides, 0.0)
            speed = float(sim.wvel[0] @ protocol._box_normals(0.0)[0])
            rows.append([sim.step, P, self.derived["volume_spheres"] / float(np.prod(sides)), speed])
        if sim.step - start >= steps:
            raise _Done
        return orig(self, n)

    protocol._Driver.advance = advance
    try:
        protocol.resume_shear(work, progress=False)
    except _Done:
        pass
    finally:
        protocol._Driver.advance = orig
        shutil.rmtree(work.parent)
    return np.array(rows)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder")
    p.add_argument("out")
    p.add_argument("--steps", type=int, default=30_000)
    args = p.parse_args()
    rows = trace(Path(args.folder), args.steps)
    np.savetxt(args.out, rows, delimiter=",", header="step,P,phi,speed", comments="")
    per = 1000 // protocol.SERVO_EVERY
    for k in range(0, len(rows) - per + 1, per):
        w = rows[k:k + per]
        print(f"step {int(w[0, 0])}: P mean {w[:, 1].mean():.0f} min {w[:, 1].min():.0f} max {w[:, 1].max():.0f} Pa, "
              f"speed mean {w[:, 3].mean():.4f} m/s, phi {w[0, 2]:.5f}")


if __name__ == "__main__":
    main()
