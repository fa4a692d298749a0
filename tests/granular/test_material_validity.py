"""Scene cores with a calibrated validity range: warnings when a run leaves it; granular calibration key."""

import pytest

import beamdamp
from beamdamp.scene import build_material
from constitutive import DahlLaw
from constitutive.material import write_material
from constitutive.masing import MasingLaw

VALIDITY = {"gamma_min": 1e-5, "gamma_max": 1e-4, "pressure_min": 1e4, "pressure_max": 1e5}


def scene(core: dict, amplitudes=(1e-4, 1e-3)) -> dict:
    return {
        "format": 1, "name": "validity",
        "beam": {"length": 0.3, "width": 0.03, "support": "cantilever"},
        "layers": {"bottom": {"thickness": 1e-3, "material": "al"}, "core": {"thickness": 1e-2, "material": "core"},
                   "top": {"thickness": 1e-3, "material": "al"}},
        "materials": {"al": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700}, "core": core},
        "model": {"elements": 6},
        "analysis": {"type": "modal", "modes": 1, "amplitudes": list(amplitudes)},
    }


def test_scene_outside_the_material_validity_warns(tmp_path):
    path = write_material(tmp_path / "m.toml", MasingLaw(2e6, 1e-3, 0.8), density=1500.0, validity=VALIDITY)
    summary = beamdamp.run(scene({"model": "file", "file": str(path)}))
    warnings = summary.get("warnings", [])
    assert any("core strain amplitudes" in w and "leave the strain range" in w and "m.toml" in w for w in warnings)
    assert summary["core_material"]["density_used"] == 1500.0      # the file's density


def test_file_pressure_outside_validity_and_single_pressure_file(tmp_path):
    law = DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4)
    path = write_material(tmp_path / "d.toml", law, density=1500.0, validity=VALIDITY,
                          pressure_dependence={"P_ref": 3e4, "parameters": {"G_D": {"a": 8e6, "b": 0.5},
                                                                            "G_E": {"a": 2e6, "b": 0.5}}})
    core = build_material({"model": "file", "file": str(path), "P": 3e5}, "materials.core")
    assert core.law.P == 3e5 and core.law.G_D == pytest.approx(8e6 * 10**0.5)
    assert any("P = 3e+05 Pa is outside the pressure range" in w for w in core.params["warnings"])
    plain = write_material(tmp_path / "plain.toml", law)
    with pytest.raises(ValueError, match="density"):
        build_material({"model": "file", "file": str(plain)}, "materials.core")
    with pytest.raises(ValueError, match=r"materials.core.P: .*no \[pressure_dependence\]"):
        build_material({"model": "file", "file": str(plain), "P": 1e5, "density": 1.0}, "materials.core")


def test_granular_calibration_key():
    base = {"model": "granular", "E_p": 70e9, "nu_p": 0.25, "mu_p": 0.3, "rho_p": 2500, "P": 3e4,
            "gamma_design": 3e-4}
    core = build_material(base, "materials.core")
    extra = core.params["extrapolation"]
    # P/E_p = 4.3e-7: log10(1e-3 / 4.3e-7) = 3.4 decades below the paper's P/E_p; gamma log10(0.05 / 3e-4)
    # = 2.2 below the paper's smallest amplitude
    assert extra["P_over_E_decades"] == pytest.approx(3.367, abs=0.01)
    assert extra["gamma_m_decades"] == pytest.approx(2.222, abs=0.01)
    assert any("3.4 decade(s) outside" in w for w in core.params["warnings"])
    inside = build_material({**base, "P": 2e8, "gamma_design": 0.05}, "materials.core")
    assert inside.params["warnings"] == []
    # "dem": built with the effective-medium law as a stand-in, which the runner replaces by the
    # campaign's (beamdamp.nonlinear.grains; tests/campaign/test_calibration_dem.py)
    dem = build_material({**base, "calibration": "dem"}, "materials.core")
    assert dem.params["calibration"] == "dem" and dem.params["dem_n"] == 250
    with pytest.raises(ValueError, match="calibration"):
        build_material({**base, "calibration": "fit"}, "materials.core")


def test_sweep_of_the_core_pressure_warns_outside_the_calibrated_pressures(tmp_path):
    law = MasingLaw(5e8, 1e-3, 0.8)
    path = write_material(tmp_path / "p.toml", law, density=1500.0,
                          validity={"gamma_min": 1e-6, "gamma_max": 1e-2, "pressure_min": 1e5, "pressure_max": 1e6},
                          pressure_dependence={"P_ref": 3e5, "parameters": {"G_max": {"a": 5e8, "b": 0.5}}})
    s = scene({"model": "file", "file": str(path), "P": 3e5})
    s["analysis"] = {"type": "sweep", "parameter": "materials.core.P", "min": 3e5, "max": 3e6, "n": 3,
                     "mode": 1, "target_amplitude": 1e-5}
    summary = beamdamp.run(s)
    assert [round(r["value"]) for r in summary["sweep"]] == [300000, 948683, 3000000]
    assert any("P = 3e+06 Pa is outside the pressure range" in w for w in summary["warnings"])
    assert not any("P = 3e+05" in w for w in summary["warnings"])
