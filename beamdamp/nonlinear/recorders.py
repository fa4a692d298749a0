"""Observers of a transient run (``transient.simulate``): CSV rows, VTK frames, checkpoints, progress.

``simulate`` only steps and fills its histories (``transient.History``: row j at step j); each
recorder is told what became final and writes it:

- ``stops(n_steps)``: steps at which the loop must end a compiled chunk (frames, checkpoints);
- ``start(run)``: rows 0 .. run.step are final (0 on a fresh run, the checkpoint's step on a resume);
- ``record(run, first, last)``: rows first .. last were added (last = run.step);
- ``mark(run)``: run.step is a stop of some recorder;
- ``interrupt(run)``: SIGINT/SIGTERM at run.step, before ``Interrupted`` is raised; returns the
  checkpoint written, if the recorder writes one;
- ``close(run, completed)``: always, last (``completed``: the run reached n_steps).

``run`` is the loop's ``transient.Run``: ``nm`` (the Newmark), ``dt``, ``n_steps``, ``history``,
``point``, ``step`` and ``start_step``.  Recorders are called in the order given, so a CSV placed
before a checkpoint is flushed before the checkpoint is written.

Example::

    recorders = [TransientCsv(out / "transient.csv"), Checkpoint(out / "ck.npz", every=5000), ProgressBar()]
    res = simulate(core, u0, v0, None, dt, n_steps, theta=0.005, probes=probes, recorders=recorders)
"""

from __future__ import annotations

import csv
import sys
import zipfile
from pathlib import Path

import numpy as np

from constitutive.files import write_atomic

from beamdamp.newmark import ENERGY_FIELDS

# the accounts recorded at every step (the history's energy columns and the CSV's)
RECORDED = ("work_in", "kinetic", "elastic", "dissipated", "algorithmic")


class Recorder:
    """Base of the observers (module docstring): every hook does nothing."""

    def stops(self, n_steps: int) -> set[int]:
        return set()

    def start(self, run) -> None:
        pass

    def record(self, run, first: int, last: int) -> None:
        pass

    def mark(self, run) -> None:
        pass

    def interrupt(self, run):
        return None

    def close(self, run, completed: bool) -> None:
        pass


class TransientCsv(Recorder):
    """``path``: one row per step, written as the run goes (flushed every ``flush_every`` rows and
    at every stop): t_s, w_<i>_m per probe, the energy accounts <name>_J (RECORDED), gamma_point,
    tau_point_Pa (empty without a core point).  On a resume the rows before the checkpoint are
    written again from the restored histories, so the file equals an uninterrupted run's."""

    def __init__(self, path, flush_every: int = 1000):
        self.path, self.flush_every = Path(path), flush_every
        self.handle = self.writer = None

    def _row(self, run, j: int) -> list[str]:
        h = run.history
        return ([f"{h.t[j]:.9g}"] + [f"{x:.9g}" for x in h.w[j]] + [f"{x:.9g}" for x in h.energy[j]]
                + ([f"{h.gamma_point[j]:.9g}", f"{h.tau_point[j]:.9g}"] if run.point is not None else ["", ""]))

    def start(self, run) -> None:
        self.handle = open(self.path, "w", newline="")
        self.writer = csv.writer(self.handle, lineterminator="\n")
        self.writer.writerow(["t_s"] + [f"w_{i}_m" for i in range(run.history.w.shape[1])]
                             + [f"{x}_J" for x in RECORDED] + ["gamma_point", "tau_point_Pa"])
        self.record(run, 0, run.step)

    def record(self, run, first: int, last: int) -> None:
        for j in range(first, last + 1):
            self.writer.writerow(self._row(run, j))
            if j % self.flush_every == 0:
                self.handle.flush()

    def mark(self, run) -> None:
        self.handle.flush()

    def interrupt(self, run):
        self.handle.flush()

    def close(self, run, completed: bool) -> None:
        if self.handle is not None:
            self.handle.close()
            self.handle = None


