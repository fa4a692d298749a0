"""Layerwise (Mead–Markus) 1D sandwich beam assembled with scikit-fem forms.

Kinematics (docs/design.md, "Sandwich beam"): the bottom face, the core and the top face share one
deflection ``w(x)``; the faces carry their own axial displacements ``u_b(x)``, ``u_t(x)`` (of their
mid-lines) and bend as Euler–Bernoulli beams; the core carries only transverse shear,

    gamma = (u_t - u_b)/h_c + (d/h_c) w',       d = h_c + (h_b + h_t)/2.

Energies per unit length (b = width, A = b h, I = b h^3/12, SI units):

    strain   : 1/2 (E_b I_b + E_t I_t) w''^2 + 1/2 E_b A_b u_b'^2 + 1/2 E_t A_t u_t'^2
               + 1/2 G b h_c gamma^2
    kinetic  : 1/2 (rho_b A_b + rho_c A_c + rho_t A_t) w_dot^2
               + 1/2 rho_b A_b u_b_dot^2 + 1/2 rho_t A_t u_t_dot^2
               + 1/2 rho_c A_c (u_1_dot^2 + u_1_dot u_2_dot + u_2_dot^2)/3
               [+ 1/2 (rho_b I_b + rho_t I_t) w_dot'^2      if rotary_inertia]

where ``u_1 = u_b - (h_b/2) w'`` and ``u_2 = u_t + (h_t/2) w'`` are the axial displacements of the
core's bottom and top surfaces: the core's axial displacement is linear through its thickness
(consistent with the kinematics), so its axial inertia is that of a linear field. The core has no
axial or bending stiffness (Mead–Markus). Face rotary inertia is off by default (Euler–Bernoulli
faces, as in the textbook formulas); ``rotary_inertia=True`` adds it.

Each energy is one density below (``face_strain_energy``, ``transverse_inertia``,
``axial_inertia``), the polarisation of its integrand in the fields and their x-derivatives
(``slope``, ``curvature``). On ``Field`` arguments it expands into products c f^(k) g^(l) of one
trial and one test derivative; each product is one scalar scikit-fem ``BilinearForm``
(``product_form``), evaluated element by element (``elemental``, the first half of ``asm``) on
the two fields' bases, placed at their dofs and summed (``Beam1D.assemble``). On scikit-fem's
``DiscreteField``s the same densities are the forms of an ``ElementComposite`` of the three
fields, which scikit-fem would evaluate at all 10 x 10 pairs of its basis functions, zero blocks
included (a build 1.3-2x slower). The mass matrix is that of ``kinetic_energy``, the sum of the
two inertia densities. The core's shear energy is a
sum over its material points, the Gauss points of the core (3 per element, where a nonlinear core
law keeps its state):

    U_core = 1/2 sum_q w_core,q G_q gamma_q^2,    gamma_q = (B_core u)_q,    w_core,q = b h_c dx_q,

``B_core`` being ``shear_strain`` evaluated at the points with ``Basis.probes``; this is the
quadrature of ``1/2 int G b h_c gamma^2 dx`` (exact for gamma^2, degree 4) with a modulus G_q per
point, so ``K(G_q) = K_faces + B_core^T diag(w_core G_q) B_core``.

Interpolation: cubic Hermite for ``w`` (``ElementLineHermite``), quadratic Lagrange for ``u_b``,
``u_t`` (``ElementLineP2``). ``w'`` is then a continuous piecewise quadratic, so the rigid-core
constraint ``u_t - u_b = -d w'`` is exactly representable and the element does not lock as
``G -> infinity``.

The global dofs are the three fields' in turn, ``[w | u_b | u_t]``, each numbered by scikit-fem's
``Dofs`` of its element (``Beam1D.field_dofs``); the matrices exposed are on the *free* dofs, what
``condense`` keeps after the support's dofs (``get_dofs`` of each field's basis on the named ends
``left``, ``right``) are removed. Supports leave rigid-body motions when they do not fix them
(simply supported: the axial translation of both faces; free-free: transverse translation,
rotation and axial translation); these are kept in the dof set (the stiffness is singular in
exactly those directions), listed in ``rigid_modes``, and the elastic modes are M-orthogonal to
them. This keeps the matrices sparse and does not constrain the exact modes (for a simply
supported sandwich the exact face displacements are ``u ∝ cos(kx)``, nonzero at the ends).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from numbers import Number
from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp
from skfem import Basis, BilinearForm, Element, ElementLineHermite, ElementLineP2, asm, condense
from skfem.element import DiscreteField
from skfem.mesh import MeshLine1

FIELDS = ("w", "u_b", "u_t")

# Which dofs each support fixes, per end of the beam (x = 0 "left", x = L "right"); "w'" is the slope.
CONSTRAINTS = {
    "cantilever": {"left": ("w", "w'", "u_b", "u_t")},
    "simply-supported": {"left": ("w",), "right": ("w",)},
    "clamped-clamped": {"left": ("w", "w'", "u_b", "u_t"), "right": ("w", "w'", "u_b", "u_t")},
    "free-free": {},
}
SUPPORTS = tuple(CONSTRAINTS)

# each constrained dof: its field, and scikit-fem's name of it in that field's element
_DOFNAMES = {"w": ("w", "u"), "w'": ("w", "u_x"), "u_b": ("u_b", "u"), "u_t": ("u_t", "u")}

# Gauss orders: the mass integrand (cubic x cubic) has degree 6; the core shear energy gamma^2
# has degree 4 (3 Gauss points per element, the points the core law lives on).
_INTORDER_MASS = 6
_INTORDER_CORE = 4


class Field:
    """A linear combination sum_k c_k d^k f_k/dx^k of the fields of an energy density, as a trial
    (``role="u"``) or test (``"v"``) function: ``terms`` maps (field name, k) to c_k. Sums, scalar
    multiples, ``slope`` and ``curvature`` stay Fields; a trial times a test Field is the
    ``Product`` of their terms, the density's expansion.

    Example: ``(Field.of("u_b", "u") - 0.5 * slope(Field.of("w", "u"))).terms``
    -> {("u_b", 0): 1.0, ("w", 1): -0.5}
    """

    def __init__(self, role: str, terms: dict) -> None:
        self.role, self.terms = role, terms

    @classmethod
    def of(cls, name: str, role: str) -> "Field":
        return cls(role, {(name, 0): 1.0})

    def derivative(self, order: int) -> "Field":
        return Field(self.role, {(f, k + order): c for (f, k), c in self.terms.items()})

    def __add__(self, other: "Field") -> "Field":
        if other.role != self.role:
            raise TypeError("a density adds fields of one role (trial or test)")
        terms = dict(self.terms)
        for key, c in other.terms.items():
            terms[key] = terms.get(key, 0.0) + c
        return Field(self.role, terms)

    def __sub__(self, other: "Field") -> "Field":
        return self + (-1.0) * other

    def __mul__(self, other):
        if isinstance(other, Number):
            return Field(self.role, {key: other * c for key, c in self.terms.items()})
        u, v = (self, other) if self.role == "u" else (other, self)
        if (u.role, v.role) != ("u", "v"):
            raise TypeError("a bilinear density multiplies one trial by one test field")
        return Product({(a, b): ca * cb for a, ca in u.terms.items() for b, cb in v.terms.items()})

    __rmul__ = __mul__


class Product(dict):
    """A bilinear density expanded: {((trial field, k), (test field, l)): c}, the integrand
    sum c (d^k u_f/dx^k)(d^l v_g/dx^l); sums and scalar multiples stay Products."""

    def __add__(self, other: "Product") -> "Product":
        out = Product(self)
        for key, c in other.items():
            out[key] = out.get(key, 0.0) + c
        return out

    def __mul__(self, c: float) -> "Product":
        return Product({key: c * value for key, value in self.items()})

    __rmul__ = __mul__


def slope(f):
    """d f/dx: of a ``Field`` of a density, or of a 1D ``DiscreteField`` at the quadrature points."""
    return f.derivative(1) if isinstance(f, Field) else f.grad[0]


def curvature(f):
    """d^2 f/dx^2: of a ``Field`` of a density, or of a Hermite ``DiscreteField`` at the quadrature
    points."""
    return f.derivative(2) if isinstance(f, Field) else f.hess[0, 0]


_DERIVATIVES = (lambda f: f, slope, curvature)


def product_form(k: int, l: int) -> BilinearForm:
    """The scalar form int (d^k u/dx^k)(d^l v/dx^l) dx, u trial, v test (k, l in 0..2)."""

    @BilinearForm
    def form(u, v, _):
        return _DERIVATIVES[k](u) * _DERIVATIVES[l](v)

    return form


def shear_strain(w_slope, u_b, u_t, h_c: float, d: float):
    """Core shear strain gamma = (u_t - u_b)/h_c + (d/h_c) w' (-), from fields at quadrature points
    or from operators (sparse matrices) that evaluate them.

    Example: ``shear_strain(0.0, 0.0, 1e-6, h_c=1e-3, d=2e-3)`` -> 1e-3 (the top face slid 1 um).
    """
    return (u_t - u_b) / h_c + (d / h_c) * w_slope


def core_surfaces(w, u_b, u_t, p):
    """Axial displacements (m) of the core's bottom and top surfaces, u_1 = u_b - (h_b/2) w' and
    u_2 = u_t + (h_t/2) w' (the faces' mid-lines carried to the interfaces by the slope)."""
    return u_b - 0.5 * p.h_b * slope(w), u_t + 0.5 * p.h_t * slope(w)


def face_strain_energy(w, u_b, u_t, v_w, v_b, v_t, p):
    """Faces' bending and stretching, U = 1/2 int EI_0 w''^2 + EA_b u_b'^2 + EA_t u_t'^2 dx,
    EI_0 = E_b I_b + E_t I_t (N m^2), EA = E b h (N)."""
    return (p.EI_0 * curvature(w) * curvature(v_w)
            + p.EA_b * slope(u_b) * slope(v_b) + p.EA_t * slope(u_t) * slope(v_t))


def transverse_inertia(w, u_b, u_t, v_w, v_b, v_t, p):
    """Translation of the section, T = 1/2 int m w_dot^2 dx, m = sum rho A (kg/m)."""
    return p.m * w * v_w


def axial_inertia(w, u_b, u_t, v_w, v_b, v_t, p):
    """The rest of the kinetic energy: faces' axial motion, the core's linear axial field and the
    faces' rotary inertia (``rhoI_0`` = rho_b I_b + rho_t I_t, or 0 when it is off),
    T = 1/2 int rhoA_b u_b_dot^2 + rhoA_t u_t_dot^2 + rhoA_c (u_1_dot^2 + u_1_dot u_2_dot + u_2_dot^2)/3
    + rhoI_0 w_dot'^2 dx."""
    u_1, u_2 = core_surfaces(w, u_b, u_t, p)
    v_1, v_2 = core_surfaces(v_w, v_b, v_t, p)
    return (p.rhoA_b * u_b * v_b + p.rhoA_t * u_t * v_t
            + p.rhoA_c / 3.0 * (u_1 * v_1 + 0.5 * (u_1 * v_2 + u_2 * v_1) + u_2 * v_2)
            + p.rhoI_0 * slope(w) * slope(v_w))


