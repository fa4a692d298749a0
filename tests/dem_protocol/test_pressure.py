"""Pressure-controlled preparation (`ShearInputs(pressure=P)`): the servo lands within tolerance from
1e-7 to 5e-3 in P/E, the contact time step against its closed form, the recorded gravity ratio and
noise floor, refusals, and kill + resume in every phase giving the uninterrupted run bit for bit."""

import signal

import numpy as np
import pytest

import dem
from dem import measure
from dem.protocol import PRESSURE_TOLERANCE, ShearInputs, hertz_pair_time_step, resume_shear, run_shear
from dem.runfolder import read_run
from kill_child import kill_at

GLASS = dict(E=63e9, nu=0.23, rho=2500.0, mu=0.3, radius=0.5e-3, polydispersity=0.2)
#: A tiny glass-bead run at 30 kPa (P/E = 4.8e-7); frictionless preparation compacts it fast.
#: The cost estimate's stated accuracy on the tiny run (measured: see the test).
ESTIMATE_FACTOR_TINY = 1.5
TINY_P = dict(n=40, pressure=30e3, gamma_m=1e-3, cycles=2, samples_per_cycle=20, compression_mu=0.0,
              seed=1, **GLASS)


@pytest.fixture(scope="module")
def glass_run(tmp_path_factory):
    return run_shear(ShearInputs(**TINY_P), tmp_path_factory.mktemp("p") / "run", progress=False)


def test_prepared_pressure_within_tolerance_and_recorded(glass_run):
    d = glass_run.run["derived"]
    assert abs(d["P_prepared"] / 30e3 - 1.0) <= PRESSURE_TOLERANCE
    assert d["pressure_target"] == 30e3 and "servo" in d["servo_law"] and d["servo_rounds"] >= 1
    assert d["relaxation_converged"] is True
    # phi of the box from the spheres' volume and the walls where they stopped
    side = np.asarray(d["box_hi"]) - np.asarray(d["box_lo"])
    assert d["phi_achieved"] == pytest.approx(d["volume_spheres"] / np.prod(side), rel=1e-12)
    assert 0.40 < d["phi_achieved"] < 0.70
    assert 0 <= d["n_rattlers"] < TINY_P["n"] / 2 and d["Z_no_rattlers_relaxed"] > 0.0


def test_contact_time_step_is_larger_than_rayleigh_near_jamming(glass_run):
    d = glass_run.run["derived"]
    assert d["time_step_rule"] == "contact"
    assert d["dt_over_rayleigh"] > 2.0  # soft contacts at P/E ~ 5e-7
    assert glass_run.run["checks"]["energy_balance_error"] < 1e-3


def test_gravity_ratio_and_noise_floor_recorded(glass_run):
    d, m = glass_run.run["derived"], glass_run.run["metrics"]
    height = d["box_hi"][2] - d["box_lo"][2]
    assert d["gravity_stress_ratio"] == pytest.approx(d["phi_achieved"] * 2500 * 9.81 * height / d["P_prepared"], rel=1e-12)
    noise = d["noise"]
    assert noise["samples"] == TINY_P["samples_per_cycle"] and noise["tau_drive"] >= 0.0
    assert m["eta_noise_floor"] == pytest.approx(noise["tau_drive"] / m["tau_m"], rel=1e-12)
    assert glass_run.run["checks"]["eta_over_noise"] == pytest.approx(m["eta"] / m["eta_noise_floor"], rel=1e-12)


def test_steel_at_a_gigapascal(tmp_path):
    """The paper's range (P/E = 4.8e-3): the same servo, no retuning."""
    res = run_shear(ShearInputs(n=40, pressure=1e9, gamma_m=0.05, cycles=1, samples_per_cycle=16, seed=2,
                                compression_mu=0.0, noise_cycle=False, skip_cycles=0), tmp_path / "steel", progress=False)
    assert abs(res.run["derived"]["P_prepared"] / 1e9 - 1.0) <= PRESSURE_TOLERANCE


def test_noise_floor_of_a_known_signal():
    """A record whose only content at the drive frequency is a known sinusoid of amplitude c."""
    n = 200
    k = np.arange(1, n + 1)
    tau = 5.0 + 0.3 * np.sin(2 * np.pi * k / n + 0.7) + 0.1 * np.sin(2 * np.pi * 7 * k / n)
    noise = measure.noise_floor(tau, np.ones(n), gamma_m=1e-4)
    assert noise["tau_drive"] == pytest.approx(0.3, rel=1e-12)
    assert noise["e_diss_floor"] == pytest.approx(np.pi * 1e-4 * 0.3, rel=1e-12)


