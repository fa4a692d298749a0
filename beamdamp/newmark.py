"""Implicit Newmark / HHT-alpha time integration of a nonlinear structure, with energy bookkeeping.

Equation of motion (semi-discrete, SI units: u in m or rad, forces in N)::

    M a + C v + f_int(u, state) = f(t)

HHT-alpha (Hilber, Hughes & Taylor 1977) evaluates the damping, internal and external forces at
t_{n+1+alpha}, alpha in [-1/3, 0]::

    M a_{n+1} + (1+alpha)(C v_{n+1} + f_int(u_{n+1})) - alpha (C v_n + f_int(u_n))
        = (1+alpha) f_{n+1} - alpha f_n
    u_{n+1} = u_n + dt v_n + dt^2 [(1/2 - beta) a_n + beta a_{n+1}]
    v_{n+1} = v_n + dt [(1 - gamma) a_n + gamma a_{n+1}]

with beta = (1 - alpha)^2 / 4, gamma = 1/2 - alpha.  alpha = 0 is the average-acceleration
(trapezoidal) rule: second order, unconditionally stable, no numerical dissipation.  Each step is
solved by Newton's method with the consistent tangent
``J = M/(beta dt^2) + (1+alpha) gamma/(beta dt) C + (1+alpha) K_t``; the step is accepted when the
residual and the energy norm |du . r| have both dropped below their tolerances.  The Newton
matrix is factorised at the first iteration of a step and again only when a correction reduced the
residual by less than ``reuse_rate`` (default 0.03); in between, corrections reuse the last
factorisation (a chord step).  Measured on the 100-element granular cantilever: 1.0-1.5 instead of
2.1-2.5 factorisations per step for +0.1-0.5 iterations, 10-20 % less time
(docs/granular-core.md); ``reuse_rate = 0`` is full Newton.

The internal force is history dependent: ``internal(u, state)`` must evaluate the force at ``u``
starting from the *committed* state of the previous step (a path-independent trial), so Newton
iterations never accumulate history.  The state is committed once per accepted step.

Energy bookkeeping (trapezoidal work of the external force, exact stored and dissipated energies
from the structure)::

    work_in = E_0 + sum du . (f_n + f_{n+1})/2
            = kinetic + stored + dissipated + viscous + numerical

The energy-consistent scheme's Newton unknown is the correction to the predictor u_n + dt v_n
(then v and a are exact multiples of it) and its residual tolerance refers to
max(|f_mean|, |f_int| of the last step); HHT's to the forces of the current iterate.

``numerical`` is what the scheme itself adds or removes without booking it: O(dt^2) for
alpha = 0 (machine precision for a linear structure), the algorithmic damping of HHT for
alpha < 0; the energy-consistent scheme books its own dissipation as ``algorithmic`` and leaves
``numerical`` at round-off.

The Newton loop of a step is the structure's ``step`` (``CoreBeam.step``: compiled from the core
law's point kernel, beamdamp.nonlinear.kernels.make_stepper); this module drives it: sub-stepping,
energy accounts, compiled runs of many steps (:meth:`Newmark.advance`). The Python loops of both
schemes (``PythonStep``) step a structure without a compiled kernel (the plane2d model's sparse
matrices, beamdamp.plane2d.transient) and are the reference of the compiled steps (tests/granular/reference_newmark.py).

Example::

    core = CoreBeam(beam, DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4))
    r = integrate(core.structure(), u0, 0 * u0, dt=1e-5, n_steps=1000, state0=core.initial_state(),
                  scheme=energy_consistent(0.01))
    r.energy.balance_error                 # ~1e-13
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def _norm(x: np.ndarray) -> float:
    # np.linalg.norm costs ~8 us of overhead per call on short vectors
    return math.sqrt(float(x @ x))


# relative residual that counts as exact: a few hundred ulps of the largest force term
_ROUNDOFF = 1e-13
# relative round-off of the inertia term c_m M (du - dt v_n): the residual floor at small dt
_INERTIA_ROUNDOFF = 1e-14

# --------------------------------------------------------------------------------------------
# scheme parameters


@dataclass(frozen=True)
class Scheme:
    """Newmark parameters (alpha, beta, gamma); build with :func:`average_acceleration` or :func:`hht`.

    Example: ``hht(-0.05)`` gives beta = 0.275625, gamma = 0.55.
    """

    alpha: float
    beta: float
    gamma: float
    discrete_gradient: bool = False
    theta: float = 0.0

    @property
    def name(self) -> str:
        if self.discrete_gradient:
            return "energy-consistent"
        return "average-acceleration" if self.alpha == 0.0 else f"hht(alpha={self.alpha:g})"


def average_acceleration() -> Scheme:
    """Trapezoidal rule beta = 1/4, gamma = 1/2: second order, energy conserving for linear K."""
    return Scheme(0.0, 0.25, 0.5)


def energy_consistent(theta: float = 0.0) -> Scheme:
    """Trapezoidal rule in its averaged form with the internal force replaced by the exact mean
    over the step (a discrete gradient, Gonzalez 1996)::

        M (v_{n+1} - v_n)/dt + C (v_n + v_{n+1})/2 + f_mean = (f_n + f_{n+1})/2,
        u_{n+1} - u_n = dt [(1/2 - theta) v_n + (1/2 + theta) v_{n+1}],
        du . f_mean = Delta(stored) + Delta(dissipated)

    so work_in = kinetic + stored + dissipated + viscous + theta dv.M dv holds to round-off for any
    history-dependent law (the structure provides ``internal_mean``); the last term is the
    scheme's own dissipation, >= 0, booked as ``numerical``.  theta = 0: identical to average
    acceleration for a linear structure, second order, no numerical dissipation; theta > 0 damps
    unresolved modes (amplitude factor sqrt((1 - 2 theta)/(1 + 2 theta)) per step for
    1 << omega dt << 1/theta; the stiffest limit omega dt >> 1/theta stays undamped) at the price
    of a first-order loss-factor error ~ 2 pi theta / (steps per period) on resolved modes.

    Example: ``integrate(s, u0, v0, dt, n, scheme=energy_consistent(0.02))``.
    """
    theta = float(theta)
    if not 0.0 <= theta <= 0.5:
        raise ValueError(f"theta = {theta!r} is out of range: the velocity weight must be in [0, 0.5]")
    return Scheme(0.0, 0.25, 0.5, True, theta)


def hht(alpha: float) -> Scheme:
    """HHT-alpha with beta = (1-alpha)^2/4, gamma = 1/2 - alpha; alpha in [-1/3, 0].

    Example: ``hht(-0.1)`` damps modes with omega dt >> 1 while staying second order.
    """
    alpha = float(alpha)
    if not -1.0 / 3.0 <= alpha <= 0.0:
        raise ValueError(f"alpha = {alpha!r} is out of range: the HHT parameter must be in [-1/3, 0]")
    return Scheme(alpha, 0.25 * (1.0 - alpha) ** 2, 0.5 - alpha)


# --------------------------------------------------------------------------------------------
# structure


@dataclass
class Structure:
    """A discretised structure for :func:`integrate`.

    M : (n, n) mass matrix (kg), dense or scipy.sparse.
    internal(u, committed_state) -> (f_int (n,), tangent, trial_state): internal force (N) and its
        consistent tangent dF/du at u, starting from the committed state of the last step.
    energy(u, state) -> (stored, dissipated): recoverable energy and the accumulated dissipated
        energy (J) of an accepted state.
    C : optional (n, n) viscous damping matrix (N s/m).
    solver(M, C, tangent, c_m, c_c, c_k) -> solve(rhs): factorises the Newton matrix; the default
        builds it explicitly (sparse LU); a structure with a special structure (banded, low-rank
        update) passes a faster one (M and C then only need ``@`` with a vector).
    mass_solve(rhs) -> M^-1 rhs: optional (initial acceleration); default LU of M.
    internal_mean(u_n, u, committed_state) -> (f_mean, tangent, trial_state): the exact mean
        internal force over the straight path u_n -> u (du . f_mean = stored + dissipated
        increment) and a ``tangent`` such that d f_mean / du = tangent / 2 in the solver's sense
        (what a Python loop of the energy-consistent scheme needs: the tests' reference).
    step(committed, f_next, dt, scheme, control) -> (u, v, a, f_int, trial_state, iterations) or
        None: the whole Newton loop of one step of ``scheme`` (``Newmark.committed`` and
        ``Newmark.control`` give the other arguments; f_int is the step's internal force, its
        exact mean for the energy-consistent scheme); None when Newton fails.
        ``beamdamp.nonlinear.core.CoreBeam.step`` compiles it from the core law's point kernel.
    run(committed, dt, scheme, n_steps, forces, point, control) -> records: optional, many such
        steps and their energy accounts in one compiled call (what :meth:`Newmark.advance` calls;
        ``committed`` is updated in place).
    roundoff(u) -> float: optional, the round-off of f_int at u (N, e.g. eps ||abs(K) abs(u)||): a
        floor of the Python loops' residual test (``PythonStep``), for a stiffness whose products
        cancel to far below their terms (the 2D section: eps ||abs(K) abs(u)|| ~ 1e-6 ||f_int||).

    Example: ``CoreBeam(beam, law).structure()``.
    """

    M: Any
    internal: Callable
    energy: Callable
    C: Any = None
    solver: Callable | None = None
    mass_solve: Callable | None = None
    internal_mean: Callable | None = None
    step: Callable | None = None
    run: Callable | None = None
    roundoff: Callable | None = None


# --------------------------------------------------------------------------------------------
# results


@dataclass
class Energy:
    """Energies (J) at one instant; ``balance_error`` is |numerical| / work_in."""

    work_in: float
    kinetic: float
    elastic: float
    dissipated: float
    viscous: float
    algorithmic: float = 0.0

    @property
    def numerical(self) -> float:
        """Energy not accounted for: work_in - (kinetic + elastic + dissipated + viscous + algorithmic)."""
        return self.work_in - (self.kinetic + self.elastic + self.dissipated + self.viscous + self.algorithmic)

    @property
    def balance_error(self) -> float:
        scale = max(abs(self.work_in), self.kinetic + self.elastic + self.dissipated + self.viscous)
        return abs(self.numerical) / scale if scale > 0.0 else 0.0

    def as_dict(self) -> dict:
        return {"work_in": self.work_in, "kinetic": self.kinetic, "elastic": self.elastic,
                "dissipated": self.dissipated, "viscous": self.viscous, "algorithmic": self.algorithmic,
                "numerical": self.numerical, "balance_error": self.balance_error}


ENERGY_FIELDS = ("work_in", "kinetic", "elastic", "dissipated", "viscous", "algorithmic")


@dataclass
class Result:
    """Time histories of an :func:`integrate` run, sampled every ``record_every`` steps.

    t (n_rec,), u/v/a (n_rec, n) or the output of ``observe``, energy arrays (n_rec,) in J,
    newton (n_steps,) iterations per step, final (u, v, a, state, Energy), stats dict.
    """

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    observed: list
    work_in: np.ndarray
    kinetic: np.ndarray
    elastic: np.ndarray
    dissipated: np.ndarray
    viscous: np.ndarray
    newton: np.ndarray
    final: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)

    @property
    def energy(self) -> Energy:
        return self.final["energy"]


class NewtonDivergence(RuntimeError):
    """Newton's method did not converge within max_iter even after the allowed step halvings."""


# --------------------------------------------------------------------------------------------
# stepper


class Newmark:
    """Step-by-step Newmark/HHT integrator holding (t, u, v, a, state) and the energy accounts.

    ``step(dt)`` advances one step (with automatic halving into sub-steps if Newton fails or, when
    ``error_tol`` is set, if the Zienkiewicz-Xie local error estimate
    e = dt^2 |beta - 1/6| |a_{n+1} - a_n| exceeds error_tol * max|u|).

    Example: ``nm = Newmark(core.structure(), u0, v0, state0=core.initial_state()); nm.step(1e-5)``.
    """

    def __init__(self, structure: Structure, u0, v0, state0=None, force: Callable | None = None,
                 scheme: Scheme | None = None, rtol: float = 1e-9, etol: float = 1e-14,
                 max_iter: int = 25, max_halvings: int = 8, error_tol: float | None = None,
                 t0: float = 0.0, reuse_rate: float = 0.03):
        self.s = structure
        self.scheme = scheme or average_acceleration()
        self.force = force
        self.rtol, self.etol, self.max_iter = float(rtol), float(etol), int(max_iter)
        self.max_halvings = int(max_halvings)
        self.error_tol = error_tol
        if self.rtol <= 0.0:
            raise ValueError(f"rtol = {rtol!r} must be > 0 (relative Newton residual tolerance)")
        self.reuse_rate = float(reuse_rate)
        if not 0.0 <= self.reuse_rate < 1.0:
            raise ValueError(f"reuse_rate = {reuse_rate!r} must be in [0, 1) (residual reduction below "
                             "which the Newton matrix is refactorised; 0: full Newton)")
        self.t = float(t0)
        self.u = np.array(u0, dtype=float).ravel()
        self.v = np.array(v0, dtype=float).ravel()
        n = self.u.size
        if self.v.size != n:
            raise ValueError(f"v0 has {self.v.size} entries, u0 has {n}: they must match")
        self.state = state0
        if structure.step is None:
            raise ValueError("the structure has no step (a CoreBeam's structure() compiles one from its law)")
        self.f_ext = self._force(self.t)
        f_int, _, self.state = self.s.internal(self.u, self.state)
        self.f_int = np.asarray(f_int, dtype=float)
        M = self.s.M
        rhs = self.f_ext - self.f_int - self._Cv(self.v)
        if self.s.mass_solve is not None:
            self.a = np.asarray(self.s.mass_solve(rhs), dtype=float)
        elif sp.issparse(M):
            self.a = spla.splu(sp.csc_matrix(M)).solve(rhs)
        else:
            self.a = np.linalg.solve(np.atleast_2d(M), rhs)
        stored, dissipated = self.s.energy(self.u, self.state)
        self._Mv = M @ self.v
        kin = 0.5 * float(self.v @ self._Mv)
        # a bound of ||M||_2 (largest row sum of |M|): scales the round-off floor of the inertia term
        self._M_norm = float(np.max(np.abs(M.sparse if hasattr(M, "sparse") else M) @ np.ones(self.u.size)))
        self.dissipated0 = float(dissipated)
        self.acc = Energy(work_in=kin + float(stored), kinetic=kin, elastic=float(stored),
                          dissipated=0.0, viscous=0.0)
        self.n_newton_total = 0
        self.n_substeps = 0
        self.max_local_error = 0.0

    # ---- helpers
    def _force(self, t: float) -> np.ndarray:
        if self.force is None:
            return np.zeros_like(self.u)
        return np.asarray(self.force(t), dtype=float)

    def _Cv(self, v: np.ndarray) -> np.ndarray:
        C = self.s.C
        return np.zeros_like(v) if C is None else C @ v

    def committed(self) -> dict:
        """The committed step as the structure's ``step`` and ``run`` read it: u, v, a, f_int, f_ext,
        Mv (M v), state, acc (the Energy fields as an array, in ENERGY_FIELDS order), dissipated0."""
        acc = self.acc
        return {"u": self.u, "v": self.v, "a": self.a, "f_int": self.f_int, "f_ext": self.f_ext,
                "Mv": self._Mv, "state": self.state, "dissipated0": self.dissipated0,
                "acc": np.array([getattr(acc, k) for k in ENERGY_FIELDS])}

    def control(self) -> dict:
        """The Newton tolerances as the structure's ``step`` and ``run`` read them."""
        return {"rtol": self.rtol, "etol": self.etol, "max_iter": self.max_iter, "reuse_rate": self.reuse_rate,
                "M_norm": self._M_norm}

    def _try_step(self, dt: float):
        """One Newton-solved step of size dt from the committed state (the structure's ``step``);
        returns the trial (u, v, a, f_int, f_next, state, iterations) or None."""
        f_next = self._force(self.t + dt)
        out = self.s.step(self.committed(), f_next, dt, self.scheme, self.control())
        return None if out is None else (*out[:4], f_next, *out[4:])

    def step(self, dt: float, _depth: int = 0) -> int:
        """Advance by dt (sub-stepping when needed); returns the Newton iterations used."""
        if not dt > 0.0:
            raise ValueError(f"dt = {dt!r} must be > 0 (time step in s)")
        trial = self._try_step(dt)
        if trial is not None and self.error_tol is not None:
            est = dt * dt * abs(self.scheme.beta - 1.0 / 6.0) * np.max(np.abs(trial[2] - self.a))
            scale = max(np.max(np.abs(trial[0])), np.max(np.abs(self.u)), 1e-300)
            if est > self.error_tol * scale and _depth < self.max_halvings:
                trial = None
            else:
                self.max_local_error = max(self.max_local_error, est / scale)
        if trial is None:
            if _depth >= self.max_halvings:
                raise NewtonDivergence(
                    f"Newton did not converge at t = {self.t:.6g} s even with dt = {dt:.3g} s "
                    f"after {_depth} halvings; reduce the time step or the excitation")
            self.n_substeps += 1
            return self.step(0.5 * dt, _depth + 1) + self.step(0.5 * dt, _depth + 1)
        u, v, a, f_int, f_next, state, iters = trial
        du = u - self.u
        M = self.s.M
        work = float(du @ (0.5 * (self.f_ext + f_next)))
        visc = 0.0
        if self.s.C is not None:
            visc = float(du @ (self.s.C @ (0.5 * (self.v + v))))
        v_old = self.v
        self.u, self.v, self.a, self.f_int, self.f_ext, self.state = u, v, a, f_int, f_next, state
        self.t += dt
        stored, dissipated = self.s.energy(u, state)
        acc = self.acc
        acc.work_in += work
        acc.viscous += visc
        Mv = M @ v
        if self.scheme.discrete_gradient and self.scheme.theta:
            acc.algorithmic += self.scheme.theta * float((v - v_old) @ (Mv - self._Mv))
        self._Mv = Mv
        acc.kinetic = 0.5 * float(v @ Mv)
        acc.elastic = float(stored)
        acc.dissipated = float(dissipated) - self.dissipated0
        self.n_newton_total += iters
        return iters

    @property
    def compiled(self) -> bool:
        """Whether :meth:`advance` can run: the structure has ``run`` and the step size is fixed
        (no ``error_tol``)."""
        return self.s.run is not None and self.error_tol is None

    def advance(self, dt: float, n_steps: int, point: int = -1) -> dict:
        """Up to n_steps steps of size dt in one compiled call; the records of the steps done.

        Same steps and accounts as n_steps calls of :meth:`step` (the external force is sampled at
        the end of each step). Stops early before a step whose Newton iterations fail (the caller
        then calls ``step(dt)``, which halves it). Returns a dict of arrays over the k steps done:
        t (k,), u (k, n), gamma and tau (k,) of core point ``point`` (if >= 0), energy (k, 6:
        :class:`Energy`'s fields in order), newton (k,). Needs :attr:`compiled`.
        """
        if not self.compiled:
            raise RuntimeError("advance needs a structure with run and no error_tol; use step()")
        if not dt > 0.0:
            raise ValueError(f"dt = {dt!r} must be > 0 (time step in s)")
        times = np.empty(int(n_steps))
        t = self.t
        for k in range(times.size):          # accumulated as step() does, so both paths agree
            t += dt
            times[k] = t
        forces = (np.stack([self._force(t) for t in times]) if self.force is not None and times.size
                  else np.zeros((0, self.u.size)))
        acc = self.acc
        committed = self.committed()
        rec = self.s.run(committed, dt, self.scheme, times.size, forces, point, self.control())
        done = rec["newton"].size
        if done:
            self.u, self.v, self.a, self.f_int, self.f_ext = (committed[k] for k in ("u", "v", "a", "f_int", "f_ext"))
            self._Mv, self.state = committed["Mv"], committed["state"]
            for k, x in zip(ENERGY_FIELDS, committed["acc"]):
                setattr(acc, k, float(x))
            self.t = float(times[done - 1])
            self.n_newton_total += int(rec["newton"].sum())
        rec["t"] = times[:done]
        return rec

    def energy(self) -> Energy:
        """A copy of the current energy accounts."""
        a = self.acc
        return Energy(a.work_in, a.kinetic, a.elastic, a.dissipated, a.viscous, a.algorithmic)


# --------------------------------------------------------------------------------------------
# the Newton loops of both schemes in Python: the step of a structure without a compiled kernel
# (beamdamp.plane2d.transient: sparse matrices) and the reference the compiled steps are checked
# against (tests/granular/reference_newmark.py)


def default_solver(M, C, tangent, c_m: float, c_c: float, c_k: float):
    """Factorise J = c_m M + c_c C + c_k K_t (sparse LU or dense LU) and return its solve."""
    J = c_m * M + c_k * tangent
    if C is not None and c_c != 0.0:
        J = J + c_c * C
    if sp.issparse(J):
        return spla.splu(sp.csc_matrix(J)).solve
    J = np.atleast_2d(np.asarray(J, dtype=float))
    import scipy.linalg as sla

    lu = sla.lu_factor(J)
    return lambda rhs: sla.lu_solve(lu, rhs)


def _converged(rnorm, r, scale, floor, it, du, energy0, control) -> bool:
    """The Newton stopping test of both Python loops: the residual norm ``rnorm`` below the round-off
    floor (``_ROUNDOFF`` scale + ``floor``: no iteration can improve it), or below rtol scale with the
    energy test |du . r| <= etol |du_1 . r_1| of the last correction du (before the first correction,
    it = 1, the residual alone decides)."""
    if rnorm <= _ROUNDOFF * scale + floor:
        return True
    return rnorm <= control["rtol"] * scale and (it == 1 or abs(du @ r) <= control["etol"] * energy0)


def _correction(r, rnorm, r_prev, it, solve, energy0, control, factorise):
    """The Newton correction du = J^-1 r of both Python loops: ``factorise()`` (a new solve) at the
    first iteration and whenever the residual fell by less than the factor ``reuse_rate``, else the
    kept ``solve``; ``energy0`` = |du_1 . r_1| of the first correction. Returns (solve, du, energy0)."""
    if it == 1 or rnorm > control["reuse_rate"] * r_prev:
        solve = factorise()
    du = solve(r)
    if energy0 is None:
        energy0 = abs(du @ r)
    return solve, du, energy0


def _Cv_of(C, v):
    return np.zeros_like(v) if C is None else C @ v


class PythonStep:
    """``Structure.step`` in Python for the structure ``s``: the Newton loops of both schemes with the
    structure's own ``internal`` / ``internal_mean`` / ``solver`` (read at call time; module
    docstring for the tests). Example: ``s = Structure(...); s.step = PythonStep(s)``."""

    def __init__(self, s):
        self.s = s

    def __call__(self, committed, f_next, dt, scheme, control):
        if scheme.discrete_gradient:
            return self.mean(committed, f_next, dt, scheme, control)
        return self.hht(committed, f_next, dt, scheme, control)

    def mean(self, c, f_next, dt, scheme, control):
        """One step of the energy-consistent (discrete-gradient) scheme; the trial or None."""
        s = self.s
        M, C = s.M, s.C
        u_n, v_n = c["u"], c["v"]
        f_mean = 0.5 * (c["f_ext"] + f_next)
        th = scheme.theta
        # u_{n+1} - u_n = dt ((1/2 - theta) v_n + (1/2 + theta) v_{n+1}).  The unknown is the
        # correction delta to the constant-velocity predictor u_n + dt v_n: then v = v_n + c_v delta
        # and a = c_m delta exactly, with no difference of nearly equal velocities (whose round-off,
        # times c_m M, used to be the residual's floor at small dt)
        c_v = 1.0 / (dt * (0.5 + th))
        c_m, c_c = c_v / dt, 0.5 * c_v
        u_pred = u_n + dt * v_n
        delta = np.zeros_like(u_n)
        energy0 = None
        solve = du = r_prev = None
        # the scale of the forces: the load and the last step's internal force (|M a| and |f_int|
        # of the converged step are within 2x of these; the predictor's own f_int is not a good
        # scale: stiff high modes in dt v_n inflate it)
        scale = max(_norm(f_mean), _norm(c["f_int"]), 1e-300)
        floor = c_m * control["M_norm"] * (2.0 * dt * _norm(v_n)) * _INERTIA_ROUNDOFF
        if s.roundoff is not None:
            floor += s.roundoff(u_pred)
        for it in range(1, control["max_iter"] + 1):
            u = u_pred + delta
            v = v_n + c_v * delta
            a = c_m * delta
            f_int, tangent, trial = s.internal_mean(u_n, u, c["state"])
            Ma = M @ a
            r = f_mean - Ma - f_int - (0.5 * _Cv_of(C, v + v_n) if C is not None else 0.0)
            rnorm = _norm(r)
            if not math.isfinite(rnorm):          # NaN or inf anywhere in r
                return None
            if _converged(rnorm, r, scale, floor, it, du, energy0, control):
                return u, v, a, f_int, trial, it - 1
            solve, du, energy0 = _correction(r, rnorm, r_prev, it, solve, energy0, control,
                                             lambda: s.solver(M, C, tangent, c_m, c_c, 0.5))
            r_prev = rnorm
            delta = delta + du
        return None

    def hht(self, c, f_next, dt, scheme, control):
        """One Newton-solved HHT-alpha step of size dt from the committed state; the trial or None."""
        s = self.s
        al, be, ga = scheme.alpha, scheme.beta, scheme.gamma
        M, C = s.M, s.C
        u_n, v_n, a_n = c["u"], c["v"], c["a"]
        f_alpha = (1.0 + al) * f_next - al * c["f_ext"]
        hist = -al * (c["f_int"] + _Cv_of(C, v_n)) if al != 0.0 else 0.0
        c_m = 1.0 / (be * dt * dt)
        c_c = (1.0 + al) * ga / (be * dt)
        c_k = 1.0 + al
        # constant-velocity predictor: a_n carries the undamped high-frequency content of the
        # mesh (omega dt >> 1), which a constant-acceleration predictor amplifies (measured: 3.9
        # instead of 3.0 Newton iterations per step on a Dahl-core beam).  The increment is the
        # unknown: c_m (u - u_n - dt v_n) would lose digits to cancellation.
        step_u = dt * v_n
        energy0 = None
        solve = du = r_prev = None
        inertia_floor = None
        for it in range(1, control["max_iter"] + 1):
            u = u_n + step_u
            a = c_m * (step_u - dt * v_n) - (0.5 / be - 1.0) * a_n
            v = v_n + dt * ((1.0 - ga) * a_n + ga * a)
            f_int, tangent, trial = s.internal(u, c["state"])
            f_int = np.asarray(f_int, dtype=float)
            Ma = M @ a
            r = f_alpha - Ma - (1.0 + al) * (f_int + _Cv_of(C, v)) - hist
            if not math.isfinite(_norm(r)):       # NaN or inf anywhere in r
                return None
            scale = max(_norm(Ma), _norm(f_int), _norm(f_alpha), _norm(c["f_int"]), 1e-300)
            if inertia_floor is None:
                # round-off of the inertia term c_m M (du - dt v_n), the usual limit at small dt
                inertia_floor = c_m * _norm(M @ (np.abs(step_u) + dt * np.abs(v_n))) * _INERTIA_ROUNDOFF
                if s.roundoff is not None:
                    inertia_floor += s.roundoff(u)
            rnorm = _norm(r)
            if _converged(rnorm, r, scale, inertia_floor, it, du, energy0, control):
                return u, v, a, f_int, trial, it - 1
            solve, du, energy0 = _correction(r, rnorm, r_prev, it, solve, energy0, control,
                                             lambda: s.solver(M, C, tangent, c_m, c_c, c_k))
            r_prev = rnorm
            step_u = step_u + du
        return None


def integrate(structure: Structure, u0, v0, dt: float, n_steps: int, state0=None,
              force: Callable | None = None, scheme: Scheme | None = None,
              record_every: int = 1, observe: Callable | None = None, record_fields: bool = True,
              progress: bool = False, **newton) -> Result:
    """Integrate n_steps of size dt (s) from (u0, v0); see the module docstring for the equations.

    ``observe(nm) -> anything`` is called at every recorded instant (e.g. a tip deflection);
    ``record_fields=False`` skips storing full u, v, a (long runs of large models).
    Extra keywords go to :class:`Newmark` (rtol, etol, max_iter, max_halvings, error_tol, reuse_rate).

    Example: ``integrate(core.structure(), u0, v0, dt=1e-5, n_steps=1000).energy.balance_error`` is
    ~1e-13 with the energy-consistent scheme.
    """
    n_steps = int(n_steps)
    if n_steps < 1:
        raise ValueError(f"n_steps = {n_steps} must be >= 1")
    record_every = int(record_every)
    if record_every < 1:
        raise ValueError(f"record_every = {record_every} must be >= 1")
    nm = Newmark(structure, u0, v0, state0=state0, force=force, scheme=scheme, **newton)
    n_rec = n_steps // record_every + 1
    n = nm.u.size
    shape = (n_rec, n) if record_fields else (n_rec, 0)
    U, V, A = np.empty(shape), np.empty(shape), np.empty(shape)
    T = np.empty(n_rec)
    E = {k: np.empty(n_rec) for k in ("work_in", "kinetic", "elastic", "dissipated", "viscous")}
    observed = []
    iters = np.zeros(n_steps, dtype=np.int32)

    def record(j: int) -> None:
        T[j] = nm.t
        if record_fields:
            U[j], V[j], A[j] = nm.u, nm.v, nm.a
        for k in E:
            E[k][j] = getattr(nm.acc, k)
        if observe is not None:
            observed.append(observe(nm))

    record(0)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="step", desc="transient", leave=False)
    j = 1
    for k in range(n_steps):
        iters[k] = nm.step(dt)
        if (k + 1) % record_every == 0:
            record(j)
            j += 1
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return Result(t=T[:j], u=U[:j], v=V[:j], a=A[:j], observed=observed,
                  work_in=E["work_in"][:j], kinetic=E["kinetic"][:j], elastic=E["elastic"][:j],
                  dissipated=E["dissipated"][:j], viscous=E["viscous"][:j], newton=iters,
                  final={"u": nm.u, "v": nm.v, "a": nm.a, "state": nm.state, "energy": nm.energy()},
                  stats={"scheme": nm.scheme.name, "newton_total": nm.n_newton_total,
                         "substeps": nm.n_substeps, "max_local_error": nm.max_local_error})
