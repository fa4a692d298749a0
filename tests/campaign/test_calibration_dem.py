"""``calibration = "dem"``: a granular core's law from a (tiny, cached) DEM campaign at the scene's
pressure over the scene's strain range; refusals; the amplitude grid."""

import copy
import json

import pytest

import beamdamp
from beamdamp.nonlinear.grains import GAMMA_LIMITS, amplitude_grid, campaign_spec


def test_amplitude_grid_covers_the_range_by_decades():
    assert amplitude_grid(3e-6, 2e-4) == [1e-6, 1e-5, 1e-4, 1e-3]
    assert amplitude_grid(1e-5, 1e-4) == [1e-5, 1e-4]          # decade ends stay as they are
    assert amplitude_grid(2e-5, 3e-5) == [1e-5, 1e-4]          # at least two amplitudes
    grid = amplitude_grid(1e-9, 5.0)                            # clipped to what the DEM resolves
    assert grid[0] == GAMMA_LIMITS[0] and grid[-1] == GAMMA_LIMITS[1]


def _scene(tmp_path, **core):
    return {
        "format": 1, "name": "dem-calibrated",
        "beam": {"length": 0.3, "width": 0.03, "support": "cantilever"},
        "layers": {"bottom": {"thickness": 1e-3, "material": "al"}, "core": {"thickness": 10e-3, "material": "beads"},
                   "top": {"thickness": 1e-3, "material": "al"}},
        "materials": {"al": {"model": "elastic", "E": 70e9, "nu": 0.33, "density": 2700},
                      "beads": {"model": "granular", "E_p": 63e9, "nu_p": 0.23, "mu_p": 0.3, "rho_p": 2500,
                                "P": 30e3, "gamma_design": 3e-4, "calibration": "dem",
                                "dem_cache": str(tmp_path / "cache"), **core}},
        "model": {"elements": 20},
        "analysis": {"type": "modal", "modes": 1, "amplitudes": [1e-5, 1e-4]},
        "output": {"vtk": False, "plots": False},
    }


def test_spec_is_pressure_controlled_at_the_scene_pressure(tmp_path):
    params = _scene(tmp_path)["materials"]["beads"] | {"dem_n": 250, "dem_seeds": 2, "dem_cycles": 3,
                                                        "dem_radius": 0.5e-3, "dem_polydispersity": 0.2}
    spec = campaign_spec(params, [1e-5, 1e-4])
    assert spec["state"]["pressure"] == [30e3]
    assert spec["campaign"]["shear_control"] == "pressure"
    assert spec["campaign"]["gamma_m"] == [1e-5, 1e-4]
    assert spec["grains"]["E"] == 63e9 and spec["grains"]["mu"] == 0.3


def test_a_sweep_with_a_dem_core_is_refused_in_one_line(tmp_path):
    scene = _scene(tmp_path)
    scene["analysis"] = {"type": "sweep", "parameter": "materials.beads.P", "values": [1e4, 3e4],
                         "target_amplitude": 1e-4}
    with pytest.raises(ValueError, match="calibration = \"dem\" calibrates at one pressure"):
        beamdamp.run(scene)


def test_bad_gamma_range_names_the_key(tmp_path):
    with pytest.raises(ValueError, match="dem_gamma_range"):
        beamdamp.run(_scene(tmp_path, dem_gamma_range=[1e-3, 1e-4]))


@pytest.mark.slow
def test_tiny_campaign_calibrates_the_core_and_is_reused(tmp_path):
    """A 64-grain, one-seed campaign over two decades: the core becomes the campaign's fitted law,
    the summary says so, and the second run reuses the cache without running the DEM again."""
    scene = _scene(tmp_path, dem_n=64, dem_seeds=1, dem_cycles=2, dem_gamma_range=[1e-4, 1e-3])
    first = beamdamp.run(copy.deepcopy(scene))
    record = first["law"]["calibration"]
    assert record["calibration"] == "dem" and record["cache"] == "computed"
    assert record["gamma_m"] == [1e-4, 1e-3]
    campaign = json.loads((tmp_path / "cache" / "campaigns" / record["spec_hash"][:16] / "campaign.json").read_text())
    assert all(c["status"] == "done" for c in campaign["cases"])
    assert first["law"]["material_model"] == "file"
    second = beamdamp.run(copy.deepcopy(scene))
    assert second["law"]["calibration"]["cache"] == "reused"
    assert second["law"]["calibration"]["campaign_s"] < 1.0
    assert second["modes"][0]["curve"] == first["modes"][0]["curve"]
