"""Exact integration of the Dahl element over one monotone strain increment.

The Dahl element (paper Eq. model_dahl) is, with the Coulomb threshold c = mu_D P (Pa),
s = sign(d gamma) and the normalised distance to the threshold u = 1 - s tau_D / c,

    d tau_D / d gamma = G_D sgn(u) |u|^n_D      <=>      du/dx = -k sgn(u) |u|^n_D,

where x = |gamma - gamma_0| is the strain travelled in the increment and k = G_D / c (1/strain).
Inside the bound (|tau_D| <= c) u is in [0, 2] and the rate is the paper's G_D u^n_D; the
``sgn(u)|u|^n`` extension only matters when |tau_D| > c (after the threshold dropped, e.g. a
pressure drop), where it relaxes tau_D back to the threshold instead of producing a NaN.

Closed forms (a = k x, eps = 1 - n_D, delta = 2 - n_D, L = ln(|u_1| / |u_0|)):

    n_D = 1:   L = -a                                    (u_1 = u_0 exp(-a))
    n_D != 1:  L = log1p(-eps a |u_0|^(-eps)) / eps      (u_1^eps = u_0^eps - eps a)
               n_D < 1 reaches the plateau u_1 = 0 in the finite strain x* = |u_0|^eps / (eps k).

Energy: the free energy of the element is tau_D^2 / (2 G_D), so the dissipation rate is
tau_D gamma_dot - d/dt(tau_D^2 / 2G_D) = c |gamma_dot| (1 - u)(1 - sgn(u)|u|^n_D) >= 0. Over the
increment, with J = k int u dx = -sgn(u_0) |u_0|^delta expm1(delta L) / delta (limit -sgn(u_0) L at delta = 0),

    D = c |d gamma| - (c^2 / G_D) [J + (u_0 - u_1)(2 - u_0 - u_1) / 2]        (J/m^3),

exact; rounding can leave |D| ~ 1e-16 c |d gamma| of either sign, and such negative round-off is set to 0.

Consistent tangent: d tau_D1 / d gamma_1 = G_D sgn(u_1)|u_1|^n_D. For a zero increment the
direction is undefined; the average of the loading and unloading tangents is returned.

Two implementations of the same formulas: ``dahl_increment_numpy`` (vectorised numpy, the
reference and benchmark baseline, also used with an array threshold by the pressure-coupled
reference) and the Numba kernels ``dahl_update_serial`` / ``dahl_update_parallel`` / ``dahl_path``
(hot path). The pressure-coupled element (threshold mu_D (P0 + R gamma^2), substeps; section at
the end) has the same pair: ``pressure_dahl_increment_numpy`` and the Numba kernels
``pressure_dahl_update_serial`` / ``pressure_dahl_update_parallel`` / ``pressure_dahl_path``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_DELTA_SMALL = 1e-8  # below this |2 - n_D| the n_D = 2 (logarithmic) limit of J is used
# A threshold c below this fraction of G_D is treated as zero: the yield strain c/G_D is then far
# below any representable strain increment, and c^2/G_D would underflow.
_C_NEGLIGIBLE = 1e-100
# Below this relative change of u over an increment (r = a |u0|^(n_D - 1)) the closed form of D
# cancels (relative error ~ 1e-16 / r^2): D is then integrated by 5-point Gauss-Legendre over the
# exact u(x) instead (error ~ r^10, i.e. at round-off), with a non-negative integrand.
_R_SMALL = 0.02
# n_D = 1 has a cheaper cancellation-free form: the Taylor series of D in a (below), used for
# a < _A_SERIES (truncation error ~ a^4 relative, i.e. < 1e-12); above, the closed form's
# cancellation costs at most ~1e-16 / a^2 < 1e-10 relative.
_A_SERIES = 1e-3
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(5)
# The Dahl kernels' only fast-math flag: a*b + c may become one fused multiply-add (rounded once,
# never less accurate); no reassociation, no approximate functions, NaN/inf semantics kept.
# Measured +22 % updates/s on benchmarks/bench_law.py's case (2 threads). The pressure-coupled
# kernels keep plain IEEE arithmetic: their path and update must agree to the last bit with the
# elastic part added by numpy (tests/constitutive/test_variants.py), which contraction would break.
_CONTRACT = {"contract"}


# ----------------------------------------------------------------------------------------------
# the reduced law's closed-form part (paper Eqs. model_reduit, model_reduit_NL), once: a plain
# function (numpy arrays, the laws' reference paths) and the same function compiled (the kernels)
# ----------------------------------------------------------------------------------------------
def reduced_stress(tau_D, gamma, G_E, G_NL):
    """tau = tau_D + (G_E + G_NL gamma^2) gamma (Pa): the Dahl stress plus the linear and cubic
    elastic stresses. Scalars or arrays. Example: ``reduced_stress(1e6, 1e-3, 2e9, 0.0)`` -> 3e6."""
    return tau_D + (G_E + G_NL * gamma * gamma) * gamma


def reduced_tangent(tangent_D, gamma, G_E, G_NL):
    """d tau / d gamma = tangent_D + G_E + 3 G_NL gamma^2 (Pa). Example: ``reduced_tangent(0, 1, 2, 1)`` -> 5."""
    return tangent_D + G_E + 3.0 * G_NL * gamma * gamma


def reduced_free_energy(tau_D, gamma, G_E, G_NL, G_D):
    """psi = tau_D^2 / (2 G_D) + G_E gamma^2 / 2 + G_NL gamma^4 / 4 (J/m^3), the recoverable
    energy of the Dahl element and the elastic springs. Example: ``reduced_free_energy(0, 1e-3, 2e9, 0, 1)`` -> 1e3."""
    return tau_D * tau_D * (0.5 / G_D) + gamma * gamma * (0.5 * G_E + 0.25 * G_NL * gamma * gamma)


reduced_stress_nb = numba.njit(cache=True, inline="always")(reduced_stress)
reduced_tangent_nb = numba.njit(cache=True, inline="always")(reduced_tangent)
reduced_free_energy_nb = numba.njit(cache=True, inline="always")(reduced_free_energy)


# ----------------------------------------------------------------------------------------------
# numpy reference
# ----------------------------------------------------------------------------------------------
def _rate_factor(u, n_D):
    """sgn(u) |u|^n_D, the normalised Dahl slope (exactly u for n_D = 1)."""
    if n_D == 1.0:
        return u
    return np.sign(u) * np.abs(u) ** n_D


def _log_ratio(a, au0, n_D):
    """L = ln(|u1|/|u0|) after the normalised strain a = k x (module docstring); -inf at the plateau."""
    if n_D == 1.0:
        return -a
    eps = 1.0 - n_D
    arg = -eps * a * au0 ** (-eps)
    L = np.where(arg > -1.0, np.log1p(np.maximum(arg, -1.0)) / eps, -np.inf)
    return np.where(a == 0.0, 0.0, np.where(au0 == 0.0, -np.inf, L))


def _dahl1_series(a, u0, w0):
    """D G_D / c^2 for n_D = 1: a w0^2 + sum_{j=2..6} (-a)^j u0 (2 - 2^(j-1) u0) / j!  (w0 = 1 - u0)."""
    acc = 0.0
    for j, fact in ((6, 720.0), (5, 120.0), (4, 24.0), (3, 6.0), (2, 2.0)):
        acc = (acc + (-1.0) ** j * u0 * (2.0 - 2.0 ** (j - 1) * u0) / fact) * a
    return a * (w0 * w0 + acc)


def _one_minus_rate(u, w, n_D):
    """1 - sgn(u)|u|^n_D with w = 1 - u given accurately (no cancellation near u = 1)."""
    if n_D == 1.0:
        return w
    inside = -np.expm1(n_D * np.log1p(-np.minimum(w, 1.0)))
    return np.where(u > 0.0, inside, 1.0 + np.abs(u) ** n_D)


def dahl_increment_numpy(gamma0, tau_D0, gamma1, c, G_D, n_D):
    """Exact Dahl increment, vectorised numpy (see the module docstring for the equations).

    Parameters are arrays broadcasting together (``c`` may be a scalar or an array, Pa);
    returns ``(tau_D1, tangent_D, d_dissipated)`` in Pa, Pa, J/m^3.

    Example: ``dahl_increment_numpy(0.0, 0.0, 1e-3, 1e6, 1e9, 1.0)`` gives
    tau_D1 = 1e6 (1 - e^-1).
    """
    gamma0, tau_D0, gamma1, c = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (gamma0, tau_D0, gamma1, c)))
    dg = gamma1 - gamma0
    s = np.where(dg >= 0.0, 1.0, -1.0)
    zero_c = c <= _C_NEGLIGIBLE * G_D
    c_safe = np.where(zero_c, 1.0, c)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        u0 = 1.0 - s * tau_D0 / c_safe
        a = (G_D / c_safe) * np.abs(dg)
        sig = np.sign(u0)
        au0 = np.abs(u0)
        L = _log_ratio(a, au0, n_D)
        em1 = np.expm1(L)
        u1 = u0 * (1.0 + em1)
        delta = 2.0 - n_D
        if abs(delta) < _DELTA_SMALL:
            J = np.where(au0 == 0.0, 0.0, -sig * L * (1.0 + 0.5 * delta * L))
        else:
            J = -sig * au0 ** delta * np.expm1(delta * L) / delta
        du = -u0 * em1  # u0 - u1, without cancellation
        D = c_safe * np.abs(dg) - (c_safe * c_safe / G_D) * (J + 0.5 * du * (2.0 - u0 - u1))
        D = np.maximum(D, 0.0)
        if n_D == 1.0:
            series = a < _A_SERIES
            if np.any(series):
                w0 = s * tau_D0 / c_safe
                D = np.where(series, np.maximum((c_safe * c_safe / G_D) * _dahl1_series(a, u0, w0), 0.0), D)
            small = np.zeros(D.shape, bool)
        else:
            small = (a * au0 ** (n_D - 1.0) < _R_SMALL) & (au0 > 0.0)
        if np.any(small):
            w0 = s * tau_D0 / c_safe  # 1 - u0
            acc = np.zeros_like(D)
            for xq, wq in zip(_GAUSS_X, _GAUSS_W):
                Lq = _log_ratio(0.5 * (1.0 + xq) * a, au0, n_D)
                emq = np.expm1(Lq)
                uq = u0 * (1.0 + emq)
                acc += wq * (w0 - u0 * emq) * _one_minus_rate(uq, w0 - u0 * emq, n_D)
            D = np.where(small, 0.5 * c_safe * np.abs(dg) * acc, D)
        tau_D1 = tau_D0 + s * c_safe * du
        tangent = G_D * _rate_factor(u1, n_D)
        # zero increment: direction undefined, average the two one-sided tangents
        still = dg == 0.0
        if np.any(still):
            both = 0.5 * G_D * (_rate_factor(1.0 - tau_D0 / c_safe, n_D)
                                + _rate_factor(1.0 + tau_D0 / c_safe, n_D))
            tangent = np.where(still, both, tangent)
    # no threshold: the element carries no stress, its stored energy is released
    tau_D1 = np.where(zero_c, 0.0, tau_D1)
    tangent = np.where(zero_c, 0.0, tangent)
    D = np.where(zero_c, tau_D0 * tau_D0 / (2.0 * G_D), D)
    return tau_D1, tangent, D


# ----------------------------------------------------------------------------------------------
# Numba kernels
# ----------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def _rate_factor_scalar(u, n_D):
    if n_D == 1.0:
        return u
    if u >= 0.0:
        return u ** n_D
    return -((-u) ** n_D)


@numba.njit(cache=True, inline="always")
def _log_ratio_scalar(a, au0, n_D):
    if n_D == 1.0:
        return -a
    if a == 0.0:
        return 0.0
    eps = 1.0 - n_D
    arg = -eps * a * au0 ** (-eps)
    if arg > -1.0:
        return math.log1p(arg) / eps
    return -math.inf  # n_D < 1: the plateau u = 0 is reached inside the increment


@numba.njit(cache=True, inline="always")
def _dahl1_series_scalar(a, u0, w0):
    # Horner form of _dahl1_series, j = 6 .. 2
    acc = (u0 * (2.0 - 32.0 * u0) / 720.0) * a
    acc = (acc - u0 * (2.0 - 16.0 * u0) / 120.0) * a
    acc = (acc + u0 * (2.0 - 8.0 * u0) / 24.0) * a
    acc = (acc - u0 * (2.0 - 4.0 * u0) / 6.0) * a
    acc = (acc + u0 * (2.0 - 2.0 * u0) / 2.0) * a
    return a * (w0 * w0 + acc)


@numba.njit(cache=True, inline="always")
def _one_minus_rate_scalar(u, w, n_D):
    if n_D == 1.0:
        return w
    if u > 0.0:
        return -math.expm1(n_D * math.log1p(-(1.0 if 1.0 < w else w)))     # min(w, 1.0): see _dahl_point
    return 1.0 + abs(u) ** n_D


@numba.njit(cache=True, inline="always")
def _dahl_point(gamma0, tau_D0, gamma1, c, G_D, n_D):
    """One material point, same formulas as ``dahl_increment_numpy``; returns (tau_D1, tangent_D, D)."""
    if c <= _C_NEGLIGIBLE * G_D:
        return 0.0, 0.0, tau_D0 * tau_D0 / (2.0 * G_D)
    dg = gamma1 - gamma0
    if dg == 0.0:
        t = 0.5 * G_D * (_rate_factor_scalar(1.0 - tau_D0 / c, n_D)
                         + _rate_factor_scalar(1.0 + tau_D0 / c, n_D))
        return tau_D0, t, 0.0
    s = 1.0 if dg > 0.0 else -1.0
    u0 = 1.0 - s * tau_D0 / c
    a = (G_D / c) * abs(dg)
    if u0 > 0.0:
        sig = 1.0
    elif u0 < 0.0:
        sig = -1.0
    else:
        sig = 0.0
    au0 = abs(u0)
    if au0 == 0.0:  # on the threshold: stays there, all the work is dissipated
        return tau_D0, 0.0, c * abs(dg)
    L = _log_ratio_scalar(a, au0, n_D)
    em1 = math.expm1(L)
    u1 = u0 * (1.0 + em1)
    du = -u0 * em1  # u0 - u1, without cancellation
    if n_D == 1.0:
        if a < _A_SERIES:
            D = (c * c / G_D) * _dahl1_series_scalar(a, u0, s * tau_D0 / c)
            # max(D, 0.0) written out (same select): the builtin is one more compiled function
            # in every kernel that inlines this one (first-run compilation)
            D = 0.0 if 0.0 > D else D
        else:
            D = c * abs(dg) - (c * c / G_D) * (-u0 * em1 + 0.5 * du * (2.0 - u0 - u1))
            if D < 0.0:
                D = 0.0
        return tau_D0 + s * c * du, G_D * u1, D
    if a * au0 ** (n_D - 1.0) < _R_SMALL:
        w0 = s * tau_D0 / c
        acc = 0.0
        for q in range(_GAUSS_X.shape[0]):
            emq = math.expm1(_log_ratio_scalar(0.5 * (1.0 + _GAUSS_X[q]) * a, au0, n_D))
            wq = w0 - u0 * emq
            acc += _GAUSS_W[q] * wq * _one_minus_rate_scalar(u0 * (1.0 + emq), wq, n_D)
        D = 0.5 * c * abs(dg) * acc
    else:
        delta = 2.0 - n_D
        if L == -math.inf:
            J = sig * au0 ** delta / delta
        elif abs(delta) < _DELTA_SMALL:
            J = -sig * L * (1.0 + 0.5 * delta * L)
        else:
            J = -sig * au0 ** delta * math.expm1(delta * L) / delta
        D = c * abs(dg) - (c * c / G_D) * (J + 0.5 * du * (2.0 - u0 - u1))
        if D < 0.0:
            D = 0.0
    return tau_D0 + s * c * du, G_D * _rate_factor_scalar(u1, n_D), D


@numba.njit(cache=True, fastmath=_CONTRACT)
def dahl_update_serial(gamma0, tau_D0, diss0, gamma1, G_E, G_D, c, n_D, G_NL,
                       tau, tangent, tau_D1, diss1):
    """Update 1D arrays of Dahl material points in place of the output arrays (serial loop).

    tau = tau_D + G_E gamma + G_NL gamma^3 (Pa), tangent = d tau / d gamma_1 (Pa),
    diss1 = diss0 + D (J/m^3). Outputs may alias the matching inputs.
    Example: see ``DahlLaw.update``, which calls this kernel on raveled state arrays.
    """
    for i in range(gamma1.shape[0]):
        g = gamma1[i]
        td, t, d = _dahl_point(gamma0[i], tau_D0[i], g, c, G_D, n_D)
        tau[i] = reduced_stress_nb(td, g, G_E, G_NL)
        tangent[i] = reduced_tangent_nb(t, g, G_E, G_NL)
        tau_D1[i] = td
        diss1[i] = diss0[i] + d


@numba.njit(cache=True, parallel=True, fastmath=_CONTRACT)
def dahl_update_parallel(gamma0, tau_D0, diss0, gamma1, G_E, G_D, c, n_D, G_NL,
                         tau, tangent, tau_D1, diss1):
    """Same as ``dahl_update_serial`` with the loop over points spread over threads (prange)."""
    for i in numba.prange(gamma1.shape[0]):
        g = gamma1[i]
        td, t, d = _dahl_point(gamma0[i], tau_D0[i], g, c, G_D, n_D)
        tau[i] = reduced_stress_nb(td, g, G_E, G_NL)
        tangent[i] = reduced_tangent_nb(t, g, G_E, G_NL)
        tau_D1[i] = td
        diss1[i] = diss0[i] + d


@numba.njit(cache=True, fastmath=_CONTRACT)
def dahl_path(gamma, c, G_D, n_D, tau_D):
    """Walk one point along the sampled path ``gamma`` from (gamma, tau_D) = (0, 0); writes tau_D (Pa)."""
    g_prev = 0.0
    t_prev = 0.0
    for i in range(gamma.shape[0]):
        t_prev, _, _ = _dahl_point(g_prev, t_prev, gamma[i], c, G_D, n_D)
        g_prev = gamma[i]
        tau_D[i] = t_prev


# ----------------------------------------------------------------------------------------------
# pressure-coupled Dahl element: threshold c(gamma) = mu_D (P0 + R gamma^2)
# ----------------------------------------------------------------------------------------------
# No closed form once c varies along the increment: each monotone increment gamma0 -> gamma1 is
# cut into m equal substeps, c is frozen at each substep's midpoint and the Dahl element above is
# integrated exactly on each (stable, second order in the substep). m is the smallest number for
# which the relative change of c per substep is at most max_change at the point,
#     m_i = ceil(2 R max(|gamma0_i|, |gamma1_i|) |gamma1_i - gamma0_i| / cmin_i / max_change),
# cmin_i = P0 + R min(gamma0_i^2, gamma1_i^2) if the increment does not cross 0, else P0; at least
# 1, at most max_substeps (also when cmin_i = 0), and 1 for R = 0 (the constant-threshold element).
# Each point has its own m_i, so a point's result never depends on the other points of the call,
# and each increment of ``pressure_dahl_path`` is exactly one point of ``update``.
# The tangent is the end-point slope G_D sgn(u1)|u1|^n_D with c at gamma1 (mean of both directions
# for a zero increment), not the algorithmic derivative of the substep chain (they differ by O(h^2)).
# Implementations: ``pressure_dahl_increment_numpy`` (vectorised numpy reference, Python loop over
# the substeps, used by ``PressureDahlLaw.update(..., backend="numpy")``) and the Numba kernels
# ``pressure_dahl_update_serial`` / ``pressure_dahl_update_parallel`` / ``pressure_dahl_path``.
def pressure_substeps_numpy(gamma0, gamma1, P0, R, max_change, max_substeps) -> np.ndarray:
    """Substep count m_i of each point (comment above); arrays broadcast together, int array out."""
    g0, g1 = np.broadcast_arrays(np.asarray(gamma0, dtype=float), np.asarray(gamma1, dtype=float))
    if R == 0.0:
        return np.ones(g0.shape, dtype=np.int64)
    gmax = np.maximum(np.abs(g0), np.abs(g1))
    # |dc/dgamma| <= 2 mu_D R max|gamma|; c >= mu_D P0 (and >= mu_D R min(gamma^2) off zero)
    cmin = P0 + R * np.where(g0 * g1 > 0, np.minimum(g0 * g0, g1 * g1), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(cmin > 0, 2.0 * R * gmax * np.abs(g1 - g0) / cmin / max_change, np.inf)
    need = np.where(need < max_substeps, np.ceil(need), max_substeps)  # also inf / NaN
    return np.maximum(need, 1).astype(np.int64)


def pressure_dahl_increment_numpy(gamma0, tau_D0, gamma1, G_D, mu_D, P0, R, n_D, max_change, max_substeps):
    """Pressure-coupled Dahl increment, vectorised numpy reference (the scheme in the comment above).

    Arrays broadcast together; returns ``(tau_D1, tangent_D, d_dissipated)`` in Pa, Pa, J/m^3,
    d_dissipated summed over the substeps (one ``dahl_increment_numpy`` call per substep; a point
    whose m_i substeps are done is left as it is).
    Example: ``pressure_dahl_increment_numpy(0.0, 0.0, 1e-3, 4e9, 0.24, 250e6, 4.5e9, 1.0, 2.5e-4, 20000)``.
    """
    g0, tau_D, g1 = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (gamma0, tau_D0, gamma1)))
    tau_D = tau_D.copy()
    diss = np.zeros(g0.shape)
    m = pressure_substeps_numpy(g0, g1, P0, R, max_change, max_substeps)
    h = (g1 - g0) / m
    for j in range(int(m.max(initial=1))):
        active = j < m
        ga = g0 + j * h
        gb = np.where(j == m - 1, g1, g0 + (j + 1) * h)
        gm = 0.5 * (ga + gb)
        t, _, d = dahl_increment_numpy(ga, tau_D, gb, mu_D * (P0 + R * gm * gm), G_D, n_D)
        tau_D = np.where(active, t, tau_D)
        diss = diss + np.where(active, d, 0.0)
    # end-point slope, threshold at gamma1 (mean of both directions if gamma1 == gamma0)
    c1 = mu_D * (P0 + R * g1 * g1)
    live = c1 > _C_NEGLIGIBLE * G_D
    c1 = np.where(live, c1, 1.0)
    up = _rate_factor(1.0 - tau_D / c1, n_D)
    down = _rate_factor(1.0 + tau_D / c1, n_D)
    slope = np.where(g1 > g0, up, np.where(g1 < g0, down, 0.5 * (up + down)))
    return tau_D, np.where(live, G_D * slope, 0.0), diss


@numba.njit(cache=True, inline="always")
def _pressure_point_substeps(g0, g1, P0, R, max_change, max_substeps):
    """Substeps m_i of one point (the rule in the comment above)."""
    if R == 0.0:
        return 1
    cmin = P0 + R * (min(g0 * g0, g1 * g1) if g0 * g1 > 0.0 else 0.0)
    if not cmin > 0.0:
        return max_substeps
    need = 2.0 * R * max(abs(g0), abs(g1)) * abs(g1 - g0) / cmin / max_change
    if not need < max_substeps:  # also inf / NaN
        return max_substeps
    return max(int(math.ceil(need)), 1)


@numba.njit(cache=True)
def pressure_substeps(gamma0, gamma1, P0, R, max_change, max_substeps):
    """Substep count m_i of each point of 1D arrays gamma0 -> gamma1 (= ``pressure_substeps_numpy``)."""
    m = np.empty(gamma1.shape[0], dtype=np.int64)
    for i in range(gamma1.shape[0]):
        m[i] = _pressure_point_substeps(gamma0[i], gamma1[i], P0, R, max_change, max_substeps)
    return m


@numba.njit(cache=True, inline="always")
def _end_slope(t, c1, g0, g1, G_D, n_D):
    """Dahl tangent G_D sgn(u1)|u1|^n_D at the end of an increment g0 -> g1 with the threshold c1
    there (mean of both directions for g1 == g0; 0 at a negligible threshold)."""
    if not c1 > _C_NEGLIGIBLE * G_D:
        return 0.0
    if g1 > g0:
        slope = _rate_factor_scalar(1.0 - t / c1, n_D)
    elif g1 < g0:
        slope = _rate_factor_scalar(1.0 + t / c1, n_D)
    else:
        slope = 0.5 * (_rate_factor_scalar(1.0 - t / c1, n_D) + _rate_factor_scalar(1.0 + t / c1, n_D))
    return G_D * slope


@numba.njit(cache=True, inline="always")
def _pressure_dahl_point(g0, tau_D0, g1, G_D, mu_D, P0, R, n_D, m):
    """One point over one increment in m substeps, same scheme as ``pressure_dahl_increment_numpy``;
    returns (tau_D1, tangent_D, D), D the substeps' dissipation (J/m^3)."""
    h = (g1 - g0) / m
    t = tau_D0
    d = 0.0
    for j in range(m):
        ga = g0 + j * h
        gb = g1 if j == m - 1 else g0 + (j + 1) * h
        gm = 0.5 * (ga + gb)
        t, _, dj = _dahl_point(ga, t, gb, mu_D * (P0 + R * gm * gm), G_D, n_D)
        d += dj
    return t, _end_slope(t, mu_D * (P0 + R * g1 * g1), g0, g1, G_D, n_D), d


