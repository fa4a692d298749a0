"""``frf`` of a granular core with ``[model] kind = "plane2d"``: the equivalent-linear harmonic
response (``GranularCore2D.harmonic_response``). At a vanishing force it is the exact strip's
response with the core at its small-strain modulus; at a finite force it is the fixed point of
exact solves with the moduli of its own strains; on the thin-core example it agrees with beam1d."""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from constitutive import DahlLaw

from beamdamp.plane2d.exact import Layer, strip_response
from beamdamp.plane2d.granular import GranularCore2D
from beamdamp.plane2d.model import Plane2D, solve_modes

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "granular_cantilever.toml"
LAW = DahlLaw(G_E=6e6, G_D=14e6, mu_D=0.15, P=3e4)
K = 45e6
AL = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
# the core at the law's small-strain modulus G_T with the bulk modulus K
CORE = Layer(10e-3, G=LAW.G_T, nu=(3 * K - 2 * LAW.G_T) / (2 * (3 * K + LAW.G_T)), density=1500)


def _model(support, n, layer_elements):
    return Plane2D(length=0.3, width=0.03, layers=[AL, CORE, AL], support=support, plane="stress",
                   n_elements=n, layer_elements=layer_elements)


def test_vanishing_force_is_the_exact_strip_at_the_small_strain_modulus():
    """1 uN: core strains ~5e-10, G* = G_T to ~1e-9; the receptance below, between and above the
    first two resonances against the exact strip (transfer matrix, no mesh): within 0.5 %
    (measured 1.9e-3 on this mesh, 1.1e-2 on 24 x (1, 2, 1): the mesh error, not the law)."""
    model = _model("simply-supported", 48, (2, 4, 2))
    core = GranularCore2D(model, LAW, K)
    f1 = solve_modes(model, 1, G_core=LAW.G_T).frequency_hz[0]
    f = np.array([0.5, 0.9, 1.1, 2.0]) * f1
    x_out = [0.15, 0.1]
    H, gamma_max, its = core.harmonic_response(f, model.point_force(0.1), model.deflection_operator(x_out), 1e-6)
    exact = strip_response([AL, CORE, AL], 0.3, 0.03, f, 0.1, x_out, 1e-3 + 5e-3)
    assert np.max(np.abs(H / exact - 1)) < 5e-3
    assert gamma_max.max() < 1e-9


@pytest.mark.parametrize("force", [0.05, 1.0])
def test_finite_force_is_the_fixed_point_of_exact_solves(force):
    """At 0.05 N (gamma_eq ~2e-4) and 1 N (~2e-3, past the friction limit) near the first
    resonance of a cantilever: the LU-reusing iteration gives the iteration of exact solves
    (``slow = 0``) to 1e-6, and its U is the exact solve with the moduli of U's own point
    strains (scipy spsolve on the assembled matrix) to 1e-6; the response is far from linear."""
    model = _model("cantilever", 16, (1, 2, 1))
    core = GranularCore2D(model, LAW, K)
    f1 = solve_modes(model, 1, G_core=LAW.G_T).frequency_hz[0]
    f = f1 * np.linspace(0.8, 1.1, 3)
    load, everything = model.point_force(0.3), sp.eye(model.n, format="csr")
    H, _, _ = core.harmonic_response(f, load, everything, force)
    H_exact_solves, _, _ = core.harmonic_response(f, load, everything, force, slow=0.0)
    assert np.max(np.abs(H - H_exact_solves)) < 1e-6 * np.max(np.abs(H))
    H_linear, _, _ = core.harmonic_response(f, load, everything, 1e-9)
    assert np.max(np.abs(H / H_linear - 1)) > 0.05
    for k, fk in enumerate(f):
        U = H[k] * force
        pm = core.point_moduli(U)
        pm = core.point_moduli(U, pm["G"])        # e_yy (plane stress) with the converged moduli
        A = core.stiffness(pm["lam"], pm["G"], (2 * math.pi * fk) ** 2)
        U_again = sla.spsolve(A.tocsc(), load * force)
        assert np.linalg.norm(U_again - U) < 1e-6 * np.linalg.norm(U)


