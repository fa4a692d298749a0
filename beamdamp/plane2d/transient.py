"""``transient`` for ``[model] kind = "plane2d"``: the 2D section in time, through the shared stepper.

M a + f_int(u, history) = f(t) on the free dofs of a ``Plane2D`` model, integrated by
``beamdamp.newmark.Newmark`` (the energy-consistent scheme or HHT-alpha, sub-stepping, energy
accounts, the recorders of ``beamdamp.nonlinear.transient.simulate``) with the Newton loops of
``newmark.PythonStep`` on sparse matrices (SuperLU): the banded compiled steps of beam1d do not
apply to the 2D mesh. The cores:

- **elastic** (``model = "elastic"``): f_int = K u, K = sum_j G_j K_j; the Newton matrix
  c_m M + c_k K is factorised once per (c_m, c_k) and kept.
- **granular** (a Dahl law, any n_D and G_NL): at each core quadrature point the
  continuum law of docs/theory-law.md, Sec. 12, with the tensor Dahl element
  (``constitutive.continuum.dahl_tensor_increment``, exact over each straight increment: the
  exponential form for n_D = 1, the power form u1^(1 - n_D) = u0^(1 - n_D) - (1 - n_D) a of the 1D
  law along the increment otherwise) and the cubic term as the potential psi_NL = G_NL (e:e)^2
  (``constitutive.continuum.cubic_shear_increment``; G_NL gamma^3 in simple shear):

      sigma = K tr(eps) I + 2 G_E e + s_D + s_NL,
      psi = K tr(eps)^2/2 + G_E e:e + s_D:s_D/(4 G_D) + G_NL (e:e)^2

  (stress increments about the prestressed state -P0 I, whose work is not booked; friction limit
  c = mu_D P0). In simple shear it is the 1D law exactly. The energy-consistent
  scheme takes the exact mean stress over the step (linear parts at the mid-step strain, s_D,mean,
  s_NL,mean), so du . f_mean = Delta psi + D at every point. The Newton matrix takes at each point
  the exact derivative of that mean (bulk K, G_E, and the 4 x 4 deviator tangents T of the Dahl
  element and the cubic term; not symmetric), assembled as B^T diag(w D_q) B; SuperLU with pivoting.
- **plane stress** (granular cores): e_yy is a local unknown per point, Newton on sigma_yy = 0 (the
  step's mean sigma_yy for the energy-consistent scheme, the end's for HHT), the Newton matrix the
  point tangent condensed on sigma_yy = 0.
- **Masing/Iwan** (a ``MasingLaw``, also the masing-split law of ``beamdamp material from-grains``),
  either plane: sigma = K tr(eps) I + s, s the law's whole deviator from the tensor Iwan law
  (``constitutive.masing_tensor.tensor_increment``: Jenkins elements with a von Mises cap, exact
  over each straight increment, and the elastic branch G_E(A), A = max gamma_eq), its exact mean and
  full 4 x 4 tangents (d s = T d(de)); psi = K tr(eps)^2/2 + the law's ``tensor_free_energy``. The
  state keeps the law's internal variables (``TensorState.z``). No pressure coupling (the law has
  no friction limit mu_D p): refused in one line.
- **pressure-coupled granular** (``pressure_coupling = true``, a Dahl law): the friction limit is
  c = mu_D max(p, 0) at the point's own mean stress p = P0 - K tr eps, linear in time along each
  step; ``constitutive.continuum.dahl_tensor_increment_pressure`` integrates it in
  ``PRESSURE_SUBSTEPS`` substeps (the friction limit of each one's midpoint, as the 1D
  prescribed-pressure integration: the same numbers in simple shear), with the exact tangent of
  that discrete map, including t_p = d s_D / d p1 (the Newton matrix gains -K (P^T W t_p) m^T). The
  stress stays sigma = K tr eps I + 2 G_E e + s_D + s_NL and psi as above: the pressure moves only the
  friction limit, so D = s_D,mean : Delta e - Delta psi_D >= 0 and the balance closes as uncoupled.
  The least p each point reached is kept in the state (``p_min``); ``transient_summary`` reports it
  and warns where it reached 0 (unjammed: no friction limit there; finite answers).

A viscoelastic core (G* = G(1 + i eta)) has no time-domain form in beam1d either: refused with the
same line.

Example::

    core = Plane2DCore(model)                        # elastic core
    nm = Newmark(core.structure(), u0, v0, state0=core.initial_state(), scheme=energy_consistent(0.005))
    nm.step(dt)
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from constitutive.continuum import contract
from beamdamp.newmark import PythonStep, Structure
from beamdamp.nonlinear.core import FastCSR
from beamdamp.nonlinear.recorders import VtkFrames


_EPS = float(np.finfo(float).eps)
# engineering strain (eps_xx, eps_yy, eps_zz, gamma) -> deviator (xx, yy, zz, xz), the tensor
# metric (A : B = A^T W B), P^T W P and m m^T (m = (1, 1, 1, 0): the trace); plane strain drops eps_yy
_W = np.array([1.0, 1.0, 1.0, 2.0])
_P4 = np.array([[2 / 3, -1 / 3, -1 / 3, 0.0], [-1 / 3, 2 / 3, -1 / 3, 0.0], [-1 / 3, -1 / 3, 2 / 3, 0.0],
                [0.0, 0.0, 0.0, 0.5]])
_PWP4 = _P4.T @ (_W[:, None] * _P4)
_PW4 = _P4.T * _W[None, :]
_M4 = np.array([1.0, 1.0, 1.0, 0.0])
_MM4 = np.outer(_M4, _M4)
# plane stress: Newton on sigma_yy = 0 per point, to round-off of the point's stresses
_LOCAL_ITERATIONS, _LOCAL_RTOL = 30, 1e-13
# substeps of the pressure-coupled increment (the friction limit frozen at each one's midpoint):
# at 100 steps per period p moves by ~6 % of its swing per step; 2 substeps are measured against 8
# in docs/plane2d.md (Transient, pressure coupling)
PRESSURE_SUBSTEPS = 2
# a Masing/Iwan law's parameters hold at the pressure they were calibrated at: nothing in it is mu_D p
_IWAN_NO_COUPLING = ("model.pressure_coupling = true needs a core law with a friction limit mu_D p (a Dahl law): "
                     "a {} has none (its G_max, gamma_r hold at the calibrated pressure); set it to false")


class _CoreStep(NamedTuple):
    """A step's deviatoric stresses at the core points beyond 2 G_E e (Pa, (n_q, 4)): the Dahl
    element's new state ``s_D1``, the end stress ``s1`` = s_D1 + s_NL(e1) and its exact mean over the
    step ``s_mean`` (Dahl element plus cubic term), the Dahl ``dissipation`` (J/m^3), and the
    tangents (T (n_q, 4, 4), t_p (n_q, 4) or None) of s1 and s_mean: d s = T d(de) + t_p d p1."""

    s_D1: np.ndarray
    s1: np.ndarray
    s_mean: np.ndarray
    dissipation: np.ndarray
    end_tangent: tuple
    mean_tangent: tuple


class TensorState(NamedTuple):
    """Committed state of the core points: engineering shear strain ``gamma`` (gamma_xz), the
    strains ``e_xx``, ``e_zz``, the Dahl deviator ``s_D`` (n_q, 4: xx, yy, zz, xz, Pa)
    the accumulated ``dissipated`` energy per volume (J/m^3), ``p_min``, the least mean stress
    p = P0 - K tr eps each point has reached at the committed steps (Pa; granular core, else 0),
    ``e_yy``, the out-of-plane strain of a granular core in plane stress (0 in plane strain), and
    ``z``, the internal variables of a Masing/Iwan core (``constitutive.masing_tensor``; (n_q, 0)
    otherwise, an array so that a checkpoint stores it; ``s_D`` is then the law's whole deviator)."""

    gamma: np.ndarray
    e_xx: np.ndarray
    e_zz: np.ndarray
    s_D: np.ndarray
    dissipated: np.ndarray
    p_min: np.ndarray
    e_yy: np.ndarray
    z: np.ndarray


def _splu(J):
    """SuperLU of the symmetric positive definite Newton matrix (symmetric ordering, no pivoting)."""
    return spla.splu(sp.csc_matrix(J), permc_spec="MMD_AT_PLUS_A",
                     options={"SymmetricMode": True, "DiagPivotThresh": 0.0}).solve


class Plane2DCore:
    """The time-domain internal force of a ``Plane2D`` model and its core (module docstring).

    ``model``: ``beamdamp.plane2d.model.Plane2D``; ``law``: None or a linear-elastic law (the model's
    own layers), a ``constitutive.DahlLaw`` (any n_D, G_NL) or a ``constitutive.masing.MasingLaw``
    with ``bulk_modulus`` K (Pa), either plane. ``timings``: seconds spent in point kernels, assembly (Newton matrix data),
    factorisations, solves and the sparse products (the benchmark's cost breakdown).

    Example: ``Plane2DCore(model, DahlLaw(G_E=18e6, G_D=39e6, mu_D=0.14, P=3e4), bulk_modulus=121e6)``.
    """

    def __init__(self, model, law=None, bulk_modulus: float | None = None, pressure_coupling: bool = False,
                 substeps: int = PRESSURE_SUBSTEPS) -> None:
        from beamdamp.plane2d.granular import point_operators

        self.model, self.law = model, law
        # a Masing/Iwan core: the tensor Iwan law of constitutive.masing_tensor (no friction limit mu_D p)
        self.iwan = law is not None and hasattr(law, "gamma_r") and getattr(law, "hysteretic", False)
        self.granular = law is not None and (hasattr(law, "mu_D") or self.iwan)
        self.timings = dict.fromkeys(("point_kernels", "assembly", "factorisation", "solve", "products"), 0.0)
        self.factorisations = 0
        self.M = FastCSR(model.M)
        ops = point_operators(model, model.core)
        self.w = ops["w"]
        self._B = sp.vstack([ops["E_xx"], ops["E_zz"], ops["G_xz"]]).tocsr()   # (3 n_q, n): eps_xx, eps_zz, gamma
        self._nq = self.w.size
        if self.granular:
            self.plane_stress = model.plane == "stress"
        if self.iwan:
            if pressure_coupling:
                raise ValueError(_IWAN_NO_COUPLING.format(type(law).__name__))
            self.K = float(bulk_modulus)
            # the law returns the whole deviatoric stress (elements and its elastic branch G_E(A))
            self.G_E, self.P0, self.pressure_coupling, self.substeps = 0.0, 0.0, False, 0
            self.G_NL = 0.0
            self.c = float(law.backbone_discrete(law.gamma_r))     # a stress scale (plane stress's tolerance)
        elif self.granular:
            self.K = float(bulk_modulus)
            self.G_E, self.G_D, self.c = float(law.G_E), float(law.G_D), float(law.threshold)
            self.P0, self.mu_D = float(law.P), float(law.mu_D)
            self.n_D, self.G_NL = float(law.n_D), float(law.G_NL)
            self.pressure_coupling, self.substeps = bool(pressure_coupling), int(substeps)
        if self.granular:
            self.Kf = FastCSR(model.stiffness(G_core=0.0))
            # the point tangents D_q (3 x 3 in eps_xx, eps_zz, gamma) as one block-diagonal matrix
            nq = self._nq
            i, j = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
            self._D_rows = (i.ravel()[:, None] * nq + np.arange(nq)).ravel()
            self._D_cols = (j.ravel()[:, None] * nq + np.arange(nq)).ravel()
            self._Bsp, self._BtSp = self._B, self._B.T.tocsr()
            self._KfB = FastCSR(sp.vstack([self.Kf.sparse, self._B]))
            self._Bt = FastCSR(self._B.T)
        else:
            if pressure_coupling:
                raise ValueError("model.pressure_coupling = true needs a granular (Dahl-law) core: an elastic core "
                                 "has no friction limit mu_D p to move")
            self.pressure_coupling = False
            self.Kf = FastCSR(model.stiffness())                     # the whole linear K
            self.G_core = float(np.real(model.layers[model.core].G))
        self._lu_key, self._lu = None, None
        self._mass_lu = None
        self._absK = None

    # ------------------------------------------------------------------ state and records
    def initial_state(self) -> TensorState:
        z = np.zeros(self._nq)
        p = np.full(self._nq, self.P0) if self.granular else z.copy()
        iv = np.zeros((self._nq, 0))
        if self.iwan:
            from constitutive.masing_tensor import tensor_initial_state

            iv = tensor_initial_state(self.law, self._nq)
        return TensorState(z.copy(), z.copy(), z.copy(), np.zeros((self._nq, 4)), z.copy(), p, z.copy(), iv)

    def gamma(self, u: np.ndarray) -> np.ndarray:
        """Core shear strain gamma_xz at the points of the free-dof vector ``u``."""
        return (self._B @ u)[2 * self._nq:]

    def point_values(self, state: TensorState, point: int) -> tuple[float, float]:
        """(gamma_xz, tau_xz in Pa) of core point ``point`` in a committed state."""
        g = float(state.gamma[point])
        if not self.granular:
            return g, self.G_core * g
        return g, float(self.G_E * g + self._shear_stress(state)[point, 3])

    def point_stresses(self, state: TensorState) -> dict[str, np.ndarray]:
        """sigma_xx, sigma_zz, tau_xz and the mean stress increment p - P0 = -(tr sigma)/3 (Pa) at
        the core points of a committed state."""
        from constitutive.continuum import deviator

        tr, dev = deviator(state.e_xx, state.e_yy, state.e_zz, state.gamma)
        if not self.granular:
            lam = float(np.real(self.model.layers[self.model.core].lame(self.model.plane)))
            G = self.G_core
            sxx, szz = lam * tr + 2 * G * state.e_xx, lam * tr + 2 * G * state.e_zz
            syy = 0.0 if self.model.plane == "stress" else self._lam3() * tr
            return {"stress_xx": sxx, "stress_zz": szz, "stress_xz": G * state.gamma,
                    "mean_stress": -(sxx + syy + szz) / 3.0}
        s = 2.0 * self.G_E * dev + self._shear_stress(state, dev)
        return {"stress_xx": self.K * tr + s[:, 0], "stress_zz": self.K * tr + s[:, 2], "stress_xz": s[:, 3],
                "mean_stress": -self.K * tr}

    def transient_summary(self, state: TensorState) -> tuple[dict, list[str]]:
        """(summary.json ``pressure_coupling``, warnings) of a run ending in ``state``: the model, the
        least core mean stress p_min = min over points and committed steps of P0 - K tr eps (Pa) and
        the count of points where it reached <= 0 (unjammed: no friction limit there while p <= 0,
        the answers stay finite), with a warning naming them; without coupling the warning says
        that the law held p = P0 through that swing."""
        if not self.granular:
            return {"enabled": False, "model": "elastic core: no friction limit"}, []
        if self.iwan:
            return {"enabled": False, "model": f"{type(self.law).__name__} core: no friction limit mu_D p"}, []
        p_min = float(state.p_min.min())
        n_off = int(np.count_nonzero(state.p_min <= 0.0))
        out = {"enabled": self.pressure_coupling,
               "model": (f"friction limit mu_D max(p, 0), p = P0 - K tr eps at each core point along each step "
                         f"(P0 = {self.P0:g} Pa, K = {self.K:g} Pa, {self.substeps} substeps per step)"
                         if self.pressure_coupling else
                         f"friction limit mu_D P at the constant confining pressure P = {self.P0:g} Pa (uncoupled)"),
               "p_min_pa": p_min, "p_min_over_P0": p_min / self.P0, "unjammed_points": n_off,
               "points": int(self._nq)}
        warnings = []
        if n_off:
            what = ("the packing unjammed there (friction limit 0 while p <= 0; finite answers)"
                    if self.pressure_coupling else
                    "model.pressure_coupling = false held p = P0: the law did not see this swing")
            warnings.append(f"the core's mean stress p = P0 - K tr eps reached {p_min:.3g} Pa <= 0 at {n_off} of "
                            f"{self._nq} core points; {what}")
        return out, warnings

    def _shear_stress(self, state: TensorState, dev: np.ndarray | None = None) -> np.ndarray:
        """s_D + s_NL(e) (Pa, (n_q, 4)) of a committed granular state: the deviatoric stress beyond
        2 G_E e (``constitutive.continuum.cubic_shear_stress`` for G_NL != 0)."""
        from constitutive.continuum import cubic_shear_stress, deviator

        if self.G_NL == 0.0:
            return state.s_D
        if dev is None:
            dev = deviator(state.e_xx, state.e_yy, state.e_zz, state.gamma)[1]
        return state.s_D + cubic_shear_stress(dev, self.G_NL)

    def _lam3(self) -> float:
        nu = self.model.layers[self.model.core].nu
        return 2.0 * self.G_core * nu / (1.0 - 2.0 * nu)

    # ------------------------------------------------------------------ mechanics
    def _strains(self, u):
        t0 = time.perf_counter()
        if self.granular:
            KB = self._KfB @ u
            n = self.model.n
            Kfu, e = KB[:n], KB[n:]
        else:
            Kfu, e = None, self._B @ u
        self.timings["products"] += time.perf_counter() - t0
        nq = self._nq
        return Kfu, e[:nq], e[nq:2 * nq], e[2 * nq:]

    def _point_step(self, state, tr0, dev0, exx, eyy, ezz, gam):
        """The law's step at every core point from the committed ``state`` to the strain (exx, eyy,
        ezz, gam): (tr1, dev1, p1, ``_CoreStep``) with the increments of ``constitutive.continuum``
        (the Dahl element, plus the cubic term for G_NL != 0)."""
        from constitutive.continuum import (cubic_shear_increment, dahl_tensor_increment,
                                            dahl_tensor_increment_pressure, deviator)

        tr1, dev1 = deviator(exx, eyy, ezz, gam)
        p1 = self.P0 - self.K * tr1
        if self.iwan:                     # the tensor Iwan law: the whole deviatoric stress, its internal variables
            from constitutive.masing_tensor import tensor_increment

            return tr1, dev1, p1, tensor_increment(self.law, state.z, dev0, dev1 - dev0)
        if self.pressure_coupling:        # the friction limit mu_D p at p = P0 - K tr eps along the step
            d = dahl_tensor_increment_pressure(state.s_D, dev1 - dev0, self.G_D, self.mu_D, self.P0 - self.K * tr0,
                                               p1, self.substeps, self.n_D)
            end, mean = d.end_tangent, d.mean_tangent
        else:
            d = dahl_tensor_increment(state.s_D, dev1 - dev0, self.G_D, self.c, self.n_D)
            end, mean = (d.end_tangent, None), (d.mean_tangent, None)
        s1, s_mean = d.s1, d.s_mean
        if self.G_NL != 0.0:
            nl = cubic_shear_increment(dev0, dev1, self.G_NL)
            s1, s_mean = s1 + nl.s1, s_mean + nl.s_mean
            end, mean = (end[0] + nl.end_tangent, end[1]), (mean[0] + nl.mean_tangent, mean[1])
        return tr1, dev1, p1, _CoreStep(d.s1, s1, s_mean, d.dissipation, end, mean)

    def _increment(self, u, state, mean: bool):
        """Point values of the straight increment from the committed ``state`` to ``u``. In plane
        stress e_yy solves sigma_yy = 0 at every point (Newton, the point tangent's yy entry): the
        mean sigma_yy of the step for the energy-consistent scheme (``mean``: then sigma_yy does no
        work over the step and the balance closes), the end sigma_yy for HHT."""
        from constitutive.continuum import deviator

        Kfu, exx, ezz, gam = self._strains(u)
        t0 = time.perf_counter()
        tr0, dev0 = deviator(state.e_xx, state.e_yy, state.e_zz, state.gamma)
        eyy = state.e_yy.copy() if self.plane_stress else np.zeros_like(exx)
        G_el, scale = (self.G_E, 2.0) if mean else (2.0 * self.G_E, 1.0)
        for it in range(_LOCAL_ITERATIONS if self.plane_stress else 1):
            tr1, dev1, p1, step = self._point_step(state, tr0, dev0, exx, eyy, ezz, gam)
            if not self.plane_stress:
                break
            if mean:
                s_yy = self.K * 0.5 * (tr0 + tr1) + self.G_E * (dev0[:, 1] + dev1[:, 1]) + step.s_mean[:, 1]
            else:
                s_yy = self.K * tr1 + 2.0 * self.G_E * dev1[:, 1] + step.s1[:, 1]
            sig = self.K * np.abs(tr1) + 2.0 * self.G_E * np.abs(dev1).max(axis=1) + np.abs(step.s1).max(axis=1)
            if np.all(np.abs(s_yy) <= _LOCAL_RTOL * max(float(sig.max()), self.c)):
                break
            D4 = self._point_tangents(step.mean_tangent if mean else step.end_tangent, G_el, scale)
            eyy = eyy - scale * s_yy / D4[:, 1, 1]
        else:       # not reached: a NaN force, which the Newton loop answers by halving the step
            tr1, dev1, p1, step = self._point_step(state, tr0, dev0, exx, np.full_like(eyy, np.nan), ezz, gam)
        trial = TensorState(gam, exx, ezz, step.s1 if self.iwan else step.s_D1, state.dissipated + step.dissipation,
                            np.minimum(state.p_min, p1), eyy, step.z1 if self.iwan else state.z)
        self.timings["point_kernels"] += time.perf_counter() - t0
        return Kfu, (tr0, dev0), (tr1, dev1), step, trial

    def _core_force(self, tr, dev, s):
        """B^T (w sigma) of the point stresses sigma = K tr I + 2 G_E dev + s (s: the Dahl and cubic terms)."""
        t0 = time.perf_counter()
        s = 2.0 * self.G_E * dev + s
        vol = self.K * tr
        sig = np.concatenate([vol + s[:, 0], vol + s[:, 2], s[:, 3]]) * np.tile(self.w, 3)
        f = self._Bt @ sig
        self.timings["products"] += time.perf_counter() - t0
        return f

    def internal(self, u: np.ndarray, state):
        """(f_int, tangent, trial_state) at u from the committed ``state`` (newmark.Structure)."""
        if not self.granular:
            t0 = time.perf_counter()
            Ku = self.Kf @ u
            self.timings["products"] += time.perf_counter() - t0
            _, exx, ezz, gam = self._strains(u)
            return Ku, None, state._replace(gamma=gam, e_xx=exx, e_zz=ezz)
        Kfu, _, (tr1, dev1), step, trial = self._increment(u, state, mean=False)
        return Kfu + self._core_force(tr1, dev1, step.s1), (step.end_tangent, 2.0 * self.G_E, 1.0), trial

    def internal_mean(self, u_n: np.ndarray, u: np.ndarray, state):
        """Exact mean internal force over the straight path u_n -> u (energy-consistent scheme) and
        twice its derivative (the solver is called with c_k = 1/2): module docstring."""
        if not self.granular:
            t0 = time.perf_counter()
            f = self.Kf @ (0.5 * (u_n + u))
            self.timings["products"] += time.perf_counter() - t0
            _, exx, ezz, gam = self._strains(u)
            return f, None, state._replace(gamma=gam, e_xx=exx, e_zz=ezz)
        Kfu, (tr0, dev0), (tr1, dev1), step, trial = self._increment(u, state, mean=True)
        Kfu_n = self.Kf @ u_n
        f = 0.5 * (Kfu_n + Kfu) + self._core_force(0.5 * (tr0 + tr1), 0.5 * (dev0 + dev1), step.s_mean)
        return f, (step.mean_tangent, self.G_E, 2.0), trial

    def energy(self, u: np.ndarray, state):
        """(stored, dissipated) in J: strain energy of the faces (and of an elastic core), the core's
        free energy; the core's accumulated dissipation."""
        if not self.granular:
            return 0.5 * float(u @ (self.Kf @ u)), 0.0
        from constitutive.continuum import contract, cubic_shear_energy, deviator

        tr, dev = deviator(state.e_xx, state.e_yy, state.e_zz, state.gamma)
        if self.iwan:
            from constitutive.masing_tensor import tensor_free_energy

            psi = 0.5 * self.K * tr ** 2 + tensor_free_energy(self.law, state.z, dev)
        else:
            psi = (0.5 * self.K * tr ** 2 + self.G_E * contract(dev, dev)
                   + contract(state.s_D, state.s_D) / (4 * self.G_D))
            if self.G_NL != 0.0:
                psi = psi + cubic_shear_energy(dev, self.G_NL)
        return 0.5 * float(u @ (self.Kf @ u)) + float(self.w @ psi), float(self.w @ state.dissipated)

    def _point_tangents(self, tangent, G_el: float, scale: float) -> np.ndarray:
        """The point tangents D_q (n_q, 4, 4) in the engineering strains (eps_xx, eps_yy, eps_zz,
        gamma) D = K m m^T + scale [G_el P^T W P + P^T W T P - K (P^T W t_p) m^T], from the
        deviator's tangent (T, t_p) of ``_CoreStep`` (T = d s / d(de), t_p = d s / d p1 or None, p1 =
        P0 - K m . eps) or T alone (``constitutive.masing_tensor``); m = (1, 1, 1, 0), P the
        deviator map, W the tensor metric. The end (HHT): G_el = 2 G_E, scale 1; the mean
        (energy-consistent, solver called with c_k = 1/2): G_el = G_E, scale 2."""
        T, t_p = (tangent, None) if isinstance(tangent, np.ndarray) else tangent
        D = self.K * _MM4 + scale * (G_el * _PWP4 + _PW4 @ T @ _P4)
        if t_p is not None:
            D -= (scale * self.K) * ((t_p * _W) @ _P4)[:, :, None] * _M4[None, None, :]
        return D

    def _core_stiffness(self, tangent, G_el: float, scale: float) -> sp.csr_matrix:
        """B^T diag_q(w_q D_q) B with the in-plane point tangents D_q (3 x 3 in eps_xx, eps_zz,
        gamma): ``_point_tangents`` without its yy row and column (plane strain) or condensed on
        sigma_yy = 0, D_ij - D_iy D_yj / D_yy (plane stress)."""
        D4 = self._point_tangents(tangent, G_el, scale)
        k = [0, 2, 3]
        D = D4[:, k][:, :, k]
        if self.plane_stress:
            D = D - D4[:, k, 1][:, :, None] * D4[:, 1, k][:, None, :] / D4[:, 1, 1][:, None, None]
        data = (D.transpose(1, 2, 0) * self.w).ravel()
        nq3 = 3 * self._nq
        Dblk = sp.csr_matrix((data, (self._D_rows, self._D_cols)), shape=(nq3, nq3))
        return (self._BtSp @ (Dblk @ self._Bsp)).tocsr()

    def solver(self, M, C, tangent, c_m: float, c_c: float, c_k: float):
        """Sparse LU of the Newton matrix c_m M + c_k K_t; returns solve(rhs) (timed)."""
        if not self.granular and self._lu_key == (c_m, c_k):
            return self._timed(self._lu)
        t0 = time.perf_counter()
        if self.granular:
            J = c_k * (self.Kf.sparse + self._core_stiffness(*tangent)) + c_m * self.M.sparse
        else:
            J = c_k * self.Kf.sparse + c_m * self.M.sparse
        t1 = time.perf_counter()
        # the granular Newton matrix is not symmetric (the Dahl element's rank-one term): pivoting LU
        lu = spla.splu(sp.csc_matrix(J)).solve if self.granular else _splu(J)
        t2 = time.perf_counter()
        self.timings["assembly"] += t1 - t0
        self.timings["factorisation"] += t2 - t1
        self.factorisations += 1
        if not self.granular:
            self._lu_key, self._lu = (c_m, c_k), lu
        return self._timed(lu)

    def _timed(self, solve):
        def timed(rhs):
            t0 = time.perf_counter()
            x = solve(rhs)
            self.timings["solve"] += time.perf_counter() - t0
            return x

        return timed

    def roundoff(self, u: np.ndarray) -> float:
        """eps ||abs(K) abs(u)|| (N): the round-off of K u (faces' axial stiffness against a bending
        force: ~1e-6 of it), the floor of the Newton residual test."""
        if self._absK is None:
            K = self.Kf.sparse
            if self.iwan:          # the small-strain tangent 2 G_T I of the law
                T = np.broadcast_to(2.0 * self.law.G_T * np.eye(4), (self._nq, 4, 4)).copy()
                K = K + self._core_stiffness(T, 0.0, 1.0)
            elif self.granular:
                T = np.broadcast_to(2.0 * self.G_D * np.eye(4), (self._nq, 4, 4))
                K = K + self._core_stiffness((T, None), 2 * self.G_E, 1.0)
            self._absK = FastCSR(abs(K))
        return _EPS * float(np.linalg.norm(self._absK @ np.abs(u)))

    def mass_solve(self, rhs: np.ndarray) -> np.ndarray:
        """M^-1 rhs (initial accelerations)."""
        if self._mass_lu is None:
            self._mass_lu = _splu(self.M.sparse)
        return self._mass_lu(rhs)

    def structure(self) -> Structure:
        """This model as a ``newmark.Structure`` stepping with ``newmark.PythonStep``."""
        s = Structure(M=self.M, internal=self.internal, energy=self.energy, solver=self.solver,
                      mass_solve=self.mass_solve, internal_mean=self.internal_mean, roundoff=self.roundoff)
        s.step = PythonStep(s)
        return s


def plane2d_core(scene, model) -> Plane2DCore:
    """The ``Plane2DCore`` of a scene's plane2d model: its core law (a law without a point kernel,
    e.g. viscoelastic, refused in beam1d's words) and, for a granular core, the bulk modulus of
    ``beamdamp.plane2d.scene.core_bulk_modulus``."""
    from beamdamp.nonlinear.core import _NO_KERNEL
    from beamdamp.plane2d.scene import core_bulk_modulus

    law = scene.core.law
    name = f"materials.{scene.layers['core'].material}"
    if not hasattr(law, "kernel"):
        raise ValueError(f"{name}.model = {scene.core.model!r}: " + _NO_KERNEL.format(type(law).__name__))
    coupled = bool(scene.model.get("pressure_coupling", False))
    if coupled and not hasattr(law, "mu_D"):
        raise ValueError(f"model.pressure_coupling = true needs a core law with a friction limit mu_D P (a Dahl law); "
                         f"{name} is {type(law).__name__}"
                         + (" (its G_max, gamma_r hold at the calibrated pressure)" if hasattr(law, "gamma_r") else ""))
    if hasattr(law, "mu_D") or (getattr(law, "hysteretic", False) and hasattr(law, "gamma_r")):
        return Plane2DCore(model, law, core_bulk_modulus(scene, 'a plane2d transient'), pressure_coupling=coupled)
    return Plane2DCore(model)


class Plane2DFrames(VtkFrames):
    """``frames`` VTK frames of the deformed 2D mesh at evenly spaced steps
    (``beamdamp.output.vtk.write_plane2d_vtu``; the core elements' stresses are the element means
    of the point stresses of the committed state, ``dissipation_density`` the core's accumulated
    dissipation since t = 0, J/m^3, element mean; 0 in the faces), and at the end of a completed
    run ``transient.pvd`` over every frame present (``files``): beam1d's ``VtkFrames`` with the
    2D writer."""

    def __init__(self, outdir, core: Plane2DCore, frames: int):
        super().__init__(outdir, core.model, core.law, frames)
        self.core = core

    def mark(self, run) -> None:
        from beamdamp.output.vtk import write_plane2d_vtu

        if run.step not in self.steps:
            return
        model, core = self.core.model, self.core
        state, u = run.nm.state, run.nm.u
        in_core = np.flatnonzero(model.element_layer == model.core)
        w = core.w.reshape(in_core.size, -1)
        base = model.cell_fields(u)           # the faces' stresses from their own moduli
        fields = {"stress_xx": base["stress"][:, 0].real, "stress_zz": base["stress"][:, 1].real,
                  "stress_xz": base["stress"][:, 2].real, "mean_stress": base["mean_stress"].real,
                  "dissipation_density": np.zeros(model.element_layer.size)}
        points = core.point_stresses(state) | {"dissipation_density": state.dissipated}
        for name, values in points.items():
            fields[name] = fields[name].copy()
            fields[name][in_core] = (values.reshape(w.shape) * w).sum(axis=1) / w.sum(axis=1)
        folder = self.outdir / "transient"
        folder.mkdir(parents=True, exist_ok=True)
        write_plane2d_vtu(folder / f"frame_{run.step:08d}.vtu", model, u, cell_data=fields)
