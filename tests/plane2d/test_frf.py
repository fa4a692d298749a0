"""``frf`` with ``[model] kind = "plane2d"``: the direct complex solve at each frequency against
the exact forced response of the simply supported strip (``exact.strip_response``: a sine series
in x, the transfer matrix through the thickness, no modes), in beam1d's frf.csv layout."""

import csv
from pathlib import Path

import numpy as np
import pytest

import beamdamp
from .example_scene import example_scene
from beamdamp.plane2d.exact import Layer, strip_modes, strip_response

AL = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
FOAM = Layer(20e-3, G=0.2e6 * (1 + 0.3j), nu=0.45, density=1000)   # the example's core


def frf_scene(**analysis) -> dict:
    return example_scene(analysis={"type": "frf", **analysis})


def read_frf(path: Path):
    with open(path) as handle:
        rows = list(csv.reader(handle))
    return rows[0], np.array([[float(v) if v else np.nan for v in r] for r in rows[1:]])


def test_exact_response_converges_and_peaks_at_the_strip_modes():
    """The oracle itself: the series converges (200 vs 400 terms), and |H| peaks at the exact
    strip's flexural frequency n = 1 (a separate computation: root finding on the free problem)."""
    f = np.linspace(38.0, 47.0, 37)
    H200 = strip_response([AL, FOAM, AL], 0.2, 0.01, f, 0.1, [0.1], 11e-3, n_terms=200)
    H400 = strip_response([AL, FOAM, AL], 0.2, 0.01, f, 0.1, [0.1], 11e-3, n_terms=400)
    assert np.max(np.abs(H200 / H400 - 1)) < 1e-6
    f1 = strip_modes([AL, FOAM, AL], 0.2, "stress", n_modes=1)[0].frequency_hz
    assert abs(f[np.argmax(np.abs(H400[:, 0]))] - f1) < 0.5     # grid spacing 0.25 Hz, eta = 0.18


def test_plane2d_frf_matches_the_exact_strip(tmp_path):
    """Receptance w(x)/F at the core's mid-height, unit force on the top face at mid-span, over the
    first three flexural modes (42, 125, 252 Hz): within 0.5 % of the exact strip in complex value
    (measured: 2e-3 at the mode-3 peak, 1e-4 elsewhere); frf.csv in beam1d's layout."""
    f = [20.0, 42.33, 80.0, 124.67, 180.0, 251.6, 300.0]
    x_out = [0.1, 0.05]
    summary = beamdamp.run(frf_scene(frequencies=f, response_at=x_out, force_at=0.1, refine_peaks=False),
                           tmp_path / "out")
    assert summary["model"]["kind"] == "plane2d" and summary["quantity"] == "receptance"
    header, table = read_frf(tmp_path / "out" / "frf.csv")
    assert header == ["frequency_hz"] + [f"{c}_{x:g}" for x in x_out for c in ("re", "im", "abs", "phase_deg")] \
        + ["gamma_max"]
    H = table[:, 1:9:4] + 1j * table[:, 2:9:4]
    exact = strip_response([AL, FOAM, AL], 0.2, 0.01, f, 0.1, x_out, 1e-3 + 10e-3)
    assert np.max(np.abs(H / exact - 1)) < 5e-3


def test_plane2d_frf_peak_loss_factor(tmp_path):
    """Half-power loss factor of the first peak against the exact strip's eta of flexural mode 1
    (the half-power estimate of an isolated mode with constant complex modulus is exact; the
    neighbouring modes bias it by their background): within 3 %."""
    summary = beamdamp.run(frf_scene(f_min=25.0, f_max=62.0, n_frequencies=75, refine_peaks=False), tmp_path / "o")
    mode1 = strip_modes([AL, FOAM, AL], 0.2, "stress", n_modes=1)[0]
    peak = summary["peaks"][0]
    assert peak["frequency_hz"] == pytest.approx(mode1.frequency_hz, rel=5e-3)
    assert peak["loss_factor"] == pytest.approx(mode1.loss_factor, rel=3e-2)
