"""Joint fit over amplitudes (constitutive.fit_amplitudes) on synthetic loops of known laws (no DEM runs)."""

import json

import numpy as np
import pytest

from constitutive import DahlLaw
from constitutive.fit_amplitudes import AmplitudeLoop, fit_campaign
from constitutive.masing import MasingLaw
from constitutive.material import law_at_pressure, read_material

GMS = np.geomspace(1e-4, 1e-2, 4)
SPC = 100


def loops_of(law_of_P, pressures, seeds, noise, gms=GMS, same_noise=False):
    out = []
    for P in pressures:
        law = law_of_P(P)
        for gm in gms:
            g = gm * np.sin(np.linspace(0, 6 * np.pi, 3 * SPC + 1))
            t = law.stress_history(g)
            for s in seeds:
                rng = np.random.default_rng(0 if same_noise else 1000 * s + int(1e6 * gm))
                tn = t + noise * np.sqrt(np.mean(t**2)) * rng.standard_normal(t.size)
                out.append(AmplitudeLoop(P, gm, s, P, g, tn, SPC, 1))
    return out


def dahl_of(P):
    return DahlLaw(G_E=1e8 * (P / 1e6) ** 0.5, G_D=4e8 * (P / 1e6) ** (1 / 3), mu_D=0.1, P=P)


@pytest.fixture(scope="module")
def dahl_campaign():
    return fit_campaign(loops_of(dahl_of, [1e6], [0, 1], 0.005))


def test_joint_dahl_fit_recovers_the_parameters(dahl_campaign):
    c = dahl_campaign
    assert c.model == "dahl" and "holds" in c.reason
    p = c.pressures[0].params["dahl"]
    # 0.5 % white noise on 4 amplitudes x 2 seeds: parameters within 1 %
    assert p["mu_D"] == pytest.approx(0.1, rel=0.01)
    assert p["G_D"] == pytest.approx(4e8, rel=0.01)
    assert p["G_E"] == pytest.approx(1e8, rel=0.01)
    assert c.pressures[0].max_misfit["dahl"] < 0.02
    # noisy seeds give a non-zero, small seed scatter
    std = c.pressures[0].seed_std["dahl"]
    assert all(0.0 < std[k] < 0.02 * p[k] for k in p)
    s = c.summary()
    json.dumps(s, allow_nan=False)   # strict JSON: no NaN or infinity
    assert s["model"] == "dahl" and not any("cannot hold" in w for w in s["warnings"])


def test_masing_loops_make_auto_pick_the_masing_law():
    c = fit_campaign(loops_of(lambda P: MasingLaw(5e8, 1e-3, 0.8), [1e6], [0, 1], 0.005))
    assert c.model == "masing"
    assert c.pressures[0].max_misfit["masing"] < 0.10
    assert c.pressures[0].max_misfit["dahl"] > 0.10
    assert any("Dahl law cannot hold both eta and G_secant" in w for w in c.summary()["warnings"])
    p = c.pressures[0].params["masing"]
    assert p["gamma_r"] == pytest.approx(1e-3, rel=0.03) and p["a"] == pytest.approx(0.8, rel=0.03)
    # forcing the Dahl law keeps it, and says how far it misses
    forced = fit_campaign(loops_of(lambda P: MasingLaw(5e8, 1e-3, 0.8), [1e6], [0], 0.0), model="dahl")
    assert forced.model == "dahl" and any("misses" in w for w in forced.warnings)


def test_identical_seeds_have_no_scatter():
    c = fit_campaign(loops_of(dahl_of, [1e6], [0, 1], 0.005, same_noise=True), model="dahl")
    p, std = c.pressures[0].params["dahl"], c.pressures[0].seed_std["dahl"]
    assert all(std[k] <= 1e-6 * p[k] for k in p)


