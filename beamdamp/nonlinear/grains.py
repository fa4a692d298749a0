"""``calibration = "dem"``: the granular core's law from a DEM campaign at the scene's own pressure
and over the core strain amplitudes the scene's analysis produces.

A ``granular`` core with ``calibration = "dem"`` is calibrated in three steps (:func:`calibrate_scene`):

1. **Strain range.** The analysis runs once with the effective-medium law (``calibration = "emt"``,
   no files kept) and reports the core strain amplitudes ``gamma_max`` it produces; the range is
   widened by :data:`STRAIN_MARGIN` on each side (the DEM law is stiffer or softer than the
   estimate) unless the scene gives ``dem_gamma_range``.
2. **Campaign.** One pressure (the scene's P), the amplitudes one per decade over that range within
   :data:`GAMMA_LIMITS`, ``dem_seeds`` packings of ``dem_n`` grains, pressure-controlled shear
   (``shear_control = "pressure"``: every loop at P) — a ``beamdamp material from-grains`` spec,
   run on a local dask cluster (:func:`dem.campaign.run_campaign`) into a cache folder keyed by the
   spec's hash: a second scene with the same grains, P and strain range reuses it at no cost.
3. **Law.** The campaign's fitted material.toml becomes the core (``model = "file"``) and the
   scene's analysis runs with it; its validity range (pressure, strain amplitudes) and seed
   uncertainty travel to summary.json as for any material file.

Example (scene TOML)::

    [materials.glass-beads]
    model = "granular"
    E_p = 63e9
    nu_p = 0.23
    mu_p = 0.3
    rho_p = 2500
    P = 30e3
    gamma_design = 3e-4
    calibration = "dem"      # dem_n = 250, dem_seeds = 2 by default
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
import time
from pathlib import Path

#: Factor by which the strain range of the effective-medium pre-pass is widened on each side.
STRAIN_MARGIN = 3.0
#: The amplitudes a campaign may use: below 1e-6 the loops of a 250-grain box sit near the noise
#: floor of tau at the drive frequency; above 1e-1 the grains flow (the law's "granular flow").
GAMMA_LIMITS = (1e-6, 1e-1)
#: Keys of a granular material table that describe the DEM campaign (not the law).
DEM_KEYS = ("dem_n", "dem_seeds", "dem_cycles", "dem_radius", "dem_polydispersity", "dem_gamma_range",
            "dem_cache", "dem_workers")


def cache_root(params: dict) -> Path:
    """Where campaigns are cached: ``dem_cache``, else $BEAMDAMP_CACHE, else ~/.cache/beamdamp."""
    if params.get("dem_cache"):
        return Path(params["dem_cache"]).expanduser()
    if os.environ.get("BEAMDAMP_CACHE"):
        return Path(os.environ["BEAMDAMP_CACHE"]).expanduser()
    return Path.home() / ".cache" / "beamdamp"


def amplitude_grid(gamma_lo: float, gamma_hi: float) -> list[float]:
    """Campaign amplitudes: one per decade, 10^floor(log10 lo) .. 10^ceil(log10 hi), within
    :data:`GAMMA_LIMITS`, at least two.

    Example: ``amplitude_grid(3e-6, 2e-4)`` -> [1e-06, 1e-05, 0.0001, 0.001]
    """
    lo = max(GAMMA_LIMITS[0], min(gamma_lo, GAMMA_LIMITS[1]))
    hi = min(GAMMA_LIMITS[1], max(gamma_hi, GAMMA_LIMITS[0]))
    a, b = math.floor(math.log10(lo) + 1e-9), math.ceil(math.log10(hi) - 1e-9)
    b = max(b, a + 1)
    return [float(f"1e{k}") for k in range(a, b + 1)]


def campaign_spec(params: dict, gamma_m: list[float]) -> dict:
    """The ``beamdamp-grains/1`` spec of a granular core's campaign (normalised)."""
    from dem.campaign import normalize_spec

    raw = {"format": "beamdamp-grains/1",
           "grains": {"E": params["E_p"], "nu": params["nu_p"], "rho": params["rho_p"], "mu": params["mu_p"],
                      "radius": params["dem_radius"], "polydispersity": params["dem_polydispersity"]},
           "state": {"pressure": [params["P"]]},
           "campaign": {"gamma_m": list(gamma_m), "seeds": params["dem_seeds"], "n": params["dem_n"],
                        "cycles": params["dem_cycles"], "shear_control": "pressure"}}
    return normalize_spec(raw, source="materials.core (calibration = \"dem\")")


