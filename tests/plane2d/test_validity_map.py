"""The validity map as data (beamdamp/plane2d/validity_map.json): its interpolation, its committed
numbers regenerated, and ``[model] kind = "auto"`` choosing beam1d or plane2d from it."""

import itertools
import json

import numpy as np
import pytest

import beamdamp
from .example_scene import example_scene
from beamdamp.output.summary import headline
from beamdamp.plane2d.validity import MAP_AXES, MAP_FILE, MAP_FORMAT, MAP_SETTINGS, ValidityMap, load_map, map_point



def synthetic_map(settings=MAP_SETTINGS):
    """A map whose log10 |f error| and log10 x of the eta error (x = |error|/(1 - |error|), the
    damping beam1d misses over what it has) are linear in (log h, log g, nu, log hf) and in the
    mode number: the interpolation must reproduce them exactly between grid points."""
    axes = {"h_c/L": [0.01, 0.1], "G_c/E_f": [1e-6, 1e-5, 1e-4], "nu_c": [0.3, 0.49], "h_f/L": [0.0025, 0.01]}

    def log_err(h, g, nu, hf, n):
        return -1 + 1.5 * np.log10(h / 0.1) - 1.2 * np.log10(g / 1e-6) - 2 * (nu - 0.3) + 0.5 * np.log10(hf / 0.01) + 0.3 * n

    def eta_err(*p):
        x = 10 ** log_err(*p)
        return x / (1 + x)

    rows = [{"h_c/L": h, "G_c/E_f": g, "nu_c": nu, "h_f/L": hf,
             "frequency_error": [0.1 * 10 ** log_err(h, g, nu, hf, n) for n in range(1, 5)],
             "loss_factor_error": [-eta_err(h, g, nu, hf, n) for n in range(1, 5)]}
            for h, g, nu, hf in itertools.product(*axes.values())]
    data = {"format": MAP_FORMAT, "provenance": {"runs": []}, "settings": settings, "axes": axes, "rows": rows}
    return ValidityMap.from_dict(data), log_err, eta_err


def test_interpolation_is_exact_for_a_log_linear_map():
    vmap, log_err, eta_err = synthetic_map()
    e = vmap.expected(0.03, 3e-6, 0.4, 0.005, mode=3)
    assert e["loss_factor"] == pytest.approx(eta_err(0.03, 3e-6, 0.4, 0.005, 3), rel=1e-12)
    assert e["loss_factor_bound"] == e["loss_factor"]          # a map without held-out points: margin 1
    assert e["frequency"] == pytest.approx(0.1 * 10 ** log_err(0.03, 3e-6, 0.4, 0.005, 3), rel=1e-12)
    assert e["outside"] == []
    # nu_c not given: the largest over the map's nu_c (here nu = 0.3)
    assert vmap.expected(0.03, 3e-6, None, 0.005, 3)["loss_factor"] == pytest.approx(
        eta_err(0.03, 3e-6, 0.3, 0.005, 3), rel=1e-12)
    # outside: the nearest grid value, and which parameter is out
    out = vmap.expected(0.3, 3e-6, 0.4, 0.005, mode=6)
    assert out["loss_factor"] == pytest.approx(eta_err(0.1, 3e-6, 0.4, 0.005, 4), rel=1e-12)
    assert any("h_c/L" in o for o in out["outside"]) and any("mode 6" in o for o in out["outside"])


def test_a_map_with_missing_points_is_refused():
    vmap, _, _ = synthetic_map()
    data = {"format": MAP_FORMAT, "settings": MAP_SETTINGS, "axes": {k: list(v) for k, v in vmap.axes.items()},
            "rows": []}
    with pytest.raises(ValueError, match="missing"):
        ValidityMap.from_dict(data)
    with pytest.raises(ValueError, match="format"):
        ValidityMap.from_dict({**data, "format": "other/1"})


@pytest.mark.parametrize("point", [
    {"h_c/L": 0.01, "G_c/E_f": 3e-6, "nu_c": 0.3, "h_f/L": 0.005},
    # the corner where the exact strip's continuation used to stall (h_f/L = 0.01 was left out)
    {"h_c/L": 0.1, "G_c/E_f": 1e-6, "nu_c": 0.3, "h_f/L": 0.01}])
