"""`beamdamp simulate` and the CLI around it as a user meets them (issue 15): user mistakes end in one
line naming the parameter or file (exit 2), interrupts in one line (exit 130), repeated runs repeat
bit for bit, `--force` removes what the previous run wrote, and the printout comes as the run goes."""

import json
from pathlib import Path

import numpy as np
import pytest

import beamdamp
from beamdamp.cli import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def small_scene(analysis=None, **tables):
    """A 10-element cantilever with a Dahl core (the smallest scene every analysis accepts)."""
    scene = {
        "format": 1, "name": "small",
        "beam": {"length": 0.3, "width": 0.03, "support": "cantilever"},
        "layers": {"bottom": {"thickness": 1e-3, "material": "face"},
                   "core": {"thickness": 1e-2, "material": "core"},
                   "top": {"thickness": 1e-3, "material": "face"}},
        "materials": {"face": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700},
                      "core": {"model": "dahl", "G_E": 18e6, "G_D": 39e6, "mu_D": 0.14, "P": 3e4,
                               "density": 1490}},
        "model": {"elements": 10},
        "output": {"vtk": False, "plots": False},
        "analysis": analysis or {"type": "modal", "modes": 2},
    }
    scene.update(tables)
    return scene


def decay_analysis(**extra):
    return {"type": "transient", "duration": 0.02, "steps_per_period": 50, "progress": False,
            "excitation": {"kind": "initial-deflection", "amplitude": 1e-3}, **extra}


# ------------------------------------------------------------------------------ determinism
def test_modes_repeat_bit_for_bit():
    """ARPACK starts from a seeded vector: two solves of the same problem agree to the last bit (a
    transient's "auto" time step and initial shape come from them)."""
    from beamdamp.analyses.modal import solve_modes
    from beamdamp.scene import build_beam1d, scene_from_dict

    scene = scene_from_dict(small_scene())
    beam = build_beam1d(scene)
    a, b = (solve_modes(beam, 18e6 + 39e6, 3) for _ in range(2))
    assert np.array_equal(a.frequency_hz, b.frequency_hz) and np.array_equal(a.vectors, b.vectors)


def test_two_fresh_transient_runs_are_identical(tmp_path):
    first = beamdamp.run(small_scene(decay_analysis()), tmp_path / "a")
    second = beamdamp.run(small_scene(decay_analysis()), tmp_path / "b")
    assert first["time_step_s"] == second["time_step_s"] and first["energy"] == second["energy"]
    assert (tmp_path / "a" / "transient.csv").read_bytes() == (tmp_path / "b" / "transient.csv").read_bytes()


# ------------------------------------------------------------------------------ one-line errors
def write_scene(path, data):
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    return path


def one_line_error(argv, capsys, code=2):
    """Run the CLI in-process; assert the exit code and one line on stderr; return that line."""
    assert main([str(a) for a in argv]) == code
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0], err
    return err[0]


def test_scene_path_is_a_folder(tmp_path, capsys):
    line = one_line_error(["simulate", tmp_path, "-o", tmp_path / "out"], capsys)
    assert str(tmp_path) in line and "folder" in line


def test_scene_file_not_utf8(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe garbage")
    assert str(bad) in one_line_error(["simulate", bad, "-o", tmp_path / "out"], capsys)


def test_output_below_a_regular_file(tmp_path, capsys):
    scene = write_scene(tmp_path / "s.toml", small_scene())
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    line = one_line_error(["simulate", scene, "-o", notes / "out"], capsys)
    assert "-o" in line and "notes.txt is a file" in line
    assert "is a file" in one_line_error(["simulate", scene, "-o", notes], capsys)
    assert notes.read_text() == "mine"


def test_corrupt_summary_names_its_file(tmp_path):
    from beamdamp.output.summary import read_summary

    path = tmp_path / "summary.json"
    path.write_text('{"format": 1, "modes": [')
    with pytest.raises(ValueError, match="summary.json: not valid JSON"):
        read_summary(path)


def test_truncated_checkpoint_on_resume(tmp_path, capsys):
    scene = write_scene(tmp_path / "s.toml", small_scene(decay_analysis(checkpoint_every=20)))
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "-o", str(out), "--quiet"]) == 0
    ck = out / "transient_checkpoint.npz"
    ck.write_bytes(ck.read_bytes()[:200])
    line = one_line_error(["simulate", scene, "-o", out, "--resume"], capsys)
    assert str(ck) in line and "damaged" in line


