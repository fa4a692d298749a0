"""End to end: examples through beamdamp.run and `beamdamp simulate`, outputs opened as a user would."""

import json
from pathlib import Path

import numpy as np
import pytest

import beamdamp
from beamdamp.cli import main


EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.fixture(scope="module")
def ss_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ss") / "out"
    assert main(["simulate", str(EXAMPLES / "ss_benchmark.toml"), "-o", str(out)]) == 0
    return out


def test_summary_of_the_ss_example(ss_run, exact_ss):
    summary = json.loads((ss_run / "summary.json").read_text())
    assert summary["format"] == 1 and summary["scene"] == "aluminium-elastomer-ss"
    assert summary["model"]["kind"] == "beam1d" and "beam1d" in summary["fidelity"]["model"]
    assert summary["fidelity"]["choice"] == "linear"
    assert summary["rigid_modes"]["count"] == 1
    modes = summary["modes"]
    assert [m["index"] for m in modes] == list(range(1, 7))
    assert all(m["kind"] == "bending" for m in modes)
    geometry = dict(length=0.3, width=0.02, h_bottom=1e-3, h_core=0.5e-3, h_top=1e-3, E_bottom=70e9,
                    E_top=70e9, rho_bottom=2700.0, rho_core=1000.0, rho_top=2700.0)
    lam = exact_ss(1, 1e6 * (1 + 0.5j), **geometry)
    assert modes[0]["frequency_hz"] == pytest.approx(np.sqrt(lam.real) / (2 * np.pi), rel=1e-4)
    assert modes[0]["loss_factor"] == pytest.approx(lam.imag / lam.real, rel=1e-3)
    assert modes[0]["mse"]["loss_factor_difference"] > 0  # MSE overestimates at eta_core = 0.5
    for name in summary["files"]:
        assert (ss_run / name).is_file()


def test_vtk_series_opens_in_pyvista(ss_run):
    import pyvista as pv

    series = pv.get_reader(str(ss_run / "modes.pvd"))
    assert len(series.time_values) == 6
    mesh = pv.read(ss_run / "modes" / "mode_01.vtu")
    assert mesh.n_cells == 80 * 4 * 5  # 4 cells per element along x, 2 + 1 + 2 through the thickness
    disp = mesh.point_data["displacement"]
    assert np.abs(disp[:, 2]).max() == pytest.approx(1.0, rel=1e-6)  # normalised deflection
    x = mesh.points[:, 0]
    # first mode of a simply supported beam: w ~ sin(pi x / L) up to the shear-induced correction
    np.testing.assert_allclose(disp[:, 2], np.sin(np.pi * x / 0.3) * np.sign(disp[:, 2].sum()), atol=1e-3)
    core = mesh.cell_data["layer"] == 1
    gamma = mesh.cell_data["core_shear_strain"]
    assert np.abs(gamma[core]).max() > 0 and np.all(gamma[~core] == 0)
    assert "core_shear_stress" in mesh.cell_data
    assert (ss_run / "modes.png").stat().st_size > 1000


def test_outputs_are_not_overwritten_without_force(ss_run, capsys):
    assert main(["simulate", str(EXAMPLES / "ss_benchmark.toml"), "-o", str(ss_run)]) == 2
    assert "use --force" in capsys.readouterr().err


def test_frf_example_through_the_python_api(tmp_path):
    scene = beamdamp.load_scene(EXAMPLES / "elastomer_cantilever.toml")
    scene.analysis["n_frequencies"] = 150  # the example's grid, coarser to keep the test fast
    summary = beamdamp.run(scene, tmp_path / "out")
    tip = [p for p in summary["peaks"] if p["response_at"] == pytest.approx(0.1778)]
    assert len(tip) >= 3
    # the half-power estimate of the first peak is close to the complex-mode loss factor
    from beamdamp.analyses import core_modulus
    from beamdamp.analyses.modal import solve_modes
    from beamdamp.scene import build_beam1d

    beam = build_beam1d(scene)
    modes = solve_modes(beam, core_modulus(scene, beam), 2)
    assert tip[0]["frequency_hz"] == pytest.approx(modes.frequency_hz[0], rel=0.02)
    assert tip[0]["loss_factor"] == pytest.approx(modes.loss_factor[0], rel=0.05)
    rows = (tmp_path / "out" / "frf.csv").read_text().splitlines()
    assert len(rows) == 151 and rows[0].startswith("frequency_hz,re_0.1778")
    assert (tmp_path / "out" / "ods.pvd").is_file() and (tmp_path / "out" / "frf.png").is_file()


def test_scene_from_dict_and_bad_scene_exit_code(tmp_path, capsys):
    import tomllib

    data = tomllib.loads((EXAMPLES / "ss_benchmark.toml").read_text())
    data["analysis"] = {"type": "modal", "modes": 2}
    data["output"] = {"vtk": False, "plots": False}
    summary = beamdamp.run(data, tmp_path / "dict")
    assert len(summary["modes"]) == 2 and summary["files"] == ["summary.json"]
    bad = tmp_path / "bad.toml"
    bad.write_text((EXAMPLES / "ss_benchmark.toml").read_text().replace("thickness = 0.5e-3", "thickness = -1"))
    assert main(["simulate", str(bad), "-o", str(tmp_path / "x")]) == 2
    assert "layers.core.thickness must be > 0 (got -1)" in capsys.readouterr().err


