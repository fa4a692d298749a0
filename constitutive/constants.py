"""The paper's empirical constants, in ONE place, with their source and stress convention.

Source: Faulconnier, Job, Brocail, Peyret, Dion (2025), "Elasto-frictional reduced model of a
cyclically sheared container filled with particles", arXiv:2412.05716.

Stress convention. The paper's shear stress is tau_paper = -2 (M_+x + M_-x).z / V, twice the
work-conjugate shear stress (V tau d gamma = work; docs/design.md, DEM section). Every quantity
fitted to tau_paper carries that factor: alpha (G_T = alpha G_EMT^inf) and mu_D are "paper"
values; the work-conjugate ones are alpha / STRESS_FACTOR and mu_D / STRESS_FACTOR. The ratios
xi = mu_D P / (G_T gamma_m), Psi = G_E / G_T, beta and eta do not depend on the factor (P is a
normal stress from the wall forces, not affected).

Replace these with the project's own DEM calibration by building another PaperConstants
(``dataclasses.replace(PAPER, alpha=..., mu_D=..., stress_factor=1.0)``) and passing it to
``constitutive.predict(..., constants=...)``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperConstants:
    """Empirical constants of the reduced law (dimensionless unless stated).

    alpha: G_T / G_EMT^inf at mu_p = 0.15, paper convention (Eq. GT_GEMT_relation: 0.687 +- 0.073).
    beta: Psi(xi) = beta xi / (1 + beta xi) (Eq. Psi_xi: 1.882 +- 0.254); convention-free.
    mu_D: <mu_D> over the parametric study, paper convention (Sec. parametric: ~0.28;
          the nominal case fitted 0.24, Fig. parameters_identification).
    phi_c, Z_c: jamming volume fraction and coordination (Sec. parametric: 0.595 +- 0.003, 5.042 +- 0.085).
    P_prefactor: A in P / k_n = A (phi - phi_c)^(3/2) (scaling from Sec. parametric; A derived here
          from the paper's two quoted states (phi, P) = (0.64, 257 MPa), (0.70, 929 MPa) with
          E_p = 210 GPa, nu_p = 0.27: A = 0.0594 and 0.0603, mean 0.0599).
    Z_prefactor: B in Z - Z_c = B (phi - phi_c)^(1/2) (scaling from Sec. parametric; B derived here,
          roughly, by least squares through the ends of the ranges of Tab. input_parameters,
          (phi, Z) = (0.60, 5.69), (0.71, 7.91): B = 8.49; the paper does not give B).
    mu_p_calibrated: the inter-particle friction at which alpha was measured.
    stress_factor: tau_paper / tau_work_conjugate = 2.
    """

    alpha: float = 0.687
    beta: float = 1.882
    mu_D: float = 0.28
    mu_D_nominal: float = 0.24
    phi_c: float = 0.595
    Z_c: float = 5.042
    P_prefactor: float = 0.0599
    Z_prefactor: float = 8.49
    mu_p_calibrated: float = 0.15
    stress_factor: float = 2.0


PAPER = PaperConstants()

# The paper's nominal case (Fig. parameters_identification; phi = 0.70, gamma_m = 0.15), paper
# convention, with the DEM loop metrics quoted in Sec. dissipation.
PAPER_NOMINAL = dict(mu_D=0.24, G_D=9.7e9, G_E=2.3e9, P=929e6, gamma_m=0.15)
PAPER_NOMINAL_METRICS = dict(e_diss=114e6, e_stored=45e6, eta=0.40)  # J/m^3, J/m^3, -

# Where the paper's constants (alpha, beta, <mu_D>) were fitted: confining pressures of
# P/E_p ~ 1e-3..1e-2 (steel grains, 257-929 MPa at E_p = 210 GPa and around) and strain amplitudes
# 0.05 <= gamma_m <= 0.15 (the paper's "simulations at various amplitudes"), dense packings phi
# 0.60-0.71 (Tab. input_parameters). A law predicted outside these ranges is an extrapolation
# (beamdamp's granular core says by how many decades; `beamdamp law` warns above gamma_m 0.15).
PAPER_CALIBRATED = dict(P_over_E=(1e-3, 1e-2), gamma_m=(0.05, 0.15),
                        phi_note="phi 0.60-0.71 in the paper; near jamming (phi -> 0.595) the EMT "
                                 "scalings and Psi(xi) were not tested")
