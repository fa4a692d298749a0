"""`beamdamp material from-grains` / dem.campaign: the spec contract, a tiny campaign on a two-worker
LocalCluster (campaign.json against its run folders), resume, a failing case, an unreachable scheduler.

The tiny campaign (64 grains, phi-controlled, two amplitudes, one seed) is shared by the module;
each test that needs to change it works on a copy.
"""

import dataclasses
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from beamdamp.cli import main
from dem.campaign import (CAMPAIGN_FORMAT, SCHEMA, campaign_cases, normalize_spec, read_spec, run_campaign,
                          spec_hash)
from dem.protocol import ShearInputs

ROOT = Path(__file__).resolve().parents[2]

TINY = """\
format = "beamdamp-grains/1"
[state]
phi = [0.64]
[campaign]
gamma_m = [1e-3, 1e-2]
seeds = 1
n = 64
cycles = 2
inertial_number = 1e-2
[numerics]
samples_per_cycle = 16
compression_speed = 1e-3
"""


def _raw(**tables):
    raw = {"format": "beamdamp-grains/1"}
    for table, keys in tables.items():
        raw[table] = keys
    return raw


# --- the spec ---------------------------------------------------------------------------------


def test_defaults_are_the_glass_bead_example():
    """A spec with nothing but its format is the documented example, key for key."""
    assert normalize_spec(_raw()) == read_spec(ROOT / "examples" / "glass_beads_30kPa.toml")
    quick = read_spec(ROOT / "examples" / "glass_beads_30kPa_quick.toml")
    assert quick["campaign"]["n"] == 250 and quick["campaign"]["seeds"] == 1


def test_numerics_defaults_are_the_protocol_defaults():
    defaults = {f.name: f.default for f in dataclasses.fields(ShearInputs)}
    for name, key in SCHEMA["numerics"].items():
        assert key.default == defaults[name], name


@pytest.mark.parametrize("raw, words", [
    ({"format": "beamdamp-grains/2"}, ["format"]),
    ({}, ["format"]),
    (_raw(grain={}), ["'grain'"]),
    (_raw(grains={"young": 1e9}), ["[grains]", "'young'"]),
    (_raw(grains={"E": -1.0}), ["[grains] E", "> 0"]),
    (_raw(grains={"E": "63e9"}), ["[grains] E", "number"]),
    (_raw(grains={"nu": 0.5}), ["[grains] nu", "(-1, 0.5)"]),
    (_raw(grains={"rho": 0}), ["[grains] rho"]),
    (_raw(grains={"mu": -0.1}), ["[grains] mu", ">= 0"]),
    (_raw(grains={"radius": 0.0}), ["[grains] radius"]),
    (_raw(grains={"polydispersity": 1.0}), ["[grains] polydispersity", "[0, 1)"]),
    (_raw(state={"pressure": []}), ["[state] pressure", "at least one"]),
    (_raw(state={"pressure": [30e3, -1.0]}), ["[state] pressure", "> 0"]),
    (_raw(state={"pressure": [30e3, 30e3]}), ["[state] pressure", "twice"]),
    (_raw(state={"phi": [0.9]}), ["[state] phi", "[0.58, 0.75]"]),
    (_raw(state={"phi": [0.64], "pressure": [1e4]}), ["[state]", "not both"]),
    (_raw(campaign={"gamma_m": [1e-3, 1.5]}), ["[campaign] gamma_m", "(0, 1)"]),
    (_raw(campaign={"seeds": 0}), ["[campaign] seeds", ">= 1"]),
    (_raw(campaign={"seeds": 1.5}), ["[campaign] seeds", "integer"]),
    (_raw(campaign={"n": 4}), ["[campaign] n", ">= 8"]),
    (_raw(campaign={"n": True}), ["[campaign] n", "integer"]),
    (_raw(campaign={"cycles": 1}), ["[campaign] cycles", ">= 2"]),
    (_raw(campaign={"inertial_number": 0.0}), ["[campaign] inertial_number", "(0, 1]"]),
    (_raw(numerics={"samples_per_cycle": 4}), ["[numerics] samples_per_cycle", ">= 8"]),
    (_raw(numerics={"skip_cycles": 3}), ["[numerics] skip_cycles", "cycles"]),
    (_raw(numerics={"dt_factor": 100.0}), ["[numerics] dt_factor"]),
    (_raw(numerics={"compression_speed": 1.0}), ["[numerics] compression_speed", "(0, 0.1]"]),
    (_raw(numerics={"max_hours": 0}), ["[numerics] max_hours", "> 0"]),
    (_raw(numerics={"compression_mu": -0.1}), ["[numerics] compression_mu", ">= 0"]),
    (_raw(state={"pressure": [1e12]}), ["[state] pressure", "E"]),  # the protocol's P/E range, named by key
])
def test_bad_spec_names_the_key(raw, words):
    with pytest.raises(ValueError) as info:
        normalize_spec(raw)
    for word in words:
        assert word in str(info.value), (word, str(info.value))


