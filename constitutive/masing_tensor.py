"""The Masing/Iwan law in tensor form (docs/theory-law.md, Sec. 12): parallel Jenkins elements with a
von Mises cap, each integrated exactly over a straight deviatoric strain increment, and the
elastic branch G_E(A) with A the largest equivalent strain so far.

Element j of ``MasingLaw`` (spring k_j, slip strain gamma_j) becomes a deviatoric stress
s_j = 2 k_j (e - e_p,j) (symmetric traceless tensors; e the strain deviator) with the cap

    tau_eq(s_j) = sqrt(s_j : s_j / 2) <= c_j = k_j gamma_j     (|s_j| = sqrt(s_j : s_j) <= R_j = sqrt(2) c_j)

and associated perfectly plastic flow (e_p,j grows along s_j while |s_j| = R_j). In simple shear
(e_xz = gamma/2 the only component, s_j,xz = tau_j) it is the 1D element: tau_j = k_j (gamma - p_j),
|tau_j| <= k_j gamma_j, p_j = 2 e_p,j,xz, and its dissipation s_j : de_p,j = k_j gamma_j |dp_j|.

Exact update over a straight increment de (de/dt constant, t in [0, 1]; E = 2 k_j de,
eps = |E|): elastic, s = s0 + t E, up to the outward crossing t* of |s| = R (the larger root of
|s0 + t E|^2 = R^2; t* >= 1: elastic throughout); on the cap the stress turns towards E,
ds/dt = E - (n : E) n with n = s/R, so with cos theta = n : E/eps the half-angle
T = tan(theta/2) decays as T = T* exp(-u), u = (eps/R)(t - t*), and with U = eps (1 - t*)/R,
g = n* - cos theta* E/eps (the part of n* normal to E, |g| = sin theta*), T*^2 = g : g/(1 + cos theta*)^2:

    s1     = R [cos theta1 E/eps + e^-U (1 + T*^2)/(1 + T1^2) g],   cos theta1 = (1 - T1^2)/(1 + T1^2),   T1 = T* e^-U
    s_mean = t* s0 + t*^2 E/2 + (R^2/eps) [C E/eps + 2 A g]
    C = int_0^U cos theta du = U - ln[(1 + T*^2)/(1 + T1^2)],
    A = (arctan T* - arctan T1)/sin theta*  (= H(z^2) (1 - e^-U)(1 + T*^2)/(2 (1 + T*^2 e^-U)),
        z = T* (1 - e^-U)/(1 + T*^2 e^-U), H(q) = arctan(sqrt q)/sqrt q)

everything a function of T*^2 (smooth at T* = 0, the proportional and simple-shear case, where
s1 = R E/eps and s_mean = t* s0 + t*^2 E/2 + R (1 - t*) E/eps: the 1D element's clip). Free energy
psi_j = s_j : s_j/(4 k_j); dissipation D_j = R_j int |de_p| = (R_j^2/2 k_j) C >= 0 on the cap.

Elastic branch (``MasingLaw.G_E``, ``gamma_E``): s_E = 2 G_E(A) e, G_E(A) = G_E/(1 + A/gamma_E),
A = max over the path of gamma_eq = sqrt(2 e : e) (|gamma| in simple shear: the 1D law's A). Along a
straight increment gamma_eq(t) is convex, so A grows only on a final part t in [t_A, 1] where
gamma_eq(t) = A(t) (t_A the crossing of gamma_eq = A0); there, with e = e_perp + (t + t0) de
(e_perp normal to de) and b = sqrt(2 de : de),

    s_E,mean = 2 G_E(A0) (t_A e0 + t_A^2 de/2) + 2 G_E [e_perp I0 + de I1],
    I1 = (gamma_E/b)^2 [phi(x1) - phi(x_A)],  phi(x) = x - ln(1 + x),  x = gamma_eq/gamma_E,
    I0 = int_{t_A}^1 dt/(1 + gamma_eq(t)/gamma_E)   (8-point Gauss-Legendre)

I1 in closed form carries all the work (e_perp : de = 0): s_E,mean : de = Delta psi_E + D_E
exactly, psi_E = G_E(A) e : e, D_E = (G_E gamma_E^2/2)[h(x1) - h(x0)] (``constitutive.masing``);
only the part of the mean normal to de (which does no work) is a quadrature (its error at a
straight increment is below 1e-12 of the branch's stress at the test's step sizes).

The point's deviatoric stress is s = sum_j s_j + s_E; D = s_mean : de - Delta psi over the
increment (>= 0 to round-off), so that the energy-consistent scheme's work is Delta psi + D at
every point. Tangents: the exact derivatives d s1/d de and d s_mean/d de (4 x 4 over the stored
components (xx, yy, zz, xz), d s = T d(de) for a deviatoric d(de); not symmetric on the cap) by
complex-step differentiation of the same formulas along three traceless directions (exact to
round-off: no differences taken); at a zero
increment the elastic tangents (2 k_j I at the end, k_j I for the mean, the convention of
``constitutive.continuum``).

Components are stored as (xx, yy, zz, xz) tensor components (``constitutive.continuum.contract``).
The internal variables of a point are the n_elements element stresses (4 each, Pa) and, with a
memory branch (finite gamma_E), A as the last entry.

Example::

    law = MasingLaw(G_max=4e7, gamma_r=1e-4)
    z = tensor_initial_state(law, 1)
    step = tensor_increment(law, z, np.zeros((1, 4)), np.array([[0, 0, 0, 0.5e-4]]))
    step.s1[0, 3]              # the 1D stress after gamma = 1e-4 from the virgin state
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

__all__ = ["IwanTensorIncrement", "tensor_initial_state", "tensor_increment", "tensor_free_energy",
           "tensor_n_internal"]

# 8-point Gauss-Legendre on [0, 1] (the memory branch's normal part I0)
_GX, _GW = np.polynomial.legendre.leggauss(8)
_GX, _GW = 0.5 * (_GX + 1.0), 0.5 * _GW
# the complex step, relative to |de| (derivatives exact to round-off; h^2 far below an ulp)
_CSTEP = 1e-20
# the steps go along a basis b_d of the traceless tensors (de is a deviator: 3 directions, not 4);
# x = sum_d (Q x)_d b_d for traceless x, so the 4 x 4 tangent is T = J Q with J[:, d] = ds/db_d
_BASIS = np.array([[1.0, 0.0, -1.0, 0.0], [0.0, 1.0, -1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
_Q = np.array([[2 / 3, -1 / 3, -1 / 3, 0.0], [-1 / 3, 2 / 3, -1 / 3, 0.0], [0.0, 0.0, 0.0, 1.0]])


class IwanTensorIncrement(NamedTuple):
    """``tensor_increment``'s result: deviatoric stress ``s1`` at the end and ``s_mean`` over the
    increment (n, 4) (Pa), ``dissipation`` (n,) (J/m^3), ``mean_tangent`` and ``end_tangent``
    (n, 4, 4): d s_mean = T d(de), d s1 = T d(de) for a traceless d(de) (plain matrix product over
    the 4 stored components), ``z1`` the internal variables at the end, ``psi1`` the free energy at the end
    (J/m^3, deviatoric part)."""

    s1: np.ndarray
    s_mean: np.ndarray
    dissipation: np.ndarray
    mean_tangent: np.ndarray
    end_tangent: np.ndarray
    z1: np.ndarray
    psi1: np.ndarray


@numba.njit(cache=True, inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + 2.0 * a[3] * b[3]


# The complex step carries an infinitesimal imaginary part (h |de|, h = 1e-20): to first order in
# it every function is f(a + i b) = f(a) + i b f'(a), so the transcendental functions below are
# evaluated that way on real arguments (cheaper than complex ones, and math.log1p/expm1 exact).
@numba.njit(cache=True, inline="always")
def _c_sqrt(z):
    r = math.sqrt(z.real)
    return complex(r, z.imag / (2.0 * r)) if r > 0.0 else complex(0.0, 0.0)


@numba.njit(cache=True, inline="always")
def _c_exp(z):
    e = math.exp(z.real)
    return complex(e, z.imag * e)


@numba.njit(cache=True, inline="always")
def _c_log1p(z):
    """ln(1 + z)."""
    return complex(math.log1p(z.real), z.imag / (1.0 + z.real))


@numba.njit(cache=True, inline="always")
def _c_om(z):
    """1 - exp(-z)."""
    return complex(-math.expm1(-z.real), z.imag * math.exp(-z.real))


@numba.njit(cache=True, inline="always")
def _c_H(z):
    """H(q) = arctan(sqrt q)/sqrt q (q >= 0), by its series below q = 1e-3."""
    q = z.real
    if q < 1e-3:
        H = 1.0 - q * (1.0 / 3.0 - q * (1.0 / 5.0 - q * (1.0 / 7.0 - q * (1.0 / 9.0 - q * (1.0 / 11.0 - q / 13.0)))))
        dH = -1.0 / 3.0 + q * (2.0 / 5.0 - q * (3.0 / 7.0 - q * (4.0 / 9.0 - q * (5.0 / 11.0 - q * 6.0 / 13.0))))
    else:
        r = math.sqrt(q)
        at = math.atan(r)
        H = at / r
        dH = (r / (1.0 + q) - at) / (2.0 * r * q)
    return complex(H, z.imag * dH)


@numba.njit(cache=True, inline="always")
def _c_phi(z):
    """phi(x) = x - ln(1 + x) (x >= 0), by its series below x = 1e-3."""
    x = z.real
    if x < 1e-3:
        f = x * x * (0.5 - x * (1.0 / 3.0 - x * (0.25 - x * (0.2 - x / 6.0))))
    else:
        f = x - math.log1p(x)
    return complex(f, z.imag * x / (1.0 + x))


@numba.njit(cache=True)
def _crossing(ss, sE, EE, R2):
    """The t >= 0 where |s0 + t E|^2 = R^2 from outside-going (the larger root), from ss = s0 : s0,
    sE = s0 : E, EE = E : E (> 0), R2 = R^2; |s0| <= R up to round-off (0 when already outside)."""
    rem = R2 - ss
    disc = sE * sE + EE * rem
    if disc.real < 0.0:
        disc = 0.0 * disc
    root = _c_sqrt(disc + 0.0j)
    if sE.real >= 0.0:
        den = sE + root
        if den.real <= 0.0:
            return 0.0 * den
        t = rem / den
    else:
        t = (root - sE) / EE
    if t.real < 0.0:
        return 0.0 * t
    return t


@numba.njit(cache=True)
def _plastic(s0, E, R, t, s1, m, g):
    """The element from s0 (complex (4,)) along E = 2 k de over t in [0, 1], crossing the cap
    |s| = R at t (< 1): adds s1 and s_mean (module docstring) to ``s1`` and ``m`` (complex (4,));
    ``g`` a complex (4,) work array."""
    eps = _c_sqrt(_dot(E, E))
    sE = _dot(s0, E) + t * _dot(E, E)        # s* : E
    c = sE / (R * eps)
    for k in range(4):
        g[k] = (s0[k] + t * E[k]) / R - c * E[k] / eps
    T2 = _dot(g, g) / ((1.0 + c) * (1.0 + c))
    U = eps * (1.0 - t) / R
    eU = _c_exp(-U)
    om = _c_om(U)
    T12 = T2 * eU * eU
    cos1 = (1.0 - T12) / (1.0 + T12)
    ratio = eU * (1.0 + T2) / (1.0 + T12)
    C = U - _c_log1p(T2 * om * (1.0 + eU) / (1.0 + T12))
    den = 1.0 + T2 * eU
    A = _c_H(T2 * om * om / (den * den)) * om * (1.0 + T2) / (2.0 * den)
    f = R * R / eps
    for k in range(4):
        s1[k] += R * (cos1 * E[k] / eps + ratio * g[k])
        m[k] += t * s0[k] + 0.5 * t * t * E[k] + f * (C * E[k] / eps + 2.0 * A * g[k])


@numba.njit(cache=True)
def _branch(G_E, gamma_E, memory, A0, e0, de, s1, m):
    """The elastic branch from the deviator e0 along de (complex (4,)): adds 2 G_E(A) e at the end
    and its mean (module docstring) to ``s1``, ``m``; returns A1."""
    if not memory:
        for k in range(4):
            s1[k] += 2.0 * G_E * (e0[k] + de[k])
            m[k] += 2.0 * G_E * (e0[k] + 0.5 * de[k])
        return A0 + 0.0j
    e1 = np.empty(4, dtype=np.complex128)
    for k in range(4):
        e1[k] = e0[k] + de[k]
    g1 = _c_sqrt(2.0 * _dot(e1, e1))
    G0 = G_E / (1.0 + A0 / gamma_E)
    dd = _dot(de, de)
    if g1.real <= A0 or dd.real == 0.0:
        for k in range(4):
            s1[k] += 2.0 * G0 * e1[k]
            m[k] += 2.0 * G0 * (e0[k] + 0.5 * de[k])
        return A0 + 0.0j
    tA = _crossing(_dot(e0, e0), _dot(e0, de), dd, 0.5 * A0 * A0)
    t0 = _dot(e0, de) / dd
    b2 = 2.0 * dd
    I1 = gamma_E * gamma_E / b2 * (_c_phi(g1 / gamma_E) - _c_phi(A0 / gamma_E + 0.0j))
    I0 = 0.0j
    et = np.empty(4, dtype=np.complex128)
    for i in range(_GX.size):
        t = tA + (1.0 - tA) * _GX[i]
        for k in range(4):
            et[k] = e0[k] + t * de[k]
        I0 += _GW[i] / (1.0 + _c_sqrt(2.0 * _dot(et, et)) / gamma_E)
    I0 *= 1.0 - tA
    G1 = G_E / (1.0 + g1 / gamma_E)
    for k in range(4):
        s1[k] += 2.0 * G1 * e1[k]
        m[k] += 2.0 * G0 * (tA * e0[k] + 0.5 * tA * tA * de[k]) + 2.0 * G_E * ((e0[k] - t0 * de[k]) * I0 + de[k] * I1)
    return g1


@numba.njit(cache=True)
def _points(k, R, G_E, gamma_E, memory, z0, e0, de, z1, s1, sm, Tm, Te, psi1, D):
    """Every point q: the elements from z0[q] and the branch from e0[q] along de[q] (module docstring)."""
    n_el = k.size
    ce0 = np.empty(4, dtype=np.complex128)
    cde = np.empty(4, dtype=np.complex128)
    cs0 = np.empty(4, dtype=np.complex128)
    cE = np.empty(4, dtype=np.complex128)
    ss1 = np.empty(4, dtype=np.complex128)
    mm = np.empty(4, dtype=np.complex128)
    work_g = np.empty(4, dtype=np.complex128)
    S1 = np.empty((3, 4), dtype=np.complex128)     # S1[d]: s1 with the complex step along b_d
    SM = np.empty((3, 4), dtype=np.complex128)
    for q in range(de.shape[0]):
        dd = _dot(de[q], de[q])
        h = _CSTEP * math.sqrt(dd)
        S1[:, :] = 0.0
        SM[:, :] = 0.0
        Gel = 0.0                                  # elastic elements: tangent 2 sum k (end), sum k (mean)
        psi0, p1 = 0.0, 0.0
        for j in range(n_el):
            s0 = z0[q, 4 * j:4 * j + 4]
            if k[j] <= 0.0:            # an element without stiffness (clipped at the backbone's end) carries nothing
                z1[q, 4 * j:4 * j + 4] = 0.0
                continue
            psi0 += _dot(s0, s0) / (4.0 * k[j])
            t = 2.0
            if dd > 0.0:
                E2 = 4.0 * k[j] * k[j] * dd
                t = _crossing(_dot(s0, s0), 2.0 * k[j] * _dot(s0, de[q]), E2, R[j] * R[j]).real
            if t >= 1.0:
                for c in range(4):
                    v = s0[c] + 2.0 * k[j] * de[q, c]
                    z1[q, 4 * j + c] = v
                    for d in range(3):
                        S1[d, c] += v
                        SM[d, c] += s0[c] + k[j] * de[q, c]
                Gel += k[j]
                p1 += (_dot(s0, s0) + 4.0 * k[j] * _dot(s0, de[q]) + 4.0 * k[j] * k[j] * dd) / (4.0 * k[j])
                continue
            for d in range(3):
                for c in range(4):
                    cs0[c] = s0[c]
                    cE[c] = 2.0 * k[j] * (de[q, c] + 1j * h * _BASIS[d, c])
                ss1[:] = 0.0
                mm[:] = 0.0
                tc = _crossing(_dot(cs0, cs0), _dot(cs0, cE), _dot(cE, cE), R[j] * R[j])
                _plastic(cs0, cE, R[j], tc, ss1, mm, work_g)
                for c in range(4):
                    S1[d, c] += ss1[c]
                    SM[d, c] += mm[c]
                if d == 0:
                    for c in range(4):
                        z1[q, 4 * j + c] = ss1[c].real
                    p1 += _dot(ss1, ss1).real / (4.0 * k[j])
        # the elastic branch
        A0 = z0[q, 4 * n_el] if memory else 0.0
        GA0 = G_E / (1.0 + A0 / gamma_E) if memory else G_E
        psi0 += GA0 * _dot(e0[q], e0[q])
        A1 = A0
        for d in range(3):
            for c in range(4):
                ce0[c] = e0[q, c]
                cde[c] = de[q, c] + (1j * h * _BASIS[d, c] if dd > 0.0 else 0.0)
            ss1[:] = 0.0
            mm[:] = 0.0
            Ac = _branch(G_E, gamma_E, memory, A0, ce0, cde, ss1, mm)
            for c in range(4):
                S1[d, c] += ss1[c]
                SM[d, c] += mm[c]
            if d == 0:
                A1 = Ac.real
        if memory:
            z1[q, 4 * n_el] = A1
        GA1 = G_E / (1.0 + A1 / gamma_E) if memory else G_E
        e1 = np.empty(4)
        for c in range(4):
            e1[c] = e0[q, c] + de[q, c]
        p1 += GA1 * _dot(e1, e1)
        work = 0.0
        for c in range(4):
            s1[q, c] = S1[0, c].real
            sm[q, c] = SM[0, c].real
            work += (2.0 if c == 3 else 1.0) * sm[q, c] * de[q, c]
        for c in range(4):
            for x in range(4):
                te, tm = 0.0, 0.0
                if dd > 0.0:
                    for d in range(3):
                        te += S1[d, c].imag * _Q[d, x]
                        tm += SM[d, c].imag * _Q[d, x]
                    te, tm = te / h, tm / h
                Te[q, c, x] = te
                Tm[q, c, x] = tm
            if dd > 0.0:
                Te[q, c, c] += 2.0 * Gel
                Tm[q, c, c] += Gel
            else:              # a zero increment: the elastic tangents of every element and the branch
                Te[q, c, c] += 2.0 * (k.sum() + GA0)
                Tm[q, c, c] += k.sum() + GA0
        psi1[q] = p1
        D[q] = work - (p1 - psi0)


def tensor_n_internal(law) -> int:
    """Internal variables per point of the tensor form of ``law`` (a ``MasingLaw``): 4 per Jenkins
    element and A with a memory branch. Example: ``tensor_n_internal(MasingLaw(4e7, 1e-4))`` -> 868."""
    return 4 * law.n_elements + int(law._memory)


def tensor_initial_state(law, n: int) -> np.ndarray:
    """The virgin internal variables (n, ``tensor_n_internal(law)``) of n points: zeros."""
    return np.zeros((int(n), tensor_n_internal(law)))


def _element_arrays(law):
    k = np.ascontiguousarray(law._k, dtype=float)
    return k, math.sqrt(2.0) * k * law._gy


def tensor_increment(law, z0: np.ndarray, e0: np.ndarray, de: np.ndarray) -> IwanTensorIncrement:
    """The tensor Iwan law of ``law`` (a ``constitutive.masing.MasingLaw``) at n points from the
    internal variables ``z0`` (n, n_internal) and the committed strain deviator ``e0`` (n, 4)
    along the straight deviatoric increment ``de`` (n, 4) (module docstring for the equations).
    Returns an ``IwanTensorIncrement``. Example: module docstring."""
    z0 = np.ascontiguousarray(z0, dtype=float)
    e0 = np.ascontiguousarray(np.broadcast_to(e0, np.shape(de)), dtype=float)
    de = np.ascontiguousarray(de, dtype=float)
    n = de.shape[0]
    k, R = _element_arrays(law)
    gamma_E = law.gamma_E if law._memory else 1.0
    z1 = np.empty_like(z0)
    s1, sm = np.empty((n, 4)), np.empty((n, 4))
    Tm, Te = np.empty((n, 4, 4)), np.empty((n, 4, 4))
    psi1, D = np.empty(n), np.empty(n)
    _points(k, R, float(law.G_E), float(gamma_E), bool(law._memory), z0, e0, de, z1, s1, sm, Tm, Te, psi1, D)
    return IwanTensorIncrement(s1, sm, D, Tm, Te, z1, psi1)


def tensor_free_energy(law, z: np.ndarray, e: np.ndarray) -> np.ndarray:
    """psi = sum_j s_j : s_j/(4 k_j) + G_E(A) e : e (J/m^3) of n points with internal variables
    ``z`` (n, n_internal) and strain deviator ``e`` (n, 4)."""
    z = np.asarray(z, dtype=float)
    e = np.asarray(e, dtype=float)
    k = np.asarray(law._k, dtype=float)
    s = z[:, :4 * k.size].reshape(z.shape[0], k.size, 4)
    ss = s[..., 0] ** 2 + s[..., 1] ** 2 + s[..., 2] ** 2 + 2.0 * s[..., 3] ** 2
    ee = e[:, 0] ** 2 + e[:, 1] ** 2 + e[:, 2] ** 2 + 2.0 * e[:, 3] ** 2
    G = law.G_E / (1.0 + z[:, -1] / law.gamma_E) if law._memory else law.G_E
    inv = np.divide(1.0, 4.0 * k, out=np.zeros_like(k), where=k > 0.0)
    return ss @ inv + G * ee
