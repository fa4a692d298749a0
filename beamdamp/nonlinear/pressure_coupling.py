"""Pressure coupling of a granular core in the 1D model: the friction limit at the core's local mean
stress, moved by the faces' axial strain (docs/theory-law.md, Sec. 12).

The core's axial strain is linear through its thickness between its bottom and top surfaces,
eps_xx(zeta) = (1/2 - zeta) eps_1 + (1/2 + zeta) eps_2 (zeta in [-1/2, 1/2] from the core's middle;
``Beam1D.core_axial_strain_operators``), the core is inextensible through its thickness (eps_zz = 0,
one common deflection), and

    dp = -K_1 eps_xx,    K_1 = 6 K G_T / (3 K + 4 G_T)   (plane = "stress": narrow beam, sigma_yy = 0)
                         K_1 = K                         (plane = "strain": wide plate, eps_yy = 0).

In the equivalent-linear model each core point's modulus is the thickness mean of the law's
harmonic response under its local pressure oscillation,

    G*_q = sum_j w_j G*(gamma_a,q, |dp_hat_qj|, arg dp_hat_qj - arg gamma_hat_q),   dp_hat = -K_1 eps_hat,

(``constitutive.pressure.pressure_complex_modulus``; Gauss-Legendre in zeta). Only the friction limit
moves: the core's own axial stiffness stays out of the 1D energy, as without coupling.

Example::

    coupling = PressureCoupling(K=121e6, K_source="K_EMT", plane="stress")
    modulus = coupling.modulus(core)              # core: a CoreBeam with a DahlLaw
    G_q, info = modulus(phi_a, np.abs(core.strain_operator @ phi_a))
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PLANES = {"stress": "narrow beam (sigma_yy = 0)", "strain": "wide plate (eps_yy = 0)"}


@dataclass(frozen=True)
class PressureCoupling:
    """The model of the core's mean stress: bulk modulus ``K`` (Pa, >= 0) and where it comes from
    (``K_source``, words), the lateral assumption ``plane`` ("stress" | "strain"), ``thickness_points``
    (Gauss points through the core for the thickness mean), ``n_panels`` (of the law's harmonic loop,
    ``constitutive.pressure.harmonic_response``)."""

    K: float
    K_source: str
    plane: str = "stress"
    # G* is even in dp (docs/theory-law.md Sec. 12) and dp linear in zeta, so the change is
    # ~ zeta^2 + zeta^4 + ...: 3 Gauss points integrate it to O(dp^6) (2, 4, 6 and 12 agreed to 5
    # digits on the example, docs/granular-core.md)
    thickness_points: int = 3
    # steps of the harmonic loop (x 8 Gauss nodes per half cycle): 1e-3 of the coupling's own effect
    n_panels: int = 16
    key: str = "pressure_coupling"     # the scene key that asked for it (for messages)

    def __post_init__(self):
        if not (np.isfinite(self.K) and self.K >= 0):
            raise ValueError(f"K (bulk modulus, Pa) must be finite and >= 0 (got {self.K})")
        if self.plane not in PLANES:
            raise ValueError(f"plane must be one of {', '.join(PLANES)} (got {self.plane!r})")
        if int(self.thickness_points) < 1 or int(self.n_panels) < 1:
            raise ValueError(f"thickness_points and n_panels must be >= 1 (got {self.thickness_points}, "
                             f"{self.n_panels})")

    def K_1(self, G: float) -> float:
        """dp / (-eps_xx) (Pa) with the core's shear modulus G (Pa): module docstring."""
        if self.plane == "strain":
            return float(self.K)
        return 0.0 if self.K == 0 else float(6.0 * self.K * G / (3.0 * self.K + 4.0 * G))

    def describe(self, law) -> dict:
        """summary.json ``pressure_coupling``: the model in numbers and words."""
        return {"enabled": True, "K": float(self.K), "K_source": self.K_source, "plane": self.plane,
                "lateral": PLANES[self.plane], "K_1": self.K_1(law.G_T), "P0": float(law.P),
                "thickness_points": int(self.thickness_points), "loop_panels": int(self.n_panels),
                "model": "friction limit mu_D max(p, 0) at p = P0 - K_1 eps_xx(x, zeta), eps_xx linear through the "
                         "core between the faces' interface strains, eps_zz = 0; thickness mean of the law's "
                         "harmonic response (docs/theory-law.md, Sec. 12)"}

    def modulus(self, core):
        """The callable ``(phi_a, gamma_a) -> (G_q, info)`` of ``equivalent_linear.amplitude_curves``
        for a CoreBeam ``core``: G_q (n_q,) complex (Pa); info {pressure_amplitude_max (Pa), p_min
        (Pa)}: the largest pressure amplitude over the core (at an interface) and P0 minus it."""
        from constitutive.pressure import _check_law, pressure_complex_modulus

        law = _check_law(core.law)
        e1, e2 = core.beam.core_axial_strain_operators()
        z, wz = np.polynomial.legendre.leggauss(int(self.thickness_points))
        zeta, wz = 0.5 * z, 0.5 * wz
        K_1 = self.K_1(law.G_T)
        B = core.strain_operator

        def modulus(phi_a, gamma_a):
            g_hat, eps_1, eps_2 = B @ phi_a, e1 @ phi_a, e2 @ phi_a
            eps = np.outer(eps_1, 0.5 - zeta) + np.outer(eps_2, 0.5 + zeta)
            dp_hat = -K_1 * eps
            dp_m = np.abs(dp_hat)
            phase = np.angle(dp_hat) - np.angle(g_hat)[:, None]
            G0 = np.asarray(law.complex_modulus(gamma_a), dtype=complex)
            G = pressure_complex_modulus(law, np.broadcast_to(np.asarray(gamma_a)[:, None], dp_m.shape), dp_m,
                                         np.where(dp_m > 0, phase, 0.0), n_panels=int(self.n_panels))
            # |eps_xx| is convex in zeta (linear in it): its largest value is at an interface
            dp_max = K_1 * float(np.maximum(np.abs(eps_1), np.abs(eps_2)).max(initial=0.0))
            # the mean as the uncoupled modulus plus the mean change: exactly G0 where dp = 0 throughout
            info = {"pressure_amplitude_max": dp_max, "p_min": float(law.P) - dp_max}
            return G0 + (G - G0[:, None]) @ wz, info

        return modulus