# ------------------------------------------------------------------------ run folders, resume
def test_force_removes_what_the_previous_run_wrote_and_nothing_else(tmp_path, capsys):
    out = tmp_path / "out"
    modal = small_scene(output={"vtk": True, "plots": False})
    beamdamp.run(modal, out)
    assert (out / "modes.pvd").is_file() and (out / "modes").is_dir()
    listed = json.loads((out / "manifest.json").read_text())["files"]
    assert "modes.pvd" in listed and "summary.json" in listed
    (out / "my-notes.txt").write_text("keep me")
    frf = small_scene({"type": "frf", "f_min": 20, "f_max": 200, "n_frequencies": 20, "force": 0.01})
    beamdamp.run(frf, out, force=True)
    assert not (out / "modes.pvd").exists() and not (out / "modes").exists()
    assert (out / "frf.csv").is_file() and (out / "my-notes.txt").read_text() == "keep me"
    # a folder no run wrote: --force deletes nothing
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "data.csv").write_text("1,2\n")
    with pytest.raises(FileExistsError, match="manifest.json"):
        beamdamp.run(modal, foreign, force=True)
    assert (foreign / "data.csv").is_file()


def test_resume_flag_continues_a_transient(tmp_path, capsys):
    scene = write_scene(tmp_path / "s.toml", small_scene(decay_analysis(checkpoint_every=20)))
    out = tmp_path / "out"
    assert main(["simulate", str(scene), "-o", str(out), "--quiet"]) == 0
    first = (out / "transient.csv").read_bytes()
    assert b"\r" not in first                          # LF line endings
    assert main(["simulate", str(scene), "-o", str(out), "--resume", "--quiet"]) == 0
    assert (out / "transient.csv").read_bytes() == first
    assert json.loads((out / "summary.json").read_text())["resumed_from_step"] > 0
    modal = write_scene(tmp_path / "m.toml", small_scene())
    assert "only a transient" in one_line_error(["simulate", modal, "-o", out, "--resume"], capsys)
    assert "exclude each other" in one_line_error(["simulate", scene, "-o", out, "--resume", "--force"], capsys)


