"""``beamdamp simulate SCENE -o OUTDIR``: run a sandwich-beam scene."""

from __future__ import annotations

import argparse

DESCRIPTION = """\
Run a sandwich-beam scene (TOML, format 1): build the layerwise beam, run the scene's
[analysis] and write OUTDIR/summary.json plus the files listed below. The printout gives the
model, the core law, the fidelity (which model answered and its expected error) and the
headline numbers; summary.json has all of them. SI units throughout (m, Pa, kg/m^3, Hz, N, s).
References: docs/beam.md (scenes, linear cores), docs/granular-core.md (granular cores).

analyses ([analysis] type = ...):
  modal       frequencies and loss factors of the lowest modes (complex modes for a
              viscoelastic core). With amplitudes = [...] (m, tip of a cantilever) and a
              granular core (dahl, file, granular): frequency and loss factor versus amplitude
              per mode, equivalent-linear or transient ([model] fidelity); the printed linear
              modes are then the G_T small-amplitude limit (loss factor -> 0), the answer is
              the amplitude table and each mode's peak loss factor.
                beamdamp simulate examples/ss_benchmark.toml -o out-ss
                beamdamp simulate examples/granular_cantilever.toml -o out-granular
              summary.json: modes[i].frequency_hz, .loss_factor, .kind, .curve (amplitude,
              frequency_hz, loss_factor), .peak_loss_factor; amplitude_definition
              files: modes/*.vtu + modes.pvd, modes.png, amplitude_curves.csv/.png
  frf         receptance (unit force) or transmissibility (base excitation) with half-power
              peaks; a granular core needs force = ... (N): the equivalent-linear response at
              that force level, transient_check = [Hz] compares it with the time domain.
                beamdamp simulate examples/elastomer_cantilever.toml -o out-frf
              summary.json: peaks (response_at, frequency_hz, loss_factor), transient_check
              files: frf.csv, frf.png, ods/*.vtu + ods.pvd (linear core)
  transient   nonlinear time response ([analysis.excitation] kind = initial-deflection,
              initial-velocity, harmonic-force, base-acceleration, sine-sweep, impulse);
              printed: the energy balance and, for a free decay, the decay table (amplitude,
              frequency, loss factor from the Hilbert envelope), for a forced run the steady
              cycle.
                beamdamp simulate examples/granular_cantilever_decay.toml -o out-decay
              summary.json: energy (work_in, kinetic, elastic, dissipated, algorithmic,
              balance_error), decay, steady, sweep_response
              files: transient.csv, transient/*.vtu + transient.pvd, response.png,
              decay_curves.png, core_loop.png, transient_checkpoint.npz; an interrupted run
              (Ctrl-C) writes a checkpoint and continues with --resume:
                beamdamp simulate examples/granular_cantilever_decay.toml -o out-decay --resume
  sweep       loss factor of a mode at target_amplitude versus a scene parameter (e.g. the
              confining pressure "materials.NAME.P"), and the value that maximises it.
                beamdamp simulate examples/granular_pressure_sweep.toml -o out-sweep
              summary.json: sweep (value, frequency_hz, loss_factor, xi), best (value,
              sampled_value, loss_factor, at_range_end)
              files: sweep.csv, sweep.png

every summary.json: scene, analysis, model (kind, elements, dofs, support), fidelity, law
(core material, model and parameters), files, timings_s, warnings (when any).
OUTDIR/manifest.json lists every file the run wrote; --force removes those (and only those).
  python -c "import json; print(json.load(open('out-ss/summary.json'))['modes'][0])"
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate", help="run a sandwich-beam scene (modal, frf, transient, sweep): summary.json, VTK, plots",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("scene", help="scene file (TOML), e.g. examples/ss_benchmark.toml")
    parser.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                        help="results folder (created; must be empty unless --force)")
    parser.add_argument("--force", action="store_true",
                        help="replace the files a previous run wrote in OUTDIR (those OUTDIR/manifest.json lists)")
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted transient in OUTDIR from OUTDIR/transient_checkpoint.npz "
                             "(the same scene; its files are kept)")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress bar or progress messages: only the results, warnings and errors")
    parser.set_defaults(func=handler)


def handler(args) -> int:
    from beamdamp.output.paths import check_output_path
    from beamdamp.output.summary import headline
    from beamdamp.runner import run
    from beamdamp.scene import load_scene

    check_output_path(args.output, "-o", folder=True)
    scene = load_scene(args.scene)
    if args.quiet and "progress" in scene.analysis:
        scene.analysis["progress"] = False
    # the header (and a kind = "auto" model choice) go out before the analysis runs (a transient
    # may take minutes); the headline then leaves out what was printed
    printed = []

    def log(line):
        print(line, flush=True)
        printed.append(line)

    summary = run(scene, args.output, force=args.force, resume=args.resume, log=None if args.quiet else log)
    lines = headline(summary, args.output)
    print("\n".join(line for line in lines if line not in printed))
    return 0
