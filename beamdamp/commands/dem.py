"""`beamdamp dem shear|info`: the DEM calibration experiment (paper Sec. 2) and run summaries.

The defaults are those of :class:`dem.protocol.ShearInputs` (a test checks that the help text
states them); heavy modules (numba) are imported inside the handlers so `--help` stays instant.
"""

from __future__ import annotations

import argparse

SHEAR_EPILOG = """\
examples:
  beamdamp dem shear --n 1000 --phi 0.70 --gamma-m 0.15 --cycles 5 -o runs/nominal
  beamdamp dem shear --n 125 --radius 2e-3 --phi 0.70 --inertial-number 1e-2 --cycles 3 -o runs/quick
  beamdamp dem shear --n 1000 --pressure 30e3 --E 63e9 --nu 0.23 --rho 2500 --mu 0.3 --radius 0.5e-3 \
      --gamma-m 1e-4 --cycles 3 -o runs/glass-30kPa     # glass beads at the core's own pressure
  beamdamp dem shear --resume runs/nominal          # continue an interrupted run
  beamdamp dem info runs/nominal

speed versus accuracy (docs/validation-dem.md, nominal case N = 1000, phi = 0.70, gamma_m = 0.15):
  steps per cycle = 2 pi theta_m sqrt(M_p/P) (r_mean/r_min) / (I c_dt), ~1.8e4 at I = 1e-3.
  --inertial-number 1e-3 (default): within 1 % of 1e-4 on eta, tau_m, P and the fitted
    mu_D, G_D, G_E, at 1/10 of the steps (~1.5 min on one core);
  1e-2: 1/100 of the steps, eta +9 %, mu_D +12 %, G_E -26 %.
  The scatter between seeds (3-13 %) exceeds the I = 1e-3 error: average a few --seed values.
"""



