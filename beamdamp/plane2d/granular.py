"""Granular (Dahl-family or Masing/Iwan) cores in the 2D section model: equivalent-linear modes versus amplitude.

Continuum generalisation of the reduced law (docs/plane2d.md, "Granular cores"). At each core
quadrature point the harmonic strain amplitude eps (complex; 3D, with eps_yy = 0 in plane strain
and sigma_yy = 0 in plane stress) is split into its volumetric part tr eps and its deviator
e = eps - (tr eps / 3) I. The deviatoric stress follows the law at the equivalent shear strain
amplitude

    gamma_eq = sqrt(2 e : conj(e))  = sqrt(2 (|e_xx|^2 + |e_yy|^2 + |e_zz|^2) + |gamma_xz|^2),

which is the engineering shear strain gamma itself in simple shear (e_xz = gamma/2, the rest 0),
so that the law's first-harmonic complex modulus G*(gamma_eq) at the local pressure p (the law's
P, or P0 + dp with ``pressure_coupling``) gives s = 2 G* e; the bulk response is elastic,
p - P0 = -K tr eps (compression positive). In simple shear at constant pressure this is the 1D
law exactly. The in-plane Lame constant of the point follows from (K, G*) (``lame_from_bulk``).

The core stiffness is linear in the point values (lam_q, G_q) (b = width, w_q the quadrature
weight):

    K_core = b sum_q w_q [lam_q v_q v_q^T + G_q (2 a_q a_q^T + 2 c_q c_q^T + g_q g_q^T)]

with the point's strain rows a = d u_x, c = d w_z, g = d(u_z + w_x), v = a + c (the energy
(lam + 2G)(u_x^2 + w_z^2) + 2 lam u_x w_z + G gamma_xz^2 of ``beamdamp.plane2d.model``). The
per-point matrices are computed once from the core ``Basis`` of the model (shape-function
gradients at the quadrature points), so that an iteration re-assembles only the core's entries,
as two sparse matrix-vector products (``GranularCore2D.stiffness``); tested equal to the model's
forms with the same modulus field (``Plane2D.stiffness(G_q)`` at constant nu).

Equivalent-linear iteration (``GranularCore2D.amplitude_curves``), per mode and amplitude A (m,
``Plane2D.peak_deflection``: the tip deflection of a cantilever at the core's mid-height, else the
mode's largest deflection): scale the shape to A, gamma_eq and G*(gamma_eq) at every core point,
K(G*), and one step of residual inverse iteration phi <- phi - F^-1 (K - lambda M) phi with
lambda the (unconjugated) Rayleigh quotient and F a sparse LU of K - sigma M kept over passes
(refactorised at each amplitude and whenever the iteration slows down), until lambda changes by
less than ``tol``. frequency_hz = sqrt(Re lambda)/2 pi, loss_factor = Im lambda/Re lambda.

Example::

    core = GranularCore2D(model, law, bulk_modulus=121e6)
    curves = core.amplitude_curves([1e-5, 1e-4, 1e-3], modes=[1, 2])
    curves[0][2]["loss_factor"]
"""

from __future__ import annotations

import math
import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from beamdamp.plane2d.exact import lame_from_bulk


# relative distance of the factorised shift below the current eigenvalue estimate
SHIFT = 0.01


def equivalent_shear_strain(e_xx, e_yy, e_zz, gamma_xz) -> np.ndarray:
    """gamma_eq = sqrt(2 e : conj(e)) of the strain amplitudes (complex allowed; gamma_xz the
    engineering shear strain), e the deviator of eps = diag(e_xx, e_yy, e_zz) + gamma_xz/2 (xz):
    gamma_eq = sqrt(2 sum_i |eps_ii - tr/3|^2 + |gamma_xz|^2). Simple shear gives |gamma_xz|.
    For a proportional (in-phase) strain path it is the amplitude of sqrt(2 e(t):e(t)); otherwise
    sqrt(2) times its RMS value over a cycle.

    Example: ``equivalent_shear_strain(0, 0, 0, 1e-4)`` -> 1e-4."""
    e_xx, e_yy, e_zz = (np.asarray(a) for a in (e_xx, e_yy, e_zz))
    m = (e_xx + e_yy + e_zz) / 3.0
    return np.sqrt(2.0 * (np.abs(e_xx - m) ** 2 + np.abs(e_yy - m) ** 2 + np.abs(e_zz - m) ** 2)
                   + np.abs(np.asarray(gamma_xz)) ** 2)