def test_power_law_pressure_dependence_and_range():
    c = fit_campaign(loops_of(dahl_of, [1e5, 1e6, 1e7], [0], 0.0, gms=GMS[[0, 2, 3]]), model="dahl")
    pl = c.power_laws
    assert pl["G_E"]["b"] == pytest.approx(0.5, abs=0.01)
    assert pl["G_D"]["b"] == pytest.approx(1 / 3, abs=0.01)
    assert pl["mu_D"]["b"] == pytest.approx(0.0, abs=0.01)
    law = c.law_at(3e6)
    assert law.P == 3e6 and law.G_E == pytest.approx(dahl_of(3e6).G_E, rel=0.01)
    with pytest.raises(ValueError, match=r"^P: 2e\+07 Pa is outside the calibrated range"):
        c.law_at(2e7)
    with pytest.raises(ValueError, match="^P: "):
        c.law_at(5e4)


def test_material_round_trip_with_validity(dahl_campaign, tmp_path):
    c = fit_campaign(loops_of(dahl_of, [1e5, 1e7], [0, 1], 0.003, gms=GMS[[0, 3]]), model="dahl")
    path = c.write_material(tmp_path / "m.toml", density=4710.0, provenance={"campaign": "synthetic", "commit": "x"})
    law, info = read_material(path)
    assert info["density"] == 4710.0
    assert info["validity"] == pytest.approx({"gamma_min": GMS[0], "gamma_max": GMS[3],
                                              "pressure_min": 1e5, "pressure_max": 1e7}, rel=1e-6)
    assert info["provenance"]["campaign"] == "synthetic"
    assert set(info["uncertainty"]["relative"]) == {"mu_D", "G_D", "G_E"}
    assert law.P == pytest.approx(c.P_ref)
    again = law_at_pressure(info["law_table"], info["pressure_dependence"], 2e6, info["validity"])
    assert again == c.law_at(2e6)
    with pytest.raises(FileExistsError):
        c.write_material(tmp_path / "m.toml", density=4710.0, provenance={})
    # a single-pressure campaign writes no pressure dependence, and a Masing law round-trips
    path = dahl_campaign.write_material(tmp_path / "one.toml", density=1.0, provenance={})
    assert read_material(path)[1]["pressure_dependence"] == {}
    m = MasingLaw(5e8, 1e-3, 0.7)
    from constitutive.material import write_material
    assert read_material(write_material(tmp_path / "masing.toml", m))[0] == m


def test_bad_input():
    with pytest.raises(ValueError, match="model"):
        fit_campaign([], model="iwan")
    with pytest.raises(ValueError, match="loops"):
        fit_campaign([])
    g = np.zeros(301)
    with pytest.raises(ValueError, match="pressure"):
        AmplitudeLoop(-1.0, 1e-3, 0, 1e6, g, g, 100, 1)
    with pytest.raises(ValueError, match="skip_cycles"):
        AmplitudeLoop(1e6, 1e-3, 0, 1e6, g, g, 100, 3)


def test_from_run_folder(tmp_path):
    g = 1e-3 * np.sin(np.linspace(0, 6 * np.pi, 3 * SPC + 1))
    t = dahl_of(1e6).stress_history(g)
    folder = tmp_path / "run"
    folder.mkdir()
    rows = "\n".join(f"{i:.6g},{a:.17g},{b:.17g},1e6" for i, (a, b) in enumerate(zip(g, t)))
    (folder / "timeseries.csv").write_text("t,gamma,tau,P\n" + rows + "\n")
    (folder / "run.json").write_text(json.dumps({"format": "beamdamp-dem-run/1", "inputs": {
        "gamma_m": 1e-3, "seed": 7, "samples_per_cycle": SPC, "skip_cycles": 1, "pressure": 1e6},
        "metrics": {"P_mean": 1.01e6}}))
    loop = AmplitudeLoop.from_run_folder(folder)
    assert (loop.pressure, loop.seed, loop.P_mean, loop.samples_per_cycle) == (1e6, 7, 1.01e6, SPC)
    assert loop.metrics()["gamma_m"] == pytest.approx(1e-3, rel=1e-6)


