"""The granular examples run end to end and honour the summary.json contract of issue 7."""

from pathlib import Path

import numpy as np
import pytest

import constitutive

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

needs_laws = pytest.mark.skipif(
    not (hasattr(constitutive, "LinearElastic") and hasattr(constitutive, "predict_details")
         and hasattr(constitutive.DahlLaw, "complex_modulus")),
    reason="needs constitutive's LinearElastic, predict_details and complex_modulus")


def run(name, tmp_path):
    import beamdamp.runner

    return beamdamp.runner.run(EXAMPLES / name, tmp_path / "out")


@needs_laws
def test_granular_cantilever_curves(tmp_path):
    s = run("granular_cantilever.toml", tmp_path)
    assert s["fidelity"]["choice"] in ("equivalent-linear", "linear")
    assert s["fidelity"]["reason"] and "expected_error" in s["fidelity"]
    if s["fidelity"]["choice"] == "equivalent-linear":      # the measured trade is quoted
        assert s["fidelity"]["expected_error"]["loss_factor"] > 0
        assert "measured" in s["fidelity"]["expected_error"]["source"]
    for mode in s["modes"]:
        curve = mode["curve"]
        assert len(curve) == 12
        assert all(set(("amplitude", "frequency_hz", "loss_factor")) <= set(c) for c in curve)
        f = [c["frequency_hz"] for c in curve]
        assert f[-1] < f[0]                                  # softening with amplitude
    eta = [c["loss_factor"] for c in s["modes"][0]["curve"]]
    assert max(eta) > 0.05                                   # the high-damping range is reached
    xi_min, xi_max = s["fidelity"]["xi_range"]
    assert xi_min < 0.05 and xi_max > 0.5
    assert (tmp_path / "out" / "amplitude_curves.png").is_file()
    assert s["law"]["material_model"] == "granular" and s["law"]["class"] == "DahlLaw"
    top = s["modes"][0]["peak_loss_factor"]
    assert top["loss_factor"] == max(eta) and not top["at_range_end"]
    # the printout: G_T modes labelled as the small-amplitude limit, no "loss factor 0", the table
    from beamdamp.output.summary import headline

    text = "\n".join(headline(s))
    assert "small-amplitude limit" in text and "loss factor 0 " not in text
    assert "versus amplitude" in text and f"peak loss factor {top['loss_factor']:.4g}" in text
    assert "fidelity: " + s["fidelity"]["choice"] in text and "core law: glass-beads (granular, DahlLaw)" in text


@needs_laws
def test_granular_cantilever_decay(tmp_path):
    s = run("granular_cantilever_decay.toml", tmp_path)
    e = s["energy"]
    assert set(("work_in", "kinetic", "elastic", "dissipated", "balance_error")) <= set(e)
    assert e["balance_error"] < 5e-3
    assert s["decay"] and all(set(("amplitude", "frequency_hz", "loss_factor")) <= set(d) for d in s["decay"])
    out = tmp_path / "out"
    for f in ("transient.csv", "transient.pvd", "response.png", "decay_curves.png", "core_loop.png"):
        assert (out / f).is_file(), f
    data = np.genfromtxt(out / "transient.csv", delimiter=",", names=True)
    assert data.size == s["steps"] + 1
    import pyvista as pv

    frames = sorted((out / "transient").glob("frame_*.vtu"))
    assert len(frames) == 30
    mesh = pv.read(frames[5])
    assert "core_dissipation_density" in mesh.cell_data and "core_shear_stress" in mesh.cell_data
    assert mesh.cell_data["core_dissipation_density"].max() > 0
    from beamdamp.output.summary import headline

    text = "\n".join(headline(s))
    assert f"balance error {e['balance_error']:.2g}" in text and "free decay (peak envelope" in text
    assert f"{s['decay'][0]['loss_factor']:11.4g}" in text and "fidelity: transient" in text


@needs_laws
def test_granular_material_file(tmp_path):
    s = run("granular_material_file.toml", tmp_path)
    assert s["core_material"]["source"].endswith("granular_material.toml")
    assert len(s["modes"][0]["curve"]) == 6


@needs_laws
def test_granular_pressure_sweep(tmp_path):
    s = run("granular_pressure_sweep.toml", tmp_path)
    eta = [r["loss_factor"] for r in s["sweep"]]
    assert len(eta) == 13
    assert not s["best"]["at_range_end"]                     # an interior optimum pressure
    assert 1e3 < s["best"]["value"] < 1e6
    assert s["fidelity"]["choice"] == "equivalent-linear" and "xi" in s["sweep"][0]
    assert s["law"]["material"] == "glass-beads"
    from beamdamp.output.summary import headline

    text = "\n".join(headline(s))
    assert f"best materials.glass-beads.P = {s['best']['value']:.4g}" in text and len(text.splitlines()) > 13


@pytest.mark.skipif(not hasattr(constitutive, "LinearElastic"), reason="needs constitutive.LinearElastic")
def test_transient_scene_errors_name_the_key(tmp_path):
    from beamdamp.scene import scene_from_dict

    base = small_scene({"type": "transient", "duration": 0.1, "time_step": -1.0,
                        "excitation": {"kind": "initial-deflection", "amplitude": 1e-4}})
    with pytest.raises(ValueError, match="analysis.time_step"):
        scene_from_dict(base)
    bad = dict(base, materials={"face": base["materials"]["face"],
                                "core": dict(base["materials"]["core"], G_D=-1.0)})
    with pytest.raises(ValueError, match="materials.core.G_D"):
        scene_from_dict(bad)
    exc = dict(base, analysis=dict(base["analysis"], time_step=1e-5,
                                   excitation={"kind": "initial-deflection", "amplitude": 1e-4, "modes": 2}))
    with pytest.raises(ValueError, match="analysis.excitation.modes"):
        scene_from_dict(exc)


