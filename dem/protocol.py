"""The paper's numerical experiment (Sec. 2): prepare a confined packing, shear it cyclically, measure.

Phases, each resumable from ``checkpoint.npz``:

1. ``compress`` -- a loose cloud (:func:`dem.generate.generate_cloud`) in a cube; the six walls move
   inward at the constant speed v = c_v sqrt(M_p / rho) until phi = V_spheres / V_box equals the
   target exactly (the number of steps is fixed in advance and v trimmed to land on it).
   Friction mu_c (default mu_p) and Cundall local damping (default 0.2) are used here only.
2. ``relax`` -- walls fixed, until E_kin <= relax_tol * E_el (checked every check_every steps) or
   max_relax_steps; the criterion and whether it was met are recorded.
3. ``shear`` -- no damping, friction mu_p, frictionless walls. The x walls rotate about z through
   their centre lines by theta(t) = theta_m sin(omega t), gamma = tan theta, theta_m = arctan gamma_m;
   omega from the inertial number I = theta_m omega r_mean / sqrt(P / rho) with P after relaxation
   (or given). A cycle is an integer number of steps, sampled ``samples_per_cycle`` times.

Example::

    from dem.protocol import ShearInputs, run_shear
    result = run_shear(ShearInputs(n=60, phi=0.66, gamma_m=0.05, cycles=2, inertial_number=1e-2), "runs/tiny")
    result.run["metrics"]["eta"], result.timeseries["tau"]
"""

from __future__ import annotations

import dataclasses
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dem import measure
from dem.generate import DEFAULT_PHI_INITIAL, generate_cloud, sphere_volume, validate_cloud_inputs
from dem.runfolder import (
    RUN_FORMAT,
    CsvAppender,
    create_run_folder,
    read_csv_columns,
    read_packing,
    read_run,
    truncate_csv_rows,
    write_json_atomic,
    write_packing,
)

#: The servo law of the pressure-controlled preparation. Every ``SERVO_EVERY`` steps all six walls
#: take the same inward speed v = g u / t_w: u = (P_target - P) L / (6 K) is the wall travel that
#: the bulk modulus K says the error needs (dP = K 3 (2u / L)), t_w = L / sqrt(K_EMT / (phi rho))
#: the time a compression wave takes across the box, so the error decays over ~t_w / g whatever
#: the pressure (1 kPa or 1 GPa). K is the packing's own secant dP / d(ln 1/V) over the last
#: SERVO_WINDOW updates, kept within [1e-3, 1] K_EMT(max(P, P_target/10), phi, Z = 6): near jamming
#: the grains rearrange and the real K is orders of magnitude below the effective-medium one, which
#: alone would make the servo crawl. Two caps: e_dot_max L / 2 with e_dot_max = I_p sqrt(P_target /
#: rho) / (2 r_mean), and the speed at which K_EMT (an upper bound) would close half the error in
#: one update, so that a packing that suddenly stiffens cannot overshoot. A round ends when
#: the pressure has settled and the network is quiet (:func:`settled`, :data:`SETTLE_EKIN`) or at
#: |P - P_target| <= servo_tol P_target with the jammed grains' E_kin <= 1000 relax_tol E_el at three
#: successive updates; then the walls stop and the packing relaxes.
SERVO_GAIN = 0.3
#: The servo round's settling test (:func:`settled`), over a window of SETTLE_TRANSITS
#: compression-wave transits of the box (at least SETTLE_MIN_UPDATES updates, so that the walls' P,
#: which rings at the transit time, is averaged): the mean P within servo_tol of the target, the
#: means of the window's two halves within servo_tol of each other (no drift), and their mean Z of
#: the non-rattlers within SETTLE_DZ (the network no longer rearranges). The relaxation at fixed
#: walls that follows keeps E_kin(jammed) <= relax_tol E_el. Why not E_kin / E_el <= 1e-3 alone: a frictionless servo
#: compaction near jamming creeps, its kinetic energy is that of the jammed grains' non-affine
#: rearrangements, not of rattlers (glass, 30 kPa, N = 8000, servo step 292 319: E_kin(jammed)
#: 0.048 E_el, the rattlers' 1.6e-2 E_el, the affine part 1.6e-4 E_el), and the walls' drive adds
#: E_kin ~ (e_dot L)^2 per grain against E_el per grain independent of L, a ratio growing as
#: N^(2/3): the 10^-3 exit that N = 1000 meets (after 441 000 steps) N = 8000 never met.
SETTLE_TRANSITS = 5.0
SETTLE_DZ = 0.02
#: ... and the window's mean E_kin(jammed) / E_el at most SETTLE_EKIN: a pressure steady over the
#: window is not a converged packing. The frictionless network keeps creeping at the target P for
#: ~10^5 steps after the pressure first settles (glass, 30 kPa, N = 1000: phi 0.579 -> 0.588, Z
#: without rattlers 4.7 -> 5.1, E_kin(jammed) / E_el 0.1 -> 0.01), and the friction switched on for
#: the relaxation freezes whatever structure it has reached: a packing that left at the first
#: settling window (E_kin(jammed) ~ 0.15 E_el) sheared 8-11 % softer than one held until the
#: network was quiet, more than the seed scatter; G_secant(1e-5) converged (to the seed scatter)
#: once E_kin(jammed) fell to ~1e-2 E_el (docs/material-from-grains.md, the preparation's length).
SETTLE_EKIN = 1e-2
#: The window's E_kin / E_el is measured only within SETTLE_NEAR of the target (two contact sweeps
#: and a rattler peel per update); farther off the record is UNMEASURED (finite, so that the
#: checkpoint's JSON stays standard), which no window settles on.
SETTLE_NEAR = 0.1
UNMEASURED = 1.0e9
#: Successive updates at |P - P_target| <= servo_tol with E_kin(jammed) <= 1000 relax_tol E_el
#: that also end a round (the energy exit).
SERVO_QUIET_UPDATES = 3
#: The settling window's least length in servo updates (4000 steps): in a small box 5 transits are a
#: few hundred steps, too short to see the network's creep (40 grains: Z without rattlers still
#: rising 2.6 -> 2.8 over 6000 steps at the target P, an exit there left a loose packing).
SETTLE_MIN_UPDATES = 200
#: The relaxation at fixed walls also ends when the packing is still (:func:`settled` with no target
#: over the same window, P drifting by at most RELAX_DRIFT) and E_kin(all grains, rattlers too: the
#: shear switches the damping off and their energy reaches the network) <= 1000 relax_tol E_el:
#: at N = 8000 (glass, 30 kPa, friction on) P held to 2e-5 over 18 000 steps while E_kin(jammed)
#: / E_el sat at 1.5e-5 (grains with 2-3 contacts jiggling), against the 1e-6 it waited for.
#: A steady P is not enough alone: a 40-grain packing whose P still fell by 5 % in 7000 steps, or
#: drifted 0.3 % in the next cycle, passed a 1e-3 drift test.
RELAX_DRIFT = 1e-4

#: Under pressure control the loose cloud is first compressed at the constant ``compression_speed``
#: to this volume fraction, below jamming at any N (the wall layer lowers a small box's phi: 64
#: frictional grains jam at ~0.48), so that the servo, whose strain rate must stay low when the
#: packing jams (the pressure then rises as strain^(3/2) within a few updates), starts close by.
APPROACH_PHI = 0.40

SERVO_EVERY = 20
SERVO_WINDOW = 20
SERVO_LAW = ("constant-speed compression to phi = 0.40, then isotropic wall servo: every 20 steps inward speed "
             "v = 0.3 u / t_w, u = (P_target - P) L / (6 K), K = secant dP/dln(1/V) over 20 updates within "
             "[1e-3, 1] K_EMT, t_w = L / sqrt(K_EMT / (phi rho)), |v| <= I_p sqrt(P_target/rho) L / (4 r_mean) and "
             "<= the speed closing half the error per update at K_EMT; round ends when settled (over 5 compression-wave "
             "transits t_w: mean P within servo_tol P_target, the two half-windows' mean P within servo_tol P_target "
             "of each other, their mean Z of the non-rattlers within 0.02, their mean E_kin(jammed) <= 0.01 E_el) or at |P - P_target| <= servo_tol P_target and "
             "E_kin(jammed) <= 1000 relax_tol E_el (3 updates), then relaxation at fixed walls")
#: Accepted |P_relaxed - P_target| / P_target of a prepared packing, and the servo rounds allowed.
PRESSURE_TOLERANCE = 0.05
#: Pressure-controlled shear: the y walls' proportional servo corrects a pressure error over
#: T_c = 1/SHEAR_SERVO_RESPONSE of the shear period and updates every T_c; its stiffness is the EMT bulk
#: modulus at the prepared P, an upper bound of the packing's, so each update undershoots rather than rings.
#: Measured (glass, 30 kPa, 250 grains, gamma_m 1e-2, one packing, 200 samples per cycle,
#: docs/dem-protocol.md): T_c = period/200 updated once per sample held P within 8 % rms (eta 0.657),
#: period/400 4 % (0.667), period/800 updated every T_c 1.8 % (0.681); period/1600 rang (P 4.7 % rms,
#: the tau work off the wall work by 13 %) for the same eta.
SHEAR_SERVO_RESPONSE = 800.0
#: rms of P / P_target - 1 over the permanent cycles above which a pressure-controlled shear warns.
SHEAR_SERVO_WARN = 0.05
SHEAR_SERVO_LAW = ("every T_c = period / 800, the y walls move symmetrically at v = (P_target - P) H / (2 K_EMT T_c), "
                   " |v| <= gamma_m omega H / 2: P the mean wall stress, H the box height, "
                   "K_EMT the effective-medium bulk modulus at the prepared pressure")
MAX_SERVO_ROUNDS = 4
#: Accepted P / E: Hertz contacts with small overlaps (delta / r ~ (P/E)^(2/3) <= ~5 %).
PRESSURE_OVER_E = (1e-9, 2e-2)
#: The neglected weight of the grains: phi rho_p g L relative to P, warned above 1 %.
GRAVITY = 9.81
GRAVITY_WARN = 0.01

#: Particle-steps per second assumed for the cost estimate before any step has been timed
#: (serial engine on one core of the development machine, dense packing; see docs/dem-protocol.md).
ASSUMED_PARTICLE_STEPS_PER_S = 2.0e6
#: CPU seconds per step on top of that, whatever N: the protocol's Python work between engine calls
#: (the servo's update and rattler peel every 20 steps, samples, the shear servo). Measured: glass at
#: 30 kPa, N = 1000, 0.71 ms per step over 518 769 steps (0.5 ms from the rate above).
ASSUMED_STEP_OVERHEAD_S = 2.0e-4