class VtkFrames(Recorder):
    """``frames`` VTK frames of the deformed section at evenly spaced steps (``write_frame``: the
    law's shear stress and the accumulated dissipation density per core cell), and at the end of
    a completed run the ``transient.pvd`` series over every frame present (``files``)."""

    def __init__(self, outdir, beam, law, frames: int):
        self.outdir, self.beam, self.law, self.frames = Path(outdir), beam, law, frames
        self.steps: set[int] = set()
        self.files: list[Path] = []

    def stops(self, n_steps: int) -> set[int]:
        frames = min(self.frames, n_steps + 1)   # more frames than steps: one per step
        self.steps = set(np.linspace(0, n_steps, frames).round().astype(int).tolist()) if frames > 0 else set()
        return self.steps

    def mark(self, run) -> None:
        if run.step in self.steps:
            state = run.nm.state
            tau = self.law.stress(state)      # not a zero update: that would compile the law's update kernel
            write_frame(self.outdir, self.beam, run.step, run.nm.u, np.asarray(tau), np.asarray(state.dissipated))

    def close(self, run, completed: bool) -> None:
        if completed:
            self.files = write_frame_series(self.outdir, run.dt)


class Checkpoint(Recorder):
    """``path`` (npz, ``save_checkpoint``) written every ``every`` steps, at the end and when the
    run is interrupted; ``simulate(..., resume=path)`` continues from it."""

    def __init__(self, path, every: int):
        self.path, self.every = Path(path), int(every)
        self.steps: set[int] = set()

    def stops(self, n_steps: int) -> set[int]:
        self.steps = set(range(self.every, n_steps, self.every)) | {n_steps}
        return self.steps

    def mark(self, run) -> None:
        if run.step in self.steps and run.step != run.start_step:
            save_checkpoint(self.path, run)

    def interrupt(self, run):
        save_checkpoint(self.path, run)
        return self.path


class ProgressBar(Recorder):
    """A progress bar, or a line per ~10 % (beamdamp.output.progress.Progress), on stderr; on a
    first run of the compiled kernels, one line saying that they compile first; after the first
    EARLY_STEPS steps, one line if they halved at least every other step (the cost ratio,
    beamdamp.nonlinear.transient.substep_warnings)."""

    EARLY_STEPS = 10

    def __init__(self):
        self.bar = None
        self.halvings0 = None

    def start(self, run) -> None:
        from beamdamp.nonlinear import transient
        from beamdamp.output.progress import Progress

        scheme = "energy_consistent" if run.nm.scheme.discrete_gradient else "hht"
        if run.nm.compiled and not transient.kernels_cached(scheme=scheme):
            print("transient: compiling kernels (first run, ~15 s)", file=sys.stderr, flush=True)
        self.bar = Progress(run.n_steps, "transient", "step", initial=run.step)
        self.halvings0 = run.nm.n_substeps      # a resumed run counts from its checkpoint

    def record(self, run, first: int, last: int) -> None:
        self.bar.update(last - first + 1)
        if self.halvings0 is not None and last - run.start_step >= self.EARLY_STEPS:
            from beamdamp.nonlinear.transient import substep_warnings

            for line in substep_warnings(run.nm.n_substeps - self.halvings0, last - run.start_step,
                                         run.nm.error_tol):
                self.bar.note(f"transient: {line}")
            self.halvings0 = None            # said once

    def close(self, run, completed: bool) -> None:
        if self.bar is not None:
            self.bar.close()


# --------------------------------------------------------------------------- checkpoint file
_NM_FIELDS = ("t", "u", "v", "a", "f_ext", "f_int", "dissipated0", "n_newton_total", "n_substeps")