def strain_range(summary: dict) -> tuple[float, float] | None:
    """Smallest and largest core strain amplitude an analysis summary reports (``gamma_max``)."""
    from beamdamp.runner import reported_strain_amplitudes

    values = [g for g in reported_strain_amplitudes(summary) if g > 0 and math.isfinite(g)]
    return (min(values), max(values)) if values else None


def _core_table(data: dict, name: str) -> dict:
    """The core's material table in a scene's raw tables: inline in [layers.core] or [materials.NAME]."""
    inline = data.get("layers", {}).get("core", {}).get("material")
    return inline if isinstance(inline, dict) else data["materials"][name]


def calibrate_scene(scene, log=None):
    """The scene with its ``calibration = "dem"`` core replaced by the campaign's material
    (module docstring), and a record of the calibration for summary.json."""
    from beamdamp.runner import run as run_scene
    from beamdamp.scene import scene_from_dict
    from dem.campaign import fit_material, run_campaign, spec_hash

    log = log or (lambda *a, **k: None)
    name = scene.layers["core"].material
    params = scene.core.params
    record = {"calibration": "dem"}
    base = scene.source.parent if scene.source is not None else None   # resolves the scene's relative files
    if params.get("dem_gamma_range"):
        lo, hi = params["dem_gamma_range"]
        record["strain_range_source"] = "dem_gamma_range"
    else:
        data = copy.deepcopy(scene.raw)
        _core_table(data, name)["calibration"] = "emt"
        data["output"] = {"vtk": False, "plots": False}
        t0 = time.perf_counter()
        emt = run_scene(scene_from_dict(data, base_dir=base))
        found = strain_range(emt)
        if found is None:
            raise ValueError(f"materials.{name}.dem_gamma_range: this analysis reports no core strain amplitude "
                             "to calibrate over; give the range, e.g. dem_gamma_range = [1e-5, 1e-3]")
        lo, hi = found[0] / STRAIN_MARGIN, found[1] * STRAIN_MARGIN
        record.update(strain_range_source=f"the effective-medium pre-pass ({time.perf_counter() - t0:.1f} s): "
                      f"gamma_max {found[0]:.3g}..{found[1]:.3g}, widened x{STRAIN_MARGIN:g}")
    grid = amplitude_grid(lo, hi)
    spec = campaign_spec(params, grid)
    key = spec_hash(spec)
    folder = cache_root(params) / "campaigns" / key[:16]
    material = folder / "material.toml"
    record.update(gamma_m=grid, strain_range=[lo, hi], campaign=str(folder), spec_hash=key,
                  n=spec["campaign"]["n"], seeds=spec["campaign"]["seeds"])
    t0 = time.perf_counter()
    if material.is_file():
        record["cache"] = "reused"
        log(f"calibration = dem: reusing the campaign in {folder}")
    else:
        log(f"calibration = dem: DEM campaign at P = {params['P']:g} Pa, gamma_m {grid[0]:g}..{grid[-1]:g} "
            f"({len(grid)} amplitudes x {spec['campaign']['seeds']} seeds of {spec['campaign']['n']} grains) "
            f"into {folder}")
        campaign = run_campaign(spec, folder, workers=params.get("dem_workers"), resume=folder.is_dir(),
                                progress=None, log=log)
        fit = fit_material(campaign, folder, overwrite=True)
        if "material" not in fit:
            reason = fit.get("failed") or fit.get("skipped")
            raise ValueError(f"materials.{name}.calibration = \"dem\": the campaign in {folder} gave no law ({reason})")
        record["cache"] = "computed"
    record["campaign_s"] = time.perf_counter() - t0
    data = copy.deepcopy(scene.raw)
    core = _core_table(data, name)
    core.clear()
    core.update({"model": "file", "file": str(material)})
    calibrated = scene_from_dict(data, base_dir=base, source=scene.source)
    calibrated.core.params["calibration_record"] = record
    return calibrated