def test_spec_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("format = \n")
    with pytest.raises(ValueError, match="not valid TOML"):
        read_spec(bad)
    with pytest.raises(FileNotFoundError):
        read_spec(tmp_path / "missing.toml")


def test_cases_and_hash_do_not_depend_on_list_order():
    a = normalize_spec(_raw(campaign={"gamma_m": [1e-2, 1e-4], "seeds": 2}))
    b = normalize_spec(_raw(campaign={"gamma_m": [1e-4, 1e-2], "seeds": 2}))
    assert spec_hash(a) == spec_hash(b)
    cases = campaign_cases(a)
    assert len(cases) == 4 and len({c["folder"] for c in cases}) == 4
    assert len({c["preparation"] for c in cases}) == 2  # one preparation per (state, seed)


def test_help_states_every_key_and_default(capsys):
    with pytest.raises(SystemExit):
        main(["material", "from-grains", "--help"])
    out = capsys.readouterr().out
    for table, keys in SCHEMA.items():
        assert f"[{table}]" in out
        for name in keys:
            assert f"    {name} = " in out, name
    for word in ("LocalCluster", "dask scheduler", "dask worker", "dask-jobqueue", "--resume"):
        assert word in out


def test_docs_state_every_key():
    text = (ROOT / "docs" / "material-from-grains.md").read_text()
    for table, keys in SCHEMA.items():
        for name in keys:
            assert f"`[{table}] {name}`" in text, (table, name)


def test_top_level_help_does_not_import_dem():
    code = "import sys; from beamdamp.cli import build_parser; build_parser(); print('dem' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


# --- a tiny campaign ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny campaign run through the CLI on a LocalCluster of two workers: (spec path, OUTDIR, stdout)."""
    base = tmp_path_factory.mktemp("campaign")
    spec = base / "tiny.toml"
    spec.write_text(TINY)
    outdir = base / "out"
    import contextlib
    import io

    import dem.campaign

    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), pytest.MonkeyPatch.context() as patch:
        # the fit across amplitudes is tested apart (test_fit_writes_material), on a copy
        patch.setattr(dem.campaign, "fit_material", lambda campaign, outdir, overwrite=False: {"skipped": "test"})
        code = main(["material", "from-grains", str(spec), "-o", str(outdir), "--workers", "2"])
    assert code == 0, buffer.getvalue()
    return spec, outdir, buffer.getvalue()


def _campaign(outdir):
    return json.loads((Path(outdir) / "campaign.json").read_text())


def _run(folder):
    return json.loads((Path(folder) / "run.json").read_text())


def test_campaign_json_agrees_with_its_run_folders(tiny):
    spec_path, outdir, out = tiny
    campaign = _campaign(outdir)
    assert campaign["format"] == CAMPAIGN_FORMAT
    assert campaign["spec"] == read_spec(spec_path) and campaign["spec_hash"] == spec_hash(campaign["spec"])
    assert campaign["version"]
    assert sorted(c["gamma_m"] for c in campaign["cases"]) == [1e-3, 1e-2]
    (prep,) = {c["preparation"] for c in campaign["cases"]}
    prepared = _run(outdir / prep)
    for case in campaign["cases"]:
        run = _run(outdir / case["folder"])
        assert case["status"] == "done" and run["status"] == "done" and case["error"] is None
        assert case["worker"].startswith("tcp://")
        # the case sheared the shared preparation's relaxed packing at its own amplitude
        assert Path(run["inputs"]["packing"]) == (outdir / prep / "prepared.npz").resolve()
        assert run["inputs"]["gamma_m"] == case["gamma_m"] and run["inputs"]["n"] == 64
        assert case["P_prepared"] == prepared["derived"]["P_relaxed"]
        assert case["P_relaxed"] == run["derived"]["P_relaxed"]
        m = run["metrics"]
        for key, source in (("eta", "eta"), ("e_diss", "e_diss"), ("tau_m", "tau_m"), ("P_mean", "P_mean"),
                            ("Z", "Z_mean")):
            assert case[key] == m[source], key
        assert case["G_secant"] == pytest.approx(m["tau_m"] / case["gamma_m"], rel=1e-15)
        assert case["phi"] == pytest.approx(0.64, abs=1e-9)
        t = case["timing"]
        assert t["submitted"] <= t["started"] <= t["finished"] <= t["received"] and t["task_s"] > 0
    assert "[1/2]" in out and "[2/2]" in out  # stderr is no terminal here: one line per finished case
    assert "G_secant" in out and "0.01" in out and "material fit skipped: test" in out


