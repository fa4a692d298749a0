"""Macroscopic measurements of the sheared box (paper Sec. 2) and the end-of-run metrics.

Conventions (docs/design.md, SI units, compression-positive stresses):

- The box is [lo, hi] at rest; the two x-normal walls rotate about the z axis through their centre
  lines by -theta (normal of the +x wall, pointing out of the box, (cos theta, -sin theta, 0)), so
  that points of the x walls lie on x = x_wall + (y - y_c) tan theta and gamma = tan theta
  (u_x = gamma y: simple shear in the xy plane). The volume V = L_x L_y L_z stays constant.
- ``tau`` is the work-conjugate shear stress: the power the rotating walls put into the grains is
  V tau d(gamma)/dt = sum_walls (M_wall . z) d(theta)/dt, with M_wall the moment about the wall's
  pivot of the forces the grains exert on it, hence tau = (M_+ + M_-) . z cos^2(theta) / V.
  It equals sigma_xy of the Love-Weber tensor in equilibrium, and V * integral(tau dgamma) is the
  work of the walls.
- ``tau_paper`` is the paper's printed formula 2 (M_+ + M_-) . z / V (its sign flipped to follow the
  rotation sense used here): twice ``tau`` at small theta. The paper's quoted stresses, energies and
  mu_D are in this convention; eta is not affected.
- sigma_ii = -(F_+i . n_+i + F_-i . n_-i) / (2 S_i) from the forces F the grains exert on the walls
  (n: normals into the box, S_i: the wall's area inside the box); P = (sigma_xx + sigma_yy + sigma_zz)/3.
"""

from __future__ import annotations

import numpy as np

#: Columns of timeseries.csv (one row per shear sample) and their units (stored in run.json).
TIMESERIES_UNITS = {
    "t": "s",  # time since the start of the shear
    "step": "1",
    "theta": "rad",
    "gamma": "1",
    "tau": "Pa",
    "tau_paper": "Pa",
    "tau_love_weber": "Pa",
    "sigma_xx": "Pa",
    "sigma_yy": "Pa",
    "sigma_zz": "Pa",
    "P": "Pa",
    "P_love_weber": "Pa",
    "Z": "1",
    "Z_no_rattlers": "1",
    "n_contacts": "1",
    "sliding_fraction": "1",
    "E_kin": "J",
    "E_el": "J",
    "D_friction": "J",
    "D_damping": "J",
    "W_walls": "J",
    "D_incremental": "J",  # work into Yade's incremental shear spring beyond its sliding loss (0 by default)
    "volume": "m^3",  # box volume: constant under volume control, the y walls' servo moves it under pressure control
}
TIMESERIES_COLUMNS = list(TIMESERIES_UNITS)

#: Columns of preparation.csv (compression and relaxation samples).
PREPARATION_COLUMNS = ["step", "phase", "phi", "P", "E_kin", "E_el", "Z"]

#: Fit of the paper's pressure-packing relation P / k_n = A (phi - phi_c)^(3/2), k_n = 2E/(1 - nu^2),
#: through its steel runs (phi 0.70: 929 MPa; gives 261 MPa at phi 0.64 against the paper's 257).
#: Used only to estimate the cost of a run before the packing exists.
PHI_C = 0.595
PRESSURE_SCALING_A = 929e6 / (2 * 210e9 / (1 - 0.27**2)) / (0.70 - PHI_C) ** 1.5


def p_wave_modulus(E: float, nu: float) -> float:
    """M_p = E (1 - nu) / ((1 + nu)(1 - 2 nu)) (Pa), the P-wave modulus of the grains' material."""
    return E * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu))


def time_step(r_min: float, E: float, nu: float, rho: float, dt_factor: float) -> float:
    """The paper's time step dt = c_dt r_min / sqrt(M_p / rho) (s): c_dt = dt_factor times the
    P-wave transit time across the smallest grain radius r_min (m); E (Pa), nu, rho (kg/m^3).
    Stable up to c_dt = :func:`dem.rayleigh_dt_factor` (nu).

    >>> round(time_step(1e-3, 210e9, 0.27, 7850.0, 1.0) * 1e9)  # steel, r = 1 mm: 173 ns
    173
    """
    return dt_factor * r_min / np.sqrt(p_wave_modulus(E, nu) / rho)


