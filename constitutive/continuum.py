"""The Dahl element and the cubic term in tensor form (docs/theory-law.md, Sec. 12): their exact
update over a straight strain increment, the time-domain continuum law of a granular core point.

The deviatoric Dahl stress s_D (a symmetric traceless tensor, Pa) follows

    ds_D/dt = G_D |u|^(n_D - 1) (2 de/dt - s_D gamma_eq_dot / c),    gamma_eq_dot = sqrt(2 de/dt : de/dt),
    u = 1 - s_D : de/dt / (c gamma_eq_dot)

(u the distance to the limit projected on the strain rate; in simple shear u = 1 - tau_D sign(gamma_dot)/c
and the xz entry is the 1D law dtau_D/dgamma = G_D sgn(u)|u|^n_D), c = mu_D P the friction limit
(von Mises: tau_eq = sqrt(s_D : s_D / 2) <= c). Along a straight increment Delta e the direction
N = 2 Delta e / Delta gamma_eq is fixed, u follows the 1D equation (its closed form
``constitutive.integrate._log_ratio``) and, with lambda = u1/u0 and its mean lambda_bar over the increment,

    s_D1 = lambda s_D0 + (1 - lambda) c N,      s_D,mean = lambda_bar s_D0 + (1 - lambda_bar) c N;

for n_D = 1, with a = G_D Delta gamma_eq / c, Delta gamma_eq = sqrt(2 Delta e : Delta e),

    s_D1     = exp(-a) s_D0 + 2 G_D phi1(a) Delta e,          phi1(a) = (1 - exp(-a))/a
    s_D,mean = phi1(a) s_D0 + 2 G_D g(a) Delta e,             g(a) = (a - 1 + exp(-a))/a^2

(s_D,mean the mean over the increment, so that its work is s_D,mean : Delta e exactly), free energy
psi_D = s_D : s_D / (4 G_D), dissipation D = s_D,mean : Delta e - Delta psi_D >= 0. In simple shear
(e_xz = gamma/2 the only component) s_D,xz is the 1D law's exact step of Sec. 3 (tested against
``DahlLaw.update`` to round-off for n_D = 1, 0.5, 2). The tangents are the exact derivatives of
these maps, (..., 4, 4) matrices on the stored components.

The cubic term tau = G_NL gamma^3 of the law is the potential psi_NL = G_NL (e : e)^2 of the strain
deviator e, s_NL = 4 G_NL (e : e) e (``cubic_shear_increment``: its exact mean over a straight
increment and tangents).

Components are stored as the last axis (xx, yy, zz, xz) of tensor components (not engineering
strains); ``contract(A, B)`` = A : B = A_xx B_xx + A_yy B_yy + A_zz B_zz + 2 A_xz B_xz.

Example::

    step = dahl_tensor_increment(np.zeros(4), np.array([0, 0, 0, 0.5e-4]), G_D=39.4e6, c=4200.0)
    step.s1[3]            # the 1D Dahl stress after gamma = 1e-4 from the virgin state
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["contract", "deviator", "deviator_plane_strain", "dahl_tensor_increment", "dahl_tensor_increment_pressure",
           "equivalent_increment", "TensorIncrement", "PressureIncrement", "cubic_shear_energy", "cubic_shear_stress",
           "cubic_shear_increment", "CubicIncrement"]

# below this a the series of phi1 and g replace their closed forms (cancellation in 1 - exp(-a))
_SERIES_A = 1e-4


_W = np.array([1.0, 1.0, 1.0, 2.0])      # A : B = sum_k W_k A_k B_k


def contract(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A : B of symmetric tensors stored as (..., 4) = (xx, yy, zz, xz). Example: ``contract(s, s)``."""
    return A[..., 0] * B[..., 0] + A[..., 1] * B[..., 1] + A[..., 2] * B[..., 2] + 2.0 * A[..., 3] * B[..., 3]