@pytest.fixture(scope="module")
def fitted(tiny, tmp_path_factory):
    """fit_material (model auto) on a copy of the tiny campaign, once for the module: (copy, its
    result, the fit_campaign result it wrote)."""
    fit_amplitudes = pytest.importorskip("constitutive.fit_amplitudes")
    from dem.campaign import fit_material

    copy = tmp_path_factory.mktemp("fitted") / "out"
    shutil.copytree(tiny[1], copy)
    fits, fit_campaign = [], fit_amplitudes.fit_campaign
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(fit_amplitudes, "fit_campaign", lambda *a, **k: fits.append(fit_campaign(*a, **k)) or fits[-1])
        result = fit_material(_campaign(copy), copy)
    return copy, result, fits[0]


def test_fit_writes_material(fitted, monkeypatch):
    """The integration with constitutive.fit_amplitudes: material.toml with the packing's bulk
    density and the campaign's provenance, plots; an existing material.toml is not overwritten."""
    import tomllib

    import constitutive.fit_amplitudes
    from dem.campaign import fit_material

    copy, result, _ = fitted
    campaign = _campaign(copy)
    assert set(result) == {"material", "plots", "model", "reason", "warnings", "misfits", "excluded"}, result
    assert result["excluded"] == []
    material = tomllib.loads(Path(result["material"]).read_text())
    phi = sum(c["phi"] for c in campaign["cases"]) / len(campaign["cases"])
    assert material["density"] == pytest.approx(campaign["spec"]["grains"]["rho"] * phi, rel=1e-12)
    assert material["provenance"]["spec_hash"] == campaign["spec_hash"]
    assert list(Path(result["plots"]).glob("*.png"))
    written = Path(result["material"]).read_text()
    # the same call again is refused before it fits (a fit takes ~30 s)
    def no_fit(loops, model):
        raise AssertionError("fitted before refusing to overwrite material.toml")

    monkeypatch.setattr(constitutive.fit_amplitudes, "fit_campaign", no_fit)
    with pytest.raises(FileExistsError, match="material.toml"):
        fit_material(campaign, copy)
    assert Path(result["material"]).read_text() == written


def test_material_fit_refits_a_campaign_folder(fitted, tmp_path, capsys):
    """`beamdamp material fit OUTDIR`: the fit again from campaign.json and runs/, no DEM; it prints
    every candidate's per-amplitude misfits and the model choice, and replaces material.toml only with --force."""
    from beamdamp.commands.material import _print_fit

    copy = tmp_path / "out"
    shutil.copytree(fitted[0], copy)
    auto = (copy / "material.toml").read_text()
    assert main(["material", "fit", str(copy), "--model", "masing"]) == 2 and "--force" in capsys.readouterr().err
    assert (copy / "material.toml").read_text() == auto
    assert main(["material", "fit", str(copy), "--model", "masing", "--force"]) == 0
    out = capsys.readouterr().out
    assert "material (masing law)" in out and "model: forced (model = 'masing')" in out
    for candidate in ("masing ", "largest"):
        assert candidate in out
    assert (copy / "material.toml").read_text() != auto
    assert _print_fit(fitted[1]) == 0          # what `material fit OUTDIR --force` prints of an auto fit
    out = capsys.readouterr().out
    assert all(m in out for m in ("dahl", "masing-split", "model: auto"))
    assert main(["material", "fit", str(tmp_path)]) == 2 and "no campaign.json" in capsys.readouterr().err


def test_fit_leaves_out_loops_that_drifted_off_their_pressure(tiny, tmp_path):
    """A case whose mean stress moved by more than 10 % during the shear is not fitted under its key."""
    pytest.importorskip("constitutive.fit_amplitudes")
    from dem.campaign import fit_material

    _, outdir, _ = tiny
    copy = tmp_path / "out"
    shutil.copytree(outdir, copy)
    campaign = _campaign(copy)
    for case in campaign["cases"]:
        case["P_mean"] = 0.5 * case["P_prepared"]  # every loop at half its pressure
    result = fit_material(campaign, copy)
    assert "failed" in result and "drifted" in result["failed"]
    assert len(result["excluded"]) == len(campaign["cases"]) and "-50%" in result["excluded"][0]
    assert not (copy / "material.toml").exists()


def test_existing_outdir_refused_without_resume(tiny, tmp_path):
    spec_path, outdir, _ = tiny
    with pytest.raises(FileExistsError, match=str(outdir)):
        run_campaign(read_spec(spec_path), outdir)
    assert main(["material", "from-grains", str(spec_path), "-o", str(outdir), "--quiet"]) == 2