def two_body_time_step(k_n, k_t, inv_m, factor: float) -> float:
    """dt = factor min over contacts of 2 / omega_c (s), omega_c the larger of a contact's normal and
    tangential two-body frequencies: omega_n^2 = k_n (1/m_i + 1/m_j), omega_t^2 = 3.5 k_t
    (1/m_i + 1/m_j) (the tangential spring also turns both spheres, I = 2/5 m r^2). k_n, k_t (N/m)
    and inv_m = 1/m_i + 1/m_j (1/kg; a wall has infinite mass) per contact, floats or arrays.
    factor = 1 is the velocity-Verlet limit of an isolated contact. inf without contacts.

    >>> round(two_body_time_step(1e6, 1e5, 2.0, 1.0) * 1e3, 3)  # omega = sqrt(2e6) 1/s: 1.414 ms
    1.414
    """
    omega2 = np.maximum(k_n, 3.5 * np.asarray(k_t)) * inv_m
    if omega2.size == 0:
        return float("inf")
    return float(factor * 2.0 / np.sqrt(float(np.max(omega2))))


def pressure_estimate(phi: float, E: float, nu: float) -> float:
    """Rough confining pressure P = k_n A (phi - phi_c)^(3/2) (Pa) expected at volume fraction ``phi``.

    >>> round(pressure_estimate(0.70, 210e9, 0.27) / 1e6)
    929
    """
    k_n = 2.0 * E / (1.0 - nu**2)
    return k_n * PRESSURE_SCALING_A * max(phi - PHI_C, 1e-3) ** 1.5


def omega_from_inertial_number(inertial_number: float, P: float, rho: float, r_mean: float, theta_m: float) -> float:
    """Angular frequency omega (rad/s) giving I = gamma_dot_max r_mean / sqrt(P / rho).

    gamma_dot_max = theta_m omega (the rate at theta = 0), so omega = I sqrt(P/rho) / (theta_m r_mean).

    >>> round(omega_from_inertial_number(1e-4, 929e6, 7850.0, 1e-3, 0.15), 3)
    229.341
    """
    return float(inertial_number * np.sqrt(P / rho) / (theta_m * r_mean))


def steps_per_cycle(omega: float, dt: float) -> int:
    """Number of time steps of one shear cycle, ceil(2 pi / (omega dt)).

    With omega from the inertial number and dt = c_dt r_min / sqrt(M_p/rho) this is
    2 pi theta_m sqrt(M_p / P) (r_mean / r_min) / (I c_dt): independent of size and density.
    """
    return int(np.ceil(2.0 * np.pi / (omega * dt)))


def tau_from_moments(moment_z_sum: np.ndarray, theta: np.ndarray, volume: float) -> np.ndarray:
    """Work-conjugate shear stress tau = (M_+ + M_-) . z cos^2(theta) / V (Pa).

    ``moment_z_sum`` is (M_+ + M_-) . z (N m), the z moments about the pivots of the grains'
    forces on the two rotating walls. From V tau dgamma = (M . z) dtheta with gamma = tan theta.

    >>> float(tau_from_moments(np.array(2.0), np.array(0.0), 1.0))
    2.0
    """
    return moment_z_sum * np.cos(theta) ** 2 / volume


def tau_paper_from_moments(moment_z_sum: np.ndarray, volume: float) -> np.ndarray:
    """The paper's printed formula tau = 2 (M_+ + M_-) . z / V (Pa), sign as in :func:`tau_from_moments`."""
    return 2.0 * moment_z_sum / volume


def wall_stresses(wall_force: np.ndarray, wall_normal: np.ndarray, areas: np.ndarray) -> np.ndarray:
    """(sigma_xx, sigma_yy, sigma_zz) = -(F_+ . n_+ + F_- . n_-) / (2 S) for walls in order -x, +x, -y, +y, -z, +z.

    ``wall_force`` (6, 3): force of the grains on each wall (N); ``wall_normal`` (6, 3): unit normals
    into the box; ``areas`` (3,): wall areas S_x, S_y, S_z (m^2). Compression positive (Pa).

    >>> n = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1.0]])
    >>> wall_stresses(-2.0 * n, n, np.ones(3)).tolist()
    [2.0, 2.0, 2.0]
    """
    push = np.einsum("ij,ij->i", wall_force, wall_normal)
    return -(push[0::2] + push[1::2]) / (2.0 * np.asarray(areas))


def love_weber_stress(stress_sum: np.ndarray, volume: float) -> np.ndarray:
    """Symmetric Love-Weber stress sym(S) / V (Pa, compression positive).

    ``stress_sum`` S is the engine's sum_pairs f_ij (x) (x_j - x_i) + sum_walls f_wi (x) (x_i - x_c)
    (N m, f_ij the force of i on j): the wall contacts make it the boundary average stress.
    """
    s = np.asarray(stress_sum, dtype=float) / volume
    return 0.5 * (s + s.T)