# ------------------------------------------------------------------------------ feedback, API
def test_header_first_and_plain_progress_lines_off_a_terminal(tmp_path, capsys):
    scene = write_scene(tmp_path / "s.toml", small_scene(decay_analysis(progress=True)))
    assert main(["simulate", str(scene), "-o", str(tmp_path / "out")]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[0].startswith("scene small: transient analysis")
    assert captured.out.count("scene small:") == 1
    assert "\r" not in captured.err and "transient:" in captured.err and "(100 %)" in captured.err
    assert main(["simulate", str(scene), "-o", str(tmp_path / "q"), "--quiet"]) == 0
    quiet = capsys.readouterr()
    assert quiet.err == "" and quiet.out.count("scene small:") == 1 and "energy (J)" in quiet.out


def test_run_without_outdir_and_load_scene_from_a_dict(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scene = beamdamp.load_scene(small_scene())
    assert scene.analysis["modes"] == 2
    summary = beamdamp.run(scene)
    assert len(summary["modes"]) == 2 and summary["files"] == [] and not any(tmp_path.iterdir())
    with pytest.raises(ValueError, match="scene must be"):
        beamdamp.load_scene(3)


def test_every_csv_has_lf_line_endings(tmp_path):
    frf = small_scene({"type": "frf", "f_min": 20, "f_max": 200, "n_frequencies": 20, "force": 0.01})
    beamdamp.run(frf, tmp_path / "frf")
    curves = small_scene({"type": "modal", "modes": 1, "amplitudes": [1e-4, 1e-3]})
    beamdamp.run(curves, tmp_path / "curves")
    for csv in list(tmp_path.glob("*/*.csv")):
        assert b"\r\n" not in csv.read_bytes(), csv
    assert len(list(tmp_path.glob("*/*.csv"))) == 2


@pytest.mark.parametrize("where, value, key", [
    (("beam", "length"), 1e300, "beam.length must be in"),
    (("layers", "core", "thickness"), 1e-300, "layers.core.thickness must be in"),
    (("beam", "width"), 1e300, "beam.width must be in"),
    (("materials", "face", "E"), 1e-300, "materials.face.E"),
    (("materials", "face", "density"), 1e300, "materials.face.density"),
    (("materials", "core", "G_D"), 1e300, "materials.core: core shear modulus"),
    (("materials", "core", "P"), 0.0, "materials.core.P must be > 0"),
])
def test_singular_scales_are_refused_with_the_range(tmp_path, capsys, where, value, key):
    data = small_scene()
    table = data
    for name in where[:-1]:
        table = table[name]
    table[where[-1]] = value
    scene = write_scene(tmp_path / "s.toml", data)
    assert key in one_line_error(["simulate", scene, "-o", tmp_path / "out"], capsys)


def test_a_beam_without_mass_is_refused(tmp_path, capsys):
    data = small_scene()
    data["materials"]["face"]["density"] = data["materials"]["core"]["density"] = 0.0
    scene = write_scene(tmp_path / "s.toml", data)
    assert "no mass" in one_line_error(["simulate", scene, "-o", tmp_path / "out"], capsys)


@pytest.mark.parametrize("core", [{"model": "viscoelastic", "G": 1e6, "eta": 0.5, "density": 1000}, None])
def test_huge_frequency_grid_is_refused_before_allocating(tmp_path, capsys, core):
    data = small_scene({"type": "frf", "f_min": 1.0, "f_max": 100.0, "n_frequencies": 100_000_000, "force": 0.01})
    if core is not None:
        data["materials"]["core"] = core
        del data["analysis"]["force"]
    scene = write_scene(tmp_path / "s.toml", data)
    line = one_line_error(["simulate", scene, "-o", tmp_path / "out"], capsys)
    assert "analysis.n_frequencies = 100000000: at most 100000" in line and "GB" in line


# ------------------------------------------------------------------ the other commands' outputs
def test_output_paths_of_law_calibrate_and_dem(tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    assert "notes.txt is a file" in one_line_error(["law", "loop", "--example", "-o", notes / "loop.csv"], capsys)
    loop = tmp_path / "loop.csv"
    assert main(["law", "loop", "--example", "-o", str(loop), "--quiet"]) == 0
    assert "wrote" not in capsys.readouterr().out
    folder = tmp_path / "folder"
    folder.mkdir()
    for force in ([], ["--force"]):
        line = one_line_error(["calibrate", loop, "-o", folder, *force], capsys)
        assert "-o" in line and "is a folder" in line
    assert "notes.txt is a file" in one_line_error(["dem", "shear", "--n", "10", "-o", notes / "run"], capsys)
    assert notes.read_text() == "mine"


def test_corrupt_run_json_names_its_file(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text('{"format": ')
    assert f"{run}/run.json: not valid JSON" in one_line_error(["dem", "info", run], capsys)


# ------------------------------------------------------------------------------ property-based
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

# (key path, a plausible value) of the small modal scene; values are drawn around and far from these
SCENE_KEYS = [
    ("beam.length", 0.3), ("beam.width", 0.03), ("beam.support", "cantilever"),
    ("layers.bottom.thickness", 1e-3), ("layers.core.thickness", 1e-2), ("layers.top.material", "face"),
    ("materials.face.E", 70e9), ("materials.face.nu", 0.33), ("materials.face.density", 2700.0),
    ("materials.core.G_E", 18e6), ("materials.core.G_D", 39e6), ("materials.core.mu_D", 0.14),
    ("materials.core.P", 3e4), ("materials.core.n_D", 1.0), ("materials.core.density", 1490.0),
    ("model.elements", 10), ("model.rotary_inertia", False), ("analysis.modes", 2),
    ("analysis.type", "modal"), ("analysis.mse", False), ("format", 1), ("name", "small"),
]
odd_values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-1000, 1000),   # cheap meshes: the test stays fast
    st.sampled_from([10**9, -10**9, 2**63]),
    st.sampled_from([0, 0.0, -1.0, 1e-300, 1e300, 1e-12, 1e12, "", "x", True, False, [], [1.0], {}]),
    st.text(max_size=5), st.lists(st.floats(-1e3, 1e3), max_size=3),
)


def _scaled(value):
    """A value near a plausible one: the same kind, scaled by a factor over many decades."""
    return st.floats(-12, 12).map(lambda e: type(value)(value * 10.0**e)) if isinstance(value, float) else st.just(value)


mutation = st.sampled_from(SCENE_KEYS).flatmap(
    lambda kv: st.tuples(st.just(kv[0]), st.one_of(odd_values, _scaled(kv[1]), st.just("<delete>"))))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(mutation, min_size=1, max_size=2),
       extra=st.one_of(st.none(), st.sampled_from(["beam.colour", "materials.core.G_T", "analysis.mode"])))
def test_any_scene_gives_finite_results_or_one_line_naming_the_key(tmp_path_factory, changes, extra):
    """Exit 0 with finite frequencies and loss factors, or exit 2 with one line naming a changed key;
    never a traceback (in-process, as a user's script or the console script would meet it)."""
    import contextlib
    import io

    data = small_scene()
    for path, value in changes + ([(extra, 1.0)] if extra else []):
        *tables, key = path.split(".")
        table = data
        for name in tables:
            table = table[name] if isinstance(table.get(name), dict) else table.setdefault(name, {})
        if value == "<delete>":
            table.pop(key, None)
        else:
            table[key] = value
    work = tmp_path_factory.mktemp("prop")
    scene = work / "s.toml"
    try:
        write_scene(scene, data)
    except (TypeError, ValueError):          # not representable in TOML (e.g. a None): not a scene
        return
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["simulate", str(scene), "-o", str(work / "out")])
    lines = err.getvalue().strip().splitlines()
    if code == 0:
        summary = json.loads((work / "out" / "summary.json").read_text())
        values = [m[k] for m in summary["modes"] for k in ("frequency_hz", "loss_factor")]
        assert summary["modes"] and np.all(np.isfinite(values)) and min(m["frequency_hz"] for m in summary["modes"]) > 0
        return
    assert code == 2 and len(lines) == 1 and lines[0].startswith("beamdamp simulate: error:"), lines
    named = {part for path, _ in changes + ([(extra, 1.0)] if extra else []) for part in path.split(".")}
    named |= {"materials", "layers"}          # a material's value can be refused through its layer
    assert any(word in lines[0] for word in named), (changes, lines[0])


