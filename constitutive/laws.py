"""Material laws of the core's shear response, one small shared interface (docs/dev/contracts.md).

Every law is an immutable parameter set with

- ``initial_state(shape) -> LawState``: all-zero state arrays of ``shape``;
- ``update(state, gamma_new) -> (tau, tangent, new_state)``: exact over a monotone increment,
  vectorised over points (no Python loop over points);
- ``stress_history(gamma) -> tau``: a sampled 1D strain path from the zero state;
- ``free_energy(state)``: recoverable energy density (J/m^3); ``state.dissipated`` accumulates the
  dissipation density (J/m^3), so work = free energy + dissipated holds increment by increment;
- ``complex_modulus(gamma_a)``: equivalent complex shear modulus G' + i G'' (Pa);
- ``G_T``: initial tangent shear modulus (Pa), the small-amplitude limit of the storage modulus;
- ``parameters()``: the law's parameters and derived moduli as plain floats (summary.json ``law``).

A time-domain law also owns one compiled point kernel (``kernel()``, a :class:`PointKernel`):
the solvers (beamdamp.nonlinear.kernels.make_stepper) call it and never copy the law's formulas.
docs/design.md, "Law point kernels", says how to add one.

Stresses are work-conjugate to the engineering shear strain gamma (V tau d gamma is the work), SI.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba
import numpy as np

from constitutive import integrate
from constitutive.integrate import (reduced_free_energy, reduced_free_energy_nb, reduced_stress, reduced_stress_nb,
                                    reduced_tangent, reduced_tangent_nb)

# Parallel kernel pays off above this many points (thread start-up ~ tens of microseconds).
_PARALLEL_MIN_POINTS = 20_000


class LawState(NamedTuple):
    """State of a set of material points: arrays of one shape.

    gamma: engineering shear strain (-); tau_D: Dahl (hysteretic) stress (Pa);
    dissipated: accumulated dissipation density (J/m^3).
    Example: ``LawState(np.zeros(3), np.zeros(3), np.zeros(3))``.
    """

    gamma: np.ndarray
    tau_D: np.ndarray
    dissipated: np.ndarray


class PointKernel(NamedTuple):
    """A law's compiled point kernel and its parameter record (docs/design.md, "Law point kernels").

    ``point(p, q, g0, g1, z0, z1) -> (tau1, tangent1, psi1, D)``: Numba function (njit, cache=True;
    called, not inlined, by the compiled steps, so that it is typed once per process) advancing
    material point q from strain g0 to g1 in one monotone increment from its internal variables
    z0[q, :] (read only) to z1[q, :] (written); returns the stress at g1 (Pa), the consistent
    tangent d tau1 / d g1 (Pa), the free energy density of the new state (J/m^3) and the
    dissipation density of the increment (J/m^3, >= 0), so that
    work = psi1 - psi0 + D. For g1 == g0 it returns the committed stress and free energy, D = 0.
    ``params``: the record ``p`` (a NamedTuple of floats, ints or arrays: fields read by name);
    ``n_internal``: internal variables per point (columns of z); ``name``: the law's kind
    (one compiled stepper per kind and kernel source, beamdamp.nonlinear.kernels.make_stepper).

    Example: ``k = DahlLaw(2e6, 8e6, 0.25, 3e4).kernel(); k.point(k.params, 0, 0.0, 1e-4,
    np.zeros((1, 1)), np.empty((1, 1)))``.
    """

    name: str
    point: Any
    params: tuple
    n_internal: int


class DahlParams(NamedTuple):
    """Parameter record of the Dahl point kernel: moduli G_E, G_NL, G_D (Pa), threshold c = mu_D P
    (Pa), exponent n_D (-)."""

    G_E: float
    G_NL: float
    G_D: float
    c: float
    n_D: float


@numba.njit(cache=True, inline="always")
def _reduced_point(p, q, g1, z1, td, t, d):
    """A Dahl-family point kernel's result from its Dahl element's (tau_D1, tangent_D, D): writes
    z1[q, 0] = tau_D1, returns (tau, tangent, psi, D) of the reduced law."""
    z1[q, 0] = td
    return (reduced_stress_nb(td, g1, p.G_E, p.G_NL), reduced_tangent_nb(t, g1, p.G_E, p.G_NL),
            reduced_free_energy_nb(td, g1, p.G_E, p.G_NL, p.G_D), d)


@numba.njit(cache=True)
def dahl_point(p, q, g0, g1, z0, z1):
    """Point kernel of :class:`DahlLaw` (``PointKernel``); z = (tau_D,), the Dahl stress (Pa)."""
    td, t, d = integrate._dahl_point(g0, z0[q, 0], g1, p.c, p.G_D, p.n_D)
    return _reduced_point(p, q, g1, z1, td, t, d)


def _dahl_internal(state) -> tuple:
    """(gamma, z, dissipated) of a Dahl-family LawState as flat float arrays, z = tau_D[:, None]."""
    return (np.ascontiguousarray(state.gamma, dtype=float).ravel(),
            np.ascontiguousarray(state.tau_D, dtype=float).reshape(-1, 1),
            np.ascontiguousarray(state.dissipated, dtype=float).ravel())


def _dahl_state(gamma, z, dissipated, shape):
    """The LawState of flat arrays (the inverse of ``_dahl_internal``)."""
    return LawState(np.reshape(gamma, shape), np.reshape(z[:, 0], shape), np.reshape(dissipated, shape))


# ----------------------------------------------------------------------------------------------
# validation helpers
# ----------------------------------------------------------------------------------------------
def _check_param(name: str, value, *, positive: bool = False, allow_zero: bool = True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v}")
    if positive and v <= 0.0:
        raise ValueError(f"{name} must be > 0, got {v}")
    if not allow_zero and v == 0.0:
        raise ValueError(f"{name} must be nonzero, got {v}")
    if not positive and v < 0.0:
        raise ValueError(f"{name} must be >= 0, got {v}")
    return v


def _check_strain(name: str, gamma) -> np.ndarray:
    g = np.asarray(gamma, dtype=float)
    if not np.all(np.isfinite(g)):
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return g


def _check_path(gamma) -> np.ndarray:
    g = _check_strain("gamma", gamma)
    if g.ndim != 1 or g.size < 1:
        raise ValueError(f"gamma must be a 1D array with at least one sample, got shape {g.shape}")
    return g


def _check_state(state, gamma_new) -> tuple[LawState, np.ndarray]:
    if not isinstance(state, LawState):
        raise ValueError("state must be a LawState (use law.initial_state(shape))")
    shape = np.shape(state.gamma)
    if np.shape(state.tau_D) != shape or np.shape(state.dissipated) != shape:
        raise ValueError("state: gamma, tau_D and dissipated must have the same shape")
    g = _check_strain("gamma_new", gamma_new)
    if g.shape != shape:
        raise ValueError(f"gamma_new: shape {g.shape} does not match the state shape {shape}")
    return state, g


def _dahl_free_energy(state: LawState, G_D: float, G_E: float, G_NL: float) -> np.ndarray:
    return reduced_free_energy(np.asarray(state.tau_D, dtype=float), np.asarray(state.gamma, dtype=float),
                               G_E, G_NL, G_D)


def _kernel_update(serial, parallel, state: LawState, g1: np.ndarray, params: tuple):
    """Run a point-update kernel ``kernel(g0, tau_D0, diss0, g1, *params, tau, tangent, tau_D1,
    diss1)`` on the raveled state (the parallel one above _PARALLEL_MIN_POINTS); reshape back."""
    shape = g1.shape
    g0 = np.ascontiguousarray(state.gamma, dtype=float).ravel()
    t0 = np.ascontiguousarray(state.tau_D, dtype=float).ravel()
    d0 = np.ascontiguousarray(state.dissipated, dtype=float).ravel()
    g1f = np.ascontiguousarray(g1, dtype=float).ravel()
    n = g1f.size
    tau, tangent, tau_D1, diss1 = (np.empty(n) for _ in range(4))
    kernel = parallel if n >= _PARALLEL_MIN_POINTS else serial
    kernel(g0, t0, d0, g1f, *params, tau, tangent, tau_D1, diss1)
    new = LawState(g1f.copy().reshape(shape), tau_D1.reshape(shape), diss1.reshape(shape))
    return tau.reshape(shape), tangent.reshape(shape), new


class _Described:
    """``parameters()`` of the law dataclasses (one implementation for all)."""

    def parameters(self) -> dict:
        """The law's class, its numeric parameters, G_T and (Dahl law) the threshold mu_D P, as plain
        floats: summary.json ``law``; a non-finite parameter (MasingLaw's gamma_E = inf: a linear
        elastic branch) is left out, as its material file leaves it out, so the JSON stays strict.
        Example: ``LinearElastic(G=1e8).parameters()["G_T"]`` -> 1e8."""
        out = {"class": type(self).__name__}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                out[f.name] = float(v)
        out["G_T"] = float(self.G_T)
        if isinstance(getattr(self, "threshold", None), float):
            out["threshold_pa"] = self.threshold
        return out


def _zero_state(shape) -> LawState:
    return LawState(np.zeros(shape), np.zeros(shape), np.zeros(shape))


# ----------------------------------------------------------------------------------------------
# Dahl law
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DahlLaw(_Described):
    """Reduced elasto-frictional law (paper Eqs. model_reduit, model_dahl, model_reduit_NL).

        tau = tau_D + G_E gamma + G_NL gamma^3,
        d tau_D / d gamma = G_D [1 - (tau_D / (mu_D P)) sign(gamma_dot)]^n_D.

    G_E, G_D, G_NL in Pa, P in Pa, mu_D and n_D dimensionless; stresses work-conjugate (Pa).
    Integrated exactly per monotone increment (constitutive.integrate); free energy
    psi = tau_D^2/(2 G_D) + G_E gamma^2/2 + G_NL gamma^4/4.

    Example::

        law = DahlLaw(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=929e6)
        tau = law.stress_history(0.15 * np.sin(np.linspace(0, 4 * np.pi, 801)))
    """

    G_E: float
    G_D: float
    mu_D: float
    P: float
    n_D: float = 1.0
    G_NL: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "G_E", _check_param("G_E (Pa, >= 0)", self.G_E))
        object.__setattr__(self, "G_D", _check_param("G_D (Pa, > 0)", self.G_D, positive=True))
        object.__setattr__(self, "mu_D", _check_param("mu_D (> 0)", self.mu_D, positive=True))
        object.__setattr__(self, "P", _check_param("P (Pa, >= 0)", self.P))
        object.__setattr__(self, "n_D", _check_param("n_D (> 0)", self.n_D, positive=True))
        object.__setattr__(self, "G_NL", _check_param("G_NL (Pa, >= 0)", self.G_NL))

    @property
    def G_T(self) -> float:
        """Initial tangent shear modulus G_T = G_D + G_E (paper Eq. shear_modulus_tot), Pa."""
        return self.G_D + self.G_E

    @property
    def threshold(self) -> float:
        """Coulomb threshold c = mu_D P of the Dahl stress, Pa."""
        return self.mu_D * self.P

    def kernel(self) -> PointKernel:
        """The compiled point kernel :func:`dahl_point` with this law's :class:`DahlParams`."""
        return PointKernel("dahl", dahl_point, DahlParams(self.G_E, self.G_NL, self.G_D, self.threshold, self.n_D), 1)

    internal_variables = staticmethod(_dahl_internal)
    state_from = staticmethod(_dahl_state)

    def stress(self, state: LawState) -> np.ndarray:
        """Stress tau = tau_D + G_E gamma + G_NL gamma^3 (Pa) of a committed state."""
        return reduced_stress(np.asarray(state.tau_D, dtype=float), np.asarray(state.gamma, dtype=float),
                              self.G_E, self.G_NL)

    def initial_state(self, shape=()) -> LawState:
        """All-zero state (virgin material at gamma = 0) of the given array shape."""
        return _zero_state(shape)

    def update(self, state: LawState, gamma_new, backend: str = "numba", check: bool = True):
        """Advance every point from ``state.gamma`` to ``gamma_new`` (one monotone increment each).

        Returns ``(tau, tangent, new_state)``: stress (Pa), consistent tangent d tau/d gamma_new (Pa),
        and the new LawState. ``backend``: "numba" (kernel, parallel above ~2e4 points) or "numpy".
        ``check=False`` skips the input validation (a solver's inner loop, whose strains are its own
        finite float arrays of the state's shape).
        Example: ``tau, K, s = law.update(law.initial_state(4), np.full(4, 1e-3))``.
        """
        state, g1 = _check_state(state, gamma_new) if check else (state, gamma_new)
        if backend == "numpy":
            tau_D1, tangent_D, d = integrate.dahl_increment_numpy(
                state.gamma, state.tau_D, g1, self.threshold, self.G_D, self.n_D)
            tau = reduced_stress(tau_D1, g1, self.G_E, self.G_NL)
            tangent = reduced_tangent(tangent_D, g1, self.G_E, self.G_NL)
            return tau, tangent, LawState(g1.copy(), tau_D1, state.dissipated + d)
        if backend != "numba":
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        return _kernel_update(integrate.dahl_update_serial, integrate.dahl_update_parallel, state, g1,
                              (self.G_E, self.G_D, self.threshold, self.n_D, self.G_NL))

    def stress_history(self, gamma) -> np.ndarray:
        """Stress (Pa) along the sampled 1D strain path ``gamma``, starting from tau_D = 0 at gamma = 0.

        Each pair of consecutive samples is one exact monotone increment, so the result does not
        depend on how a monotone stretch of the path is sampled.
        """
        g = _check_path(gamma)
        tau_D = _dahl_path(g, self.threshold, self.G_D, self.n_D)
        return reduced_stress(tau_D, g, self.G_E, self.G_NL)

    def free_energy(self, state: LawState) -> np.ndarray:
        """Recoverable energy density psi = tau_D^2/(2 G_D) + G_E gamma^2/2 + G_NL gamma^4/4 (J/m^3)."""
        return _dahl_free_energy(state, self.G_D, self.G_E, self.G_NL)

    def complex_modulus(self, gamma_a):
        """Equivalent complex modulus G' + i G'' (Pa): first harmonic of the steady loop at amplitude
        gamma_a (broadcasts). See constitutive.linearise for the equations."""
        from constitutive.linearise import complex_modulus

        return complex_modulus(self, gamma_a)