def test_contact_time_step_matches_two_sphere_closed_form():
    r = 4e-4
    mat = dem.Material(E=63e9, nu=0.23, rho=2500.0, mu=0.3)
    force = 0.02
    Estar, _ = dem.effective_moduli(63e9, 0.23, 63e9, 0.23)
    delta = (0.75 * force / (Estar * np.sqrt(r / 2))) ** (2 / 3)
    x = np.array([[0.0, 0.0, 0.0], [2 * r - delta, 0.0, 0.0]]) + 0.01
    particles = dem.Particles.from_positions(x, np.full(2, r), mat, allow_overlap=True)
    sim = dem.Simulation(particles, dem.Walls.box(np.zeros(3), np.full(3, 0.03)), mat)
    assert sim.contact_time_step(0.25) == pytest.approx(hertz_pair_time_step(force, r, 63e9, 0.23, 2500.0, 0.25), rel=1e-9)


@pytest.mark.parametrize("kwargs, name", [
    (dict(pressure=-1.0), "pressure"), (dict(pressure=1e6, E=1e6), "pressure"), (dict(pressure=1e-3, E=63e9), "pressure"),
    (dict(pressure=3e4, E=63e9, time_step="fast"), "time_step"), (dict(pressure=3e4, contact_dt_factor=2.0), "contact_dt_factor"),
    (dict(pressure=3e4, servo_tol=0.2), "servo_tol"), (dict(contact_conventions="lammps"), "contact_conventions"),
])
def test_refusals_name_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ShearInputs(**kwargs).validate()


def test_cli_phi_and_pressure_are_exclusive(capsys):
    from beamdamp.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["dem", "shear", "--phi", "0.64", "--pressure", "3e4", "-o", "x"])
    assert exit_.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


@pytest.mark.slow  # ~2 min: three subprocess runs (the phi-controlled kill test runs in the fast suite)
def test_kill_in_servo_hold_and_shear_then_resume_is_identical(glass_run, tmp_path):
    folder = tmp_path / "killed"
    for point, count in (("servo", 2), ("hold", 1), ("rows", 3)):
        proc = kill_at(point, count, folder, TINY_P)
        assert proc.returncode == -signal.SIGKILL, point
        assert read_run(folder)["status"] == "running"
    result = resume_shear(folder, progress=False)
    for name in ("t", "gamma", "tau", "P", "E_el", "W_walls"):
        np.testing.assert_array_equal(result.timeseries[name], glass_run.timeseries[name], err_msg=name)
    assert result.run["derived"]["P_prepared"] == glass_run.run["derived"]["P_prepared"]
    assert result.run["derived"]["noise"] == glass_run.run["derived"]["noise"]


def test_shear_from_prepared_state_repeats_the_run(glass_run, tmp_path):
    """prepared.npz holds the relaxed state itself: shearing it with the same inputs gives the run's
    own timeseries bit for bit, and another amplitude starts from the same grains and pressure."""
    prepared = glass_run.folder / "prepared.npz"
    again = run_shear(ShearInputs(**{**TINY_P, "packing": str(prepared)}), tmp_path / "again", progress=False)
    for name in ("t", "gamma", "tau", "P", "E_el", "W_walls"):
        np.testing.assert_array_equal(again.timeseries[name], glass_run.timeseries[name], err_msg=name)
    assert again.run["derived"]["P_prepared"] == glass_run.run["derived"]["P_prepared"]
    assert again.run["derived"]["prepared_from"] == str(prepared.resolve())
    other = run_shear(ShearInputs(**{**TINY_P, "packing": str(prepared), "gamma_m": 1e-4, "cycles": 1, "skip_cycles": 0}),
                      tmp_path / "other", progress=False)
    assert other.timeseries["P"][0] == pytest.approx(glass_run.run["derived"]["P_prepared"], rel=1e-3)
    with pytest.raises(ValueError, match="pressure: the prepared state"):
        run_shear(ShearInputs(**{**TINY_P, "packing": str(prepared), "pressure": 60e3}), tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="^E: the prepared state"):
        run_shear(ShearInputs(**{**TINY_P, "packing": str(prepared), "E": 70e9}), tmp_path / "y", progress=False)


