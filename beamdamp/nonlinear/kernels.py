"""Numba kernels of the nonlinear-core time stepping (serial: the systems are small).

- ``csr_matvec``: y = A x for a CSR matrix (scipy's wrapper costs ~15 us a call);
- ``assemble_band`` / ``add_core_band``: the band of c_m M + c_c C + c_k (K_faces + B^T diag(w G_t) B)
  (the core part element by element from precomputed weights, so nothing sparse is built per iteration),
  in transposed upper band storage abt[j, u + i - j] = A[i, j] (i <= j), i.e. LAPACK's band
  layout once transposed;
- ``band_cholesky`` / ``band_solve`` / ``band_matvec``: Cholesky factorisation, solve and
  symmetric product in that storage;
- ``mean_stress``: the exact mean stress of each core point over its increment (one pass instead
  of a dozen NumPy temporaries per Newton iteration);
- ``energy_consistent_step``: one whole Newton-solved step of the energy-consistent scheme for a
  Dahl-family (or linear) core, calling the law's own point kernels (constitutive.integrate), so a
  step is one compiled call instead of ~25 calls and ~40 NumPy operations per iteration;
- ``energy_consistent_run``: many such steps with fixed dt and the energy accounts of
  ``newmark.Newmark.step``, recording the displacement, one core point and the accounts per step
  (no Python between steps).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64

from beamdamp.newmark import ENERGY_FIELDS, _INERTIA_ROUNDOFF, _ROUNDOFF
from constitutive.integrate import _dahl_point, _pressure_dahl_point, _pressure_point_substeps


@njit(cache=True)
def csr_matvec(indptr, indices, data, x, y):
    """y[i] = sum_k data[k] x[indices[k]] over row i (y overwritten)."""
    n = indptr.size - 1
    for i in range(n):
        s = 0.0
        for k in range(uint64(indptr[i]), uint64(indptr[i + 1])):
            s += data[k] * x[uint64(indices[k])]
        y[i] = s


@njit(cache=True)
def add_core_band(group_ptr, entry_ptr, coef_ptr, entry_index, coef, c_k, tangent_q, out):
    """out[band entries] += c_k (band of B^T diag(w tangent_q) B), from CoreBeam's scatter groups.

    Group g holds the consecutive core points q = group_ptr[g] .. group_ptr[g+1] - 1, which share
    one set of band entries (the points of one element): entry e of the group (flat band index
    ``entry_index[e]``) receives sum_j coef[coef_ptr[g] + (e - entry_ptr[g]) m + j] tangent_q[q_j],
    with the weights w B_qi B_qj in ``coef``. One pass over ~45 entries per element instead of a
    sparse product per band entry (measured 3-4x faster on the beam's band).
    """
    for g in range(group_ptr.size - 1):
        q0 = uint64(group_ptr[g])
        m = uint64(group_ptr[g + 1]) - q0
        c = uint64(coef_ptr[g])
        for e in range(uint64(entry_ptr[g]), uint64(entry_ptr[g + 1])):
            s = 0.0
            for j in range(m):
                s += coef[c + j] * tangent_q[q0 + j]
            c += m
            out[uint64(entry_index[e])] += c_k * s


@njit(cache=True)
def assemble_band(band_M, band_Kf, band_C, c_m, c_c, c_k, group_ptr, entry_ptr, coef_ptr, entry_index, coef,
                  tangent_q, out):
    """out = c_m band_M + c_c band_C + c_k (band_Kf + band of B^T diag(w tangent_q) B), flat band arrays.

    The core part through ``add_core_band`` (CoreBeam's scatter groups, weights included).
    ``band_C`` is ignored when c_c = 0.
    """
    for r in range(out.size):
        v = c_m * band_M[r] + c_k * band_Kf[r]
        if c_c != 0.0:
            v += c_c * band_C[r]
        out[r] = v
    add_core_band(group_ptr, entry_ptr, coef_ptr, entry_index, coef, c_k, tangent_q, out)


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
# symmetric band matrices in transposed upper band storage.  Cholesky hand-written because the
# Newton step below runs in one compiled function and LAPACK (dpbtrf/dpbtrs) cannot be called from
# cached Numba code (a ctypes pointer disables the cache).  The loops index a flat view with
# unsigned integers: Numba then emits no negative-index wraparound, which measured 1.6x (Cholesky)
# and 1.7x (solve, product) faster on the beam's band (n = 600, u = 9) than 2D signed indexing
# (the same cast gives 2x in csr_matvec and add_core_band, whose indices are loaded from arrays).
# Tested against scipy.linalg.cholesky_banded / solveh_banded and a dense product.
@njit(cache=True, inline="always")
def _col(j, w, u):
    """Flat index of abt[j, u - j] (add i for abt[j, u + i - j] = A[i, j])."""
    return uint64(j) * uint64(w) + uint64(u) - uint64(j)


@njit(cache=True)
def band_cholesky(abt):
    """In-place Cholesky A = U^T U of a symmetric band matrix; 0, or j + 1 if pivot j is not > 0.

    ``abt`` (n, u + 1): transposed upper band storage abt[j, u + i - j] = A[i, j] (i <= j), which on
    return holds U in the same layout. A non-positive or non-finite pivot stops the factorisation.
    Right-looking (outer-product) form: the trailing updates of a column are independent of each
    other (~20 % faster than the dot-product form here).
    """
    n, w = abt.shape
    u = w - 1
    a = abt.reshape(-1)
    row = np.empty(w)                      # row j of U right of the diagonal: row[l] = U[j, j + l]
    for j in range(n):
        cj = _col(j, w, u)
        d = a[cj + uint64(j)]
        if not d > 0.0:                    # also NaN
            return j + 1
        d = math.sqrt(d)
        a[cj + uint64(j)] = d
        m = min(u, n - 1 - j)
        for l in range(1, m + 1):          # U[j, j + l] = A[j, j + l] / U[j, j]
            k = _col(j + l, w, u) + uint64(j)
            x = a[k] / d
            a[k] = x
            row[uint64(l)] = x
        for l in range(1, m + 1):          # A[j + p, j + l] -= U[j, j + p] U[j, j + l], p <= l
            x = row[uint64(l)]
            k = _col(j + l, w, u) + uint64(j)
            for p in range(1, l + 1):
                a[k + uint64(p)] -= row[uint64(p)] * x
    return 0


@njit(cache=True)
def band_solve(abt, x):
    """Solve U^T U x = b in place (``x`` holds b on entry) with U from ``band_cholesky``."""
    n, w = abt.shape
    u = w - 1
    a = abt.reshape(-1)
    for j in range(n):                      # U^T y = b: row j of abt is column j of U
        cj = _col(j, w, u)
        s = x[j]
        for k in range(max(0, j - u), j):
            s -= a[cj + uint64(k)] * x[uint64(k)]
        x[j] = s / a[cj + uint64(j)]
    for j in range(n - 1, -1, -1):          # U x = y, column by column
        cj = _col(j, w, u)
        xj = x[j] / a[cj + uint64(j)]
        x[j] = xj
        for i in range(max(0, j - u), j):
            x[uint64(i)] -= a[cj + uint64(i)] * xj


@njit(cache=True)
def band_matvec(abt, x, y):
    """y = A x for the symmetric band matrix A in transposed upper band storage (y overwritten)."""
    n, w = abt.shape
    u = w - 1
    a = abt.reshape(-1)
    for j in range(n):
        y[j] = 0.0
    for j in range(n):                      # column j: A[i, j] for j - u <= i <= j, and its mirror
        cj = _col(j, w, u)
        xj = x[j]
        s = a[cj + uint64(j)] * xj
        for i in range(max(0, j - u), j):
            aij = a[cj + uint64(i)]
            s += aij * x[uint64(i)]
            y[uint64(i)] += aij * xj
        y[j] += s


@njit(cache=True)
def general_band(abt, ab):
    """LAPACK general band storage ab (2u + 1, n), ab[u + i - j, j] = A[i, j], of the symmetric band
    matrix in ``abt`` (n, u + 1) (any dtype: the equivalent-linear modes solve complex ones)."""
    n, w = abt.shape
    u = w - 1
    for j in range(n):
        for r in range(2 * u + 1):
            ab[r, j] = 0.0
    for j in range(n):
        for i in range(max(0, j - u), j + 1):          # A[i, j] = A[j, i] = abt[j, u + i - j]
            x = abt[j, u + i - j]
            ab[u + i - j, j] = x
            ab[u + j - i, i] = x


# ---------------------------------------------------------------------------------------------
# the energy-consistent scheme in compiled code: one step with its Newton loop, and a run of many
# fixed steps with the energy accounts.  Same equations and refactorisation rule as newmark's
# Python loop around CoreBeam.internal_mean (the first iteration of a step, then whenever a
# correction reduced the residual by less than reuse_rate); tests/granular/test_kernels.py checks
# they agree.  A factor is never carried from one step to the next: a resumed run must repeat an
# uninterrupted one bit for bit.  All dof vectors here are in the band's (RCM) ordering.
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


@njit(cache=True, inline="always")
def _stress_free_energy(tau_D, g, G_E, G_NL, G_D):
    """(tau, psi) of a Dahl-family point: tau = tau_D + G_E g + G_NL g^3,
    psi = tau_D^2 / (2 G_D) + G_E g^2 / 2 + G_NL g^4 / 4 (the laws' free energy)."""
    return (tau_D + (G_E + G_NL * g * g) * g,
            tau_D * tau_D * (0.5 / G_D) + g * g * (0.5 * G_E + 0.25 * G_NL * g * g))


@njit(cache=True)
def _norm(x):
    return math.sqrt(np.dot(x, x))


@njit(cache=True)
def energy_consistent_step(band_M, band_Kf, band_C, B_p, B_i, B_x, Bt_p, Bt_i, Bt_x, S_g, S_e, S_c, S_i, S_x, w,
                           family, lp, u_n, v_n, Kfu_n, f_mean, g0, tau_D0, f_int_n_norm,
                           dt, theta, rtol, etol, max_iter, reuse_rate, M_norm,
                           u, v, a, f, g1, tau_D1, d_diss, psi1, Kfu, factor, base, key):
    """One Newton-solved step of ``newmark.energy_consistent(theta)`` for a CoreBeam.

    Band matrices (n, u + 1) of M, K_faces and C (``band_C`` with 0 rows when there is none), B_core
    and B_core^T in CSR (columns resp. rows in the band ordering), the core's band scatter groups
    ``S_*`` (``add_core_band``), core weights ``w`` and law (``family``, ``lp``, see above); the
    committed step (u_n, v_n, K_faces u_n, the core strains g0 and Dahl stresses tau_D0) and the
    mean external force.

    The kinematics are linear in the correction delta to the predictor u_n + dt v_n, so the
    residual is r = b - A delta - B^T (w tau_mean) with A = c_m M + c_c C + K_faces/2 (the constant
    part of the Newton matrix) and b fixed over the step: one band product per iteration instead
    of three sparse ones. The relative tolerance refers to max(|f_mean|, |f_int| of the last
    step), as in newmark's loop.

    Writes the accepted trial into u, v, a, f (mean internal force), g1, tau_D1, d_diss (this
    step's dissipation density), psi1 (free energy density), Kfu (K_faces u). Returns the Newton
    iterations (>= 0), NOT_CONVERGED if Newton did not converge in max_iter or met a non-finite
    residual, NOT_POSITIVE_DEFINITE if a Newton matrix is not positive definite.
    Work arrays kept between calls: ``factor`` (n, u + 1), the Cholesky factor; ``base`` (n, u + 1),
    A, rebuilt when the time step or theta changes; ``key`` (3,): the (c_m, c_c) it was built for
    (c_m = 0: none) and the number of factorisations so far (a counter for diagnostics).
    """
    n, nq = u_n.size, w.size
    G_E, G_NL, G_D = lp[0], lp[1], lp[2]
    has_C = band_C.shape[0] > 0
    c_v = 1.0 / (dt * (0.5 + theta))
    c_m, c_c = c_v / dt, (0.5 * c_v if has_C else 0.0)
    base_flat, factor_flat = base.reshape(-1), factor.reshape(-1)
    if key[0] != c_m or key[1] != c_c:     # a new time step: a new constant part
        assemble_band(band_M.reshape(-1), band_Kf.reshape(-1), band_C.reshape(-1), c_m, c_c, 0.5,
                      S_g, S_e, S_c, S_i, S_x, np.zeros(nq), base_flat)
        key[0], key[1] = c_m, c_c
    tau0, psi0 = np.empty(nq), np.empty(nq)
    for q in range(nq):
        tau0[q], psi0[q] = _stress_free_energy(tau_D0[q], g0[q], G_E, G_NL, G_D)
    # the unknown is the correction delta to the predictor u_n + dt v_n (as in newmark's loop):
    # v = v_n + c_v delta, a = c_m delta, and the residual f_mean - M a - f_mean,int - C (v + v_n)/2
    # is r = b - A delta - B^T (w tau_mean) with b = f_mean - K_faces (u_n + dt v_n / 2) - C v_n
    u_pred, b, Ad = np.empty(n), np.empty(n), np.empty(n)
    band_matvec(band_Kf, v_n, Ad)                           # Ad as scratch for K_faces v_n
    for i in range(n):
        u_pred[i] = u_n[i] + dt * v_n[i]
        b[i] = f_mean[i] - Kfu_n[i] - 0.5 * dt * Ad[i]
    if has_C:
        band_matvec(band_C, v_n, Ad)
        for i in range(n):
            b[i] -= Ad[i]
    delta = np.zeros(n)
    Btau, r, du = np.empty(n), np.empty(n), np.empty(n)
    tau_w, tan2 = np.empty(nq), np.empty(nq)
    floor = c_m * M_norm * (2.0 * dt * _norm(v_n)) * _INERTIA_ROUNDOFF     # as newmark's loop
    scale = max(_norm(f_mean), f_int_n_norm, 1e-300)
    energy0 = 0.0
    r_prev = 0.0
    for it in range(1, max_iter + 1):
        for i in range(n):
            u[i] = u_pred[i] + delta[i]
        csr_matvec(B_p, B_i, B_x, u, g1)
        for q in range(nq):
            g = g1[q]
            td, t, d = _core_point(family, lp, g0[q], tau_D0[q], g)
            tau_D1[q], d_diss[q] = td, d
            tau1, psi1[q] = _stress_free_energy(td, g, G_E, G_NL, G_D)
            tm, tan_m = _mean_point(g0[q], g, tau0[q], tau1, t + G_E + 3.0 * G_NL * g * g, psi0[q], psi1[q], d,
                                    MEAN_REL)
            tan2[q] = 2.0 * tan_m
            tau_w[q] = w[q] * tm
        csr_matvec(Bt_p, Bt_i, Bt_x, tau_w, Btau)
        if it == 1:                                         # delta = 0
            for i in range(n):
                r[i] = b[i] - Btau[i]
        else:
            band_matvec(base, delta, Ad)
            for i in range(n):
                r[i] = b[i] - Ad[i] - Btau[i]
        rnorm = _norm(r)
        if not math.isfinite(rnorm):
            return NOT_CONVERGED
        if rnorm <= _ROUNDOFF * scale + floor or (
                rnorm <= rtol * scale and (it == 1 or abs(np.dot(du, r)) <= etol * energy0)):
            for i in range(n):
                v[i] = v_n[i] + c_v * delta[i]
                a[i] = c_m * delta[i]
            band_matvec(band_Kf, u, Kfu)
            for i in range(n):
                f[i] = 0.5 * (Kfu_n[i] + Kfu[i]) + Btau[i]
            return it - 1
        if it == 1 or rnorm > reuse_rate * r_prev:      # the Newton matrix at the current tangent
            factor_flat[:] = base_flat
            add_core_band(S_g, S_e, S_c, S_i, S_x, 0.5, tan2, factor_flat)
            if band_cholesky(factor) != 0:
                return NOT_POSITIVE_DEFINITE
            key[2] += 1.0
        r_prev = rnorm
        du[:] = r
        band_solve(factor, du)
        if it == 1:
            energy0 = abs(np.dot(du, r))
        for i in range(n):
            delta[i] += du[i]
    return NOT_CONVERGED


# positions of the energy accounts in a run's ``acc`` array (newmark.Energy's field order)
WORK_IN, KINETIC, ELASTIC, DISSIPATED, VISCOUS, ALGORITHMIC = (
    ENERGY_FIELDS.index(k) for k in ("work_in", "kinetic", "elastic", "dissipated", "viscous", "algorithmic"))


@njit(cache=True)
def energy_consistent_run(band_M, band_Kf, band_C, B_p, B_i, B_x, Bt_p, Bt_i, Bt_x, S_g, S_e, S_c, S_i, S_x, w,
                          family, lp, forces, dt, theta, rtol, etol, max_iter, reuse_rate, M_norm,
                          u, v, a, f, f_ext, Mv, Kfu, g, tau_D, diss, acc, dissipated0, iperm, point,
                          u_rec, g_rec, tau_rec, acc_rec, newton_rec, factor, base, key):
    """Up to m = newton_rec.size steps of ``energy_consistent_step`` with fixed dt, as Newmark.step.

    ``forces`` (m, n): the external force at the end of each step (0 rows: no force). The committed
    state (u, v, a, f mean internal force, f_ext, M v, K_faces u, core g, tau_D and accumulated
    dissipation density ``diss``; band ordering) and the accounts ``acc`` (newmark.Energy's fields;
    dissipated = w . diss - dissipated0) are advanced in place. After each step k: u_rec[k] = u in
    the original ordering (u[iperm]), g_rec[k], tau_rec[k] = strain and stress of core point
    ``point`` (if >= 0), acc_rec[k] = acc, newton_rec[k] = iterations.
    Returns (steps done, 0) or, when step k failed, (k, its failure code) with the state of step k.
    """
    n, nq, m = u.size, w.size, newton_rec.size
    has_C, has_f = band_C.shape[0] > 0, forces.shape[0] > 0
    G_E, G_NL = lp[0], lp[1]
    u1, v1, a1, f1, Kfu1 = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    f_mean, Mv1, vm = np.empty(n), np.empty(n), np.empty(n)
    g1, tau_D1, d_diss, psi1 = np.empty(nq), np.empty(nq), np.empty(nq), np.empty(nq)
    f_next = np.zeros(n)
    for k in range(m):
        if has_f:
            f_next[:] = forces[k]
        for i in range(n):
            f_mean[i] = 0.5 * (f_ext[i] + f_next[i])
        it = energy_consistent_step(band_M, band_Kf, band_C, B_p, B_i, B_x, Bt_p, Bt_i, Bt_x, S_g, S_e, S_c, S_i, S_x, w,
                                    family, lp, u, v, Kfu, f_mean, g, tau_D, _norm(f),
                                    dt, theta, rtol, etol, max_iter, reuse_rate, M_norm,
                                    u1, v1, a1, f1, g1, tau_D1, d_diss, psi1, Kfu1, factor, base, key)
        if it < 0:
            return k, it
        # energy accounts, as Newmark.step
        work, visc, alg = 0.0, 0.0, 0.0
        for i in range(n):
            work += (u1[i] - u[i]) * f_mean[i]
        if has_C:
            for i in range(n):
                vm[i] = 0.5 * (v[i] + v1[i])
            band_matvec(band_C, vm, Mv1)           # Mv1 as scratch for C (v + v1)/2
            for i in range(n):
                visc += (u1[i] - u[i]) * Mv1[i]
        band_matvec(band_M, v1, Mv1)
        if theta != 0.0:
            for i in range(n):
                alg += (v1[i] - v[i]) * (Mv1[i] - Mv[i])
        kin, el, dis = 0.0, 0.0, 0.0
        for i in range(n):
            kin += v1[i] * Mv1[i]
            el += u1[i] * Kfu1[i]
        for q in range(nq):
            diss[q] += d_diss[q]
            el += 2.0 * w[q] * psi1[q]
            dis += w[q] * diss[q]
        acc[WORK_IN] += work
        acc[VISCOUS] += visc
        acc[ALGORITHMIC] += theta * alg
        acc[KINETIC], acc[ELASTIC], acc[DISSIPATED] = 0.5 * kin, 0.5 * el, dis - dissipated0
        # commit
        for i in range(n):
            u[i], v[i], a[i], f[i], f_ext[i], Mv[i], Kfu[i] = u1[i], v1[i], a1[i], f1[i], f_next[i], Mv1[i], Kfu1[i]
        for q in range(nq):
            g[q], tau_D[q] = g1[q], tau_D1[q]
        for i in range(n):
            u_rec[k, i] = u1[uint64(iperm[i])]
        if point >= 0:
            g_rec[k] = g1[point]
            tau_rec[k] = _stress_free_energy(tau_D1[point], g1[point], G_E, G_NL, lp[2])[0]
        acc_rec[k, :] = acc
        newton_rec[k] = it
    return m, 0
