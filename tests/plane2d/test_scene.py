"""``[model] kind = "plane2d"`` through the scene route: the modal analysis against the exact strip,
beam1d agreement on a thin core, the example scene, VTK output, and the one-line refusals."""

import copy
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import beamdamp
from beamdamp.plane2d.exact import Layer, strip_modes

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "plane2d_thick_core.toml"


def scene_dict(path=EXAMPLE) -> dict:
    with open(path, "rb") as handle:
        return tomllib.load(handle)


def layers_of(data: dict) -> list[Layer]:
    """The exact strip's layers, written from the scene's tables (not from the model's builder)."""
    mats, out = data["materials"], []
    for which in ("bottom", "core", "top"):
        m, h = mats[data["layers"][which]["material"]], data["layers"][which]["thickness"]
        if m["model"] == "viscoelastic":
            out.append(Layer(h, m["G"] * (1 + 1j * m["eta"]), m["nu"], m["density"]))
        else:
            out.append(Layer(h, m["E"] / (2 * (1 + m["nu"])), m["nu"], m["density"]))
    return out


@pytest.fixture(scope="module")
def example_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("plane2d") / "out"
    return beamdamp.run(beamdamp.load_scene(EXAMPLE), out), out


def test_example_scene_matches_the_exact_strip(example_run):
    """The issue's thick-core sandwich (examples/plane2d_thick_core.toml): every mode the count
    covers, in frequency order, whatever its shape (the 4th is the faces sliding through the core,
    n = 0), f within 0.5 % and eta within 2 % of the exact simply supported strip."""
    summary, out = example_run
    data = scene_dict()
    assert summary["model"]["kind"] == "plane2d"
    assert summary["model"]["plane"] == "stress"
    exact = strip_modes(layers_of(data), data["beam"]["length"], "stress", n_modes=data["analysis"]["modes"])
    modes = summary["modes"]
    assert len(modes) == len(exact) == 6
    f = [m["frequency_hz"] for m in modes]
    assert f == sorted(f)
    assert f == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert [m["loss_factor"] for m in modes] == pytest.approx([m.loss_factor for m in exact], rel=2e-2)
    # the thickness-shear mode (n = 0, uniform along x) is listed, with no transverse motion
    n0 = [i for i, m in enumerate(exact) if m.n == 0]
    assert n0 and all(modes[i]["kind"] == "axial" for i in n0)
    assert summary["rigid_modes"]["count"] == 1
    assert summary["rigid_modes"]["description"] == "axial translation"
    assert json.loads((out / "summary.json").read_text())["model"]["kind"] == "plane2d"


def test_example_scene_vtk_is_the_2d_mesh(example_run):
    pv = pytest.importorskip("pyvista")
    summary, out = example_run
    assert "modes.pvd" in summary["files"]
    mesh = pv.read(out / "modes" / "mode_01.vtu")
    n_el, per_layer = 100, [2, 4, 2]
    assert mesh.n_cells == n_el * sum(per_layer)
    assert mesh.n_points == (2 * n_el + 1) * (2 * sum(per_layer) + 1)
    assert mesh.bounds[1] == pytest.approx(0.2) and mesh.bounds[5] == pytest.approx(0.022)
    disp = np.asarray(mesh.point_data["displacement"])
    assert np.abs(disp).max() == pytest.approx(1.0)          # normalised shape
    # mode 1 of a simply supported strip: w ~ sin(pi x/L), zero at the ends, largest at mid-span
    x, w = np.asarray(mesh.points)[:, 0], disp[:, 2]
    assert np.abs(w[np.isclose(x, 0.0)]).max() < 1e-12
    assert np.abs(w[np.isclose(x, 0.1)]).min() > 0.9 * np.abs(w).max()
    assert set(np.unique(mesh.cell_data["layer"])) == {0, 1, 2}
    for name in ("stress_xx", "stress_zz", "stress_xz", "mean_stress", "dissipation_density"):
        assert mesh.cell_data[name].shape == (mesh.n_cells,)
    # elastic faces dissipate nothing; the viscoelastic core does
    layer, D = np.asarray(mesh.cell_data["layer"]), np.asarray(mesh.cell_data["dissipation_density"])
    assert np.all(D[layer != 1] == 0) and np.all(D[layer == 1] >= 0) and D.max() > 0


def thin_scene(kind: str, support: str) -> dict:
    """Aluminium 1 mm faces, a 0.2 mm viscoelastic core G = 1 MPa (1 + 0.5i), L = 0.2 m: beam1d's
    own kinematics hold (the exact strip agrees with beam1d within 4e-4, docs/plane2d.md)."""
    data = copy.deepcopy(scene_dict())
    data["layers"]["core"]["thickness"] = 0.2e-3
    data["materials"]["foam"].update(G=1e6, eta=0.5)
    data["beam"]["support"] = support
    data["analysis"]["modes"] = 4
    data["model"] = {"kind": "beam1d", "elements": 80} if kind == "beam1d" else {"kind": "plane2d"}
    return data


def bending(summary):
    return [m for m in summary["modes"] if m["kind"] == "bending"]


