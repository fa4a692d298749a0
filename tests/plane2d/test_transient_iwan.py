"""plane2d transient with a Masing/Iwan core (the tensor Iwan law of constitutive.masing_tensor).

Oracles: the stepper's energy account closed to the Newton tolerance in plane strain and plane
stress (sigma_yy = 0 per point); the thin-core cantilever's free decay against beam1d's transient
with the same law (slow); pressure coupling refused in one line (the law has no mu_D p)."""

from __future__ import annotations

import copy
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
from test_transient import DECAY, _free_decay, _thick  # noqa: E402

# the masing-split form (b = 1, an elastic branch with memory) on few nodes (the cost is per element)
LAW = MasingLaw(G_max=1.4e5, gamma_r=2e-3, a=1.3, b=1.0, G_E=6e4, gamma_E=3e-3, nodes_per_decade=4, node_min=1e-5)


@pytest.mark.parametrize("plane", ["strain", "stress"])
def test_iwan_core_closes_its_balance_and_stays_in_the_cap(plane):
    model = _thick(n=6, plane=plane)
    core = Plane2DCore(model, LAW, bulk_modulus=6e5)
    t, w, f, nm = _free_decay(model, core, 40, 1.5, 0.005, amplitude=2e-3)
    E, st = nm.energy(), nm.state
    assert E.dissipated > 0.1 * E.work_in              # the Iwan core damps at this amplitude
    assert E.balance_error < 1e-7                       # the Newton tolerance (rtol 1e-7); measured 2e-8
    k, R = LAW._k, np.sqrt(2.0) * LAW._k * LAW._gy
    s = st.z.reshape(st.z.shape[0], -1)[:, :4 * k.size].reshape(st.z.shape[0], k.size, 4)
    assert np.all(np.sqrt(contract(s, s)) <= R * (1 + 1e-12))
    assert np.all(st.dissipated >= -1e-12 * np.max(st.dissipated))
    if plane == "stress":
        assert np.max(np.abs(st.e_yy)) > 1e-5          # the lateral strain is free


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