def test_plots_are_written(dahl_campaign, tmp_path):
    files = dahl_campaign.plot(tmp_path / "plots")
    assert [f.name for f in files] == ["curves_P0.png", "loops_P0.png"]
    assert all(f.stat().st_size > 1000 for f in files)


def test_a_residual_shear_stress_of_the_packing_is_a_free_offset():
    # a constant offset of 3 tau_m on every record (a prepared packing's residual shear stress)
    # leaves the joint fit exact and is reported
    loops = loops_of(dahl_of, [1e6], [0], 0.0, gms=GMS[[0, 2, 3]])
    shifted = [AmplitudeLoop(l.pressure, l.gamma_m, l.seed, l.P_mean, l.gamma, l.tau - 3.0 * l.metrics()["tau_m"],
                             l.samples_per_cycle, l.skip_cycles) for l in loops]
    c = fit_campaign(shifted, model="dahl")
    p = c.pressures[0].params["dahl"]
    assert p["G_D"] == pytest.approx(4e8, rel=1e-8) and p["G_E"] == pytest.approx(1e8, rel=1e-8)
    assert c.pressures[0].rmse["dahl"] < 1e-10
    assert any("centred off tau = 0 by up to 3" in w for w in c.warnings)


def test_single_pressure_validity_spans_the_target_and_the_measured_stresses():
    """One campaign pressure: the loops' mean stresses sit a little off their target; a scene at the
    target itself is inside the material's range (was [P_mean, P_mean], which excluded it)."""
    import dataclasses

    loops = [dataclasses.replace(lp, P_mean=lp.P_mean * (1.0 + 0.001 * (k % 3)))
             for k, lp in enumerate(loops_of(dahl_of, [1e5], [0, 1], 0.003, gms=GMS[[0, 3]]))]
    c = fit_campaign(loops, model="dahl")
    assert c.validity["pressure_min"] == pytest.approx(1e5, rel=1e-12)
    assert c.validity["pressure_max"] == pytest.approx(1.002e5, rel=1e-12)


def test_split_loops_make_auto_pick_the_split_law_and_round_trip(tmp_path):
    # loops of a Masing law with an amplitude-dependent elastic split (thin loops at large strain,
    # which no Masing law on the same modulus reduction gives): auto picks masing-split
    true = dict(G_max=2.5e7, gamma_r=2e-4, a=1.3, G_E=1.5e7, gamma_E=2.5e-4)
    gms = np.geomspace(1e-5, 1e-2, 4)
    c = fit_campaign(loops_of(lambda P: MasingLaw(**true, b=1.0), [3e4], [0, 1], 0.002, gms=gms))
    pf = c.pressures[0]
    assert c.model == "masing-split" and pf.max_misfit["masing-split"] < 0.02
    assert pf.max_misfit["masing"] > 0.10 and "no candidate" not in c.reason
    for k, v in true.items():
        assert pf.params["masing-split"][k] == pytest.approx(v, rel=0.05), k
    path = c.write_material(tmp_path / "m.toml", density=1500.0, provenance={"campaign": "synthetic"})
    law, info = read_material(path)
    assert info["model"] == "masing" and info["law_table"]["b"] == 1.0
    assert isinstance(law, MasingLaw) and law.G_E == pytest.approx(pf.params["masing-split"]["G_E"])
    np.testing.assert_allclose(law.loss_factor(gms), pf.laws["masing-split"].loss_factor(gms), rtol=1e-12)


def test_a_material_file_without_the_split_keys_is_the_mkz_law(tmp_path):
    from constitutive.material import write_material

    path = write_material(tmp_path / "m.toml", MasingLaw(5e8, 1e-3, 0.8))
    assert "G_E" not in path.read_text() and "gamma_E" not in path.read_text() and "b =" not in path.read_text()
    law, _ = read_material(path)
    assert law == MasingLaw(5e8, 1e-3, 0.8) and law.b is None and law.G_E == 0.0