def save_checkpoint(path, run) -> None:
    """Everything needed to continue ``run`` after its step (npz, written atomically): the
    Newmark state and accounts, the law state and the histories up to that step."""
    nm, j = run.nm, run.step
    data = {f"nm_{k}": np.asarray(getattr(nm, k)) for k in _NM_FIELDS}
    data.update({f"acc_{k}": np.asarray(getattr(nm.acc, k)) for k in ENERGY_FIELDS})
    data.update({f"state_{k}": np.asarray(v) for k, v in nm.state._asdict().items()})
    data.update({f"rec_{k}": v[: j + 1] if k != "newton" else v[:j] for k, v in run.history.arrays().items()})
    data.update(step=np.asarray(j), dt=np.asarray(run.dt), n_steps=np.asarray(run.n_steps))
    write_atomic(path, lambda handle: np.savez(handle, **data))


def load_checkpoint(path, nm, dt: float, n_steps: int, history) -> tuple[int, float]:
    """Restore nm and the histories from a checkpoint; returns (the step it ended at, its time
    step).  The time step must agree to 1e-9 (an "auto" step comes from an eigensolver whose
    last digits may differ with another scipy or LAPACK; the checkpoint's own value is then used,
    bit for bit).  A damaged file is a ValueError naming it."""
    if not Path(path).is_file():
        raise FileNotFoundError(2, "no checkpoint to resume from", str(path))
    try:
        with np.load(path) as archive:
            data = {k: archive[k] for k in archive.files}
        float(data["dt"]), int(data["n_steps"]), int(data["step"])
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, OSError) as error:
        # a run killed while the file was copied, or another file: say which, not a zip traceback
        raise ValueError(f"{path}: damaged or not a transient checkpoint ({type(error).__name__}: {error}); "
                         "it cannot be resumed: run again with --force") from None
    if abs(float(data["dt"]) - dt) > 1e-9 * dt or int(data["n_steps"]) != n_steps:
        raise ValueError(f"{path}: cannot resume: the checkpoint has time_step = {float(data['dt']):g} s "
                         f"and {int(data['n_steps'])} steps, the scene {dt:g} s and {n_steps}")
    for k in _NM_FIELDS:
        v = data[f"nm_{k}"]
        setattr(nm, k, v.copy() if v.ndim else v.item())
    for k in ENERGY_FIELDS:
        setattr(nm.acc, k, float(data[f"acc_{k}"]))
    # M v of the restored velocity: the energy-consistent scheme books theta dv.M dv from it
    # (the same product as an uninterrupted run's, so the accounts repeat bit for bit)
    nm._Mv = nm.s.M @ nm.v
    fields = {k[len("state_"):]: data[k].copy() for k in data if k.startswith("state_")}
    nm.state = type(nm.state)(**fields)
    for k, v in history.arrays().items():
        rec = data[f"rec_{k}"]
        v[: rec.shape[0]] = rec
    return int(data["step"]), float(data["dt"])


# ------------------------------------------------------------------------------- VTK frames
def write_frame(outdir: Path, beam, step: int, u, tau_q, diss_q) -> Path:
    """One VTK frame of the deformed section: displacement, core shear strain, the law's shear
    stress and the accumulated dissipation density (J/m^3) per core cell (the beam's section
    writer ``beamdamp.output.vtk.write_vtu`` with the quadrature-point values as ``core_data``)."""
    from beamdamp.output.vtk import write_vtu

    folder = Path(outdir) / "transient"
    folder.mkdir(parents=True, exist_ok=True)
    return write_vtu(folder / f"frame_{step:08d}.vtu", beam, u,
                     core_data={"core_shear_stress": tau_q, "core_dissipation_density": diss_q})


def write_frame_series(outdir: Path, dt: float) -> list[Path]:
    """transient.pvd over every frame file present (time = step x dt); the frames and the .pvd."""
    from constitutive.files import write_pvd

    files = sorted((Path(outdir) / "transient").glob("frame_*.vtu"))
    entries = [(int(f.stem.split("_")[1]) * dt, f"transient/{f.name}") for f in files]
    return files + [write_pvd(Path(outdir) / "transient.pvd", entries)]