@numba.njit(cache=True)
def pressure_dahl_update_serial(gamma0, tau_D0, diss0, gamma1, G_E, G_D, mu_D, P0, R, n_D, G_NL,
                                max_change, max_substeps, tau, tangent, tau_D1, diss1):
    """Update 1D arrays of pressure-coupled Dahl points in place of the output arrays (serial loop).

    Threshold mu_D (P0 + R gamma^2), substeps as in the comment above (``max_substeps`` an int);
    tau = tau_D + G_E gamma + G_NL gamma^3 (Pa), tangent = end-point slope + G_E + 3 G_NL gamma^2
    (Pa), diss1 = diss0 + D (J/m^3). Outputs may alias the matching inputs.
    Example: see ``PressureDahlLaw.update``, which calls this kernel on raveled state arrays.
    """
    for i in range(gamma1.shape[0]):
        g = gamma1[i]
        m = _pressure_point_substeps(gamma0[i], g, P0, R, max_change, max_substeps)
        td, t, d = _pressure_dahl_point(gamma0[i], tau_D0[i], g, G_D, mu_D, P0, R, n_D, m)
        tau[i] = reduced_stress_nb(td, g, G_E, G_NL)
        tangent[i] = reduced_tangent_nb(t, g, G_E, G_NL)
        tau_D1[i] = td
        diss1[i] = diss0[i] + d