def _dahl_path(g: np.ndarray, c: float, G_D: float, n_D: float) -> np.ndarray:
    """tau_D along the path g from tau_D = 0 at gamma = 0 (one point walked by the Numba kernel)."""
    tau_D = np.empty(g.size)
    integrate.dahl_path(np.ascontiguousarray(g), c, G_D, n_D, tau_D)
    return tau_D


# ----------------------------------------------------------------------------------------------
# pressure-coupled Dahl law (the paper's suggested improvement)
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PressureDahlLaw(_Described):
    """Dahl law whose Coulomb threshold follows the Reynolds pressure (paper Eq. Reynolds_pressure):

        P~(gamma) = P0 + R gamma^2,   tau = tau_D + G_E gamma + G_NL gamma^3,
        d tau_D / d gamma = G_D [1 - (tau_D / (mu_D P~)) sign(gamma_dot)]^n_D.

    With ``nonlinear_elasticity=True`` the cubic term comes from the same pressure fluctuation,
    G_NL = R G_T / (3 P0) (paper Eqs. nonlinear_elasticity, model_reduit_NL, P taken as P0).
    Units: G_E, G_D, G_NL, P0, R in Pa; mu_D, n_D dimensionless.

    Integration: each increment is cut into equal substeps on which the threshold is frozen at
    its midpoint value and the Dahl element is integrated exactly (constitutive.integrate):
    unconditionally stable, second order in the substep, dissipation >= 0 and
    work = free energy + dissipated exactly for the discrete path. Substeps: enough that the
    threshold changes by at most ``max_threshold_change`` (relative) per substep at each point
    (its own count, at most ``max_substeps``); the default 2.5e-4 keeps tau_D within ~1e-6 of the threshold
    (relative) of the exact ODE solution on a half cycle at gamma_m = 0.15 for n_D >= 1 (measured 3e-7
    on first loading against scipy's LSODA at rtol 1e-12); for n_D < 1 the error is larger where the
    rate is not smooth (it reaches the plateau): 7.5e-6 at n_D = 0.5, same check. The tangent is the
    end-point slope G_D sgn(u)|u|^n_D + G_E + 3 G_NL gamma^2. ``update`` and ``stress_history``
    run the Numba kernels ``constitutive.integrate.pressure_dahl_update_serial`` /
    ``_parallel`` / ``pressure_dahl_path`` (one scheme); ``update(..., backend="numpy")`` the
    numpy reference ``pressure_dahl_increment_numpy``.

    Example::

        law = PressureDahlLaw(G_E=1.0e9, G_D=4.0e9, mu_D=0.24, P0=250e6, R=4.5e9)
        tau = law.stress_history(0.15 * np.sin(np.linspace(0, 4 * np.pi, 801)))
    """

    G_E: float
    G_D: float
    mu_D: float
    P0: float
    R: float
    n_D: float = 1.0
    G_NL: float = 0.0
    nonlinear_elasticity: bool = False
    max_threshold_change: float = 2.5e-4
    max_substeps: int = 20_000

    def __post_init__(self):
        object.__setattr__(self, "G_E", _check_param("G_E (Pa, >= 0)", self.G_E))
        object.__setattr__(self, "G_D", _check_param("G_D (Pa, > 0)", self.G_D, positive=True))
        object.__setattr__(self, "mu_D", _check_param("mu_D (> 0)", self.mu_D, positive=True))
        object.__setattr__(self, "P0", _check_param("P0 (Pa, >= 0)", self.P0))
        object.__setattr__(self, "R", _check_param("R (Pa, >= 0)", self.R))
        object.__setattr__(self, "n_D", _check_param("n_D (> 0)", self.n_D, positive=True))
        object.__setattr__(self, "G_NL", _check_param("G_NL (Pa, >= 0)", self.G_NL))
        tol = _check_param("max_threshold_change (> 0)", self.max_threshold_change, positive=True)
        object.__setattr__(self, "max_threshold_change", tol)
        if int(self.max_substeps) < 1:
            raise ValueError(f"max_substeps must be >= 1, got {self.max_substeps}")
        if self.nonlinear_elasticity:
            if self.G_NL != 0.0:
                raise ValueError("G_NL must be 0 when nonlinear_elasticity=True (it is then R G_T / (3 P0))")
            if self.P0 <= 0.0:
                raise ValueError("P0 must be > 0 when nonlinear_elasticity=True (G_NL = R G_T / (3 P0))")
            object.__setattr__(self, "G_NL", self.R * self.G_T / (3.0 * self.P0))

    @property
    def G_T(self) -> float:
        """Initial tangent shear modulus G_D + G_E at gamma = 0 (Pa)."""
        return self.G_D + self.G_E

    def threshold_at(self, gamma):
        """Coulomb threshold mu_D (P0 + R gamma^2) (Pa) at strain gamma."""
        g = np.asarray(gamma, dtype=float)
        return self.mu_D * (self.P0 + self.R * g * g)

    def initial_state(self, shape=()) -> LawState:
        """All-zero state (virgin material at gamma = 0) of the given array shape."""
        return _zero_state(shape)

    def kernel(self) -> PointKernel:
        """The compiled point kernel :func:`pressure_dahl_point` with this law's :class:`PressureDahlParams`."""
        return PointKernel("pressure-dahl", pressure_dahl_point,
                           PressureDahlParams(self.G_E, self.G_NL, self.G_D, self.mu_D, self.P0, self.R, self.n_D,
                                              self.max_threshold_change, int(self.max_substeps)), 1)

    internal_variables = staticmethod(_dahl_internal)
    state_from = staticmethod(_dahl_state)

    def stress(self, state: LawState) -> np.ndarray:
        """Stress tau = tau_D + G_E gamma + G_NL gamma^3 (Pa) of a committed state."""
        return reduced_stress(np.asarray(state.tau_D, dtype=float), np.asarray(state.gamma, dtype=float),
                              self.G_E, self.G_NL)

    def _kernel_args(self):
        return (self.G_D, self.mu_D, self.P0, self.R, self.n_D)

    def update(self, state: LawState, gamma_new, backend: str = "numba", check: bool = True):
        """Advance every point to ``gamma_new``; returns ``(tau, tangent, new_state)`` (Pa, Pa, LawState).

        Each point takes its own substep count (class docstring), so a point's result does not
        depend on the other points of the call and equals one increment of ``stress_history``. ``backend``:
        "numba" (kernel, parallel above ~2e4 points) or "numpy" (the vectorised reference, Python
        loop over the substeps; same results to ~1e-12).
        ``check=False`` skips the input validation (as ``DahlLaw.update``).
        Example: ``tau, K, s = law.update(law.initial_state(3), np.array([0.0, 0.01, -0.02]))``.
        """
        state, g1 = _check_state(state, gamma_new) if check else (state, gamma_new)
        steps = (self.max_threshold_change, int(self.max_substeps))
        if backend == "numpy":
            tau_D1, tangent_D, d = integrate.pressure_dahl_increment_numpy(
                state.gamma, state.tau_D, g1, *self._kernel_args(), *steps)
            tau = reduced_stress(tau_D1, g1, self.G_E, self.G_NL)
            tangent = reduced_tangent(tangent_D, g1, self.G_E, self.G_NL)
            return tau, tangent, LawState(g1.copy(), tau_D1, np.asarray(state.dissipated, dtype=float) + d)
        if backend != "numba":
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        return _kernel_update(integrate.pressure_dahl_update_serial, integrate.pressure_dahl_update_parallel,
                              state, g1, (self.G_E, self.G_D, self.mu_D, self.P0, self.R, self.n_D, self.G_NL,
                                          *steps))

    def stress_history(self, gamma) -> np.ndarray:
        """Stress (Pa) along a sampled 1D strain path from the zero state (at gamma = 0).

        One Numba kernel walks the path (``constitutive.integrate.pressure_dahl_path``): each pair
        of consecutive samples is one ``update`` increment, with its own substeps.
        """
        g = _check_path(gamma)
        tau_D = np.empty(g.size)
        integrate.pressure_dahl_path(np.ascontiguousarray(g), *self._kernel_args(),
                                     self.max_threshold_change, int(self.max_substeps), tau_D)
        return reduced_stress(tau_D, g, self.G_E, self.G_NL)

    def free_energy(self, state: LawState) -> np.ndarray:
        """psi = tau_D^2/(2 G_D) + G_E gamma^2/2 + G_NL gamma^4/4 (J/m^3)."""
        return _dahl_free_energy(state, self.G_D, self.G_E, self.G_NL)

    def complex_modulus(self, gamma_a):
        """Equivalent complex modulus (Pa) from the first harmonic of the steady loop (quadrature)."""
        from constitutive.linearise import complex_modulus

        return complex_modulus(self, gamma_a)


