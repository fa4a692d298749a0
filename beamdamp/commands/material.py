"""`beamdamp material from-grains`: a DEM amplitude campaign on dask.distributed -> material.toml.

The spec's keys, defaults and ranges in `--help` come from :data:`dem.campaign.SCHEMA` (one
source). Importing ``dem`` loads numba (~1 s), so it happens only when this sub-command's help is
printed (:class:`_SpecHelpFormatter`) or its handler runs: `beamdamp --help` and the other
commands stay instant.
"""

from __future__ import annotations

import argparse
import sys

#: stands in the epilog for the spec table and the connect timeout until the help is printed
_SPEC_PLACEHOLDER = "@SPEC_HELP@"
_TIMEOUT_PLACEHOLDER = "@TIMEOUT@"


def _default_text(value) -> str:
    if value is None:
        return "(not set)"
    if isinstance(value, list):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def spec_help() -> str:
    """The spec format as --help prints it: every table and key with its default, range and meaning."""
    from dem.campaign import SCHEMA, SPEC_FORMAT

    lines = [f'spec file (TOML, format = "{SPEC_FORMAT}"; a key left out takes its default; unknown keys are refused):']
    for table, keys in SCHEMA.items():
        lines.append(f"  [{table}]")
        for name, key in keys.items():
            lines.append(f"    {name + ' = ' + _default_text(key.default):<40} # {key.range_text}; {key.meaning}")
    lines.append("  [state] takes pressure or phi, not both; [numerics] defaults are those of `beamdamp dem shear`.")
    return "\n".join(lines)


class _SpecHelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Fills the spec table into the epilog when (and only when) the help is formatted."""

    def _fill_text(self, text, width, indent):
        if _SPEC_PLACEHOLDER in text:
            from dem.campaign import CONNECT_TIMEOUT_S

            text = text.replace(_SPEC_PLACEHOLDER, spec_help()).replace(_TIMEOUT_PLACEHOLDER, f"{CONNECT_TIMEOUT_S:g}")
        return super()._fill_text(text, width, indent)


EPILOG = f"""\
{_SPEC_PLACEHOLDER}

what runs:
  Each (state, seed) is prepared once (generation, compression, relaxation; OUTDIR/preparations/)
  and every gamma_m is sheared from that relaxed packing, one dask task per run
  (OUTDIR/runs/<name>, a `beamdamp dem shear` run folder). OUTDIR/campaign.json is rewritten as
  cases finish: per case eta, e_diss, tau_m, G_secant = tau_m / gamma_m (Pa), P_mean, phi, Z, the
  dask worker that ran it, status and timing. At the end: the fit across amplitudes
  (OUTDIR/material.toml, OUTDIR/plots/) when constitutive.fit_amplitudes is installed, and a table
  of eta and G_secant per state and amplitude (mean +- std over seeds).

