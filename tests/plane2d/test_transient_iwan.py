"""plane2d transient with a Masing/Iwan core (the tensor Iwan law of constitutive.masing_tensor).

Oracles: the stepper's energy account closed to the Newton tolerance in plane strain and plane
stress (sigma_yy = 0 per point); the thin-core cantilever's free decay against beam1d's transient
with the same law (slow); pressure coupling refused in one line (the law has no mu_D p)."""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from constitutive.continuum import contract
from constitutive.masing import MasingLaw

import beamdamp
from beamdamp.plane2d.transient import Plane2DCore

sys.path.insert(0, str(Path(__file__).parent))
from test_transient import (DECAY, _free_decay, _sigma_yy, _thick, decay_against_beam1d,  # noqa: E402
                            hht_release)

# the masing-split form (b = 1, an elastic branch with memory) on few nodes (the cost is per element)
LAW = MasingLaw(G_max=1.4e5, gamma_r=2e-3, a=1.3, b=1.0, G_E=6e4, gamma_E=3e-3, nodes_per_decade=4, node_min=1e-5)


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_iwan_core_closes_its_balance_and_stays_in_the_cap(plane):
    model = _thick(n=6, plane=plane)
    core = Plane2DCore(model, LAW, bulk_modulus=6e5)
    t, w, f, nm = _free_decay(model, core, 40, 1, 0.005, amplitude=2e-3)
    E, st = nm.energy(), nm.state
    assert E.dissipated > 0.1 * E.work_in              # the Iwan core damps at this amplitude
    assert E.balance_error < 1e-7                       # the Newton tolerance (rtol 1e-7); measured 2e-8
    k, R = LAW._k, np.sqrt(2.0) * LAW._k * LAW._gy
    s = st.z.reshape(st.z.shape[0], -1)[:, :4 * k.size].reshape(st.z.shape[0], k.size, 4)
    assert np.all(np.sqrt(contract(s, s)) <= R * (1 + 1e-12))
    assert np.all(st.dissipated >= -1e-12 * np.max(st.dissipated))
    if plane == "stress":
        assert np.max(np.abs(st.e_yy)) > 1e-5          # the lateral strain is free
        # HHT zeroes the end point's sigma_yy (the end tangents)
        nm = hht_release(model, core, 6, 40)
        assert np.max(np.abs(_sigma_yy(core, nm.state))) < 1e-11 * np.max(np.abs(nm.state.s_D[:, 3]))
        assert nm.state.dissipated.max() > 0.0


def test_iwan_core_refuses_the_pressure_coupling_in_one_line():
    model = _thick(n=4, plane="strain")
    with pytest.raises(ValueError, match="pressure_coupling = true needs a core law with a friction limit mu_D p"):
        Plane2DCore(model, LAW, bulk_modulus=6e5, pressure_coupling=True)
    with open(DECAY, "rb") as handle:
        sc = tomllib.load(handle)
    sc["output"] = {"vtk": False, "plots": False}
    sc["materials"]["glass-beads"] = {"model": "iwan", "G_max": 4e7, "gamma_r": 1e-4, "density": 1500, "K": 1.2e8}
    sc["model"] = {"kind": "plane2d", "elements": 6, "layer_elements": [1, 2, 1], "pressure_coupling": True}
    with pytest.raises(ValueError, match="materials.glass-beads is MasingLaw .its G_max, gamma_r hold at the"):
        beamdamp.run(sc)


@pytest.mark.slow
@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_thin_iwan_core_decay_agrees_with_beam1d(plane):
    # the Dahl test's scene (test_transient.test_thin_granular_core_decay_agrees_with_beam1d) with a
    # masing-split Iwan core in both models (few nodes: the 2D cost is per element); the two
    # transients must agree within the 1D model's accuracy, as for Dahl
    core = {"model": "iwan", "G_max": 4e7, "gamma_r": 1e-3, "a": 1.3, "b": 1.0, "G_E": 1.8e7, "gamma_E": 3e-3,
            "nodes_per_decade": 4, "node_min": 1e-6, "density": 1500, "K": 1.21e8}
    decay_against_beam1d(plane, core)


def test_core_states_are_plain_arrays_that_a_checkpoint_stores(tmp_path):
    # save_checkpoint writes every TensorState field with np.savez; load reads without pickles
    from constitutive import DahlLaw

    model = _thick(n=4, plane="strain")
    for law in (LAW, DahlLaw(G_E=6e4, G_D=1.4e5, mu_D=0.15, P=3e3), None):
        core = Plane2DCore(model, law, bulk_modulus=6e5) if law is not None else Plane2DCore(model)
        state = core.initial_state()
        np.savez(tmp_path / "s.npz", **{k: np.asarray(v) for k, v in state._asdict().items()})
        with np.load(tmp_path / "s.npz") as data:
            back = type(state)(**{k: data[k] for k in data.files})
        assert all(np.array_equal(a, b) for a, b in zip(state, back))
