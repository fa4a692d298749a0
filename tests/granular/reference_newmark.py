"""The Python Newton loops of the two schemes (energy-consistent, HHT-alpha): the reference the
compiled steps (beamdamp.nonlinear.kernels.make_stepper, CoreBeam.step) are checked against.

``PythonStep(structure)`` is a ``newmark.Structure.step`` written with the structure's own
``internal`` / ``internal_mean`` / ``solver`` (read at call time); ``Structure(**fields)`` a
``newmark.Structure`` that steps with it; ``reference(structure, **changes)`` a copy of a structure
(e.g. a CoreBeam's) stepping with it, without a compiled run.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from beamdamp import newmark
from beamdamp.newmark import _INERTIA_ROUNDOFF, _ROUNDOFF, _norm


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


def _Cv(C, v):
    return np.zeros_like(v) if C is None else C @ v


class PythonStep:
    """``Structure.step`` in Python for the structure ``s`` (module docstring)."""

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
        # the scale of the forces: the load and the last step's internal force (|M a| and |f_int|
        # of the converged step are within 2x of these; the predictor's own f_int is not a good
        # scale: stiff high modes in dt v_n inflate it)
        scale = max(_norm(f_mean), _norm(c["f_int"]), 1e-300)
        floor = c_m * control["M_norm"] * (2.0 * dt * _norm(v_n)) * _INERTIA_ROUNDOFF
        for it in range(1, control["max_iter"] + 1):
            u = u_pred + delta
            v = v_n + c_v * delta
            a = c_m * delta
            f_int, tangent, trial = s.internal_mean(u_n, u, c["state"])
            Ma = M @ a
            r = f_mean - Ma - f_int - (0.5 * _Cv(C, v + v_n) if C is not None else 0.0)
            rnorm = _norm(r)
            if not math.isfinite(rnorm):          # NaN or inf anywhere in r
                return None
            if rnorm <= _ROUNDOFF * scale + floor:
                return u, v, a, f_int, trial, it - 1
            if rnorm <= control["rtol"] * scale and (it == 1 or abs(du @ r) <= control["etol"] * energy0):
                return u, v, a, f_int, trial, it - 1
            if it == 1 or rnorm > control["reuse_rate"] * r_prev:
                solve = s.solver(M, C, tangent, c_m, c_c, 0.5)
            r_prev = rnorm
            du = solve(r)
            if energy0 is None:
                energy0 = abs(du @ r)
            delta = delta + du
        return None

    def hht(self, c, f_next, dt, scheme, control):
        """One Newton-solved HHT-alpha step of size dt from the committed state; the trial or None."""
        s = self.s
        al, be, ga = scheme.alpha, scheme.beta, scheme.gamma
        M, C = s.M, s.C
        u_n, v_n, a_n = c["u"], c["v"], c["a"]
        f_alpha = (1.0 + al) * f_next - al * c["f_ext"]
        hist = -al * (c["f_int"] + _Cv(C, v_n)) if al != 0.0 else 0.0
        c_m = 1.0 / (be * dt * dt)
        c_c = (1.0 + al) * ga / (be * dt)
        c_k = 1.0 + al
        # constant-velocity predictor: a_n carries the undamped high-frequency content of the
        # mesh (omega dt >> 1), which a constant-acceleration predictor amplifies (measured: 3.9
        # instead of 3.0 Newton iterations per step on a Dahl-core beam).  The increment is the
        # unknown: c_m (u - u_n - dt v_n) would lose digits to cancellation.
        step_u = dt * v_n
        energy0 = None
        inertia_floor = None
        for it in range(1, control["max_iter"] + 1):
            u = u_n + step_u
            a = c_m * (step_u - dt * v_n) - (0.5 / be - 1.0) * a_n
            v = v_n + dt * ((1.0 - ga) * a_n + ga * a)
            f_int, tangent, trial = s.internal(u, c["state"])
            f_int = np.asarray(f_int, dtype=float)
            Ma = M @ a
            r = f_alpha - Ma - (1.0 + al) * (f_int + _Cv(C, v)) - hist
            if not math.isfinite(_norm(r)):       # NaN or inf anywhere in r
                return None
            scale = max(_norm(Ma), _norm(f_int), _norm(f_alpha), _norm(c["f_int"]), 1e-300)
            if inertia_floor is None:
                # round-off of the inertia term c_m M (du - dt v_n), the usual limit at small dt
                inertia_floor = c_m * _norm(M @ (np.abs(step_u) + dt * np.abs(v_n))) * _INERTIA_ROUNDOFF
            rnorm = _norm(r)
            # below the round-off floor no iteration can improve the residual any further
            if rnorm <= _ROUNDOFF * scale + inertia_floor:
                return u, v, a, f_int, trial, it - 1
            # the energy test needs a correction; before the first one the residual alone decides
            if rnorm <= control["rtol"] * scale and (it == 1 or abs(du @ r) <= control["etol"] * energy0):
                return u, v, a, f_int, trial, it - 1
            if it == 1 or rnorm > control["reuse_rate"] * r_prev:
                solve = s.solver(M, C, tangent, c_m, c_c, c_k)
            r_prev = rnorm
            du = solve(r)
            if energy0 is None:
                energy0 = abs(du @ r)
            step_u = step_u + du
        return None


def Structure(**fields):
    """A newmark.Structure stepping with the Python loops (``solver`` default: sparse or dense LU)."""
    fields.setdefault("solver", default_solver)
    s = newmark.Structure(**fields)
    s.step = PythonStep(s)
    return s


def reference(structure, **changes):
    """A copy of ``structure`` (with ``changes``) stepping with the Python loops, without a run."""
    s = dataclasses.replace(structure, run=None, **changes)
    s.step = PythonStep(s)
    return s
