"""How far the 1D layerwise model (``beamdamp.beam1d``) is from plane elasticity, for one sandwich.

``beam1d_errors`` compares beam1d's bending modes with the exact simply supported strip
(``beamdamp.plane2d.exact``) of the same layers and length: the flexural mode n of the strip is
the lowest root of wavenumber n pi/L, the 1D one its n-th bending mode. The relative errors

    df_n = f_1D / f_exact - 1,        deta_n = eta_1D / eta_exact - 1

are what the validity map (docs/plane2d.md, ``benchmarks/validity_beam1d.py``) tabulates, and what
``fidelity = "auto"`` can ask for a scene's own sandwich (the simply supported equivalent: the error
of the kinematics, whatever the support).

Example::

    from beamdamp.plane2d.exact import Layer
    from beamdamp.plane2d.validity import beam1d_errors
    al = Layer.from_E(1e-3, E=70e9, nu=0.33, density=2700)
    core = Layer(20e-3, G=0.2e6 * (1 + 0.3j), nu=0.45, density=1000)
    err = beam1d_errors([al, core, al], length=0.2, n_flexural=4)
    err.loss_factor          # ~ [-0.0006, -0.045, -0.337, -0.732]: mode 3 of beam1d 34 % low in eta
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from beamdamp.plane2d.exact import Layer, strip_modes


@dataclass(frozen=True)
class Beam1DErrors:
    """Relative errors of beam1d's flexural modes 1..n against the exact strip: ``frequency`` and
    ``loss_factor`` (arrays, f_1D/f - 1 and eta_1D/eta - 1), with both sets of (f Hz, eta)."""

    frequency: np.ndarray
    loss_factor: np.ndarray
    exact: list[tuple[float, float]]
    beam1d: list[tuple[float, float]]


def beam1d_errors(layers: list[Layer], length: float, n_flexural: int = 4, plane: str = "stress",
                  n_elements: int = 100) -> Beam1DErrors:
    """beam1d against the exact simply supported strip for a three-layer sandwich ``layers``
    (bottom face, core, top face; faces elastic with E = 2 G (1 + nu)), ``length`` L (m), flexural
    modes 1..``n_flexural``; ``plane`` of the exact strip ("stress": a narrow beam, the 1D model's
    E); ``n_elements`` of the 1D mesh (100: converged to < 1e-6 for 4 modes)."""
    from beamdamp.analyses.modal import solve_modes
    from beamdamp.beam1d import Beam1D

    if len(layers) != 3:
        raise ValueError(f"layers must be [bottom face, core, top face] (got {len(layers)} layers)")
    bottom, core, top = layers
    if np.imag(bottom.G) != 0 or np.imag(top.G) != 0:
        raise ValueError("the faces must be elastic (real G) for beam1d")
    E = [2 * float(np.real(face.G)) * (1 + face.nu) for face in (bottom, top)]
    beam = Beam1D(length=length, width=0.01, h_bottom=bottom.thickness, h_core=core.thickness,
                  h_top=top.thickness, E_bottom=E[0], E_top=E[1], rho_bottom=bottom.density,
                  rho_core=core.density, rho_top=top.density, support="simply-supported", n_elements=n_elements)
    one_d = solve_modes(beam, core.G, n_flexural + 3)
    bending = [(float(f), float(e)) for f, e, kind in zip(one_d.frequency_hz, one_d.loss_factor, one_d.kind)
               if kind == "bending"][:n_flexural]
    if len(bending) < n_flexural:
        raise ValueError(f"n_flexural = {n_flexural}: beam1d found only {len(bending)} bending modes")
    # every exact mode up to twice the 1D mode n (the exact flexural modes lie below or near the 1D ones)
    exact = strip_modes(layers, length, plane, f_max=2 * bending[-1][0])
    flexural = {m.n: (m.frequency_hz, m.loss_factor) for m in exact if m.branch == 0 and m.n > 0}
    ref = [flexural[n] for n in range(1, n_flexural + 1)]
    df = np.array([b[0] / r[0] - 1 for b, r in zip(bending, ref)])
    de = np.array([b[1] / r[1] - 1 if r[1] != 0 else 0.0 for b, r in zip(bending, ref)])
    return Beam1DErrors(df, de, ref, bending)