@numba.njit(cache=True, parallel=True)
def pressure_dahl_update_parallel(gamma0, tau_D0, diss0, gamma1, G_E, G_D, mu_D, P0, R, n_D, G_NL,
                                  max_change, max_substeps, tau, tangent, tau_D1, diss1):
    """Same as ``pressure_dahl_update_serial`` with the loop over points spread over threads (prange)."""
    for i in numba.prange(gamma1.shape[0]):
        g = gamma1[i]
        m = _pressure_point_substeps(gamma0[i], g, P0, R, max_change, max_substeps)
        td, t, d = _pressure_dahl_point(gamma0[i], tau_D0[i], g, G_D, mu_D, P0, R, n_D, m)
        tau[i] = reduced_stress_nb(td, g, G_E, G_NL)
        tangent[i] = reduced_tangent_nb(t, g, G_E, G_NL)
        tau_D1[i] = td
        diss1[i] = diss0[i] + d


@numba.njit(cache=True)
def pressure_dahl_path(gamma, G_D, mu_D, P0, R, n_D, max_change, max_substeps, tau_D):
    """Walk one pressure-coupled point along the sampled path ``gamma`` from (gamma, tau_D) = (0, 0);
    writes tau_D (Pa). Each pair of samples is one increment of ``pressure_dahl_update_serial`` on
    that single point (its own substep count); ``max_substeps`` an int."""
    g_prev = 0.0
    t_prev = 0.0
    for i in range(gamma.shape[0]):
        g = gamma[i]
        m = _pressure_point_substeps(g_prev, g, P0, R, max_change, max_substeps)
        t_prev, _, _ = _pressure_dahl_point(g_prev, t_prev, g, G_D, mu_D, P0, R, n_D, m)
        g_prev = g
        tau_D[i] = t_prev


