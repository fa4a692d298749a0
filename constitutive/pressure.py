"""The Dahl law under a prescribed mean-stress path, and its equivalent-linear harmonic response.

The continuum generalisation of the law (docs/theory-law.md, Sec. 12): the deviatoric (shear)
stress follows the reduced Dahl law with the friction limit at the point's own mean stress p
(Pa, compression positive), which the structure prescribes from its volumetric strain,

    tau = tau_D + G_E gamma + G_NL gamma^3,
    d tau_D / d gamma = G_D [1 - tau_D sign(gamma_dot) / (mu_D max(p, 0))]^n_D,     p = P + dp,

with P the law's own (reference) pressure. p <= 0 is an unjammed packing: no friction limit, the
Dahl element carries no stress. At dp = 0 this is the law itself.

- ``stress_under_pressure(law, gamma, p)``: stress along sampled strain and mean-stress paths.
- ``harmonic_response(law, gamma_m, dp_m, phase)``: the steady loop under gamma = gamma_m sin(wt),
  p = P + dp_m sin(wt + phase), integrated over one period at its periodic state, and its first
  harmonic G' + i G'' (the equivalent-linear complex modulus), the secant modulus tau_m / gamma_m and
  the loop loss factor eta = E_diss / (pi tau_m gamma_m) (work-conjugate stresses).
- ``pressure_complex_modulus(law, gamma_m, dp_m, phase)``: G' + i G'' only, and the law's own
  ``complex_modulus`` (closed form for n_D = 1) wherever dp_m = 0, so that an uncoupled point is
  exactly today's.

G*(dp_m, phase) = G*(-dp_m, phase) = G*(dp_m, phase + pi) (the loop under -dp_m is the point
reflection of the loop under dp_m half a period later): a pressure oscillating at the strain's own
frequency changes G* only at second order in dp_m / P.

Integration (``constitutive.integrate.harmonic_pressure_dahl``): the loading half cycle is cut at
``n_panels`` x ``order`` Gauss-Legendre nodes in theta (the unloading half at the same nodes + pi),
the point is stepped node to node with strain and mean stress linear in each step and the threshold
frozen at each of ``substeps`` substeps' midpoints (exact Dahl solution on each; second order in the
step), G' by the Gauss rule, G'' = E_diss / (pi gamma_m^2) from the exact dissipation of the steps,
and the periodic state tau_D(-gamma_m) by secant iterations on the cycle map (affine for n_D = 1: exact
in two passes). Only ``DahlLaw`` has a friction limit mu_D P to move; other laws are refused.

Example::

    from constitutive import DahlLaw
    from constitutive.pressure import harmonic_response
    law = DahlLaw(G_E=18e6, G_D=39e6, mu_D=0.14, P=30e3)
    r = harmonic_response(law, 2e-4, dp_m=15e3)     # in-phase pressure, half of P
    r.G, r.secant, r.loss_factor
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from constitutive import integrate
from constitutive.laws import DahlLaw


class HarmonicResponse(NamedTuple):
    """Steady harmonic response of a point (arrays of the broadcast input shape), SI units.

    G: first-harmonic complex modulus G' + i G'' (Pa); secant: tau_m / gamma_m (Pa); loss_factor:
    E_diss / (pi tau_m gamma_m) (-); E_diss: dissipation per cycle (J/m^3); tau_m: half peak-to-peak
    stress over the nodes and cusps (Pa); passes: cycles integrated (secant iterations on the cycle map).
    """

    G: np.ndarray
    secant: np.ndarray
    loss_factor: np.ndarray
    E_diss: np.ndarray
    tau_m: np.ndarray
    passes: np.ndarray


def _check_law(law) -> DahlLaw:
    if not isinstance(law, DahlLaw):
        raise ValueError("pressure coupling needs a law with a friction limit mu_D P (a Dahl law: models dahl, "
                         f"granular, or a file holding a Dahl law); got {type(law).__name__}")
    return law


def _nodes(n_panels: int, order: int):
    if int(n_panels) < 1 or int(order) < 1:
        raise ValueError(f"n_panels and order must be >= 1 (got {n_panels}, {order})")
    xg, wg = np.polynomial.legendre.leggauss(int(order))
    edges = np.linspace(-0.5 * np.pi, 0.5 * np.pi, int(n_panels) + 1)
    half = 0.5 * np.diff(edges)
    theta = (0.5 * (edges[:-1] + edges[1:])[:, None] + half[:, None] * xg[None, :]).ravel()
    weight = (half[:, None] * wg[None, :]).ravel()
    return np.ascontiguousarray(theta), np.ascontiguousarray(weight)


def harmonic_response(law, gamma_m, dp_m=0.0, phase=0.0, n_panels: int = 64, order: int = 8,
                      substeps: int = 1, rtol: float = 1e-11, max_iter: int = 60) -> HarmonicResponse:
    """Steady loop of ``law`` (a DahlLaw, reference pressure law.P) under gamma = gamma_m sin(theta)
    and p = law.P + dp_m sin(theta + phase) (module docstring), integrated at every point (also at
    dp_m = 0: then it reproduces the closed form to round-off, the test of the integrator).

    gamma_m (-, >= 0), dp_m (Pa, any sign), phase (rad) broadcast together. gamma_m = 0 gives G_T and
    no dissipation. Raises ValueError when the periodic state is not found in ``max_iter`` passes.

        G' = (1/(pi gamma_m)) int_0^2pi tau sin(theta) d theta,   G'' = E_diss / (pi gamma_m^2),
        secant = tau_m / gamma_m,   loss_factor = E_diss / (pi tau_m gamma_m).

    Example: ``harmonic_response(DahlLaw(18e6, 39e6, 0.14, 30e3), [1e-4, 1e-3], 15e3).loss_factor``.
    """
    law = _check_law(law)
    ga, dp, ph = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (gamma_m, dp_m, phase)))
    if not (np.all(np.isfinite(ga)) and np.all(ga >= 0)):
        raise ValueError("gamma_m (strain amplitude) must be finite and >= 0")
    if not (np.all(np.isfinite(dp)) and np.all(np.isfinite(ph))):
        raise ValueError("dp_m (Pa) and phase (rad) must be finite")
    if int(substeps) < 1:
        raise ValueError(f"substeps must be >= 1 (got {substeps})")
    shape = ga.shape
    g, d, f = (np.ascontiguousarray(a.ravel()) for a in (ga, dp, ph))
    theta, weight = _nodes(n_panels, order)
    n = g.size
    acc, diss, t_max, t_min = (np.zeros(n) for _ in range(4))
    passes = np.zeros(n, dtype=np.int64)
    live = g > 0
    if np.any(live):
        outs = [np.zeros(int(live.sum())) for _ in range(4)] + [np.zeros(int(live.sum()), dtype=np.int64)]
        integrate.harmonic_pressure_dahl(g[live], d[live], f[live], float(law.P), law.G_E, law.G_NL,
                                         law.G_D, law.mu_D, law.n_D, int(substeps), theta, weight, float(rtol), int(max_iter), *outs)
        acc[live], diss[live], t_max[live], t_min[live], passes[live] = outs
        if np.any(passes > max_iter):
            k = int(np.argmax(passes > max_iter))
            raise ValueError(f"harmonic_response: no periodic state in {max_iter} cycles at gamma_m = "
                             f"{g[live][k]:g}, dp_m = {d[live][k]:g} Pa")
    elastic = law.G_E + 0.75 * law.G_NL * g * g
    with np.errstate(divide="ignore", invalid="ignore"):
        Gp = np.where(live, acc / (np.pi * np.where(live, g, 1.0)) + elastic, law.G_T)
        Gpp = np.where(live, diss / (np.pi * np.where(live, g, 1.0) ** 2), 0.0)
        tau_m = np.where(live, 0.5 * (t_max - t_min), 0.0)
        secant = np.where(live, tau_m / np.where(live, g, 1.0), law.G_T)
        eta = np.where(live & (tau_m > 0), diss / (np.pi * np.where(tau_m > 0, tau_m, 1.0) * g), 0.0)
    r = (Gp + 1j * Gpp, secant, eta, diss, tau_m, passes)
    return HarmonicResponse(*(np.reshape(a, shape)[()] for a in r))


def pressure_complex_modulus(law, gamma_m, dp_m=0.0, phase=0.0, **options):
    """Equivalent complex modulus G' + i G'' (Pa) of ``law`` at strain amplitude gamma_m under the
    in-phase-or-not mean-stress oscillation dp_m sin(theta + phase) (Pa): ``harmonic_response(...).G``
    where dp_m != 0 and ``law.complex_modulus(gamma_m)`` (the uncoupled law, bit for bit) where dp_m = 0.
    ``options`` go to ``harmonic_response``.

    Example: ``pressure_complex_modulus(DahlLaw(18e6, 39e6, 0.14, 30e3), [1e-4, 1e-4], [0.0, 15e3])``.
    """
    law = _check_law(law)
    ga, dp, ph = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (gamma_m, dp_m, phase)))
    out = np.array(np.asarray(law.complex_modulus(ga), dtype=complex) * np.ones(ga.shape), dtype=complex)
    moved = dp != 0.0
    if np.any(moved):
        out[moved] = harmonic_response(law, ga[moved], dp[moved], ph[moved], **options).G
    return out[()]


def stress_under_pressure(law, gamma, p, substeps: int = 1):
    """Stress tau (Pa) and accumulated dissipation density (J/m^3) of ``law`` (a DahlLaw) along
    sampled strain ``gamma`` and mean-stress ``p`` (Pa) paths of one length, from the zero state at
    gamma = 0 and mean stress p[0]; the friction limit is mu_D max(p, 0) (module docstring). Each pair
    of samples is one increment with strain and p linear along it (``substeps`` midpoint substeps).

    Example: ``tau, D = stress_under_pressure(law, 1e-3 * np.sin(t), 30e3 * (1 + 0.5 * np.sin(t)))``.
    """
    law = _check_law(law)
    g = np.ascontiguousarray(np.asarray(gamma, dtype=float).ravel())
    pp = np.ascontiguousarray(np.broadcast_to(np.asarray(p, dtype=float), np.shape(gamma)).ravel())
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(pp))):
        raise ValueError("gamma and p must be finite")
    tau_D, dissipated = np.empty(g.size), np.empty(g.size)
    if g.size:
        integrate.prescribed_pressure_dahl_path(g, pp, law.G_D, law.mu_D, law.n_D, int(substeps), tau_D, dissipated)
    return integrate.reduced_stress(tau_D, g, law.G_E, law.G_NL), dissipated
