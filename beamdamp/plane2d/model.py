"""Plane (x-z section) finite-element model of a layered beam, assembled with scikit-fem forms.

Every layer is meshed through its thickness: ``n_elements`` biquadratic 9-node quadrilaterals
(``ElementQuad2``) along x, ``layer_elements[j]`` through layer j; u (axial) and w (transverse) are
both interpolated by that element, so thin faces bend without shear locking (quadratic in z and x)
and the core carries every in-plane strain (shear, thickness stretch, axial), not only the
transverse shear of the 1D model. Each layer is isotropic with shear modulus G_j (complex for a
viscoelastic core, G* = G(1 + i eta), nu constant), Poisson's ratio nu_j, density rho_j. Strain
and kinetic energy (b = width, SI units):

    U = b/2 ∫ (lam_j + 2 G_j)(u_x^2 + w_z^2) + 2 lam_j u_x w_z + G_j (u_z + w_x)^2  dx dz
    T = b/2 ∫ rho_j (u_dot^2 + w_dot^2) dx dz

with lam_j = 2 G_j nu_j/(1 - nu_j) in plane stress (sigma_yy = 0: a narrow beam, the default) and
2 G_j nu_j/(1 - 2 nu_j) in plane strain (a wide plate). Because lam_j/G_j depends on nu_j only, the
stiffness is linear in each layer's modulus, K = sum_j G_j K_j(nu_j): a complex core modulus makes
K complex symmetric without re-assembly.

Assembly: the three scalar forms ∫ dphi_i/da dphi_k/db (a, b in {x, z}) and the mass form
∫ phi_i phi_k, per layer (a ``Basis`` on that layer's elements), combined into the blocks of the
vector problem (dofs [u | w]). This is the vector form written out: the same energy assembled as one
``ElementVector(ElementQuad2())`` form with ``sym_grad`` gives the same matrix (to 4e-16) at 5.2 times
the CPU time (200 x 10 elements, ``python benchmarks/bench_plane2d.py --assembly``).

Supports on the end sections x = 0, L (``skfem`` ``get_dofs``, eliminated with ``condense``):
``simply-supported`` w = 0 over both end sections, u free (the Navier conditions of
``beamdamp.plane2d.exact``); ``cantilever`` u = w = 0 over x = 0; ``clamped-clamped`` u = w = 0 over
both; ``free-free`` none. Rigid motions the support leaves (simply supported: axial translation;
free-free: both translations and the in-plane rotation) stay in the dof set, are listed in
``rigid_modes`` and never reported as modes.

Example::

    from beamdamp.plane2d.exact import Layer
    from beamdamp.plane2d.model import Plane2D, solve_modes
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    core = Layer(20e-3, G=0.2e6 * (1 + 0.3j), nu=0.45, density=1000)
    model = Plane2D(length=0.2, width=0.01, layers=[al, core, al], support="simply-supported")
    modes = solve_modes(model, 6)            # complex modes: lambda = omega^2 = Omega^2 (1 + i eta)
    modes.frequency_hz, modes.loss_factor
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from skfem import Basis, BilinearForm, ElementQuad2, MeshQuad, asm, condense

from beamdamp.plane2d.exact import PLANES, Layer

SUPPORTS = ("cantilever", "simply-supported", "clamped-clamped", "free-free")

# Defaults from the convergence study in docs/plane2d.md: f and eta within 0.07 % of the exact strip
# on the lowest 10 modes of a thick (h_c = 20 mm) and a thin (2 mm) sandwich, L = 0.2 m; along x the
# error is set by the elements per half-wavelength of the highest mode (10: < 0.07 %)
DEFAULT_ELEMENTS = 100
DEFAULT_LAYER_ELEMENTS = 2         # per face; the core gets DEFAULT_CORE_ELEMENTS
DEFAULT_CORE_ELEMENTS = 4

# Plane strain with nu -> 0.5 locks the displacement element (lam -> infinity); measured on the thick
# benchmark sandwich at the default mesh, max error over 6 modes: nu_c = 0.49: 0.07 %, 0.499: 0.42 %,
# 0.4999: 1.6 %. Plane stress keeps lam = 2 G nu/(1 - nu) <= 2 G and does not lock (0.03 % at 0.4999).
NU_MAX_PLANE_STRAIN = 0.499

# 3 x 3 Gauss points: exact for the mass (degree 4 per direction) and the stiffness of the
# biquadratic element on the rectangles of this mesh
_INTORDER = 4


# the stiffness forms carry a modulus field g per quadrature point (1 for the unit-modulus matrices)
@BilinearForm
def _dxdx(u, v, w):
    return w.g * u.grad[0] * v.grad[0]


@BilinearForm
def _dzdz(u, v, w):
    return w.g * u.grad[1] * v.grad[1]


@BilinearForm
def _dxdz(u, v, w):          # row (test) derivative z, column (trial) derivative x
    return w.g * u.grad[0] * v.grad[1]


@BilinearForm
def _mass(u, v, w):
    return u * v


def lame_ratio(nu: float, plane: str) -> float:
    """lam/G of the in-plane problem: 2 nu/(1 - nu) (plane stress), 2 nu/(1 - 2 nu) (plane strain)."""
    return Layer(1.0, 1.0, nu, 0.0).lame(plane).real


class Plane2D:
    """Finite-element matrices of a layered beam's x-z section (module docstring for the equations).

    Parameters (SI): ``length`` L (m), ``width`` b (m), ``layers`` bottom first
    (``beamdamp.plane2d.exact.Layer``: thickness, G (complex allowed), nu, density), ``support`` one
    of ``SUPPORTS``, ``plane`` "stress" or "strain", ``n_elements`` along x, ``layer_elements`` per
    layer (an int for every layer or a sequence; default 2 per face and 4 in a three-layer core),
    ``core`` the index of the layer whose modulus ``stiffness(G_core)`` replaces (default: middle).

    Free vibration: ``(K - omega^2 M) U = 0`` with ``K = sum_j G_j K_j`` on the free dofs.

    Example::

        model = Plane2D(length=0.2, width=0.01, layers=[face, core, face],
                        support="cantilever", n_elements=100, layer_elements=(2, 6, 2))
        K = model.stiffness(0.2e6 * (1 + 0.3j)); M = model.M
    """

    model_kind = "plane2d"   # summary.json model.kind; what writers and analyses branch on

    def __init__(self, *, length: float, width: float, layers: Sequence[Layer], support: str,
                 plane: str = "stress", n_elements: int = DEFAULT_ELEMENTS,
                 layer_elements: int | Sequence[int] | None = None, core: int | None = None) -> None:
        t0, c0 = time.perf_counter(), time.process_time()
        self.length, self.width = _positive("length", length), _positive("width", width)
        if support not in SUPPORTS:
            raise ValueError(f"support must be one of {', '.join(SUPPORTS)} (got {support!r})")
        if plane not in PLANES:
            raise ValueError(f"plane must be one of {', '.join(PLANES)} (got {plane!r})")
        self.layers = list(layers)
        if not self.layers:
            raise ValueError("layers must hold at least one layer")
        for j, layer in enumerate(self.layers):
            _positive(f"layers[{j}].thickness", layer.thickness)
            if not -1.0 < layer.nu < 0.5:
                raise ValueError(f"layers[{j}].nu must be in (-1, 0.5) (got {layer.nu})")
            if plane == "strain" and layer.nu > NU_MAX_PLANE_STRAIN:
                raise ValueError(f"layers[{j}].nu = {layer.nu} must be <= {NU_MAX_PLANE_STRAIN} in plane strain: the "
                                 "displacement element locks volumetrically as nu -> 0.5 (0.4 % frequency error "
                                 "at 0.499, 1.6 % at 0.4999); plane stress does not lock")
            if not abs(layer.G) > 0 or np.real(layer.G) <= 0:
                raise ValueError(f"layers[{j}].G must have a real part > 0 (got {layer.G})")
            if not layer.density >= 0:
                raise ValueError(f"layers[{j}].density must be >= 0 (got {layer.density})")
        self.support, self.plane = support, plane
        if int(n_elements) != n_elements or n_elements < 1:
            raise ValueError(f"n_elements must be an integer >= 1 (got {n_elements})")
        self.n_elements = int(n_elements)
        self.layer_elements = _layer_counts(layer_elements, len(self.layers))
        self.core = (len(self.layers) // 2) if core is None else int(core)

        z_layers = np.concatenate([[0.0], np.cumsum([layer.thickness for layer in self.layers])])
        self.z_interfaces = z_layers
        z = np.unique(np.concatenate([np.linspace(z_layers[j], z_layers[j + 1], n + 1)
                                      for j, n in enumerate(self.layer_elements)]))
        self.mesh = MeshQuad.init_tensor(np.linspace(0.0, self.length, self.n_elements + 1), z)
        zc = self.mesh.p[1, self.mesh.t].mean(axis=0)
        self.element_layer = np.searchsorted(z_layers[1:-1], zc)
        self.basis = Basis(self.mesh, ElementQuad2(), intorder=_INTORDER)
        self.N = self.basis.N                       # scalar dofs per component
        self.n_total = 2 * self.N
        self._assemble()
        self._apply_support()
        # wall and process-CPU seconds (CPU: what a shared machine's load does not inflate)
        self.timings = {"assembly_s": time.perf_counter() - t0, "assembly_cpu_s": time.process_time() - c0}

    # ------------------------------------------------------------------ assembly
    def _layer_stiffness(self, j: int, g) -> sp.csr_matrix:
        """Full-dof stiffness of layer j with modulus g (Pa): scalar or one per quadrature point
        (shape of ``x_core`` for the core), real or complex."""
        sub = self._layer_basis[j]
        shape = (sub.nelems, sub.X.shape[1])                    # (elements, quadrature points)
        g = np.full(shape, g) if np.ndim(g) == 0 else np.asarray(g).reshape(shape)
        if np.iscomplexobj(g):       # skfem's forms assemble real data: real and imaginary parts apart
            return self._layer_stiffness(j, g.real) + 1j * self._layer_stiffness(j, g.imag)
        Sxx, Szz, Sxz = asm(_dxdx, sub, g=g), asm(_dzdz, sub, g=g), asm(_dxdz, sub, g=g)
        a = lame_ratio(self.layers[j].nu, self.plane)          # lam/G
        # blocks [u | w]: energy (a + 2)(u_x^2 + w_z^2) + 2 a u_x w_z + (u_z + w_x)^2, times G
        K = sp.bmat([[(a + 2) * Sxx + Szz, a * Sxz.T + Sxz],
                     [a * Sxz + Sxz.T, Sxx + (a + 2) * Szz]], format="csr")
        return self.width * K

    def _assemble(self) -> None:
        b = self.width
        self._layer_basis = [Basis(self.mesh, ElementQuad2(), intorder=_INTORDER,
                                   elements=np.flatnonzero(self.element_layer == j)) for j in range(len(self.layers))]
        core_basis = self._layer_basis[self.core]
        self.x_core = np.asarray(core_basis.global_coordinates())[0].ravel()   # core points, x (m)
        self.z_core = np.asarray(core_basis.global_coordinates())[1].ravel()
        self._K_unit_full, M = [], None
        for j, layer in enumerate(self.layers):
            self._K_unit_full.append(self._layer_stiffness(j, 1.0))
            Mj = layer.density * b * asm(_mass, self._layer_basis[j])
            M = Mj if M is None else M + Mj
        self._M_full = sp.block_diag([M, M], format="csr")
        self._M_transverse_full = sp.block_diag([0 * M, M], format="csr")

    def _end_dofs(self, x: float) -> np.ndarray:
        """Scalar dofs on the end section at x."""
        return self.basis.get_dofs(lambda p: np.isclose(p[0], x, atol=1e-12 * self.length)).all()

    def _apply_support(self) -> None:
        ends = {"cantilever": [0.0], "clamped-clamped": [0.0, self.length],
                "simply-supported": [0.0, self.length], "free-free": []}[self.support]
        fixed = []
        for x in ends:
            d = self._end_dofs(x)
            fixed.append(d + self.N)                     # w
            if self.support != "simply-supported":
                fixed.append(d)                          # u
        self.fixed_dofs = np.unique(np.concatenate(fixed)) if fixed else np.zeros(0, dtype=int)
        self.free_dofs = np.setdiff1d(np.arange(self.n_total), self.fixed_dofs)
        D = self.fixed_dofs
        self.K_unit = [condense(K, D=D, expand=False) for K in self._K_unit_full]
        self.M, self.M_transverse = condense(self._M_full, self._M_transverse_full, D=D, expand=False)
        self.M, self.M_transverse = self.M.tocsr(), self.M_transverse.tocsr()
        self.n = self.free_dofs.size
        self.rigid_modes = self._rigid_modes()

    def _rigid_modes(self) -> np.ndarray:
        x, z = self.basis.doflocs
        one, zero = np.ones(self.N), np.zeros(self.N)
        axial = np.concatenate([one, zero])
        if self.support == "simply-supported":
            modes = [axial]
        elif self.support == "free-free":
            xc, zc = 0.5 * self.length, 0.5 * self.z_interfaces[-1]
            modes = [np.concatenate([zero, one]), axial, np.concatenate([-(z - zc), x - xc])]
        else:
            return np.zeros((self.n, 0))
        R = np.column_stack([m[self.free_dofs] for m in modes])
        for j in range(R.shape[1]):         # M-orthonormal, so that R R^T M projects on their span
            for i in range(j):
                R[:, j] -= (R[:, i] @ (self.M @ R[:, j])) * R[:, i]
            R[:, j] /= math.sqrt(R[:, j] @ (self.M @ R[:, j]))
        return R

    # ----------------------------------------------------------------- operators
    def moduli(self, G_core=None) -> list[complex]:
        """Shear modulus per layer (Pa): the layers' own, with ``G_core`` (if given) in layer ``core``."""
        G = [layer.G for layer in self.layers]
        if G_core is not None:
            G[self.core] = G_core
        return G

    def stiffness(self, G_core=None) -> sp.csr_matrix:
        """K = sum_j G_j K_j on the free dofs (N/m), real when every G_j is real. ``G_core`` (Pa)
        replaces the core's modulus: a scalar, or one value per core point (``x_core``, e.g. a
        law's complex modulus at each point's strain amplitude), assembled with the core forms."""
        if G_core is not None and np.ndim(G_core) > 0:
            G_q = np.asarray(G_core)
            if G_q.shape != self.x_core.shape:
                raise ValueError(f"G_core must be a scalar or have shape {self.x_core.shape} (got {G_q.shape})")
            K_core = condense(self._layer_stiffness(self.core, G_q), D=self.fixed_dofs, expand=False)
            others = self.stiffness(G_core=0.0)
            return (others + K_core).tocsr()
        G = self.moduli(G_core)
        cplx = any(np.imag(g) != 0 for g in G)
        K = sum((g if cplx else float(np.real(g))) * Kj for g, Kj in zip(G, self.K_unit))
        return K.tocsr()

    def expand(self, u: np.ndarray) -> np.ndarray:
        """Full dof vector [u | w] (zeros on the fixed dofs) from free dofs (or columns of them)."""
        u = np.asarray(u)
        full = np.zeros((self.n_total,) + u.shape[1:], dtype=u.dtype)
        full[self.free_dofs] = u
        return full

    def displacements(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, w) at the scalar dofs (``basis.doflocs``) of a free-dof vector (m)."""
        full = self.expand(u)
        return full[: self.N], full[self.N :]

    def section(self) -> dict[str, float]:
        """Faces-alone bending stiffness EI_0 = sum_j E_j b h_j^3/12 (every layer bending about its own
        mid-plane, E_j = 2 |G_j| (1 + nu_j)) and mass per length (SI): a lower bound of the flexural
        stiffness, used for the eigen-solver's shift."""
        b = self.width
        EI0 = sum(2 * abs(la.G) * (1 + la.nu) * b * la.thickness**3 / 12 for la in self.layers)
        return {"EI_layers": EI0, "mass_per_length": b * sum(la.density * la.thickness for la in self.layers)}


    # ------------------------------------------------------- what a scene's analyses ask
    RIGID_DESCRIPTION = {"simply-supported": "axial translation",
                         "free-free": "two translations and the in-plane rotation"}

    @property
    def rigid_description(self) -> str:
        """The zero-frequency motions the support leaves (summary.json ``rigid_modes``)."""
        return self.RIGID_DESCRIPTION.get(self.support, "none")

    def solve_modes(self, G_q, n_modes: int):
        """``solve_modes(self, n_modes, G_core)`` with the core modulus ``G_q`` (Pa) of
        ``beamdamp.analyses.core_modulus``: one value, or one per core point (uniform values are
        passed as one, so that the matrices are not re-assembled)."""
        G_q = np.asarray(G_q)
        if G_q.ndim and G_q.size and np.all(G_q == G_q.flat[0]):
            G_q = G_q.flat[0]
        return solve_modes(self, n_modes, G_core=G_q[()] if np.ndim(G_q) == 0 else G_q)

    @property
    def reference_point(self) -> float:
        """x (m) of the default force and response point of an FRF: the tip of a cantilever, x = 0
        free-free, mid-span otherwise (as beam1d)."""
        return {"cantilever": self.length, "free-free": 0.0}.get(self.support, 0.5 * self.length)

    def point_force(self, x: float) -> np.ndarray:
        """(n,) load vector of a unit transverse force (1 N, +z) on the top surface at x (m):
        f = N(x, z_top)^T of the w dofs (the element's interpolation, ``Basis.probes``)."""
        if not 0.0 <= x <= self.length:
            raise ValueError(f"x must lie in [0, {self.length}] m (got {x})")
        P = self.basis.probes(np.array([[float(x)], [self.z_interfaces[-1]]])).toarray()[0]   # (N,)
        return np.concatenate([np.zeros(self.N), P])[self.free_dofs]

    def harmonic_solver(self, K, M):
        """factor(omega2) -> solve(b), x = (K - omega2 M)^{-1} b: one sparse LU per frequency
        (SuperLU, symmetric minimum-degree ordering, diagonal pivots preferred; K - omega^2 M is
        indefinite above the first resonance, so pivoting stays on).
        Example: ``x = model.harmonic_solver(K, M)(omega**2)(f)``."""
        K, M = sp.csc_matrix(K), sp.csc_matrix(M)

        def factor(omega2):
            return sla.splu((K - omega2 * M).tocsc(), permc_spec="MMD_AT_PLUS_A",
                            options={"SymmetricMode": True}).solve

        return factor

    def base_acceleration_load(self) -> np.ndarray:
        """(n,) load per unit base acceleration (m/s^2) in coordinates relative to the moving
        supports: f = -(M_full r)_free, r the transverse rigid translation w = 1 of every dof."""
        r = np.concatenate([np.zeros(self.N), np.ones(self.N)])
        return -(self._M_full @ r)[self.free_dofs]

    def summary_model(self) -> dict:
        """The ``model`` entry of summary.json (besides ``kind``)."""
        return {"plane": self.plane, "elements": self.n_elements, "layer_elements": list(self.layer_elements),
                "dofs": int(self.n), "core_points": int(self.x_core.size), "support": self.support}

    def description(self) -> str:
        return (f"{self.n_elements} x ({' + '.join(map(str, self.layer_elements))}) biquadratic elements, "
                f"{self.n} dofs, plane {self.plane}")

    def normalise_shape(self, u: np.ndarray) -> np.ndarray:
        """``u`` scaled so that its largest displacement component (u or w, any dof) is 1 and real."""
        full = self.expand(u)
        shape = u / full[np.argmax(np.abs(full))]
        return shape.real if np.allclose(np.imag(shape), 0.0) else shape

    def cell_fields(self, u: np.ndarray) -> dict[str, np.ndarray]:
        """Per element (cell) of the complex amplitude ``u`` (free dofs, m): strains averaged over
        the element (quadrature-weighted), eps = (u_x, w_z, gamma_xz = u_z + w_x), and from the
        layer's moduli (G_j, lam_j of ``lame_ratio``; the energy of the module docstring)

            sigma_xx = (lam + 2G) u_x + lam w_z,   sigma_zz = lam u_x + (lam + 2G) w_z,   tau_xz = G gamma_xz
            p = -(sigma_xx + sigma_yy + sigma_zz)/3   (compression positive; sigma_yy = 0 in plane stress,
                                                       lam_3D (u_x + w_z) in plane strain)
            D = pi Im(G) [(a + 2)(|u_x|^2 + |w_z|^2) + 2a Re(u_x conj w_z) + |gamma_xz|^2],  a = lam/G

        D: energy dissipated per cycle and unit volume (J/m^3) by a harmonic motion of amplitude u.
        Returns {"stress": (n_el, 3) complex [xx, zz, xz] (Pa), "mean_stress": (n_el,) complex
        (Pa), "dissipation_density": (n_el,) (J/m^3 per cycle)}.

        Example: ``model.cell_fields(modes.vectors[:, 0])["mean_stress"]``."""
        ux, wz = self.displacements(u)
        dx = self.basis.dx
        du, dw = (np.asarray(self.basis.interpolate(np.real(f)).grad) + 1j * np.asarray(
                  self.basis.interpolate(np.imag(f)).grad) for f in (ux, wz))
        avg = lambda q: (q * dx).sum(axis=-1) / dx.sum(axis=-1)          # noqa: E731
        e_xx, e_zz, gam = avg(du[0]), avg(dw[1]), avg(du[1] + dw[0])
        G = np.array([complex(g) for g in self.moduli()])[self.element_layer]
        a = np.array([lame_ratio(la.nu, self.plane) for la in self.layers])[self.element_layer]
        s_xx, s_zz = G * ((a + 2) * e_xx + a * e_zz), G * (a * e_xx + (a + 2) * e_zz)
        nu = np.array([la.nu for la in self.layers])[self.element_layer]
        s_yy = 0.0 if self.plane == "stress" else G * 2 * nu / (1 - 2 * nu) * (e_xx + e_zz)
        energy = (a + 2) * (abs(e_xx) ** 2 + abs(e_zz) ** 2) + 2 * a * np.real(e_xx * np.conj(e_zz)) + abs(gam) ** 2
        return {"stress": np.column_stack([s_xx, s_zz, G * gam]), "mean_stress": -(s_xx + s_yy + s_zz) / 3,
                "dissipation_density": math.pi * G.imag * energy}

    # ------------------------------------------------- amplitudes (as beam1d defines them)
    @property
    def amplitude_definition(self) -> str:
        """In words, the deflection that ``peak_deflection`` calls a mode's amplitude."""
        if self.support == "cantilever":
            return f"tip deflection (x = {self.length:g} m) at the core's mid-height"
        return "largest deflection of each mode over the span, at the core's mid-height"

    def deflection_warnings(self, amplitudes) -> list[str]:
        """``beamdamp.beam1d.deflection_warnings`` of this section (total thickness, support)."""
        from beamdamp.beam1d import deflection_warnings

        return deflection_warnings(amplitudes, self.length, float(self.z_interfaces[-1]), self.support)

    def peak_deflection(self, phi) -> tuple[float, complex]:
        """(x, w(x)) of the deflection at the core's mid-height that defines the amplitude of a
        shape ``phi`` (free dofs), as beam1d's ``Beam1D.peak_deflection``: the tip for a
        cantilever, else the point of largest |w| over the span (largest at the element ends,
        refined by ``beamdamp.beam1d.refine_peak``). Scaling ``phi * A / w`` makes it A (m).
        Example: ``model.peak_deflection(modes.vectors[:, 0])``."""
        from beamdamp.beam1d import refine_peak

        phi = np.asarray(phi)
        if not hasattr(self, "_deflection_ends"):      # cached: the equivalent-linear passes ask every time
            self._x_ends = np.linspace(0.0, self.length, self.n_elements + 1)
            self._deflection_ends = self.deflection_operator(self._x_ends)
        if self.support == "cantilever":
            return self.length, complex((self._deflection_ends[-1] @ phi)[0])
        nodal = np.abs(self._deflection_ends @ phi)
        return refine_peak(self.deflection_operator, self._x_ends, nodal, phi)

    def deflection_operator(self, x: np.ndarray) -> sp.csr_matrix:
        """(len(x), n) sparse: w at (x, mid-height of the core) from the free dofs (interpolation
        of the element, ``Basis.probes``)."""
        z_mid = 0.5 * (self.z_interfaces[self.core] + self.z_interfaces[self.core + 1])
        x = np.clip(np.asarray(x, dtype=float), 0.0, self.length)
        P = self.basis.probes(np.vstack([x, np.full_like(x, z_mid)]))          # (len(x), N)
        W = sp.hstack([sp.csr_matrix(P.shape), P]).tocsc()                      # [u | w] -> w
        return W[:, self.free_dofs].tocsr()


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be > 0 (got {value})")
    return value