def test_committed_map_regenerates(point):
    """Grid points of the committed map recomputed (beam1d against the exact strip): the numbers
    in the file are what the code gives, and the file says how it was made."""
    data = json.loads(MAP_FILE.read_text())
    runs = data["provenance"]["runs"]
    assert runs and all(len(r["commit"]) == 40 and r["command"].startswith("python benchmarks/validity_beam1d.py")
                        for r in runs)
    assert data["settings"] == MAP_SETTINGS
    assert data["axes"]["h_f/L"] == [0.0025, 0.0035, 0.005, 0.007, 0.01]
    row = next(r for r in data["rows"] if all(np.isclose(r[k], v) for k, v in point.items()))
    err = map_point(*(point[k] for k in MAP_AXES))
    assert err.frequency == pytest.approx(row["frequency_error"], abs=1e-9)
    assert err.loss_factor == pytest.approx(row["loss_factor_error"], abs=1e-9)
    assert load_map().expected(*(point[k] for k in MAP_AXES), mode=3)["loss_factor"] == pytest.approx(
        abs(row["loss_factor_error"][2]), rel=1e-9)


# ---------------------------------------------------------------- kind = "auto"
def auto_scene(**model) -> dict:
    return example_scene(model={"kind": "auto", **model})


def choice_of(data: dict):
    from beamdamp.plane2d.auto import choose_kind

    return choose_kind(beamdamp.scene.scene_from_dict(data))


def test_auto_picks_plane2d_for_the_thick_soft_core():
    """The issue's thick soft core (h_c/L = 0.1, G_c/E_f = 2.9e-6), 3 modes: the map reads beam1d's
    eta of flexural mode 3 ~ 33 % off (directly measured: 33.7 %, docs/plane2d.md) and bounds it
    by the margin times that, > 2 %: plane2d; summary.json model.kind "plane2d", the choice,
    reason, the reading and the bound in the summary and the printout."""
    data = auto_scene()
    data["analysis"]["modes"] = 3
    summary = beamdamp.run(data)
    assert summary["model"]["kind"] == "plane2d"
    choice = summary["fidelity"]["model_choice"]
    expected = load_map().expected(0.1, 0.2e6 / 70e9, 0.45, 0.005, mode=3)
    assert choice["choice"] == "plane2d" and choice["eta_tolerance"] == 0.02
    assert choice["expected_error"]["loss_factor"] == pytest.approx(expected["loss_factor_bound"], rel=1e-12)
    assert choice["expected_error"]["estimate"]["loss_factor"] == pytest.approx(expected["loss_factor"], rel=1e-12)
    assert 0.3 < expected["loss_factor"] < 0.337 < expected["loss_factor_bound"]     # the direct value: 0.337
    assert choice["expected_error"]["margin"]["loss_factor"] == load_map().margin["loss_factor"] > 1
    assert "> eta_tolerance" in choice["reason"] and "validity map" in choice["expected_error"]["source"]
    lines = headline(summary)
    assert lines[1].startswith("model choice: plane2d (kind = auto)") and "flexural mode 3" in lines[1]
    assert not summary.get("warnings")                     # inside the map (h_f/L = 0.005 is on it)


def test_auto_keeps_beam1d_where_the_map_allows_it():
    """A thin core (0.5 mm, G = 1 MPa): beam1d, its expected error stated; and the thick core's
    first two modes: the map reads 4.5 % at mode 2 (directly measured: 4.5 %, docs/plane2d.md) and
    bounds it by margin x 4.5 % (9.5 %), so plane2d at the default 2 % and at 5 %, beam1d with
    eta_tolerance = 0.1."""
    data = auto_scene()
    data["layers"]["core"]["thickness"] = 0.5e-3
    data["materials"]["foam"]["G"] = 1e6
    data["analysis"]["modes"] = 4
    summary = beamdamp.run(data)
    assert summary["model"]["kind"] == "beam1d"
    choice = summary["fidelity"]["model_choice"]
    assert choice["choice"] == "beam1d" and choice["expected_error"]["loss_factor"] < 0.02
    assert "<= eta_tolerance" in choice["reason"]
    data = auto_scene(eta_tolerance=0.1)
    data["analysis"]["modes"] = 2
    scene, record, warnings = choice_of(data)
    err = record["expected_error"]
    assert scene.model["kind"] == "beam1d" and 0.04 < err["estimate"]["loss_factor"] < 0.05 < err["loss_factor"] < 0.1
    for tol in (0.02, 0.05):
        data["model"]["eta_tolerance"] = tol
        assert choice_of(data)[0].model["kind"] == "plane2d"


