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

__all__ = ["contract", "deviator_plane_strain", "dahl_tensor_increment", "equivalent_increment", "TensorIncrement"]

# below this a the series of phi1 and g replace their closed forms (cancellation in 1 - exp(-a))
_SERIES_A = 1e-4


_W = np.array([1.0, 1.0, 1.0, 2.0])      # A : B = sum_k W_k A_k B_k


def contract(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """A : B of symmetric tensors stored as (..., 4) = (xx, yy, zz, xz). Example: ``contract(s, s)``."""
    return A[..., 0] * B[..., 0] + A[..., 1] * B[..., 1] + A[..., 2] * B[..., 2] + 2.0 * A[..., 3] * B[..., 3]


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
    ea, phi1, g = _phi(a)
    s1 = ea[..., None] * s0 + (2.0 * G_D * phi1)[..., None] * de
    s_mean = phi1[..., None] * s0 + (2.0 * G_D * g)[..., None] * de
    if c <= 0.0:          # the element carries nothing: its stored energy is released at once
        s1 = np.zeros_like(s1)
        s_mean = np.where(moving[..., None], 0.0, s0)
    dpsi = (contract(s1, s1) - contract(s0, s0)) / (4.0 * G_D)
    diss = contract(s_mean, de) - dpsi
    # da = (G_D / c) 2 (W de) . d(de) / Delta gamma_eq
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.where(moving[..., None] & (c > 0.0), (2.0 * G_D / c) * de * _W / dg[..., None], 0.0)
    d1, dgd = _dphi(a, ea)
    if c > 0.0:
        mean = (np.where(moving, 2.0 * G_D * g, G_D), d1[..., None] * s0 + (2.0 * G_D * dgd)[..., None] * de, q)
        end = (np.where(moving, 2.0 * G_D * phi1, 2.0 * G_D),
               -ea[..., None] * s0 + (2.0 * G_D * d1)[..., None] * de, q)
    else:
        zero = np.zeros_like(dg)
        mean = (np.where(moving, 0.0, G_D), np.zeros_like(de), q)
        end = (zero, np.zeros_like(de), q)
    return TensorIncrement(s1, s_mean, diss, mean, end)