# ----------------------------------------------------------------------------------------------
# Dahl element under a prescribed mean stress path: threshold c = mu_D max(p, 0)
# ----------------------------------------------------------------------------------------------
# The continuum generalisation of the law (docs/theory-law.md, Sec. 12) gives each point a friction
# limit mu_D p at its own mean stress p, which a structural model prescribes (from its volumetric
# strain) rather than the law (PressureDahlLaw's P0 + R gamma^2). Over one increment the strain goes
# linearly from g0 to g1 and the mean stress from p0 to p1 along the same parameter; the increment is
# cut into m equal substeps with c frozen at each substep's midpoint (mu_D max(p_mid, 0)) and the
# Dahl element solved exactly on each (as ``_pressure_dahl_point``: stable, second order in the
# substep, D >= 0 and work = delta psi + D exactly for the discrete path). p <= 0 is an unjammed
# packing: c = 0, the Dahl element carries no stress (``_dahl_point``'s zero-threshold branch
# releases its stored energy tau_D^2 / 2 G_D as dissipation). The tangent is the end-point slope with
# c = mu_D max(p1, 0).
@numba.njit(cache=True, inline="always")
def _prescribed_pressure_dahl_point(g0, tau_D0, g1, G_D, mu_D, p0, p1, n_D, m):
    """One point, strain g0 -> g1 and mean stress p0 -> p1 (Pa) in m substeps (comment above);
    returns (tau_D1, tangent_D, D) in Pa, Pa, J/m^3."""
    h = (g1 - g0) / m
    t = tau_D0
    d = 0.0
    for j in range(m):
        ga = g0 + j * h
        gb = g1 if j == m - 1 else g0 + (j + 1) * h
        pm = p0 + (j + 0.5) / m * (p1 - p0)
        t, _, dj = _dahl_point(ga, t, gb, mu_D * max(pm, 0.0), G_D, n_D)
        d += dj
    return t, _end_slope(t, mu_D * max(p1, 0.0), g0, g1, G_D, n_D), d