def test_auto_outside_the_map_warns():
    data = auto_scene()
    data["layers"]["core"]["thickness"] = 40e-3          # h_c/L = 0.2, above the map's 0.1
    data["analysis"]["modes"] = 6                        # above its 4 flexural modes
    scene, record, warnings = choice_of(data)
    assert scene.model["kind"] == "plane2d"
    assert any("outside the validity map" in w and "h_c/L" in w and "mode 6" in w for w in warnings)


@pytest.mark.parametrize("change, kind, text", [
    ({"analysis": {"type": "modal", "modes": 3, "mse": True}}, "beam1d", "analysis.mse"),
    ({"model": {"kind": "auto", "fidelity": "linear"}}, "beam1d", "fidelity = 'linear'"),
])
def test_auto_keeps_beam1d_where_plane2d_does_not_answer(change, kind, text):
    data = auto_scene()
    data.update(change)
    scene, record, warnings = choice_of(data)
    assert scene.model["kind"] == kind and text in record["reason"]
    if "mse" in text:          # the map expects beam1d to miss the tolerance: said
        assert any("kept beam1d" in w for w in warnings)


def test_auto_frf_counts_the_modes_below_f_max():
    data = auto_scene()
    data["analysis"] = {"type": "frf", "f_min": 10.0, "f_max": 60.0}
    scene, record, _ = choice_of(data)                      # only mode 1 (42 Hz): ~0.6 %
    assert scene.model["kind"] == "beam1d" and record["expected_error"]["mode"] == 1
    data["analysis"]["f_max"] = 300.0                        # 42, 125, 252 Hz and the 290 Hz axial mode
    scene, record, _ = choice_of(data)
    assert scene.model["kind"] == "plane2d" and record["expected_error"]["mode"] == 4


@pytest.mark.parametrize("change, key", [
    ({"model": {"kind": "auto", "eta_tolerance": 0.0}}, "model.eta_tolerance"),
    ({"model": {"kind": "auto", "eta_tolerance": 2.0}}, "model.eta_tolerance"),
])
def test_auto_refusals(change, key):
    data = auto_scene()
    data.update(change)
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        beamdamp.run(data)


def test_auto_needs_nu_when_it_picks_plane2d():
    data = auto_scene()
    del data["materials"]["foam"]["nu"]
    with pytest.raises(ValueError, match=r"materials\.foam\.nu is required: model.kind = \"auto\" picked plane2d"):
        choice_of(data)


def test_map_between_grid_points_against_the_direct_measurement():
    """The issue's core (G_c/E_f = 2.9e-6, between the grid's 1e-6 and 3e-6; nu_c = 0.45 between 0.3
    and 0.49), measured directly (beam1d against the exact strip) and read from the map: eta error
    of flexural modes 2-4 within 10 % of each other (measured: 2-3 %, the map below)."""
    point = (0.1, 0.2e6 / 70e9, 0.45, 0.005)
    direct = map_point(*point)
    vmap = load_map()
    for n in (2, 3, 4):
        assert vmap.expected(*point, mode=n)["loss_factor"] == pytest.approx(abs(direct.loss_factor[n - 1]), rel=0.1)


def test_simulate_prints_the_model_choice_once(tmp_path, capsys):
    """``beamdamp simulate``: the choice goes out with the header, before the analysis, and is not
    repeated in the headline after it."""
    import re

    from beamdamp.cli import main

    from .example_scene import EXAMPLE

    text = EXAMPLE.read_text()
    model = text[text.index("[model]"):text.index("[analysis]")]
    text = text.replace(model, '[model]\nkind = "auto"\n\n').replace("thickness = 20e-3", "thickness = 0.5e-3")
    text = re.sub(r"\nG = 0.2e6", "\nG = 1e6", text)
    path = tmp_path / "scene.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "-o", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [i for i, line in enumerate(lines) if line.startswith("model choice: beam1d (kind = auto)")] == [1]


