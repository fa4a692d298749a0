"""Equivalent-linear, amplitude-dependent complex modes of a beam with a nonlinear core.

At a vibration amplitude A (m: ``beam.peak_deflection``, the tip deflection of a cantilever, else
the mode's largest deflection over the span) the mode phi is scaled so that that deflection is A; the core strain amplitude at each quadrature point is gamma_a,q = |B_core phi|_q
and the core law's equivalent complex modulus (first harmonic of its steady loop) there is
G*_q = G*(gamma_a,q).  The complex eigenproblem

    (K_faces + B^T diag(w_core G*_q) B) phi = lambda M phi

is solved again, and the two steps are iterated to consistency (fixed point in G*, one Rayleigh-
quotient inverse iteration per pass, so the mode keeps its identity).  As in docs/design.md,
lambda = omega^2 = Omega^2 (1 + i eta):

    frequency_hz = sqrt(Re lambda) / 2 pi,        loss_factor = Im lambda / Re lambda.

Amplitudes are swept in increasing order, each starting from the previous solution (continuation
along the backbone).  Each pass costs one complex banded LU of size n (RCM ordering).

Example::

    core = CoreBeam(beam, law)
    curves = amplitude_curves(core, amplitudes=np.geomspace(1e-6, 1e-3, 30), modes=[1, 2, 3])
    curves[0][5]["loss_factor"]
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from beamdamp.nonlinear.kernels import general_band


def shift_solve(core, G_q: np.ndarray, sigma: complex, rhs: np.ndarray) -> np.ndarray:
    """(K(G*) - sigma M)^-1 rhs, K(G*) = K_faces + B^T diag(w G*_q) B, by a complex banded LU in the
    RCM ordering of the CoreBeam."""
    abt = core.band(np.asarray(G_q, dtype=complex), -complex(sigma))
    u = core.bw
    ab = np.empty((2 * u + 1, abt.shape[0]), dtype=complex)
    general_band(abt, ab)
    x = sla.solve_banded((u, u), ab, rhs[core.perm], overwrite_ab=True, check_finite=False)
    return x[core.iperm]


def _rayleigh(core, G_q, phi):
    """lambda = phi^T K phi / phi^T M phi (unconjugated: stationary for complex symmetric K)."""
    Bphi = core.strain_operator @ phi
    num = phi @ (core.face_stiffness @ phi) + np.sum(core.w * G_q * Bphi * Bphi)
    return num / (phi @ (core.mass_matrix @ phi))


def amplitude_curves(core, amplitudes, modes=(1,), n_modes: int | None = None, tol: float = 1e-9,
                     max_iter: int = 200, start=None, modulus=None) -> list[list[dict]]:
    """Equivalent-linear backbone and damping curves (module docstring) for the given ``modes``
    (1-based elastic-mode indices as in the ``modal`` analysis) at each amplitude (m).

    ``core`` is a ``CoreBeam`` (its law's ``complex_modulus``); ``start`` optional precomputed
    linear ``Modes`` (beamdamp.analyses.modal.solve_modes) at the small-amplitude modulus.
    ``modulus`` optional ``(phi_a, gamma_a) -> (G_q, info)``: the core points' complex modulus of the
    scaled shape phi_a instead of the law's ``complex_modulus(gamma_a)`` (the pressure-coupled core,
    ``beamdamp.nonlinear.pressure_coupling``); its ``info`` entries join the rows.
    Returns, per mode, a list of {amplitude, frequency_hz, loss_factor, gamma_max, iterations}
    in the order of ``amplitudes``; raises ValueError for a non-positive amplitude or an iteration
    that does not converge.

    Example: ``amplitude_curves(core, [1e-5, 1e-4], modes=[1])[0][1]["loss_factor"]``.
    """
    from beamdamp.analyses.modal import solve_modes

    A = np.asarray(amplitudes, dtype=float).ravel()
    if A.size == 0 or not np.all(np.isfinite(A)) or np.any(A <= 0):
        raise ValueError(f"amplitudes must be finite and > 0 m (got {amplitudes!r})")
    modes = [int(m) for m in np.atleast_1d(modes)]
    if min(modes) < 1:
        raise ValueError(f"modes must be >= 1 (got {modes})")
    beam, law = core.beam, core.law
    n_modes = max(modes) if n_modes is None else n_modes
    if start is None:
        start = solve_modes(beam, np.full(core.w.shape, law.G_T), n_modes)
    B, M = core.strain_operator, core.mass_matrix
    order = np.argsort(A)
    out = []
    for m in modes:
        phi = start.vectors[:, m - 1].astype(complex)
        lam = complex(start.eigenvalues[m - 1])
        rows = [None] * A.size
        for k in order:
            amp = A[k]
            it = 0
            for it in range(1, max_iter + 1):
                w_ref = beam.peak_deflection(phi)[1]
                if abs(w_ref) == 0.0:
                    raise ValueError(f"mode {m} has no transverse deflection; amplitudes cannot be defined")
                phi_a = phi * (amp / w_ref)
                gamma_a = np.abs(B @ phi_a)
                info = {}
                if modulus is None:
                    G_q = np.asarray(law.complex_modulus(gamma_a), dtype=complex)
                else:
                    G_q, info = modulus(phi_a, gamma_a)
                lam_old = lam
                x = shift_solve(core, G_q, lam, M @ phi_a)
                phi = x / math.sqrt(abs(x @ (M @ x)))
                lam = _rayleigh(core, G_q, phi)
                if abs(lam - lam_old) <= tol * abs(lam):
                    break
            else:
                # a refusal, not a traceback: the steady first-harmonic model has no (unique) answer there
                raise ValueError(f"analysis.amplitudes: the equivalent-linear iteration for mode {m} at amplitude "
                                 f"{amp:g} m did not converge in {max_iter} passes; use fidelity = \"transient\" "
                                 "at such amplitudes")
            rows[k] = {"amplitude": float(amp),
                       "frequency_hz": float(math.sqrt(max(lam.real, 0.0)) / (2 * math.pi)),
                       "loss_factor": float(lam.imag / lam.real),
                       "gamma_max": float(gamma_a.max()), "iterations": it, **info}
        out.append(rows)
    return out


def small_amplitude_curves(core, amplitudes, shapes, modulus=None) -> list[list[dict]]:
    """First-order (small-amplitude) curves of the G_T mode shapes ``shapes`` ((n, k) columns,
    e.g. ``Modes.vectors`` of solve_modes at G_T): each shape phi scaled to amplitude A (``beam.peak_deflection``), the law's first-harmonic
    modulus G*_q = G*(|B phi|_q A) per core point, and

        lambda(A) = phi^T (K_faces + B^T diag(w_core G*_q) B) phi / phi^T M phi,

    frequency_hz = sqrt(Re lambda)/2 pi, loss_factor = Im lambda / Re lambda: one pass of the
    equivalent-linear iteration without the shape update, exact to first order in
    |G*/G_T - 1| (the loss factor grows like gamma_a for a Dahl core, never 0).  No eigensolve.
    ``modulus``: as for ``amplitude_curves`` (its info entries join the rows).
    Returns, per mode, [{amplitude, frequency_hz, loss_factor, gamma_max}].

    Example: ``small_amplitude_curves(core, [1e-7, 1e-6], solve_modes(beam, law.G_T, 2).vectors)``.
    """
    A = np.asarray(amplitudes, dtype=float).ravel()
    if A.size == 0 or not np.all(np.isfinite(A)) or np.any(A <= 0):
        raise ValueError(f"amplitudes must be finite and > 0 m (got {amplitudes!r})")
    beam, law = core.beam, core.law
    out = []
    for phi in np.asarray(shapes).real.T:
        phi = phi / beam.peak_deflection(phi)[1].real
        strain = np.abs(core.strain_operator @ phi)
        rows = []
        for amp in A:
            info = {}
            if modulus is None:
                G_q = np.asarray(law.complex_modulus(strain * amp), dtype=complex)
            else:
                G_q, info = modulus((phi * amp).astype(complex), strain * amp)
            lam = _rayleigh(core, G_q, phi.astype(complex))
            rows.append({"amplitude": float(amp),
                         "frequency_hz": float(math.sqrt(max(lam.real, 0.0)) / (2 * math.pi)),
                         "loss_factor": float(lam.imag / lam.real), "gamma_max": float(strain.max() * amp),
                         **info})
        out.append(rows)
    return out
