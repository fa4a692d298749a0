"""Run a scene: build its model, run its analysis, write OUTDIR/summary.json (+ VTK, PNG, CSV).

OUTDIR/manifest.json lists what the run wrote (beamdamp.output.manifest): ``force`` removes those
files of the previous run first, ``resume`` keeps them and continues a transient from its
checkpoint. Without an OUTDIR the run goes to a temporary folder (no VTK, no plots) and only the
summary comes back.

Example::

    import beamdamp
    summary = beamdamp.run(beamdamp.load_scene("examples/ss_benchmark.toml"), "out-ss")
    summary["modes"][0]["frequency_hz"]
    beamdamp.run({"format": 1, ...})["modes"]          # a dict of the TOML tables, nothing kept on disk
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from threadpoolctl import threadpool_limits

from beamdamp.materials import describe_law
from beamdamp.model import BeamModel
from beamdamp.output.manifest import files_in, read_manifest, remove_listed, write_manifest
from beamdamp.output.paths import check_output_path
from beamdamp.scene import ANALYSES, MODELS, Scene, as_scene


def prepare_outdir(outdir: str | Path, force: bool = False, resume: bool = False) -> Path:
    """Create ``outdir``; an existing non-empty folder is an error unless ``force`` (then the files
    its manifest.json lists are removed first) or ``resume`` (then they are kept)."""
    outdir = check_output_path(outdir, "-o", folder=True)
    if outdir.is_dir() and any(outdir.iterdir()) and not resume:
        if not force:
            raise FileExistsError(f"output folder {outdir} is not empty; use --force (force=True) to replace "
                                  "the files of the previous run, or --resume (resume=True) to continue a transient")
        remove_listed(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    return outdir


def model_description(scene: Scene, beam: BeamModel) -> str:
    """One line saying which model produced the numbers (``summary["fidelity"]["model"]``)."""
    kind = beam.model_kind
    linear = " (linear, exact complex modulus)" if scene.core.model in ("elastic", "viscoelastic") else ""
    return f"{kind}: {MODELS[kind].doc}; {beam.description()}; core law {scene.core.model}{linear}"


def linear_fidelity(scene: Scene) -> dict:
    """The fidelity of an analysis of a linear core, which reports none itself: the complex modulus
    is exact at every amplitude."""
    from beamdamp.nonlinear.fidelity import choose

    return choose(scene.core.law, [0.0], scene.analysis["type"], scene.model.get("fidelity", "auto"))


def run(scene: Scene | dict | str | Path, outdir: str | Path | None = None, force: bool = False,
        resume: bool = False, log=None) -> dict:
    """Run ``scene`` (a Scene, a dict of the TOML tables, or a path) into ``outdir`` and return the
    summary written to ``outdir/summary.json``. ``outdir = None``: a temporary folder, deleted
    after the run, without VTK and plots. ``resume``: continue the transient whose checkpoint is in
    ``outdir``. ``log(line)``: called with the header line before the analysis starts."""
    scene = as_scene(scene)
    resume = resume or bool(scene.analysis.get("resume"))   # the flag, or the scene's analysis.resume
    if force and resume:
        raise ValueError("--force and --resume (or analysis.resume = true) exclude each other: resuming keeps "
                         "the previous run's files, --force removes them")
    if resume:
        if scene.analysis["type"] != "transient":
            raise ValueError(f"--resume: only a transient analysis can resume (analysis.type = "
                             f"{scene.analysis['type']!r})")
        scene = dataclasses.replace(scene, analysis={**scene.analysis, "resume": True})
    if outdir is None:
        if resume:
            raise ValueError("resume needs the output folder of the run to continue")
        scene = dataclasses.replace(scene, output={**scene.output, "vtk": False, "plots": False})
        with tempfile.TemporaryDirectory(prefix="beamdamp-") as tmp:
            summary = run(scene, Path(tmp) / "out", log=log)
        summary["files"] = []
        return summary
    created = not Path(outdir).exists()
    outdir = prepare_outdir(outdir, force, resume)
    # what the run writes: the manifest lists the files that were not there before (and, when
    # resuming, those of the runs it continues)
    owned = set(read_manifest(outdir) or []) if resume else set()
    before = files_in(outdir) - owned
    try:
        # one BLAS thread: SuperLU hands BLAS small dense supernodal blocks, where OpenBLAS's
        # threads only add their hand-over (the plane2d FRF's complex LU, 6800 dofs: 4.7 s on its
        # default 2 threads, 0.15 s on one, near-idle 2-core machine; docs/design.md)
        with threadpool_limits(limits=1, user_api="blas"):
            return _run(scene, outdir, log)
    finally:
        written = owned | (files_in(outdir) - before)
        if written:
            write_manifest(outdir, written)
        elif created and not any(outdir.iterdir()):
            outdir.rmdir()          # a run that failed before writing anything leaves no folder behind


def header_model(beam: BeamModel) -> dict:
    """The ``model`` entry of summary.json: ``kind`` and the model's own ``summary_model()``."""
    return {"kind": beam.model_kind, **beam.summary_model()}


