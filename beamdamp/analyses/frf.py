"""Frequency response: steady harmonic response to a point force or a base acceleration.

At each circular frequency omega = 2 pi f the complex amplitude solves

    (K(G*) - omega^2 M) U = F

with ``F = N(x_F)^T`` for a unit transverse force at ``x_F`` (receptance w(x)/F, m/N), or
``F = -(M_full r)_free`` for a unit base acceleration in coordinates relative to the moving
supports (``Beam1D.base_acceleration_load``); the transmissibility of the absolute deflection to the
base displacement is ``T = 1 - omega^2 w_rel(x) / a_base`` (dimensionless, 1 at omega -> 0).

A hysteretic core (amplitude-dependent law) has no receptance independent of the load: its FRF is
the equivalent-linear response at the force ``force`` (N), beamdamp.nonlinear.analyses.nonlinear_frf,
written in the same frf.csv layout (``FrfCsv``).

Peaks of |H| at each response point get half-power loss factors from ``beamdamp.damping.half_power``
(eta = (f_2^2 - f_1^2) / (2 f_0^2), exact for one mode with a constant complex modulus); with
``refine_peaks`` each peak is re-sampled on a fine local grid first, so the estimate does not depend
on the coarse grid's spacing.

Example::

    f = np.linspace(10, 1000, 1000)
    H = solve_frf(beam, 1e6 * (1 + 0.5j), f, beam.point_force(0.15), beam.deflection_operator([0.15]))
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from beamdamp.nonlinear.fidelity import is_nonlinear
from beamdamp.scene import Key, at_least, one_of, positive, register_analysis

_CHUNK = 100  # frequencies solved between two writes of frf.csv


# one solve per frequency and a row of frf.csv each: 1e5 frequencies is minutes and ~10 MB; beyond,
# the grid alone would fill memory (1e8 frequencies: 0.8 GB of frequencies, 1.6 GB per response point)
MAX_FREQUENCIES = 100_000
# omega^2 M overflows near 1e150 Hz; a beam model means nothing far below that already
MAX_FREQUENCY_HZ = 1e9


def _check_count(n: int, key: str) -> None:
    if n > MAX_FREQUENCIES:
        raise ValueError(f"{key} = {n}: at most {MAX_FREQUENCIES} frequencies (one solve per frequency; {n:g} "
                         f"would need ~{n * 24 / 1e9:.3g} GB of memory per response point and a {n * 60 / 1e9:.3g} GB "
                         "frf.csv): use fewer, or a narrower f_min..f_max (refine_peaks re-samples each peak)")


def frequency_grid(params: dict) -> np.ndarray:
    """Frequencies (Hz) from ``frequencies`` (a list) or ``f_min``, ``f_max``, ``n_frequencies``,
    ``spacing`` ("linear" | "log") of the ``[analysis]`` table."""
    if params.get("frequencies") is not None:
        if params.get("f_min") is not None or params.get("f_max") is not None:
            raise ValueError("analysis: give either frequencies or f_min/f_max, not both")
        _check_count(len(params["frequencies"]), "analysis.frequencies (a list of)")
        f = np.asarray(params["frequencies"], dtype=float)
        if np.any(f <= 0) or np.any(np.diff(f) <= 0):
            raise ValueError("analysis.frequencies must be > 0 and strictly increasing")
        if f[-1] > MAX_FREQUENCY_HZ:
            raise ValueError(f"analysis.frequencies must be <= {MAX_FREQUENCY_HZ:g} Hz (got {f[-1]:g})")
        return f
    lo, hi, n = params.get("f_min"), params.get("f_max"), params.get("n_frequencies", 1000)
    if lo is None or hi is None:
        raise ValueError("analysis: give frequencies (Hz list), or f_min and f_max (Hz)")
    if not hi > lo:
        raise ValueError(f"analysis.f_max must be > f_min (got {hi} <= {lo})")
    if n < 2:
        raise ValueError(f"analysis.n_frequencies must be >= 2 (got {n})")
    _check_count(n, "analysis.n_frequencies")
    if hi > MAX_FREQUENCY_HZ:
        raise ValueError(f"analysis.f_max must be <= {MAX_FREQUENCY_HZ:g} Hz (got {hi:g})")
    if params.get("spacing", "linear") == "log":
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


# Half-power loss factor error versus samples per half-power band (f2 - f1)/df, worst over grid
# offsets, one hysteretic mode eta = 0.02 (measured): 2 -> 31 %, 3 -> 14 %, 5 -> 4.7 %, 10 -> 1.5 %.
MIN_SAMPLES_PER_BAND = 10


def peak_resolution_warnings(f_hz, peaks) -> list[str]:
    """Warnings for half-power peaks whose band f2 - f1 holds fewer than MIN_SAMPLES_PER_BAND
    frequency samples of the grid ``f_hz`` (their loss factor is then off by up to tens of %)."""
    f = np.asarray(f_hz, dtype=float)
    out = []
    for pk in peaks:
        i = int(np.clip(np.searchsorted(f, pk["frequency_hz"]), 1, f.size - 1))
        samples = (pk["f2"] - pk["f1"]) / (f[i] - f[i - 1])
        if samples < MIN_SAMPLES_PER_BAND:
            out.append(f"peak at {pk['frequency_hz']:.5g} Hz: its half-power band holds {samples:.2g} frequency "
                       f"samples (< {MIN_SAMPLES_PER_BAND}): loss factor {pk['loss_factor']:.3g} may be off by "
                       "5-30 %; refine the frequency grid around it (or refine_peaks = true)")
    return out


def solve_frf(beam, G_q, f_hz, load, outputs, progress: bool = False, shapes_at=None):
    """Complex response ``outputs @ U(f)`` (n_f, n_out) to the load vector ``load`` (n,) over the
    frequencies ``f_hz`` (Hz); ``outputs`` a sparse (n_out, n) observation matrix. ``shapes_at``:
    indices of frequencies whose full response U (n,) is also returned (dict index -> U)."""
    from tqdm import tqdm

    K = beam.stiffness(G_q).astype(complex).tocsr()
    M = beam.M.astype(complex).tocsr()
    factor = beam.harmonic_solver(K, M)         # the model's own factorisation of K - omega^2 M
    b = np.asarray(load, dtype=complex)
    outputs = sp.csr_matrix(outputs)
    f_hz = np.asarray(f_hz, dtype=float)
    H = np.empty((f_hz.size, outputs.shape[0]), dtype=complex)
    shapes = {}
    keep = set(shapes_at or ())
    for i, f in enumerate(tqdm(f_hz, desc="frf", unit="freq", disable=None if progress else True, leave=False)):
        U = factor((2 * math.pi * f) ** 2)(b)
        H[i] = outputs @ U
        if i in keep:
            shapes[i] = U
    return (H, shapes) if shapes_at is not None else H


class FrfCsv:
    """frf.csv, the one layout of every FRF (linear or at a force level), written row by row so that an
    interrupted run leaves what was solved: ``frequency_hz``, then ``re_<x>``, ``im_<x>``, ``abs_<x>``,
    ``phase_deg_<x>`` of H at each response point x (m; H in the unit of the analysis' ``quantity``),
    then ``gamma_max``: the largest core strain amplitude at that frequency (an FRF at a force level,
    i.e. a nonlinear core; empty for the unit load of a linear core).

    Example::

        with FrfCsv(out / "frf.csv", [0.15]) as table:
            table.write(f, H)                    # (n_f,), (n_f, n_points)
    """

    def __init__(self, path, x_out):
        self.path = Path(path)
        self.handle = self.path.open("w", newline="")
        self.writer = csv.writer(self.handle, lineterminator="\n")
        self.writer.writerow(["frequency_hz"] + [f"{c}_{x:g}" for x in x_out for c in ("re", "im", "abs", "phase_deg")]
                             + ["gamma_max"])

    def write(self, f_hz, H, gamma_max=None) -> None:
        for i, (fi, h_row) in enumerate(zip(f_hz, H)):
            row = [f"{fi:.10g}"]
            for h in h_row:
                row += [f"{h.real:.10g}", f"{h.imag:.10g}", f"{abs(h):.10g}", f"{math.degrees(np.angle(h)):.6g}"]
            self.writer.writerow(row + ["" if gamma_max is None else f"{gamma_max[i]:.6g}"])
        self.handle.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.handle.close()


def run_frf(scene, beam, outdir: Path) -> dict:
    """The ``frf`` analysis: response CSV, half-power peaks, ODS at the peaks (VTK), Bode plot.
    A hysteretic core law (amplitude-dependent: beamdamp.nonlinear.fidelity.is_nonlinear) is
    answered at the force level ``force`` by beamdamp.nonlinear.analyses.nonlinear_frf."""
    if is_nonlinear(scene.core.law):
        from beamdamp.nonlinear.analyses import nonlinear_frf

        return nonlinear_frf(scene, beam, outdir)
    from beamdamp.analyses import core_modulus
    from beamdamp.damping import half_power

    p = scene.analysis
    outdir = Path(outdir)
    L = beam.length
    f = frequency_grid(p)
    G_q = core_modulus(scene, beam)
    from beamdamp.analyses.modal import solve_modes

    solve_modes(beam, G_q.real, 1)      # refuses a mesh too fine for double precision (check_roundoff)
    x_out = p["response_at"] if p["response_at"] is not None else [beam.reference_point]
    for x in x_out:
        if not 0 <= x <= L:
            raise ValueError(f"analysis.response_at must lie in [0, {L}] m (got {x})")
    out_op = beam.deflection_operator(x_out)
    if p["excitation"] == "force":
        x_f = p["force_at"] if p["force_at"] is not None else beam.reference_point
        if not 0 <= x_f <= L:
            raise ValueError(f"analysis.force_at must lie in [0, {L}] m (got {x_f})")
        load = beam.point_force(x_f)
        quantity, unit = "receptance", "m/N"
    else:
        if beam.support == "free-free":
            raise ValueError("analysis.excitation = 'base' needs supports: beam.support is free-free")
        if p["force_at"] is not None:
            raise ValueError("analysis.force_at is only for excitation = 'force'")
        x_f = None
        load = beam.base_acceleration_load()
        quantity, unit = "transmissibility", "1 (absolute deflection / base displacement)"

    def response(freqs):
        H = solve_frf(beam, G_q, freqs, load, out_op)
        if p["excitation"] == "base":
            H = 1.0 - (2 * math.pi * np.asarray(freqs))[:, None] ** 2 * H
        return H

    # written chunk by chunk: an interrupted run leaves a readable frf.csv of what was solved
    from tqdm import tqdm

    csv_path = outdir / "frf.csv"
    H = np.empty((f.size, len(x_out)), dtype=complex)
    with FrfCsv(csv_path, x_out) as table, tqdm(total=f.size, desc="frf", unit="freq", disable=None,
                                                 leave=False) as bar:
        for start in range(0, f.size, _CHUNK):
            chunk = slice(start, min(start + _CHUNK, f.size))
            H[chunk] = response(f[chunk])
            table.write(f[chunk], H[chunk])
            bar.update(chunk.stop - chunk.start)

    peaks = []
    for j, x in enumerate(x_out):
        found = half_power(f, np.abs(H[:, j]), n_peaks=f.size) if f.size >= 5 else []
        for coarse in found:
            peak = coarse
            if p["refine_peaks"]:
                width = max(coarse["f2"] - coarse["f1"], 4 * np.median(np.diff(f)))
                fine = np.linspace(max(coarse["frequency_hz"] - 2 * width, 1e-3 * f[0]),
                                   coarse["frequency_hz"] + 2 * width, 401)
                refined = half_power(fine, np.abs(response(fine)[:, j]), n_peaks=1)
                peak = refined[0] if refined else coarse
            entry = {"response_at": x, **peak}
            if p["refine_peaks"]:
                entry["coarse_loss_factor"] = coarse["loss_factor"]
            peaks.append(entry)

    files = [csv_path]
    if scene.output["vtk"] and peaks:
        from beamdamp.output.vtk import write_series

        f_peaks = np.array(sorted({pk["frequency_hz"] for pk in peaks if pk["response_at"] == x_out[0]}))
        if f_peaks.size:
            _, shapes = solve_frf(beam, G_q, f_peaks, load, out_op, shapes_at=range(f_peaks.size))
            vectors = np.column_stack([shapes[i] for i in range(f_peaks.size)])
            labels = [f"ods_{fp:.6g}Hz".replace(".", "p") for fp in f_peaks]
            files += write_series(outdir, "ods", beam, vectors, labels, steps=list(f_peaks), G_q=G_q,
                                  normalise=False)
    if scene.output["plots"]:
        from beamdamp.output.plots import plot_frf

        files.append(plot_frf(outdir / "frf.png", f, H, x_out, quantity, unit, peaks))
    # refined peaks were re-sampled on 401 points over 4 bands: only coarse ones need the check
    resolution = [] if p["refine_peaks"] else peak_resolution_warnings(f, peaks)
    return {
        **({"warnings": resolution} if resolution else {}),
        "excitation": p["excitation"],
        "force_at": x_f,
        "response_at": x_out,
        "quantity": quantity,
        "unit": unit,
        "n_frequencies": int(f.size),
        "frequency_range_hz": [float(f[0]), float(f[-1])],
        "peaks": peaks,
        "peak_loss_factor_method": "half-power, eta = (f2^2 - f1^2) / (2 f0^2)"
                                   + (", refined on a 401-point local grid" if p["refine_peaks"] else ""),
        "files": [str(Path(x).relative_to(outdir)) for x in files],
    }


register_analysis(
    "frf",
    {
        "excitation": Key("str", "force", one_of("force", "base"), "unit point force or unit base acceleration"),
        "force_at": Key("float", None, doc="x of the point force, m (default: tip / mid-span)"),
        "response_at": Key("floats", None, doc="x of the response points, m (default: tip / mid-span)"),
        "frequencies": Key("floats", None, positive, "explicit list of frequencies, Hz"),
        "f_min": Key("float", None, positive, "lowest frequency, Hz"),
        "f_max": Key("float", None, positive, "highest frequency, Hz"),
        "n_frequencies": Key("int", 1000, at_least(2), "number of frequencies from f_min to f_max"),
        "spacing": Key("str", "linear", one_of("linear", "log"), "spacing of the frequency range"),
        "refine_peaks": Key("bool", True, doc="re-sample each peak finely for the half-power estimate"),
        "force": Key("float", None, positive, "force amplitude, N (required for a nonlinear core)"),
        "transient_check": Key("floats", None, positive, "frequencies, Hz, checked with the transient solver "
                                                         "(nonlinear core)"),
        "transient_periods": Key("int", 40, at_least(18), "forcing periods of each transient check (10 of ramp)"),
    },
    run_frf,
    "harmonic response: receptance or transmissibility, half-power peaks",
)