def kinetic_energy(w, u_b, u_t, v_w, v_b, v_t, p):
    """All of the kinetic energy, T = transverse_inertia + axial_inertia."""
    return transverse_inertia(w, u_b, u_t, v_w, v_b, v_t, p) + axial_inertia(w, u_b, u_t, v_w, v_b, v_t, p)


class SlopeOf(Element):
    """The x-derivative of a 1D element as an element of its own: the same dofs, basis functions
    phi_i'. ``Basis(mesh, SlopeOf(e)).probes(x)`` then evaluates f'(x) the way
    ``Basis(mesh, e).probes(x)`` evaluates f(x).

    Example: ``Basis(MeshLine(np.linspace(0, 1, 3)), SlopeOf(ElementLineP2())).probes(np.array([[0.3]]))``
    """

    def __init__(self, elem: Element) -> None:
        self.elem = elem
        for name in ("nodal_dofs", "facet_dofs", "edge_dofs", "interior_dofs", "maxdeg", "dofnames",
                     "doflocs", "refdom"):
            setattr(self, name, getattr(elem, name))

    def gbasis(self, mapping, X, i, tind=None):
        return (DiscreteField(slope(self.elem.gbasis(mapping, X, i, tind=tind)[0])),)


class CurvatureOf(SlopeOf):
    """The second x-derivative of a 1D element (a Hermite one: C1, with a Hessian) as an element of
    its own, for ``Basis.probes`` of f''(x), as ``SlopeOf`` for f'(x)."""

    def gbasis(self, mapping, X, i, tind=None):
        return (DiscreteField(curvature(self.elem.gbasis(mapping, X, i, tind=tind)[0])),)