def _layer_counts(layer_elements, n_layers: int) -> list[int]:
    if layer_elements is None:
        counts = [DEFAULT_LAYER_ELEMENTS] * n_layers
        if n_layers == 3:
            counts[1] = DEFAULT_CORE_ELEMENTS
    elif isinstance(layer_elements, (int, np.integer)):
        counts = [int(layer_elements)] * n_layers
    else:
        counts = [int(n) for n in layer_elements]
    if len(counts) != n_layers or any(n < 1 for n in counts):
        raise ValueError(f"layer_elements must be an integer >= 1 or one per layer ({n_layers}) (got {layer_elements})")
    return counts


def solve_modes(model: Plane2D, n_modes: int, G_core=None):
    """The ``n_modes`` lowest elastic modes of ``model`` (``beamdamp.analyses.modal.Modes``), sorted
    by Re lambda; rigid-body motions left out (counted in ``n_rigid``).

    Shift-invert Lanczos (``eigsh``, real moduli) or Arnoldi (``eigs``, complex core: complex
    symmetric K) about sigma < 0, below the spectrum, with one sparse LU of K - sigma M. Complex
    eigenvalue lambda = omega^2 = Omega^2 (1 + i eta): frequency_hz = sqrt(Re lambda)/2pi,
    loss_factor = Im lambda/Re lambda (docs/design.md). ``model.timings`` gains ``factorisation_s``
    and ``eigensolve_s`` (wall) and their ``_cpu_s`` (process CPU).

    Example: ``solve_modes(Plane2D(..., support="cantilever"), 10).frequency_hz``."""
    from beamdamp.analyses.modal import Modes

    if int(n_modes) != n_modes or n_modes < 1:
        raise ValueError(f"modes must be an integer >= 1 (got {n_modes})")
    K, M = model.stiffness(G_core), model.M
    R = model.rigid_modes
    n_rigid = R.shape[1]
    k = min(model.n - 2, n_modes + n_rigid + max(4, n_modes // 2))
    if n_modes + n_rigid > k:
        raise ValueError(f"modes must be <= {k - n_rigid} for this mesh (got {n_modes}); add elements")
    sec = model.section()
    sigma = -0.01 * (math.pi / model.length) ** 4 * sec["EI_layers"] / sec["mass_per_length"]
    cplx = np.iscomplexobj(K.data)
    t0, c0 = time.perf_counter(), time.process_time()
    # K - sigma M has a positive definite (Hermitian part of its) real part: LU without pivoting is
    # stable, and the symmetric minimum-degree ordering keeps the fill that of a Cholesky factor
    lu = sla.splu((K - sigma * M).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                  options={"SymmetricMode": True})
    t1, c1 = time.perf_counter(), time.process_time()
    OPinv = sla.LinearOperator(K.shape, matvec=lu.solve, dtype=complex if cplx else float)
    v0 = np.random.default_rng(0).standard_normal(model.n)       # repeatable digits
    if cplx:
        lam, vec = sla.eigs(K, k=k, M=M, sigma=sigma, which="LM", v0=v0.astype(complex), OPinv=OPinv)
    else:
        lam, vec = sla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", v0=v0, OPinv=OPinv)
        lam = lam.astype(complex)
    model.timings.update(factorisation_s=t1 - t0, eigensolve_s=time.perf_counter() - t1,
                         factorisation_cpu_s=c1 - c0, eigensolve_cpu_s=time.process_time() - c1)
    norm = np.einsum("ij,ij->j", vec.conj(), M @ vec).real
    rigid_share = (np.abs(R.T @ (M @ vec)) ** 2).sum(axis=0) / norm if n_rigid else np.zeros(k)
    elastic = np.flatnonzero(rigid_share < 0.5)
    elastic = elastic[np.argsort(lam[elastic].real)][:n_modes]
    if elastic.size < n_modes:
        raise ValueError(f"modes: only {elastic.size} elastic modes found; ask for fewer (got {n_modes})")
    lam, vec = lam[elastic], vec[:, elastic]
    vec = vec / np.sqrt(np.einsum("ij,ij->j", vec, M @ vec))
    transverse = (np.einsum("ij,ij->j", vec.conj(), model.M_transverse @ vec).real
                  / np.einsum("ij,ij->j", vec.conj(), M @ vec).real)
    kind = ["bending" if t > 0.5 else "axial" for t in transverse]
    return Modes(lam, vec, kind, transverse, int((rigid_share >= 0.5).sum()))