def _example(kind, frequencies, force=0.05, **model):
    raw = tomllib.loads(EXAMPLE.read_text())
    raw["model"] = {"kind": kind, **model}
    raw["analysis"] = {"type": "frf", "force": force, "frequencies": list(frequencies)}
    raw["output"] = {"vtk": False, "plots": False}
    return raw


def test_scene_writes_frf_csv(tmp_path):
    import beamdamp

    summary = beamdamp.run(_example("plane2d", [60.0, 70.0, 78.0, 85.0, 95.0], elements=12, layer_elements=[1, 2, 1]), tmp_path / "a")
    assert summary["model"]["kind"] == "plane2d" and summary["fidelity"]["choice"] == "equivalent-linear"
    with open(tmp_path / "a" / "frf.csv") as handle:
        rows = list(csv.reader(handle))
    assert rows[0][0] == "frequency_hz" and rows[0][-1] == "gamma_max" and len(rows) == 6
    assert float(rows[3][-1]) > 1e-5         # the core strain of the resonant response


@pytest.mark.slow
def test_transient_check_of_a_plane2d_frf_is_its_time_domain_response(tmp_path, monkeypatch):
    # beam1d's check (beamdamp.nonlinear.transient.forced_response) on the plane2d core
    # (beamdamp.plane2d.transient, plane stress): F sin(2 pi f t) ramped over 10 periods, the first
    # harmonic of the last 6 of 18 periods, against the equivalent-linear receptance of the same
    # model at ~0.7 f1 (off resonance: steady in 18 periods). At 40 steps per period instead of the
    # check's 200 (cost); measured with the time-domain core directly (6 elements, 14 periods, ramp
    # 6, 40 steps per period): +0.41 % at 1e-3 N, +0.41 % at 0.05 N, +0.46 % at 0.2 N
    import beamdamp
    from beamdamp.nonlinear import transient

    forced = transient.forced_response
    monkeypatch.setattr(transient, "forced_response", lambda *a, **k: forced(*a, steps_per_period=40, **k))
    raw = _example("plane2d", [45.0, 50.0, 55.0, 60.0, 65.0], elements=6, layer_elements=[1, 2, 1])
    raw["analysis"].update(transient_check=[55.0], transient_periods=18)
    summary = beamdamp.run(raw, tmp_path)
    (check,) = summary["transient_check"]
    assert abs(check["difference"]) < 0.01
    assert check["balance_error"] < 1e-6
    assert check["amplitude_equivalent_linear"] == pytest.approx(
        float(np.loadtxt(tmp_path / "frf.csv", delimiter=",", skiprows=1)[2, 3]) * 0.05, rel=1e-6)


@pytest.mark.slow
def test_thin_core_agrees_with_beam1d_on_the_example_cantilever():
    """0.05 N at the tip (tip ~1 mm, gamma ~2e-4, eta ~0.07): the first peak's frequency within
    0.5 % and its half-power loss factor within 3 % of beam1d's (the 2D and 1D modal curves'
    agreement on this example: 0.11 % and 0.25-1.8 %; measured here 0.09 % and 0.8 %)."""
    import beamdamp

    f = np.linspace(60.0, 110.0, 26)
    one = beamdamp.run(_example("beam1d", f, elements=40))
    two = beamdamp.run(_example("plane2d", f, elements=80, layer_elements=[2, 4, 2]))
    p1, p2 = one["peaks"][0], two["peaks"][0]
    assert p2["frequency_hz"] == pytest.approx(p1["frequency_hz"], rel=5e-3)
    assert p2["loss_factor"] == pytest.approx(p1["loss_factor"], rel=3e-2)
