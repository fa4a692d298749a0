"""Masing law with a modified-hyperbolic backbone, realised exactly by a parallel Iwan assembly,
optionally with a non-dissipative elastic branch in parallel.

Backbone of the hysteretic (Iwan) part (virgin loading curve; the modified hyperbolic, or MKZ,
form of Darendeli 2001 for b = a, with a = 1 the hyperbolic form of Hardin & Drnevich 1972)::

    tau_bb(gamma) = G_max gamma / (1 + x^a)^(b/a),   x = |gamma| / gamma_r,
    G_sec/G_max = (1 + x^a)^(-b/a)  (b = a: 1 / (1 + x^a), the MKZ form, the default)

G_max (Pa) the small-strain modulus of the hysteretic part, gamma_r (-) the reference strain,
a (-) the curvature of the transition, b (-) the large-strain exponent (tau_bb ~ gamma^(1-b);
b = 1: a plateau tau_bb -> G_max gamma_r, the generalised hyperbola). The backbone is concave
(d2 tau_bb / d gamma2 <= 0, so the Iwan weights below are >= 0) for 0 < b <= 1 and any a > 0;
with b = a (MKZ) that needs 0 < a <= 1.

Elastic branch (optional, G_E > 0; the structure of the paper's reduced law tau_D + G_E gamma,
with a split that depends on the amplitude like the paper's Psi(xi))::

    tau_E = G_E(A) gamma,   G_E(A) = G_E / (1 + A / gamma_E),   A = max |gamma| so far,
    psi_E = G_E(A) gamma^2 / 2,   D_E = -(1/2) G_E'(A) A^2 dA >= 0

(a secant, Mullins-type memory: the branch stiffens nowhere, it softens when the strain reaches
a new largest |gamma|, and then unloads and reloads linearly with the softened modulus; on the
envelope |gamma| = A it is the hyperbola G_E gamma / (1 + |gamma|/gamma_E)). gamma_E = inf (the
default) is a linear spring G_E, which keeps the law a Masing law; a finite gamma_E breaks the
Masing link between G_sec and eta: at amplitude gamma_m the branch adds G_E(gamma_m) gamma_m to
tau_m and nothing to E_diss. Over a steady loop A = gamma_m is constant and the branch is
linear elastic; its dissipation (closed form over an increment, u = 1 + A / gamma_E)::

    D_E = (G_E gamma_E^2 / 2) [h(u1) - h(u0)],   h(1 + x) = int_0^x t^2 / (1 + t)^2 dt
        = x + x / (1 + x) - 2 ln(1 + x).

Masing rules (Masing 1926; Kramer 1996, *Geotechnical Earthquake Engineering*, Sec. 6.4): a
branch that starts at the reversal (gamma_rev, tau_rev) follows
tau = tau_rev + 2 tau_bb((gamma - gamma_rev) / 2), and the loop closes on the older branch it meets.
Realisation: an Iwan (1966) parallel assembly of Jenkins elements (spring k_j in series with a
slider that slips at the strain +-gamma_j) obeys these rules exactly for every strain path, with
the piecewise-linear backbone through the nodes (gamma_j, tau_bb(gamma_j)):

    nodes gamma_j = geomspace(node_min, node_max, n),   n = nodes_per_decade per decade (strains,
        fixed: the discretisation does not move with the parameters, so a fit sees smooth curves),
    s_j = (tau_bb(gamma_j) - tau_bb(gamma_{j-1})) / (gamma_j - gamma_{j-1})    (gamma_0 = 0),
    k_j = s_j - s_{j+1}  (s_{n+1} = 0: beyond the last node the backbone is flat),
    tau = sum_j k_j e_j,   e_j = gamma - p_j,   |e_j| <= gamma_j  (p_j: slider position),
    G_T = sum_j k_j = s_1  (= G_max to O((node_min/gamma_r)^a)).

Below node_min the law is linear (no dissipation), above node_max perfectly plastic.

Each increment is exact (a monotone increment moves every slider one way only): free energy
psi = sum_j k_j e_j^2 / 2, dissipation D = sum_j k_j gamma_j |Delta p_j| (J/m^3), so
work = Delta psi + D increment by increment.

Steady symmetric loop at amplitude gamma_m (reached from the virgin state, so A = gamma_m) of
the (discrete) Iwan backbone F (closed forms, Masing for the Iwan part):

    tau_m = F(gamma_m) + G_E(gamma_m) gamma_m,   E_diss = 8 int_0^gamma_m F dgamma - 4 gamma_m F(gamma_m),
    eta = E_diss / (pi tau_m gamma_m)           (the paper's eta = E_diss / (2 pi E_stored))

and for the continuous hyperbolic backbone (a = 1, x = gamma_m / gamma_r) the classical damping
(Darendeli 2001, Eq. for D_Masing,a=1; damping ratio D = eta / 2)

    eta = (4/pi) [2 (1 + x)(x - ln(1 + x)) / x^2 - 1]   -> 4x / (3 pi) (x -> 0), 4/pi (x -> inf);

``masing_hyperbolic_loss_factor``. A power-law backbone tau ~ gamma^(1-a) at large strain gives
the plateau eta -> 4a / (pi (2 - a)).

Example::

    law = MasingLaw(G_max=5e8, gamma_r=1e-3, a=0.9)
    tau = law.stress_history(2e-3 * np.sin(np.linspace(0, 6 * np.pi, 601)))
    law.secant_modulus(2e-3), law.loss_factor(2e-3)
    MasingLaw(G_max=2.5e7, gamma_r=2e-4, a=1.3, b=1.0, G_E=1.5e7, gamma_E=2.4e-4).loss_factor(1e-2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numba
import numpy as np

from constitutive.laws import _check_param, _check_path, _check_strain, _Described

__all__ = ["MasingLaw", "IwanState", "IwanParams", "iwan_point", "masing_hyperbolic_loss_factor"]

MAX_ELEMENTS = 4096   # the default discretisation has 217; a guard against memory blow-ups
A_MAX = 10.0          # the transition curvature a, when b is given (beyond ~10 the backbone is bilinear)


class IwanState(NamedTuple):
    """State of a set of material points of a MasingLaw (arrays; ``slip`` has one more axis).

    gamma: shear strain (-), shape S; tau_D: the (hysteretic) stress (Pa), shape S;
    dissipated: accumulated dissipation density (J/m^3), shape S; slip: the internal variables,
    shape S + (n_internal,): the slider positions p_j (-) and, with an elastic branch with memory
    (G_E > 0, finite gamma_E), the largest |gamma| so far as the last column. Same field names as ``constitutive.laws.LawState`` plus ``slip``.
    Example: ``MasingLaw(5e8, 1e-3).initial_state(3).slip.shape`` -> (3, n_internal).
    """

    gamma: np.ndarray
    tau_D: np.ndarray
    dissipated: np.ndarray
    slip: np.ndarray


def masing_hyperbolic_loss_factor(x):
    """eta of the steady Masing loop of the continuous hyperbolic backbone, x = gamma_m / gamma_r >= 0.

    eta = (4/pi) [2 (1 + x)(x - ln(1 + x)) / x^2 - 1] (Darendeli 2001; module docstring), by its
    series sum_n 2 (-1)^(n+1) x^n / ((n+1)(n+2)) below x = 0.1 (the closed form cancels there).
    Example: ``masing_hyperbolic_loss_factor(1.0)`` -> 0.4881.
    """
    x = np.asarray(x, dtype=float)
    if np.any(x < 0) or not np.all(np.isfinite(x)):
        raise ValueError("x = gamma_m / gamma_r must be finite and >= 0")
    small = x < 0.1
    xs = np.where(small, x, 0.0)
    series = sum(2.0 * (-1.0) ** (n + 1) * xs**n / ((n + 1) * (n + 2)) for n in range(1, 16))
    xl = np.where(small, 1.0, x)
    closed = 2.0 * (1.0 + xl) * (xl - np.log1p(xl)) / xl**2 - 1.0
    return (4.0 / np.pi * np.where(small, series, closed))[()]


class IwanParams(NamedTuple):
    """Parameter record of the Iwan point kernel: spring stiffnesses k_j (Pa) and slip strains
    gamma_j (-) of the Jenkins elements, float arrays of one length; the elastic branch G_E (Pa,
    0: none), gamma_E (-, inf: linear) and memory (1 when z holds A = max |gamma| after the sliders)."""

    k: np.ndarray
    gy: np.ndarray
    G_E: float = 0.0
    gamma_E: float = math.inf
    memory: int = 0


@numba.njit(cache=True, inline="always")
def _h_memory(x):
    """h(1 + x) = int_0^x t^2/(1 + t)^2 dt = x + x/(1 + x) - 2 ln(1 + x) (x >= 0), by its series
    sum_n (-1)^(n+1) n x^(n+2)/(n+2) below x = 0.05 (the closed form cancels there)."""
    if x < 0.05:
        term, total = x * x, 0.0
        for n in range(1, 14):
            term *= -x if n > 1 else x
            total += n * term / (n + 2)
        return total
    return x + x / (1.0 + x) - 2.0 * math.log1p(x)


_ROUNDOFF = 8.0 * np.finfo(float).eps


@numba.njit(cache=True)
def iwan_point(p, q, g0, g1, z0, z1):
    """Point kernel of MasingLaw: point q from strain g0 to g1 in one monotone increment.

    z0[q, j] (read) and z1[q, j] (written) are the slider positions p_j; each element follows
    p_j <- clip(p_j, g1 - gamma_j, g1 + gamma_j) (exact for a monotone increment). Returns
    (tau1, tangent1, psi1, D) with e_j = g1 - p_j:

        tau1 = sum_j k_j e_j,     psi1 = sum_j k_j e_j^2 / 2,     D = sum_j k_j gamma_j |Delta p_j|,

    tangent1 the sum of k_j over the elements that do not slip in the direction of the increment
    (the mean of both directions for g1 == g0). Units: Pa, Pa, J/m^3, J/m^3. The elastic branch
    (module docstring) adds G_E(A1) g1, G_E(A1) g1^2 / 2 and D_E, with A1 = max(A0, |g1|) in
    z1[q, n_elements] (exact for a monotone increment: |gamma| peaks at one of its ends), and to
    the tangent G_E(A1), or G_E / (1 + A1/gamma_E)^2 moving outwards on the envelope |g1| = A1.
    Example: ``k = law.kernel(); k.point(k.params, 0, 0.0, 1e-4, z0, z1)`` (z: (points, n_elements)).
    """
    k, gy = p.k, p.gy
    tau, psi, d, up, down = 0.0, 0.0, 0.0, 0.0, 0.0
    forward, backward = g1 > g0, g1 < g0
    for j in range(k.size):
        p0 = z0[q, j]
        lim = gy[j]
        e = g1 - p0
        # a slider moves only with the increment (a committed e beyond its limit by round-off does not slip)
        # e is always g1 - (the new p_j), so that a zero increment from the committed state gives
        # its stress and free energy to the last bit (the law's stress and free_energy)
        if e > lim and forward:         # slips forward: stiff only backwards
            p1 = g1 - lim
            z1[q, j] = p1
            d += k[j] * lim * (p1 - p0)
            e = g1 - p1
            down += k[j]
        elif e < -lim and backward:     # slips backwards: stiff only forwards
            p1 = g1 + lim
            z1[q, j] = p1
            d += k[j] * lim * (p0 - p1)
            e = g1 - p1
            up += k[j]
        else:
            z1[q, j] = p0
            # an element at its limit adds no stiffness towards it; e carries the round-off of g1
            tol = 1e-12 * lim + _ROUNDOFF * (abs(g1) + abs(p0))
            if e < lim - tol:
                up += k[j]
            if e > -lim + tol:
                down += k[j]
        tau += k[j] * e
        psi += 0.5 * k[j] * e * e
    if p.G_E > 0.0:
        GE = p.G_E
        up_E, down_E = GE, GE
        if p.memory:
            n = k.size
            A0 = z0[q, n]
            A1 = max(A0, abs(g1))
            z1[q, n] = A1
            u1 = 1.0 + A1 / p.gamma_E
            GE = p.G_E / u1
            up_E, down_E = GE, GE
            if A1 > A0:
                d += 0.5 * p.G_E * p.gamma_E * p.gamma_E * (_h_memory(A1 / p.gamma_E) - _h_memory(A0 / p.gamma_E))
            if abs(g1) >= A1:   # on the envelope: outwards it softens with A
                if g1 > 0.0:
                    up_E = p.G_E / (u1 * u1)
                elif g1 < 0.0:
                    down_E = p.G_E / (u1 * u1)
        tau += GE * g1
        psi += 0.5 * GE * g1 * g1
        up += up_E
        down += down_E
    if forward:
        tangent = up
    elif backward:
        tangent = down
    else:
        tangent = 0.5 * (up + down)
    return tau, tangent, psi, d


@numba.njit(cache=True)
def _iwan_points(p, g0, g1, z0, z1, tau, tangent, psi, d):
    """iwan_point at every point q (flat arrays; z: (points, n_elements))."""
    for q in range(g1.size):
        tau[q], tangent[q], psi[q], d[q] = iwan_point(p, q, g0[q], g1[q], z0, z1)


@numba.njit(cache=True)
def _iwan_path(p, g, tau):
    """tau along the strain path g of one point from the virgin state (all sliders at 0)."""
    z = np.zeros((1, p.k.size + p.memory))
    g0 = 0.0
    for i in range(g.size):
        tau[i] = iwan_point(p, 0, g0, g[i], z, z)[0]
        g0 = g[i]


@dataclass(frozen=True)
class MasingLaw(_Described):
    """Masing law, modified-hyperbolic backbone, exact Iwan realisation (module docstring).

    G_max (Pa, > 0), gamma_r (-, > 0), a (-, in (0, 1]; in (0, 10] when b is given), b (-, in
    (0, 1]; None: b = a); discretisation: ``nodes_per_decade`` (int >= 2), node strains from
    ``node_min`` to ``node_max`` (-); the elastic branch G_E (Pa, >= 0; 0: none) and gamma_E (-,
    > 0; inf: a linear spring). The defaults are the MKZ Masing law without elastic branch. Stresses
    work-conjugate (Pa). Shares the law interface of ``constitutive.laws`` (initial_state, update,
    stress_history, free_energy, complex_modulus, G_T); its state is an ``IwanState``.

    Example::

        law = MasingLaw(G_max=5e8, gamma_r=1e-3)
        tau, tangent, state = law.update(law.initial_state(2), np.array([1e-4, -2e-3]))
    """

    G_max: float
    gamma_r: float
    a: float = 1.0
    nodes_per_decade: int = 24
    node_min: float = 1e-9
    node_max: float = 1.0
    b: float | None = None
    G_E: float = 0.0
    gamma_E: float = math.inf
    hysteretic = True  # history-dependent: the beam treats it as a nonlinear core
    #: its parameters as a scene declares them (``beamdamp.materials.register_law_model``: kinds
    #: and defaults from the fields above; the ranges are checked here, in __post_init__)
    PARAMETERS = {
        "G_max": "small-strain shear modulus G_max, Pa (> 0)",
        "gamma_r": "reference strain gamma_r (> 0), where G_sec = G_max / 2",
        "a": "backbone curvature a, in (0, 1] (1: hyperbolic; < 1: modified hyperbolic)",
        "nodes_per_decade": "Jenkins elements per decade of strain (integer >= 2, default 24)",
        "node_min": "smallest slip strain (> 0, default 1e-9): linear below",
        "node_max": "largest slip strain (> node_min, default 1): perfectly plastic above",
        "b": "large-strain exponent b, in (0, 1] (G_sec ~ gamma^-b; 1: a plateau G_max gamma_r); default b = a",
        "G_E": "modulus of the parallel elastic branch G_E, Pa (>= 0, default 0: none)",
        "gamma_E": "strain gamma_E (> 0) where the elastic branch has softened to G_E/2 (default inf: linear)",
    }
    _k: np.ndarray = field(init=False, repr=False, compare=False)
    _gy: np.ndarray = field(init=False, repr=False, compare=False)
    _params: IwanParams = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "G_max", _check_param("G_max (Pa, > 0)", self.G_max, positive=True))
        object.__setattr__(self, "gamma_r", _check_param("gamma_r (> 0)", self.gamma_r, positive=True))
        a = _check_param("a", self.a)
        if self.b is None:
            if not 0.0 < a <= 1.0:
                raise ValueError(f"a must be in (0, 1] (concave backbone), got {a}")
        else:
            b = _check_param("b", self.b)
            if not 0.0 < b <= 1.0:
                raise ValueError(f"b must be in (0, 1] (concave backbone), got {b}")
            if not 0.0 < a <= A_MAX:
                raise ValueError(f"a must be in (0, {A_MAX:g}] with b given, got {a}")
            object.__setattr__(self, "b", b)
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "G_E", _check_param("G_E (Pa, >= 0)", self.G_E))
        gE = float(self.gamma_E) if isinstance(self.gamma_E, (int, float)) and not isinstance(self.gamma_E, bool) else None
        if gE is None or not gE > 0.0:   # inf allowed (a linear branch); NaN refused
            raise ValueError(f"gamma_E must be > 0 (inf: a linear elastic branch), got {self.gamma_E!r}")
        object.__setattr__(self, "gamma_E", gE)
        if int(self.nodes_per_decade) != self.nodes_per_decade or self.nodes_per_decade < 2:
            raise ValueError(f"nodes_per_decade must be an integer >= 2, got {self.nodes_per_decade}")
        object.__setattr__(self, "nodes_per_decade", int(self.nodes_per_decade))
        lo = _check_param("node_min (> 0)", self.node_min, positive=True)
        hi = _check_param("node_max (> node_min)", self.node_max, positive=True)
        if hi <= lo:
            raise ValueError(f"node_max must be > node_min, got {hi} <= {lo}")
        object.__setattr__(self, "node_min", lo)
        object.__setattr__(self, "node_max", hi)
        n = max(2, int(round(self.nodes_per_decade * math.log10(hi / lo))) + 1)
        if n > MAX_ELEMENTS:
            raise ValueError(f"nodes_per_decade x decades from node_min to node_max must give at most {MAX_ELEMENTS} "
                             f"Jenkins elements, got {n} (each core point stores one slip per element)")
        gy = np.geomspace(lo, hi, n)
        F = self._hysteretic_backbone(gy)
        s = np.diff(np.concatenate([[0.0], F])) / np.diff(np.concatenate([[0.0], gy]))
        k = s - np.append(s[1:], 0.0)
        if np.any(k < -1e-12 * self.G_max):
            raise ValueError("a: the backbone is not concave on the nodes; a must be in (0, 1]")
        object.__setattr__(self, "_k", np.clip(k, 0.0, None))
        object.__setattr__(self, "_gy", gy)
        object.__setattr__(self, "_params", IwanParams(self._k, gy, self.G_E, self.gamma_E, int(self._memory)))

    # ------------------------------------------------------------------ backbone and steady loop
    @property
    def n_elements(self) -> int:
        """Number of Jenkins elements of the Iwan assembly."""
        return int(self._k.size)

    @property
    def _memory(self) -> bool:
        """Whether the elastic branch softens with A = max |gamma| (an internal variable)."""
        return self.G_E > 0.0 and math.isfinite(self.gamma_E)

    @property
    def n_internal(self) -> int:
        """Internal variables per point: the n_elements sliders, plus A with a memory branch."""
        return self.n_elements + int(self._memory)

    @property
    def G_T(self) -> float:
        """Initial tangent modulus sum_j k_j + G_E (Pa); G_max + G_E up to the first node's discretisation."""
        return float(self._k.sum()) + self.G_E

    def elastic_modulus(self, A):
        """The elastic branch's modulus G_E(A) = G_E / (1 + A/gamma_E) at the largest |gamma| A (Pa), broadcasts."""
        A = np.abs(np.asarray(A, dtype=float))
        return (self.G_E / (1.0 + A / self.gamma_E))[()]

    def _hysteretic_backbone(self, g):
        x = (np.abs(g) / self.gamma_r) ** self.a
        if self.b is None:
            return self.G_max * g / (1.0 + x)
        return self.G_max * g / (1.0 + x) ** (self.b / self.a)

    def backbone(self, gamma):
        """The continuous virgin curve (Pa), broadcasts: the Iwan part's G_max gamma / (1 + x^a)^(b/a)
        (x = |gamma|/gamma_r) plus the elastic branch on its envelope, G_E gamma / (1 + |gamma|/gamma_E)."""
        g = np.asarray(gamma, dtype=float)
        return (self._hysteretic_backbone(g) + self.elastic_modulus(g) * g)[()]

    def backbone_discrete(self, gamma):
        """The law's own virgin curve sum_j k_j clip(gamma, -gamma_j, gamma_j) + G_E(|gamma|) gamma (Pa), broadcasts."""
        g = np.asarray(gamma, dtype=float)
        return (np.clip(g[..., None], -self._gy, self._gy) @ self._k + self.elastic_modulus(g) * g)[()]

    def steady_loop_energy(self, gamma_m):
        """(tau_m, E_diss) of the steady loop at amplitude gamma_m reached from the virgin state (Pa,
        J/m^3), exact for the discrete Iwan backbone F: tau_m = F(gamma_m) + G_E(gamma_m) gamma_m,
        E_diss = 8 int_0^gamma_m F - 4 gamma_m F(gamma_m) (the elastic branch stores only). Broadcasts."""
        x = np.abs(np.asarray(gamma_m, dtype=float))[..., None]
        gy = self._gy
        integral = np.where(x <= gy, 0.5 * x * x, gy * x - 0.5 * gy * gy) @ self._k
        tau_I = np.minimum(x, gy) @ self._k
        tau_m = tau_I + self.elastic_modulus(x[..., 0]) * x[..., 0] if self.G_E > 0.0 else tau_I
        return tau_m[()], (8.0 * integral - 4.0 * x[..., 0] * tau_I)[()]

    def secant_modulus(self, gamma_m):
        """G_sec = tau_m / gamma_m of the steady loop (Pa); G_T at gamma_m = 0. Broadcasts."""
        g = np.asarray(gamma_m, dtype=float)
        tau_m, _ = self.steady_loop_energy(g)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(g > 0, tau_m / np.where(g > 0, g, 1.0), self.G_T)[()]

    def loss_factor(self, gamma_m):
        """The paper's eta = E_diss / (pi tau_m gamma_m) of the steady loop (-); 0 at gamma_m = 0."""
        g = np.abs(np.asarray(gamma_m, dtype=float))
        tau_m, e = self.steady_loop_energy(g)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(g > 0, e / (np.pi * tau_m * np.where(g > 0, g, 1.0)), 0.0)[()]

    # ------------------------------------------------------------------ law interface
    def initial_state(self, shape=()) -> IwanState:
        """Virgin state (all sliders at 0) of the given array shape."""
        shape = tuple(np.atleast_1d(shape)) if np.ndim(shape) else ((int(shape),) if shape != () else ())
        z = np.zeros(shape)
        return IwanState(z, z.copy(), z.copy(), np.zeros(shape + (self.n_internal,)))

    def update(self, state: IwanState, gamma_new, check: bool = True):
        """Advance every point from ``state.gamma`` to ``gamma_new`` (one monotone increment each).

        Returns ``(tau, tangent, new_state)``: stress (Pa), the tangent d tau / d gamma at the end
        of the increment (sum of the stiffnesses of the elements not slipping in its direction; for
        a zero increment the mean of the loading and unloading tangents) and the new IwanState.
        Example: ``tau, K, s = law.update(law.initial_state(4), np.full(4, 1e-3))``.
        """
        if check:
            if not isinstance(state, IwanState):
                raise ValueError("state must be an IwanState (use law.initial_state(shape))")
            g1 = _check_strain("gamma_new", gamma_new)
            if g1.shape != np.shape(state.gamma):
                raise ValueError(f"gamma_new: shape {g1.shape} does not match the state shape {np.shape(state.gamma)}")
        else:
            g1 = np.asarray(gamma_new, dtype=float)
        tau, tangent, psi, d, z1 = self._points(state, g1)
        shape = g1.shape
        new = IwanState(g1.copy(), tau.reshape(shape), np.asarray(state.dissipated, dtype=float) + d.reshape(shape),
                        z1.reshape(shape + (self.n_internal,)))
        return tau.reshape(shape), tangent.reshape(shape), new

    def _points(self, state: IwanState, g1):
        """(tau, tangent, psi, D, z1) of ``iwan_point`` at every point (flat), from ``state`` to g1."""
        g0 = np.ascontiguousarray(state.gamma, dtype=float).ravel()
        g1 = np.ascontiguousarray(g1, dtype=float).ravel()
        z0 = np.ascontiguousarray(state.slip, dtype=float).reshape(g1.size, self.n_internal)
        z1 = np.empty_like(z0)
        tau, tangent, psi, d = (np.empty(g1.size) for _ in range(4))
        _iwan_points(self._params, g0, g1, z0, z1, tau, tangent, psi, d)
        return tau, tangent, psi, d, z1

    def stress(self, state: IwanState) -> np.ndarray:
        """Stress tau = sum_j k_j (gamma - p_j) + G_E(A) gamma (Pa) of a committed state, from the point kernel."""
        return self._points(state, state.gamma)[0].reshape(np.shape(state.gamma))

    def kernel(self):
        """The compiled point kernel ``iwan_point`` with this law's ``IwanParams``, as the steppers
        take it (``constitutive.laws.PointKernel``; internal variables: the n_elements sliders, and
        A = max |gamma| with a memory branch).
        Example: ``k = MasingLaw(5e8, 1e-3).kernel(); k.n_internal`` -> 217."""
        from constitutive.laws import PointKernel

        return PointKernel("iwan", iwan_point, self._params, self.n_internal)

    def internal_variables(self, state: IwanState) -> tuple:
        """(gamma, z, dissipated) of a state as flat float arrays, z = internal variables (points, n_internal)."""
        g = np.ascontiguousarray(state.gamma, dtype=float).ravel()
        return (g, np.ascontiguousarray(state.slip, dtype=float).reshape(g.size, self.n_internal),
                np.ascontiguousarray(state.dissipated, dtype=float).ravel())

    def state_from(self, gamma, z, dissipated, shape) -> IwanState:
        """The IwanState of flat arrays (the inverse of ``internal_variables``); tau_D is its stress."""
        shape = tuple(shape)
        state = IwanState(np.reshape(gamma, shape), np.zeros(shape), np.reshape(dissipated, shape),
                          np.reshape(z, shape + (self.n_internal,)))
        return state._replace(tau_D=self.stress(state))

    def stress_history(self, gamma) -> np.ndarray:
        """Stress (Pa) along the sampled 1D strain path ``gamma`` from the virgin state (Numba walk)."""
        g = np.ascontiguousarray(_check_path(gamma))
        tau = np.empty(g.size)
        _iwan_path(self._params, g, tau)
        return tau

    def free_energy(self, state: IwanState) -> np.ndarray:
        """psi = sum_j k_j (gamma - p_j)^2 / 2 + G_E(A) gamma^2 / 2 (J/m^3), from the point kernel."""
        return self._points(state, state.gamma)[2].reshape(np.shape(state.gamma))

    def complex_modulus(self, gamma_a):
        """G' + i G'' (Pa) of the first harmonic of the steady loop at amplitude gamma_a (broadcasts).

        Closed form, exact for the Iwan assembly: each Jenkins element (k_j, gamma_j) is elastic
        (k_j, 0) for gamma_a <= gamma_j and otherwise an elastic-perfectly-plastic loop (Caughey
        1960), with r = gamma_j / gamma_a and psi = 2 arcsin(sqrt(r)) (cos psi = 1 - 2 r):

            G'_j = (k_j / pi) (psi - sin(2 psi) / 2),      G''_j = 4 k_j r (1 - r) / pi,

        so G'' = E_diss / (pi gamma_a^2) of ``steady_loop_energy``; the elastic branch adds
        G_E(gamma_a) to G' (A = gamma_a on the steady loop); gamma_a = 0 gives G_T.
        Example: ``MasingLaw(5e8, 1e-3).complex_modulus(np.array([0.0, 1e-3]))``.
        """
        ga = _check_strain("gamma_a", gamma_a)
        if np.any(ga < 0):
            raise ValueError("gamma_a (strain amplitude) must be >= 0")
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.minimum(self._gy / ga[..., None], 1.0)         # 1: the element stays elastic
        psi = 2.0 * np.arcsin(np.sqrt(r))
        # psi - sin(2 psi)/2 = (2 psi)^3/12 - (2 psi)^5/240 + ...: the series where it cancels
        x = 2.0 * psi
        small = (x * x * x / 12.0) * (1.0 - x * x / 20.0 * (1.0 - x * x / 42.0 * (1.0 - x * x / 72.0)))
        storage = np.where(x < 0.05, small, psi - 0.5 * np.sin(2.0 * psi))
        Gp = storage @ self._k / np.pi
        if self.G_E > 0.0:
            Gp = Gp + self.elastic_modulus(ga)
        Gpp = (4.0 / np.pi) * (r * (1.0 - r)) @ self._k
        return (Gp + 1j * Gpp)[()]
