"""Modal analysis: real modes for an elastic core, complex modes for a viscoelastic one.

The free vibration ``(K(G*) - lambda M) phi = 0`` with ``K(G*) = K_faces + B^T diag(w G*) B``.
For a complex core modulus G* = G'(1 + i eta) the eigenvalue is ``lambda = omega^2 = Omega^2 (1 + i
eta_n)``; each mode reports

    frequency_hz = sqrt(Re lambda) / (2 pi),      loss_factor = Im lambda / Re lambda

(the Mead–Markus / Rao / modal-strain-energy convention of docs/design.md; it is *not* Re sqrt(lambda),
which differs by ~1 % at eta = 0.3). The modal-strain-energy (MSE) approximation solves the real
problem with K(G') and takes ``eta_n = phi^T Im K phi / phi^T Re K phi``; summary.json reports its
relative difference to the complex solution.

Rigid-body motions left by the support (``beam.rigid_modes``) are solved for and reported
separately (``rigid_modes`` in the summary), never listed among ``modes``. Modes are classified
``bending`` (more than half of the kinetic energy in the transverse translation) or ``axial``.

Example::

    modes = solve_modes(beam, 1e6 * (1 + 0.5j), 6)
    modes.frequency_hz, modes.loss_factor, modes.kind
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as sla

from beamdamp.nonlinear.fidelity import is_nonlinear
from beamdamp.scene import Key, at_least, positive, register_analysis


@dataclass
class Modes:
    """Eigenpairs of a beam: ``eigenvalues`` lambda (rad^2/s^2, complex), ``vectors`` (n, k) on the
    free dofs (normalised phi^T M phi = 1, unconjugated), ``kind`` per mode; frequency (Hz) and loss
    factor follow from lambda (module docstring)."""

    eigenvalues: np.ndarray
    vectors: np.ndarray
    kind: list[str]
    transverse_fraction: np.ndarray
    n_rigid: int = 0

    @property
    def frequency_hz(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.eigenvalues.real, 0.0)) / (2.0 * math.pi)

    @property
    def loss_factor(self) -> np.ndarray:
        return self.eigenvalues.imag / self.eigenvalues.real


def _shift(beam) -> float:
    # well below the first eigenvalue of any support: 1 % of the faces-alone simply supported one
    sec = beam.section()
    return -0.01 * (math.pi / beam.length) ** 4 * sec["EI_faces"] / sec["mass_per_length"]


# Round-off of the assembled stiffness: the lowest eigenvalue of a fourth-order (bending) problem
# carries a relative error ~ eps lambda_max / lambda_1, which grows like n_elements^4 (measured on the
# simply supported benchmark and a cantilever, 500-20000 elements, docs/validation-beam.md: frequency
# error / (eps lambda_max / lambda_1) = 1.4e-6 ... 1.3e-5; lambda_max from Gershgorin's row sums).
ROUNDOFF_GAIN = 2e-5      # the largest measured ratio, rounded up
ROUNDOFF_LIMIT = 1e-3     # refuse a mesh whose estimated lowest-frequency error exceeds 0.1 %


def roundoff_error(beam, K, lam_1: float) -> float:
    """Estimated relative round-off error of the lowest frequency sqrt(lam_1)/2pi of ``beam`` with
    stiffness ``K``: ROUNDOFF_GAIN eps lambda_max / lam_1, lambda_max <= max_i sum_j |K_ij| / M_ii.

    Example: 80 elements of the simply supported benchmark give ~1e-13; 10000 elements ~2e-2
    (measured 1.6e-2)."""
    m = beam.M.diagonal()
    rows = np.asarray(abs(K.real).sum(axis=1)).ravel()
    lam_max = float(np.max(rows[m > 0] / m[m > 0])) if np.any(m > 0) else np.inf
    return ROUNDOFF_GAIN * np.finfo(float).eps * lam_max / max(float(lam_1), np.finfo(float).tiny)


def check_roundoff(beam, K, lam_1: float) -> None:
    """ValueError naming ``model.elements`` when ``roundoff_error`` exceeds ROUNDOFF_LIMIT, with the
    largest element count that stays within it (the estimate grows like n_elements^3.2 from 2000 to
    50000 elements on the benchmark, the measured error like n^4: the count suggested uses n^3,
    so it errs small)."""
    err = roundoff_error(beam, K, lam_1)
    if err > ROUNDOFF_LIMIT:
        n_max = int(beam.n_elements * (ROUNDOFF_LIMIT / err) ** (1.0 / 3.0))
        raise ValueError(f"model.elements = {beam.n_elements} is too fine: round-off in the bending stiffness "
                         f"would move the lowest frequency by ~{err:.1%} (limit {ROUNDOFF_LIMIT:.1%}); use at most "
                         f"~{n_max} elements (cubic elements converge long before: see docs/validation-beam.md)")


class BandedLU:
    """Banded LU (LAPACK gbtrf/gbtrs) of sparse matrices sharing the symmetric pattern of
    ``pattern``, in its reverse Cuthill-McKee ordering, symmetrically scaled by the diagonal of
    ``pattern`` (to unit diagonal): the beam's bandwidth is ~10 at any element count, so one
    factorisation costs O(n) time and memory (SuperLU's orderings of the [w | u_b | u_t] dof
    blocks do not stay banded).

    ``band(A)`` lays out a matrix of that pattern as a LAPACK band (permuted, scaled);
    ``factor(ab)`` returns solve(b) for b of shape (n,) or (n, k) in the original ordering.

    Example::

        lu = BandedLU(K + M)
        kb, mb = lu.band(K), lu.band(M)
        solve = lu.factor(kb - omega**2 * mb); U = solve(f)
    """

    def __init__(self, pattern):
        import scipy.sparse as sp
        from scipy.sparse.csgraph import reverse_cuthill_mckee

        A = sp.csr_matrix(pattern)
        self.n = A.shape[0]
        self.perm = reverse_cuthill_mckee(A, symmetric_mode=True)
        Ap = A[self.perm][:, self.perm].tocoo()
        diag = np.abs(A.diagonal()[self.perm])
        self.d = 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0))
        self.bw = int(np.max(np.abs(Ap.row - Ap.col))) if Ap.nnz else 0

    def band(self, A) -> np.ndarray:
        import scipy.sparse as sp

        Ap = sp.csr_matrix(A)[self.perm][:, self.perm].tocoo()
        if Ap.nnz and np.max(np.abs(Ap.row - Ap.col)) > self.bw:
            raise ValueError("BandedLU.band: the matrix has entries outside the pattern's band")
        bw = self.bw
        ab = np.zeros((3 * bw + 1, self.n), dtype=np.result_type(Ap.data.dtype, np.float64))
        np.add.at(ab, (2 * bw + Ap.row - Ap.col, Ap.col), Ap.data * self.d[Ap.row] * self.d[Ap.col])
        return ab

    def factor(self, ab: np.ndarray):
        from scipy.linalg import lapack

        bw, perm, d = self.bw, self.perm, self.d
        cplx = np.iscomplexobj(ab)
        factor, solve = (lapack.zgbtrf, lapack.zgbtrs) if cplx else (lapack.dgbtrf, lapack.dgbtrs)
        lu, piv, info = factor(ab, bw, bw)
        if info != 0:
            raise np.linalg.LinAlgError(f"banded LU: singular matrix (info = {info})")

        def apply(b):
            b = np.asarray(b)
            y = (b[perm].T * d).T.astype(np.result_type(ab.dtype, b.dtype), copy=False)
            x, _ = solve(lu, bw, bw, y, piv)
            out = np.empty_like(x)
            out[perm] = (x.T * d).T
            return out

        return apply


def coarse_lambda_1(beam, G_q) -> float:
    """Lowest elastic eigenvalue (rad^2/s^2) of a 40-element copy of ``beam`` with the mean real
    core modulus: converged to ~1e-6 and free of the fine mesh's round-off, so that
    ``check_roundoff`` can refuse a too fine mesh before its (slow, wrong) solve."""
    from beamdamp.beam1d import Beam1D

    coarse = Beam1D(length=beam.length, width=beam.width, h_bottom=beam.h_bottom, h_core=beam.h_core,
                    h_top=beam.h_top, E_bottom=beam.E_bottom, E_top=beam.E_top, rho_bottom=beam.rho_bottom,
                    rho_core=beam.rho_core, rho_top=beam.rho_top, support=beam.support, n_elements=40,
                    rotary_inertia=beam.rotary_inertia)
    return float(solve_modes(coarse, float(np.mean(np.real(G_q))), 1).eigenvalues[0].real)


def banded_solver(A):
    """x = A^{-1} b for a sparse square matrix ``A`` with a symmetric pattern, real or complex
    (``BandedLU`` of A).  Example: ``solve = banded_solver(K - sigma * M); x = solve(M @ v)``."""
    lu = BandedLU(A)
    return lu.factor(lu.band(A))


def solve_modes(beam, G_q, n_modes: int) -> Modes:
    """The ``n_modes`` lowest elastic modes of ``beam`` (a ``beamdamp.model.BeamModel``) with core
    modulus ``G_q`` (Pa; scalar or per core point; complex -> complex modes): the model's own
    solver, ``beam.solve_modes`` (Beam1D: ``beam1d_modes``; Plane2D: sparse LU shift-invert)."""
    return beam.solve_modes(G_q, n_modes)


def beam1d_modes(beam, G_q, n_modes: int) -> Modes:
    """``solve_modes`` of a ``Beam1D``: shift-invert Lanczos/Arnoldi below the spectrum
    (``banded_solver``).  Refuses (ValueError naming ``model.elements``) a mesh whose round-off
    error would exceed ROUNDOFF_LIMIT (``check_roundoff``) and any non-physical mode (f <= 0, or a
    negative loss factor with a passive core)."""
    if int(n_modes) != n_modes or n_modes < 1:
        raise ValueError(f"modes must be an integer >= 1 (got {n_modes})")
    K = beam.stiffness(G_q)
    n_rigid = beam.rigid_modes.shape[1]
    # extra pairs: complex modes are not strictly ordered by |lambda - sigma| as by Re lambda
    k = min(beam.n - 2, n_modes + n_rigid + max(4, n_modes // 2))
    if n_modes + n_rigid > k:
        raise ValueError(f"modes must be <= {k - n_rigid} for this mesh (got {n_modes}); add elements")
    sigma = _shift(beam)
    if beam.n_elements > 400:          # refuse a too fine mesh before its solve (coarse lambda_1)
        check_roundoff(beam, K, coarse_lambda_1(beam, G_q))
    # ARPACK's default start vector is random: the last digits of the modes (and of a transient's
    # "auto" time step and initial shape) would vary from run to run; a seeded one makes them repeat
    v0 = np.random.default_rng(0).standard_normal(beam.n)
    complex_core = np.iscomplexobj(K.data) and np.any(K.data.imag != 0)
    if not complex_core:
        K = K.real
    # shift-invert with a banded factorisation of K - sigma M (linear in the element count)
    solve = banded_solver(K - sigma * beam.M)
    OPinv = sla.LinearOperator(K.shape, matvec=solve, dtype=complex if complex_core else float)
    if complex_core:
        lam, vec = sla.eigs(K, k=k, M=beam.M, sigma=sigma, which="LM", v0=v0.astype(complex), OPinv=OPinv)
    else:
        lam, vec = sla.eigsh(K, k=k, M=beam.M, sigma=sigma, which="LM", v0=v0, OPinv=OPinv)
        lam = lam.astype(complex)
    M = beam.M
    R = beam.rigid_modes
    norm = np.einsum("ij,ij->j", vec.conj(), M @ vec).real
    rigid_share = (np.abs(R.T @ (M @ vec)) ** 2).sum(axis=0) / norm if n_rigid else np.zeros(k)
    elastic = np.flatnonzero(rigid_share < 0.5)
    elastic = elastic[np.argsort(lam[elastic].real)][:n_modes]
    if elastic.size < n_modes:
        raise ValueError(f"modes: only {elastic.size} elastic modes found below the shift range; "
                         f"ask for fewer (got {n_modes})")
    lam, vec = lam[elastic], vec[:, elastic]
    check_roundoff(beam, K, lam[0].real)
    passive = np.all(np.asarray(G_q).imag >= 0)
    eta = lam.imag / lam.real
    bad = np.flatnonzero((lam.real <= 0) | (passive & (eta < -1e-9)))
    if bad.size:     # a mode below zero frequency or with negative damping is not a mode of this beam
        i = int(bad[0])
        raise ValueError(f"model.elements = {beam.n_elements}: mode {i + 1} came out non-physical "
                         f"(f = {math.sqrt(max(lam[i].real, 0)) / (2 * math.pi):.4g} Hz, loss factor "
                         f"{eta[i]:.3g} with a passive core): the eigenproblem is ill-conditioned; use fewer elements")
    vec = vec / np.sqrt(np.einsum("ij,ij->j", vec, M @ vec))
    transverse = (np.einsum("ij,ij->j", vec.conj(), beam.M_transverse @ vec).real
                  / np.einsum("ij,ij->j", vec.conj(), M @ vec).real)
    kind = ["bending" if t > 0.5 else "axial" for t in transverse]
    return Modes(lam, vec, kind, transverse, int((rigid_share >= 0.5).sum()))


def mse_modes(beam, G_q, n_modes: int) -> Modes:
    """Modal strain energy approximation: real modes of K(Re G_q), loss factors
    eta_n = phi^T K(Im G_q) phi / phi^T K(Re G_q) phi (faces elastic)."""
    G_q = np.asarray(G_q, dtype=complex)
    real = solve_modes(beam, G_q.real, n_modes)
    phi = real.vectors.real
    K_imag = beam.core_stiffness(G_q.imag)
    eta = np.einsum("ij,ij->j", phi, K_imag @ phi) / real.eigenvalues.real
    return Modes(real.eigenvalues.real * (1 + 1j * eta), real.vectors, real.kind,
                 real.transverse_fraction, real.n_rigid)


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |a^H b|^2 / (|a|^2 |b|^2) of two shapes."""
    return float(abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real))