def deviator(e_xx, e_yy, e_zz, gamma_xz) -> tuple[np.ndarray, np.ndarray]:
    """(tr eps, deviator (..., 4)) of eps = diag(e_xx, e_yy, e_zz) + gamma_xz/2 (xz, yx symmetric);
    gamma_xz is the engineering shear strain, the deviator's xz entry is gamma_xz / 2.
    Example: ``deviator(1e-4, 0, 0, 0)`` -> (1e-4, [2/3, -1/3, -1/3, 0] * 1e-4)."""
    e_xx, e_yy, e_zz, gamma_xz = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (e_xx, e_yy, e_zz,
                                                                                            gamma_xz)))
    tr = e_xx + e_yy + e_zz
    m = tr / 3.0
    return tr, np.stack([e_xx - m, e_yy - m, e_zz - m, 0.5 * gamma_xz], axis=-1)


def deviator_plane_strain(e_xx, e_zz, gamma_xz) -> tuple[np.ndarray, np.ndarray]:
    """(tr eps, deviator (..., 4)) of an in-plane strain with eps_yy = 0 (plane strain); gamma_xz is
    the engineering shear strain, the deviator's xz entry is gamma_xz / 2.
    Example: ``deviator_plane_strain(0, 0, 1e-4)`` -> (0, [0, 0, 0, 5e-5])."""
    e_xx, e_zz, gamma_xz = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (e_xx, e_zz, gamma_xz)))
    tr = e_xx + e_zz
    m = tr / 3.0
    return tr, np.stack([e_xx - m, -m, e_zz - m, 0.5 * gamma_xz], axis=-1)


def equivalent_increment(de: np.ndarray) -> np.ndarray:
    """Delta gamma_eq = sqrt(2 Delta e : Delta e) (the engineering shear increment in simple shear)."""
    return np.sqrt(2.0 * np.maximum(contract(de, de), 0.0))