def cycle_windows(n_samples: int, samples_per_cycle: int) -> list[tuple[int, int]]:
    """Sample index ranges (start, end inclusive) of the complete shear cycles.

    The shear starts at sample 0 (t = 0) and is sampled ``samples_per_cycle`` times per period,
    so cycle k spans samples k*spc .. (k+1)*spc.

    >>> cycle_windows(21, 10)
    [(0, 10), (10, 20)]
    """
    return [(k * samples_per_cycle, (k + 1) * samples_per_cycle) for k in range((n_samples - 1) // samples_per_cycle)]


def loop_metrics_window(gamma: np.ndarray, tau: np.ndarray, windows: list[tuple[int, int]]) -> dict:
    """The paper's loop metrics (``constitutive.loop_metrics``: E_diss = (1/n) closed integral of
    tau dgamma, tau_m and gamma_m half peak-to-peak, E_stored = tau_m gamma_m / 2,
    eta = E_diss / (2 pi E_stored); J/m^3, Pa) over the samples ``windows[0][0] .. windows[-1][1]``,
    plus E_diss and tau_m of each window (cycle) separately.

    >>> g = 0.1 * np.sin(np.linspace(0, 2 * np.pi, 2001)); tau = 1e6 * np.sin(np.linspace(0, 2 * np.pi, 2001) + 0.3)
    >>> round(loop_metrics_window(g, tau, [(0, 2000)])["eta"], 3)  # stress leads by 0.3 rad: eta = sin(0.3)
    0.296
    """
    from constitutive import loop_metrics

    a, b = windows[0][0], windows[-1][1]
    whole = loop_metrics(gamma[a : b + 1], tau[a : b + 1])
    per_cycle = [loop_metrics(gamma[i : j + 1], tau[i : j + 1]) for i, j in windows]
    return {
        "e_diss": whole.e_diss,
        "e_stored": whole.e_stored,
        "eta": whole.eta,
        "tau_m": whole.tau_m,
        "gamma_m": whole.gamma_m,
        "e_diss_per_cycle": [float(c.e_diss) for c in per_cycle],
        "tau_m_per_cycle": [float(c.tau_m) for c in per_cycle],
    }


def shear_metrics(ts: dict[str, np.ndarray], samples_per_cycle: int, skip_cycles: int = 1) -> dict:
    """End-of-run metrics from the permanent cycles (all complete cycles after the first ``skip_cycles``).

    Returns ``metrics`` (work-conjugate tau: e_diss, e_stored, eta, tau_m in J/m^3 and Pa; P_mean,
    Reynolds R and P0 in Pa, rho = R gamma_m^2 / (3 P_mean); the same loop metrics with the paper's
    tau under ``paper``) and the periodicity check (relative change of E_diss and tau_m between the
    last two cycles). Raises ValueError when no permanent cycle is complete.
    """
    from constitutive.loopdata import fit_reynolds

    windows = cycle_windows(len(ts["gamma"]), samples_per_cycle)
    if len(windows) <= skip_cycles:
        raise ValueError(
            f"cycles: the run holds {len(windows)} complete cycle(s); metrics need more than skip_cycles = {skip_cycles}"
        )
    permanent = windows[skip_cycles:]
    a, b = permanent[0][0], permanent[-1][1]
    gamma = ts["gamma"]
    work = loop_metrics_window(gamma, ts["tau"], permanent)
    paper = loop_metrics_window(gamma, ts["tau_paper"], permanent)
    # whole periods sampled uniformly in time: the plain mean is the time average (last sample
    # excluded, it repeats the first of the next period)
    P_mean = float(np.mean(ts["P"][a:b]))
    reynolds = fit_reynolds(gamma[a:b], ts["P"][a:b])
    metrics = {
        "e_diss": work["e_diss"],
        "e_stored": work["e_stored"],
        "eta": work["eta"],
        "tau_m": work["tau_m"],
        "gamma_m": work["gamma_m"],
        "P_mean": P_mean,
        "R": reynolds.R,
        "P0": reynolds.P0,
        "rho": reynolds.R * work["gamma_m"] ** 2 / (3.0 * P_mean),
        "Z_mean": float(np.mean(ts["Z"][a:b])),
        "Z_no_rattlers_mean": float(np.mean(ts["Z_no_rattlers"][a:b])),
        "permanent_cycles": len(permanent),
        "skip_cycles": skip_cycles,
        "e_diss_per_cycle": work["e_diss_per_cycle"],
        "tau_m_per_cycle": work["tau_m_per_cycle"],
        "paper": {k: paper[k] for k in ("e_diss", "e_stored", "eta", "tau_m")},
    }
    return metrics


def periodicity(metrics_all_cycles: dict) -> dict:
    """Relative cycle-to-cycle change of E_diss and tau_m between the last two cycles."""
    e, t = metrics_all_cycles["e_diss_per_cycle"], metrics_all_cycles["tau_m_per_cycle"]
    if len(e) < 2:
        return {"e_diss_change": None, "tau_m_change": None}
    return {
        "e_diss_change": abs(e[-1] - e[-2]) / abs(e[-1]) if e[-1] else None,
        "tau_m_change": abs(t[-1] - t[-2]) / abs(t[-1]) if t[-1] else None,
    }


def noise_floor(tau: np.ndarray, P: np.ndarray, gamma_m: float) -> dict:
    """Noise floor of the loop metrics from one unsheared cycle sampled like the shear.

    A loop's E_diss = closed integral of tau dgamma = pi gamma_m b and its tau_m ~ |a + i b| pick the
    Fourier component of tau(t) at the drive frequency; on a record of the packing at rest, that
    component, c = (2/n) |sum_k tau_k exp(2 pi i k / n)|, is what noise alone contributes. Returns
    (Pa, J/m^3): tau_rms (fluctuation about the mean), tau_drive = c, e_diss_floor = pi gamma_m c,
    P_drift (relative change of P over the cycle). The loss factor's floor is c / tau_m.

    >>> round(noise_floor(np.cos(2 * np.pi * np.arange(200) / 200), np.ones(200), 1e-3)["tau_drive"], 6)
    1.0
    """
    tau = np.asarray(tau, dtype=float)
    n = tau.size
    phase = np.exp(2j * np.pi * np.arange(1, n + 1) / n)  # sample k lies k sample intervals after the start
    c = float(2.0 / n * abs(np.sum((tau - tau.mean()) * phase)))
    return {
        "tau_rms": float(np.std(tau)),
        "tau_drive": c,
        "e_diss_floor": float(np.pi * gamma_m * c),
        "P_drift": float((P[-1] - P[0]) / np.mean(P)) if np.mean(P) else None,
        "samples": int(n),
    }


def work_of_tau(ts: dict[str, np.ndarray], volume, theta_m: float, omega: float) -> float:
    """Integral of V tau dgamma over the record (J), by the trapezoidal rule in time with the exact
    rate dgamma/dt = theta_m omega cos(omega t) / cos^2(theta): far more accurate than the rule in
    gamma on coarse samples (the integrand is periodic and smooth between stick-slip events).
    ``volume``: V (m^3), a constant or one value per sample."""
    t = ts["t"]
    rate = volume * ts["tau"] * theta_m * omega * np.cos(omega * t) / np.cos(ts["theta"]) ** 2
    return float(np.sum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t)))


