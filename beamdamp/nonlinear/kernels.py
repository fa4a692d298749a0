"""Numba kernels of the nonlinear-core time stepping (serial: the systems are small).

- ``csr_matvec``: y = A x for a CSR matrix (scipy's wrapper costs ~15 us a call);
- ``assemble_band``: the band of c_m M + c_c C + c_k (K_faces + B^T diag(w G_t) B) in one pass
  (the core part through a precomputed scatter matrix, so nothing sparse is built per iteration),
  in transposed upper band storage abt[j, u + i - j] = A[i, j] (i <= j), i.e. LAPACK's band
  layout once transposed;
- ``band_cholesky`` / ``band_solve``: Cholesky factorisation and solve in that storage;
- ``mean_stress``: the exact mean stress of each core point over its increment (one pass instead
  of a dozen NumPy temporaries per Newton iteration);
- ``energy_consistent_step``: one whole Newton-solved step of the energy-consistent scheme for a
  Dahl-family (or linear) core, calling the law's own point kernels (constitutive.integrate), so a
  step is one compiled call instead of ~25 calls and ~40 NumPy operations per iteration.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from beamdamp.newmark import _INERTIA_ROUNDOFF, _ROUNDOFF
from constitutive.integrate import _dahl_point, _pressure_dahl_point, _pressure_point_substeps


@njit(cache=True)
def csr_matvec(indptr, indices, data, x, y):
    """y[i] = sum_k data[k] x[indices[k]] over row i (y overwritten)."""
    n = indptr.size - 1
    for i in range(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        y[i] = s


@njit(cache=True, inline="always")
def _core_band_entry(P_indptr, P_indices, P_data, tangent_q, r):
    """Entry r of the core part P tangent_q of the band (P: CoreBeam's scatter matrix)."""
    s = 0.0
    for k in range(P_indptr[r], P_indptr[r + 1]):
        s += P_data[k] * tangent_q[P_indices[k]]
    return s


@njit(cache=True)
def assemble_band(band_M, band_Kf, band_C, c_m, c_c, c_k, P_indptr, P_indices, P_data, tangent_q, out):
    """out = c_m band_M + c_c band_C + c_k (band_Kf + P tangent_q), all flat band arrays.

    P (CSR, one row per band entry, one column per core point) already carries the quadrature
    weights, so P tangent_q is the band of B^T diag(w G_t) B. ``band_C`` is ignored when c_c = 0.
    """
    for r in range(out.size):
        v = c_m * band_M[r] + c_k * (band_Kf[r] + _core_band_entry(P_indptr, P_indices, P_data, tangent_q, r))
        if c_c != 0.0:
            v += c_c * band_C[r]
        out[r] = v


@njit(cache=True, inline="always")
def _mean_point(g0, g1, tau0, tau1, G1, psi0, psi1, d, rel):
    """(tau_m, tan_m) of one point over g0 -> g1: the formulas of ``mean_stress``."""
    dg = g1 - g0
    if abs(dg) > rel * (abs(g0) + abs(g1)) + 1e-300:
        t = (psi1 - psi0 + d) / dg
        return t, max((tau1 - t) / dg, 0.0)
    return 0.5 * (tau0 + tau1), max(0.5 * G1, 0.0)


@njit(cache=True)
def mean_stress(g0, g1, tau0, tau1, G1, psi0, psi1, d_diss, rel, tau_m, tan_m):
    """Mean stress over each increment g0 -> g1 and its derivative (energy-consistent scheme).

    tau_m = (psi1 - psi0 + d_diss)/(g1 - g0), tan_m = max((tau1 - tau_m)/(g1 - g0), 0); where
    |g1 - g0| <= rel (|g0| + |g1|) the quotient is round-off: trapezoid (tau0 + tau1)/2, G1/2.
    """
    for i in range(g0.size):
        tau_m[i], tan_m[i] = _mean_point(g0[i], g1[i], tau0[i], tau1[i], G1[i], psi0[i], psi1[i], d_diss[i], rel)


# ---------------------------------------------------------------------------------------------
# banded Cholesky.  Hand-written because the Newton step below runs in one compiled function and
# LAPACK (dpbtrf/dpbtrs) cannot be called from cached Numba code (a ctypes pointer disables the
# cache).  Right-looking (outer-product) form: the trailing updates of a column are independent
# of each other, which measured ~20 % faster than the dot-product form on the beam's band (u = 9).
# Tested against scipy.linalg.solveh_banded.
@njit(cache=True)
def band_cholesky(abt):
    """In-place Cholesky A = U^T U of a symmetric band matrix; 0, or j + 1 if pivot j is not > 0.

    ``abt`` (n, u + 1): transposed upper band storage abt[j, u + i - j] = A[i, j] (i <= j), which on
    return holds U in the same layout. A non-positive or non-finite pivot stops the factorisation.
    """
    n, u = abt.shape[0], abt.shape[1] - 1
    row = np.empty(u + 1)                  # row j of U right of the diagonal
    for j in range(n):
        d = abt[j, u]
        if not d > 0.0:                    # also NaN
            return j + 1
        d = math.sqrt(d)
        abt[j, u] = d
        m = min(u, n - 1 - j)
        for l in range(1, m + 1):          # U[j, j + l] = A[j, j + l] / U[j, j]
            x = abt[j + l, u - l] / d
            abt[j + l, u - l] = x
            row[l] = x
        for l in range(1, m + 1):          # A[j + p, j + l] -= U[j, j + p] U[j, j + l], p <= l
            x = row[l]
            for p in range(1, l + 1):
                abt[j + l, u + p - l] -= row[p] * x
    return 0


@njit(cache=True)
def band_solve(abt, x):
    """Solve U^T U x = b in place (``x`` holds b on entry) with U from ``band_cholesky``."""
    n, u = abt.shape[0], abt.shape[1] - 1
    for j in range(n):                      # U^T y = b: row j of abt is column j of U
        s = x[j]
        for k in range(max(0, j - u), j):
            s -= abt[j, u + k - j] * x[k]
        x[j] = s / abt[j, u]
    for j in range(n - 1, -1, -1):          # U x = y, column by column
        xj = x[j] / abt[j, u]
        x[j] = xj
        for i in range(max(0, j - u), j):
            x[i] -= abt[j, u + i - j] * xj


# ---------------------------------------------------------------------------------------------
# one step of the energy-consistent scheme, Newton loop included: newmark._try_step_mean's
# equations with CoreBeam.internal_mean's core, refactorisation rule included (the first
# iteration of a step, then whenever a correction reduced the residual by less than reuse_rate);
# tests/granular/test_kernels.py checks they agree.  A factor is never carried from one step to
# the next: a resumed run must repeat an uninterrupted one bit for bit.
DAHL, PRESSURE_DAHL = 0, 1
NOT_CONVERGED, NOT_POSITIVE_DEFINITE = -1, -2        # the step's failure codes
# law parameter vectors ``lp``:  DAHL: (G_E, G_NL, G_D, c = mu_D P, n_D)
#                                PRESSURE_DAHL: (G_E, G_NL, G_D, n_D, mu_D, P0, R, max_change, max_substeps)
# below this relative increment the trapezoid replaces the mean-stress quotient (exact to O(dg^2)
# there, while the difference quotient is noisy); CoreBeam.internal_mean uses it too
MEAN_REL = 1e-5


@njit(cache=True, inline="always")
def _core_point(family, lp, g0, tau_D0, g1):
    """(tau_D1, tangent_D, D) of one core point over g0 -> g1, by the law's own point kernel."""
    if family == DAHL:
        return _dahl_point(g0, tau_D0, g1, lp[3], lp[2], lp[4])
    m = _pressure_point_substeps(g0, g1, lp[5], lp[6], lp[7], int(lp[8]))
    return _pressure_dahl_point(g0, tau_D0, g1, lp[2], lp[4], lp[5], lp[6], lp[3], m)


@njit(cache=True)
def _norm(x):
    return math.sqrt(np.dot(x, x))


@njit(cache=True)
def energy_consistent_step(M_p, M_i, M_x, KfB_p, KfB_i, KfB_x, Bt_p, Bt_i, Bt_x, C_p, C_i, C_x,
                           band_M, band_Kf, band_C, P_p, P_i, P_x, perm, w, family, lp,
                           u_n, v_n, Kfu_n, f_mean, g0, tau_D0, f_int_n_norm,
                           dt, theta, rtol, etol, max_iter, reuse_rate, M_norm,
                           u, v, a, f, g1, tau_D1, d_diss, psi1, Kfu, factor, base, key):
    """One Newton-solved step of ``newmark.energy_consistent(theta)`` for a CoreBeam.

    Matrices in CSR (M, [K_faces; B_core], B_core^T, C: ``C_p`` of size 0 when there is none), the
    band machinery of ``CoreBeam`` (band arrays flat, scatter matrix P, RCM ``perm``), core weights
    ``w`` and law (``family``, ``lp``, see above); the committed step (u_n, v_n, K_faces u_n, the
    core strains g0 and Dahl stresses tau_D0 at the points) and the mean external force.
    Writes the accepted trial into u, v, a, f (mean internal force), g1, tau_D1, d_diss (this
    step's dissipation density), psi1 (free energy density), Kfu (K_faces u). Returns the Newton
    iterations (>= 0), NOT_CONVERGED if Newton did not converge in max_iter or met a non-finite
    residual, NOT_POSITIVE_DEFINITE if a Newton matrix is not positive definite.
    Work arrays kept between calls: ``factor`` (n, u + 1), the Cholesky factor; ``base`` (flat
    band), the constant part c_m M + c_c C + K_faces / 2 of the Newton matrix, rebuilt when the
    time step or theta changes; ``key`` (3,): the (c_m, c_c) it was built for (c_m = 0: none)
    and the number of factorisations so far (a counter for diagnostics).
    """
    n, nq = u_n.size, w.size
    G_E, G_NL, G_D = lp[0], lp[1], lp[2]
    has_C = C_p.size > 0
    c_v = 1.0 / (dt * (0.5 + theta))
    c_m, c_c = c_v / dt, (0.5 * c_v if has_C else 0.0)
    if key[0] != c_m or key[1] != c_c:     # a new time step: a new constant part
        assemble_band(band_M, band_Kf, band_C, c_m, c_c, 0.5, P_p, P_i, P_x, np.zeros(nq), base)
        key[0], key[1] = c_m, c_c
    tau0, psi0 = np.empty(nq), np.empty(nq)
    for q in range(nq):
        g = g0[q]
        tau0[q] = tau_D0[q] + (G_E + G_NL * g * g) * g
        psi0[q] = tau_D0[q] * tau_D0[q] * (0.5 / G_D) + g * g * (0.5 * G_E + 0.25 * G_NL * g * g)
    step = dt * v_n
    KB, Ma, r, Cv, du, x = np.empty(n + nq), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    tau_w, tan2 = np.empty(nq), np.empty(nq)
    factor_flat = factor.reshape(-1)
    floor = c_m * M_norm * (2.0 * dt * _norm(v_n)) * _INERTIA_ROUNDOFF     # as newmark's first iteration
    fm_norm = _norm(f_mean)
    energy0 = 0.0
    r_prev = 0.0
    for it in range(1, max_iter + 1):
        for i in range(n):
            u[i] = u_n[i] + step[i]
            v[i] = c_v * (step[i] - dt * (0.5 - theta) * v_n[i])
            a[i] = (v[i] - v_n[i]) / dt
        csr_matvec(KfB_p, KfB_i, KfB_x, u, KB)
        Kfu[:] = KB[:n]
        g1[:] = KB[n:]
        for q in range(nq):
            g = g1[q]
            td, t, d = _core_point(family, lp, g0[q], tau_D0[q], g)
            tau_D1[q], d_diss[q] = td, d
            tau1 = td + (G_E + G_NL * g * g) * g
            psi1[q] = td * td * (0.5 / G_D) + g * g * (0.5 * G_E + 0.25 * G_NL * g * g)
            tm, tan_m = _mean_point(g0[q], g, tau0[q], tau1, t + G_E + 3.0 * G_NL * g * g, psi0[q], psi1[q], d,
                                    MEAN_REL)
            tan2[q] = 2.0 * tan_m
            tau_w[q] = w[q] * tm
        csr_matvec(Bt_p, Bt_i, Bt_x, tau_w, f)
        for i in range(n):
            f[i] += 0.5 * (Kfu_n[i] + Kfu[i])
        csr_matvec(M_p, M_i, M_x, a, Ma)
        if has_C:
            csr_matvec(C_p, C_i, C_x, v + v_n, Cv)
        for i in range(n):
            r[i] = f_mean[i] - Ma[i] - f[i] - (0.5 * Cv[i] if has_C else 0.0)
        rnorm = _norm(r)
        if not math.isfinite(rnorm):
            return NOT_CONVERGED
        scale = max(_norm(Ma), _norm(f), fm_norm, f_int_n_norm, 1e-300)
        if rnorm <= _ROUNDOFF * scale + floor:
            return it - 1
        if rnorm <= rtol * scale and (it == 1 or abs(np.dot(du, r)) <= etol * energy0):
            return it - 1
        if it == 1 or rnorm > reuse_rate * r_prev:      # the Newton matrix at the current tangent
            for k in range(base.size):
                factor_flat[k] = base[k] + 0.5 * _core_band_entry(P_p, P_i, P_x, tan2, k)
            if band_cholesky(factor) != 0:
                return NOT_POSITIVE_DEFINITE
            key[2] += 1.0
        r_prev = rnorm
        for k in range(n):
            x[k] = r[perm[k]]
        band_solve(factor, x)
        for k in range(n):
            du[perm[k]] = x[k]
        if it == 1:
            energy0 = abs(np.dot(du, r))
        for i in range(n):
            step[i] += du[i]
    return NOT_CONVERGED