# ------------------------------------------------------------------------------ kill and resume
def test_sigint_mid_transient_then_resume_repeats_the_uninterrupted_run(tmp_path):
    """`beamdamp simulate` in a subprocess, SIGINT once the progress shows: exit 130, one line with
    the step and the resume command, no traceback; --resume then writes the rows of a run that was
    never interrupted, byte for byte."""
    import signal
    import subprocess
    import sys

    analysis = decay_analysis(duration=1.0, checkpoint_every=1000, progress=True)
    scene = write_scene(tmp_path / "s.toml", small_scene(analysis))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "beamdamp", "simulate", str(scene), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = []
    for line in proc.stderr:              # progress lines: the run is in its time loop
        seen.append(line)
        if line.startswith("transient:") and "%" in line:
            proc.send_signal(signal.SIGINT)
            break
    rest = proc.stderr.read()
    assert proc.wait(timeout=120) == 130, seen + [rest]
    last = [line for line in rest.strip().splitlines() if not line.startswith("transient:")]   # progress
    assert len(last) == 1 and "Traceback" not in rest, rest
    assert "interrupted (SIGINT) at step" in last[0] and f"-o {out} --resume" in last[0]
    step, of = (int(x) for x in last[0].split("at step ")[1].split()[:3:2])
    assert 0 < step < of
    partial = json.loads((out / "manifest.json").read_text())["files"]
    assert "transient_checkpoint.npz" in partial and "transient.csv" in partial

    assert main(["simulate", str(scene), "-o", str(out), "--resume", "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["resumed_from_step"] == step
    reference = beamdamp.run(small_scene(dict(analysis, progress=False)), tmp_path / "reference")
    assert (out / "transient.csv").read_bytes() == (tmp_path / "reference" / "transient.csv").read_bytes()
    assert summary["energy"] == reference["energy"]


def test_absurd_meshes_and_frequencies_are_refused_before_any_allocation(tmp_path, capsys):
    data = small_scene()
    data["model"]["elements"] = 10**9               # took > 20 GB of memory before failing
    line = one_line_error(["simulate", write_scene(tmp_path / "a.toml", data), "-o", tmp_path / "a"], capsys)
    assert "model.elements must be <= 100000" in line
    data = small_scene({"type": "frf", "f_min": 1.0, "f_max": 1e300})
    data["materials"]["core"] = {"model": "viscoelastic", "G": 1e6, "eta": 0.5, "density": 1000}
    line = one_line_error(["simulate", write_scene(tmp_path / "b.toml", data), "-o", tmp_path / "b"], capsys)
    assert "analysis.f_max must be <= 1e+09 Hz" in line


def test_more_vtk_frames_than_steps_is_one_per_step(tmp_path):
    data = small_scene(decay_analysis(duration=0.005, vtk_frames=10**9), output={"vtk": True, "plots": False})
    summary = beamdamp.run(data, tmp_path / "out")
    assert len(list((tmp_path / "out" / "transient").glob("frame_*.vtu"))) == summary["steps"] + 1


def test_first_run_says_it_compiles(tmp_path, capsys, monkeypatch):
    import beamdamp.nonlinear.transient as transient

    cache = tmp_path / "cache"
    cache.mkdir()
    assert not transient.kernels_cached(cache)
    (cache / "kernels.energy_consistent_run-356.py311.nbi").write_bytes(b"")
    assert transient.kernels_cached(cache)
    monkeypatch.setattr(transient, "kernels_cached", lambda **scheme: False)
    beamdamp.run(small_scene(decay_analysis(progress=True)), tmp_path / "out")
    assert "compiling kernels (first run, ~15 s)" in capsys.readouterr().err
    beamdamp.run(small_scene(decay_analysis(progress=False)), tmp_path / "quiet")
    assert "compiling" not in capsys.readouterr().err


def test_a_run_that_mostly_substeps_says_what_it_costs(tmp_path, capsys, monkeypatch):
    """A strict error_tol halves most steps: one line on stderr after the first steps and one
    summary warning, whose cost ratio is the count of trial steps Newmark really solved."""
    from beamdamp.newmark import Newmark

    trials = []
    solve = Newmark._try_step
    monkeypatch.setattr(Newmark, "_try_step", lambda nm, dt: trials.append(dt) or solve(nm, dt))
    summary = beamdamp.run(small_scene(decay_analysis(duration=0.003, error_tol=0.1, progress=True)),
                           tmp_path / "strict")
    [warning] = [w for w in summary["warnings"] if "step halvings" in w]
    assert summary["substeps"] > summary["steps"] and "analysis.error_tol = 0.1" in warning
    assert f"~{len(trials) / summary['steps']:.0f}x the steps" in warning, (len(trials), warning)
    early = [line for line in capsys.readouterr().err.splitlines() if "step halvings in 10 steps" in line]
    assert len(early) == 1 and "error_tol" in early[0]
    relaxed = beamdamp.run(small_scene(decay_analysis(duration=0.003, error_tol=1.0, progress=True)),
                           tmp_path / "relaxed")
    assert not any("halvings" in w for w in relaxed.get("warnings", []))
    assert "halvings" not in capsys.readouterr().err


def test_progress_lines_every_tenth():
    import io

    from beamdamp.output.progress import Progress

    stream = io.StringIO()
    with Progress(1000, "demo", "step", initial=250, stream=stream) as bar:
        for _ in range(15):
            bar.update(50)
    lines = stream.getvalue().splitlines()
    assert [line.split("(")[1].split()[0] for line in lines] == ["30", "40", "50", "60", "70", "80", "90", "100"]
    assert "\r" not in stream.getvalue() and lines[-1].startswith("demo: 1000/1000 steps")


def test_transient_mistakes_are_one_line(tmp_path, capsys, monkeypatch):
    bad_kind = small_scene(decay_analysis(excitation={"kind": {}, "amplitude": 1e-3}))
    line = one_line_error(["simulate", write_scene(tmp_path / "a.toml", bad_kind), "-o", tmp_path / "a"], capsys)
    assert "analysis.excitation.kind must be one of" in line           # was TypeError: unhashable
    tiny_rtol = small_scene(decay_analysis(rtol=1e-300))
    line = one_line_error(["simulate", write_scene(tmp_path / "b.toml", tiny_rtol), "-o", tmp_path / "b"], capsys)
    assert "analysis.rtol must be in [1e-14, 0.1]" in line

    import beamdamp.nonlinear.transient as transient
    from beamdamp.newmark import NewtonDivergence

    def diverge(*args, **kwargs):
        raise NewtonDivergence("Newton did not converge at t = 0.01 s")

    monkeypatch.setattr(transient, "simulate", diverge)
    line = one_line_error(["simulate", write_scene(tmp_path / "c.toml", small_scene(decay_analysis())),
                           "-o", tmp_path / "c"], capsys)
    assert "Newton did not converge" in line and "analysis.time_step" in line and "rtol" in line


def test_a_run_that_fails_before_writing_leaves_no_folder(tmp_path, capsys):
    data = small_scene({"type": "modal", "modes": 1000})          # refused inside the analysis
    scene = write_scene(tmp_path / "s.toml", data)
    one_line_error(["simulate", scene, "-o", tmp_path / "out"], capsys)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("analysis, key", [
    ({"type": "modal", "modes": 2, "amplitudes": [1e-3, 1e300]}, "analysis.amplitudes = 1e+300 m exceeds"),
    ({"type": "sweep", "parameter": "materials.core.P", "values": [1e3, 1e4], "mode": 1, "target_amplitude": 10.0},
     "analysis.target_amplitude = 10 m exceeds"),
    (decay_analysis(excitation={"kind": "initial-deflection", "amplitude": 1e12}), "analysis.excitation.amplitude"),
])
def test_deflections_larger_than_the_beam_are_refused(tmp_path, capsys, analysis, key):
    scene = write_scene(tmp_path / "s.toml", small_scene(analysis))       # was ZeroDivisionError (1e300)
    assert key in one_line_error(["simulate", scene, "-o", tmp_path / "out"], capsys)


TRANSIENT_KEYS = [
    ("duration", 0.02), ("time_step", 2e-4), ("steps_per_period", 50), ("scheme", "hht"), ("theta", 0.005),
    ("alpha", -0.05), ("rtol", 1e-7), ("error_tol", 1e-6), ("response_at", [0.1]), ("vtk_frames", 3),
    ("checkpoint_every", 10), ("excitation.amplitude", 1e-3), ("excitation.mode", 1), ("excitation.kind", "impulse"),
    ("excitation.force", 0.05), ("excitation.frequency", 60.0), ("excitation.x", 0.2), ("excitation.pulse", 1e-3),
]
transient_mutation = st.sampled_from(TRANSIENT_KEYS).flatmap(
    lambda kv: st.tuples(st.just(kv[0]), st.one_of(odd_values, _scaled(kv[1]))))


def _number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(changes=st.lists(transient_mutation, min_size=1, max_size=2))
def test_any_transient_scene_gives_finite_accounts_or_one_line(tmp_path_factory, changes):
    """The same contract over the transient keys (runs kept short: at most ~2e4 steps)."""
    import contextlib
    import io

    from hypothesis import assume

    analysis = decay_analysis()
    for path, value in changes:
        table, key = (analysis["excitation"], path.split(".")[1]) if "." in path else (analysis, path)
        table[key] = value
    duration, dt, spp = analysis.get("duration"), analysis.get("time_step", "auto"), analysis["steps_per_period"]
    assume(not (_number(duration) and duration > 0.05))
    assume(not (_number(dt) and 0 < dt < 2e-6))
    assume(not (_number(spp) and spp > 400))
    # A checkpoint costs ~20 ms (an atomic, synced write): every step of a 1e4-step run is minutes.
    checkpoint, lengthened = analysis.get("checkpoint_every"), {"duration", "time_step", "steps_per_period"}
    assume(not (_number(checkpoint) and 0 < checkpoint < 100 and lengthened & {path for path, _ in changes}))
    # A strict error_tol halves every step up to 8 times (256 Python-driven substeps a step): 1e-6 took 86 s;
    # over the first 16 steps 1e-3 still halves ~19 times a step; 1e-2 over the 79 steps ~2.6 times (~9.5 at
    # amplitude 0.1: 19 s on a busy machine); every step is then Python-driven, so no lengthened run either.
    error_tol = analysis.get("error_tol")
    assume(not (_number(error_tol) and (0 < error_tol < 1e-2 or lengthened & {path for path, _ in changes})))
    work = tmp_path_factory.mktemp("prop")
    try:
        scene = write_scene(work / "s.toml", small_scene(analysis))
    except (TypeError, ValueError):
        return
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["simulate", str(scene), "-o", str(work / "out")])
    lines = [line for line in err.getvalue().strip().splitlines() if not line.startswith("transient:")]
    if code == 0:
        energy = json.loads((work / "out" / "summary.json").read_text())["energy"]
        assert all(np.isfinite(energy[k]) for k in ("work_in", "kinetic", "elastic", "dissipated"))
        return
    assert code == 2 and len(lines) == 1 and lines[0].startswith("beamdamp simulate: error:"), lines
    named = {part for path, _ in changes for part in path.split(".")} | {"analysis"}
    assert any(word in lines[0] for word in named), (changes, lines[0])


def test_a_file_the_system_refuses_is_one_line(tmp_path, capsys, monkeypatch):
    import errno

    import beamdamp.runner

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(tmp_path / "out" / "summary.json"))

    monkeypatch.setattr(beamdamp.runner, "_run", read_only)
    scene = write_scene(tmp_path / "s.toml", small_scene())
    line = one_line_error(["simulate", scene, "-o", tmp_path / "out"], capsys)
    assert "Read-only file system" in line and "summary.json" in line