@pytest.mark.parametrize("support", ["simply-supported", "cantilever"])
def test_thin_core_plane2d_agrees_with_beam1d(support):
    """Thin core: beam1d and plane2d scenes agree to beam1d's accuracy (simply supported: beam1d's
    own error measured against the exact strip in the test; cantilever: 2e-3, which holds beam1d's
    error, 4e-4, plus the 2D section's clamped-root Poisson restraint, +0.02 %)."""
    one, two = (beamdamp.run(thin_scene(kind, support)) for kind in ("beam1d", "plane2d"))
    assert two["model"]["kind"] == "plane2d" and one["model"]["kind"] == "beam1d"
    b1, b2 = bending(one), bending(two)
    n = min(len(b1), len(b2), 3)
    assert n >= 3
    f1, f2 = (np.array([m["frequency_hz"] for m in b[:n]]) for b in (b1, b2))
    e1, e2 = (np.array([m["loss_factor"] for m in b[:n]]) for b in (b1, b2))
    if support == "simply-supported":
        exact = [m for m in strip_modes(layers_of(thin_scene("plane2d", support)), 0.2, "stress", n_modes=6)
                 if m.n > 0 and m.branch == 0][:n]
        fx, ex = np.array([m.frequency_hz for m in exact]), np.array([m.loss_factor for m in exact])
        tol_f = np.abs(f1 / fx - 1) + 1e-3      # beam1d's error + the 2D model's own (< 1e-3 here)
        tol_e = np.abs(e1 / ex - 1) + 2e-3
    else:
        tol_f, tol_e = 2e-3, 2e-3
    assert np.all(np.abs(f2 / f1 - 1) <= tol_f)
    assert np.all(np.abs(e2 / e1 - 1) <= tol_e)


def test_free_free_lists_three_rigid_motions():
    data = thin_scene("plane2d", "free-free")
    data["model"]["elements"] = 40
    summary = beamdamp.run(data)
    assert summary["rigid_modes"]["count"] == 3
    assert summary["rigid_modes"]["description"] == "two translations and the in-plane rotation"
    assert all(m["frequency_hz"] > 1.0 for m in summary["modes"])


def test_plane_strain_scene_matches_the_exact_strip():
    data = scene_dict()
    data["model"].update(plane="strain", elements=40)
    data["analysis"]["modes"] = 4
    summary = beamdamp.run(data)
    exact = strip_modes(layers_of(data), 0.2, "strain", n_modes=4)
    assert [m["frequency_hz"] for m in summary["modes"]] == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert [m["loss_factor"] for m in summary["modes"]] == pytest.approx([m.loss_factor for m in exact], rel=2e-2)


def refusal(data) -> str:
    with pytest.raises(ValueError) as info:
        beamdamp.run(data)
    message = str(info.value)
    assert "\n" not in message
    return message


def test_core_without_nu_is_refused_naming_the_key():
    data = scene_dict()
    del data["materials"]["foam"]["nu"]
    assert "materials.foam.nu" in refusal(data)
    data["model"] = {"kind": "beam1d"}          # beam1d does not need it
    assert beamdamp.run(data)["model"]["kind"] == "beam1d"


def test_granular_core_without_amplitudes_gives_the_small_amplitude_modes():
    """Issue 14 moved this from a refusal: a granular core in plane2d (G_T, nu from the effective-medium
    K_EMT); its amplitude curves are tests/plane2d/test_granular.py's."""
    data = scene_dict(ROOT / "examples" / "granular_cantilever.toml")
    data["model"] = {"kind": "plane2d", "elements": 20, "layer_elements": [1, 2, 1]}
    data["analysis"] = {"type": "modal", "modes": 2}
    summary = beamdamp.run(data)
    assert summary["model"]["kind"] == "plane2d"
    assert summary["fidelity"]["choice"] == "linear"
    assert [m["loss_factor"] for m in summary["modes"]] == [0.0, 0.0]


@pytest.mark.parametrize("change, key", [
    ({"model": {"kind": "plane2d", "layer_elements": [2, 4]}}, "model.layer_elements"),
    ({"model": {"kind": "plane2d", "plane": "shell"}}, "model.plane"),
    ({"model": {"kind": "plane2d", "elements": 0}}, "model.elements"),
    ({"analysis": {"type": "modal", "mse": True}}, "analysis.mse"),
    ({"analysis": {"type": "transient", "duration": 0.1,
                   "excitation": {"kind": "initial-deflection", "amplitude": 1e-4}}}, "materials.foam.model"),
])
def test_refused_parameters(change, key):
    data = scene_dict()
    data.update(change)
    assert key in refusal(data)


def test_elastic_core_scene_matches_the_exact_strip():
    """An elastic core (E and nu: real modes, Lanczos) through the scene route; a G-only elastic
    core is refused naming its nu."""
    data = scene_dict()
    G, nu = 0.2e6, 0.45
    data["materials"]["foam"] = {"model": "elastic", "E": 2 * G * (1 + nu), "nu": nu, "density": 1000.0}
    data["model"]["elements"] = 40
    data["analysis"]["modes"] = 4
    summary = beamdamp.run(data)
    assert summary["eigenproblem"] == "real"
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    exact = strip_modes([al, Layer(20e-3, G, nu, 1000.0), al], 0.2, "stress", n_modes=4)
    assert [m["frequency_hz"] for m in summary["modes"]] == pytest.approx([m.frequency_hz for m in exact], rel=5e-3)
    assert all(m["loss_factor"] == 0 for m in summary["modes"])
    data["materials"]["foam"] = {"model": "elastic", "G": G, "density": 1000.0}
    message = refusal(data)
    assert "materials.foam.nu" in message and "give E and nu" in message