def _phi(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(exp(-a), phi1(a), g(a)) for a >= 0 (inf allowed: c = 0 relaxes at once)."""
    a = np.asarray(a, dtype=float)
    small = a < _SERIES_A
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ea = np.exp(-a)
        phi1 = np.where(small, 1.0 - a / 2.0 + a * a / 6.0, -np.expm1(-a) / a)
        g = np.where(small, 0.5 - a / 6.0 + a * a / 24.0, (a + np.expm1(-a)) / (a * a))
    inf = np.isinf(a)
    return ea, np.where(inf, 0.0, phi1), np.where(inf, 0.0, g)


def _dphi(a: np.ndarray, ea: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(phi1'(a), g'(a)) for a >= 0 (series below _SERIES_A; 0 at a = inf)."""
    small = a < _SERIES_A
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        d1 = np.where(small, -0.5 + a / 3.0, (ea * (a + 1.0) - 1.0) / (a * a))
        dg = np.where(small, -1.0 / 6.0 + a / 12.0, -np.expm1(-a) / (a * a) - 2.0 * (a + np.expm1(-a)) / a ** 3)
    inf = np.isinf(a)
    return np.where(inf, 0.0, d1), np.where(inf, 0.0, dg)


def _exponential_step(s0: np.ndarray, de: np.ndarray, a: np.ndarray, G_D: float) -> tuple:
    """One exact n_D = 1 step over the straight increment ``de`` from ``s0`` at a = G_D Delta gamma_eq / c
    (inf allowed): (s1, s_mean, v_end, v_mean, ea, phi1) with v = d s / d a at fixed s0 and de,

        s1 = exp(-a) s0 + 2 G_D phi1(a) de,   s_mean = phi1(a) s0 + 2 G_D g(a) de,

    so d s1 = exp(-a) d s0 + 2 G_D phi1 d(de) + v_end da and d s_mean = phi1 d s0 + 2 G_D g d(de) +
    v_mean da (v = 0 where a = inf)."""
    ea, phi1, g = _phi(a)
    finite = np.isfinite(a)
    d1, dgd = _dphi(np.where(finite, a, 0.0), np.where(finite, ea, 1.0))
    d1, dgd = np.where(finite, d1, 0.0), np.where(finite, dgd, 0.0)
    s1 = ea[..., None] * s0 + (2.0 * G_D * phi1)[..., None] * de
    s_mean = phi1[..., None] * s0 + (2.0 * G_D * g)[..., None] * de
    v_end = -ea[..., None] * s0 + (2.0 * G_D * d1)[..., None] * de
    v_mean = d1[..., None] * s0 + (2.0 * G_D * dgd)[..., None] * de
    return s1, s_mean, v_end, v_mean, ea, phi1, g


_I4 = np.eye(4)
# below this rho max(1, |1 - n_D|) the series of the mean replace the closed forms (cancellation in
# 1 - lambda_bar and lambda - lambda_bar); 14 terms leave < 0.05^14 of them
_SERIES_RHO, _SERIES_TERMS = 0.05, 14


class _Partials(NamedTuple):
    """Exact partial derivatives of one step's s (s1 or s_mean) in its start stress s0, its
    increment de and its friction limit c: d s = s0_ d s0 + de_ d(de) + c_ dc (matrices (..., 4, 4)
    acting on the 4 stored components, c_ (..., 4))."""

    s0_: np.ndarray
    de_: np.ndarray
    c_: np.ndarray


def _power_series(rho: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """(1 - lambda_bar, (lambda - lambda_bar) / rho) for small rho, from lambda(rho) = sum_j (-1)^j
    beta_j rho^j / j!, beta_j = prod_{i<j} (1 - i eps) (the Taylor series of lambda' = -lambda^n_D,
    lambda(0) = 1) and its mean lambda_bar(rho) = (1/rho) int_0^rho lambda."""
    t = np.full(np.shape(rho), -0.5)          # t_j = (-1)^j beta_j rho^(j-1) / (j+1)!, j = 1
    mu_bar, kappa = np.zeros(np.shape(rho)), np.zeros(np.shape(rho))
    for j in range(1, _SERIES_TERMS + 1):
        mu_bar -= t * rho
        kappa += j * t
        t = t * (-(1.0 - j * eps) * rho / (j + 2.0))
    return mu_bar, kappa


def _power_step(s0, de, dg, c, G_D: float, n_D: float):
    """One exact step of the n_D != 1 tensor element at the friction limit ``c`` (..., > 0 where
    live) over the straight increment ``de`` (Delta gamma_eq = ``dg``) from ``s0`` (module
    docstring): (s1, s_mean, end _Partials, mean _Partials) for the moving, live points (the others:
    ``_dahl_step``). With N = 2 de / dg, u0 = 1 - s0 : N / (2 c), a = G_D dg / c, rho = a |u0|^(n_D - 1),
    lambda = |u1| / |u0| = exp(L) (L of the 1D law, ``constitutive.integrate._log_ratio``) and its
    mean lambda_bar over the increment,

        s1 = lambda s0 + (1 - lambda) c N,      s_mean = lambda_bar s0 + (1 - lambda_bar) c N,

    d lambda = -lambda^n_D d rho,  d lambda_bar = ((lambda - lambda_bar) / rho) d rho."""
    from constitutive.integrate import _log_ratio

    eps, delta = 1.0 - n_D, 2.0 - n_D
    X = dg
    N = 2.0 * de / X[..., None]
    tau_N = contract(s0, de) / X                  # s0 : N / 2, the projected stress
    u0 = 1.0 - tau_N / c
    au0 = np.abs(u0)
    on_limit = au0 == 0.0                         # s0 : N / 2 = c exactly (the rate |u|^(n_D - 1) is 0 or inf)
    au = np.where(on_limit, 1.0, au0)
    sg = np.sign(u0)
    a = G_D * X / c
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rho = a * au ** (-eps)
        L = _log_ratio(a, au, n_D)
        lam, mu, lam_n = np.exp(L), -np.expm1(L), np.exp(n_D * L)
        F = L * (1.0 + 0.5 * delta * L) if abs(delta) < 1e-8 else np.expm1(delta * L) / delta
        lam_bar_c = -F / rho                      # int_0^rho lambda / rho; at the plateau (L = -inf) 1/(delta rho)
    small = rho * max(1.0, abs(eps)) < _SERIES_RHO
    mu_bar_s, kappa_s = _power_series(np.where(small, rho, 0.0), eps)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam_bar = np.where(small, 1.0 - mu_bar_s, lam_bar_c)
        mu_bar = np.where(small, mu_bar_s, 1.0 - lam_bar_c)
        kappa = np.where(small, kappa_s, (lam - lam_bar_c) / rho)
    if n_D < 1.0:          # on the limit the plateau is reached at once: s = c N
        lam, lam_bar, mu, mu_bar = (np.where(on_limit, v, w) for v, w in
                                    ((0.0, lam), (0.0, lam_bar), (1.0, mu), (1.0, mu_bar)))
    else:                  # the rate vanishes there: s stays
        lam, lam_bar, mu, mu_bar = (np.where(on_limit, v, w) for v, w in
                                    ((1.0, lam), (1.0, lam_bar), (0.0, mu), (0.0, mu_bar)))
    lam_n, kappa = np.where(on_limit, 0.0, lam_n), np.where(on_limit, 0.0, kappa)
    cN = c[..., None] * N
    s1 = lam[..., None] * s0 + mu[..., None] * cN
    s_mean = lam_bar[..., None] * s0 + mu_bar[..., None] * cN
    # d rho = r_s . d s0 + r_d . d(de) + r_c dc (plain dots), from d a and d|u0|
    w = 2.0 * _W * de / X[..., None]              # d(dg) = w . d(de)
    g_a = au ** (-eps)                            # d rho / d a
    g_u = np.where(on_limit, 0.0, -eps * rho / au * sg)     # d rho / d u0
    r_s = -g_u[..., None] * _W * N / (2.0 * c[..., None])
    r_d = (g_a * G_D / c)[..., None] * w - (g_u / (c * X))[..., None] * (_W * s0 - tau_N[..., None] * w)
    r_c = -g_a * a / c + g_u * tau_N / (c * c)
    # d(c N) = (2 c / X) d(de) - (c N / X) (w . d(de)) + N dc
    dcN = (2.0 * c / X)[..., None, None] * _I4 - (cN / X[..., None])[..., :, None] * w[..., None, :]
    v = s0 - cN
    parts = []
    for lam_k, mu_k, slope in ((lam, mu, -lam_n), (lam_bar, mu_bar, kappa)):
        b = slope[..., None] * v                  # d s / d rho
        parts.append(_Partials(lam_k[..., None, None] * _I4 + b[..., :, None] * r_s[..., None, :],
                               mu_k[..., None, None] * dcN + b[..., :, None] * r_d[..., None, :],
                               mu_k[..., None] * N + b * r_c[..., None]))
    return s1, s_mean, parts[0], parts[1]


def _dahl_step(s0, de, dg, a, c, G_D: float, n_D: float):
    """One exact step of the tensor Dahl element at the friction limit ``c`` (array, >= 0) over the
    straight increment ``de`` (Delta gamma_eq = ``dg``) from ``s0``, a = G_D dg / c given by the
    caller (0 where dg = 0, inf where c = 0 and dg > 0): (s1, s_mean, end _Partials, mean _Partials).
    n_D = 1: ``_exponential_step``; else ``_power_step``. Where c = 0 and the point moves the element
    is released (s1 = s_mean = 0, zero partials); at rest (dg = 0) s1 = s_mean = s0, d s / d s0 = I and
    d s / d(de) the mean of loading and unloading, G_D [R(1 - tau_eq/c) + R(1 + tau_eq/c)] (end, R(u)
    = sgn(u)|u|^n_D, 2 G_D where c = 0) and half of it (mean)."""
    s0 = np.broadcast_to(s0, np.shape(de))
    c = np.broadcast_to(np.asarray(c, dtype=float), np.shape(dg))
    moving, live = dg > 0.0, c > 0.0
    ok = moving & live
    shape = np.shape(dg)
    if n_D == 1.0:
        s1, s_mean, v_end, v_mean, ea, phi1, g = _exponential_step(s0, de, a, G_D)
        with np.errstate(divide="ignore", invalid="ignore"):
            da = np.where(ok[..., None], (G_D / np.where(live, c, 1.0))[..., None] * 2.0 * de * _W
                          / np.where(moving, dg, 1.0)[..., None], 0.0)          # d a = da . d(de)
            da_dc = np.where(ok, -a / np.where(live, c, 1.0), 0.0)
        end = _Partials(ea[..., None, None] * _I4, (2.0 * G_D * phi1)[..., None, None] * _I4
                        + v_end[..., :, None] * da[..., None, :], v_end * da_dc[..., None])
        mean = _Partials(phi1[..., None, None] * _I4, (2.0 * G_D * g)[..., None, None] * _I4
                         + v_mean[..., :, None] * da[..., None, :], v_mean * da_dc[..., None])
        return s1, s_mean, end, mean
    s1, s_mean = np.array(s0, dtype=float), np.array(s0, dtype=float)
    zero4, zero44 = np.zeros(shape + (4,)), np.zeros(shape + (4, 4))
    end = _Partials(np.broadcast_to(_I4, shape + (4, 4)).copy(), zero44.copy(), zero4.copy())
    mean = _Partials(end.s0_.copy(), zero44.copy(), zero4.copy())
    if np.any(ok):
        r1, rm, pe, pm = _power_step(s0[ok], de[ok], dg[ok], c[ok], G_D, n_D)
        s1[ok], s_mean[ok] = r1, rm
        for full, part in ((end, pe), (mean, pm)):
            for k in range(3):
                full[k][ok] = part[k]
    off = moving & ~live                        # released at once
    s1[off], s_mean[off] = 0.0, 0.0
    for full in (end, mean):
        full.s0_[off] = 0.0
    rest = ~moving
    if np.any(rest):
        from constitutive.integrate import _rate_factor

        t_eq = np.sqrt(np.maximum(contract(s0, s0), 0.0) / 2.0)
        cs = np.where(live, c, 1.0)
        alpha = np.where(live, G_D * (_rate_factor(1.0 - t_eq / cs, n_D) + _rate_factor(1.0 + t_eq / cs, n_D)),
                         2.0 * G_D)
        end.de_[rest] = alpha[rest][:, None, None] * _I4
        mean.de_[rest] = 0.5 * alpha[rest][:, None, None] * _I4
    return s1, s_mean, end, mean


class TensorIncrement(NamedTuple):
    """``dahl_tensor_increment``'s result: ``s1`` and ``s_mean`` (..., 4) (Pa), ``dissipation``
    (J/m^3), and the exact derivatives of s_mean and s1 with respect to the increment (its end
    point) as matrices T (..., 4, 4): d s = T d(de) (over the 4 stored components). At a zero
    increment (direction undefined) the mean of loading and unloading: T = G_D [R(1 - tau_eq/c) +
    R(1 + tau_eq/c)] I for the end (2 G_D I for n_D = 1; R(u) = sgn(u)|u|^n_D) and half of it for
    the mean."""

    s1: np.ndarray
    s_mean: np.ndarray
    dissipation: np.ndarray
    mean_tangent: np.ndarray
    end_tangent: np.ndarray


def dahl_tensor_increment(s0: np.ndarray, de: np.ndarray, G_D: float, c: float, n_D: float = 1.0) -> TensorIncrement:
    """Exact update of the tensor Dahl element over the straight deviatoric increment ``de``
    (..., 4) from the stress ``s0`` (..., 4) (Pa), slope ``G_D`` (Pa), friction limit ``c`` = mu_D P
    (Pa, 0: no Dahl stress), exponent ``n_D`` (module docstring: the exponential form for n_D = 1,
    the power form otherwise). Returns a ``TensorIncrement`` (s1, s_mean, dissipation increment per
    volume in J/m^3, their exact tangents). Example: module docstring."""
    s0, de = np.asarray(s0, dtype=float), np.asarray(de, dtype=float)
    dg = equivalent_increment(de)
    moving = dg > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(moving, G_D * dg / c, 0.0) if c > 0.0 else np.where(moving, np.inf, 0.0)
    s1, s_mean, end, mean = _dahl_step(s0, de, dg, a, c, G_D, n_D)
    end_t = end.de_
    if c <= 0.0:          # the element carries nothing: its stored energy is released at once
        s1 = np.zeros_like(s1)
        s_mean = np.where(moving[..., None], 0.0, s0)
        end_t = np.zeros_like(end_t)
    dpsi = (contract(s1, s1) - contract(s0, s0)) / (4.0 * G_D)
    diss = contract(s_mean, de) - dpsi
    return TensorIncrement(s1, s_mean, diss, mean.de_, end_t)


class PressureIncrement(NamedTuple):
    """``dahl_tensor_increment_pressure``'s result: ``s1``, ``s_mean`` (..., 4) (Pa), ``dissipation``
    (J/m^3) and the derivatives of s_mean and s1 with respect to the increment's end point, each as
    (T (..., 4, 4), t_p (..., 4)): d s = T d(de) + t_p d p1, p1 the end mean stress (Pa)."""

    s1: np.ndarray
    s_mean: np.ndarray
    dissipation: np.ndarray
    mean_tangent: tuple
    end_tangent: tuple


def dahl_tensor_increment_pressure(s0: np.ndarray, de: np.ndarray, G_D: float, mu_D: float, p0, p1,
                                   substeps: int = 1, n_D: float = 1.0) -> PressureIncrement:
    """The tensor Dahl element over the straight deviatoric increment ``de`` (..., 4) from ``s0``
    (..., 4) (Pa) while the mean stress moves linearly from ``p0`` to ``p1`` (Pa, compression
    positive; friction limit c = mu_D max(p, 0)): ``substeps`` equal substeps, each the exact
    straight-path update of ``dahl_tensor_increment`` (exponent ``n_D``) at the friction limit of
    its midpoint,

        c_k = mu_D max(p0 + (k - 1/2)/m (p1 - p0), 0),   k = 1..m,

    the scheme of ``constitutive.integrate``'s prescribed-pressure point (second order in the step,
    the same numbers in simple shear). s_mean is the mean of the substeps' exact means, so that
    s_mean : de = Delta psi_D + D exactly, psi_D = s_D : s_D / (4 G_D); D >= 0 is the sum of the
    substeps' dissipations (a substep at c_k = 0 releases the stored energy). The tangents are the
    exact derivatives of this discrete map (forward through the substeps: d s_k = (d s_k/d s_k-1)
    d s_k-1 + (d s_k/d de_k) d(de)/m + (d s_k/d c_k) d c_k), including t_p, the derivative with
    respect to p1 (zero wherever c_k = 0). At p0 = p1 = P and one substep this is
    ``dahl_tensor_increment`` at c = mu_D P.

    Example: ``dahl_tensor_increment_pressure(np.zeros(4), np.array([0, 0, 0, 5e-5]), 39.4e6, 0.14,
    3e4, 2.5e4, 4).s1[3]``.
    """
    s0, de = np.asarray(s0, dtype=float), np.asarray(de, dtype=float)
    p0, p1 = np.broadcast_arrays(np.asarray(p0, dtype=float), np.asarray(p1, dtype=float))
    m = int(substeps)
    if m < 1:
        raise ValueError(f"substeps must be >= 1 (got {substeps})")
    dg = equivalent_increment(de)
    moving = dg > 0.0
    dem = de / m
    shape = dg.shape
    s = np.array(np.broadcast_to(s0, shape + (4,)), dtype=float)
    T, t_p = np.zeros(shape + (4, 4)), np.zeros(shape + (4,))
    mT, mt_p, acc = np.zeros(shape + (4, 4)), np.zeros(shape + (4,)), np.zeros(shape + (4,))
    for k in range(m):
        th = (k + 0.5) / m
        pm = p0 + th * (p1 - p0)
        c = mu_D * np.maximum(pm, 0.0)
        live = c > 0.0
        safe_c = np.where(live, c, 1.0)
        a = np.where(moving, np.where(live, G_D * dg / (m * safe_c), np.inf), 0.0)
        dc_dp = np.where(live & (pm > 0.0), th * mu_D, 0.0)[..., None]
        s_k, mean_k, end, mean = _dahl_step(s, dem, dg / m, a, c, G_D, n_D)
        acc += mean_k / m
        mT += (mean.s0_ @ T + mean.de_ / m) / m
        mt_p += (np.einsum("...ij,...j->...i", mean.s0_, t_p) + mean.c_ * dc_dp) / m
        T = end.s0_ @ T + end.de_ / m
        t_p = np.einsum("...ij,...j->...i", end.s0_, t_p) + end.c_ * dc_dp
        s = s_k
    dpsi = (contract(s, s) - contract(s0, s0)) / (4.0 * G_D)
    diss = contract(acc, de) - dpsi
    return PressureIncrement(s, acc, diss, (mT, mt_p), (T, t_p))


class CubicIncrement(NamedTuple):
    """``cubic_shear_increment``'s result: the cubic term's stress ``s1`` at the end of the increment
    and its exact mean ``s_mean`` over it (..., 4) (Pa), and their derivatives with respect to the
    end point as matrices T (..., 4, 4): d s = T d(de) (``end_tangent``, ``mean_tangent``)."""

    s1: np.ndarray
    s_mean: np.ndarray
    end_tangent: np.ndarray
    mean_tangent: np.ndarray


def _outer(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The matrix of x -> u (v : x) (..., 4, 4) on stored components."""
    return u[..., :, None] * (_W * v)[..., None, :]


def cubic_shear_energy(e: np.ndarray, G_NL: float) -> np.ndarray:
    """Free energy of the law's cubic term in tensor form (J/m^3) at the strain deviator ``e``
    (..., 4): psi_NL = G_NL gamma_eq^4 / 4 = G_NL (e : e)^2, gamma_eq^2 = 2 e : e; in simple shear
    (e_xz = gamma/2) G_NL gamma^4 / 4, the 1D law's. Example: ``cubic_shear_energy(np.array([0, 0,
    0, 5e-4]), 1e12)`` -> 1e12 (1e-3)^4 / 4."""
    ee = contract(e, e)
    return G_NL * ee * ee


def cubic_shear_stress(e: np.ndarray, G_NL: float) -> np.ndarray:
    """Stress of the cubic term (Pa), d psi_NL / d e = 4 G_NL (e : e) e = 2 G_NL gamma_eq^2 e; in
    simple shear its xz entry is G_NL gamma^3, the 1D law's. Example: ``cubic_shear_stress(np.array([0,
    0, 0, 5e-4]), 1e12)[3]`` -> 1e12 (1e-3)^3."""
    return (4.0 * G_NL * contract(e, e))[..., None] * e


def cubic_shear_increment(e0: np.ndarray, e1: np.ndarray, G_NL: float) -> CubicIncrement:
    """The cubic term over the straight increment e0 -> e1 of the strain deviator (..., 4): its end
    stress, its exact mean over the path and their tangents. With de = e1 - e0, A = e0 : e0,
    B = e0 : de, C = de : de (so e(t) : e(t) = A + 2 B t + C t^2),

        s_mean = int_0^1 s(e0 + t de) dt = 4 G_NL [(A + B + C/3) e0 + (A/2 + 2B/3 + C/4) de],

    so s_mean : de = psi_NL(e1) - psi_NL(e0) exactly (a potential does no net work along a loop);
    d s1 = 4 G_NL [(e1 : e1) d(de) + 2 e1 (e1 : d(de))],
    d s_mean = 4 G_NL [(A/2 + 2B/3 + C/4) d(de) + e0 (e0 + 2 de/3) : d(de) + de (2 e0/3 + de/2) : d(de)].
    Example: ``cubic_shear_increment(np.zeros(4), np.array([0, 0, 0, 5e-4]), 1e12).s_mean[3]`` -> 1e12 (1e-3)^3 / 4.
    """
    e0, e1 = np.broadcast_arrays(np.asarray(e0, dtype=float), np.asarray(e1, dtype=float))
    de = e1 - e0
    A, B, C = contract(e0, e0), contract(e0, de), contract(de, de)
    k = 4.0 * G_NL
    s1 = cubic_shear_stress(e1, G_NL)
    s_mean = k * ((A + B + C / 3.0)[..., None] * e0 + (0.5 * A + 2.0 * B / 3.0 + 0.25 * C)[..., None] * de)
    end = k * (contract(e1, e1)[..., None, None] * _I4 + 2.0 * _outer(e1, e1))
    mean = k * ((0.5 * A + 2.0 * B / 3.0 + 0.25 * C)[..., None, None] * _I4 + _outer(e0, e0 + 2.0 * de / 3.0)
                + _outer(de, 2.0 * e0 / 3.0 + 0.5 * de))
    return CubicIncrement(s1, s_mean, end, mean)