@numba.njit(cache=True)
def prescribed_pressure_dahl_path(gamma, p, G_D, mu_D, n_D, m, tau_D, dissipated):
    """Walk one point along sampled strain ``gamma`` and mean stress ``p`` (Pa) paths from
    (gamma, tau_D) = (0, 0) at the mean stress p[0]; each pair of samples is one increment of
    ``_prescribed_pressure_dahl_point`` in m substeps. Writes tau_D (Pa) and the accumulated
    dissipation density (J/m^3)."""
    g_prev = 0.0
    p_prev = p[0]
    t_prev = 0.0
    acc = 0.0
    for i in range(gamma.shape[0]):
        t_prev, _, d = _prescribed_pressure_dahl_point(g_prev, t_prev, gamma[i], G_D, mu_D, p_prev, p[i], n_D, m)
        acc += d
        g_prev = gamma[i]
        p_prev = p[i]
        tau_D[i] = t_prev
        dissipated[i] = acc


@numba.njit(cache=True)
def _harmonic_cycle(t0, ga, P0, dp, phase, theta, weight, G_E, G_NL, G_D, mu_D, n_D, m):
    """One cycle gamma = ga sin(theta), p = P0 + dp sin(theta + phase), theta from -pi/2 over the
    nodes ``theta`` (loading half, then the same nodes + pi), starting from tau_D = t0 at the lower
    cusp. Returns (tau_D at the end, int tau_D sin theta d theta by the weights, D of the cycle,
    max and min of the stress tau = tau_D + G_E gamma + G_NL gamma^3 at the nodes and cusps)."""
    g_prev = -ga
    p_prev = P0 + dp * math.sin(-0.5 * math.pi + phase)
    t = t0
    acc = 0.0
    diss = 0.0
    t_min = reduced_stress_nb(t0, -ga, G_E, G_NL)
    t_max = t_min
    n = theta.shape[0]
    for half in range(2):
        shift = half * math.pi
        for k in range(n + 1):
            th = (theta[k] + shift) if k < n else (0.5 * math.pi + shift)
            g = ga * math.sin(th)
            if k == n:   # the cusps exactly (sin is not exactly +-1 there)
                g = ga if half == 0 else -ga
            pk = P0 + dp * math.sin(th + phase)
            t, _, d = _prescribed_pressure_dahl_point(g_prev, t, g, G_D, mu_D, p_prev, pk, n_D, m)
            diss += d
            if k < n:
                acc += weight[k] * t * math.sin(th)
            tau = reduced_stress_nb(t, g, G_E, G_NL)
            t_max = max(t_max, tau)
            t_min = min(t_min, tau)
            g_prev = g
            p_prev = pk
    return t, acc, diss, t_max, t_min