def test_beam1d_past_its_kinematics_warns_and_a_thin_core_does_not():
    """``kind = "beam1d"`` (the default) on the issue's thick soft core: the summary warns that the
    map bounds beam1d's eta error of flexural mode 3 by ~70 % (directly measured 33.7 %) and names
    plane2d; the thin core of the same scene gets no such warning (its expected error < 2 %)."""
    data = example_scene(model={"kind": "beam1d"})
    data["analysis"]["modes"] = 3
    summary = beamdamp.run(data)
    warned = [w for w in summary.get("warnings", []) if "past its kinematics" in w]
    expected = load_map().expected(0.1, 0.2e6 / 70e9, 0.45, 0.005, mode=3)["loss_factor_bound"]
    assert len(warned) == 1 and f"{expected:.1%}" in warned[0] and "plane2d" in warned[0]
    data["layers"]["core"]["thickness"] = 0.5e-3
    data["materials"]["foam"]["G"] = 1e6
    summary = beamdamp.run(data)
    assert not [w for w in summary.get("warnings", []) if "past its kinematics" in w]


# ---------------------------------------------------------------- the bound, measured on held-out points
def test_held_out_points_regenerate():
    """The held-out file (benchmarks/validity_beam1d.py --holdout): random points of the map's
    range that are not grid points, one of them recomputed (beam1d against the exact strip)."""
    from beamdamp.plane2d.validity import HOLDOUT_FILE, holdout_rows

    data = json.loads(HOLDOUT_FILE.read_text())
    assert data["settings"] == MAP_SETTINGS and {s: len(v["rows"]) for s, v in data["sets"].items()} == \
        {"seed1": 40, "seed2": 40}
    axes = load_map().axes
    rows = holdout_rows()
    on_grid = [r for r in rows if all(np.isclose(axes[n], r[n], rtol=1e-6).any() for n in MAP_AXES)]
    assert not on_grid
    row = min(rows, key=lambda r: r["h_c/L"])          # the cheapest to recompute
    err = map_point(*(row[k] for k in MAP_AXES))
    assert err.loss_factor == pytest.approx(row["loss_factor_error"], abs=1e-9)


def check_scene(row: dict, mode: int) -> dict:
    """The example scene rebuilt as the map's sandwich at held-out ``row``, ``mode`` modes."""
    s, L = MAP_SETTINGS, MAP_SETTINGS["length"]
    data = auto_scene()
    data["beam"]["length"] = L
    for face in ("bottom", "top"):
        data["layers"][face]["thickness"] = row["h_f/L"] * L
    data["layers"]["core"]["thickness"] = row["h_c/L"] * L
    data["materials"]["aluminium"].update(E=s["E_f"], nu=s["nu_f"], density=s["rho_f"])
    data["materials"]["foam"].update(G=row["G_c/E_f"] * s["E_f"], eta=s["eta_c"], nu=row["nu_c"], density=s["rho_c"])
    data["analysis"] = {"type": "modal", "modes": mode}
    return data


def test_auto_never_keeps_beam1d_where_its_error_exceeds_the_tolerance_on_held_out_points():
    """The 80 held-out points (random, seeds 1 and 2; not grid points, and not used to choose how
    the map is read): at every flexural mode 1-4 the stated bound (reading x margin) is not below
    beam1d's directly measured |eta error| or |f error| where that is >= 0.1 % (the smallest
    eta_tolerance), and ``kind = "auto"`` built from the scene (L, faces, core of the point) picks
    plane2d wherever the direct eta error exceeds eta_tolerance (0.5 %, 2 %, 10 %). The bare
    interpolation (margin 1) reads low at some of them (the reason for the margin)."""
    from beamdamp.plane2d.validity import MARGIN_FLOOR, holdout_rows

    vmap, bare = load_map(), load_map(holdout=None)
    assert bare.margin == {"loss_factor": 1.0, "frequency": 1.0}
    low = []
    for row in holdout_rows():
        point = [row[k] for k in MAP_AXES]
        for n in range(1, 5):
            e = vmap.expected(*point, mode=n)
            for key in ("loss_factor", "frequency"):
                direct = abs(row[key + "_error"][n - 1])
                if direct >= MARGIN_FLOOR:
                    assert e[key + "_bound"] >= direct, (row, n, key)
                    low.append(bare.expected(*point, mode=n)[key] < direct)
            direct = abs(row["loss_factor_error"][n - 1])
            for tol in (0.005, 0.02, 0.1):
                if direct > tol:
                    scene, record, _ = choice_of({**check_scene(row, n), "model": {"kind": "auto", "eta_tolerance": tol}})
                    assert scene.model["kind"] == "plane2d", (row, n, tol, record["reason"])
    assert any(low) and vmap.margin["loss_factor"] > 1
