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
- ``make_stepper(law)``: the compiled steps of the two schemes (energy-consistent, HHT-alpha),
  each one whole Newton-solved step calling the law's own point kernel
  (``constitutive.laws.PointKernel``), and their runs: many steps with fixed dt and the energy
  accounts of ``newmark.Newmark.step`` (no Python between steps). Built once per law kind; the
  runs call the step, and the steps the band kernels, through their addresses
  (``native.call_native``), so that each is compiled and optimised once.
"""

from __future__ import annotations

import hashlib
import inspect
import math
import types
from typing import Any, NamedTuple

import numpy as np
from numba import njit, typeof, uint64

from beamdamp.newmark import ENERGY_FIELDS, _INERTIA_ROUNDOFF, _ROUNDOFF
from beamdamp.nonlinear.native import NativeFunction, call_native

# Every kernel here is cached and compiled without the C-callable (cfunc) wrapper Numba adds for
# first-class function use, which nothing here needs; small helpers are inlined (inline="always"),
# the band kernels and the step called through their addresses (beamdamp.nonlinear.native), the
# law's point kernel by name. First-run compilation is what these choices are measured on
# (docs/granular-core.md, "Law point kernels and one stepper").
KERNEL = {"cache": True, "no_cfunc_wrapper": True}
# The templates below (steps, runs, update) allocate nothing (their temporaries are rows of
# StepWork) and return no array, so they are compiled without Numba's reference counting (its
# option _nrt=False): each read of a tuple's array otherwise got an incref and a decref at every
# exit, a third of the steps' code, which LLVM optimised before pruning it (measured ~30 % of a
# step's compilation; the same machine code otherwise).
TEMPLATE = {"_nrt": False}
# min/max of two or more numbers are written as conditional expressions (the same comparison and
# select as Numba's builtins, so the same results, NaN included): each builtin is one more compiled
# function (a compile event and a linked module in every caller), ~0.3 s of first-run compilation.


@njit(**KERNEL)
def csr_matvec(indptr, indices, data, x, y):
    """y[i] = sum_k data[k] x[indices[k]] over row i (y overwritten)."""
    n = indptr.size - 1
    for i in range(n):
        s = 0.0
        for k in range(uint64(indptr[i]), uint64(indptr[i + 1])):
            s += data[k] * x[uint64(indices[k])]
        y[i] = s


@njit(**KERNEL)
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


@njit(**KERNEL)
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
        tan = (tau1 - t) / dg
        return t, (0.0 if 0.0 > tan else tan)              # max(tan, 0.0)
    tan = 0.5 * G1
    return 0.5 * (tau0 + tau1), (0.0 if 0.0 > tan else tan)


@njit(**KERNEL)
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


@njit(**KERNEL)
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
        m = n - 1 - j if n - 1 - j < u else u           # min(u, n - 1 - j)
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


@njit(**KERNEL)
def band_solve(abt, x):
    """Solve U^T U x = b in place (``x`` holds b on entry) with U from ``band_cholesky``."""
    n, w = abt.shape
    u = w - 1
    a = abt.reshape(-1)
    for j in range(n):                      # U^T y = b: row j of abt is column j of U
        cj = _col(j, w, u)
        s = x[j]
        for k in range(j - u if j > u else 0, j):
            s -= a[cj + uint64(k)] * x[uint64(k)]
        x[j] = s / a[cj + uint64(j)]
    for j in range(n - 1, -1, -1):          # U x = y, column by column
        cj = _col(j, w, u)
        xj = x[j] / a[cj + uint64(j)]
        x[j] = xj
        for i in range(j - u if j > u else 0, j):
            x[uint64(i)] -= a[cj + uint64(i)] * xj


@njit(**KERNEL)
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
        for i in range(j - u if j > u else 0, j):
            aij = a[cj + uint64(i)]
            s += aij * x[uint64(i)]
            y[uint64(i)] += aij * xj
        y[j] += s


@njit(**KERNEL)
def general_band(abt, ab):
    """LAPACK general band storage ab (2u + 1, n), ab[u + i - j, j] = A[i, j], of the symmetric band
    matrix in ``abt`` (n, u + 1) (any dtype: the equivalent-linear modes solve complex ones)."""
    n, w = abt.shape
    u = w - 1
    for j in range(n):
        for r in range(2 * u + 1):
            ab[r, j] = 0.0
    for j in range(n):
        for i in range(j - u if j > u else 0, j + 1):         # A[i, j] = A[j, i] = abt[j, u + i - j]
            x = abt[j, u + i - j]
            ab[u + i - j, j] = x
            ab[u + j - i, i] = x


# ---------------------------------------------------------------------------------------------
# the time-stepping schemes in compiled code: one step with its Newton loop per scheme, and a run of
# many fixed steps with the energy accounts.  Same equations and refactorisation rule as the Python
# reference loops (tests/granular/reference_newmark.py; the first iteration of a step, then
# whenever a correction reduced the residual by less than reuse_rate), which the tests check they
# agree with.  A factor is never carried from one step to the next: a resumed run must repeat an
# uninterrupted one bit for bit.  All dof vectors here are in the band's (RCM) ordering.  The
# templates below are plain functions: ``make_stepper`` compiles them once per law kind with the
# law's point kernel bound to the global name ``point`` (and the step to ``step`` in a run).
NOT_CONVERGED, NOT_POSITIVE_DEFINITE = -1, -2        # the step's failure codes
# below this relative increment the trapezoid replaces the mean-stress quotient (exact to O(dg^2)
# there, while the difference quotient is noisy)
MEAN_REL = 1e-5


class BandLinks(NamedTuple):
    """The band kernels as the compiled steps call them (``native.NativeFunction``s compiled for
    the arrays of one StepOps, ``step_ops``): through their addresses, so that Numba does not
    link and optimise them once more inside every step."""

    B_matvec: Any
    Bt_matvec: Any
    add_core_band: Any
    assemble_band: Any
    band_cholesky: Any
    band_solve: Any
    band_matvec: Any


class StepOps(NamedTuple):
    """The structure of a CoreBeam as the compiled steps read it (band ordering; ``step_ops``).

    Band matrices (n, u + 1) of M, K_faces, C (``band_C`` with 0 rows when there is none); B_core
    and B_core^T in CSR (``B_*``, ``Bt_*``: indptr, indices, data); the core's band scatter groups
    ``S_*`` (``add_core_band``); core weights ``w`` (m^2 per point, so that sum w psi is J);
    ``links`` the band kernels for these arrays (BandLinks)."""

    band_M: Any
    band_Kf: Any
    band_C: Any
    B_p: Any
    B_i: Any
    B_x: Any
    Bt_p: Any
    Bt_i: Any
    Bt_x: Any
    S_g: Any
    S_e: Any
    S_c: Any
    S_i: Any
    S_x: Any
    w: Any
    links: Any


_VECTOR, _MATRIX = typeof(np.zeros(0)), typeof(np.zeros((0, 0)))      # float vectors, band matrices


def step_ops(band_M, band_Kf, band_C, B_p, B_i, B_x, Bt_p, Bt_i, Bt_x, S_g, S_e, S_c, S_i, S_x, w) -> StepOps:
    """The StepOps of these arrays (C-contiguous, float or the CSR/scatter index arrays), its
    band kernels compiled (or loaded from Numba's cache) for their types."""
    t = lambda *arrays: tuple(map(typeof, arrays))
    V, M = _VECTOR, _MATRIX
    k = _NATIVE
    links = BandLinks(NativeFunction(k["csr_matvec"], t(B_p, B_i, B_x) + (V, V)),
                      NativeFunction(k["csr_matvec"], t(Bt_p, Bt_i, Bt_x) + (V, V)),
                      NativeFunction(k["add_core_band"], t(S_g, S_e, S_c, S_i, S_x, 0.0) + (V, V)),
                      NativeFunction(k["assemble_band"], (V, V, V) + t(0.0, 0.0, 0.0, S_g, S_e, S_c, S_i, S_x) + (V, V)),
                      NativeFunction(k["band_cholesky"], (M,)), NativeFunction(k["band_solve"], (M, V)),
                      NativeFunction(k["band_matvec"], (M, V, V)))
    return StepOps(band_M, band_Kf, band_C, B_p, B_i, B_x, Bt_p, Bt_i, Bt_x, S_g, S_e, S_c, S_i, S_x, w, links)


class StepScheme(NamedTuple):
    """Time step dt (s) and scheme parameters: theta (energy-consistent), alpha, beta, gamma (HHT)."""

    dt: float
    theta: float
    alpha: float
    beta: float
    gamma: float


class NewtonControl(NamedTuple):
    """Newton tolerances: rtol, etol, max_iter (int), reuse_rate (newmark.Newmark), M_norm (a bound
    of ||M||_2, scales the inertia round-off floor)."""

    rtol: float
    etol: float
    max_iter: int
    reuse_rate: float
    M_norm: float


class StepState(NamedTuple):
    """A committed (or trial) step, arrays: u, v, a (n,); f (n,): the internal force of the step
    (energy-consistent: its exact mean; HHT: f_int(u)); f_ext (n,) the external force at its end;
    Mv, Kfu (n,): M v and K_faces u; core points g (nq,), z (nq, n_internal), diss (nq,): strain,
    internal variables and accumulated (trial: this step's) dissipation density; psi, tau (nq,)
    the free energy density and stress (a committed state's are read, a trial's written)."""

    u: Any
    v: Any
    a: Any
    f: Any
    f_ext: Any
    Mv: Any
    Kfu: Any
    g: Any
    z: Any
    diss: Any
    psi: Any
    tau: Any


class StepWork(NamedTuple):
    """Work arrays kept between calls: ``factor`` (n, u + 1) the Cholesky factor; ``base`` (n, u + 1)
    the constant part of the Newton matrix, rebuilt when its coefficients change; ``key`` (4,): the
    (c_m, c_c, c_k) it was built for and the number of factorisations so far (diagnostics);
    scratch ``vec`` (WORK_VECTORS, n) and ``core`` (WORK_CORE, nq), whose rows the steps and runs
    use for their temporaries (``step_work``)."""

    factor: Any
    base: Any
    key: Any
    vec: Any
    core: Any


# StepState packed for a run: its dof vectors (u, v, a, f, f_ext, Mv, Kfu) the rows of one (7, n) array,
# its core vectors (g, diss, psi, tau) those of one (4, nq) array, and z
_STATE_VEC, _STATE_CORE = ("u", "v", "a", "f", "f_ext", "Mv", "Kfu"), ("g", "diss", "psi", "tau")


def packed_state(n: int, nq: int, n_internal: int) -> tuple:
    """(vec (7, n), core (4, nq), z (nq, n_internal)) arrays for ``unpacked_state`` (uninitialised)."""
    return np.empty((len(_STATE_VEC), n)), np.empty((len(_STATE_CORE), nq)), np.empty((nq, n_internal))


@njit(cache=True, inline="always")
def unpacked_state(vec, core, z):
    """The StepState whose arrays are the rows of ``vec`` and ``core`` and ``z`` (views: writes go
    to the packed arrays); from Python: ``unpacked_state.py_func``."""
    return StepState(vec[0], vec[1], vec[2], vec[3], vec[4], vec[5], vec[6], core[0], z, core[1], core[2], core[3])


# scratch rows of StepWork.vec: a step uses rows 0 .. 8, a run rows 9 .. 11 (it calls a step)
WORK_VECTORS, WORK_CORE, _RUN_ROW = 12, 3, 9


def step_work(n: int, nq: int, bandwidth: int) -> StepWork:
    """A StepWork for n dofs, nq core points and a band of ``bandwidth`` + 1 diagonals."""
    return StepWork(np.empty((n, bandwidth + 1)), np.empty((n, bandwidth + 1)), np.zeros(4),
                    np.empty((WORK_VECTORS, n)), np.empty((WORK_CORE, nq)))


class Records(NamedTuple):
    """Per-step records of a run: u (m, n) in the original ordering, gamma and tau (m,) of one core
    point, energy (m, 6) the accounts (newmark.Energy's fields), newton (m,) iterations."""

    u: Any
    gamma: Any
    tau: Any
    energy: Any
    newton: Any


@njit(cache=True, inline="always")
def _norm(x):
    return math.sqrt(np.dot(x, x))


# Copies are loops, not slice assignments: Numba compiles a slice assignment's shape-mismatch error
# message (string formatting), which cost more first-run compilation than the steps themselves.
@njit(cache=True, inline="always")
def _copy(src, dst):
    """dst[i] = src[i] for 1D arrays of one size."""
    for i in range(dst.size):
        dst[i] = src[i]


@njit(cache=True, inline="always")
def _zeros(x):
    """x[:] = 0 (1D), returned."""
    for i in range(x.size):
        x[i] = 0.0
    return x


@njit(cache=True, inline="always")
def _constant_part(ops, work, c_m, c_c, c_k):
    """work.base = c_m M + c_c C + c_k K_faces (band), rebuilt only when (c_m, c_c, c_k) change."""
    key = work.key
    if key[0] != c_m or key[1] != c_c or key[2] != c_k:
        call_native(ops.links.assemble_band, ops.band_M.reshape(-1), ops.band_Kf.reshape(-1), ops.band_C.reshape(-1),
                    c_m, c_c, c_k, ops.S_g, ops.S_e, ops.S_c, ops.S_i, ops.S_x, _zeros(work.core[2]),
                    work.base.reshape(-1))
        key[0], key[1], key[2] = c_m, c_c, c_k


@njit(cache=True, inline="always")
def _factorise(ops, work, c_k, tangent):
    """work.factor = Cholesky of base + c_k B^T diag(w tangent) B; False if not positive definite."""
    flat = work.factor.reshape(-1)
    _copy(work.base.reshape(-1), flat)
    call_native(ops.links.add_core_band, ops.S_g, ops.S_e, ops.S_c, ops.S_i, ops.S_x, c_k, tangent, flat)
    if call_native(ops.links.band_cholesky, work.factor) != 0:
        return False
    work.key[3] += 1.0
    return True


@njit(cache=True, inline="always")
def _converged(it, rnorm, scale, floor, nt, du, r, energy0):
    """Newton's stopping rule: the residual at its round-off floor, or below rtol with the energy
    norm |du . r| below etol of the first correction's (before the first correction the residual
    alone decides)."""
    return rnorm <= _ROUNDOFF * scale + floor or (
        rnorm <= nt.rtol * scale and (it == 1 or abs(np.dot(du, r)) <= nt.etol * energy0))


@njit(cache=True, inline="always")
def _correct(ops, work, it, rnorm, r_prev, nt, c_k, tangent, r, du, x):
    """du = J^-1 r and x += du, J = base + c_k B^T diag(w tangent) B factorised at the first
    iteration and whenever the last correction reduced the residual by less than reuse_rate (a
    chord step in between); False if J is not positive definite."""
    if it == 1 or rnorm > nt.reuse_rate * r_prev:
        if not _factorise(ops, work, c_k, tangent):
            return False
    _copy(r, du)
    call_native(ops.links.band_solve, work.factor, du)
    for i in range(x.size):
        x[i] += du[i]
    return True


def energy_consistent_step_template(ops, work, p, sch, nt, c, f_next, out):
    """One Newton-solved step of ``newmark.energy_consistent(theta)`` for a CoreBeam (compiled by
    ``make_stepper`` with the law's point kernel as ``point``).

    ``ops`` StepOps, ``work`` StepWork, ``p`` the law's parameter record, ``sch`` StepScheme, ``nt``
    NewtonControl, ``c`` the committed StepState, ``f_next`` the external force at the step's end.
    The kinematics are linear in the correction delta to the predictor u_n + dt v_n, so the
    residual is r = b - A delta - B^T (w tau_mean) with A = c_m M + c_c C + K_faces/2 (the constant
    part of the Newton matrix) and b fixed over the step: one band product per iteration. The
    relative tolerance refers to max(|f_mean|, |f| of the last step).
    Core: tau_mean,q = (Delta psi_q + D_q) / Delta gamma_q, the exact mean of the law's stress over
    the increment, with d tau_mean/d gamma = (tau_1 - tau_mean)/Delta gamma >= 0 (``mean_stress``).
    Writes the accepted trial into ``out`` (f: the mean internal force; diss: this step's
    dissipation density). Returns the Newton iterations (>= 0), NOT_CONVERGED (no convergence in
    max_iter, or a non-finite residual) or NOT_POSITIVE_DEFINITE.
    """
    u_n, v_n, Kfu_n, g0, z0 = c.u, c.v, c.Kfu, c.g, c.z
    n, nq = u_n.size, ops.w.size
    dt, w = sch.dt, ops.w
    has_C = ops.band_C.shape[0] > 0
    c_v = 1.0 / (dt * (0.5 + sch.theta))
    c_m, c_c = c_v / dt, (0.5 * c_v if has_C else 0.0)
    _constant_part(ops, work, c_m, c_c, 0.5)
    tau0, psi0 = c.tau, c.psi                               # the committed stress and free energy
    # v = v_n + c_v delta, a = c_m delta, and the residual f_mean - M a - f_mean,int - C (v + v_n)/2
    # is r = b - A delta - B^T (w tau_mean) with b = f_mean - K_faces (u_n + dt v_n / 2) - C v_n
    S = work.vec
    f_mean, u_pred, b, Ad = S[0], S[1], S[2], S[3]
    call_native(ops.links.band_matvec, ops.band_Kf, v_n, Ad)       # Ad as scratch for K_faces v_n
    for i in range(n):
        f_mean[i] = 0.5 * (c.f_ext[i] + f_next[i])
        u_pred[i] = u_n[i] + dt * v_n[i]
        b[i] = f_mean[i] - Kfu_n[i] - 0.5 * dt * Ad[i]
    if has_C:
        call_native(ops.links.band_matvec, ops.band_C, v_n, Ad)
        for i in range(n):
            b[i] -= Ad[i]
    delta, Btau, r, du = _zeros(S[4]), S[5], S[6], S[7]
    tau_w, tan2 = work.core[0], work.core[1]
    u, g1 = out.u, out.g
    floor = c_m * nt.M_norm * (2.0 * dt * _norm(v_n)) * _INERTIA_ROUNDOFF
    scale, x = _norm(f_mean), _norm(c.f)                   # max(|f_mean|, |f|, 1e-300)
    scale = x if x > scale else scale
    scale = 1e-300 if 1e-300 > scale else scale
    energy0 = 0.0
    r_prev = 0.0
    for it in range(1, nt.max_iter + 1):
        for i in range(n):
            u[i] = u_pred[i] + delta[i]
        call_native(ops.links.B_matvec, ops.B_p, ops.B_i, ops.B_x, u, g1)
        for q in range(nq):
            g = g1[q]
            tau1, t1, psi1, d = point(p, q, g0[q], g, z0, out.z)
            out.tau[q], out.psi[q], out.diss[q] = tau1, psi1, d
            tm, tan_m = _mean_point(g0[q], g, tau0[q], tau1, t1, psi0[q], psi1, d, MEAN_REL)
            tan2[q] = 2.0 * tan_m
            tau_w[q] = w[q] * tm
        call_native(ops.links.Bt_matvec, ops.Bt_p, ops.Bt_i, ops.Bt_x, tau_w, Btau)
        if it == 1:                                         # delta = 0
            for i in range(n):
                r[i] = b[i] - Btau[i]
        else:
            call_native(ops.links.band_matvec, work.base, delta, Ad)
            for i in range(n):
                r[i] = b[i] - Ad[i] - Btau[i]
        rnorm = _norm(r)
        if not math.isfinite(rnorm):
            return NOT_CONVERGED
        if _converged(it, rnorm, scale, floor, nt, du, r, energy0):
            for i in range(n):
                out.v[i] = v_n[i] + c_v * delta[i]
                out.a[i] = c_m * delta[i]
            call_native(ops.links.band_matvec, ops.band_Kf, u, out.Kfu)
            for i in range(n):
                out.f[i] = 0.5 * (Kfu_n[i] + out.Kfu[i]) + Btau[i]
            return it - 1
        if not _correct(ops, work, it, rnorm, r_prev, nt, 0.5, tan2, r, du, delta):
            return NOT_POSITIVE_DEFINITE
        r_prev = rnorm
        if it == 1:
            energy0 = abs(np.dot(du, r))
    return NOT_CONVERGED


def hht_step_template(ops, work, p, sch, nt, c, f_next, out):
    """One Newton-solved step of ``newmark.hht(alpha)`` (average acceleration at alpha = 0) for a
    CoreBeam (compiled by ``make_stepper`` with the law's point kernel as ``point``).

    Arguments and returns as ``energy_consistent_step_template``; ``out.f`` is f_int(u). Residual
    r = (1 + alpha) f_next - alpha f_ext,n - M a - (1 + alpha)(f_int(u) + C v) + alpha (f_n + C v_n),
    unknown the increment u - u_n (constant-velocity predictor dt v_n), Newton matrix
    c_m M + c_c C + (1 + alpha) K_t with c_m = 1/(beta dt^2), c_c = (1 + alpha) gamma/(beta dt);
    tolerance relative to the largest of |M a|, |f_int|, |f_alpha|, |f_n|.
    """
    u_n, v_n, a_n, g0, z0 = c.u, c.v, c.a, c.g, c.z
    n, nq = u_n.size, ops.w.size
    dt, al, be, ga, w = sch.dt, sch.alpha, sch.beta, sch.gamma, ops.w
    has_C = ops.band_C.shape[0] > 0
    c_m = 1.0 / (be * dt * dt)
    c_c = (1.0 + al) * ga / (be * dt) if has_C else 0.0
    c_k = 1.0 + al
    _constant_part(ops, work, c_m, c_c, c_k)
    S = work.vec
    f_alpha, hist, step_u, tmp = S[0], _zeros(S[1]), S[2], _zeros(S[3])
    for i in range(n):
        f_alpha[i] = (1.0 + al) * f_next[i] - al * c.f_ext[i]
    if al != 0.0:
        if has_C:
            call_native(ops.links.band_matvec, ops.band_C, v_n, tmp)
        for i in range(n):
            hist[i] = -al * (c.f[i] + tmp[i])
    for i in range(n):
        step_u[i] = dt * v_n[i]
        tmp[i] = abs(step_u[i]) + dt * abs(v_n[i])
    Ma, Cv, Btau, r, du = S[4], _zeros(S[5]), S[6], S[7], S[8]
    call_native(ops.links.band_matvec, ops.band_M, tmp, Ma)
    # round-off of the inertia term c_m M (du - dt v_n), the usual limit at small dt
    inertia_floor = c_m * _norm(Ma) * _INERTIA_ROUNDOFF
    f_n_norm, f_alpha_norm = _norm(c.f), _norm(f_alpha)
    tau_w, tangent = work.core[0], work.core[1]
    u, v, a, g1, f = out.u, out.v, out.a, out.g, out.f
    energy0 = 0.0
    r_prev = 0.0
    for it in range(1, nt.max_iter + 1):
        for i in range(n):
            u[i] = u_n[i] + step_u[i]
            a[i] = c_m * (step_u[i] - dt * v_n[i]) - (0.5 / be - 1.0) * a_n[i]
            v[i] = v_n[i] + dt * ((1.0 - ga) * a_n[i] + ga * a[i])
        call_native(ops.links.B_matvec, ops.B_p, ops.B_i, ops.B_x, u, g1)
        for q in range(nq):
            tau1, t1, psi1, d = point(p, q, g0[q], g1[q], z0, out.z)
            out.tau[q], out.psi[q], out.diss[q] = tau1, psi1, d
            tangent[q] = t1
            tau_w[q] = w[q] * tau1
        call_native(ops.links.Bt_matvec, ops.Bt_p, ops.Bt_i, ops.Bt_x, tau_w, Btau)
        call_native(ops.links.band_matvec, ops.band_Kf, u, out.Kfu)
        call_native(ops.links.band_matvec, ops.band_M, a, Ma)
        if has_C:
            call_native(ops.links.band_matvec, ops.band_C, v, Cv)
        for i in range(n):
            f[i] = out.Kfu[i] + Btau[i]
            r[i] = f_alpha[i] - Ma[i] - (1.0 + al) * (f[i] + Cv[i]) - hist[i]
        rnorm = _norm(r)
        if not math.isfinite(rnorm):
            return NOT_CONVERGED
        scale = _norm(Ma)                                   # max(|Ma|, |f|, |f_alpha|, |f_n|, 1e-300)
        for x in (_norm(f), f_alpha_norm, f_n_norm, 1e-300):
            scale = x if x > scale else scale
        if _converged(it, rnorm, scale, inertia_floor, nt, du, r, energy0):
            return it - 1
        if not _correct(ops, work, it, rnorm, r_prev, nt, c_k, tangent, r, du, step_u):
            return NOT_POSITIVE_DEFINITE
        r_prev = rnorm
        if it == 1:
            energy0 = abs(np.dot(du, r))
    return NOT_CONVERGED


# positions of the energy accounts in a run's ``acc`` array (newmark.Energy's field order)
WORK_IN, KINETIC, ELASTIC, DISSIPATED, VISCOUS, ALGORITHMIC = (
    ENERGY_FIELDS.index(k) for k in ("work_in", "kinetic", "elastic", "dissipated", "viscous", "algorithmic"))


def run_template(step, ops, work, p, sch, nt, forces, c_vec, c_core, c_z, t_vec, t_core, t_z, acc, dissipated0,
                 iperm, point_q, rec):
    """Up to m = rec.newton.size steps with fixed dt of the compiled ``step`` (a NativeFunction,
    ``Stepper.run_step``), as Newmark.step.

    ``forces`` (m, n): the external force at the end of each step (0 rows: no force). The committed
    StepState c (band ordering; c.diss accumulated), packed as ``c_vec``, ``c_core``, ``c_z``
    (``packed_state``), and the accounts ``acc`` (newmark.Energy's fields; dissipated = w . diss -
    dissipated0; algorithmic += theta dv.M dv, 0 for HHT) are advanced in place; ``t_*``, packed as
    c, hold each trial (the packing: 6 arrays for Python to pass instead of 24). After each step k:
    rec.u[k] = u in the original ordering (u[iperm]), rec.gamma[k], rec.tau[k] = strain and stress
    of core point ``point_q`` (if >= 0), rec.energy[k] = acc, rec.newton[k] = iterations.
    Returns (steps done, 0) or, when step k failed, (k, its failure code) with the state of step k.
    """
    c, t = unpacked_state(c_vec, c_core, c_z), unpacked_state(t_vec, t_core, t_z)
    n, nq, m = c.u.size, ops.w.size, rec.newton.size
    has_C, has_f = ops.band_C.shape[0] > 0, forces.shape[0] > 0
    w = ops.w
    f_next, vm, Cvm = _zeros(work.vec[_RUN_ROW]), work.vec[_RUN_ROW + 1], work.vec[_RUN_ROW + 2]
    for k in range(m):
        if has_f:
            _copy(forces[k], f_next)
        it = call_native(step, ops, work, p, sch, nt, c, f_next, t)
        if it < 0:
            return k, it
        # energy accounts, as Newmark.step
        work_in, visc, alg = 0.0, 0.0, 0.0
        for i in range(n):
            work_in += (t.u[i] - c.u[i]) * (0.5 * (c.f_ext[i] + f_next[i]))
        if has_C:
            for i in range(n):
                vm[i] = 0.5 * (c.v[i] + t.v[i])
            call_native(ops.links.band_matvec, ops.band_C, vm, Cvm)
            for i in range(n):
                visc += (t.u[i] - c.u[i]) * Cvm[i]
        call_native(ops.links.band_matvec, ops.band_M, t.v, t.Mv)
        if sch.theta != 0.0:
            for i in range(n):
                alg += (t.v[i] - c.v[i]) * (t.Mv[i] - c.Mv[i])
        kin, el, dis = 0.0, 0.0, 0.0
        for i in range(n):
            kin += t.v[i] * t.Mv[i]
            el += t.u[i] * t.Kfu[i]
        for q in range(nq):
            c.diss[q] += t.diss[q]
            el += 2.0 * w[q] * t.psi[q]
            dis += w[q] * c.diss[q]
        acc[WORK_IN] += work_in
        acc[VISCOUS] += visc
        acc[ALGORITHMIC] += sch.theta * alg
        acc[KINETIC], acc[ELASTIC], acc[DISSIPATED] = 0.5 * kin, 0.5 * el, dis - dissipated0
        # commit
        for i in range(n):
            c.u[i], c.v[i], c.a[i], c.f[i] = t.u[i], t.v[i], t.a[i], t.f[i]
            c.f_ext[i], c.Mv[i], c.Kfu[i] = f_next[i], t.Mv[i], t.Kfu[i]
        _copy(t.g, c.g)
        for q in range(nq):
            for j in range(c.z.shape[1]):
                c.z[q, j] = t.z[q, j]
        _copy(t.psi, c.psi)
        _copy(t.tau, c.tau)
        for i in range(n):
            rec.u[k, i] = t.u[uint64(iperm[i])]
        if point_q >= 0:
            rec.gamma[k] = t.g[point_q]
            rec.tau[k] = t.tau[point_q]
        _copy(acc, rec.energy[k])
        rec.newton[k] = it
    return m, 0


def update_template(p, g0, g1, z0, z1, tau, tangent, psi, diss):
    """Every core point q from g0[q] to g1[q] (one increment each) by the bound ``point`` kernel:
    its stress, tangent, free energy density and the dissipation density of the increment into
    tau, tangent, psi, diss (nq,), the new internal variables into z1 (nq, n_internal); z0 is read
    only. The internal force of a state (``CoreBeam.internal``) without a second compiled copy of
    the law (its ``update`` kernel)."""
    for q in range(g1.size):
        tau[q], tangent[q], psi[q], diss[q] = point(p, q, g0[q], g1[q], z0, z1)


# ---------------------------------------------------------------------------------------------
# one compiled stepper per law kind
class Stepper(NamedTuple):
    """The compiled steps and runs of one law kind: ``step[scheme]`` and ``run[scheme]`` for scheme
    in ("energy-consistent", "hht") (signatures of the templates above), ``in_run[scheme]`` the
    copy of the step that the run calls (``run_step``), and ``update`` (``update_template``)."""

    name: str
    step: dict
    run: dict
    in_run: dict
    update: Any

    def run_step(self, scheme: str, ops, work, p, sch, nt, c, t) -> NativeFunction:
        """``in_run[scheme]`` for these arguments of ``run[scheme]`` (its first one)."""
        return NativeFunction(self.in_run[scheme], tuple(map(typeof, (ops, work, p, sch, nt, c))) + (_VECTOR, typeof(t)))


_STEPPERS: dict = {}
_TEMPLATES = {"energy-consistent": ("energy_consistent", energy_consistent_step_template),
              "hht": ("hht", hht_step_template)}


def _kernel_sources(fn=None) -> str:
    """Digest of the source files of a point kernel ``fn`` and of the modules and kernels it calls,
    and of ``native`` (whose call_native the templates compile in): part of the compiled steppers'
    names, so that an edited law compiles afresh instead of loading a stale cache (Numba checks
    only the file of the function it compiles)."""
    files = {inspect.getfile(NativeFunction)}
    if fn is not None:
        py = getattr(fn, "py_func", fn)
        files.add(inspect.getfile(py))
        for name in py.__code__.co_names:
            obj = py.__globals__.get(name)
            if isinstance(obj, types.ModuleType) and getattr(obj, "__file__", None):
                files.add(obj.__file__)
            elif hasattr(obj, "py_func"):
                files.add(inspect.getfile(obj.py_func))
    h = hashlib.sha1()
    for f in sorted(files):
        with open(f, "rb") as handle:
            h.update(handle.read())
    return h.hexdigest()[:10]


def _bind(template, name: str, python: bool = True, options=TEMPLATE, **bound):
    """``template`` compiled (njit, KERNEL and ``options``: by default without reference counting,
    TEMPLATE) with ``bound`` as its globals, under the name ``name`` (its cache file's name: one
    per law kind and kernel source); ``python=False``: callable from compiled code only (no
    CPython wrapper)."""
    g = dict(template.__globals__)
    g.update(bound)
    fn = types.FunctionType(template.__code__, g, name, template.__defaults__)
    fn.__qualname__ = name
    fn.__doc__ = template.__doc__
    return njit(**{**KERNEL, **options, "no_cpython_wrapper": not python})(fn)


def _native(kernel, name: str | None = None, **bound):
    """A copy of the Numba dispatcher ``kernel`` (same options) callable from compiled code only,
    named ``name`` (default: the kernel's name + "_native"): what the steps call (the band kernels
    through their addresses, the point kernel by name). The CPython wrapper that a call from Python
    needs (unboxing and boxing, ~a third of a small kernel's code) is then compiled only where
    Python calls the kernel itself."""
    py = kernel.py_func
    options = {k: v for k, v in kernel.targetoptions.items() if k not in ("no_cpython_wrapper", "nopython")}
    return _bind(py, name or f"{py.__name__}_native", python=False, options=options, **bound)


# the band kernels as the steps call them (BandLinks): copies without the CPython wrapper but for
# the two that CoreBeam also calls from Python (compiled with their wrapper anyway); assemble_band's
# call of add_core_band by name goes to the copy too
_NATIVE = {k.py_func.__name__: _native(k) for k in (add_core_band, band_cholesky, band_solve)}
_NATIVE.update(csr_matvec=csr_matvec, band_matvec=band_matvec,
               assemble_band=_native(assemble_band, add_core_band=_NATIVE["add_core_band"]))


# the runs call their step through its address, so one run per scheme serves every law kind (one
# compiled copy per law's parameter types); one per scheme only for its cache file's name
# (beamdamp.nonlinear.transient.kernels_cached)
_RUNS = {scheme: _bind(run_template, f"{stem}_run-{_kernel_sources()}") for scheme, (stem, _) in _TEMPLATES.items()}


def make_stepper(law) -> Stepper:
    """The compiled steps and runs (both schemes) for ``law``'s point kernel (``law.kernel()``,
    constitutive.laws.PointKernel), built once per law kind and kernel source in a process and
    compiled on first use (then cached on disk by Numba).

    Example: ``make_stepper(DahlLaw(2e6, 8e6, 0.25, 3e4)).run["energy-consistent"]``.
    """
    kernel = law.kernel()
    key = (kernel.name, kernel.point)
    if key not in _STEPPERS:
        tag = f"{kernel.name.replace('-', '_')}-{_kernel_sources(kernel.point)}"
        point = _native(kernel.point, f"{kernel.point.py_func.__name__}-{tag}")
        steps, in_run = {}, {}
        for scheme, (stem, template) in _TEMPLATES.items():
            steps[scheme] = _bind(template, f"{stem}_step-{tag}", point=point)
            # the run calls a copy without the CPython wrapper (which unboxes five tuples of arrays:
            # a fifth of the step's code); ``steps[scheme]`` compiles only where Python calls it
            # (CoreBeam.step: a step that needs halving), compilation being lazy
            in_run[scheme] = _bind(template, f"{stem}_step_in_run-{tag}", python=False, point=point)
        update = _bind(update_template, f"update-{tag}", point=point)
        _STEPPERS[key] = Stepper(kernel.name, steps, _RUNS, in_run, update)
    return _STEPPERS[key]