def test_resume_with_changed_spec_refused_naming_the_key(tiny, tmp_path):
    spec_path, outdir, _ = tiny
    changed = normalize_spec(_raw(state={"phi": [0.64]}, campaign={"gamma_m": [1e-3, 2e-2], "seeds": 1, "n": 64,
                                                                    "cycles": 2, "inertial_number": 1e-2},
                                  numerics={"samples_per_cycle": 16, "compression_speed": 1e-3}))
    with pytest.raises(ValueError, match=r"\[campaign\] gamma_m"):
        run_campaign(changed, outdir, resume=True)


def test_resume_skips_finished_cases(tiny, tmp_path):
    spec_path, outdir, _ = tiny
    copy = tmp_path / "out"
    shutil.copytree(outdir, copy)
    before = {p: p.stat().st_mtime_ns for p in copy.rglob("run.json")}
    start = time.perf_counter()
    campaign = run_campaign(read_spec(spec_path), copy, resume=True, scheduler="tcp://127.0.0.1:9")
    assert time.perf_counter() - start < 5  # nothing to do: no cluster, not even the (unreachable) scheduler
    assert {p: p.stat().st_mtime_ns for p in copy.rglob("run.json")} == before
    assert len(campaign["resumed"]) == 1 and all(c["status"] == "done" for c in campaign["cases"])


def test_failing_case_is_reported_while_an_interrupted_one_resumes(tiny, tmp_path):
    """One case's run.json is corrupt (fails, reported), the other's run is marked interrupted
    (resumed from its checkpoint, bit-identical to the uninterrupted run)."""
    spec_path, outdir, _ = tiny
    copy = tmp_path / "out"
    shutil.copytree(outdir, copy)
    original = _campaign(outdir)
    broken, interrupted = sorted(original["cases"], key=lambda c: c["gamma_m"])
    (copy / broken["folder"] / "run.json").write_text("{ not json")
    run = _run(copy / interrupted["folder"])
    run.update(status="running", metrics=None)
    (copy / interrupted["folder"] / "run.json").write_text(json.dumps(run))
    campaign = run_campaign(read_spec(spec_path), copy, resume=True, workers=2)
    by_folder = {c["folder"]: c for c in campaign["cases"]}
    failed, resumed = by_folder[broken["folder"]], by_folder[interrupted["folder"]]
    assert failed["status"] == "failed" and "JSONDecodeError" in failed["error"]
    assert resumed["status"] == "done" and resumed["eta"] == interrupted["eta"]
    assert resumed["tau_m"] == interrupted["tau_m"]
    assert _campaign(copy)["cases"] == campaign["cases"]  # written as it went


def test_a_folder_being_run_is_refused(tmp_path):
    """While one task holds a run folder's lock, another task on it fails at once, writing nothing."""
    import fcntl

    from dem.campaign import prepare_task, preparation_inputs

    spec = normalize_spec(_raw(state={"phi": [0.64]}, campaign={"n": 8, "seeds": 1}))
    folder = tmp_path / "preparations" / "phi0.64_seed0"
    (tmp_path / "locks").mkdir()
    (tmp_path / "preparations").mkdir()
    with open(tmp_path / "locks" / "phi0.64_seed0.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(RuntimeError, match="being run by another task"):
            prepare_task(preparation_inputs(spec, 0.64, 0), str(folder))
    assert not folder.exists()


def test_unreachable_scheduler_fails_within_10_s(tmp_path, capsys):
    spec = tmp_path / "tiny.toml"
    spec.write_text(TINY)
    start = time.perf_counter()
    code = main(["material", "from-grains", str(spec), "-o", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:9"])
    assert time.perf_counter() - start < 10
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "tcp://127.0.0.1:9" in err
    assert not (tmp_path / "out").exists()


def test_cost_estimate_printed_and_within_its_factor(tiny):
    """The command prints the campaign's estimate before it starts (dem.campaign.estimate_campaign:
    dem.protocol.estimate_cost of every preparation and case); its steps are within 2x of the steps
    the tiny campaign took (the preparation's, and each case's beyond the preparation it continues)."""
    from dem.campaign import estimate_campaign

    spec_path, outdir, out = tiny
    assert "estimate: 1 preparations and 2 cases" in out and "CPU-min" in out and "on 2 workers" in out
    campaign = _campaign(outdir)
    (prep,) = {c["preparation"] for c in campaign["cases"]}
    prepared = _run(outdir / prep)["performance"]["total_steps"]
    measured = prepared + sum(_run(outdir / c["folder"])["performance"]["total_steps"] - prepared
                              for c in campaign["cases"])
    est = estimate_campaign(read_spec(spec_path), 2)
    assert 0.5 < est["total_steps"] / measured < 2.0