@dataclass(repr=False)
class SortedMeshLine(MeshLine1):
    """``MeshLine`` on increasing nodes x_0 < ... < x_n, element e = [x_e, x_e+1], whose element
    finder (used by ``Basis.probes``) is a binary search: skfem's compares every point with every
    element, O(points x elements), ~20 s for the core points of 10000 elements. A point on a node
    belongs to the element on its right (the last node to the last element), as in skfem.

    Example: ``SortedMeshLine.on(np.linspace(0, 1, 5)).element_finder()(np.array([0.3, 1.0]))`` -> [1, 3]
    """

    @classmethod
    def on(cls, x_nodes: np.ndarray) -> "SortedMeshLine":
        e = np.arange(len(x_nodes) - 1, dtype=np.int32)
        return cls(np.atleast_2d(np.asarray(x_nodes, dtype=float)), np.vstack((e, e + 1)))

    def element_finder(self, mapping=None):
        x_nodes, last = self.p[0], self.t.shape[1] - 1

        def finder(x):
            if np.any((x < x_nodes[0]) | (x > x_nodes[-1])):
                raise ValueError("Point is outside of the mesh.")
            return np.minimum(np.searchsorted(x_nodes, x, side="right") - 1, last).astype(np.int32)

        return finder


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    value = float(value)
    if not np.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound} (got {value})")
    return value


def _weighted_gram(A: sp.spmatrix, weight: np.ndarray) -> sp.csr_matrix:
    """A^T diag(weight) A: a quadrature over the rows of A."""
    return (A.T @ sp.diags(weight) @ A).tocsr()