dask:
  default      a LocalCluster of --workers single-threaded worker processes (default: all CPUs)
  a cluster    on one machine:  dask scheduler              (prints tcp://HOST:8786)
               on every other:  dask worker tcp://HOST:8786 --nthreads 1
               then:            beamdamp material from-grains SPEC -o OUTDIR --scheduler tcp://HOST:8786
               (OUTDIR must be on a file system every worker sees at the same path, and every
               worker needs beamdamp installed; an unreachable scheduler fails after {_TIMEOUT_PLACEHOLDER} s)
  SLURM/PBS    dask-jobqueue (pip install dask-jobqueue) submits the workers as batch jobs:
               SLURMCluster(cores=1, processes=1, memory="2GB").scale(jobs=32) (or PBSCluster) in a
               process that stays alive; pass its scheduler_address to --scheduler
               (a complete script: docs/material-from-grains.md)

faults:
  A failing case is recorded (status "failed" and its error) and the others go on; a task whose
  worker dies is run again from its folder's checkpoint. --resume skips finished cases, continues
  interrupted ones and refuses a changed spec (naming the keys); without it an existing non-empty
  OUTDIR is refused.

examples:
  beamdamp material from-grains examples/glass_beads_30kPa.toml -o campaigns/glass
  beamdamp material from-grains examples/glass_beads_30kPa_quick.toml -o campaigns/quick --workers 2
  beamdamp material from-grains examples/glass_beads_30kPa.toml -o campaigns/glass --resume
  beamdamp material fit campaigns/glass --force      (the fit again, no DEM; --model to force a law)
  beamdamp material from-grains examples/glass_beads_30kPa.toml -o /shared/glass --scheduler tcp://head:8786
"""


def register(subparsers) -> None:
    """Add `material` with its sub-command `from-grains` to the beamdamp parser."""
    parser = subparsers.add_parser(
        "material",
        help="build a granular material (material.toml) from DEM campaigns",
        description="Material laws from simulations of the grains.",
    )
    sub = parser.add_subparsers(dest="material_command", required=True, metavar="SUBCOMMAND")
    grains = sub.add_parser(
        "from-grains",
        help="DEM amplitude campaign on dask.distributed -> campaign.json (+ material.toml)",
        description="Run the DEM cyclic-shear experiment (as `beamdamp dem shear`) over the confining states,\n"
        "strain amplitudes and seeds of a grain spec, in parallel on a dask.distributed cluster, and\n"
        "summarise the amplitude dependence of the loss factor eta and the secant modulus G_secant.",
        epilog=EPILOG,
        formatter_class=_SpecHelpFormatter,
    )
    grains.add_argument("spec", help='grain spec, a TOML file (format = "beamdamp-grains/1", keys below)')
    grains.add_argument("-o", "--output", required=True, metavar="OUTDIR", help="campaign folder to create")
    grains.add_argument("--scheduler", metavar="ADDRESS",
                        help="connect to this running dask scheduler (tcp://host:port) instead of a LocalCluster")
    grains.add_argument("--workers", type=int, metavar="K",
                        help="worker processes of the LocalCluster (default: os.cpu_count(); ignored with --scheduler)")
    grains.add_argument("--resume", action="store_true",
                        help="continue the campaign in OUTDIR: skip finished cases, resume interrupted ones")
    grains.add_argument("--quiet", action="store_true", help="no progress bar and no per-case lines")
    grains.set_defaults(func=from_grains_handler)
    refit = sub.add_parser(
        "fit",
        help="refit material.toml (+ plots) from a campaign folder, without rerunning the DEM",
        description="Fit the law across amplitudes again to the finished cases of a campaign folder written by\n"
        "`beamdamp material from-grains` (its campaign.json and runs/), and write OUTDIR/material.toml and\n"
        "OUTDIR/plots/. The candidates (dahl, masing, masing-split) and their per-amplitude misfits are printed;\n"
        "auto takes the candidate with the fewest parameters that holds eta and G_secant within 10 %,\n"
        "else the one with the smallest largest misfit (docs/material-from-grains.md).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    refit.add_argument("outdir", metavar="OUTDIR", help="campaign folder (holds campaign.json)")
    refit.add_argument("--model", default="auto", metavar="MODEL",
                       help="auto (default), or force one candidate: dahl, masing, masing-split")
    refit.add_argument("--force", action="store_true", help="replace an existing OUTDIR/material.toml")
    refit.set_defaults(func=fit_handler)


def _print_fit(fit: dict) -> int:
    """Print a fit_material result; returns the exit code (0, or 1 when the fit failed)."""
    for line in fit.get("excluded", []):
        print(f"warning: left out of the fit (its loop belongs to another pressure): {line}", file=sys.stderr)
    if "skipped" in fit:
        print(f"material fit skipped: {fit['skipped']}")
        return 0
    if "failed" in fit:
        print(f"material fit failed: {fit['failed']}", file=sys.stderr)
        return 1
    print(fit["misfits"])
    print(f"model: {fit['reason']}")
    for line in fit["warnings"]:
        print(f"warning: {line}", file=sys.stderr)
    print(f"material ({fit['model']} law): {fit['material']}, plots: {fit['plots']}/")
    return 0


def fit_handler(args) -> int:
    import json
    from pathlib import Path

    from dem.campaign import fit_material

    path = Path(args.outdir) / "campaign.json"
    if not path.is_file():
        print(f"beamdamp material fit: error: OUTDIR: {args.outdir} is not a campaign folder (no campaign.json)",
              file=sys.stderr)
        return 2
    if (Path(args.outdir) / "material.toml").exists() and not args.force:
        print(f"beamdamp material fit: error: {Path(args.outdir) / 'material.toml'} exists (use --force to replace it)",
              file=sys.stderr)
        return 2
    fit = fit_material(json.loads(path.read_text()), args.outdir, overwrite=True, model=args.model,
                       source=f"beamdamp material fit (model {args.model})")
    return _print_fit(fit)


def from_grains_handler(args) -> int:
    import os

    from dem.campaign import estimate_campaign, fit_material, read_spec, run_campaign, summary_text

    spec = read_spec(args.spec)
    tty = sys.stderr.isatty()
    log = (lambda *a, **k: None) if args.quiet else (lambda line: print(line, flush=True))
    workers = None if args.scheduler else (args.workers or os.cpu_count() or 1)
    est = estimate_campaign(spec, workers or 1)
    log(f"estimate: {est['preparations']} preparations and {est['cases']} cases, {est['total_steps']:.3g} steps, "
        f"~{est['cpu_s'] / 60:.1f} CPU-min" + (f", ~{est['wall_s'] / 60:.1f} min on {workers} workers" if workers else "")
        + " (compilation not counted; --resume skips what is done)")
    try:
        campaign = run_campaign(spec, args.output, scheduler=args.scheduler, workers=args.workers,
                                resume=args.resume, progress=tty and not args.quiet, log=log)
    except ConnectionError as error:
        print(f"beamdamp {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as error:  # the runs keep their checkpoints: say how to continue
        raise KeyboardInterrupt(f"{error or 'interrupted'}; continue with: beamdamp material from-grains "
                                f"{args.spec} -o {args.output} --resume") from None
    fit = fit_material(campaign, args.output, overwrite=args.resume)
    print(summary_text(campaign))
    print(f"runs: {args.output}/runs/, campaign: {args.output}/campaign.json")
    code = _print_fit(fit)
    failed = sum(c.get("status") != "done" for c in campaign["cases"])
    if failed:
        print(f"{failed} of {len(campaign['cases'])} cases not done (errors in campaign.json); "
              f"rerun with --resume to retry them", file=sys.stderr)
        code = 1
    return code