def point_operators(model, layer: int) -> dict:
    """Strain operators at the quadrature points of ``layer``'s elements of a ``Plane2D``: sparse
    (n_points, n_free) ``E_xx`` = du/dx, ``E_zz`` = dw/dz, ``G_xz`` = du/dz + dw/dx (points ordered
    element by element as ``Basis.global_coordinates``), ``w`` = b dx per point (m^3), and the
    per-element arrays they are made of: strain rows ``a``, ``c``, ``g`` (n_el, n_qp, 18) over
    the element's dofs ``loc`` (n_el, 18: free-dof index or -1), ``w_local`` (n_el, n_qp)."""
    basis = model._layer_basis[layer]
    ed = np.asarray(basis.element_dofs)                       # (9, ne) scalar dofs
    nb, ne = ed.shape
    nq = basis.X.shape[1]
    gx = np.stack([np.asarray(basis.basis[i][0].grad[0]) for i in range(nb)], axis=-1)   # (ne, nq, nb)
    gz = np.stack([np.asarray(basis.basis[i][0].grad[1]) for i in range(nb)], axis=-1)
    w = model.width * np.asarray(basis.dx)
    free = -np.ones(model.n_total, dtype=np.int64)
    free[model.free_dofs] = np.arange(model.n)
    loc = np.concatenate([free[ed.T], free[ed.T + model.N]], axis=1)
    zero = np.zeros_like(gx)
    a, c, g = np.concatenate([gx, zero], -1), np.concatenate([zero, gz], -1), np.concatenate([gz, gx], -1)
    rows = np.broadcast_to(np.arange(ne * nq).reshape(ne, nq, 1), a.shape)
    cols = np.broadcast_to(loc[:, None, :], a.shape)
    ok = cols >= 0

    def op(vals):
        return sp.csr_matrix((vals[ok], (rows[ok], cols[ok])), shape=(ne * nq, model.n))

    return {"E_xx": op(a), "E_zz": op(c), "G_xz": op(g), "w": w.ravel(), "a": a, "c": c, "g": g,
            "loc": loc, "w_local": w}


def energy_density(lam, G, e_xx, e_zz, gamma_xz):
    """Twice the in-plane strain energy density (Pa) of the strain (e_xx, e_zz, gamma_xz), not
    conjugated (complex moduli and amplitudes: the bilinear form of K):
    lam (e_xx + e_zz)^2 + 2G (e_xx^2 + e_zz^2) + G gamma_xz^2. Example: ``energy_density(0, 1, 0, 0, 1)`` -> 1."""
    return lam * (e_xx + e_zz) ** 2 + 2.0 * G * (e_xx ** 2 + e_zz ** 2) + G * gamma_xz ** 2


