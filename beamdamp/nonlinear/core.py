"""A sandwich beam whose core follows a history-dependent shear law, ready for Newmark.

Internal force and consistent tangent (docs/dev/contracts.md), with gamma_q = B_core u::

    f_int(u) = K_faces u + B_core^T (w_core * tau_q),     K_t = K_faces + B_core^T diag(w_core * G_t,q) B_core

where (tau_q, G_t,q) come from ``law.update(state, gamma_q)`` (exact over the increment from the
committed state).  Energies (J): stored = 1/2 u K_faces u + sum_q w_core psi_q (the law's free
energy), dissipated = sum_q w_core D_q (its accumulated dissipation density).

The Newton matrix c_m M + c_c C + c_k K_t is symmetric positive definite (the Dahl tangent is >= 0
and the mass is definite), so each Newton step is one banded Cholesky solve (``kernels``)
in a reverse Cuthill-McKee ordering; the band is assembled in Numba, its core part element by
element from precomputed products w_q B_qi B_qj (``kernels.add_core_band``), so no sparse matrix is
built per iteration.

Example::

    core = CoreBeam(beam, DahlLaw(G_E=2e6, G_D=8e6, mu_D=0.25, P=3e4))
    s = core.structure()                      # a newmark.Structure
    r = integrate(s, u0, 0 * u0, dt=1e-5, n_steps=1000, state0=core.initial_state())
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

from beamdamp.newmark import Structure
from beamdamp.nonlinear import kernels
from beamdamp.nonlinear.kernels import (NewtonControl, Records, StepOps, StepScheme, StepState, assemble_band,
                                        band_cholesky, band_matvec, band_solve, csr_matvec, make_stepper, mean_stress)


_NOT_PD = "Newton matrix not positive definite (banded Cholesky)"
_NO_KERNEL = ("the core law {} has no point kernel (kernel()): it cannot be integrated in time; use a modal or "
              "frequency-response analysis")


class FastCSR:
    """A CSR matrix whose ``@`` with a vector runs in a Numba kernel (no scipy call overhead).

    ``A @ x`` for a 1D float x; anything else falls back to scipy. ``sparse`` is the scipy matrix.
    Example: ``FastCSR(beam.M) @ v``.
    """

    def __init__(self, A):
        self.sparse = sp.csr_matrix(A, dtype=float)
        self.sparse.sort_indices()
        self.shape = self.sparse.shape
        self._args = (self.sparse.indptr, self.sparse.indices, self.sparse.data)

    def __matmul__(self, x):
        if isinstance(x, np.ndarray) and x.ndim == 1 and x.dtype == np.float64:
            y = np.empty(self.shape[0])
            csr_matvec(*self._args, np.ascontiguousarray(x), y)
            return y
        return self.sparse @ x


class CoreBeam:
    """Beam1D + core law: internal force, tangent, energies and a banded Newton solver (SI).

    ``beam``: a ``beamdamp.beam1d.Beam1D``; ``law``: a constitutive law with ``update`` (called
    with ``check=False`` on the solver's own strain arrays), ``free_energy``, ``initial_state``;
    ``C``: optional viscous damping matrix (N s/m) on the free dofs.
    """

    def __init__(self, beam, law, C=None):
        self.beam, self.law = beam, law
        self._M = sp.csr_matrix(beam.M)
        self._Kf = sp.csr_matrix(beam.K_faces)
        self._B = sp.csr_matrix(beam.B_core)
        self._C = None if C is None else sp.csr_matrix(C)
        self.w = np.asarray(beam.w_core, dtype=float)
        self._build_band()
        self.M, self.Kf, self.B = FastCSR(self._M), FastCSR(self._Kf), FastCSR(self._B)
        self.Bt = FastCSR(self._B.T)
        # one product gives both K_faces u and gamma_q = B u (each kernel call costs ~2 us)
        self._KfB = FastCSR(sp.vstack([self._Kf, self._B]))
        self._n = self._Kf.shape[0]
        self.C = None if C is None else FastCSR(self._C)
        self._last = (None, None, None, None)   # last trial: (state, free energy, u, K_faces u)
        self._kfu_key, self._kfu = None, None
        self._mass_lu = None
        self._cache_key, self._cache = None, None
        # the compiled steps: the law's point kernel (None for a law without one: no time stepping)
        self.kernel = law.kernel() if hasattr(law, "kernel") else None
        self.stepper = None if self.kernel is None else make_stepper(law)
        # gamma_q from u in the band ordering: B's rows with their entries in B's own order, so that
        # the products (and hence the strains) are bit for bit those of ``gamma``; a Dahl point at a
        # zero increment takes the two-sided tangent, at +-1 ulp a one-sided one
        csr = lambda A: (A.indptr, A.indices, A.data)
        B = self.B.sparse
        B_band = sp.csr_matrix((B.data, self.iperm[B.indices], B.indptr), shape=B.shape)
        Bt_band = B_band.T.tocsr()
        Bt_band.sort_indices()
        band_C = np.zeros((0, self.bw + 1)) if self.band_C is None else self.band_C
        self._ops_arrays = (self.band_M, self.band_Kf, band_C, *csr(B_band), *csr(Bt_band), *self.scatter,
                            np.ascontiguousarray(self.w.ravel()))
        self._step_ops = None
        self._work = kernels.step_work(self._n, self.w.size, self.bw)

    # ------------------------------------------------------------------ public operators
    @property
    def strain_operator(self):
        """B_core (scipy CSR, n_q x n): core shear strain gamma_q = B_core u at the quadrature points."""
        return self.B.sparse

    @property
    def mass_matrix(self):
        """M (scipy CSR, kg) on the free dofs."""
        return self.M.sparse

    @property
    def face_stiffness(self):
        """K_faces (scipy CSR, N/m) on the free dofs."""
        return self.Kf.sparse

    # ------------------------------------------------------------------ banded machinery
    def _build_band(self) -> None:
        n = self._M.shape[0]
        pattern = (abs(self._M) + abs(self._Kf) + abs(self._B.T) @ abs(self._B)).tocsr()
        if self._C is not None:
            pattern = pattern + abs(self._C)
        perm = reverse_cuthill_mckee(pattern, symmetric_mode=True)
        self.perm = perm
        self.iperm = np.empty_like(perm)
        self.iperm[perm] = np.arange(n)
        Pm = pattern[perm][:, perm].tocoo()
        self.bw = int(np.max(np.abs(Pm.row - Pm.col)))
        self.band_M = self._to_band(self._M)
        self.band_Kf = self._to_band(self._Kf)
        self.band_C = None if self._C is None else self._to_band(self._C)
        # P maps w_core * G_t (n_q,) to the band of B^T diag(.) B, in the permuted ordering
        Bp = self._B[:, perm].tocsr()
        rows, cols, vals = [], [], []
        u = self.bw
        for q in range(Bp.shape[0]):
            lo, hi = Bp.indptr[q], Bp.indptr[q + 1]
            idx, b = Bp.indices[lo:hi], Bp.data[lo:hi]
            I, J = np.meshgrid(idx, idx, indexing="ij")
            keep = I <= J
            rows.append((J * (u + 1) + (u + I - J))[keep])
            vals.append(np.outer(b, b)[keep])
            cols.append(np.full(keep.sum(), q))
        P = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=((u + 1) * n, Bp.shape[0]))
        # the weights folded in; the kernels use its element groups (add_core_band)
        self.scatter = self._scatter_groups(P @ sp.diags(self.w))
        self._flat = (self.band_M.ravel(), self.band_Kf.ravel(),
                      np.zeros(0) if self.band_C is None else self.band_C.ravel())   # read only if c_c != 0

    @staticmethod
    def _scatter_groups(P):
        """``kernels.add_core_band``'s groups from P (CSC: band entries x core points, P G_t = the
        core's band): runs of consecutive points whose band entries all lie in the largest one's
        (an element's points; a point where a shape function's derivative vanishes has fewer)."""
        P = P.tocsc()
        P.sort_indices()
        nq = P.shape[1]
        cols = [P.indices[P.indptr[q]:P.indptr[q + 1]] for q in range(nq)]
        group_ptr, entry_ptr, coef_ptr, index, coef = [0], [0], [0], [], []
        q = 0
        while q < nq:
            union, m = cols[q], 1
            while q + m < nq:
                grown = np.union1d(union, cols[q + m])
                if grown.size > max(union.size, cols[q + m].size):
                    break
                union, m = grown, m + 1
            block = P[union][:, q:q + m].toarray()   # (entries, points), zeros where a point has none
            index.append(union)
            coef.append(block.ravel())              # [entry, point] row-major
            q += m
            group_ptr.append(q)
            entry_ptr.append(entry_ptr[-1] + union.size)
            coef_ptr.append(coef_ptr[-1] + block.size)
        as_int = lambda x: np.asarray(x, dtype=np.int64)
        return (as_int(group_ptr), as_int(entry_ptr), as_int(coef_ptr),
                as_int(np.concatenate(index)), np.concatenate(coef).astype(float))

    def _to_band(self, A) -> np.ndarray:
        """Transposed upper band storage abt[j, u + i - j] = A[i, j] (i <= j), RCM ordering."""
        n = A.shape[0]
        Ap = sp.csr_matrix(A)[self.perm][:, self.perm].tocoo()
        keep = Ap.row <= Ap.col
        abt = np.zeros((n, self.bw + 1))
        np.add.at(abt, (Ap.col[keep], self.bw + Ap.row[keep] - Ap.col[keep]), Ap.data[keep])
        return abt

    def band(self, tangent_q, c_m=0.0, c_c: float = 0.0, c_k: float = 1.0) -> np.ndarray:
        """Band of c_m M + c_c C + c_k K_t(tangent_q), K_t = K_faces + B^T diag(w tangent_q) B, in the
        RCM ordering (transposed upper storage; complex when tangent_q or c_m is: the
        equivalent-linear K(G*) - sigma M is ``band(G_q, -sigma)``)."""
        bM, bKf, bC = self._flat
        dtype = np.result_type(np.asarray(tangent_q).dtype, np.asarray(c_m).dtype, float)
        out = np.empty(bM.size, dtype=dtype)
        assemble_band(bM, bKf, bC, dtype.type(c_m), float(c_c) if self.band_C is not None else 0.0, float(c_k),
                      *self.scatter, np.ascontiguousarray(tangent_q, dtype=dtype), out)
        return out.reshape(self.band_M.shape)

    def solver(self, M, C, tangent_q, c_m: float, c_c: float, c_k: float):
        """``newmark.Structure.solver``: banded Cholesky of the Newton matrix; returns solve(rhs)."""
        ab = self.band(tangent_q, c_m, c_c, c_k)
        if band_cholesky(ab):
            raise np.linalg.LinAlgError(_NOT_PD)
        perm, iperm = self.perm, self.iperm

        def solve(rhs):
            x = np.ascontiguousarray(rhs, dtype=float)[perm]
            band_solve(ab, x)
            return x[iperm]

        return solve

    def mass_solve(self, rhs: np.ndarray) -> np.ndarray:
        """M^-1 rhs (initial accelerations)."""
        if self._mass_lu is None:
            self._mass_lu = spla.splu(sp.csc_matrix(self._M))
        return self._mass_lu.solve(rhs)

    # ------------------------------------------------------------------ mechanics
    def initial_state(self):
        """The law's virgin state at every core quadrature point."""
        return self.law.initial_state(self.w.shape)

    def gamma(self, u: np.ndarray) -> np.ndarray:
        """Core shear strain at the quadrature points, gamma_q = B_core u."""
        return self.B @ u

    def internal(self, u: np.ndarray, state):
        """(f_int, tangent_q, trial_state) at u from the committed ``state`` (module docstring), the
        core by the law's point kernel (``kernels.update_template``, as the compiled steps)."""
        if self.stepper is None:
            raise ValueError(_NO_KERNEL.format(type(self.law).__name__))
        g1 = np.ascontiguousarray(self.B @ u, dtype=float)
        gamma, z, diss = self.law.internal_variables(state)
        tau, tangent, psi, d = (np.empty(g1.size) for _ in range(4))
        z1 = np.empty_like(z)
        self.stepper.update(self.kernel.params, gamma, g1, z, z1, tau, tangent, psi, d)
        trial = self.law.state_from(g1, z1, diss + d, g1.shape)
        return self.Kf @ u + self.Bt @ (self.w * tau), tangent, trial

    def internal_mean(self, u_n: np.ndarray, u: np.ndarray, state):
        """Exact mean internal force over the straight path u_n -> u (energy-consistent scheme).

        Core: tau_mean,q = (Delta psi_q + Delta D_q) / Delta gamma_q, the mean of the law's stress
        along the increment (it integrates exactly), with d tau_mean/d gamma = (tau_1 - tau_mean)/
        Delta gamma >= 0; for |Delta gamma| below round-off the trapezoid (tau_0 + tau_1)/2 and
        G_t/2.  Faces: K_faces (u_n + u)/2.  Returns (f_mean, 2 d tau_mean/d gamma, trial_state)
        (the solver is called with c_k = 1/2, see newmark.Structure).
        """
        law = self.law
        g0 = state.gamma
        KB = self._KfB @ u
        Kfu, g1 = KB[: self._n], KB[self._n:]
        # the increment of dissipation comes from a zeroed account: D_1 - D_0 of the accumulated
        # values would lose digits to D_0 on long runs and the quotient below would be noisy
        zero = np.zeros_like(state.dissipated)
        tau1, G1, trial = law.update(state._replace(dissipated=zero), g1, check=False)
        d_diss = trial.dissipated
        trial = trial._replace(dissipated=state.dissipated + d_diss)
        psi0, tau0 = self._committed(state)
        psi1 = law.free_energy(trial)
        tau_m, tan_m = np.empty_like(g1), np.empty_like(g1)
        mean_stress(np.ascontiguousarray(g0, dtype=float), g1, np.ascontiguousarray(tau0, dtype=float),
                    np.ascontiguousarray(tau1, dtype=float), np.ascontiguousarray(G1, dtype=float),
                    np.ascontiguousarray(psi0, dtype=float), np.ascontiguousarray(psi1, dtype=float),
                    np.ascontiguousarray(d_diss, dtype=float), kernels.MEAN_REL, tau_m, tan_m)
        f = 0.5 * (self._Kfu_of(u_n) + Kfu) + self.Bt @ (self.w * tau_m)
        self._last = (trial, psi1, u, Kfu)
        return f, 2.0 * tan_m, trial

    def _Kfu_of(self, u_n):
        """K_faces u_n of the committed displacement (the last accepted trial's product)."""
        last = self._last
        if last[0] is not None and last[2] is u_n:
            self._kfu_key, self._kfu = u_n, last[3]
        if self._kfu_key is not u_n:
            # the compiled step's own product (band, RCM ordering): a resumed run then repeats the
            # uninterrupted one bit for bit
            Kfu = np.empty(self._n)
            band_matvec(self.band_Kf, np.ascontiguousarray(u_n, dtype=float)[self.perm], Kfu)
            self._kfu_key, self._kfu = u_n, Kfu[self.iperm]
        return self._kfu

    def _committed(self, state):
        """(free energy, stress) of a committed state, cached: Newton evaluates many trials from it."""
        if self._cache_key is not state:
            self._cache_key = state
            psi = self._last[1] if self._last[0] is state else self.law.free_energy(state)
            self._cache = (psi, self.law.stress(state))
        return self._cache

    def point_values(self, state, point: int) -> tuple[float, float]:
        """(gamma, tau in Pa) of core point ``point`` in a committed state (what a transient records)."""
        return state.gamma[point], np.ravel(self.law.stress(state))[point]

    def energy(self, u: np.ndarray, state):
        """(stored, dissipated) in J: faces' strain energy + core free energy; core dissipation."""
        last = self._last
        if last[0] is state and last[2] is u:          # the accepted trial: products known
            psi, Kfu = last[1], last[3]
        else:
            psi, Kfu = self.law.free_energy(state), self.Kf @ u
        return 0.5 * float(u @ Kfu) + float(self.w @ psi), float(self.w @ state.dissipated)

    # ------------------------------------------------------------------ compiled step
    @staticmethod
    def _scheme(dt, scheme) -> tuple:
        """(the stepper's scheme key, StepScheme) of a newmark.Scheme."""
        kind = "energy-consistent" if scheme.discrete_gradient else "hht"
        return kind, StepScheme(float(dt), float(scheme.theta), float(scheme.alpha), float(scheme.beta),
                                float(scheme.gamma))

    def _step_state(self, committed: dict) -> StepState:
        """The committed Newmark fields (a dict, newmark.Newmark._committed) as a StepState in the
        band ordering (its core arrays may be the committed state's own: read only)."""
        p = self.perm
        gamma, z, diss = self.law.internal_variables(committed["state"])
        vec = lambda k: np.asarray(committed[k], dtype=float)[p]
        # the committed stress and free energy by the law's own functions (the kernel's formulas)
        psi, tau = self._committed(committed["state"])
        flat = lambda x: np.array(x, dtype=float).ravel()
        return StepState(vec("u"), vec("v"), vec("a"), vec("f_int"), vec("f_ext"), vec("Mv"),
                         self._Kfu_of(committed["u"])[p], gamma, z, diss, flat(psi), flat(tau))

    def step(self, committed: dict, f_next, dt, scheme, control) -> tuple | None:
        """``newmark.Structure.step``: one Newton-solved step of ``scheme`` (a newmark.Scheme), compiled.

        ``committed``: the Newmark fields (u, v, a, f_int, f_ext, state); ``control``: its
        tolerances (rtol, etol, max_iter, reuse_rate, M_norm). Returns (u, v, a, f_int, trial_state,
        iterations), f_int the step's internal force (energy-consistent: its exact mean), or None
        when Newton fails (the caller halves the step).
        """
        n, nq = self._n, self.w.size
        p, ip = self.perm, self.iperm
        state = committed["state"]
        kind, sch = self._scheme(dt, scheme)
        c = self._step_state(committed)
        out = StepState(*(np.empty(n) for _ in range(7)), np.empty(nq), np.empty_like(c.z), np.empty(nq),
                        np.empty(nq), np.empty(nq))
        it = self.stepper.step[kind](self._ops, self._work, self.kernel.params, sch, NewtonControl(**control), c,
                                     np.ascontiguousarray(np.asarray(f_next, dtype=float)[p]), out)
        if it == kernels.NOT_POSITIVE_DEFINITE:
            raise np.linalg.LinAlgError(_NOT_PD)
        if it < 0:
            return None
        shape = np.shape(state.gamma)
        trial = self.law.state_from(out.g, out.z, c.diss + out.diss, shape)
        u, Kfu = out.u[ip], out.Kfu[ip]
        self._last = (trial, out.psi.reshape(shape), u, Kfu)
        return u, out.v[ip], out.a[ip], out.f[ip], trial, int(it)

    def run(self, committed: dict, dt, scheme, n_steps, forces, point, control) -> dict:
        """``newmark.Structure.run``: up to n_steps steps of ``scheme`` in one compiled call (see
        ``Newmark.advance``); ``committed`` (the Newmark fields and ``acc``, the accounts) is updated
        in place. A step whose Newton iterations fail is left to the caller (``Newmark.step``
        halves it or reports the error). Returns the records of the steps done."""
        n = self._n
        p, ip = self.perm, self.iperm
        shape = np.shape(committed["state"].gamma)
        kind, sch = self._scheme(dt, scheme)
        c0 = self._step_state(committed)
        # the run takes the states packed (kernels.run_template): c's arrays are views of ``packed``
        packed = kernels.packed_state(n, self.w.size, c0.z.shape[1])
        c = kernels.unpacked_state.py_func(*packed)
        for x, y in zip(c, c0):
            x[...] = y
        acc = np.array(committed["acc"], dtype=float)
        forces_band = np.ascontiguousarray(forces[:, p], dtype=float) if forces.shape[0] else np.zeros((0, n))
        rec = Records(np.empty((n_steps, n)), np.zeros(n_steps), np.zeros(n_steps), np.empty((n_steps, acc.size)),
                      np.zeros(n_steps, dtype=np.int32))
        args = (self._ops, self._work, self.kernel.params, sch, NewtonControl(**control))
        trial = kernels.packed_state(n, self.w.size, c0.z.shape[1])
        t = kernels.unpacked_state.py_func(*trial)
        done, _ = self.stepper.run[kind](self.stepper.run_step(kind, *args, c, t), *args, forces_band, *packed, *trial,
                                         acc, float(committed["dissipated0"]), ip, int(point), rec)
        if done:
            committed.update(u=c.u[ip], v=c.v[ip], a=c.a[ip], f_int=c.f[ip], f_ext=c.f_ext[ip], Mv=c.Mv[ip], acc=acc,
                             state=self.law.state_from(c.g, c.z, c.diss, shape))
            self._kfu_key, self._kfu = committed["u"], c.Kfu[ip]
        return {k: x[:done] for k, x in rec._asdict().items()}

    @property
    def _ops(self) -> StepOps:
        """The compiled steps' StepOps, built on first use (it compiles the band kernels)."""
        if self._step_ops is None:
            self._step_ops = kernels.step_ops(*self._ops_arrays)
        return self._step_ops

    @property
    def factorisations(self) -> int:
        """Newton-matrix factorisations done by the compiled steps so far."""
        return int(self._work.key[3])

    def structure(self) -> Structure:
        """This beam as a ``newmark.Structure``: the compiled steps of its law's point kernel, and
        the pieces the Python reference loops of the tests use (internal, internal_mean, solver)."""
        if self.stepper is None:
            raise ValueError(_NO_KERNEL.format(type(self.law).__name__))
        return Structure(M=self.M, C=self.C, internal=self.internal, energy=self.energy,
                         solver=self.solver, mass_solve=self.mass_solve, internal_mean=self.internal_mean,
                         step=self.step, run=self.run)
