"""constitutive: the reduced elasto-frictional (Dahl + linear + cubic) law of a sheared granular layer."""

from constitutive.constants import PAPER, PAPER_NOMINAL, PaperConstants
from constitutive.dimensionless import (Psi, dimensionless_energies, dimensionless_law, loss_factor_of_xi,
                                        psi_of_xi, xi)
from constitutive.emt import (G0_EMT, K_EMT, Ginf_EMT, Prediction, Z_of_phi, contact_stiffnesses, phi_of_P,
                              predict, predict_details)
from constitutive.laws import DahlLaw, LawState, LinearElastic, PressureDahlLaw, Viscoelastic
from constitutive.linearise import complex_modulus, equivalent_loss_factor, steady_cusp, steady_loop
from constitutive.loops import LoopMetrics, dahl_steady_loop, loop_metrics
from constitutive.material import read_material, write_material
from constitutive.pressure import HarmonicResponse, harmonic_response, pressure_complex_modulus, stress_under_pressure

__all__ = [
    "DahlLaw", "LawState", "LinearElastic", "PressureDahlLaw", "Viscoelastic",
    "LoopMetrics", "dahl_steady_loop", "loop_metrics",
    "complex_modulus", "equivalent_loss_factor", "steady_cusp", "steady_loop",
    "Psi", "dimensionless_energies", "dimensionless_law", "loss_factor_of_xi", "psi_of_xi", "xi",
    "G0_EMT", "K_EMT", "Ginf_EMT", "Prediction", "Z_of_phi", "contact_stiffnesses", "phi_of_P",
    "predict", "predict_details",
    "PAPER", "PAPER_NOMINAL", "PaperConstants",
    "read_material", "write_material",
    "HarmonicResponse", "harmonic_response", "pressure_complex_modulus", "stress_under_pressure",
]