class PressureDahlParams(NamedTuple):
    """Parameter record of the pressure-coupled Dahl point kernel: G_E, G_NL, G_D, mu_D, P0, R, n_D
    (as :class:`PressureDahlLaw`), the substep rule max_change (-) and max_substeps (int)."""

    G_E: float
    G_NL: float
    G_D: float
    mu_D: float
    P0: float
    R: float
    n_D: float
    max_change: float
    max_substeps: int


@numba.njit(cache=True)
def pressure_dahl_point(p, q, g0, g1, z0, z1):
    """Point kernel of :class:`PressureDahlLaw` (``PointKernel``); z = (tau_D,) (Pa)."""
    m = integrate._pressure_point_substeps(g0, g1, p.P0, p.R, p.max_change, p.max_substeps)
    td, t, d = integrate._pressure_dahl_point(g0, z0[q, 0], g1, p.G_D, p.mu_D, p.P0, p.R, p.n_D, m)
    return _reduced_point(p, q, g1, z1, td, t, d)


# ----------------------------------------------------------------------------------------------
# comparison cores
# ----------------------------------------------------------------------------------------------
def _linear(G, gamma):
    """(tau, tangent, psi) = (G gamma, G, G gamma^2 / 2) of the linear elastic law."""
    return G * gamma, G, 0.5 * G * gamma * gamma