class GranularCore2D:
    """The core of a ``Plane2D`` model with an amplitude-dependent law and an elastic bulk modulus
    ``bulk_modulus`` K (Pa): point strains, the law's moduli, the core stiffness assembled from
    per-point values, and the equivalent-linear curves (module docstring for the equations).

    ``law``: a law with ``complex_modulus(gamma_a)`` at its own pressure P (Pa) (its small-strain
    modulus ``G_small``: G_T of a Dahl law, ``beamdamp.nonlinear.transient.small_amplitude_modulus``);
    ``pressure_coupling`` (bool): the law's pressure moves with the local volumetric strain,
    p = P + dp, dp = -K tr eps, in the law's response ``constitutive.pressure`` (a Dahl law only).

    Example: ``GranularCore2D(model, DahlLaw(G_E=1e6, G_D=2e6, mu_D=0.2, P=3e4), 6e6)``."""

    def __init__(self, model, law, bulk_modulus: float, pressure_coupling: bool = False) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        K = float(bulk_modulus)
        if not (math.isfinite(K) and K > 0):
            raise ValueError(f"bulk modulus K must be > 0 Pa (got {bulk_modulus})")
        if pressure_coupling and not hasattr(law, "mu_D"):
            raise ValueError("model.pressure_coupling = true needs a core law with a friction limit mu_D P (a Dahl "
                             f"law: models dahl, granular, or a file holding one); got {type(law).__name__}")
        from beamdamp.nonlinear.transient import small_amplitude_modulus

        self.model, self.law, self.K = model, law, K
        self.G_small = float(small_amplitude_modulus(law, 1)[0])
        self.pressure_coupling = bool(pressure_coupling)
        self.P0 = float(getattr(law, "P", float("nan")))
        ops = point_operators(model, model.core)
        self.E_xx, self.E_zz, self.G_xz, self.w = ops["E_xx"], ops["E_zz"], ops["G_xz"], ops["w"]
        self.x, self.z = model.x_core, model.z_core
        # the faces' point strains: the Rayleigh quotient as a sum of point energies (phi^T K phi of the
        # assembled K loses ~eps lambda_max/lambda_1 ~ 1e-8 of lambda_1 to cancellation; this does not)
        self._faces = []
        for j, layer in enumerate(model.layers):
            if j != model.core:
                f = point_operators(model, j)
                self._faces.append((f, float(np.real(layer.lame(model.plane))), float(np.real(layer.G))))
        a, c, g, w, loc = ops["a"], ops["c"], ops["g"], ops["w_local"], ops["loc"]
        ne, nq = w.shape
        # per-point core matrices, laid on one pattern with the faces' stiffness and the mass
        lam_loc = w[..., None, None] * np.einsum("eqi,eqj->eqij", a + c, a + c)
        G_loc = w[..., None, None] * (2 * np.einsum("eqi,eqj->eqij", a, a) + 2 * np.einsum("eqi,eqj->eqij", c, c)
                                      + np.einsum("eqi,eqj->eqij", g, g))
        li, lj = np.broadcast_to(loc[:, None, :, None], lam_loc.shape), np.broadcast_to(loc[:, None, None, :],
                                                                                        lam_loc.shape)
        keep = (li >= 0) & (lj >= 0)
        n = model.n
        pair = li[keep] * n + lj[keep]
        point = np.broadcast_to(np.arange(ne * nq).reshape(ne, nq, 1, 1), lam_loc.shape)[keep]
        self.K_faces = model.stiffness(G_core=0.0).tocoo()
        M = model.M.tocoo()
        lin_f, lin_m = self.K_faces.row.astype(np.int64) * n + self.K_faces.col, M.row.astype(np.int64) * n + M.col
        pattern, inv = np.unique(np.concatenate([pair, lin_f, lin_m]), return_inverse=True)
        n_pair = pair.size
        n_pt = ne * nq
        self._P = sp.csr_matrix((np.concatenate([lam_loc[keep], G_loc[keep]]),
                                 (np.concatenate([inv[:n_pair], inv[:n_pair]]),
                                  np.concatenate([point, point + n_pt]))), shape=(pattern.size, 2 * n_pt))
        self._faces_data = np.bincount(inv[n_pair:n_pair + lin_f.size], weights=self.K_faces.data,
                                       minlength=pattern.size)
        self._mass_data = np.bincount(inv[n_pair + lin_f.size:], weights=M.data, minlength=pattern.size)
        self._indices = (pattern % n).astype(np.int32)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(pattern // n, minlength=n))]).astype(np.int32)
        self.M = model.M
        self.timings = {"setup_s": time.perf_counter() - t0, "setup_cpu_s": time.process_time() - c0}

    # ----------------------------------------------------------------- point values
    def point_strains(self, u: np.ndarray) -> dict[str, np.ndarray]:
        """Core point strain amplitudes of the free-dof vector ``u``: e_xx, e_zz, gamma_xz
        (engineering), per point (ordering of ``model.x_core``)."""
        return {"e_xx": self.E_xx @ u, "e_zz": self.E_zz @ u, "gamma_xz": self.G_xz @ u}

    def point_moduli(self, u: np.ndarray, G_q=None) -> dict[str, np.ndarray]:
        """At each core point for the amplitude ``u`` (m): gamma_eq (module docstring), the law's
        G* = G' + iG'' (Pa) there, the in-plane Lame constant lam (Pa) from (K, G*), the
        volumetric strain tr eps and the pressure amplitude dp = K |tr eps| (Pa).

        e_yy (plane stress: sigma_yy = 0) needs the point's moduli: it is taken with ``G_q`` (the
        current iterate's; default G_T) and gamma_eq, G* evaluated once (the iteration makes them
        consistent)."""
        s = self.point_strains(u)
        plane = self.model.plane
        G_prev = np.full(self.w.shape, complex(self.G_small)) if G_q is None else np.asarray(G_q)
        if plane == "strain":
            e_yy = np.zeros_like(s["e_xx"])
        else:                                    # sigma_yy = lam3 tr eps + 2 G e_yy = 0
            lam3 = self.K - 2.0 * G_prev / 3.0
            e_yy = -lam3 * (s["e_xx"] + s["e_zz"]) / (lam3 + 2.0 * G_prev)
        gamma_eq = equivalent_shear_strain(s["e_xx"], e_yy, s["e_zz"], s["gamma_xz"])
        tr = s["e_xx"] + e_yy + s["e_zz"]
        if self.pressure_coupling:
            G = self._coupled_modulus(s["e_xx"], e_yy, s["e_zz"], s["gamma_xz"], gamma_eq, tr)
        else:
            G = np.broadcast_to(np.asarray(self.law.complex_modulus(gamma_eq), dtype=complex), gamma_eq.shape)
        return {"gamma_eq": gamma_eq, "G": G, "lam": lame_from_bulk(self.K, G, plane), "trace": tr,
                "dp": self.K * np.abs(tr), **s, "e_yy": e_yy}

    def _coupled_modulus(self, e_xx, e_yy, e_zz, gamma_xz, gamma_eq, tr) -> np.ndarray:
        """The law's G* at (gamma_eq, p = P0 + dp): ``constitutive.pressure.pressure_complex_modulus``
        with dp_m = K |tr eps| and the phase of dp = -K tr eps relative to the deviator's. The deviator
        of a proportional path is e0 e^(i alpha): its unconjugated e:e = |e0|^2 e^(2 i alpha) gives
        alpha (modulo pi, which G* does not see); the law's gamma = gamma_m sin(theta) is then
        cos(wt + alpha), and dp = |dp| cos(wt + beta) = |dp| sin(theta + beta - alpha). Points with
        dp_m < 1e-4 P0 keep the uncoupled closed form (G* moves by ~1e-9 there: second order)."""
        from constitutive.pressure import pressure_complex_modulus

        m = tr / 3.0
        ee = (e_xx - m) ** 2 + (e_yy - m) ** 2 + (e_zz - m) ** 2 + 0.5 * gamma_xz ** 2
        dp = -self.K * tr
        dp_m = np.abs(dp)
        phase = np.angle(dp) - 0.5 * np.angle(ee)
        dp_m = np.where(dp_m < 1e-4 * self.P0, 0.0, dp_m)
        return np.asarray(pressure_complex_modulus(self.law, gamma_eq, dp_m, phase), dtype=complex)

    # ------------------------------------------------------------------ matrices
    def _data(self, lam_q, G_q, sigma: complex = 0.0) -> np.ndarray:
        coef = np.concatenate([np.broadcast_to(lam_q, self.w.shape), np.broadcast_to(G_q, self.w.shape)]).astype(complex)
        sigma = complex(sigma)
        re = self._P @ coef.real + self._faces_data - sigma.real * self._mass_data
        return re + 1j * (self._P @ coef.imag - sigma.imag * self._mass_data)

    def stiffness(self, lam_q, G_q, sigma: complex = 0.0) -> sp.csr_matrix:
        """K(lam_q, G_q) - sigma M on the free dofs (N/m): the faces' stiffness plus the core's from
        its point values (Pa; scalars or one per core point, complex allowed)."""
        n = self.model.n
        return sp.csr_matrix((self._data(lam_q, G_q, complex(sigma)), self._indices, self._indptr), shape=(n, n))

    def core_product(self, lam_q, G_q, u: np.ndarray) -> np.ndarray:
        """K_core(lam_q, G_q) u (N) without assembling: the point strains of u, the point stresses
        of the energy (``energy_density``), and the transposed strain operators."""
        e_xx, e_zz, gam = self.E_xx @ u, self.E_zz @ u, self.G_xz @ u
        vol = self.w * lam_q * (e_xx + e_zz)
        return (self.E_xx.T @ (vol + 2 * self.w * G_q * e_xx) + self.E_zz.T @ (vol + 2 * self.w * G_q * e_zz)
                + self.G_xz.T @ (self.w * G_q * gam))

    def rayleigh(self, phi: np.ndarray, lam_q, G_q) -> complex:
        """lambda = phi^T K phi / phi^T M phi (unconjugated: stationary for complex symmetric K),
        K with the core's point values (lam_q, G_q), the numerator summed as point energies
        (``energy_density``) over every layer's quadrature points."""
        num = 0.0
        for ops, lam_f, G_f in self._faces:
            num += np.sum(ops["w"] * energy_density(lam_f, G_f, ops["E_xx"] @ phi, ops["E_zz"] @ phi, ops["G_xz"] @ phi))
        num = num + np.sum(self.w * energy_density(lam_q, G_q, self.E_xx @ phi, self.E_zz @ phi, self.G_xz @ phi))
        return complex(num / (phi @ (self.M @ phi)))

    # ------------------------------------------------------------------- curves
    def _reference(self, phi, mode: int) -> complex:
        w = self.model.peak_deflection(phi)[1]
        if abs(w) == 0.0:
            raise ValueError(f"mode {mode} has no transverse deflection; amplitudes cannot be defined")
        return w

    def strain_amplitudes(self, shapes, amplitudes) -> np.ndarray:
        """(n_shapes, n_amp) largest gamma_eq of each shape (columns, free dofs) scaled to each
        amplitude A (m, ``Plane2D.peak_deflection``), at the small-amplitude moduli."""
        out = []
        for phi in np.atleast_2d(np.asarray(shapes).T):
            w_ref = self.model.peak_deflection(phi)[1]
            g = self.point_moduli(phi / w_ref)["gamma_eq"].max() if w_ref != 0 else np.inf
            out.append(g * np.asarray(amplitudes, dtype=float))
        return np.array(out)

    def small_amplitude_curves(self, amplitudes, shapes) -> list[list[dict]]:
        """First-order curves of the G_T shapes ``shapes`` (columns): lambda(A) = phi^T K(G*(A))
        phi / phi^T M phi with G*, lam from each scaled shape's point strains, no shape update
        (as ``beamdamp.nonlinear.equivalent_linear.small_amplitude_curves`` for beam1d)."""
        A = _amplitudes(amplitudes)
        out = []
        for phi in np.asarray(shapes).T:
            phi = phi / self.model.peak_deflection(phi)[1]
            rows = []
            for amp in A:
                pm = self.point_moduli(phi * amp)
                lam = self.rayleigh(phi, pm["lam"], pm["G"])
                rows.append(_row(amp, lam, pm, 0))
            out.append(rows)
        return out

    def amplitude_curves(self, amplitudes, modes=(1,), start=None, tol: float = 1e-9, shape_tol: float = 1e-7,
                         max_iter: int = 200, slow: float = 0.5) -> list[list[dict]]:
        """Equivalent-linear backbone and damping curves of ``modes`` (1-based elastic modes) at
        each amplitude (m), in the order of ``amplitudes`` (swept in increasing order, each
        continued from the previous solution). ``start``: the small-amplitude ``Modes`` (G_T
        core). Converged when lambda changes by less than ``tol`` (relative) and the correction
        F^-1 r of the shape by less than ``shape_tol`` (relative 2-norm) in one pass; a pass whose shape
        change fell by less than the factor ``slow`` since the previous pass refactorises. Returns per mode [{amplitude, frequency_hz, loss_factor,
        gamma_max, pressure_amplitude_max, iterations, factorisations}]; ValueError when an
        iteration does not converge in ``max_iter`` passes. ``self.timings`` gains the CPU
        seconds of the parts (``curves_*``).

        Example: ``core.amplitude_curves([1e-4, 1e-3], modes=[1])[0][1]["loss_factor"]``."""
        from beamdamp.plane2d.model import solve_modes

        A = _amplitudes(amplitudes)
        modes = [int(m) for m in np.atleast_1d(modes)]
        if min(modes) < 1:
            raise ValueError(f"modes must be >= 1 (got {modes})")
        if start is None:
            start = solve_modes(self.model, max(modes), G_core=self.G_small)
        M = self.M
        cpu = {"moduli": 0.0, "rayleigh": 0.0, "factorisation": 0.0, "solve": 0.0}
        out = []
        n = self.model.n
        for m in modes:
            phi = start.vectors[:, m - 1].astype(complex)
            lam = complex(start.eigenvalues[m - 1])
            G_q, lu, sigma, moduli_f = None, None, None, None
            w_ref = self._reference(phi, m)
            rows = [None] * A.size
            for k in np.argsort(A):
                amp = A[k]
                n_fact, d_old, refactor = 0, None, False
                for it in range(1, max_iter + 1):
                    c0 = time.process_time()
                    pm = self.point_moduli(phi * (amp / w_ref), G_q)
                    G_q = pm["G"]
                    c1 = time.process_time()
                    lam_old, lam = lam, self.rayleigh(phi, pm["lam"], G_q)
                    c2 = time.process_time()
                    cpu["moduli"] += c1 - c0
                    cpu["rayleigh"] += c2 - c1
                    if lu is None or refactor:
                        # shift 1 % below the estimate: the eigen-part converges by ~0.01/(gap to the next
                        # mode) per pass, and the correction x - phi = (lam - lam*)/(lam* - sigma) phi at a
                        # fixed K vanishes with the Rayleigh quotient's error (a shift at lam itself would
                        # leave round-off of lam divided by ~0)
                        sigma = lam - SHIFT * abs(lam)
                        data = self._data(pm["lam"], G_q, sigma)
                        lu = sla.splu(sp.csc_matrix((data, self._indices, self._indptr), shape=(n, n)),
                                      permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,   # symmetric: CSR = CSC
                                      options={"SymmetricMode": True})
                        moduli_f, n_fact = (pm["lam"], G_q), n_fact + 1
                    c3 = time.process_time()
                    cpu["factorisation"] += c3 - c2
                    # residual inverse iteration phi - F^-1 (K - lam M) phi, F = K_f - sigma M, written as
                    # F^-1 [(lam - sigma) M phi - (K - K_f) phi]: no cancellation against phi itself, and
                    # (K - K_f) phi from the point values' change (no assembly)
                    x = lu.solve((lam - sigma) * (M @ phi)
                                 - self.core_product(pm["lam"] - moduli_f[0], G_q - moduli_f[1], phi))
                    # x - phi = -F^-1 r: zero at an eigenpair of K(G*(phi)). Its part along phi carries
                    # the solve's round-off (F is nearly singular there, ~1e-6), so the shape change d is
                    # measured without it, and c = 1 asked only loosely: it tells a genuine fixed point
                    # from the spurious ones x = c phi, c far from 1, of a factor whose K_f is far from K
                    # (where phi^T F phi = 0; lambda alone is stationary in the shape's error too)
                    c = np.vdot(phi, x) / np.vdot(phi, phi)
                    d = np.linalg.norm(x - c * phi) / np.linalg.norm(c * phi)
                    phi = x / np.sqrt(abs(x @ (M @ x)))
                    w_ref = self._reference(phi, m)
                    cpu["solve"] += time.process_time() - c3
                    genuine = abs(c - 1) <= 1e-3
                    if d <= shape_tol and abs(lam - lam_old) <= tol * abs(lam) and genuine:
                        break
                    refactor = (d_old is not None and d > slow * d_old) or (d <= shape_tol and not genuine)
                    d_old = d
                else:
                    raise ValueError(f"analysis.amplitudes: the equivalent-linear iteration for mode {m} at amplitude "
                                     f"{amp:g} m did not converge in {max_iter} passes; use fewer or smaller "
                                     "amplitudes")
                rows[k] = _row(amp, lam, pm, it, n_fact)
                rows[k]["shape"] = phi * (amp / w_ref)
            out.append(rows)
        self.timings.update({f"curves_{k}_cpu_s": v for k, v in cpu.items()})
        return out

    def harmonic_response(self, f_hz, load, out_op, force: float, tol: float = 1e-8, max_iter: int = 300,
                          relax: float = 0.5, slow: float = 0.7):
        """Equivalent-linear harmonic response at the force amplitude ``force`` (N): at each
        frequency Omega the fixed point of

            (K(lam_q, G_q) - Omega^2 M) U = force * load,   (lam_q, G_q) = moduli of U's point strains

        (``point_moduli``: gamma_eq, the law's G*(gamma_eq), lam from (K, G*)), the moduli
        under-relaxed by ``relax`` per pass (as beam1d's ``equivalent_linear_frf``), each frequency
        continued from the previous one's. A pass solves with a sparse LU F of K(lam_f, G_f) -
        Omega^2 M at earlier moduli, U <- F^-1 (b - (K(lam_q, G_q) - K(lam_f, G_f)) U) (the
        difference from the point values, no assembly), whose fixed point is the exact solve's;
        F is refactorised at each frequency and whenever the moduli's change fell by less than
        the factor ``slow`` in a pass (``slow = 0``: an exact solve every pass). Converged when the
        largest change of G* is below ``tol`` relative to max |G*| and the pass's residual below
        ``tol`` relative to |b|.

        ``load``: (n,) unit load on the free dofs; ``out_op``: sparse (k, n) outputs. Returns
        (H (n_f, k) complex receptance U/F, gamma_max (n_f,) largest gamma_eq, iterations (n_f,)).
        ``self.timings["frf_factorisations"]`` counts the LUs.

        Example: ``H, g, it = core.harmonic_response([40.0], model.point_force(0.2),
        model.deflection_operator([0.2]), 1.0)``."""
        n = self.model.n
        b = np.asarray(load, dtype=complex) * float(force)
        f_hz = np.atleast_1d(np.asarray(f_hz, dtype=float))
        G = np.full(self.w.shape, complex(self.law.complex_modulus(0.0)))
        lam = lame_from_bulk(self.K, G, self.model.plane)
        H = np.empty((f_hz.size, out_op.shape[0]), dtype=complex)
        gmax = np.empty(f_hz.size)
        its = np.zeros(f_hz.size, dtype=int)
        n_fact = 0
        U = np.zeros(n, dtype=complex)
        for i, f in enumerate(f_hz):
            omega2 = (2 * math.pi * f) ** 2
            refactor, change_old = True, None
            for it in range(1, max_iter + 1):
                if refactor:
                    F = sp.csc_matrix((self._data(lam, G, omega2), self._indices, self._indptr), shape=(n, n))
                    # COLAMD with partial pivoting: K - Omega^2 M is indefinite above the first resonance,
                    # and measured 10-20x faster here than the symmetric mode with pivoting
                    solve = sla.splu(F).solve
                    lam_f, G_f, n_fact = lam, G, n_fact + 1
                    U, residual = solve(b), 0.0
                else:
                    # F U_new = b - D U_old, so the residual of U_new at these moduli is D (U_old - U_new)
                    U_old = U
                    U = solve(b - self.core_product(lam - lam_f, G - G_f, U_old))
                    residual = np.linalg.norm(self.core_product(lam - lam_f, G - G_f, U_old - U)) / np.linalg.norm(b)
                pm = self.point_moduli(U, G)
                change = np.max(np.abs(pm["G"] - G)) / np.max(np.abs(pm["G"]))
                G = G + relax * (pm["G"] - G)
                lam = lam + relax * (pm["lam"] - lam)
                if change < tol and residual < tol:
                    break
                refactor = change_old is not None and change > slow * change_old
                change_old = change
            H[i] = (out_op @ U) / force
            gmax[i] = pm["gamma_eq"].max()
            its[i] = it
        self.timings["frf_factorisations"] = n_fact
        return H, gmax, its

    def curve_warnings(self, curves) -> list[str]:
        """Summary warnings of ``curves`` (rows of ``amplitude_curves``): where the core's pressure
        oscillation K |tr eps| reaches the static pressure P0 (with ``pressure_coupling`` the point
        unjams in part of the cycle: no friction limit there, finite answers; without it the
        constant-pressure law ignores a swing of that size)."""
        out = []
        for m, rows in enumerate(curves, start=1):
            hit = [r for r in rows if r.get("pressure_amplitude_max", 0.0) >= self.P0]
            if hit:
                r = min(hit, key=lambda r: r["amplitude"])
                what = ("the core unjams (p <= 0) in part of the cycle there: the friction limit vanishes (finite "
                        "answers)" if self.pressure_coupling else
                        "model.pressure_coupling = false holds p = P0: the law does not see this swing")
                out.append(f"mode {m}: from amplitude {r['amplitude']:g} m the core's pressure oscillation "
                           f"K |tr eps| reaches {r['pressure_amplitude_max']:.3g} Pa >= P0 = {self.P0:.3g} Pa; {what}")
        return out

    def cell_fields(self, u: np.ndarray, G_q=None) -> dict[str, np.ndarray]:
        """Per element of the whole mesh for the amplitude ``u`` (free dofs, m): the model's fields
        (``Plane2D.cell_fields``, real parts: ``stress_xx``, ``stress_zz``, ``stress_xz``,
        ``mean_stress`` p = -tr sigma/3 of the vibration (Pa), ``dissipation_density``), with the
        core elements' from the point moduli, averaged over each core element's points (quadrature
        weights): sigma = lam tr eps I + 2 G* eps (in-plane), p = -K tr eps, dissipation pi G''
        gamma_eq^2 (J/m^3 per cycle: the law's loop at the point's amplitude; the bulk part is
        elastic); and the core's own (0 in the faces): ``gamma_eq``, ``static_pressure`` P0,
        ``pressure_amplitude`` K |tr eps|, ``pressure_min`` P0 - K |tr eps| (Pa; <= 0: the point
        unjams in the cycle), ``storage_modulus`` G', ``loss_modulus`` G'' (Pa)."""
        pm = self.point_moduli(u, G_q)
        model = self.model
        core = np.flatnonzero(model.element_layer == model.core)
        w = self.w.reshape(core.size, -1)
        avg = lambda q: (np.real(np.asarray(q)).reshape(core.size, -1) * w).sum(axis=1) / w.sum(axis=1)  # noqa: E731
        lam, G = pm["lam"], pm["G"]
        base = model.cell_fields(u)
        out = {name: np.real(base["stress"][:, k]).copy() for k, name in enumerate(("stress_xx", "stress_zz",
                                                                                    "stress_xz"))}
        out["mean_stress"], out["dissipation_density"] = np.real(base["mean_stress"]).copy(), base[
            "dissipation_density"].copy()
        core_values = {"stress_xx": (lam + 2 * G) * pm["e_xx"] + lam * pm["e_zz"],
                       "stress_zz": lam * pm["e_xx"] + (lam + 2 * G) * pm["e_zz"], "stress_xz": G * pm["gamma_xz"],
                       "mean_stress": -self.K * pm["trace"],
                       "dissipation_density": math.pi * G.imag * pm["gamma_eq"] ** 2}
        own = {"gamma_eq": pm["gamma_eq"], "static_pressure": np.full(self.w.shape, self.P0),
               "pressure_amplitude": pm["dp"], "pressure_min": self.P0 - pm["dp"],
               "storage_modulus": G.real, "loss_modulus": G.imag}
        for name, q in own.items():
            out[name] = np.zeros(model.element_layer.size)
        for name, q in {**core_values, **own}.items():
            out[name][core] = avg(q)
        return out


def _amplitudes(amplitudes) -> np.ndarray:
    A = np.asarray(amplitudes, dtype=float).ravel()
    if A.size == 0 or not np.all(np.isfinite(A)) or np.any(A <= 0):
        raise ValueError(f"amplitudes must be finite and > 0 m (got {amplitudes!r})")
    return A


def _row(amp, lam, pm, iterations, factorisations=0) -> dict:
    return {"amplitude": float(amp), "frequency_hz": float(math.sqrt(max(lam.real, 0.0)) / (2 * math.pi)),
            "loss_factor": float(lam.imag / lam.real), "gamma_max": float(pm["gamma_eq"].max()),
            "pressure_amplitude_max": float(pm["dp"].max()), "iterations": int(iterations),
            "factorisations": int(factorisations)}


def granular_core(scene, model) -> GranularCore2D:
    """The ``GranularCore2D`` of a scene's ``plane2d`` model: its core law, the bulk modulus of
    ``beamdamp.plane2d.scene.core_bulk_modulus`` and ``model.pressure_coupling``.
    Example: ``granular_core(scene, MODELS["plane2d"].build(scene)).amplitude_curves([1e-4])``."""
    from beamdamp.plane2d.scene import core_bulk_modulus

    return GranularCore2D(model, scene.core.law, core_bulk_modulus(scene),
                          pressure_coupling=bool(scene.model.get("pressure_coupling", False)))


def write_amplitude_series(outdir, core: GranularCore2D, curves: dict) -> list:
    """``outdir/amplitudes/mode_MM_AA.vtu`` for every mode and amplitude of the equivalent-linear
    ``curves`` ({mode: rows with "shape"}, the converged shape scaled to the amplitude, m) and
    ``outdir/amplitudes.pvd`` (timestep: the amplitude, m): the 2D mesh displaced by that shape
    with the fields of ``GranularCore2D.cell_fields`` (stresses, p and dissipation density of the
    vibration from the core's point moduli; gamma_eq, the pressures, G', G'').
    Example: ``write_amplitude_series("out", core, {1: core.amplitude_curves([1e-4])[0]})``."""
    from pathlib import Path

    from beamdamp.output.vtk import write_plane2d_vtu
    from constitutive.files import write_pvd

    folder = Path(outdir) / "amplitudes"
    folder.mkdir(parents=True, exist_ok=True)
    files, entries = [], []
    for m, rows in curves.items():
        for j, r in enumerate(rows):
            if "shape" not in r:
                continue
            label = f"mode_{m:02d}_{j + 1:02d}"
            files.append(write_plane2d_vtu(folder / f"{label}.vtu", core.model, r["shape"],
                                           cell_data=core.cell_fields(r["shape"])))
            entries.append((float(r["amplitude"]), f"amplitudes/{label}.vtu"))
    files.append(write_pvd(Path(outdir) / "amplitudes.pvd", entries))
    return files