class Beam1D:
    """Finite-element matrices of a three-layer sandwich beam (layerwise Mead–Markus kinematics).

    Parameters (SI): ``length`` L (m), ``width`` b (m); ``h_bottom``, ``h_core``, ``h_top``
    thicknesses (m); ``E_bottom``, ``E_top`` face Young's moduli (Pa); ``rho_bottom``, ``rho_core``,
    ``rho_top`` densities (kg/m^3); ``support`` one of ``SUPPORTS`` (cantilever: clamped at x = 0,
    free at x = L); ``n_elements`` (>= 1); ``rotary_inertia`` adds the faces' rotary inertia.

    Equations (module docstring): stiffness ``K(G_q) = K_faces + B_core^T diag(w_core G_q) B_core``,
    so the core strain energy is ``1/2 sum_q w_core G_q gamma_q^2`` with ``gamma_q = B_core @ u``;
    free vibration ``(K - omega^2 M) u = 0``. ``M``, ``K_faces``, ``M_transverse``, ``B_core`` are on
    the free dofs; ``M_full``, ``K_faces_full``, ``B_core_full`` on all of them (before supports).

    Example::

        beam = Beam1D(length=0.3, width=0.02, h_bottom=1e-3, h_core=0.5e-3, h_top=1e-3,
                      E_bottom=70e9, E_top=70e9, rho_bottom=2700, rho_core=1000,
                      rho_top=2700, support="simply-supported", n_elements=40)
        K = beam.stiffness(1e6 * (1 + 0.5j))        # complex core modulus G(1 + i eta)
        f = beam.point_force(0.15)                   # unit transverse force at mid-span
    """

    model_kind = "beam1d"    # summary.json model.kind; what writers and analyses branch on

    def __init__(
        self,
        *,
        length: float,
        width: float,
        h_bottom: float,
        h_core: float,
        h_top: float,
        E_bottom: float,
        E_top: float,
        rho_bottom: float,
        rho_core: float,
        rho_top: float,
        support: str,
        n_elements: int,
        rotary_inertia: bool = False,
    ) -> None:
        self.length = _check_positive("length", length)
        self.width = _check_positive("width", width)
        self.h_bottom = _check_positive("h_bottom", h_bottom)
        self.h_core = _check_positive("h_core", h_core)
        self.h_top = _check_positive("h_top", h_top)
        self.E_bottom = _check_positive("E_bottom", E_bottom)
        self.E_top = _check_positive("E_top", E_top)
        self.rho_bottom = _check_positive("rho_bottom", rho_bottom, allow_zero=True)
        self.rho_core = _check_positive("rho_core", rho_core, allow_zero=True)
        self.rho_top = _check_positive("rho_top", rho_top, allow_zero=True)
        if support not in SUPPORTS:
            raise ValueError(f"support must be one of {', '.join(SUPPORTS)} (got {support!r})")
        self.support = support
        if int(n_elements) != n_elements or n_elements < 1:
            raise ValueError(f"n_elements must be an integer >= 1 (got {n_elements})")
        self.n_elements = int(n_elements)
        self.rotary_inertia = bool(rotary_inertia)
        self.d = self.h_core + 0.5 * (self.h_bottom + self.h_top)

        self.mesh = SortedMeshLine.on(np.linspace(0.0, self.length, self.n_elements + 1)).with_boundaries(
            {"left": lambda x: x[0] == 0.0, "right": lambda x: x[0] == self.length})
        # one element object per element kind and mesh: skfem caches a Hermite element's inverted
        # dof matrices on it (for the mesh it first saw)
        hermite, p2 = ElementLineHermite(), ElementLineP2()
        try:
            w_basis = Basis(self.mesh, hermite, intorder=_INTORDER_MASS)
        except np.linalg.LinAlgError:
            # skfem inverts each element's Hermite dof matrix (entries ~ h^3): singular for tiny h
            raise ValueError(f"n_elements = {self.n_elements} (model.elements): elements of "
                             f"{self.length / self.n_elements:.3g} m are too short for the cubic Hermite basis "
                             "in double precision; use fewer elements") from None
        # per field its basis (u_b and u_t share one; all on one quadrature) and its global dofs
        u_basis = w_basis.with_element(p2)
        self.bases = {"w": w_basis, "u_b": u_basis, "u_t": u_basis}
        offsets = np.cumsum([0] + [self.bases[f].N for f in FIELDS])
        self.field_dofs = {f: np.arange(offsets[i], offsets[i + 1]) for i, f in enumerate(FIELDS)}
        self.n_total = int(offsets[-1])
        # the slope of w at the core's material points, the Gauss points of the 3-point rule (its
        # basis's quadrature); the slope bases are for probes (their own quadrature is unused)
        self._slope_bases = {hermite: Basis(self.mesh, SlopeOf(hermite), intorder=_INTORDER_CORE,
                                            dofs=w_basis.dofs, disable_doflocs=True)}

        self._assemble_full()
        self._apply_support()

    # ----------------------------------------------------------------- assembly
    def _form_parameters(self) -> dict[str, float]:
        """The section constants the forms read (SI): EI_0, EA_b, EA_t; m, rhoA_b, rhoA_t, rhoA_c,
        rhoI_0 (0 without rotary inertia); h_b, h_t (for u_1, u_2)."""
        b, hb, hc, ht = self.width, self.h_bottom, self.h_core, self.h_top
        A_b, A_c, A_t = b * hb, b * hc, b * ht
        I_b, I_t = b * hb**3 / 12.0, b * ht**3 / 12.0
        return {
            "EI_0": self.E_bottom * I_b + self.E_top * I_t,
            "EA_b": self.E_bottom * A_b,
            "EA_t": self.E_top * A_t,
            "m": self.rho_bottom * A_b + self.rho_core * A_c + self.rho_top * A_t,
            "rhoA_b": self.rho_bottom * A_b,
            "rhoA_t": self.rho_top * A_t,
            "rhoA_c": self.rho_core * A_c,
            "rhoI_0": (self.rho_bottom * I_b + self.rho_top * I_t) if self.rotary_inertia else 0.0,
            "h_b": hb,
            "h_t": ht,
        }

    def _product(self, products: dict, f: str, k: int, g: str, l: int):
        """(rows, cols, data) of ``product_form(k, l)``, trial field f, test field g, element by
        element on their bases' own dofs (``elemental``: summed where the energy's matrix is built).
        ``products`` keeps them for the assemblies that share it: one evaluation per pair of
        elements and derivatives (u_b and u_t share theirs), the swapped pair its transpose."""
        bf, bg = self.bases[f], self.bases[g]
        key = (bf.elem, k, bg.elem, l)
        if key not in products:
            swapped = (bg.elem, l, bf.elem, k)
            if swapped in products:
                rows, cols, data = products[swapped]
                products[key] = cols, rows, data
            else:
                coo = product_form(k, l).elemental(bf, bg)
                products[key] = coo.indices[0], coo.indices[1], coo.data
        return products[key]

    def assemble(self, density, products: dict | None = None, **p) -> sp.csr_matrix:
        """(n_total, n_total) matrix of the bilinear ``density(w, u_b, u_t, v_w, v_b, v_t, p)``:
        its expansion on ``Field``s, sum c f^(k) g^(l), each product's element matrices
        (``_product``) placed at the rows of g's dofs and the columns of f's and summed; ``p`` the
        parameters the density reads; ``products`` a dict shared by several assemblies (none kept
        on the beam: at 1e5 elements they would hold ~0.1 GB)."""
        products = {} if products is None else products
        expansion = density(*(Field.of(f, "u") for f in FIELDS), *(Field.of(f, "v") for f in FIELDS),
                            SimpleNamespace(**p))
        rows, cols, data = [], [], []
        for ((f, k), (g, l)), c in expansion.items():
            if c != 0.0:
                r, s, d = self._product(products, f, k, g, l)
                rows.append(self.field_dofs[g][r])
                cols.append(self.field_dofs[f][s])
                data.append(c * d)
        A = sp.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.n_total, self.n_total)).tocsr()
        A.eliminate_zeros()         # as asm does: the pattern is the nonzero couplings
        return A

    def _assemble_full(self) -> None:
        p, products = self._form_parameters(), {}
        self.K_faces_full = self.assemble(face_strain_energy, products, **p)
        self.M_full = self.assemble(kinetic_energy, products, **p)
        core = self._slope_bases[self.bases["w"].elem]
        self.x_core = np.asarray(core.global_coordinates())[0].ravel()
        self.w_core = core.dx.ravel() * self.width * self.h_core
        self.B_core_full = self._shear_strain_operator(self.x_core)

    # the transverse part of M, which only mode classification and tests read: built when asked
    @cached_property
    def M_transverse_full(self) -> sp.csr_matrix:
        return self.assemble(transverse_inertia, **self._form_parameters())

    @cached_property
    def M_transverse(self) -> sp.csr_matrix:
        return condense(self.M_transverse_full, I=self.free_dofs, expand=False).tocsr()

    # the names tests/beam/test_frf.py reads (full matrices before supports)
    _M_full = property(lambda self: self.M_full)
    _K_faces_full = property(lambda self: self.K_faces_full)
    _B_full = property(lambda self: self.B_core_full)

    def _apply_support(self) -> None:
        fixed = [self.field_dofs[field][self.bases[field].get_dofs(end).all([name])]
                 for end, names in CONSTRAINTS[self.support].items()
                 for field, name in map(_DOFNAMES.get, names)]
        self.fixed_dofs = np.unique(np.concatenate(fixed)).astype(int) if fixed else np.zeros(0, dtype=int)
        free = np.ones(self.n_total, dtype=bool)
        free[self.fixed_dofs] = False
        self.free_dofs = np.flatnonzero(free)
        self.n = self.free_dofs.size
        K_faces, M = condense(self.K_faces_full, self.M_full, I=self.free_dofs, expand=False)
        self.K_faces, self.M = K_faces.tocsr(), M.tocsr()
        self.B_core = self.B_core_full[:, self.free_dofs].tocsr()
        self.K_core_unit = _weighted_gram(self.B_core, self.w_core)
        self.rigid_modes = self._rigid_modes()
        self.reference_point = self.length if self.support == "cantilever" else (
            0.0 if self.support == "free-free" else 0.5 * self.length
        )

    # --------------------------------------------------------------- operators
    def interpolate(self, w=None, dw=None, u_b=None, u_t=None) -> np.ndarray:
        """Full dof vector interpolating callables w(x), its slope dw(x), u_b(x), u_t(x) (m)."""
        full = np.zeros(self.n_total)
        x_nodes = self.mesh.p[0]
        nodal = self.field_dofs["w"][self.bases["w"].nodal_dofs]
        if w is not None:
            full[nodal[0]] = w(x_nodes)
        if dw is not None:
            full[nodal[1]] = dw(x_nodes)
        for name, fun in (("u_b", u_b), ("u_t", u_t)):
            if fun is not None:
                full[self.field_dofs[name]] = fun(self.bases[name].doflocs[0])
        return full

    def _rigid_modes(self) -> np.ndarray:
        one = lambda x: np.ones_like(x)  # noqa: E731
        zero = lambda x: np.zeros_like(x)  # noqa: E731
        half_d = 0.5 * self.d
        axial = self.interpolate(u_b=one, u_t=one)
        modes = []
        if self.support == "simply-supported":
            modes = [axial]
        elif self.support == "free-free":
            # rotation about mid-height between the face mid-lines keeps gamma = 0 and w'' = 0
            rotation = self.interpolate(
                w=lambda x: x - 0.5 * self.length,
                dw=one,
                u_b=lambda x: half_d * np.ones_like(x),
                u_t=lambda x: -half_d * np.ones_like(x),
            )
            modes = [self.interpolate(w=one, dw=zero), rotation, axial]
        if not modes:
            return np.zeros((self.n, 0))
        R = np.column_stack([m[self.free_dofs] for m in modes])
        # M-orthonormalise so that the projection off the rigid span is R R^T M
        for j in range(R.shape[1]):
            for i in range(j):
                R[:, j] -= (R[:, i] @ (self.M @ R[:, j])) * R[:, i]
            R[:, j] /= np.sqrt(R[:, j] @ (self.M @ R[:, j]))
        return R

    def expand(self, u: np.ndarray) -> np.ndarray:
        """Full dof vector (zeros on the fixed dofs) from a free-dof vector (or matrix of columns)."""
        u = np.asarray(u)
        full = np.zeros((self.n_total,) + u.shape[1:], dtype=u.dtype)
        full[self.free_dofs] = u
        return full

    def _probes(self, field: str, x: np.ndarray, derivative: int) -> sp.coo_matrix:
        """(len(x), N_field): ``field`` (or its slope; for derivative 2 its curvature, w only) at points
        x on its own basis's dofs."""
        elem = self.bases[field].elem
        if derivative == 0:
            return self.bases[field].probes(x.reshape(1, -1)).tocoo()
        key = elem if derivative == 1 else (elem, derivative)
        if key not in self._slope_bases:
            self._slope_bases[key] = Basis(self.mesh, (SlopeOf if derivative == 1 else CurvatureOf)(elem), intorder=1,
                                           dofs=self.bases[field].dofs, disable_doflocs=True)
        return self._slope_bases[key].probes(x.reshape(1, -1)).tocoo()

    def _place(self, P: sp.coo_matrix, field: str) -> sp.csr_matrix:
        """(rows, n_total): a field's operator ``P`` with its columns at the field's global dofs."""
        return sp.csr_matrix((P.data, (P.row, self.field_dofs[field][P.col])), shape=(P.shape[0], self.n_total))

    def _probe(self, field: str, x: np.ndarray, derivative: int) -> sp.csr_matrix:
        """(len(x), n_total): ``field`` (or its slope) at points x."""
        return self._place(self._probes(field, x, derivative), field)

    def _shear_strain_operator(self, x: np.ndarray) -> sp.csr_matrix:
        u = self._probes("u_b", x, 0)           # u_b and u_t share their basis: one probe
        return shear_strain(self._probe("w", x, 1), self._place(u, "u_b"), self._place(u, "u_t"),
                            self.h_core, self.d).tocsr()

    def _points(self, x) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x, dtype=float))
        if x.size and (x.min() < 0 or x.max() > self.length):
            raise ValueError(f"x must lie in [0, {self.length}] m (got {x.min()}..{x.max()})")
        return x

    def field_operator(self, field: str, x, derivative: int = 0) -> sp.csr_matrix:
        """Sparse (len(x), n) map from free dofs to ``field`` in {"w", "u_b", "u_t"} (m) or its
        x-derivative (``derivative=1``) at points x (m)."""
        if field not in FIELDS:
            raise ValueError(f"field must be one of w, u_b, u_t (got {field!r})")
        if derivative not in (0, 1):
            raise ValueError(f"derivative must be 0 or 1 (got {derivative!r})")
        return self._probe(field, self._points(x), derivative)[:, self.free_dofs].tocsr()

    def gamma_operator(self, x) -> sp.csr_matrix:
        """Sparse (len(x), n): core shear strain gamma = (u_t - u_b)/h_c + (d/h_c) w' at points x."""
        return self._shear_strain_operator(self._points(x))[:, self.free_dofs].tocsr()

    def core_axial_strain_operators(self, x=None) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Sparse (len(x), n) maps to the core's axial strain at its bottom and top surfaces,

            eps_1 = u_b' - (h_b/2) w'',     eps_2 = u_t' + (h_t/2) w''      (-),

        the x-derivatives of ``core_surfaces`` (the core's axial displacement is linear through its
        thickness between them). Default x: the core points ``x_core``.
        Example: ``e1, e2 = beam.core_axial_strain_operators(); e1 @ phi``."""
        x = self.x_core if x is None else self._points(x)
        curv = self._probe("w", x, 2)
        e1 = self._probe("u_b", x, 1) - 0.5 * self.h_bottom * curv
        e2 = self._probe("u_t", x, 1) + 0.5 * self.h_top * curv
        return e1[:, self.free_dofs].tocsr(), e2[:, self.free_dofs].tocsr()

    def deflection_operator(self, x) -> sp.csr_matrix:
        """Sparse (len(x), n): transverse deflection w (m) at points x (m)."""
        return self.field_operator("w", x)

    @property
    def amplitude_definition(self) -> str:
        """In words, the deflection that ``peak_deflection`` calls a mode's amplitude."""
        if self.support == "cantilever":
            return f"tip deflection (x = {self.length:g} m)"
        return "largest deflection of each mode over the span"

    def deflection_warnings(self, amplitudes) -> list[str]:
        """``deflection_warnings`` (module function) of this beam.
        Example: ``Beam1D(..., length=0.3, ...).deflection_warnings([10.0])`` -> one warning."""
        return deflection_warnings(amplitudes, self.length, self.h_bottom + self.h_core + self.h_top, self.support)

    def peak_deflection(self, phi) -> tuple[float, complex]:
        """(x, w(x)) of the deflection that defines the amplitude of a shape ``phi`` (free dofs,
        real or complex): the tip for a cantilever, else the point of largest |w| over the span.

        Scaling ``phi * A / w`` makes that deflection A (m).  The largest nodal |w| is refined on
        32 points per element over the two elements beside it and a parabola through the best
        three (the cubic w has its extremum inside an element).  Example: for mode 2 of a simply supported beam x is L/4 or 3L/4, never the node
        at mid-span.
        """
        phi = np.asarray(phi)
        if self.support == "cantilever":
            return self.length, complex((self.deflection_operator([self.length]) @ phi)[0])
        nodal = np.abs(self.expand(phi)[self.field_dofs["w"][self.bases["w"].nodal_dofs[0]]])
        return refine_peak(self.deflection_operator, self.mesh.p[0], nodal, phi)

    def point_force(self, x: float) -> np.ndarray:
        """(n,) load vector of a unit transverse force (1 N, +z) at x (m): f = N(x)^T."""
        return np.asarray(self.deflection_operator([x]).toarray()[0])

    def rigid_translation(self) -> np.ndarray:
        """(n,) unit transverse rigid-body motion (w = 1, w' = 0, u = 0) on the free dofs."""
        return self.interpolate(w=np.ones_like, dw=np.zeros_like)[self.free_dofs]

    def base_acceleration_load(self) -> np.ndarray:
        """(n,) load per unit base acceleration (m/s^2) in coordinates relative to the moving
        supports: f = -(M_full r)_free, r the transverse rigid translation including the fixed dofs.

        ``-M @ rigid_translation()`` differs from it by the mass coupling of the fixed dofs."""
        r = self.interpolate(w=np.ones_like, dw=np.zeros_like)
        return -(self.M_full @ r)[self.free_dofs]

    def core_stiffness(self, G_q) -> sp.csr_matrix:
        """B_core^T diag(w_core G_q) B_core; G_q (Pa) scalar or (n_q,), real or complex."""
        G_q = np.asarray(G_q)
        if G_q.ndim == 0:
            return (self.K_core_unit * G_q[()]).tocsr()
        if G_q.shape != self.w_core.shape:
            raise ValueError(f"G_q must be a scalar or have shape {self.w_core.shape} (got {G_q.shape})")
        return _weighted_gram(self.B_core, self.w_core * G_q)

    def stiffness(self, G_q) -> sp.csr_matrix:
        """K = K_faces + B_core^T diag(w_core G_q) B_core (N/m); G_q (Pa) scalar or per point."""
        return (self.K_faces + self.core_stiffness(G_q)).tocsr()

    # ------------------------------------------- the BeamModel protocol (beamdamp.model)
    RIGID_DESCRIPTION = {
        "simply-supported": "axial translation of both faces (not fixed by the supports)",
        "free-free": "transverse translation, rotation, axial translation",
    }

    @property
    def rigid_description(self) -> str:
        """The zero-frequency motions the support leaves (summary.json ``rigid_modes``)."""
        return self.RIGID_DESCRIPTION.get(self.support, "none")

    def solve_modes(self, G_q, n_modes: int):
        """``beamdamp.analyses.modal.beam1d_modes`` of this beam (banded shift-invert Lanczos/Arnoldi)."""
        from beamdamp.analyses.modal import beam1d_modes

        return beam1d_modes(self, G_q, n_modes)

    def harmonic_solver(self, K, M):
        """factor(omega2) -> solve(b), x = (K - omega2 M)^{-1} b: one banded LU per frequency
        (``beamdamp.analyses.modal.BandedLU``: one ordering and band layout for every frequency;
        the bandwidth is ~10 in the RCM ordering, so each is O(n))."""
        from beamdamp.analyses.modal import BandedLU

        lu = BandedLU(K + M)
        K_band, M_band = lu.band(K), lu.band(M)
        return lambda omega2: lu.factor(K_band - omega2 * M_band)

    def normalise_shape(self, u: np.ndarray) -> np.ndarray:
        """Scale a (complex) shape so that its largest displacement component (|w|, or |u_b|, |u_t|
        for an axial mode, sampled at 4 points per element) is 1 and real."""
        x = np.linspace(0.0, self.length, 4 * self.n_elements + 1)
        samples = np.concatenate([self.field_operator(f, x) @ u for f in FIELDS])
        shape = u / samples[np.argmax(np.abs(samples))]
        return shape.real if np.allclose(np.imag(shape), 0.0) else shape

    def summary_model(self) -> dict:
        """The ``model`` entry of summary.json (besides ``kind``)."""
        return {"elements": self.n_elements, "dofs": self.n, "core_points": int(self.x_core.size),
                "rotary_inertia": self.rotary_inertia, "support": self.support}

    def description(self) -> str:
        return (f"{self.n_elements} elements, {self.n} dofs, face rotary inertia "
                f"{'on' if self.rotary_inertia else 'off'}")

    def section(self) -> dict[str, float]:
        """Section properties (SI): face axial/bending stiffnesses, mass per length, the monolithic
        (rigid-core) bending stiffness EI_inf = E_bI_b + E_tI_t + d^2 (E_bA_b E_tA_t)/(E_bA_b + E_tA_t)
        and the faces-alone one EI_0 = E_bI_b + E_tI_t."""
        p = self._form_parameters()
        EA_b, EA_t = p["EA_b"], p["EA_t"]
        return {
            "EA_bottom": EA_b,
            "EA_top": EA_t,
            "EI_faces": p["EI_0"],
            "EI_monolithic": p["EI_0"] + self.d**2 * EA_b * EA_t / (EA_b + EA_t),
            "mass_per_length": p["m"],
        }


