"""Grain material, particles and planar walls: validated plain-array containers (SI units).

Nothing here integrates anything; :class:`dem.Simulation` copies these arrays into its state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


@dataclass(frozen=True)
class Material:
    """Elastic–frictional grain material.

    E : Young's modulus E (Pa), > 0.   nu : Poisson ratio, in (-1, 0.5).
    rho : mass density (kg/m^3), > 0.  mu : inter-particle friction coefficient mu_p, >= 0.

    Derived: shear modulus G = E / (2 (1 + nu)); P-wave modulus M_p = E (1-nu) / ((1+nu)(1-2nu)).

    Example: ``steel = Material(E=210e9, nu=0.27, rho=7850.0, mu=0.15)``
    """

    E: float
    nu: float
    rho: float
    mu: float = 0.0

    def __post_init__(self):
        _positive("E", self.E)
        _positive("rho", self.rho)
        nu = float(self.nu)
        if not (-1.0 < nu < 0.5):
            raise ValueError(f"nu must be in (-1, 0.5), got {nu!r}")
        mu = float(self.mu)
        if not (math.isfinite(mu) and mu >= 0.0):
            raise ValueError(f"mu must be a finite number >= 0, got {mu!r}")

    @property
    def G(self) -> float:
        """Shear modulus G = E / (2 (1 + nu)) (Pa)."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def M_p(self) -> float:
        """P-wave modulus M_p = E (1 - nu) / ((1 + nu)(1 - 2 nu)) (Pa), :func:`dem.measure.p_wave_modulus`."""
        from dem.measure import p_wave_modulus

        return p_wave_modulus(self.E, self.nu)