def reported_strain_amplitudes(result):
    """Every core strain amplitude an analysis reports: the values of its ``gamma_max`` keys."""
    if isinstance(result, dict):
        for key, value in result.items():
            if key == "gamma_max" and isinstance(value, (int, float)):
                yield float(value)
            else:
                yield from reported_strain_amplitudes(value)
    elif isinstance(result, (list, tuple)):
        for value in result:
            yield from reported_strain_amplitudes(value)


def core_material_warnings(scene: Scene, result: dict) -> list[str]:
    """The core material's warnings: those it made when built (``params["warnings"]``, e.g. a
    pressure outside its calibration) and, for a material with a validity range
    (``params["validity"]``: gamma_min, gamma_max), the core strain amplitudes the analysis
    reports (its ``gamma_max`` values) outside that range, or a note that it reports none; for a
    sweep of the core's P, the swept pressures outside the validity's pressure range."""
    from constitutive.material import validity_warnings

    params = getattr(scene.core, "params", None) or {}
    out = list(params.get("warnings", []) or [])
    validity = params.get("validity") or {}
    # a sweep of the core's pressure rebuilds the material at each value: check those values
    if result.get("parameter") == f"materials.{scene.layers['core'].material}.P" and "pressure_min" in validity:
        values = [r["value"] for r in result.get("sweep", []) if isinstance(r.get("value"), (int, float))]
        if values:
            out += validity_warnings(validity, None, min(values), params.get("validity_source", "the core material"))
            if max(values) != min(values):
                out += validity_warnings(validity, None, max(values), params.get("validity_source", "the core material"))
    if "gamma_min" in validity:
        source = params.get("validity_source", "the core material")
        strains = list(reported_strain_amplitudes(result))
        if strains:
            out += validity_warnings(validity, strains, None, source)
        else:
            out.append(f"this analysis reports no core strain amplitude: whether it stays in the strain range "
                       f"of {source} (gamma_m {validity['gamma_min']:.3g}..{validity['gamma_max']:.3g}) "
                       "was not checked")
    return out


def _run(scene: Scene, outdir: Path, log) -> dict:
    from beamdamp.output.summary import header_line, model_choice_line, write_summary

    calibration = None
    if getattr(scene.core, "params", {}).get("calibration") == "dem":
        if scene.analysis["type"] == "sweep":
            raise ValueError(f"materials.{scene.layers['core'].material}.calibration = \"dem\" calibrates at one "
                             "pressure: a sweep needs a material calibrated over pressures (`beamdamp material "
                             "from-grains` with several [state] pressure values, then model = \"file\")")
        from beamdamp.nonlinear.grains import calibrate_scene

        scene = calibrate_scene(scene, log)
        calibration = scene.core.params["calibration_record"]
    t0 = time.perf_counter()
    choice, choice_warnings = None, []
    if MODELS[scene.model["kind"]].choose is not None:      # kind = "auto": the validity map picks the kind
        scene, choice, choice_warnings = MODELS[scene.model["kind"]].choose(scene)
    elif scene.model["kind"] == "beam1d" and scene.analysis["type"] in ("modal", "frf", "transient"):
        from beamdamp.plane2d.auto import beam1d_kinematics_warnings

        choice_warnings = beam1d_kinematics_warnings(scene)
    beam = MODELS[scene.model["kind"]].build(scene)
    if not isinstance(beam, BeamModel):
        raise TypeError(f"model kind {scene.model['kind']!r} built a {type(beam).__name__}, which lacks members of "
                        "beamdamp.model.BeamModel")
    t1 = time.perf_counter()
    model = header_model(beam)
    if log is not None:
        log(header_line(scene.name, scene.analysis["type"], model))
        if choice is not None:
            log(model_choice_line(choice))
    result = ANALYSES[scene.analysis["type"]].run(scene, beam, outdir)
    t2 = time.perf_counter()
    from beamdamp import __version__

    summary = {
        "scene": scene.name,
        "analysis": scene.analysis["type"],
        "model": model,
        "law": describe_law(scene.core.law),
        **result,
        "fidelity": {**(result.get("fidelity") or linear_fidelity(scene)), "model": model_description(scene, beam)},
        "timings_s": {"assembly": t1 - t0, "analysis": t2 - t1},
        "beamdamp_version": __version__,
    }
    if choice is not None:
        summary["fidelity"]["model_choice"] = choice
    warnings = choice_warnings + list(summary.get("warnings", []) or []) + core_material_warnings(scene, result)
    if warnings:
        summary["warnings"] = warnings
    # which material and model the core law came from, whatever the analysis reported
    summary["law"] = {"material": scene.layers["core"].material, "material_model": scene.core.model,
                      **summary["law"]}
    if calibration is not None:
        summary["law"]["calibration"] = calibration
    summary["files"] = ["summary.json"] + list(result.get("files", []))
    write_summary(outdir / "summary.json", summary)
    return summary