_linear_nb = numba.njit(cache=True, inline="always")(_linear)


class LinearParams(NamedTuple):
    """Parameter record of the linear point kernel: shear modulus G (Pa)."""

    G: float


@numba.njit(cache=True)
def linear_point(p, q, g0, g1, z0, z1):
    """Point kernel of :class:`LinearElastic` (``PointKernel``): no internal variables, D = 0."""
    tau, tangent, psi = _linear_nb(p.G, g1)
    return tau, tangent, psi, 0.0


# ----------------------------------------------------------------------------------------------
# other cores
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearElastic(_Described):
    """Linear elastic shear law tau = G gamma (G in Pa); free energy G gamma^2/2, no dissipation.

    Example: ``LinearElastic(G=1e8).complex_modulus(0.01)`` -> (1e8+0j).
    """

    G: float

    def __post_init__(self):
        object.__setattr__(self, "G", _check_param("G (Pa, > 0)", self.G, positive=True))

    @property
    def G_T(self) -> float:
        """Shear modulus G (Pa)."""
        return self.G

    def kernel(self) -> PointKernel:
        """The compiled point kernel :func:`linear_point` (no internal variables)."""
        return PointKernel("linear", linear_point, LinearParams(self.G), 0)

    @staticmethod
    def internal_variables(state) -> tuple:
        """(gamma, z (n, 0), dissipated) as flat float arrays."""
        g = np.ascontiguousarray(state.gamma, dtype=float).ravel()
        return g, np.zeros((g.size, 0)), np.ascontiguousarray(state.dissipated, dtype=float).ravel()

    @staticmethod
    def state_from(gamma, z, dissipated, shape):
        """The LawState of flat arrays (tau_D = 0)."""
        return LawState(np.reshape(gamma, shape), np.zeros(shape), np.reshape(dissipated, shape))

    def stress(self, state: LawState) -> np.ndarray:
        """tau = G gamma (Pa) of a state."""
        return _linear(self.G, np.asarray(state.gamma, dtype=float))[0]

    def initial_state(self, shape=()) -> LawState:
        """All-zero state of the given array shape."""
        return _zero_state(shape)

    def update(self, state: LawState, gamma_new, check: bool = True):
        """Returns ``(G gamma_new, G, new_state)``; ``check=False`` skips the input validation."""
        state, g1 = _check_state(state, gamma_new) if check else (state, np.asarray(gamma_new, dtype=float))
        tau, tangent, _ = _linear(self.G, g1)
        return tau, np.full(g1.shape, tangent), LawState(
            g1.copy(), np.zeros(g1.shape), np.asarray(state.dissipated, dtype=float).copy())

    def stress_history(self, gamma) -> np.ndarray:
        """tau = G gamma along the path (Pa)."""
        return _linear(self.G, _check_path(gamma))[0]

    def free_energy(self, state: LawState) -> np.ndarray:
        """psi = G gamma^2 / 2 (J/m^3)."""
        return _linear(self.G, np.asarray(state.gamma, dtype=float))[2]

    def complex_modulus(self, gamma_a):
        """G + 0i at every amplitude (broadcasts)."""
        ga = _check_strain("gamma_a", gamma_a)
        return np.full(ga.shape, complex(self.G))[()] if ga.shape else complex(self.G)