def effective_moduli(E1: float, nu1: float, E2: float, nu2: float) -> tuple[float, float]:
    """Hertz–Mindlin effective moduli of two bodies (E = inf means rigid).

    E* = [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1,  G* = [2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2]^-1  (Pa).

    Example: ``effective_moduli(210e9, 0.27, 210e9, 0.27)  # (1.13e11, 2.38e10)``
    """
    inv_E = (1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2
    inv_G = 2.0 * (2.0 - nu1) * (1.0 + nu1) / E1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / E2
    return 1.0 / inv_E, 1.0 / inv_G


class Particles:
    """Spheres: positions x (N,3) m, radii r (N,) m, masses m (N,) kg, velocities v (N,3) m/s,
    angular velocities w (N,3) rad/s. Moment of inertia of a solid sphere I = (2/5) m r^2.

    Example: ``p = Particles.from_positions(x, r, Material(210e9, 0.27, 7850.0))``
    """

    def __init__(self, x, r, m, v=None, w=None, allow_overlap: bool = False):
        x = np.array(x, dtype=np.float64, order="C")
        if x.ndim != 2 or x.shape[1] != 3 or x.shape[0] < 1:
            raise ValueError(f"x must have shape (N, 3) with N >= 1, got {x.shape}")
        n = x.shape[0]
        r = np.array(r, dtype=np.float64).reshape(-1)
        m = np.array(m, dtype=np.float64).reshape(-1)
        if r.shape != (n,):
            raise ValueError(f"r must have shape ({n},), got {r.shape}")
        if m.shape != (n,):
            raise ValueError(f"m must have shape ({n},), got {m.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("x must be finite")
        if not np.all(np.isfinite(r) & (r > 0.0)):
            raise ValueError(f"r (radii) must be finite and > 0, got min {r.min()!r}")
        if not np.all(np.isfinite(m) & (m > 0.0)):
            raise ValueError(f"m (masses) must be finite and > 0, got min {m.min()!r}")
        self.x, self.r, self.m = x, r, m
        self.v = self._vector("v", v, n)
        self.w = self._vector("w", w, n)
        if not allow_overlap:
            overlap = max_initial_overlap(x, r)
            if overlap > 0.0:
                raise ValueError(
                    f"x: initial particles overlap (largest overlap {overlap:.3e} m); "
                    "overlap must be 0 (pass allow_overlap=True to accept it)"
                )

    @staticmethod
    def _vector(name, value, n):
        if value is None:
            return np.zeros((n, 3))
        value = np.array(value, dtype=np.float64, order="C")
        if value.shape != (n, 3) or not np.all(np.isfinite(value)):
            raise ValueError(f"{name} must be a finite array of shape ({n}, 3)")
        return value

    @classmethod
    def from_positions(cls, x, r, material: Material, v=None, w=None, allow_overlap: bool = False):
        """Spheres of `material`: m = rho (4/3) pi r^3 (kg)."""
        r_arr = np.array(r, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(r_arr) & (r_arr > 0.0)):
            raise ValueError("r (radii) must be finite and > 0")
        m = material.rho * 4.0 / 3.0 * np.pi * r_arr**3
        return cls(x, r_arr, m, v=v, w=w, allow_overlap=allow_overlap)

    @property
    def n(self) -> int:
        return self.x.shape[0]

    @property
    def I(self) -> np.ndarray:  # noqa: E743 - the paper's symbol
        """Moments of inertia I = (2/5) m r^2 (kg m^2)."""
        return 0.4 * self.m * self.r**2


def max_initial_overlap(x: np.ndarray, r: np.ndarray) -> float:
    """Largest overlap r_i + r_j - |x_j - x_i| over all pairs (m), 0 if none overlap."""
    from scipy.spatial import cKDTree

    if x.shape[0] < 2:
        return 0.0
    pairs = cKDTree(x).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return 0.0
    d = np.linalg.norm(x[pairs[:, 1]] - x[pairs[:, 0]], axis=1)
    return float(max(0.0, (r[pairs[:, 0]] + r[pairs[:, 1]] - d).max()))


class Walls:
    """Infinite planar walls with a prescribed rigid motion.

    Wall k at time t (tau = t - t0[k], t0 the time its motion was last set) is the plane through
    ``R(theta(tau)) (point - pivot) + pivot + velocity * tau`` with normal ``R(theta(tau)) normal``
    (unit, pointing towards the grains), where R(theta) rotates by theta(tau) = theta_m sin(omega tau)
    about the unit `axis` through `pivot` (the pivot moves with the wall). Units: m, m/s, rad, rad/s.
    mu: wall friction coefficient mu_w (default 0). E, nu: wall material (NaN: the grains' material;
    E = inf: rigid). Sphere–wall contact is Hertz–Mindlin with R* = r (sphere on a half-space).

    Example: ``walls = Walls.box([0, 0, 0], [0.01, 0.01, 0.01])``
    """

    def __init__(self, point, normal, velocity=None, pivot=None, axis=None, theta_m=None, omega=None,
                 mu=None, E=None, nu=None):
        point = np.array(point, dtype=np.float64, order="C").reshape(-1, 3)
        nw = point.shape[0]
        normal = np.array(normal, dtype=np.float64).reshape(-1, 3)
        if normal.shape != (nw, 3):
            raise ValueError(f"normal must have shape ({nw}, 3), got {normal.shape}")
        norm = np.linalg.norm(normal, axis=1)
        if not np.all(np.isfinite(norm) & (norm > 0)):
            raise ValueError("normal: every wall normal must be a finite non-zero vector")
        self.point = point
        self.normal = normal / norm[:, None]
        self.velocity = self._vec("velocity", velocity, nw, 0.0)
        self.pivot = self._vec("pivot", pivot, nw, None) if pivot is not None else point.copy()
        axis = self._vec("axis", axis, nw, None) if axis is not None else np.tile([0.0, 0.0, 1.0], (nw, 1))
        anorm = np.linalg.norm(axis, axis=1)
        if not np.all(anorm > 0):
            raise ValueError("axis: every rotation axis must be a non-zero vector")
        self.axis = axis / anorm[:, None]
        self.theta_m = self._scal("theta_m", theta_m, nw, 0.0)
        self.omega = self._scal("omega", omega, nw, 0.0)
        self.mu = self._scal("mu", mu, nw, 0.0)
        if np.any(self.mu < 0):
            raise ValueError(f"mu (wall friction) must be >= 0, got {self.mu.min()!r}")
        self.E = self._scal("E", E, nw, np.nan, finite=False)
        self.nu = self._scal("nu", nu, nw, np.nan, finite=False)
        if np.any(~np.isnan(self.E) & ~(self.E > 0)):
            raise ValueError("E (wall Young's modulus) must be > 0 (inf for rigid) or NaN")
        if np.any(~np.isnan(self.nu) & ~((self.nu > -1) & (self.nu < 0.5))):
            raise ValueError("nu (wall Poisson ratio) must be in (-1, 0.5) or NaN")

    @staticmethod
    def _vec(name, value, nw, default):
        if value is None:
            return np.full((nw, 3), default, dtype=np.float64)
        value = np.array(value, dtype=np.float64)
        value = np.broadcast_to(value, (nw, 3)).copy() if value.size in (3, 3 * nw) else value
        if value.shape != (nw, 3) or not np.all(np.isfinite(value)):
            raise ValueError(f"{name} must be finite with shape ({nw}, 3)")
        return value

    @staticmethod
    def _scal(name, value, nw, default, finite=True):
        if value is None:
            return np.full(nw, default, dtype=np.float64)
        value = np.broadcast_to(np.array(value, dtype=np.float64), (nw,)).copy()
        if finite and not np.all(np.isfinite(value)):
            raise ValueError(f"{name} must be finite")
        return value

    @property
    def n(self) -> int:
        return self.point.shape[0]

    @classmethod
    def box(cls, lo, hi, mu: float = 0.0, E=None, nu=None):
        """Six planes of the box [lo, hi] (m), order -x, +x, -y, +y, -z, +z, normals into the box,
        each wall's point and pivot at its face centre, rotation axis z, fixed (velocity 0)."""
        lo = np.array(lo, dtype=np.float64).reshape(3)
        hi = np.array(hi, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(lo) & np.isfinite(hi) & (hi > lo)):
            raise ValueError(f"hi must exceed lo in every component, got lo={lo}, hi={hi}")
        c = 0.5 * (lo + hi)
        point = np.tile(c, (6, 1))
        normal = np.zeros((6, 3))
        for k in range(3):
            point[2 * k, k], normal[2 * k, k] = lo[k], 1.0
            point[2 * k + 1, k], normal[2 * k + 1, k] = hi[k], -1.0
        return cls(point, normal, mu=mu, E=E, nu=nu)
