"""The Dahl element in tensor form (docs/theory-law.md, Sec. 12): its exact update over a straight
strain increment, the time-domain continuum law of a granular core point.

For the n_D = 1 law the deviatoric Dahl stress s_D (a symmetric traceless tensor, Pa) follows

    ds_D/dt = 2 G_D de/dt - G_D s_D gamma_eq_dot / c,    gamma_eq_dot = sqrt(2 de/dt : de/dt),

c = mu_D P the friction limit (von Mises: tau_eq = sqrt(s_D : s_D / 2) <= c). Along a straight
increment Delta e (de/dt constant over the step) the coefficients are constant and, with
a = G_D Delta gamma_eq / c, Delta gamma_eq = sqrt(2 Delta e : Delta e),

    s_D1     = exp(-a) s_D0 + 2 G_D phi1(a) Delta e,          phi1(a) = (1 - exp(-a))/a
    s_D,mean = phi1(a) s_D0 + 2 G_D g(a) Delta e,             g(a) = (a - 1 + exp(-a))/a^2

(s_D,mean the mean over the increment, so that its work is s_D,mean : Delta e exactly), free energy
psi_D = s_D : s_D / (4 G_D), dissipation D = s_D,mean : Delta e - Delta psi_D >= 0. In simple shear
(e_xz = gamma/2 the only component) s_D,xz is the 1D law's exact step of Sec. 3 (tested bit for bit
against ``DahlLaw.update`` to round-off).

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
           "equivalent_increment", "TensorIncrement", "PressureIncrement"]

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


class TensorIncrement(NamedTuple):
    """``dahl_tensor_increment``'s result: ``s1`` and ``s_mean`` (..., 4) (Pa), ``dissipation``
    (J/m^3), and the exact derivatives of s_mean and s1 with respect to the increment (its end
    point), each as (alpha (...,), b (..., 4), q (..., 4)): d s = alpha d(de) + b (q . d(de)) (plain
    dot over the 4 stored components). At a zero increment (direction undefined) the rank-one term is
    left out: alpha = G_D for the mean (the mean of loading and unloading: half the end's 2 G_D) and
    2 G_D for the end."""

    s1: np.ndarray
    s_mean: np.ndarray
    dissipation: np.ndarray
    mean_tangent: tuple
    end_tangent: tuple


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


def dahl_tensor_increment(s0: np.ndarray, de: np.ndarray, G_D: float, c: float) -> TensorIncrement:
    """Exact update of the tensor Dahl element (n_D = 1) over the straight deviatoric increment
    ``de`` (..., 4) from the stress ``s0`` (..., 4) (Pa), slope ``G_D`` (Pa), friction limit ``c``
    = mu_D P (Pa, 0: no Dahl stress). Returns a ``TensorIncrement`` (s1, s_mean, dissipation
    increment per volume in J/m^3, their exact tangents). Example: module docstring."""
    s0, de = np.asarray(s0, dtype=float), np.asarray(de, dtype=float)
    dg = equivalent_increment(de)
    moving = dg > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(moving, G_D * dg / c, 0.0) if c > 0.0 else np.where(moving, np.inf, 0.0)
    s1, s_mean, v_end, v_mean, _, phi1, g = _exponential_step(s0, de, a, G_D)
    if c <= 0.0:          # the element carries nothing: its stored energy is released at once
        s1 = np.zeros_like(s1)
        s_mean = np.where(moving[..., None], 0.0, s0)
    dpsi = (contract(s1, s1) - contract(s0, s0)) / (4.0 * G_D)
    diss = contract(s_mean, de) - dpsi
    # da = (G_D / c) 2 (W de) . d(de) / Delta gamma_eq
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(moving[..., None] & (c > 0.0), (2.0 * G_D / c) * de * _W / dg[..., None], 0.0)
    if c > 0.0:
        mean = (np.where(moving, 2.0 * G_D * g, G_D), v_mean, q)
        end = (np.where(moving, 2.0 * G_D * phi1, 2.0 * G_D), v_end, q)
    else:
        zero = np.zeros_like(dg)
        mean = (np.where(moving, 0.0, G_D), np.zeros_like(de), q)
        end = (zero, np.zeros_like(de), q)
    return TensorIncrement(s1, s_mean, diss, mean, end)


class PressureIncrement(NamedTuple):
    """``dahl_tensor_increment_pressure``'s result: ``s1``, ``s_mean`` (..., 4) (Pa), ``dissipation``
    (J/m^3) and the derivatives of s_mean and s1 with respect to the increment's end point, each as
    (alpha (...,), b (..., 4), q (..., 4), b_p (..., 4)):
    d s = alpha d(de) + b (q . d(de)) + b_p d p1, with q . d(de) = d(Delta gamma_eq) (plain dot over
    the 4 stored components) and p1 the end mean stress (Pa)."""

    s1: np.ndarray
    s_mean: np.ndarray
    dissipation: np.ndarray
    mean_tangent: tuple
    end_tangent: tuple


def dahl_tensor_increment_pressure(s0: np.ndarray, de: np.ndarray, G_D: float, mu_D: float, p0, p1,
                                   substeps: int = 1) -> PressureIncrement:
    """The tensor Dahl element (n_D = 1) over the straight deviatoric increment ``de`` (..., 4) from
    ``s0`` (..., 4) (Pa) while the mean stress moves linearly from ``p0`` to ``p1`` (Pa, compression
    positive; friction limit c = mu_D max(p, 0)): ``substeps`` equal substeps, each the exact
    straight-path update (``dahl_tensor_increment``) at the friction limit of its midpoint,

        c_k = mu_D max(p0 + (k - 1/2)/m (p1 - p0), 0),   k = 1..m,

    the scheme of ``constitutive.integrate``'s prescribed-pressure point (second order in the step,
    the same numbers in simple shear). s_mean is the mean of the substeps' exact means, so that
    s_mean : de = Delta psi_D + D exactly, psi_D = s_D : s_D / (4 G_D); D >= 0 is the sum of the
    substeps' dissipations (a substep at c_k = 0 releases the stored energy). The tangents are the
    exact derivatives of this discrete map (forward through the substeps), including b_p, the
    derivative with respect to p1 (zero wherever c_k = 0). At p0 = p1 = P and one substep this is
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
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(moving[..., None], 2.0 * de * _W / np.where(moving, dg, 1.0)[..., None], 0.0)
    dem = de / m
    shape = dg.shape
    s = np.array(np.broadcast_to(s0, shape + (4,)), dtype=float)
    A, Bg, Bp = np.zeros(shape), np.zeros(shape + (4,)), np.zeros(shape + (4,))
    mA, mBg, mBp, acc = np.zeros(shape), np.zeros(shape + (4,)), np.zeros(shape + (4,)), np.zeros(shape + (4,))
    for k in range(m):
        th = (k + 0.5) / m
        c = mu_D * np.maximum(p0 + th * (p1 - p0), 0.0)
        live = c > 0.0
        safe_c = np.where(live, c, 1.0)
        # a = G_D (dg / m) / c; its derivatives in dg and p1 (0 where the limit vanishes or clips)
        a = np.where(moving, np.where(live, G_D * dg / (m * safe_c), np.inf), 0.0)
        finite = np.isfinite(a)
        a_f = np.where(finite, a, 0.0)
        da_dg = np.where(live, G_D / (m * safe_c), 0.0)
        da_dp = np.where(live & (p0 + th * (p1 - p0) > 0.0), -a_f * th * mu_D / safe_c, 0.0)
        # s_k = ea s + 2 G_D phi1 dem,  mean_k = phi1 s + 2 G_D g dem: dahl_tensor_increment's step
        s_k, mean_k, v_end, v_mean, ea, phi1, g = _exponential_step(s, dem, a, G_D)
        acc += mean_k / m
        mA += (phi1 * A + 2.0 * G_D * g / m) / m
        mBg += (phi1[..., None] * Bg + v_mean * da_dg[..., None]) / m
        mBp += (phi1[..., None] * Bp + v_mean * da_dp[..., None]) / m
        A = ea * A + 2.0 * G_D * phi1 / m
        Bg = ea[..., None] * Bg + v_end * da_dg[..., None]
        Bp = ea[..., None] * Bp + v_end * da_dp[..., None]
        s = s_k
        # a released substep (c = 0) at rest keeps s (dahl_tensor_increment's convention)
    dpsi = (contract(s, s) - contract(s0, s0)) / (4.0 * G_D)
    diss = contract(acc, de) - dpsi
    return PressureIncrement(s, acc, diss, (mA, mBg, q, mBp), (A, Bg, q, Bp))