@dataclass
class ShearInputs:
    """Every input of a cyclic-shear run (SI units). Defaults: the paper's nominal steel case.

    n: number of grains; phi: target volume fraction; gamma_m: strain amplitude (< 1);
    cycles: number of shear cycles; inertial_number: I = gamma_dot_max r_mean / sqrt(P / rho)
    (ignored when omega (rad/s) is given); E, nu, rho, mu: grain material (Pa, -, kg/m^3, mu_p);
    radius, polydispersity: radii uniform in radius (1 +- polydispersity); dt_factor: c_dt in
    dt = c_dt r_min / sqrt(M_p / rho); samples_per_cycle; snapshots: a VTK snapshot every K samples
    (0: none); packing: start from this packing file instead of generating and compressing;
    compression_speed: wall speed / sqrt(M_p / rho); compression_mu: friction while compressing
    (None: mu under volume control, 0 under pressure control, :func:`preparation_friction`); preparation_damping: local damping while compressing and relaxing;
    relax_tol: E_kin / E_el that ends the relaxation; skip_cycles: transient cycles left out of
    the metrics; max_hours: refuse runs estimated longer (unless yes); parallel: engine variant.

    Pressure control (``pressure`` = P in Pa; ``phi`` is then not used): the walls follow a servo
    law to the mean wall stress P (:data:`SERVO_LAW`), stop, and the packing relaxes at fixed walls;
    the round repeats until the relaxed P is within :data:`PRESSURE_TOLERANCE` of the target.
    time_step: "rayleigh" (the paper's dt_factor rule), "contact" (contact_dt_factor times the
    two-body Verlet limit of the stiffest contact, :meth:`dem.Simulation.contact_time_step`) or
    "auto" (contact under pressure control, rayleigh otherwise); preparation_inertial_number sets
    the servo's largest strain rate I_p sqrt(P/rho) / (2 r_mean); servo_tol: |P - P_target| / P_target
    that ends a servo round; min_period_transits: the shear period is at least this many shear-wave
    transits of the box (quasi-static at small gamma_m, where I alone would ask for a fast drive;
    None: 200 under pressure control, none otherwise); noise_cycle: under pressure control, one
    unsheared cycle before the shear measures the noise floor of tau, E_diss and eta.
    shear_control: "volume" (the x walls rotate, the box keeps its volume: the paper's protocol) or
    "pressure" (under pressure control only: the y walls follow :data:`SHEAR_SERVO_LAW` so that the
    mean wall stress stays at P while the grains dilate or contract, the loop belongs to P at every
    amplitude).

    Example: ``ShearInputs(n=1000, phi=0.64, gamma_m=0.1, cycles=3)``
    """

    n: int = 1000
    phi: float = 0.70
    pressure: float | None = None
    gamma_m: float = 0.15
    cycles: int = 5
    inertial_number: float = 1e-3
    omega: float | None = None
    seed: int = 0
    E: float = 210e9
    nu: float = 0.27
    rho: float = 7850.0
    mu: float = 0.15
    radius: float = 1e-3
    polydispersity: float = 0.25
    dt_factor: float = 1.0
    samples_per_cycle: int = 200
    snapshots: int = 0
    packing: str | None = None
    phi_initial: float = DEFAULT_PHI_INITIAL
    compression_speed: float = 1e-4
    compression_mu: float | None = None
    preparation_damping: float = 0.2
    relax_tol: float = 1e-6
    relax_check_every: int = 100
    max_relax_steps: int = 200_000
    skip_cycles: int = 1
    max_hours: float = 2.0
    yes: bool = False
    parallel: bool = False
    contact_conventions: str = "default"
    time_step: str = "auto"
    contact_dt_factor: float = 0.25
    preparation_inertial_number: float = 2e-3
    servo_tol: float = 0.01
    min_period_transits: float | None = None
    noise_cycle: bool = True
    shear_control: str = "volume"

    def validate(self) -> None:
        """Raise ValueError naming the first parameter outside its allowed range."""
        if self.pressure is not None:
            _range("pressure", self.pressure, 0.0, np.inf, "> 0 Pa", lo_open=True)
            ratio = self.pressure / self.E
            if not PRESSURE_OVER_E[0] <= ratio <= PRESSURE_OVER_E[1]:
                raise ValueError(
                    f"pressure must be in [{PRESSURE_OVER_E[0]:g}, {PRESSURE_OVER_E[1]:g}] E = "
                    f"[{PRESSURE_OVER_E[0] * self.E:.3g}, {PRESSURE_OVER_E[1] * self.E:.3g}] Pa for these grains "
                    f"(Hertz contacts, small overlaps), got {self.pressure:g} (P/E = {ratio:.3g})")
        if self.shear_control not in ("volume", "pressure"):
            raise ValueError(f"shear_control must be 'volume' or 'pressure', got {self.shear_control!r}")
        if self.shear_control == "pressure" and self.pressure is None:
            raise ValueError("shear_control = 'pressure' needs pressure (the target of the y walls' servo); "
                             "with phi the box is prepared by volume")
        if self.time_step not in ("auto", "rayleigh", "contact"):
            raise ValueError(f"time_step must be 'auto', 'rayleigh' or 'contact', got {self.time_step!r}")
        if self.contact_conventions not in ("default", "yade"):
            raise ValueError(f"contact_conventions must be 'default' or 'yade', got {self.contact_conventions!r}")
        _range("contact_dt_factor", self.contact_dt_factor, 0.0, 1.0, "(0, 1] (1: the Verlet limit of one "
               "isolated contact)", lo_open=True)
        _range("preparation_inertial_number", self.preparation_inertial_number, 0.0, 0.1, "(0, 0.1]", lo_open=True)
        _range("servo_tol", self.servo_tol, 0.0, 0.5 * PRESSURE_TOLERANCE, f"(0, {0.5 * PRESSURE_TOLERANCE:g}]",
               lo_open=True)
        if self.min_period_transits is not None:
            _range("min_period_transits", self.min_period_transits, 0.0, 1e5, "[0, 1e5]")
        if self.packing is None:
            validate_cloud_inputs(self.n, self.radius, self.polydispersity, self.phi_initial)
            if self.n < 8:
                raise ValueError(f"n (number of particles) must be >= 8 for a box of grains, got {self.n}")
            if self.pressure is None and not 0.58 <= self.phi <= 0.75:
                raise ValueError(
                    f"phi must be in [0.58, 0.75] (jammed, reachable by compression; the paper: 0.60-0.71), got {self.phi}"
                )
        _range("gamma_m", self.gamma_m, 0.0, 1.0, "(0, 1)", lo_open=True, hi_open=True)
        if int(self.cycles) != self.cycles or self.cycles < 1:
            raise ValueError(f"cycles must be an integer >= 1, got {self.cycles}")
        if self.omega is None:
            _range("inertial_number", self.inertial_number, 0.0, 1.0, "(0, 1]", lo_open=True)
        else:
            _range("omega", self.omega, 0.0, np.inf, "> 0 rad/s", lo_open=True)
        _range("E", self.E, 0.0, np.inf, "> 0 Pa", lo_open=True)
        _range("nu", self.nu, -1.0, 0.5, "(-1, 0.5)", lo_open=True, hi_open=True)
        _range("rho", self.rho, 0.0, np.inf, "> 0 kg/m^3", lo_open=True)
        _range("mu", self.mu, 0.0, np.inf, ">= 0")
        from dem.simulation import rayleigh_dt_factor  # the engine's stability bound (6.08 at nu = 0.27)

        c_max = rayleigh_dt_factor(self.nu)
        _range("dt_factor", self.dt_factor, 0.0, c_max, f"(0, {c_max:.3g}] (the Rayleigh bound; >= 3 does not relax, "
               "see docs/validation-dem.md)", lo_open=True)
        if int(self.samples_per_cycle) != self.samples_per_cycle or self.samples_per_cycle < 8:
            raise ValueError(f"samples_per_cycle must be an integer >= 8, got {self.samples_per_cycle}")
        if int(self.snapshots) != self.snapshots or self.snapshots < 0:
            raise ValueError(f"snapshots must be an integer >= 0 (every K samples, 0: none), got {self.snapshots}")
        _range("compression_speed", self.compression_speed, 0.0, 0.1, "(0, 0.1] (fraction of the P-wave speed)", lo_open=True)
        if self.compression_mu is not None:
            _range("compression_mu", self.compression_mu, 0.0, np.inf, ">= 0")
        _range("preparation_damping", self.preparation_damping, 0.0, 1.0, "[0, 1)", hi_open=True)
        _range("relax_tol", self.relax_tol, 0.0, 1.0, "(0, 1)", lo_open=True, hi_open=True)
        if int(self.skip_cycles) != self.skip_cycles or self.skip_cycles < 0:
            raise ValueError(f"skip_cycles must be an integer >= 0, got {self.skip_cycles}")
        _range("max_hours", self.max_hours, 0.0, np.inf, "> 0 h", lo_open=True)