def test_sheared_state_continues_the_same_grains(glass_run, tmp_path):
    """sheared.npz is the state after the last cycle: a run sheared from it starts where the first
    one ended (the same mean stress at theta = 0), and the amplitudes the grains have seen are
    recorded, oldest first."""
    import json

    first = glass_run.timeseries
    following = run_shear(ShearInputs(**{**TINY_P, "packing": str(glass_run.folder / "sheared.npz"), "gamma_m": 1e-4,
                                         "cycles": 1, "skip_cycles": 0, "noise_cycle": False}),
                          tmp_path / "following", progress=False)
    assert following.timeseries["P"][0] == pytest.approx(first["P"][-1], rel=1e-9)
    assert following.timeseries["P"][0] != pytest.approx(glass_run.run["derived"]["P_prepared"], rel=1e-6)
    assert following.run["derived"]["shear_history"] == [{"gamma_m": 1e-3, "cycles": 2}]
    with np.load(following.folder / "sheared.npz") as data:
        history = json.loads(str(data["extra__prepared"]))["shear_history"]
    assert history == [{"gamma_m": 1e-3, "cycles": 2}, {"gamma_m": 1e-4, "cycles": 1}]


def test_pressure_controlled_shear_holds_p_where_constant_volume_drifts(glass_run, tmp_path):
    """The same prepared grains sheared at gamma_m = 3e-3 both ways: at constant volume the mean
    stress leaves the target (dilatancy: +16 % for these 40 grains); with the y walls servoed it
    stays there and the box volume breathes. (The tau work against the wall work, with the y walls'
    volume work, needs the default 200 samples per cycle: docs/dem-protocol.md.)"""
    prepared = str(glass_run.folder / "prepared.npz")
    common = {**TINY_P, "gamma_m": 3e-3, "cycles": 3, "packing": prepared, "noise_cycle": False}
    vol = run_shear(ShearInputs(**common), tmp_path / "volume", progress=False)
    prs = run_shear(ShearInputs(**common, shear_control="pressure"), tmp_path / "pressure", progress=False)
    drift_v = vol.run["metrics"]["P_mean"] / 30e3 - 1.0
    drift_p = prs.run["metrics"]["P_mean"] / 30e3 - 1.0
    assert abs(drift_p) < 0.05 < 0.10 < abs(drift_v)
    assert prs.run["checks"]["P_servo_rms"] < 0.10
    assert np.ptp(prs.timeseries["volume"]) > 0.0 and np.ptp(vol.timeseries["volume"]) == 0.0
    assert prs.run["derived"]["shear_control"] == "pressure" and "y walls" in prs.run["derived"]["shear_servo_law"]


def test_pressure_controlled_shear_needs_a_pressure():
    with pytest.raises(ValueError, match="shear_control = 'pressure' needs pressure"):
        ShearInputs(phi=0.64, shear_control="pressure").validate()
    with pytest.raises(ValueError, match="shear_control must be"):
        ShearInputs(pressure=3e4, E=63e9, shear_control="stress").validate()


def test_servo_settles_where_the_kinetic_energy_exit_stalls(tmp_path):
    """relax_tol = 1e-12 puts the servo's kinetic-energy exit (E_kin(jammed) <= 1e-9 E_el) out of
    reach, as near jamming at N = 8000 (E_kin(jammed) stayed at 0.05 E_el): the round must end by
    the settling test (mean P at the target, no drift of P or of Z over five transits), and the
    relaxed pressure lands within the 5 % the issue asks. Without it the servo runs to its step limit
    and fails ("did not converge")."""
    res = run_shear(ShearInputs(**{**TINY_P, "relax_tol": 1e-12, "max_relax_steps": 2000, "cycles": 1,
                                   "skip_cycles": 0, "noise_cycle": False}), tmp_path / "settle", progress=False)
    d = res.run["derived"]
    assert d["servo_exit"] == "settled"
    assert abs(d["P_prepared"] / TINY_P["pressure"] - 1.0) <= PRESSURE_TOLERANCE
    assert "settled" in d["servo_law"]


def test_settled_needs_the_target_no_drift_and_a_still_network():
    from dem.protocol import settled

    rng = np.random.default_rng(0)
    ring = 30e3 * (1.0 + 0.1 * np.sin(np.arange(200) * 2 * np.pi / 23))  # +-10 % ringing at the transit time
    z = 5.3 + 0.02 * rng.standard_normal(200)
    assert settled(np.c_[ring, z].tolist(), 0.01, 30e3, 200)
    assert not settled(np.c_[ring, z].tolist(), 0.01, 30e3, 201)  # window not full yet
    assert not settled(np.c_[ring * 1.02, z].tolist(), 0.01, 30e3, 200)  # mean 2 % off the target
    drift = ring * (1.0 + 0.04 * (np.arange(200) / 200 - 0.5))  # mean on target, the halves 2 % apart
    assert not settled(np.c_[drift, z].tolist(), 0.01, 30e3, 200)
    assert not settled(np.c_[ring, z + 0.1 * (np.arange(200) > 100)].tolist(), 0.01, 30e3, 200)  # network rearranged
    # a relaxation at fixed walls (no target): still to 1e-4 of its own mean, not while P still falls
    still = 29650.0 * (1.0 + 2e-5 * rng.standard_normal(40))
    assert settled(np.c_[still, z[:40]].tolist(), 1e-4, None, 40)
    falling = 29650.0 * (1.0 - 0.05 * np.arange(40) / 40)  # 5 % in the window, as a 40-grain packing did
    assert not settled(np.c_[falling, z[:40]].tolist(), 1e-4, None, 40)