def small_scene(analysis, model=None):
    return {
        "format": 1, "name": "small",
        "beam": {"length": 0.3, "width": 0.03, "support": "cantilever"},
        "layers": {"bottom": {"thickness": 1e-3, "material": "face"},
                   "core": {"thickness": 1e-2, "material": "core"},
                   "top": {"thickness": 1e-3, "material": "face"}},
        "materials": {"face": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700},
                      "core": {"model": "dahl", "G_E": 18e6, "G_D": 39e6, "mu_D": 0.14, "P": 3e4,
                               "density": 1490}},
        "model": {"elements": 10, **(model or {})},
        "output": {"vtk": False, "plots": False},
        "analysis": analysis,
    }


@needs_laws
@pytest.mark.parametrize("excitation, key", [
    ({"kind": "initial-velocity", "amplitude": 0.05}, "decay"),
    ({"kind": "harmonic-force", "force": 0.05, "frequency": 60.0}, "steady"),
    ({"kind": "base-acceleration", "acceleration": 2.0, "frequency": 60.0}, "steady"),
    ({"kind": "sine-sweep", "force": 0.05, "f_start": 40.0, "f_end": 100.0}, "sweep_response"),
    ({"kind": "impulse", "impulse": 1e-3, "pulse": 1e-3}, "decay"),
])
def test_every_excitation_runs_and_balances(tmp_path, excitation, key):
    import beamdamp.runner

    s = beamdamp.runner.run(small_scene({"type": "transient", "duration": 0.1, "steps_per_period": 50,
                                         "progress": False, "excitation": excitation}), tmp_path / "o")
    assert s["energy"]["balance_error"] < 1e-8
    assert s["energy"]["work_in"] > 0
    assert s[key]
    assert s["fidelity"]["choice"] == "transient"
    # the timing leaves out the first call (which compiles the kernels on a first run)
    assert 0.0 <= s["first_call_s"] <= s["wall_s"] and s["ms_per_step"] > 0.0


@needs_laws
def test_modal_fidelity_transient_and_linear(tmp_path):
    import beamdamp.runner

    amps = [1e-5, 1e-4]
    tr = beamdamp.runner.run(small_scene({"type": "modal", "modes": 1, "amplitudes": amps},
                                         {"fidelity": "transient"}), tmp_path / "t")
    el = beamdamp.runner.run(small_scene({"type": "modal", "modes": 1, "amplitudes": amps},
                                         {"fidelity": "equivalent-linear"}), tmp_path / "e")
    lin = beamdamp.runner.run(small_scene({"type": "modal", "modes": 1, "amplitudes": amps},
                                          {"fidelity": "linear"}), tmp_path / "l")
    assert tr["fidelity"]["choice"] == "transient" and el["fidelity"]["choice"] == "equivalent-linear"
    c_tr, c_el = tr["modes"][0]["curve"], el["modes"][0]["curve"]
    assert c_tr, "the free decay covered none of the amplitudes"
    for a in c_tr:
        b = next(r for r in c_el if r["amplitude"] == a["amplitude"])
        assert a["frequency_hz"] == pytest.approx(b["frequency_hz"], rel=0.01)
        # pathway check on a 10-element beam; the accuracy trade is measured by the benchmark
        assert a["loss_factor"] == pytest.approx(b["loss_factor"], rel=0.25)
    assert all(r["loss_factor"] == 0.0 for r in lin["modes"][0]["curve"])
    from beamdamp.output.summary import headline

    assert "fidelity linear: the core is taken as elastic" in "\n".join(headline(lin))
    text = "\n".join(headline(tr))
    assert "fidelity: transient" in text and "peak loss factor" in text


@needs_laws
def test_nonlinear_frf_scene(tmp_path):
    import beamdamp.runner

    s = beamdamp.runner.run(small_scene({"type": "frf", "force": 0.02, "f_min": 50, "f_max": 110,
                                         "n_frequencies": 61, "transient_check": [50.0],
                                         "transient_periods": 20}), tmp_path / "f")
    assert s["peaks"] and 0 < s["peaks"][0]["loss_factor"] < 1
    chk = s["transient_check"][0]
    assert abs(chk["difference"]) < 0.1
    with pytest.raises(ValueError, match="analysis.force"):
        beamdamp.runner.run(small_scene({"type": "frf", "f_min": 50, "f_max": 110}), tmp_path / "g")


def test_granular_cantilever_grains_uses_the_campaign_law_and_says_its_limits(tmp_path):
    """The from-grains example: the core is the campaign's Masing law (density from the DEM
    packings), and the summary carries the fit's own warnings and the strain-range check."""
    s = run("granular_cantilever_grains.toml", tmp_path)
    assert s["law"]["material_model"] == "file" and s["law"]["class"] == "MasingLaw"
    text = "\n".join(s["warnings"])
    assert "glass_beads_30kPa_material.toml: " in text and "one seed" in text
    eta = [c["loss_factor"] for c in s["modes"][0]["curve"]]
    assert all(b > a for a, b in zip(eta, eta[1:]))          # Masing: damping grows with amplitude
    assert s["modes"][0]["curve"][0]["loss_factor"] < 0.01 < s["modes"][0]["curve"][-1]["loss_factor"]