def _range(name, value, lo, hi, text, lo_open=False, hi_open=False):
    value = float(value)
    ok = np.isfinite(value) and (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        raise ValueError(f"{name} must be {text}, got {value}")


@dataclass
class ShearResult:
    """What :func:`run_shear` returns: the run folder, its run.json content and its timeseries."""

    folder: Path
    run: dict
    timeseries: dict = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# cost estimate


def time_step(r_min: float, E: float, nu: float, rho: float, dt_factor: float) -> float:
    """dt = c_dt r_min / sqrt(M_p / rho) (s), the paper's time of flight across the smallest grain."""
    return measure.time_step(r_min, E, nu, rho, dt_factor)


#: What the cost estimate assumes of a pressure-controlled preparation before it has run, measured
#: (glass, 30 kPa, I_p = 2e-3, the default exit; docs/dem-protocol.md, "Cost"). The volume fraction it
#: ends at, lowered by the loose layer along the walls: phi(L) = ESTIMATE_PHI_BULK (1 -
#: ESTIMATE_WALL_LAYER 2 r_mean / L) (least squares over N = 1000, three seeds, phi 0.584-0.588, and
#: N = 8000, 0.610; it gives 0.559 at N = 250, measured 0.560, and 0.500 at N = 40), and Z.
ESTIMATE_PHI_BULK = 0.635
ESTIMATE_WALL_LAYER = 0.75
ESTIMATE_Z = 5.0
#: The servo's ramp from APPROACH_PHI until P first comes within 10 % of the target is slower than
#: its strain-rate cap allows (the law slows the walls as P rises): 99 000-103 000 steps at N = 1000
#: against 84 589 at the cap to ESTIMATE_PHI = 0.60 (I_p = 1e-3: 205 000 against 2 x 84 589).
ESTIMATE_RAMP_SLOWDOWN = 1.2
#: ... then it settles (overshoot, ringing, the network's creep until E_kin(jammed) <= SETTLE_EKIN E_el)
#: over this many compression-wave transits t_w at the target: 1 087, 1 404, 974 (seeds 0-2, N = 1000).
ESTIMATE_SETTLE_TRANSITS = 1150.0


def estimate_phi(n: int, radius: float, polydispersity: float) -> float:
    """Volume fraction a pressure-controlled preparation of n grains ends at (estimate, before any
    run): phi = ESTIMATE_PHI_BULK (1 - ESTIMATE_WALL_LAYER 2 r / L), L the side of the box that holds
    the grains (mean volume (4/3) pi r^3 (1 + polydispersity^2)) at that phi.

    >>> round(estimate_phi(1000, 0.5e-3, 0.2), 3), round(estimate_phi(8000, 0.5e-3, 0.2), 3)
    (0.586, 0.61)
    """
    phi = ESTIMATE_PHI_BULK
    for _ in range(20):  # fixed point: L depends on phi weakly (L ~ phi^(-1/3))
        side = (n * 4.0 / 3.0 * np.pi * radius**3 * (1.0 + polydispersity**2) / phi) ** (1.0 / 3.0)
        phi = ESTIMATE_PHI_BULK * (1.0 - ESTIMATE_WALL_LAYER * 2.0 * radius / side)
    return float(phi)


def estimate_cost(inputs: ShearInputs, r_min: float, r_mean: float, n: int, box_side: float,
                  P: float | None = None, particle_steps_per_s: float = ASSUMED_PARTICLE_STEPS_PER_S) -> dict:
    """Steps and wall time of a run before it starts.

    Compression: each wall travels (L_0 - L_f)/2 at c_v sqrt(M_p/rho) per step dt; under pressure
    control to APPROACH_PHI, then the servo's ramp, ESTIMATE_RAMP_SLOWDOWN times the time its largest
    strain rate takes to phi_f = :func:`estimate_phi` (counted in ``compression_steps``), and
    ESTIMATE_SETTLE_TRANSITS compression-wave transits (:func:`_servo_scales` at the target) to
    settle; relaxation: counted as 10 % of the compression; shear: ``cycles`` (and under pressure
    control the noise cycle) times 2 pi / (omega dt) steps, omega from I and P (estimated from phi
    through the paper's P(phi) when not known yet), the period at least :func:`min_period_transits`
    shear-wave transits (:func:`shear_wave_transit` at phi_f and ESTIMATE_Z). Calibrated on measured
    step counts (the constants' comments); a test holds it within 1.5x of a measured 40-grain run.
    ``box_side``: the side (m) of the box the run starts from. Time: total steps times
    (n / particle_steps_per_s + ASSUMED_STEP_OVERHEAD_S).
    """
    dt = time_step(r_min, inputs.E, inputs.nu, inputs.rho, inputs.dt_factor)
    compress = settle = 0
    side = box_side
    if inputs.pressure is not None:
        dt = design_time_step(inputs, r_min, r_mean)
        if inputs.packing is None:  # to APPROACH_PHI at compression_speed, then to jamming at the servo's cap
            speed = inputs.compression_speed * np.sqrt(measure.p_wave_modulus(inputs.E, inputs.nu) / inputs.rho)
            l_final = box_side * (inputs.phi_initial / APPROACH_PHI) ** (1.0 / 3.0)
            compress = int(np.ceil(0.5 * (box_side - l_final) / (speed * dt)))
            phi_f = estimate_phi(n, r_mean, inputs.polydispersity)
            compress += int(np.ceil(ESTIMATE_RAMP_SLOWDOWN * np.log(phi_f / APPROACH_PHI) / 3.0
                                    / (servo_strain_rate(inputs, r_mean) * dt)))
            side = box_side * (inputs.phi_initial / phi_f) ** (1.0 / 3.0)
            settle = int(np.ceil(ESTIMATE_SETTLE_TRANSITS * _servo_scales(inputs, phi_f, inputs.pressure, side)[1] / dt))
    elif inputs.packing is None:
        speed = inputs.compression_speed * np.sqrt(measure.p_wave_modulus(inputs.E, inputs.nu) / inputs.rho)
        l_final = box_side * (inputs.phi_initial / inputs.phi) ** (1.0 / 3.0)
        compress = int(np.ceil(0.5 * (box_side - l_final) / (speed * dt)))
    relax = compress // 10
    if P is None:
        P = inputs.pressure
    P_used = P if P is not None else measure.pressure_estimate(inputs.phi, inputs.E, inputs.nu)
    theta_m = float(np.arctan(inputs.gamma_m))
    omega = inputs.omega or measure.omega_from_inertial_number(inputs.inertial_number, P_used, inputs.rho, r_mean, theta_m)
    transits = min_period_transits(inputs)
    if transits > 0.0 and inputs.omega is None:
        phi = estimate_phi(n, r_mean, inputs.polydispersity) if inputs.pressure is not None else inputs.phi
        omega = min(omega, 2.0 * np.pi / (transits * shear_wave_transit(inputs, P_used, phi, ESTIMATE_Z, side)))
    per_cycle = measure.steps_per_cycle(omega, dt)
    cycles = inputs.cycles + (inputs.pressure is not None and inputs.noise_cycle)
    total = compress + settle + relax + cycles * per_cycle
    return {
        "dt": dt,
        "compression_steps": compress,
        "servo_settle_steps_guess": settle,
        "relaxation_steps_guess": relax,
        "steps_per_cycle": per_cycle,
        "total_steps": total,
        "P_assumed": P_used,
        "wall_s": total * (n / particle_steps_per_s + ASSUMED_STEP_OVERHEAD_S),
        "particle_steps_per_s_assumed": particle_steps_per_s,
    }


def hertz_pair_time_step(force: float, r: float, E: float, nu: float, rho: float, factor: float) -> float:
    """The time step :meth:`dem.Simulation.contact_time_step` gives for two grains of radius r (m)
    pressed by ``force`` (N): Hertz overlap delta = (3 F / (4 E* sqrt(r/2)))^(2/3), k_n = 2 E*
    sqrt(delta r/2), k_t = 8 G* sqrt(delta r/2), dt = factor 2 / sqrt(max(k_n, 3.5 k_t) 2 / m).

    >>> round(hertz_pair_time_step(0.0266, 4e-4, 63e9, 0.23, 2500, 0.25) * 1e9)  # glass at 30 kPa
    290
    """
    from dem.bodies import effective_moduli
    from dem.kernels import hertz_springs

    Estar, Gstar = effective_moduli(E, nu, E, nu)
    Rstar = 0.5 * r
    delta = (0.75 * force / (Estar * np.sqrt(Rstar))) ** (2.0 / 3.0)
    _, k_n, k_t = hertz_springs.py_func(delta, Rstar, Estar, Gstar)
    mass = rho * 4.0 / 3.0 * np.pi * r**3
    return measure.two_body_time_step(k_n, k_t, 2.0 / mass, factor)


#: Design contact force of the preparation's time step, in units of the mean contact force
#: 4 pi r_mean^2 P / (phi Z) (Love-Weber, phi Z ~ 3.6 near jamming): the strong force chains
#: carry a few times the mean (the servo then lowers dt if a contact gets stiffer).
DESIGN_FORCE_FACTOR = 4.0


def design_time_step(inputs: ShearInputs, r_min: float, r_mean: float) -> float:
    """Preparation time step under pressure control (s): "rayleigh" -> :func:`time_step`; else the
    contact time step of two smallest grains under DESIGN_FORCE_FACTOR times the mean contact
    force at the target pressure (:func:`hertz_pair_time_step`)."""
    if _time_step_rule(inputs) == "rayleigh":
        return time_step(r_min, inputs.E, inputs.nu, inputs.rho, inputs.dt_factor)
    force = DESIGN_FORCE_FACTOR * 4.0 * np.pi * r_mean**2 * inputs.pressure / 3.6
    return hertz_pair_time_step(force, r_min, inputs.E, inputs.nu, inputs.rho, inputs.contact_dt_factor)


def servo_strain_rate(inputs: ShearInputs, r_mean: float) -> float:
    """Largest strain rate of the servo-controlled walls, I_p sqrt(P_target / rho) / (2 r_mean) (1/s)."""
    return float(inputs.preparation_inertial_number * np.sqrt(inputs.pressure / inputs.rho) / (2.0 * r_mean))


def _time_step_rule(inputs: ShearInputs) -> str:
    if inputs.time_step == "auto":
        return "contact" if inputs.pressure is not None else "rayleigh"
    return inputs.time_step


def check_cost(estimate: dict, inputs: ShearInputs) -> None:
    """Refuse (ValueError) a run estimated longer than ``inputs.max_hours`` unless ``inputs.yes``."""
    hours = estimate["wall_s"] / 3600.0
    if hours > inputs.max_hours and not inputs.yes:
        raise ValueError(
            f"estimated wall time {hours:.2f} h ({estimate['total_steps']:.3g} steps) exceeds max_hours = "
            f"{inputs.max_hours} h; raise --max-hours, accept with --yes, or use a larger --inertial-number"
        )


# ---------------------------------------------------------------------------------------------
# engine adapters: the only places that touch the engine's mutable state


def _engine():
    import dem

    return dem


def _make_simulation(x, r, lo, hi, inputs: ShearInputs, mu: float, damping: float):
    dem = _engine()
    material = dem.Material(E=inputs.E, nu=inputs.nu, rho=inputs.rho, mu=mu)
    particles = dem.Particles.from_positions(x, r, material, allow_overlap=inputs.packing is not None)
    walls = dem.Walls.box(lo, hi, mu=0.0)
    extra = {} if inputs.contact_conventions == "default" else {"conventions": inputs.contact_conventions}
    sim = dem.Simulation(particles, walls, material, dt_factor=inputs.dt_factor, local_damping=damping,
                         parallel=inputs.parallel, **extra)
    if inputs.pressure is not None and _time_step_rule(inputs) == "contact":
        sim.set_time_step(design_time_step(inputs, float(r.min()), float(r.mean())))
    return sim


def _apply_phase_settings(sim, inputs: ShearInputs, phase: str) -> None:
    """Friction and damping of a phase: mu_c and local damping while preparing, mu_p and no damping
    while shearing """
    mu = inputs.mu
    if phase == "compress":
        mu = preparation_friction(inputs)
    if sim.material.mu != mu:
        if hasattr(sim, "set_friction"):
            sim.set_friction(mu)
        else:  # engine v1 has no public setter: swap the material and re-derive its Coulomb limit
            sim.material = dataclasses.replace(sim.material, mu=mu)
            sim._derive_slip()
    alpha = inputs.preparation_damping if phase in ("compress", "relax") else 0.0  # the servo counts as compress
    if sim.local_damping != alpha:  # setting it re-evaluates the forces: only on a change, so resume is exact
        sim.local_damping = alpha


def preparation_friction(inputs: ShearInputs) -> float:
    """Friction while compressing: ``compression_mu``, or by default mu_p under volume control (the
    paper's) and 0 under pressure control. Frictional compaction near jamming leaves a loose packing
    (glass, mu_p = 0.3: phi 0.53 at 30 kPa) that collapses under constant-volume cyclic shear (P fell
    from 30 kPa to 5.7 kPa at gamma_m = 1e-4 and to a few Pa at 1e-3, measured); a frictionless
    compaction gives the dense random packing (phi 0.55 in a box of 250 grains) that keeps it
    (+13 % at gamma_m = 1e-3)."""
    if inputs.compression_mu is not None:
        return inputs.compression_mu
    return 0.0 if inputs.pressure is not None else inputs.mu


def _set_translation(sim, velocity: np.ndarray) -> None:
    """Walls translate at ``velocity`` (6, 3) m/s from now on, without rotating."""
    for k in range(6):
        sim.set_wall_motion(k, velocity=velocity[k])


def _set_shear(sim, theta_m: float, omega: float) -> None:
    """From now on the x walls rotate by theta(tau) = theta_m sin(omega tau) about -z through their
    face centres (gamma = tan theta > 0 shears u_x = gamma y); the other walls stay still."""
    for k in range(2):
        sim.set_wall_motion(k, theta_m=theta_m, omega=omega, axis=[0.0, 0.0, -1.0])


def _box_volume_fraction(r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    return sphere_volume(r) / float(np.prod(np.asarray(hi) - np.asarray(lo)))


def _plan_preparation(inputs: ShearInputs, r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> dict:
    """Derived quantities of the preparation: dt, compression speed and steps, final box (SI)."""
    dt = time_step(float(r.min()), inputs.E, inputs.nu, inputs.rho, inputs.dt_factor)
    plan = {"dt": dt, "r_min": float(r.min()), "r_mean": float(r.mean()), "n_particles": int(r.size),
            "volume_spheres": sphere_volume(r)}
    if inputs.pressure is not None:
        plan["dt"] = design_time_step(inputs, float(r.min()), float(r.mean()))
        plan["dt_rayleigh"] = time_step(float(r.min()), inputs.E, inputs.nu, inputs.rho, inputs.dt_factor)
        plan.update(pressure_target=float(inputs.pressure), servo_law=SERVO_LAW, servo_tol=inputs.servo_tol,
                    pressure_tolerance=PRESSURE_TOLERANCE, servo_rounds=0, compression_steps=0,
                    servo_strain_rate=servo_strain_rate(inputs, float(r.mean())),
                    box_lo=list(lo), box_hi=list(hi), phi=_box_volume_fraction(r, lo, hi),
                    time_step_rule=_time_step_rule(inputs))
        if inputs.packing is None:
            plan.update(_approach(inputs, r, lo, hi, plan["dt"], APPROACH_PHI))
        return plan
    if inputs.packing is not None:
        plan.update(compression_steps=0, compression_speed_m_s=0.0, box_lo=list(lo), box_hi=list(hi),
                    phi=_box_volume_fraction(r, lo, hi))
        return plan
    plan.update(_approach(inputs, r, lo, hi, dt, inputs.phi))
    return plan


def _approach(inputs: ShearInputs, r: np.ndarray, lo: np.ndarray, hi: np.ndarray, dt: float, phi: float) -> dict:
    """The constant-speed compression from the cloud's box to volume fraction ``phi``."""
    side0 = float(hi[0] - lo[0])
    side = (sphere_volume(r) / phi) ** (1.0 / 3.0)
    travel = 0.5 * (side0 - side)
    speed = inputs.compression_speed * np.sqrt(measure.p_wave_modulus(inputs.E, inputs.nu) / inputs.rho)
    steps = max(1, int(np.ceil(travel / (speed * dt))))
    centre = 0.5 * (lo + hi)
    return dict(
        compression_steps=steps,
        compression_speed_m_s=travel / (steps * dt),  # trimmed so the walls land on phi after `steps` steps
        box_lo=list(centre - 0.5 * side),
        box_hi=list(centre + 0.5 * side),
        phi=phi,
        box_initial_lo=list(lo),
        box_initial_hi=list(hi),
    )


def _field(m, name: str):
    return m[name] if isinstance(m, dict) else getattr(m, name)


def _energies(m) -> tuple[float, float, float, float, float]:
    """(E_kin, E_el, D_friction, D_damping, W_walls) in J from an engine measurement."""
    e_kin = _field(m, "kinetic_translational") + _field(m, "kinetic_rotational")
    e_el = _field(m, "elastic_normal") + _field(m, "elastic_tangential")
    return (float(e_kin), float(e_el), float(_field(m, "dissipated_friction")),
            float(_field(m, "dissipated_damping")), float(_field(m, "work_walls")))


def _box_normals(theta: float) -> np.ndarray:
    """Inward unit normals (6, 3), order -x, +x, -y, +y, -z, +z, with the x walls rotated by -theta about z."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [-c, s, 0.0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])


def _wall_stress_state(m, sides: np.ndarray, theta: float) -> tuple[np.ndarray, float]:
    areas = np.array([sides[1] * sides[2] / np.cos(theta), sides[0] * sides[2], sides[0] * sides[1]])
    sigma = measure.wall_stresses(np.asarray(_field(m, "wall_force")), _box_normals(theta), areas)
    return sigma, float(sigma.mean())


def _shear_row(sim, m, derived: dict) -> list[float]:
    """One timeseries.csv row (order of measure.TIMESERIES_COLUMNS) from an engine measurement."""
    n = sim.step - derived["shear_start_step"]
    t = n * derived["dt"]
    theta = _shear_theta(n, derived)
    sides = _shear_sides(sim, derived)
    V = float(np.prod(sides))
    moment = np.asarray(_field(m, "wall_moment"))
    mz = moment[0, 2] + moment[1, 2]
    sigma, P = _wall_stress_state(m, sides, theta)
    lw = measure.love_weber_stress(np.asarray(_field(m, "stress_sum")), V)
    n_contacts = float(_field(m, "n_contacts"))
    e_kin, e_el, d_fric, d_damp, w_walls = _energies(m)
    return [
        t, float(n), theta, np.tan(theta),
        float(measure.tau_from_moments(mz, theta, V)), float(measure.tau_paper_from_moments(mz, V)),
        # compression-positive Love-Weber tensor: the work-conjugate (tension-positive) shear is -sigma_xy
        float(-lw[0, 1]), *map(float, sigma), P, float(np.trace(lw) / 3.0),
        float(_field(m, "Z")), float(_field(m, "Z_no_rattlers")), n_contacts,
        float(_field(m, "n_sliding")) / n_contacts if n_contacts else 0.0,
        e_kin, e_el, d_fric, d_damp, w_walls, float(_field(m, "dissipated_incremental")), V,
    ]


def _shear_theta(n: int, derived: dict) -> float:
    """The x walls' angle after n shear steps, from the integer step count: exactly periodic,
    0 exactly at cycle boundaries (the engine's theta(t) agrees to round-off)."""
    return derived["theta_m"] * np.sin(2.0 * np.pi * (n % derived["steps_per_cycle"]) / derived["steps_per_cycle"])


def _shear_sides(sim, derived: dict) -> np.ndarray:
    """Box sides (3,) during the shear: the prepared box, with the y walls' current height under
    pressure control (they move; the rotating x walls keep their pivots, the z walls stay)."""
    sides = np.asarray(derived["box_hi"], dtype=float) - np.asarray(derived["box_lo"], dtype=float)
    if derived.get("shear_control") == "pressure":
        sides[1] = _box_sides(sim)[1]
    return sides


def _prep_row(sim, m, phase_code: int, side: float, volume_spheres: float) -> list[float]:
    sigma, P = _wall_stress_state(m, np.full(3, side), 0.0)
    e_kin, e_el, *_ = _energies(m)
    return [float(sim.step), float(phase_code), volume_spheres / side**3, P, e_kin, e_el, float(_field(m, "Z"))]


def _checkpoint(sim, folder: Path, run: dict, rows: int, prep_rows: int, phase: str) -> None:
    """Engine state and the protocol's own state in one atomic checkpoint.npz, then run.json.

    The protocol state (phase, rows written, derived values) travels inside the engine's file as
    ``extra["protocol"]`` (a JSON string), so the two can never disagree; rows written after the
    checkpoint are dropped on resume.
    """
    import json

    progress = run["progress"]
    state = {"step": int(sim.step), "phase": phase, "rows": int(rows), "prep_rows": int(prep_rows),
             "derived": run["derived"], "shear_wall_s": progress.get("shear_wall_s", 0.0),
             "shear_engine_s": progress.get("shear_engine_s", 0.0)}
    sim.save_checkpoint(folder / "checkpoint.npz", extra={"protocol": json.dumps(state)}, overwrite=True)
    progress.update(phase=phase, checkpoint_step=int(sim.step), rows=int(rows))
    write_json_atomic(folder / "run.json", run)


class Interrupted(KeyboardInterrupt):
    """A run stopped on request (``stop`` set, e.g. by SIGINT): its folder holds a checkpoint at
    ``step`` from which :func:`resume_shear` continues as if it had never stopped. A
    KeyboardInterrupt, so that callers treating Ctrl-C treat it alike."""

    def __init__(self, folder: Path, step: int, phase: str):
        super().__init__(f"interrupted at step {step} ({phase}); resume with `beamdamp dem shear --resume {folder}`")
        self.folder, self.step, self.phase = folder, step, phase


class _Driver:
    """Runs the phases from wherever the simulation stands, writing the run folder as it goes."""

    def __init__(self, sim, run: dict, folder: Path, inputs: ShearInputs, rows: int, prep_rows: int,
                 progress: bool, log, checkpoint_every_s: float, stop=None):
        from tqdm import tqdm

        self.stop = stop
        self.sim, self.run, self.folder, self.inputs = sim, run, folder, inputs
        self.derived = run["derived"]
        self.rows, self.prep_rows = rows, prep_rows
        self.log = log or (lambda *a, **k: None)
        self.checkpoint_every_s = checkpoint_every_s
        self.ts = CsvAppender(folder / "timeseries.csv", measure.TIMESERIES_COLUMNS)
        self.prep = CsvAppender(folder / "preparation.csv", measure.PREPARATION_COLUMNS)
        self.bar = tqdm(total=self._total_steps(), initial=int(sim.step), unit="step", disable=not progress,
                        dynamic_ncols=True, smoothing=0.05)
        self.last_checkpoint = time.perf_counter()

    def _total_steps(self) -> int:
        d = self.derived
        if "shear_start_step" in d:
            return int(d["shear_start_step"] + self.inputs.cycles * d["steps_per_cycle"])
        est = self.run["estimate"]
        return int(d["compression_steps"] + est.get("servo_settle_steps_guess", 0) + est["relaxation_steps_guess"]
                   + self.inputs.cycles * est["steps_per_cycle"])

    def advance(self, n: int) -> float:
        start = time.perf_counter()
        self.sim.run(int(n))
        self.bar.update(int(n))
        if not np.all(np.isfinite(self.sim.x)):
            # an unstable time step: stop with the reason rather than write NaN rows
            raise ValueError(
                f"dt_factor = {self.inputs.dt_factor}: the simulation diverged (non-finite positions) at step "
                f"{self.sim.step}; use a smaller --dt-factor (1 is the paper's)"
            )
        return time.perf_counter() - start

    def stopping(self) -> bool:
        return self.stop is not None and self.stop.is_set()

    def checkpoint(self, phase: str, force: bool = False) -> None:
        """Checkpoint (every checkpoint_every_s, or when forced); every call site is a consistent
        point of its phase, so a requested stop checkpoints there and ends the run (Interrupted)."""
        stopping = self.stopping()
        if force or stopping or time.perf_counter() - self.last_checkpoint >= self.checkpoint_every_s:
            _checkpoint(self.sim, self.folder, self.run, self.rows, self.prep_rows, phase)
            self.last_checkpoint = time.perf_counter()
        if stopping:
            self.bar.close()
            raise Interrupted(self.folder, self.sim.step, phase)

    # --- phases -------------------------------------------------------------------------------
    def compress(self) -> None:
        d, sim = self.derived, self.sim
        n_c = d["compression_steps"]
        lo0, hi0 = np.asarray(d["box_initial_lo"]), np.asarray(d["box_initial_hi"])
        every = max(1, n_c // 200)
        if sim.step == 0:
            velocity = d["compression_speed_m_s"] * _box_normals(0.0)
            _set_translation(sim, velocity)
            self.prep.append([_prep_row(sim, sim.measure(), 0, float(hi0[0] - lo0[0]), d["volume_spheres"])])
            self.prep_rows += 1
        while sim.step < n_c:
            self.advance(min(every, n_c - sim.step))
            side = float(hi0[0] - lo0[0]) - 2.0 * d["compression_speed_m_s"] * sim.step * d["dt"]
            if sim.step == n_c:
                _set_translation(sim, np.zeros((6, 3)))  # walls stop on the target box
                points, _, _ = sim.wall_planes()
                sides = points[1::2, :].diagonal() - points[0::2, :].diagonal()
                d["phi_achieved"] = d["volume_spheres"] / float(np.prod(sides))
                side = float(d["box_hi"][0] - d["box_lo"][0])
            self.prep.append([_prep_row(sim, sim.measure(), 0, side, d["volume_spheres"])])
            self.prep_rows += 1
            self.checkpoint("compress", force=sim.step == n_c)
        self.bar.set_postfix_str("compressed")

    def servo(self) -> None:
        """Pressure control: the walls follow :data:`SERVO_LAW` until a round converges."""
        d, sim, inp = self.derived, self.sim, self.inputs
        P_target = inp.pressure
        start = d.setdefault("servo_start_step", int(sim.step))
        d.pop("relaxation_start_step", None)
        max_steps = 20 * max(inp.max_relax_steps, 10 * self.run["estimate"]["compression_steps"])
        while True:
            sides = _box_sides(sim)
            _, P = _wall_stress_state({"wall_force": sim.wall_force}, sides, 0.0)
            if _time_step_rule(inp) == "contact":  # a contact got stiffer than the step allows: lower dt
                limit = sim.contact_time_step(inp.contact_dt_factor)  # inf without contacts
                if sim.dt > limit:
                    sim.set_time_step(0.9 * limit)
                    d["dt_reductions"] = d.get("dt_reductions", 0) + 1
            err = (P - P_target) / P_target
            # the count of successive good updates and the settling window travel in checkpoints, so a
            # resumed servo repeats; the energies (two contact sweeps and a rattler peel) only near the
            # target pressure (elsewhere the record's E_kin / E_el is UNMEASURED: the window cannot settle)
            quiet = UNMEASURED
            if abs(err) <= SETTLE_NEAR:
                e_kin, e_el = _jammed_energies(sim)
                quiet = min(e_kin / e_el, UNMEASURED) if e_el > 0.0 else UNMEASURED
            ok = abs(err) <= inp.servo_tol and quiet <= 1000.0 * inp.relax_tol
            d["servo_good"] = d.get("servo_good", 0) + 1 if ok else 0
            window = d.setdefault("servo_window", [])
            if window and len(window[0]) != 3:  # a checkpoint of a version whose records had no E_kin
                window.clear()
            window.append([float(P), _z_no_rattlers(sim), float(quiet)])
            t_w = _servo_scales(inp, d["volume_spheres"] / float(np.prod(sides)), P_target, float(sides.mean()))[1]
            records = _settle_records(t_w, SERVO_EVERY * sim.dt, SETTLE_MIN_UPDATES)
            del window[:-records]
            if d["servo_good"] >= SERVO_QUIET_UPDATES or settled(window, inp.servo_tol, P_target, records):
                d["servo_exit"] = ("E_kin(jammed) <= 1000 relax_tol E_el" if d["servo_good"] >= SERVO_QUIET_UPDATES
                                   else "settled")
                measured = [rec[2] for rec in window if rec[2] < UNMEASURED]
                d["servo_exit_E_kin_over_E_el"] = float(np.mean(measured)) if measured else None
                break
            if sim.step - start >= max_steps:
                e_kin, e_el = _jammed_energies(sim)
                raise ValueError(
                    f"pressure = {P_target:g} Pa: the servo did not converge in {max_steps} steps (P = {P:.4g} Pa, "
                    f"E_kin/E_el = {e_kin / e_el if e_el else float('inf'):.3g}); try a smaller --preparation-inertial-number")
            side = float(sides.mean())
            K_emt, t_w = _servo_scales(inp, d["volume_spheres"] / float(np.prod(sides)), max(P, 0.1 * P_target), side)
            history = d.setdefault("servo_history", [])  # (ln 1/V, P) of the last updates, travels in checkpoints
            history.append([-float(np.log(np.prod(sides))), float(P)])
            del history[:-(SERVO_WINDOW + 1)]
            K = K_emt
            if len(history) > SERVO_WINDOW and history[-1][0] - history[0][0] > 1e-9:
                secant = (history[-1][1] - history[0][1]) / (history[-1][0] - history[0][0])
                K = float(np.clip(secant, 1e-3 * K_emt, K_emt))
            cap = min(d["servo_strain_rate"] * 0.5 * side,
                      0.5 * abs(P_target - P) * side / (6.0 * K_emt) / (SERVO_EVERY * sim.dt))
            speed = float(np.clip(SERVO_GAIN * (P_target - P) * side / (6.0 * K) / t_w, -cap, cap))
            sim.set_wall_velocities(speed * _box_normals(0.0))
            self.advance(SERVO_EVERY)
            if (sim.step - start) % (50 * SERVO_EVERY) == 0:
                self.prep.append([_prep_row(sim, sim.measure(), 0, float(sides[0]), d["volume_spheres"])])
                self.prep_rows += 1
                self.checkpoint("servo")
            elif self.stopping():
                self.checkpoint("servo")
        sim.set_wall_velocities(np.zeros((6, 3)))
        d.pop("servo_history", None)
        d.pop("servo_good", None)
        d.pop("servo_window", None)
        sides = _box_sides(sim)
        centre = 0.5 * (np.asarray(d["box_lo"]) + np.asarray(d["box_hi"]))
        d.update(box_lo=list(centre - 0.5 * sides), box_hi=list(centre + 0.5 * sides),
                 phi_achieved=d["volume_spheres"] / float(np.prod(sides)), servo_rounds=d["servo_rounds"] + 1,
                 servo_steps=int(sim.step - d.pop("servo_start_step")) + d.get("servo_steps", 0), dt=sim.dt)
        d["phi"] = d["phi_achieved"]
        self.prep.append([_prep_row(sim, sim.measure(), 0, float(sides[0]), d["volume_spheres"])])
        self.prep_rows += 1
        self.checkpoint("relax", force=True)
        self.bar.set_postfix_str(f"servo round {d['servo_rounds']}: P {P / 1e3:.4g} kPa")

    def relax(self) -> None:
        d, sim, inp = self.derived, self.sim, self.inputs
        side = float(d["box_hi"][0] - d["box_lo"][0])
        start = d.setdefault("relaxation_start_step", int(sim.step))
        pressure_mode = inp.pressure is not None
        converged = False
        if pressure_mode:
            t_w = _servo_scales(inp, d["volume_spheres"] / side**3, inp.pressure, side)[1]
            records = _settle_records(t_w, inp.relax_check_every * sim.dt,
                                      SETTLE_MIN_UPDATES * SERVO_EVERY // inp.relax_check_every)
        while sim.step - start < inp.max_relax_steps:
            self.advance(inp.relax_check_every)
            m = sim.measure()
            self.prep.append([_prep_row(sim, m, 1, side, d["volume_spheres"])])
            self.prep_rows += 1
            # near jamming, rattlers (no force on them) keep their speed: only the jammed grains count
            e_kin, e_el = _jammed_energies(sim) if pressure_mode else _energies(m)[:2]
            if e_el > 0.0 and e_kin <= inp.relax_tol * e_el:
                converged = True
                d["relaxation_exit"] = "E_kin"
                break
            if pressure_mode:  # the window travels in checkpoints, so a resumed relaxation repeats
                window = d.setdefault("relax_window", [])
                window.append([_wall_stress_state(m, np.full(3, side), 0.0)[1], float(m["Z_no_rattlers"])])
                del window[:-records]
                # the kinetic energy of all grains, rattlers too: it reaches the network once the
                # shear switches the damping off
                if _energies(m)[0] <= 1000.0 * inp.relax_tol * e_el and settled(window, RELAX_DRIFT, None, records):
                    converged = True
                    d["relaxation_exit"] = "still"
                    break
            self.checkpoint("relax")
        d.pop("relax_window", None)
        d["relaxation_steps"] = int(sim.step - start)
        d["relaxation_converged"] = converged
        d["relaxation_criterion"] = (f"E_kin{'(jammed grains)' if pressure_mode else ''} <= {inp.relax_tol:g} E_el, "
                                     f"checked every {inp.relax_check_every} steps, at most {inp.max_relax_steps} steps")
        if pressure_mode:
            d["relaxation_criterion"] += (
                f"; or still: E_kin(all grains) <= {1000 * inp.relax_tol:g} E_el and over {records} checks the two "
                f"half-windows' mean P within {RELAX_DRIFT:g} of the window's mean and their mean Z without rattlers "
                f"within {SETTLE_DZ:g}")
        m = sim.measure()
        _, P = _wall_stress_state(m, np.full(3, side), 0.0)
        if not P > 0.0 and pressure_mode and d["servo_rounds"] < MAX_SERVO_ROUNDS:
            # the servo stopped on a pressure the packing could not hold (it unjammed while relaxing):
            # another round, as for any relaxed pressure off the target
            self.checkpoint("servo", force=True)
            self.again = True
            return
        if not P > 0.0:
            raise ValueError(
                f"phi = {d['phi']:.4f}: the relaxed packing carries no pressure (below jamming, phi_c ~ 0.595); use a larger phi"
            )
        d["P_relaxed"] = P
        d["n_rattlers"] = int(m["n_rattlers"])
        d["rattler_rule"] = _rattler_rule()  # the rule of n_rattlers and Z_no_rattlers_relaxed (prepared.npz keeps it)
        d["Z_relaxed"] = float(m["Z"])
        d["Z_no_rattlers_relaxed"] = float(m["Z_no_rattlers"])
        e_kin, e_el, *_ = _energies(m)
        d["relaxed_E_kin_over_E_el"] = e_kin / e_el
        if pressure_mode:
            d["relaxed_jammed_E_kin_over_E_el"] = float(np.divide(*_jammed_energies(sim)))
            d["P_prepared"] = P
            miss = abs(P - inp.pressure) / inp.pressure
            if miss > PRESSURE_TOLERANCE:
                if d["servo_rounds"] >= MAX_SERVO_ROUNDS:
                    raise ValueError(
                        f"pressure = {inp.pressure:g} Pa: after {d['servo_rounds']} servo rounds the relaxed packing is at "
                        f"{P:.4g} Pa ({miss:.1%} off, tolerance {PRESSURE_TOLERANCE:.0%}); try a smaller --servo-tol")
                self.checkpoint("servo", force=True)
                self.again = True
                return
            self.again = False
            d["gravity_stress_ratio"] = _gravity_ratio(d, inp, P)
        # packing.csv: the relaxed grains, for other codes (and --packing) to start from
        x, r = sim.x, sim.r
        write_packing(self.folder / "packing.csv", x, r, d["box_lo"], d["box_hi"])
        # prepared.npz: the whole relaxed state (velocities, contact history), so that other runs can
        # shear these very grains (packing = ".../prepared.npz"); packing.csv loses the springs
        import json

        sim.save_checkpoint(self.folder / "prepared.npz", extra={"prepared": json.dumps(d)}, overwrite=True)
        self._plan_shear(P)
        if pressure_mode and inp.noise_cycle:
            self.checkpoint("hold", force=True)
        else:
            self._start_shear()
            self.checkpoint("shear", force=True)

    def _plan_shear(self, P: float) -> None:
        d, inp, sim = self.derived, self.inputs, self.sim
        theta_m = float(np.arctan(inp.gamma_m))
        if _time_step_rule(inp) == "contact":  # from the relaxed contacts, fixed for the whole shear
            dt = sim.contact_time_step(inp.contact_dt_factor)
            if np.isfinite(dt):
                sim.set_time_step(dt)
            d.update(dt=sim.dt, dt_rayleigh=time_step(d["r_min"], inp.E, inp.nu, inp.rho, inp.dt_factor))
            d["dt_over_rayleigh"] = sim.dt / d["dt_rayleigh"]
        omega = inp.omega or measure.omega_from_inertial_number(inp.inertial_number, P, inp.rho, d["r_mean"], theta_m)
        transits = min_period_transits(inp)
        if transits > 0.0 and inp.omega is None:
            t_wave = _shear_wave_transit(d, inp, P)
            d.update(shear_wave_transit_s=t_wave, min_period_transits=transits)
            if 2.0 * np.pi / omega < transits * t_wave:
                omega = 2.0 * np.pi / (transits * t_wave)
                d["omega_rule"] = f"quasi-static: period = {transits:g} shear-wave transits of the box (EMT G_inf)"
            else:
                d["omega_rule"] = "inertial number"
        # an integer number of steps per sample and per cycle, so the cycles tile the samples exactly
        every = max(1, int(np.ceil(2.0 * np.pi / (omega * d["dt"]) / inp.samples_per_cycle)))
        steps = every * inp.samples_per_cycle
        omega = 2.0 * np.pi / (steps * d["dt"])
        d["shear_control"] = inp.shear_control
        if inp.shear_control == "pressure":
            phi = float(d.get("phi_achieved", d["phi"]))
            d.update(shear_servo_law=SHEAR_SERVO_LAW,
                     shear_servo_K=_servo_scales(inp, phi, P, float(d["box_hi"][1] - d["box_lo"][1]))[0])
        d.update(theta_m=theta_m, omega=omega, sample_every=every, steps_per_cycle=steps,
                 inertial_number=theta_m * omega * d["r_mean"] / np.sqrt(P / inp.rho), volume=float(np.prod(
                     np.asarray(d["box_hi"]) - np.asarray(d["box_lo"]))))
        self.log(f"shear: P after relaxation {P / 1e6:.4g} MPa, omega {omega:.4g} rad/s, I {d['inertial_number']:.3g}, "
                 f"dt {d['dt']:.3g} s, {steps} steps per cycle, {inp.cycles * steps} steps to go")

    def _start_shear(self) -> None:
        d, inp, sim = self.derived, self.inputs, self.sim
        d.update(shear_t0=float(sim.t), shear_start_step=int(sim.step))
        _apply_phase_settings(sim, inp, "shear")
        _set_shear(sim, d["theta_m"], d["omega"])
        self.ts.append([_shear_row(sim, sim.measure(), d)])
        self.rows = 1
        self.bar.total = self._total_steps()

    def hold(self) -> None:
        """One unsheared cycle at the shear's settings (walls fixed, no damping), sampled as the
        shear will be: its tau at the drive frequency is the noise floor of the loop metrics."""
        d, sim, inp = self.derived, self.sim, self.inputs
        sides = np.asarray(d["box_hi"]) - np.asarray(d["box_lo"])
        V = float(np.prod(sides))
        _apply_phase_settings(sim, inp, "shear")
        tau, P = [], []
        for _ in range(inp.samples_per_cycle):
            if self.stopping():  # the checkpoint at the hold's start stands: a resume repeats it whole
                self.bar.close()
                raise Interrupted(self.folder, sim.step, "hold")
            self.advance(d["sample_every"])
            mz = sim.wall_moment[0, 2] + sim.wall_moment[1, 2]
            tau.append(float(measure.tau_from_moments(mz, 0.0, V)))
            P.append(_wall_stress_state({"wall_force": sim.wall_force}, sides, 0.0)[1])
        d["noise"] = measure.noise_floor(np.array(tau), np.array(P), inp.gamma_m)

    def shear(self) -> None:
        d, sim, inp = self.derived, self.sim, self.inputs
        total_rows = inp.cycles * inp.samples_per_cycle + 1
        block = max(1, inp.samples_per_cycle // 20)
        progress = self.run["progress"]
        buffer = []
        t_start = time.perf_counter()
        engine_s = 0.0
        while self.rows + len(buffer) < total_rows:
            engine_s += self._advance_servoed(d["sample_every"]) if inp.shear_control == "pressure" \
                else self.advance(d["sample_every"])
            buffer.append(_shear_row(sim, sim.measure(), d))
            done_rows = self.rows + len(buffer)
            if inp.snapshots and (done_rows - 1) % inp.snapshots == 0:
                _snapshot(sim, self.folder)
            if len(buffer) >= block or done_rows == total_rows:
                self.ts.append(buffer)
                self.rows += len(buffer)
                buffer = []
                self.bar.set_postfix_str(f"cycle {(self.rows - 1) / inp.samples_per_cycle:.2f}/{inp.cycles}")
                now = time.perf_counter()
                progress["shear_wall_s"] = progress.get("shear_wall_s", 0.0) + now - t_start
                progress["shear_engine_s"] = progress.get("shear_engine_s", 0.0) + engine_s
                t_start, engine_s = now, 0.0
                self.checkpoint("shear", force=self.rows == total_rows)
        self.bar.close()

    def save_sheared(self) -> None:
        """sheared.npz: the grains after the last cycle, in prepared.npz's format (the walls stopped
        at theta = 0, the y walls where the shear's servo left them, P the mean wall stress there),
        so that another run shears these very grains again (``packing = ".../sheared.npz"``): an
        amplitude sequence on one packing, which tests a law's memory of its largest amplitude.
        ``shear_history`` lists the amplitudes the grains have been sheared at, oldest first."""
        import json

        sim, d, inp = self.sim, self.derived, self.inputs
        for k in range(sim.wpoint.shape[0]):
            sim.set_wall_motion(k)
        points, _, _ = sim.wall_planes()
        lo, hi = np.array(d["box_lo"], dtype=float), np.array(d["box_hi"], dtype=float)
        lo[1], hi[1] = points[2, 1], points[3, 1]
        P = float(_wall_stress_state({"wall_force": sim.wall_force}, hi - lo, 0.0)[1])
        state = {k: d[k] for k in _PREPARED_KEYS if k in d}
        state.update(box_lo=lo.tolist(), box_hi=hi.tolist(), P_relaxed=P, P_prepared=P,
                     shear_history=[*d.get("shear_history", []), {"gamma_m": inp.gamma_m, "cycles": inp.cycles}])
        sim.save_checkpoint(self.folder / "sheared.npz", extra={"prepared": json.dumps(state)}, overwrite=True)

    def _advance_servoed(self, n: int) -> float:
        """``n`` steps in chunks of T_c, each followed by the y walls' update of
        :data:`SHEAR_SERVO_LAW`; returns the engine seconds."""
        d, sim, inp = self.derived, self.sim, self.inputs
        t_c = 2.0 * np.pi / d["omega"] / SHEAR_SERVO_RESPONSE
        # updates every T_c whatever the sampling (a gain of K_packing / K_EMT < 1 per update)
        updates = max(1, round(SHEAR_SERVO_RESPONSE / inp.samples_per_cycle))
        engine_s, done = 0.0, 0
        for k in range(updates):
            chunk = (n * (k + 1)) // updates - done
            if chunk == 0:
                continue
            engine_s += self.advance(chunk)
            done += chunk
            theta = _shear_theta(sim.step - d["shear_start_step"], d)
            sides = _shear_sides(sim, d)
            _, P = _wall_stress_state({"wall_force": sim.wall_force}, sides, theta)
            H = float(sides[1])
            cap = 0.5 * d["theta_m"] * d["omega"] * H
            v = float(np.clip((inp.pressure - P) * H / (2.0 * d["shear_servo_K"] * t_c), -cap, cap))
            sim.set_wall_velocities([[0.0, v, 0.0], [0.0, -v, 0.0]], walls=[2, 3])
        return engine_s

    def finish(self) -> None:
        """Metrics and checks from timeseries.csv; run.json completed."""
        d, inp, run = self.derived, self.inputs, self.run
        ts = read_csv_columns(self.folder / "timeseries.csv")
        skip = min(inp.skip_cycles, max(inp.cycles - 1, 0))
        metrics = measure.shear_metrics(ts, inp.samples_per_cycle, skip_cycles=skip) if inp.cycles > skip else None
        all_cycles = measure.loop_metrics_window(ts["gamma"], ts["tau"], measure.cycle_windows(len(ts["t"]), inp.samples_per_cycle))
        checks = measure.shear_checks(ts, d["volume"], d["theta_m"], d["omega"])
        if d.get("shear_control") == "pressure" and metrics is not None:
            a = min(skip, inp.cycles - 1) * inp.samples_per_cycle
            dev = ts["P"][a:] / inp.pressure - 1.0
            checks["P_servo_rms"] = float(np.sqrt(np.mean(dev ** 2)))
            checks["P_servo_max"] = float(np.max(np.abs(dev)))
            checks["volume_change"] = float(ts["volume"][-1] / ts["volume"][0] - 1.0)
        checks.update({f"periodicity_{k}": v for k, v in measure.periodicity(all_cycles).items()})
        checks["relaxation_converged"] = d.get("relaxation_converged")
        progress = run["progress"]
        steps = inp.cycles * d["steps_per_cycle"]
        engine_s = progress.get("shear_engine_s", 0.0)
        warnings = run.setdefault("warnings", [])
        if "noise" in d and metrics is not None:
            noise = d["noise"]
            metrics["eta_noise_floor"] = noise["tau_drive"] / metrics["tau_m"] if metrics["tau_m"] else None
            metrics["e_diss_noise_floor"] = noise["e_diss_floor"]
            checks["eta_over_noise"] = metrics["eta"] / metrics["eta_noise_floor"] if metrics["eta_noise_floor"] else None
            if checks["eta_over_noise"] is not None and checks["eta_over_noise"] < NOISE_MARGIN:
                warnings.append(
                    f"gamma_m = {inp.gamma_m:g}: eta = {metrics['eta']:.3g} is within {NOISE_MARGIN:g}x of its noise floor "
                    f"{metrics['eta_noise_floor']:.2g} (tau noise at the drive frequency / tau_m, measured on an unsheared "
                    "cycle): the loss factor is not resolved")
        if inp.pressure is not None and metrics is not None:
            drift = metrics["P_mean"] / d["P_prepared"] - 1.0
            checks["P_mean_vs_prepared"] = drift
            if abs(drift) > SHEAR_DRIFT_WARN:
                warnings.append(
                    f"pressure = {inp.pressure:g} Pa: the mean stress moved by {drift:+.0%} during the "
                    f"{'constant-volume ' if inp.shear_control == 'volume' else ''}shear (P_mean = "
                    f"{metrics['P_mean']:.4g} Pa): the loop belongs to P_mean, not to the target "
                    + ("(a loose packing contracts, a dense one dilates; --shear-control pressure holds P)"
                       if inp.shear_control == "volume" else "(the y walls' servo could not follow the dilatancy)"))
        if checks.get("P_servo_rms") is not None and checks["P_servo_rms"] > SHEAR_SERVO_WARN:
            warnings.append(
                f"shear_control = 'pressure': the y walls' servo held the mean stress only within "
                f"{checks['P_servo_rms']:.1%} rms (max {checks['P_servo_max']:.0%}) of {inp.pressure:g} Pa, more than "
                f"{SHEAR_SERVO_WARN:.0%}: the loop is not at one pressure (a longer period, --min-period-transits, helps)")
        if d.get("relaxation_converged") is False:
            warnings.append(
                f"relax_tol = {inp.relax_tol:g}: the relaxation did not meet its criterion within max_relax_steps = "
                f"{inp.max_relax_steps} (E_kin / E_el = {d.get('relaxed_E_kin_over_E_el', float('nan')):.2g}): the shear "
                "started from a packing still moving")
        if d.get("gravity_stress_ratio", 0.0) > GRAVITY_WARN:
            warnings.append(
                f"pressure = {inp.pressure:g} Pa: the neglected weight of the grains, phi rho g L = "
                f"{d['gravity_stress_ratio']:.1%} of P, exceeds {GRAVITY_WARN:.0%}")
        run["metrics"] = metrics
        run["checks"] = checks
        run["performance"] = {
            "steps": int(steps),
            "wall_s": progress.get("shear_wall_s", 0.0),
            "engine_s": engine_s,
            "particle_steps_per_s": steps * d["n_particles"] / engine_s if engine_s > 0 else None,
            "total_steps": int(self.sim.step),
        }
        run["status"] = "done"
        progress["phase"] = "done"
        write_json_atomic(self.folder / "run.json", run)
        self.result = ShearResult(folder=self.folder, run=run, timeseries=ts)

    def drive(self, phase: str) -> ShearResult:
        """Run from ``phase`` to the end."""
        if phase == "prepared":  # a relaxed state loaded from prepared.npz: straight to the shear
            self._plan_shear(self.derived["P_relaxed"])
            if self.inputs.pressure is not None and self.inputs.noise_cycle:
                self.checkpoint("hold", force=True)
                phase = "hold"
            else:
                self._start_shear()
                self.checkpoint("shear", force=True)
                phase = "shear"
        if self.inputs.pressure is not None:
            if phase == "compress":
                _apply_phase_settings(self.sim, self.inputs, "compress")
                if self.derived["compression_steps"]:
                    self.compress()
                phase = "servo"
            while phase in ("servo", "relax"):
                if phase == "servo":
                    _apply_phase_settings(self.sim, self.inputs, "compress")
                    self.servo()
                _apply_phase_settings(self.sim, self.inputs, "relax")
                self.relax()
                phase = "servo" if self.again else ("hold" if self.inputs.noise_cycle else "shear")
            if phase == "hold":
                self.hold()
                self._start_shear()
                phase = "shear"
                self.checkpoint("shear", force=True)
        if phase == "compress":
            _apply_phase_settings(self.sim, self.inputs, "compress")
            self.compress()
            phase = "relax"
        if phase == "relax":
            _apply_phase_settings(self.sim, self.inputs, "relax")
            self.relax()
            phase = "shear"
        if phase == "shear":
            _apply_phase_settings(self.sim, self.inputs, "shear")
            self.shear()
            self.save_sheared()
        self.bar.close()
        self.finish()
        return self.result


#: Fraction of the grains that must belong to the contact network (not rattlers) before the
#: rattlers' kinetic energy is left out of the equilibrium criteria.
JAMMED_FRACTION = 0.5
#: |P_mean / P_prepared - 1| of a pressure-controlled run's shear above which run.json warns.
SHEAR_DRIFT_WARN = 0.10
#: A loss factor closer than this factor to its measured noise floor is flagged in run.json warnings.
NOISE_MARGIN = 10.0


def _box_sides(sim) -> np.ndarray:
    """Current box sides (3,) from the wall planes (m)."""
    points, _, _ = sim.wall_planes()
    return points[1::2, :].diagonal() - points[0::2, :].diagonal()


def _jammed_energies(sim) -> tuple[float, float]:
    """(E_kin of the jammed grains, E_el) in J: rattlers (:data:`dem.simulation.RATTLER_RULE`, at the
    current friction) carry no force, so local damping
    cannot stop them and their kinetic energy says nothing about the network's equilibrium.
    Until most grains (> JAMMED_FRACTION) belong to the network, a loose gas of grains, all of
    them count, so that a few collisions with the walls never pass for a jammed packing."""
    from dem.simulation import jammed_mask, rattler_min_contacts

    i, j, _, nwall = sim.contacts()
    alive = jammed_mask(i, j, nwall, sim.n, rattler_min_contacts(sim.material.mu))
    if alive.sum() <= JAMMED_FRACTION * sim.n:
        alive[:] = True
    e_kin = 0.5 * float(np.sum(sim.m[alive, None] * sim.v[alive] ** 2) + np.sum(sim.I[alive, None] * sim.w[alive] ** 2))
    m = sim.measure()
    return e_kin, float(m["elastic_normal"] + m["elastic_tangential"])


def settled(window, tol: float, target: float | None, records: int) -> bool:
    """Whether a pressure has settled over ``window``, a list of (P, Z_no_rattlers[, E_kin / E_el])
    records oldest first (:data:`SETTLE_TRANSITS`): at least ``records`` records, the mean P of the
    window's two halves within tol P_ref of each other (no drift) and their mean Z within SETTLE_DZ
    (the network no longer rearranges); with a ``target`` (Pa, the servo's) also |mean P - target|
    <= tol target and P_ref = target, else P_ref = the window's mean P (a relaxation at fixed walls);
    records with a third column (the servo's: the jammed grains' kinetic over elastic energy) also
    need its window mean <= SETTLE_EKIN (the frictionless network has stopped creeping).

    >>> settled([[30e3, 5.0], [30.1e3, 5.02], [29.9e3, 5.0], [30e3, 5.01]], 0.01, 30e3, 4)
    True
    >>> settled([[29e3, 5.0], [29.5e3, 5.0], [30.5e3, 5.0], [31e3, 5.0]], 0.01, 30e3, 4)  # drifts 6 %
    False
    >>> settled([[30e3, 5.0, 0.1], [30.1e3, 5.02, 0.1], [29.9e3, 5.0, 0.1], [30e3, 5.01, 0.1]], 0.01, 30e3, 4)
    False
    """
    if len(window) < max(records, 2):
        return False
    w = np.asarray(window, dtype=float)
    first, second = w[:len(w) // 2], w[len(w) - len(w) // 2:]
    mean = float(w[:, 0].mean())
    ref = target if target is not None else mean
    if not ref > 0.0 or (target is not None and abs(mean - target) > tol * target):
        return False
    if w.shape[1] > 2 and not float(w[:, 2].mean()) <= SETTLE_EKIN:
        return False
    return bool(abs(second[:, 0].mean() - first[:, 0].mean()) <= tol * ref
                and abs(second[:, 1].mean() - first[:, 1].mean()) <= SETTLE_DZ)


def _settle_records(t_w: float, record_time: float, minimum: int) -> int:
    """Records of a settling window: SETTLE_TRANSITS transits t_w at one record per record_time (s)."""
    return max(int(minimum), int(np.ceil(SETTLE_TRANSITS * t_w / record_time)))


def _rattler_rule() -> str:
    """:data:`dem.simulation.RATTLER_RULE`, recorded in run.json (conventions; derived.rattler_rule)."""
    from dem.simulation import RATTLER_RULE

    return RATTLER_RULE


def _z_no_rattlers(sim) -> float:
    """Z of the contact network without rattlers (:data:`dem.simulation.RATTLER_RULE` at the current
    friction; the servo's compaction is frictionless by default, so there < 4 contacts)."""
    from dem.simulation import _z_without_rattlers, rattler_min_contacts

    i, j, _, nwall = sim.contacts()
    return float(_z_without_rattlers(i, j, nwall, sim.n, rattler_min_contacts(sim.material.mu))[0])


def _servo_scales(inp: ShearInputs, phi: float, P: float, side: float) -> tuple[float, float]:
    """(K, t_w): effective-medium bulk modulus (Pa) of the packing at P (Z = 6) and the time a
    compression wave takes across the box, side / sqrt(K / (phi rho)) (s)."""
    from constitutive.emt import K_EMT, contact_stiffnesses

    K = float(K_EMT(P, contact_stiffnesses(inp.E, inp.nu)[0], phi, 6.0))
    return K, side / np.sqrt(K / (phi * inp.rho))


def _gravity_ratio(d: dict, inp: ShearInputs, P: float) -> float:
    """The grains' weight per area over the box height, phi rho_p g L, relative to P (neglected)."""
    height = float(d["box_hi"][2] - d["box_lo"][2])
    return float(d["phi_achieved"] * inp.rho * GRAVITY * height / P)


def _shear_wave_transit(d: dict, inp: ShearInputs, P: float) -> float:
    """L / c_s (s) of the relaxed packing (:func:`shear_wave_transit` at its P, phi and Z without rattlers)."""
    phi = float(d.get("phi_achieved", d["phi"]))
    Z = float(d.get("Z_no_rattlers_relaxed", 6.0))
    return shear_wave_transit(inp, P, phi, Z, float(d["box_hi"][0] - d["box_lo"][0]))


def shear_wave_transit(inp: ShearInputs, P: float, phi: float, Z: float, side: float) -> float:
    """L / c_s (s): shear-wave transit of a box of side L (m), c_s = sqrt(G_inf / (phi rho)) with the
    effective-medium G_inf(P, phi, max(Z, 4)) of the grains."""
    from constitutive.emt import Ginf_EMT, contact_stiffnesses

    k_n, k_t = contact_stiffnesses(inp.E, inp.nu)
    G = float(Ginf_EMT(P, k_n, k_t, phi, max(Z, 4.0)))
    return float(side) / np.sqrt(G / (phi * inp.rho))


def min_period_transits(inp: ShearInputs) -> float:
    """The shear period's least number of shear-wave transits (inputs, else 200 under pressure control)."""
    if inp.min_period_transits is not None:
        return float(inp.min_period_transits)
    return 200.0 if inp.pressure is not None else 0.0


def _snapshot(sim, folder: Path) -> None:
    """Append a VTK snapshot to snapshots/series.pvd (the engine's SnapshotSeries, kill-safe index)."""
    _engine().SnapshotSeries(folder / "snapshots").write(sim)


def _version() -> str:
    """Package version, plus the git commit of the source tree when run from a checkout
    (``+dirty`` when it has uncommitted changes), so every run says which code produced it."""
    import subprocess

    try:
        from importlib.metadata import version

        text = version("beamdamp")
    except Exception:  # not installed: running from a source tree
        text = "unknown"
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                                timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "."], cwd=here, capture_output=True, text=True,
                               timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return text
    return f"{text} ({commit}{'+dirty' if dirty else ''})" if commit else text


def run_shear(inputs: ShearInputs, folder, force: bool = False, progress: bool = True, log=None,
              checkpoint_every_s: float = 30.0, stop=None) -> ShearResult:
    """Run the whole protocol (module docstring) into the run folder ``folder``; return its results.

    Refuses an existing non-empty folder unless ``force`` (FileExistsError) and a run estimated
    longer than ``inputs.max_hours`` unless ``inputs.yes`` (ValueError). ``log``: callable for the
    one-line estimate and phase messages (e.g. ``print``). Checkpoints at least every
    ``checkpoint_every_s`` seconds of wall time and at each phase end. ``stop``: an object with
    ``is_set()`` (a threading.Event set by a signal handler): once set, the run checkpoints at the
    next consistent point and raises :class:`Interrupted`.
    """
    inputs.validate()
    log = log or (lambda *a, **k: None)
    prepared = None
    if inputs.packing is not None and str(inputs.packing).endswith(".npz"):
        prepared = _load_prepared(inputs)
        estimate = estimate_cost(inputs, prepared[1]["r_min"], prepared[1]["r_mean"], prepared[0].n,
                                 float(prepared[1]["box_hi"][0] - prepared[1]["box_lo"][0]), P=prepared[1]["P_relaxed"])
        estimate.update(compression_steps=0, relaxation_steps_guess=0)  # the grains come prepared
    elif inputs.packing is not None:
        x, r, lo, hi = read_packing(inputs.packing)
        estimate = estimate_cost(inputs, float(r.min()), float(r.mean()), r.size, float(hi[0] - lo[0]))
    else:
        # the estimate (and a refusal) comes before the cloud, whose generation grows with N: from the
        # radius distribution, r in radius (1 +- dr): r_min bound, mean r^3 = radius^3 (1 + dr^2)
        dr = inputs.polydispersity
        side = (inputs.n * 4.0 / 3.0 * np.pi * inputs.radius**3 * (1.0 + dr * dr) / inputs.phi_initial) ** (1.0 / 3.0)
        estimate = estimate_cost(inputs, inputs.radius * (1.0 - dr), inputs.radius, inputs.n, side)
    log(f"estimate: {estimate['total_steps']:.3g} steps ({estimate['compression_steps']} compression, "
        + (f"{estimate['servo_settle_steps_guess']} servo settling, " if estimate["servo_settle_steps_guess"] else "") +
        f"{estimate['steps_per_cycle']} per cycle at P ~ {estimate['P_assumed'] / 1e6:.3g} MPa), "
        f"~{estimate['wall_s'] / 60:.1f} min at {estimate['particle_steps_per_s_assumed']:.2g} particle-steps/s "
        f"and {ASSUMED_STEP_OVERHEAD_S * 1e3:.2g} ms per step (one core)")
    check_cost(estimate, inputs)
    if inputs.packing is None:
        x, r, lo, hi = generate_cloud(inputs.n, inputs.radius, inputs.polydispersity, inputs.phi_initial, inputs.seed)
    derived = _plan_preparation(inputs, r, lo, hi) if prepared is None else prepared[1]
    folder = create_run_folder(folder, force=force)
    run = {
        "format": RUN_FORMAT,
        "status": "running",
        "version": _version(),
        "inputs": dataclasses.asdict(inputs),
        "derived": derived,
        "estimate": estimate,
        "columns": measure.TIMESERIES_UNITS,
        "conventions": {
            "tau": "work-conjugate: V tau dgamma = (M_+ + M_-).z dtheta, = sigma_xy (Love-Weber)",
            "tau_paper": "the paper's printed 2 (M_+ + M_-).z / V (= 2 tau / cos^2 theta)",
            "stress_sign": "compression positive",
            "walls": "x walls rotate by -theta about z through their face centres, gamma = tan theta",
            "rattlers": _rattler_rule(),
        },
        "progress": {"phase": "prepared" if prepared is not None else
                     "relax" if inputs.packing and inputs.pressure is None else "compress"},
        "warnings": [],
        "metrics": None,
        "checks": None,
        "performance": None,
    }
    write_json_atomic(folder / "run.json", run)
    if prepared is not None:
        sim = prepared[0]
    else:
        sim = _make_simulation(x, r, lo, hi, inputs, mu=inputs.mu, damping=inputs.preparation_damping)
    driver = _Driver(sim, run, folder, inputs, 0, 0, progress, log, checkpoint_every_s, stop)
    return driver.drive(run["progress"]["phase"])


def resume_shear(folder, progress: bool = True, log=None,
                 checkpoint_every_s: float = 30.0, stop=None) -> ShearResult:
    """Continue an interrupted run from its checkpoint.npz; a finished run is returned as it is.

    Rows written after the checkpoint are dropped and recomputed, so the result is identical to an
    uninterrupted run. The folder is checked first (a damaged checkpoint, or CSV files holding fewer
    rows than the checkpoint counts, is refused with a ValueError naming the file) so that nothing
    runs on a folder that cannot be completed.
    """
    import json

    folder = Path(folder)
    run = read_run(folder)
    inputs = ShearInputs(**run["inputs"])
    if run.get("status") == "done":
        return ShearResult(folder=folder, run=run, timeseries=read_csv_columns(folder / "timeseries.csv"))
    checkpoint = folder / "checkpoint.npz"
    if not checkpoint.exists():
        # killed before the first checkpoint: nothing worth keeping, start again from the inputs
        return run_shear(inputs, folder, force=True, progress=progress, log=log, checkpoint_every_s=checkpoint_every_s)
    try:
        sim = _engine().Simulation.load_checkpoint(checkpoint, parallel=inputs.parallel)
        state = json.loads(str(sim.extra["protocol"]))
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as error:
        raise ValueError(f"{checkpoint}: damaged checkpoint ({type(error).__name__}: {error}); "
                         "start the run again into a new folder") from None
    for name, rows in (("timeseries.csv", state["rows"]), ("preparation.csv", state["prep_rows"])):
        have = _csv_rows(folder / name)
        if rows and have < rows:
            raise ValueError(f"{folder / name}: holds {have} of the {rows} rows the checkpoint counts (deleted or "
                             "truncated); the run cannot be resumed, start it again into a new folder")
    run["derived"] = state["derived"]
    run["progress"].update(shear_wall_s=state["shear_wall_s"], shear_engine_s=state["shear_engine_s"])
    if (folder / "timeseries.csv").exists():
        truncate_csv_rows(folder / "timeseries.csv", state["rows"])
    truncate_csv_rows(folder / "preparation.csv", state["prep_rows"])
    driver = _Driver(sim, run, folder, inputs, state["rows"], state["prep_rows"], progress, log, checkpoint_every_s,
                     stop)
    return driver.drive(state["phase"])


#: What a run sheared from another run's prepared.npz keeps of that run's derived values.
_PREPARED_KEYS = ("r_min", "r_mean", "n_particles", "volume_spheres", "box_lo", "box_hi", "phi", "phi_achieved",
                  "pressure_target", "servo_law", "servo_tol", "pressure_tolerance", "servo_rounds", "servo_steps",
                  "servo_strain_rate", "compression_steps", "relaxation_steps", "relaxation_converged",
                  "relaxation_criterion", "P_relaxed", "P_prepared", "n_rattlers", "rattler_rule", "Z_relaxed", "Z_no_rattlers_relaxed",
                  "relaxed_E_kin_over_E_el", "relaxed_jammed_E_kin_over_E_el", "gravity_stress_ratio", "dt",
                  "servo_exit", "relaxation_exit",
                  "dt_rayleigh", "time_step_rule", "dt_reductions", "shear_history")


def _load_prepared(inputs: ShearInputs):
    """(Simulation, derived) from another run's prepared.npz: the relaxed grains with their velocities
    and contact history. The grains' material and contact conventions must be this run's (refused
    naming the first that differs): the state belongs to them."""
    import json

    path = Path(inputs.packing)
    if not path.is_file():
        raise FileNotFoundError(2, "packing: no such prepared state", str(path))
    try:
        sim = _engine().Simulation.load_checkpoint(path, parallel=inputs.parallel)
        source = json.loads(str(sim.extra["prepared"]))
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as error:
        raise ValueError(f"packing: {path} is not a prepared.npz of beamdamp dem shear ({type(error).__name__})") from None
    mat = sim.material
    for name, have in (("E", mat.E), ("nu", mat.nu), ("rho", mat.rho)):
        if have != getattr(inputs, name):
            raise ValueError(f"{name}: the prepared state {path} has {name} = {have:g}, this run {getattr(inputs, name):g}")
    if getattr(sim, "conventions", "default") != inputs.contact_conventions:
        raise ValueError(f"contact_conventions: the prepared state {path} uses {sim.conventions!r}")
    derived = {k: source[k] for k in _PREPARED_KEYS if k in source}
    derived["prepared_from"] = str(path.resolve())
    if inputs.pressure is not None:
        P = derived.setdefault("P_prepared", derived["P_relaxed"])
        if abs(P / inputs.pressure - 1.0) > PRESSURE_TOLERANCE:
            raise ValueError(f"pressure: the prepared state {path} is at {P:.4g} Pa, more than "
                             f"{PRESSURE_TOLERANCE:.0%} off {inputs.pressure:g} Pa")
    return sim, derived


def _csv_rows(path: Path) -> int:
    """Data rows of a CSV file with one header line (0 when the file is missing)."""
    if not path.exists():
        return 0
    with open(path, "rb") as f:
        return max(sum(1 for line in f if line.strip()) - 1, 0)