def test_settled_waits_for_the_network_to_stop_creeping():
    """The servo's window also carries E_kin(jammed) / E_el: a pressure at the target, steady, with Z
    steady, is not settled while the frictionless network still creeps (glass, 30 kPa, N = 1000:
    E_kin(jammed) ~ 0.15 E_el where session 8's rule, P and Z only, ended the servo; that packing
    sheared 8-11 % softer than one held until E_kin(jammed) ~ 1e-2 E_el, docs/material-from-grains.md).
    The pre-quiet rule, which read only P and Z, passes this history."""
    from dem.protocol import SETTLE_EKIN, UNMEASURED, settled

    rng = np.random.default_rng(1)
    P = 30e3 * (1.0 + 0.03 * np.sin(np.arange(200) * 2 * np.pi / 23))
    z = 4.78 + 0.005 * rng.standard_normal(200)
    creeping = 0.15 * (1.0 + 0.3 * rng.random(200))  # measured at the first settling window
    assert settled(np.c_[P, z].tolist(), 0.01, 30e3, 200)  # P and Z alone: the old rule's verdict
    assert not settled(np.c_[P, z, creeping].tolist(), 0.01, 30e3, 200)
    quiet = 0.5 * SETTLE_EKIN * (1.0 + 0.3 * rng.random(200))
    assert settled(np.c_[P, z, quiet].tolist(), 0.01, 30e3, 200)
    far = np.r_[np.full(100, UNMEASURED), quiet[:100]]  # E_kin not measured while P was far from the target
    assert not settled(np.c_[P, z, far].tolist(), 0.01, 30e3, 200)


def test_cost_estimate_counts_the_servo_and_the_quasi_static_period():
    """Against the measured N = 1000 glass runs at 30 kPa with the default servo exit (the inputs of
    benchmarks/preparation_age.py run: one cycle at gamma_m = 1e-5, no noise cycle; seeds 0-2:
    277 869, 314 448, 277 625 steps in all, docs/dem-protocol.md "Cost"): the estimate within 25 % of
    their mean (it was 4.6x short without the servo's settling and the 200-transit period floor),
    and the period within 20 % of the measured 24 000 steps of 2.466e-7 s (seed 0)."""
    import dataclasses
    from pathlib import Path

    from dem.campaign import preparation_inputs, read_spec
    from dem.protocol import estimate_cost

    spec = read_spec(Path(__file__).resolve().parents[2] / "examples" / "glass_beads_30kPa.toml")
    inputs = dataclasses.replace(preparation_inputs(spec, 30e3, 0), gamma_m=1e-5, cycles=1, skip_cycles=0,
                                 samples_per_cycle=200, min_period_transits=None, noise_cycle=False)
    side = (1000 * 4.0 / 3.0 * np.pi * 0.5e-3**3 * (1.0 + 0.2**2) / inputs.phi_initial) ** (1.0 / 3.0)
    est = estimate_cost(inputs, 0.4e-3, 0.5e-3, 1000, side)
    assert est["total_steps"] / np.mean([277_869, 314_448, 277_625]) == pytest.approx(1.0, abs=0.25)
    assert est["steps_per_cycle"] * est["dt"] == pytest.approx(24_000 * 2.466e-7, rel=0.2)
    assert est["servo_settle_steps_guess"] > 0
    assert est["total_steps"] == (est["compression_steps"] + est["servo_settle_steps_guess"]
                                  + est["relaxation_steps_guess"] + est["steps_per_cycle"])


def test_cost_estimate_within_its_factor_of_a_tiny_run(glass_run):
    """The estimate run.json records before the run against the steps the 40-grain run took: within
    ESTIMATE_FACTOR_TINY (its servo settles in fewer transits than N = 1000's, so it is over)."""
    run = glass_run.run
    ratio = run["estimate"]["total_steps"] / run["performance"]["total_steps"]
    assert 1.0 / ESTIMATE_FACTOR_TINY < ratio < ESTIMATE_FACTOR_TINY