def deflection_warnings(amplitudes, length: float, thickness: float, support: str) -> list[str]:
    """Where the small-deflection (linear kinematics) theory of a beam of ``length`` and total
    ``thickness`` (m) ends, for vibration amplitudes A (m): A > 0.1 L (rotations of ~0.1-0.3 rad:
    geometric nonlinearity of order (A/L)^2 and more), and on clamped-clamped supports (axially
    restrained) A above the total thickness (membrane stretching stiffens the beam; not modelled).
    Example: ``deflection_warnings([10.0], 0.3, 0.012, "cantilever")`` -> one warning."""
    A = float(np.max(np.abs(np.atleast_1d(np.asarray(amplitudes, dtype=float))), initial=0.0))
    out = []
    if A > 0.1 * length:
        out.append(f"amplitude {A:g} m is {A / length:.0%} of the length {length:g} m: small-deflection "
                   "beam theory (used here) ends near 10 %; the results are an extrapolation")
    if support == "clamped-clamped" and A > thickness:
        out.append(f"amplitude {A:g} m exceeds the thickness {thickness:g} m of a beam with both ends clamped: "
                   "membrane stretching (not modelled) stiffens it")
    return out


def refine_peak(deflection_operator, x_nodes, nodal, phi) -> tuple[float, complex]:
    """(x, w(x)) of the largest deflection of ``phi``: from the node of largest ``nodal`` |w|
    (at ``x_nodes``), refined on 32 points per element over the two elements beside it and a
    parabola through the best three; ``deflection_operator(x)`` gives w at x from ``phi``'s dofs.
    Example: ``refine_peak(beam.deflection_operator, beam.mesh.p[0], abs(w_nodes), phi)``."""
    k = int(np.argmax(nodal))
    x_nodes = np.asarray(x_nodes)
    x = np.linspace(x_nodes[max(k - 1, 0)], x_nodes[min(k + 1, x_nodes.size - 1)], 65)
    w = np.abs(deflection_operator(x) @ phi)
    j = int(np.argmax(w))
    x_peak = x[j]
    if 0 < j < x.size - 1 and w[j - 1] - 2 * w[j] + w[j + 1] < 0:     # parabola through 3 samples
        x_peak += 0.5 * (w[j - 1] - w[j + 1]) / (w[j - 1] - 2 * w[j] + w[j + 1]) * (x[1] - x[0])
    return float(x_peak), complex((deflection_operator([x_peak]) @ phi)[0])