def test_base_excitation_transmissibility(tmp_path):
    import tomllib

    data = tomllib.loads((EXAMPLES / "ss_benchmark.toml").read_text())
    data["model"]["elements"] = 20
    data["analysis"] = {"type": "frf", "excitation": "base", "frequencies": [0.01, 1.0, 45.51],
                        "refine_peaks": False}
    data["output"] = {"vtk": False, "plots": False}
    summary = beamdamp.run(data, tmp_path / "base")
    assert summary["quantity"] == "transmissibility"
    rows = [line.split(",") for line in (tmp_path / "base" / "frf.csv").read_text().splitlines()[1:]]
    T = np.array([float(r[3]) for r in rows])  # |T| at mid-span
    assert T[0] == pytest.approx(1.0, abs=1e-6)  # quasi-static: the beam follows its supports
    # at the first resonance (45.51 Hz, eta_1 = 0.2147) one mode dominates: |T| = participation
    # (4/pi for a uniform simply supported beam) / eta_1, the other modes add ~1 %
    assert T[2] == pytest.approx(4 / np.pi / 0.2147, rel=0.03)


def test_help_lists_simulate(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    assert "beamdamp simulate examples/ss_benchmark.toml" in capsys.readouterr().out


def test_help_covers_every_analysis(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = capsys.readouterr().out
    for analysis in ("modal", "frf", "transient", "sweep"):
        assert f"\n  {analysis} " in text, analysis
    for example in ("ss_benchmark", "granular_cantilever", "elastomer_cantilever", "granular_cantilever_decay",
                    "granular_pressure_sweep"):
        assert f"beamdamp simulate examples/{example}.toml" in text, example
    for words in ("amplitudes", "force =", "summary.json", "peak_loss_factor", "balance_error", "best", "frf.csv"):
        assert words in text, words


def test_printout_and_summary_name_model_law_and_fidelity(ss_run, capsys):
    summary = json.loads((ss_run / "summary.json").read_text())
    assert summary["law"]["material"] == "core" and summary["law"]["material_model"] == "viscoelastic"
    assert summary["law"]["class"] == "Viscoelastic" and summary["law"]["eta"] == 0.5
    assert main(["simulate", str(EXAMPLES / "ss_benchmark.toml"), "-o", str(ss_run), "--force"]) == 0
    out = capsys.readouterr().out
    assert "core law: core (viscoelastic, Viscoelastic)" in out and "fidelity: linear (requested auto): the core law is linear" in out
    assert "mode  1        45.512 Hz  loss factor 0.2147  bending" in out
    assert f"wrote {ss_run}/summary.json: keys " in out and "modes/ (6 files)" in out


def test_a_material_file_is_not_a_scene(tmp_path, capsys):
    assert main(["simulate", str(EXAMPLES / "granular_material.toml"), "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "is a material file" in err and 'model = "file"' in err


def test_write_vtu_carries_extra_fields(tmp_path):
    import pyvista as pv

    from beamdamp.beam1d import Beam1D
    from beamdamp.output.vtk import write_vtu

    beam = Beam1D(length=0.3, width=0.02, h_bottom=1e-3, h_core=1e-3, h_top=1e-3, E_bottom=70e9, E_top=70e9,
                  rho_bottom=2700.0, rho_core=1000.0, rho_top=2700.0, support="cantilever", n_elements=4)
    u = np.linspace(0.0, 1e-3, beam.n)
    n_cells, n_points = 4 * 4 * 5, (4 * 4 + 1) * 6
    values_q = np.arange(beam.x_core.size, dtype=float) + 1.0
    path = write_vtu(tmp_path / "a.vtu", beam, u, core_data={"core_shear_stress": values_q, "q_index": values_q},
                     cell_data={"cell_id": np.arange(n_cells)}, point_data={"temperature": np.ones(n_points)})
    mesh = pv.read(path)
    core = mesh.cell_data["layer"] == 1
    assert np.all(mesh.cell_data["q_index"][~core] == 0) and set(mesh.cell_data["q_index"][core]) <= set(values_q)
    np.testing.assert_array_equal(mesh.cell_data["core_shear_stress"], mesh.cell_data["q_index"])
    assert list(mesh.cell_data["cell_id"]) == list(range(n_cells))
    assert np.all(mesh.point_data["temperature"] == 1) and "displacement" in mesh.point_data
    with pytest.raises(ValueError, match="cell data 'bad'"):
        write_vtu(tmp_path / "b.vtu", beam, u, cell_data={"bad": np.ones(3)})


def test_a_run_holds_blas_to_one_thread(monkeypatch, tmp_path):
    """SuperLU's small dense blocks run 30x slower on OpenBLAS's threads (docs/design.md): inside a
    run BLAS has one thread whatever the caller set."""
    from threadpoolctl import threadpool_info, threadpool_limits

    import beamdamp.runner as runner

    seen = []

    def record(scene, outdir, log):
        seen.extend(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")
        return {}

    monkeypatch.setattr(runner, "_run", record)
    with threadpool_limits(limits=2, user_api="blas"):
        outside = [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]
        beamdamp.run(EXAMPLES / "ss_benchmark.toml", tmp_path / "out")
    assert seen and set(seen) == {1}
    assert max(outside) == 2   # the limit above took effect, so the test can fail