def run_modal(scene, beam, outdir: Path) -> dict:
    """The ``modal`` analysis: modes, optional MSE comparison, VTK series and mode-shape plot.

    With ``amplitudes`` (m, ``beam.peak_deflection``) each mode gets ``curve`` =
    [{amplitude, frequency_hz, loss_factor}]: for a linear core law the modes themselves at every
    amplitude; a hysteretic law (amplitude-dependent: beamdamp.nonlinear.fidelity.is_nonlinear) is
    answered by beamdamp.nonlinear.analyses.nonlinear_modal (equivalent-linear or transient curves,
    ``[model] fidelity``)."""
    if is_nonlinear(scene.core.law):
        from beamdamp.nonlinear.analyses import nonlinear_modal

        return nonlinear_modal(scene, beam, outdir)
    summary = linear_modal(scene, beam, outdir)
    amplitudes = scene.analysis["amplitudes"]
    if amplitudes:
        for m in summary["modes"]:
            m["curve"] = [{"amplitude": a, "frequency_hz": m["frequency_hz"], "loss_factor": m["loss_factor"]}
                          for a in amplitudes]
        summary["modes_note"] = ("linear core: frequency_hz and loss_factor do not depend on the "
                                 "amplitude (modes[i].curve repeats them)")
        if beam.deflection_warnings(amplitudes):
            summary.setdefault("warnings", []).extend(beam.deflection_warnings(amplitudes))
    return summary