@dataclass(frozen=True)
class Viscoelastic(_Described):
    """Constant complex modulus G* = G (1 + i eta) (G in Pa, loss factor eta >= 0): a
    frequency-domain model of an elastomer core (hysteretic damping), for modal and
    frequency-response analyses only.

    Example: ``Viscoelastic(G=1e6, eta=0.5).complex_modulus(0.01)`` -> (1e6+5e5j).
    """

    G: float
    eta: float

    def __post_init__(self):
        object.__setattr__(self, "G", _check_param("G (Pa, > 0)", self.G, positive=True))
        object.__setattr__(self, "eta", _check_param("eta (loss factor, >= 0)", self.eta))

    @property
    def G_T(self) -> float:
        """Storage modulus G (Pa)."""
        return self.G

    def _time_domain(self, what):
        raise ValueError(
            f"Viscoelastic(G, eta) is a frequency-domain law (constant complex modulus G(1 + i eta)); "
            f"it has no time-domain {what}: use a modal or frequency-response analysis, or a "
            f"time-domain law (DahlLaw, PressureDahlLaw, LinearElastic)")

    def initial_state(self, shape=()) -> LawState:
        """All-zero state (kept for the shared interface)."""
        return _zero_state(shape)

    def update(self, state, gamma_new, check: bool = True):
        """Not available: raises ValueError (frequency-domain only)."""
        self._time_domain("update")

    def stress_history(self, gamma):
        """Not available: raises ValueError (frequency-domain only)."""
        self._time_domain("stress_history")

    def free_energy(self, state):
        """Not available: raises ValueError (frequency-domain only)."""
        self._time_domain("free_energy")

    def complex_modulus(self, gamma_a):
        """G (1 + i eta) at every amplitude (broadcasts)."""
        ga = _check_strain("gamma_a", gamma_a)
        z = complex(self.G, self.G * self.eta)
        return np.full(ga.shape, z)[()] if ga.shape else z
