"""Exact free vibration of a simply supported layered strip in plane stress or plane strain.

The oracle of the ``plane2d`` model and of the validity map of ``beam1d``. A strip of length L is
a stack of isotropic layers, bottom first, each with shear modulus G (complex allowed: G* = G(1 + i
eta)), a constant Poisson's ratio nu and a density rho; layers are glued, the bottom and top
surfaces are traction-free, and the ends x = 0, L are simply supported in the plane-elasticity
sense (w = 0 and sigma_xx = 0 over the whole end section, u free). The Navier forms

    u(x, z) = U(z) cos(k x),   w(x, z) = W(z) sin(k x),   k = n pi / L,  n = 0, 1, 2, ...

satisfy the end conditions exactly, and with sigma_xz = T(z) cos(kx), sigma_zz = S(z) sin(kx) the
equations of motion  d sigma_xx/dx + d sigma_xz/dz = -rho omega^2 u,  d sigma_xz/dx + d sigma_zz/dz
= -rho omega^2 w  become, per layer, the first-order system y' = A y for the state y = (U, W, T, S):

    U' = T/G - k W
    W' = (S + lam k U) / (lam + 2G)
    T' = (4 G (lam + G)/(lam + 2G) k^2 - rho omega^2) U - lam k S/(lam + 2G)
    S' = k T - rho omega^2 W

with lam the in-plane Lame constant: lam = 2 G nu/(1 - 2 nu) in plane strain, 2 G nu/(1 - nu) in
plane stress (sigma_yy = 0). (U, W, T, S) are continuous at the interfaces, so the state at the top
is P y(0) with the transfer matrix P = prod_j expm(A_j h_j). With T = S = 0 at the bottom and at the
top, the natural frequencies are the roots in lambda = omega^2 of the boundary determinant

    D(lambda) = det P[2:4, 0:2]          (the 4x4 determinant of the free-surface conditions,
                                          reduced by the two bottom conditions)

an entire function of lambda. For n = 0 only the thickness-shear family (U, T) exists for the
strip (w = W sin(0) = 0): D = P[2, 0]. For n > 0, D is not formed from P: the two columns of
P[:, 0:2] (the solutions started with U or W at the free bottom) both grow like the layer's
fastest exponential exp(k h), and their 2 x 2 minors cancel to ~ exp(k h) eps relative (a thick
soft core at n ~ 90: 1e-8 of lambda, and the complex continuation stalls). The compound-matrix
(exterior-algebra, Dunkin's delta-matrix) method propagates the minors themselves: the bivector
Y = y_U ^ y_W of the two solutions obeys Y' = A^[2] Y with the additive compound

    (A^[2])_(ij),(kl) = A_ik d_jl - A_il d_jk + A_jl d_ik - A_jk d_il      (pairs i < j, k < l)

a 6 x 6 system whose solution exp(A^[2] h) is the second compound (the 2 x 2 minors) of exp(A h);
Y(bottom) = e_U ^ e_W and D = Y_(T,S)(top), computed without the cancellation (each component
carries its own growth exp((p + q) h), p, q the exponents of the layer).
Elastic layers give real D(omega^2): roots are bracketed on a
frequency scan and refined with ``brentq``; complex moduli are reached by continuation in the
imaginary parts (0 -> 1 in steps, each a tangent predictor and a secant corrector on complex
lambda, halved where a root would land near another). The reported
quantities follow docs/design.md: frequency_hz = sqrt(Re lambda)/2pi, loss_factor = Im lambda/Re lambda.

Example::

    from beamdamp.plane2d.exact import Layer, strip_modes
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    core = Layer(20e-3, G=0.2e6 * (1 + 0.3j), nu=0.3, density=100)
    modes = strip_modes([al, core, al], length=0.2, n_modes=6)
    modes[0].n, modes[0].frequency_hz, modes[0].loss_factor    # n = 1: flexural mode 1
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from dataclasses import dataclass

import numpy as np

PLANES = ("stress", "strain")


@dataclass(frozen=True)
class Layer:
    """One isotropic layer: ``thickness`` (m), shear modulus ``G`` (Pa, complex for a viscoelastic
    layer, G* = G'(1 + i eta)), Poisson's ratio ``nu`` (constant, real), ``density`` (kg/m^3).

    Example: ``Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)`` (G = E/2(1 + nu))."""

    thickness: float
    G: complex
    nu: float
    density: float

    @classmethod
    def from_E(cls, thickness: float, *, E: float, nu: float, density: float) -> "Layer":
        return cls(thickness, E / (2.0 * (1.0 + nu)), nu, density)

    def lame(self, plane: str) -> complex:
        """In-plane Lame constant (Pa): 2 G nu/(1 - 2 nu) (plane strain), 2 G nu/(1 - nu) (stress)."""
        if plane not in PLANES:
            raise ValueError(f"plane must be one of {', '.join(PLANES)} (got {plane!r})")
        return 2.0 * self.G * self.nu / ((1.0 - 2.0 * self.nu) if plane == "strain" else (1.0 - self.nu))


def lame_from_bulk(K, G, plane: str):
    """In-plane Lame constant (Pa) of an isotropic point with bulk modulus K and shear modulus G
    (complex allowed): lam3 = K - 2G/3 (plane strain), 2 G lam3/(lam3 + 2G) = 2G(3K - 2G)/(3K + 4G)
    (plane stress, sigma_yy = 0). With K = 2G(1 + nu)/3(1 - 2 nu) it is ``Layer.lame``.

    Example: ``lame_from_bulk(5/3, 1.0, "strain")`` -> 1.0 (nu = 1/4)."""
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {', '.join(PLANES)} (got {plane!r})")
    lam3 = K - 2.0 * np.asarray(G) / 3.0
    return lam3 if plane == "strain" else 2.0 * G * lam3 / (lam3 + 2.0 * G)


@dataclass(frozen=True)
class StripMode:
    """One natural mode of the strip: wavenumber index ``n`` (k = n pi/L; n = 0: thickness-shear,
    uniform along x), ``branch`` (0 = lowest root of that n), complex eigenvalue ``eigenvalue``
    lambda = omega^2 (rad^2/s^2)."""

    n: int
    branch: int
    eigenvalue: complex

    @property
    def frequency_hz(self) -> float:
        return math.sqrt(max(self.eigenvalue.real, 0.0)) / (2.0 * math.pi)

    @property
    def loss_factor(self) -> float:
        return self.eigenvalue.imag / self.eigenvalue.real


def _scale(layers) -> float:
    # the global state carries T/G_ref, S/G_ref; inside layer j the stresses are scaled by |G_j|
    # instead, so that A_j h_j is O(k h_j, omega h_j / c_j) and exp needs few squarings
    return max(abs(layer.G) for layer in layers)


def _system(layer: Layer, k: float, lam, plane: str, g_ref: float, imag_share: float = 1.0) -> np.ndarray:
    """A(lambda) of one layer, shape lam.shape + (4, 4), for the state (U, W, T/g_ref, S/g_ref)."""
    G = complex(layer.G).real + 1j * imag_share * complex(layer.G).imag
    real = G.imag == 0 and np.isrealobj(lam)
    if real:                      # elastic scans: real arithmetic, 4x cheaper products
        G = G.real
    lam = np.asarray(lam, dtype=float if real else complex)
    la = Layer(layer.thickness, G, layer.nu, layer.density).lame(plane)
    c = la + 2.0 * G
    rw = layer.density * lam
    A = np.zeros(lam.shape + (4, 4), dtype=float if real else complex)
    A[..., 0, 1] = -k
    A[..., 0, 2] = g_ref / G
    A[..., 1, 0] = la * k / c
    A[..., 1, 3] = g_ref / c
    A[..., 2, 0] = (4.0 * G * (la + G) / c * k**2 - rw) / g_ref
    A[..., 2, 3] = -la * k / c
    A[..., 3, 1] = -rw / g_ref
    A[..., 3, 2] = k
    return A


def _expm(A: np.ndarray) -> np.ndarray:
    """exp(A) of a stack of small matrices (..., m, m): scaling and squaring with an 18-term Taylor
    series (truncation < 1e-20 at the scaled norm <= 1/2); vectorised over the stack, where
    scipy.linalg.expm costs milliseconds per 4x4 matrix."""
    norm = np.abs(A).sum(axis=-2).max(axis=-1).max(initial=0.0)
    s = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    X = A / 2.0**s
    E = np.broadcast_to(np.eye(A.shape[-1], dtype=A.dtype), A.shape).copy()
    term = E.copy()
    for j in range(1, 19):
        term = term @ X / j
        E += term
    for _ in range(s):
        E = E @ E
    return E


def transfer_matrix(layers, k: float, lam, plane: str = "stress", imag_share: float = 1.0,
                    g_ref: float | None = None) -> np.ndarray:
    """P(lambda) = prod expm(A_j h_j) from the bottom surface to the top one, for the scaled state
    (U, W, T/G_ref, S/G_ref), G_ref = max |G_j| (``g_ref``: another scale, e.g. that of a whole
    stack of which ``layers`` is a part); ``lam`` scalar or array of omega^2 (rad^2/s^2)."""
    lam = np.asarray(lam)
    g_ref = _scale(layers) if g_ref is None else g_ref
    P = None
    for layer in layers:
        g = abs(layer.G)
        step = _expm(_system(layer, k, lam, plane, g, imag_share) * layer.thickness)
        d = np.array([1.0, 1.0, g / g_ref, g / g_ref])
        step = step * d[:, None] / d[None, :]           # back to the global scaling: D E D^-1
        P = step if P is None else step @ P
    return P


# the bivectors e_i ^ e_j (i < j) of the state (U, W, T, S), and the map A -> A^[2] as a tensor
_PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))
_COMPOUND = np.zeros((6, 6, 4, 4))
for _I, (_i, _j) in enumerate(_PAIRS):
    for _J, (_k, _l) in enumerate(_PAIRS):
        _COMPOUND[_I, _J, _i, _k] += _j == _l
        _COMPOUND[_I, _J, _i, _l] -= _j == _k
        _COMPOUND[_I, _J, _j, _l] += _i == _k
        _COMPOUND[_I, _J, _j, _k] -= _i == _l


def additive_compound(A: np.ndarray) -> np.ndarray:
    """A^[2] of a stack of 4 x 4 matrices (..., 4, 4) -> (..., 6, 6), on the bivector basis
    e_i ^ e_j, (i, j) in (01, 02, 03, 12, 13, 23): (A^[2])_(ij),(kl) = A_ik d_jl - A_il d_jk +
    A_jl d_ik - A_jk d_il, the derivative of Y = y1 ^ y2 when y' = A y. exp(A^[2]) is the second
    compound of exp(A): its (ij),(kl) entry the minor ``det(expm(A)[[i, j]][:, [k, l]])``.

    Example: ``additive_compound(np.eye(4))`` -> 2 * np.eye(6)."""
    return np.einsum("IJab,...ab->...IJ", _COMPOUND, A)


def boundary_bivector(layers, k: float, lam, plane: str = "stress", imag_share: float = 1.0,
                      g_ref: float | None = None, start: np.ndarray | None = None) -> np.ndarray:
    """Y(top) = P^(2) (e_U ^ e_W): the 2 x 2 minors of P[:, 0:2] (rows paired as ``_PAIRS``), shape
    lam.shape + (6,), propagated layer by layer with exp(A_j^[2] h_j) (module docstring) for the
    scaled state (U, W, T/G_ref, S/G_ref); its last component is D(lambda) for k > 0. ``start``:
    the bivector at the bottom of ``layers`` (default e_U ^ e_W, the free bottom surface), so that
    a stack can be propagated in parts; ``g_ref`` as in ``transfer_matrix``."""
    lam = np.asarray(lam)
    g_ref = _scale(layers) if g_ref is None else g_ref
    Y = None if start is None else np.asarray(start)
    for layer in layers:
        g = abs(layer.G)
        step = _expm(additive_compound(_system(layer, k, lam, plane, g, imag_share) * layer.thickness))
        d = np.array([1.0, 1.0, g / g_ref, g / g_ref])
        d2 = np.array([d[i] * d[j] for i, j in _PAIRS])
        step = step * d2[:, None] / d2[None, :]          # the compound of D E D^-1
        Y = step[..., :, 0] if Y is None else np.einsum("...IJ,...J->...I", step, Y)
    return Y


def boundary_determinant(layers, k: float, lam, plane: str = "stress", imag_share: float = 1.0):
    """D(lambda): det P[2:4, 0:2] (k > 0, from the propagated minors ``boundary_bivector``) or
    P[2, 0] (k = 0, thickness-shear); zero at the natural frequencies lambda = omega^2."""
    if k == 0:
        return transfer_matrix(layers, k, lam, plane, imag_share)[..., 2, 0]
    return boundary_bivector(layers, k, lam, plane, imag_share)[..., 5]


def _real_roots(layers, k, plane, omega_max, n_scan, refine=True):
    """Elastic roots omega (rad/s) of one wavenumber below omega_max: sign changes of D(omega^2) on
    n_scan samples, refined together by the Illinois (regula falsi) method to ~1e-15 relative."""
    omega = np.linspace(0.0, omega_max, n_scan + 1)[1:]
    D = boundary_determinant(layers, k, omega**2, plane, imag_share=0.0)
    i = np.flatnonzero(np.sign(D[:-1]) * np.sign(D[1:]) < 0)
    if not refine or i.size == 0:
        return omega[i]
    a, b, fa, fb = omega[i], omega[i + 1], D[i], D[i + 1]
    side = np.zeros(i.size)
    for _ in range(100):           # every bracket at once: one stacked determinant per iteration
        c = (a * fb - b * fa) / (fb - fa)
        fc = boundary_determinant(layers, k, c * c, plane, imag_share=0.0)
        left = np.sign(fc) == np.sign(fa)
        # Illinois: halve the stale end's value when the same side is kept twice
        fb = np.where(left & (side > 0), fb / 2, fb)
        fa = np.where(~left & (side < 0), fa / 2, fa)
        a, fa = np.where(left, c, a), np.where(left, fc, fa)
        b, fb = np.where(left, b, c), np.where(left, fb, fc)
        side = np.where(left, 1.0, -1.0)
        if np.all((b - a <= 4e-15 * b) | (fc == 0)):
            break
    return c        # the last regula-falsi point: superlinear, while one end of a bracket may stall


def _secant(f, x0: np.ndarray, rtol: float = 1e-12, maxiter: int = 60) -> np.ndarray:
    """Roots of an analytic (vectorised) f near the complex x0, by the secant method on all of them
    at once; stops when every step is below rtol |x| (or, stalled by round-off, below 1e-8 |x|)."""
    x0 = np.asarray(x0, dtype=complex)
    x1 = x0 * (1 + 1e-6)
    f0, f1 = f(x0), f(x1)
    step = np.full(x0.shape, np.inf)
    for _ in range(maxiter):
        moving = (f1 != f0) & (step > rtol * np.abs(x1))
        if not moving.any():
            break
        x2 = np.where(moving, x1 - f1 * (x1 - x0) / np.where(moving, f1 - f0, 1.0), x1)
        step = np.where(moving, np.abs(x2 - x1), step)
        x0, f0, x1 = x1, f1, x2
        f1 = f(x2)
    bad = step > 1e-8 * np.abs(x1)
    if bad.any():
        j = int(np.flatnonzero(bad)[0])
        raise RuntimeError(f"strip_modes: the root near lambda = {x1[j]:.6g} did not converge (last step {step[j]:.3g})")
    return x1


def _tangent(layers, k, plane, lam, share, h=1e-6):
    """d lambda / d share along the roots lam of D(lambda, share) (implicit function theorem,
    -D_share / D_lambda, both by forward differences of relative step h)."""
    D0 = boundary_determinant(layers, k, np.concatenate([lam, lam * (1 + h)]), plane, share)
    Ds = (boundary_determinant(layers, k, lam, plane, share + h) - D0[: lam.size]) / h
    Dl = (D0[lam.size:] - D0[: lam.size]) / (lam * h)
    return -Ds / Dl


def _continue_complex(layers, k, plane, lam0, steps):
    """Follow roots lam0 (array) of one wavenumber from the elastic layers (imag_share 0) to the
    complex ones (imag_share 1): at least ``steps`` steps, each a tangent predictor and a stacked
    secant corrector. A step is kept when every corrector moved its root by less than a third of
    the predicted move (plus 1e-9 |lambda|) and a quarter of the distance to the nearest other
    root: else it is halved (a dense spectrum of core modes, 4 % apart where eta_c moves them by
    4 % a step, made fixed steps land on a neighbour's root)."""
    lam = np.asarray(lam0, dtype=complex)
    share, ds = 0.0, 1.0 / steps
    while share < 1.0:
        ds = min(ds, 1.0 - share)
        guess = lam + ds * _tangent(layers, k, plane, lam, share)
        f = lambda x: boundary_determinant(layers, k, x, plane, share + ds)  # noqa: E731
        try:
            new = _secant(f, guess)
        except RuntimeError:
            new = None
        if new is not None:
            gap = np.abs(guess[:, None] - guess[None, :]) + np.diag(np.full(lam.size, np.inf))
            moved = np.abs(new - guess)
            if np.all((moved <= np.abs(guess - lam) / 3 + 1e-9 * np.abs(lam)) & (moved <= gap.min(axis=1) / 4)):
                share, lam = share + ds, new
                ds = min(2 * ds, 1.0 / steps)
                continue
        ds /= 2
        if ds < 1e-3 / steps:
            if new is None:
                new = _secant(f, guess)        # raises with the root that did not converge
            j = int(np.argmax(np.abs(new - guess)))
            raise RuntimeError(f"strip_modes: the continuation of the root near lambda = {lam[j]:.6g} to the complex "
                               f"moduli stalled at share {share:.4g} of their imaginary parts")
    return lam


def strip_modes(layers, length: float, plane: str = "stress", *, n_modes: int | None = None,
                f_max: float | None = None, n_scan: int = 1500, steps: int = 8,
                wavenumbers=None) -> list[StripMode]:
    """Natural modes of the simply supported layered strip (module docstring), sorted by frequency.

    ``layers`` bottom first (``Layer``); ``length`` L (m); ``plane`` "stress" or "strain"; either
    ``n_modes`` (the lowest ones over every wavenumber, rigid axial translation left out) or
    ``f_max`` (Hz, every mode below it). ``n_scan`` frequency samples per wavenumber bracket the
    elastic roots (a root pair closer than the sample spacing would be missed: raise it for
    strongly veering branches); ``steps`` continuation steps (at least) from the elastic to the complex moduli;
    ``wavenumbers`` (with ``f_max``): only the modes of these n (k = n pi/L), e.g. ``range(1, 5)``
    for flexural modes 1-4 (the roots of one n are found and continued together, apart from the
    other n: the modes of an n do not depend on which others are asked).

    Example: ``strip_modes([Layer.from_E(0.01, E=70e9, nu=0.3, density=2700)], 1.0, n_modes=2)``:
    flexural n = 1 and n = 2 of a thin aluminium strip (Euler–Bernoulli within (k h)^2).
    """
    if (n_modes is None) == (f_max is None):
        raise ValueError("give n_modes or f_max (not both)")
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {', '.join(PLANES)} (got {plane!r})")
    if wavenumbers is not None and f_max is None:
        raise ValueError("wavenumbers needs f_max (n_modes counts the modes of every n)")
    complex_layers = any(np.imag(layer.G) != 0 for layer in layers)
    if f_max is None:
        omega_max = _first_omegas(layers, length, plane, n_modes)
    else:
        omega_max = 2 * math.pi * f_max
    found = []
    for n in (itertools.count() if wavenumbers is None else sorted({int(n) for n in wavenumbers})):
        k = n * math.pi / length
        roots = _real_roots(layers, k, plane, omega_max, n_scan)
        if roots.size == 0 and n > 0 and wavenumbers is None:
            break
        for branch, omega in enumerate(roots):
            found.append((n, branch, omega))
    found.sort(key=lambda t: t[2])
    if n_modes is not None:
        found = found[:n_modes]
    modes = []
    for n in sorted({m[0] for m in found}):
        mine = [m for m in found if m[0] == n]
        lam = np.array([m[2] for m in mine]) ** 2
        if complex_layers:
            lam = _continue_complex(layers, n * math.pi / length, plane, lam, steps)
        modes += [StripMode(n, m[1], complex(v)) for m, v in zip(mine, lam)]
    return sorted(modes, key=lambda m: m.eigenvalue.real)


def _first_omegas(layers, length, plane, n_modes):
    """An omega_max (rad/s) with at least n_modes elastic roots below it (doubling search)."""
    h = sum(layer.thickness for layer in layers)
    rho = sum(layer.density * layer.thickness for layer in layers) / h
    G = min(abs(layer.G) for layer in layers)
    omega = math.pi / length * math.sqrt(G / rho) * 0.5        # below the lowest shear-wave mode
    for _ in range(60):
        count = 0
        n = 0
        while True:
            r = _real_roots(layers, n * math.pi / length, plane, omega, 400, refine=False)
            if r.size == 0 and n > 0:
                break
            count += r.size
            n += 1
        if count >= n_modes + 1:       # one spare: the scan at 400 samples may miss a close pair
            return omega
        omega *= 2.0
    raise ValueError(f"n_modes = {n_modes}: no frequency range holds that many modes")


def strip_response(layers, length: float, width: float, f_hz, x_force: float, x_out, z_out: float,
                   plane: str = "stress", n_terms: int = 400) -> np.ndarray:
    """Exact steady response of the simply supported strip to a unit transverse force (1 N, +z)
    on its top surface at ``x_force``: the receptance w(x_out, z_out)/F (m/N), shape (n_f, n_x),
    complex moduli allowed (the forced problem needs no root finding).

    The force per unit width, (1/b) delta(x - x_F), is the sine series
    sum_n q_n sin(k_n x), q_n = 2 sin(k_n x_F)/(b L), k_n = n pi/L (n = 1..n_terms). For each n and
    omega the state at the bottom is U0 e_U + W0 e_W (traction-free), and the solutions a, b started
    with e_U, e_W must meet T = 0, S = q_n at the top (sigma_zz carries the load). By Cramer's rule,
    with Y = a ^ b (the bivector of ``boundary_bivector``, Y_ij = a_i b_j - a_j b_i) and Q the
    transfer matrix from z_out to the top,

        W(z_out) = q_n (Q y_v)_T / Y_TS(top),   y_v = (Y_UW, 0, -Y_WT, -Y_WS)(z_out)

    (y_v = b_W a - a_W b, the bottom solution with no W at z_out; Y_TS(top) = D). Y is propagated
    as minors, not formed from the 4 x 4 product, whose 2 x 2 solve loses the digits that D's minors
    cancel (~ exp(2 k h) eps relative: the response of a thick soft core's high terms).

    Example: ``strip_response([al, core, al], 0.2, 0.01, [40.0], 0.1, [0.1], 11e-3)``."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    x_out = np.atleast_1d(np.asarray(x_out, dtype=float))
    lam = (2.0 * math.pi * f) ** 2 + 0j
    z = np.cumsum([0.0] + [la.thickness for la in layers])
    if not 0.0 <= z_out <= z[-1]:
        raise ValueError(f"z_out must lie in [0, {z[-1]}] m (got {z_out})")
    below, above = _split(layers, z_out)
    H = np.zeros((f.size, x_out.size), dtype=complex)
    for n in range(1, n_terms + 1):
        k = n * math.pi / length
        q = 2.0 * math.sin(k * x_force) / (width * length)
        H += q * response_term(below, above, k, lam, plane)[:, None] * np.sin(k * x_out)[None, :]
    return H


def response_term(below, above, k: float, lam, plane: str = "stress") -> np.ndarray:
    """W at the cut between the stacks ``below`` and ``above`` (bottom first) per unit top load
    S = 1 Pa sin(k x), traction-free bottom, T = 0 at the top: q_n = 1 of ``strip_response``'s
    Cramer's rule (its docstring), shape lam.shape (m/Pa), complex ``lam`` = omega^2 allowed.

    Example: ``response_term([al, core], [al], 10 * np.pi / 0.2, np.array([1e6 + 0j]))``."""
    layers = list(below) + list(above)
    g_ref = _scale(layers)
    lam = np.atleast_1d(np.asarray(lam, dtype=complex))
    start = np.zeros(lam.shape + (6,), dtype=complex)
    start[..., 0] = 1.0                                                             # e_U ^ e_W
    Y = boundary_bivector(below, k, lam, plane, g_ref=g_ref, start=start)          # at the cut
    y_v = np.stack([Y[..., 0], np.zeros(lam.shape), -Y[..., 3], -Y[..., 4]], axis=-1)
    D = boundary_bivector(above, k, lam, plane, g_ref=g_ref, start=Y)[..., 5]
    row_T = transfer_matrix(above, k, lam, plane, g_ref=g_ref)[..., 2, :] if above else np.eye(4)[2]
    return np.einsum("...j,...j->...", row_T, y_v) / (D * g_ref)                   # S scaled by G_ref


def _split(layers, z: float) -> tuple[list, list]:
    """The stack cut at height ``z`` (m from the bottom): (layers below, layers above)."""
    below, above, bottom = [], [], 0.0
    for layer in layers:
        top = bottom + layer.thickness
        if top <= z:
            below.append(layer)
        elif bottom >= z:
            above.append(layer)
        else:
            below.append(dataclasses.replace(layer, thickness=z - bottom))
            above.append(dataclasses.replace(layer, thickness=top - z))
        bottom = top
    return below, above