def from_scene(scene):
    """The ``PressureCoupling`` of a beam1d scene with ``[model] pressure_coupling = true`` (else None):
    K from ``materials.NAME.K``, else a granular core's effective-medium K_EMT
    (``beamdamp.plane2d.scene.core_bulk_modulus``, as plane2d), ``[model] plane``."""
    from constitutive import DahlLaw

    from beamdamp.plane2d.scene import core_bulk_modulus

    if not scene.model.get("pressure_coupling"):
        return None
    key = "model.pressure_coupling"
    if not isinstance(scene.core.law, DahlLaw):
        raise ValueError(f"{key}: needs a core law with a friction limit mu_D P (a Dahl law: models dahl, granular, "
                         f"or a file holding one); this core's law is {type(scene.core.law).__name__}")
    K = core_bulk_modulus(scene, "model.pressure_coupling = true")
    name = scene.layers["core"].material
    source = (f"materials.{name}.K" if (scene.core.params or {}).get("K") is not None
              else "effective medium K_EMT at P (constitutive.emt, docs/theory-law.md Sec. 8)")
    return PressureCoupling(K=K, K_source=source, plane=scene.model.get("plane", "stress"), key=key)


def refuse(scene, analysis: str) -> None:
    """One line naming the key when a pressure-coupled core meets an analysis that has no coupling."""
    if scene.model.get("pressure_coupling"):
        extra = (", or model.kind = \"plane2d\", whose transient couples it" if analysis == "transient" else "")
        raise ValueError("model.pressure_coupling: the pressure coupling is in the modal analysis with "
                         f"amplitudes (equivalent-linear) only; {analysis}: not yet (set it to false{extra})")


UNCOUPLED = {"enabled": False, "model": "friction limit mu_D P at the constant confining pressure P (uncoupled)"}


def summary(coupling, law, curves: dict) -> dict:
    """summary.json ``pressure_coupling`` of a modal analysis with amplitude ``curves`` {mode: rows}:
    the model (``PressureCoupling.describe``), the largest pressure oscillation dp_max / P0 per mode
    and a warning for every mode whose core pressure reaches zero (the packing unjams over part of the
    cycle: friction limit 0 there) at some amplitude."""
    if coupling is None:
        return dict(UNCOUPLED)
    out = coupling.describe(law)
    P0 = float(law.P)
    out["dp_max_over_P0"] = {str(m): [r["pressure_amplitude_max"] / P0 for r in rows]
                             for m, rows in curves.items()}
    warnings = []
    for m, rows in curves.items():
        unjammed = [r["amplitude"] for r in rows if r["p_min"] < 0.0]
        if unjammed:
            top = max(r["pressure_amplitude_max"] for r in rows) / P0
            warnings.append(f"{coupling.key}: mode {m}: the core's mean stress reaches zero (unjammed packing, "
                            f"no friction limit over part of the cycle) from amplitude {min(unjammed):g} m on "
                            f"(dp up to {top:.2f} P0): the answers there rest on the law's unjammed limit "
                            "(docs/theory-law.md, Sec. 12)")
    if warnings:
        out["warnings"] = warnings
    return out