def register(subparsers) -> None:
    """Add `dem` with its sub-commands `shear` and `info` to the beamdamp parser."""
    parser = subparsers.add_parser(
        "dem",
        help="DEM of a confined box of grains under cyclic simple shear (calibration data)",
        description="Discrete-element simulation of the paper's experiment: generate, compress to phi, "
        "relax, shear cyclically at constant volume; writes a run folder that `beamdamp calibrate` reads.",
    )
    sub = parser.add_subparsers(dest="dem_command", required=True, metavar="SUBCOMMAND")

    shear = sub.add_parser(
        "shear",
        help="run the compression + cyclic shear protocol into a run folder",
        description="Prepare a packing (random cloud, isotropic compression to --phi, relaxation) and shear it "
        "cyclically at constant volume (theta = theta_m sin(omega t), gamma = tan theta). SI units. "
        "Writes run.json, timeseries.csv, preparation.csv, packing.csv, checkpoint.npz incrementally; "
        "a killed run is continued with --resume.",
        epilog=SHEAR_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    g = shear.add_argument_group("experiment")
    g.add_argument("--n", type=int, help="number of grains (default 1000; the paper: 125-8000)")
    target = g.add_mutually_exclusive_group()
    target.add_argument("--phi", type=float, help="target volume fraction, 0.58-0.75 (default 0.70; jamming at ~0.595)")
    target.add_argument("--pressure", type=float,
                        help="target confining pressure P in Pa (instead of --phi): servo-controlled walls compress "
                        "isotropically to the mean wall stress P, the packing relaxes at fixed walls, rounds repeat "
                        "until the relaxed P is within 5 %% of the target; P/E in [1e-9, 2e-2] (glass from ~0.1 Pa, "
                        "steel up to ~4 GPa). Uses the contact time step and a quasi-static shear period by default")
    g.add_argument("--gamma-m", type=float, help="shear strain amplitude gamma_m = tan theta_m, in (0, 1) (default 0.15)")
    g.add_argument("--cycles", type=int, help="number of shear cycles (default 5; the first is left out of the metrics)")
    g.add_argument(
        "--inertial-number", type=float,
        help="I = gamma_dot_max r_mean / sqrt(P/rho) setting omega from the pressure after relaxation "
        "(default 1e-3: within 1 %% of the quasi-static 1e-4 on eta, tau_m, P, mu_D, G_D, G_E; 1e-2: eta +9 %%)",
    )
    g.add_argument("--omega", type=float, help="shear angular frequency in rad/s (overrides --inertial-number)")
    g.add_argument("--seed", type=int, help="random seed of the grain cloud (default 0)")
    g.add_argument("--packing", help="start from this packing (CSV x,y,z,r + '# box_lo:'/'# box_hi:' lines, m), "
                   "skipping generation and compression")
    m = shear.add_argument_group("grains (default: the paper's steel)")
    m.add_argument("--E", type=float, help="Young's modulus in Pa (default 210e9; the paper: 3e9-300e9)")
    m.add_argument("--nu", type=float, help="Poisson ratio (default 0.27)")
    m.add_argument("--rho", type=float, help="mass density in kg/m^3 (default 7850)")
    m.add_argument("--mu", type=float, help="inter-particle friction mu_p (default 0.15; the paper: 0.017-0.6)")
    m.add_argument("--radius", type=float, help="mean radius in m (default 1e-3)")
    m.add_argument("--polydispersity", type=float, help="radii uniform in radius*(1 +- this) (default 0.25)")
    n = shear.add_argument_group("numerics")
    n.add_argument("--dt-factor", type=float,
                   help="c_dt in dt = c_dt r_min / sqrt(M_p/rho) (default 1, the paper's: within 2.5 %% of 0.5; "
                   "2: ~5 %% on mu_D and G_E; >= 3: the packing does not relax)")
    n.add_argument("--time-step", choices=("auto", "rayleigh", "contact"),
                   help="time-step rule: rayleigh = the paper's c_dt r_min / sqrt(M_p/rho); contact = "
                   "--contact-dt-factor x the Verlet limit of the stiffest contact (near jamming contacts are far "
                   "softer than the grains: several times larger steps); auto (default) = contact with --pressure")
    n.add_argument("--contact-dt-factor", type=float,
                   help="fraction of the two-body Verlet limit 2/omega_c used by --time-step contact (default 0.25)")
    n.add_argument("--preparation-inertial-number", type=float,
                   help="--pressure only: the servo walls' largest strain rate as an inertial number (default 2e-3)")
    n.add_argument("--servo-tol", type=float,
                   help="--pressure only: |P - P_target|/P_target that ends a servo round (default 0.01)")
    n.add_argument("--min-period-transits", type=float,
                   help="the shear period is at least this many shear-wave transits of the box, so small "
                   "amplitudes stay quasi-static (unset: 200 with --pressure, none otherwise)")
    n.add_argument("--no-noise-cycle", dest="noise_cycle", action="store_false", default=None,
                   help="--pressure only: skip the unsheared cycle that measures the noise floor of eta")
    n.add_argument("--shear-control", choices=("volume", "pressure"),
                   help="--pressure only: volume (default) = the paper's constant-volume shear, the mean stress "
                   "drifts with dilatancy (+18 %% at gamma_m 1e-3, x4.6 at 1e-2 for glass at 30 kPa); pressure = the "
                   "y walls are servoed to hold the mean stress at --pressure, so every amplitude's loop belongs "
                   "to that pressure")
    n.add_argument("--samples-per-cycle", type=int, help="samples written per cycle (default 200)")
    n.add_argument("--snapshots", type=int, help="write a VTK snapshot every K samples (default 0: none)")
    n.add_argument("--compression-speed", type=float,
                   help="wall speed while compressing, as a fraction of sqrt(M_p/rho) (default 1e-4)")
    n.add_argument("--compression-mu", type=float, help="friction while compressing (default: --mu with --phi, the "
                   "paper's; 0 with --pressure: a dense packing that keeps its pressure under constant-volume shear)")
    n.add_argument("--preparation-damping", type=float,
                   help="local damping while compressing and relaxing, never while shearing (default 0.2)")
    n.add_argument("--parallel", action="store_true", default=None,
                   help="use the engine's parallel kernels on numba's threads (NUMBA_NUM_THREADS; results "
                   "deterministic for a given thread count, equal to the serial step to round-off). Waiting threads "
                   "sleep at each join, which keeps two threads at about serial speed beside other work; on two "
                   "idle cores they gave 1.8x serial at N = 8000 (medians of nine runs: 1.53-1.89). "
                   "OMP_WAIT_POLICY=ACTIVE (spinning) was no faster there (1.89x), holds a core with an idle "
                   "thread, and spinning waits fell to 0.2-0.4x serial beside other processes in some runs; "
                   "docs/dem-engine.md")
    n.add_argument("--contact-conventions", choices=("default", "yade"),
                   help="contact law (default: default): default = the engine's Hertz-Mindlin law, whose shear "
                   "spring derives from a potential (F_t = k_t(delta) xi, energy-conserving when stuck), sphere-wall "
                   "Hertz radius r; yade = Yade's Law2_ScGeom_MindlinPhys_Mindlin, incremental shear force "
                   "dF_s = -k_s(delta) du_s (not rescaled when the overlap changes), turned with the contact "
                   "including the twist, capped at mu times the Hertz force, sphere-wall Hertz radius r/2 (Yade's "
                   "box-sphere contact); for comparisons with Yade")
    n.add_argument("--max-hours", type=float, help="refuse runs estimated longer than this (default 2)")
    o = shear.add_argument_group("output")
    o.add_argument("-o", "--output", help="run folder to create")
    o.add_argument("--resume", metavar="DIR", help="continue the interrupted run in DIR (other options ignored)")
    o.add_argument("--force", action="store_true", help="overwrite an existing run folder")
    o.add_argument("--yes", action="store_true", default=None, help="run even if the estimate exceeds --max-hours")
    o.add_argument("--quiet", action="store_true", help="no progress bar")
    shear.set_defaults(func=shear_handler)

    info = sub.add_parser("info", help="print the summary of a run folder",
                          description="Print the inputs, metrics, checks and performance of a DEM run folder.",
                          epilog="example:\n  beamdamp dem info runs/nominal",
                          formatter_class=argparse.RawDescriptionHelpFormatter)
    info.add_argument("folder", help="a run folder written by `beamdamp dem shear`")
    info.set_defaults(func=info_handler)


#: CLI option -> ShearInputs field
OPTION_FIELDS = {
    "n": "n", "phi": "phi", "gamma_m": "gamma_m", "cycles": "cycles", "inertial_number": "inertial_number",
    "omega": "omega", "seed": "seed", "packing": "packing", "E": "E", "nu": "nu", "rho": "rho", "mu": "mu",
    "contact_conventions": "contact_conventions",
    "radius": "radius", "polydispersity": "polydispersity", "dt_factor": "dt_factor",
    "samples_per_cycle": "samples_per_cycle", "snapshots": "snapshots", "compression_speed": "compression_speed",
    "compression_mu": "compression_mu", "preparation_damping": "preparation_damping", "parallel": "parallel",
    "max_hours": "max_hours", "yes": "yes", "pressure": "pressure", "time_step": "time_step",
    "contact_dt_factor": "contact_dt_factor", "preparation_inertial_number": "preparation_inertial_number",
    "servo_tol": "servo_tol", "min_period_transits": "min_period_transits", "noise_cycle": "noise_cycle",
    "shear_control": "shear_control",
}


def shear_handler(args) -> int:
    from dem.protocol import ShearInputs, resume_shear, run_shear

    from beamdamp.output.paths import check_output_path

    from beamdamp.signals import StopSignal

    progress = not args.quiet
    # Ctrl-C / SIGTERM: the run checkpoints at its next consistent point and raises Interrupted
    # (a KeyboardInterrupt: one line naming the step and the resume command, exit 130)
    with StopSignal() as stop:
        if args.resume:
            check_output_path(args.resume, "--resume", folder=True)
            result = resume_shear(args.resume, progress=progress, log=print, stop=stop)
        else:
            if not args.output:
                raise ValueError("-o/--output: a run folder is required (or --resume DIR)")
            check_output_path(args.output, "-o", folder=True)   # before the cloud and the estimate
            given = {field: getattr(args, option) for option, field in OPTION_FIELDS.items()
                     if getattr(args, option) is not None}
            result = run_shear(ShearInputs(**given), args.output, force=args.force, progress=progress, log=print,
                               stop=stop)
    print(summary_text(result.run))
    return 0


def info_handler(args) -> int:
    import json

    from dem.runfolder import read_run

    try:
        run = read_run(args.folder)
    except json.JSONDecodeError as error:     # say which file, not only where in it
        raise ValueError(f"{args.folder}/run.json: not valid JSON ({error})") from None
    print(summary_text(run))
    return 0


def summary_text(run: dict) -> str:
    """A human-readable summary of a run.json dict."""
    inputs, derived = run.get("inputs", {}), run.get("derived", {})
    metrics, checks, perf = run.get("metrics") or {}, run.get("checks") or {}, run.get("performance") or {}
    lines = [f"run: {run.get('status', '?')} (phase {run.get('progress', {}).get('phase', '?')}), "
             f"beamdamp {run.get('version', '?')}"]
    lines.append("inputs: " + ", ".join(f"{k}={v}" for k, v in inputs.items() if v is not None))
    for key, unit, scale in (("pressure_target", "MPa", 1e-6), ("phi", "", 1), ("P_relaxed", "MPa", 1e-6),
                             ("servo_rounds", "", 1), ("n_rattlers", "", 1), ("omega", "rad/s", 1),
                             ("inertial_number", "", 1), ("dt", "s", 1), ("dt_over_rayleigh", "", 1),
                             ("steps_per_cycle", "", 1), ("gravity_stress_ratio", "", 1)):
        if key in derived:
            lines.append(f"  {key} = {derived[key] * scale:.6g} {unit}".rstrip())
    if metrics:
        lines.append("metrics (permanent cycles, work-conjugate tau):")
        for key, unit, scale in (("e_diss", "J/cm^3", 1e-6), ("e_stored", "J/cm^3", 1e-6), ("eta", "", 1),
                                 ("tau_m", "MPa", 1e-6), ("P_mean", "MPa", 1e-6), ("R", "GPa", 1e-9), ("rho", "", 1)):
            if metrics.get(key) is not None:
                lines.append(f"  {key} = {metrics[key] * scale:.4g} {unit}".rstrip())
        paper = metrics.get("paper", {})
        if paper:
            lines.append(
                f"  paper convention (tau x2): e_diss = {paper['e_diss'] * 1e-6:.4g} J/cm^3, "
                f"e_stored = {paper['e_stored'] * 1e-6:.4g} J/cm^3, tau_m = {paper['tau_m'] * 1e-6:.4g} MPa"
            )
    for key, unit in (("eta_noise_floor", ""), ("e_diss_noise_floor", "J/m^3")):
        if metrics.get(key) is not None:
            lines.append(f"  {key} = {metrics[key]:.3g} {unit}".rstrip())
    if checks:
        lines.append("checks: " + ", ".join(f"{k} = {v:.3g}" for k, v in checks.items() if isinstance(v, float)))
    if perf:
        lines.append("performance: " + ", ".join(f"{k} = {v:.4g}" for k, v in perf.items() if isinstance(v, (int, float))))
    lines += [f"warning: {w}" for w in run.get("warnings") or []]
    return "\n".join(lines)