def work_of_volume_change(ts: dict[str, np.ndarray]) -> float:
    """-integral of sigma_yy dV over the record (J, trapezoidal): the work of the y walls that move
    under the pressure-controlled shear (compression-positive sigma_yy; 0 at constant volume or for
    records without a volume column)."""
    if "volume" not in ts:
        return 0.0
    s = ts["sigma_yy"]
    return float(-np.sum(0.5 * (s[1:] + s[:-1]) * np.diff(ts["volume"])))


def shear_checks(ts: dict[str, np.ndarray], volume: float, theta_m: float, omega: float) -> dict:
    """Built-in correctness checks of a shear run (relative errors, dimensionless).

    - ``energy_balance_error``: |dW_walls - (dE_el + dE_kin + dD_friction + dD_damping + dD_incremental)| / dW_walls
      over the shear phase (W_walls from the engine: the work the walls did on the grains).
    - ``work_tau_vs_walls``: (integral(V tau dgamma) - integral(sigma_yy dV) - dW_walls) / dW_walls
      (:func:`work_of_tau`, :func:`work_of_volume_change`), which checks the work-conjugate tau against
      the engine's wall work.
    - ``tau_wall_vs_love_weber``: rms(tau - tau_love_weber) / rms(tau) over the samples.
    - ``P_wall_vs_love_weber``: mean |P - P_love_weber| / mean P.
    """
    dW = ts["W_walls"][-1] - ts["W_walls"][0]
    d_stored = (ts["E_el"][-1] - ts["E_el"][0]) + (ts["E_kin"][-1] - ts["E_kin"][0])
    d_diss = (ts["D_friction"][-1] - ts["D_friction"][0]) + (ts["D_damping"][-1] - ts["D_damping"][0])
    if "D_incremental" in ts:  # run folders written before the column existed have none
        d_diss += ts["D_incremental"][-1] - ts["D_incremental"][0]
    w_tau = work_of_tau(ts, ts["volume"] if "volume" in ts else volume, theta_m, omega) + work_of_volume_change(ts)
    checks = {
        "energy_balance_error": abs(dW - d_stored - d_diss) / abs(dW) if dW else None,
        "work_tau_vs_walls": (w_tau - dW) / abs(dW) if dW else None,
        "tau_wall_vs_love_weber": float(np.sqrt(np.mean((ts["tau"] - ts["tau_love_weber"]) ** 2) / np.mean(ts["tau"] ** 2))),
        "P_wall_vs_love_weber": float(np.mean(np.abs(ts["P"] - ts["P_love_weber"])) / np.mean(ts["P"])),
        "W_walls": float(dW),
        "D_friction": float(ts["D_friction"][-1] - ts["D_friction"][0]),
    }
    return checks