def linear_modal(scene, beam, outdir: Path) -> dict:
    """Modes of the beam with the core law's small-amplitude complex modulus (``core_modulus``):
    the summary entries, VTK series and plot of ``run_modal``."""
    from beamdamp.analyses import core_modulus

    G_q = core_modulus(scene, beam)
    n_modes = scene.analysis["modes"]
    modes = solve_modes(beam, G_q, n_modes)
    entries = [
        {
            "index": i + 1,
            "frequency_hz": float(modes.frequency_hz[i]),
            "loss_factor": float(modes.loss_factor[i]),
            "kind": modes.kind[i],
            "transverse_energy_fraction": float(modes.transverse_fraction[i]),
        }
        for i in range(n_modes)
    ]
    if scene.analysis["mse"]:
        approx = mse_modes(beam, G_q, n_modes)
        for i, entry in enumerate(entries):
            entry["mse"] = {
                "frequency_hz": float(approx.frequency_hz[i]),
                "loss_factor": float(approx.loss_factor[i]),
                "frequency_difference": float(approx.frequency_hz[i] / modes.frequency_hz[i] - 1),
                "loss_factor_difference": (
                    float(approx.loss_factor[i] / modes.loss_factor[i] - 1)
                    if modes.loss_factor[i] != 0 else 0.0
                ),
                "mac": mac(approx.vectors[:, i], modes.vectors[:, i]),
            }
    summary = {
        "convention": "frequency_hz = sqrt(Re lambda)/(2 pi), loss_factor = Im lambda / Re lambda, "
                      "lambda = omega^2 the complex eigenvalue",
        "eigenproblem": "complex" if np.any(G_q.imag != 0) else "real",
        "core_modulus_pa": {"storage": float(G_q.real.mean()), "loss": float(G_q.imag.mean())},
        "rigid_modes": {
            "count": beam.rigid_modes.shape[1],
            "description": beam.rigid_description,
            "note": "zero-frequency motions left by the support; excluded from modes",
        },
        "modes": entries,
    }
    files = []
    if scene.output["vtk"]:
        from beamdamp.output.vtk import write_series

        labels = [f"mode_{i + 1:02d}" for i in range(n_modes)]
        files += write_series(Path(outdir), "modes", beam, modes.vectors, labels,
                              steps=list(range(1, n_modes + 1)), G_q=G_q)
    if scene.output["plots"]:
        from beamdamp.output.plots import plot_modes

        files.append(plot_modes(Path(outdir) / "modes.png", beam, modes))
    summary["files"] = [str(Path(f).relative_to(outdir)) for f in files]
    return summary


register_analysis(
    "modal",
    {
        "modes": Key("int", 6, at_least(1), "number of elastic modes, lowest first"),
        "mse": Key("bool", False, doc="also the modal-strain-energy approximation and its difference"),
        "amplitudes": Key("floats", None, positive,
                          "vibration amplitudes, m (tip for a cantilever, else the mode's largest deflection)"),
    },
    run_modal,
    "real or complex modes: frequencies, loss factors, kinds",
)