@numba.njit(cache=True)
def harmonic_pressure_dahl(gamma_a, dp, phase, P0, G_E, G_NL, G_D, mu_D, n_D, m, theta, weight, rtol, max_iter,
                           acc_out, diss_out, t_max_out, t_min_out, iters_out):
    """Steady loops of Dahl points under gamma = gamma_a sin(theta), p = P0 + dp sin(theta + phase):
    per point the periodic state is the fixed point tau_D0 = F(tau_D0) of the cycle map (secant
    iterations; F is affine for n_D = 1, so two passes are exact), then the outputs of that cycle
    (``_harmonic_cycle``). 1D arrays in, results written per point; iters_out[i] = passes used
    (> max_iter: not converged)."""
    for i in range(gamma_a.shape[0]):
        ga = gamma_a[i]
        scale = mu_D * (P0 + abs(dp[i]))
        if ga * G_D < scale:
            scale = ga * G_D
        tol = rtol * max(scale, 1e-300)
        xa = 0.0
        fa, acc, diss, tmx, tmn = _harmonic_cycle(xa, ga, P0, dp[i], phase[i], theta, weight,
                                                  G_E, G_NL, G_D, mu_D, n_D, m)
        ra = fa - xa
        xb = fa
        it = 1
        while abs(ra) > tol and it <= max_iter:
            fb, acc, diss, tmx, tmn = _harmonic_cycle(xb, ga, P0, dp[i], phase[i], theta, weight,
                                                      G_E, G_NL, G_D, mu_D, n_D, m)
            it += 1
            rb = fb - xb
            if abs(rb) <= tol:
                ra = rb
                break
            if rb == ra:
                xn = fb
            else:
                xn = xb - rb * (xb - xa) / (rb - ra)
            xa, ra = xb, rb
            xb = xn
        if abs(ra) > tol:
            iters_out[i] = max_iter + 1
        else:
            iters_out[i] = it
        acc_out[i] = acc
        diss_out[i] = diss
        t_max_out[i] = tmx
        t_min_out[i] = tmn
