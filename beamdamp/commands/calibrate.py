"""`beamdamp calibrate`: fit the reduced Dahl law to a shear loop and write material.toml."""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path

DESCRIPTION = """\
Fit the reduced law tau = tau_D + G_E gamma [+ G_NL gamma^3], with the Dahl element
d tau_D/d gamma = G_D [1 - tau_D sign(gamma_dot)/(mu_D P)]^n_D, to a measured or simulated shear
loop (paper Appendix A3: energy-matched initial guess over mu_D in [0.01, 10], then bounded
least squares on the relative RMSE C of Eq. A3_RMSE), and write the parameters, their standard
errors, the fit quality and the provenance to a material file.

INPUT is a CSV file with a header row naming the columns t, gamma, tau and optionally P
(SI: s, -, Pa, Pa; extra columns are ignored), or a DEM run folder (timeseries.csv + run.json).
The confining pressure P is --pressure if given, else the mean of the P column over the fitted
cycles, else run.json metrics.P_mean; the output says which. Cycles are found from the strain
reversals; the first --skip-cycles (default 1, the transient) are dropped and all others fitted.
"""

EPILOG = """\
examples:
  beamdamp calibrate runs/nominal -o material.toml
  beamdamp calibrate loop.csv --pressure 929e6 --plot fit.png --maps maps.png -o material.toml
  beamdamp calibrate runs/phi064 --model dahl-cubic --G-NL reynolds -o cubic.toml

exit codes: 0 success, 1 the fit did not converge (nothing written), 2 bad input or existing output.
"""


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "calibrate",
        help="fit the reduced Dahl law to a shear loop (CSV or DEM run folder), write material.toml",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("input", metavar="INPUT", help="CSV file (t, gamma, tau [, P]) or DEM run folder")
    parser.add_argument("-o", "--output", required=True, metavar="MATERIAL.toml", help="material file to write")
    parser.add_argument("--pressure", type=float, metavar="P",
                        help="confining pressure in Pa (> 0); default: mean of the P column, else run.json")
    parser.add_argument("--model", choices=("dahl", "dahl-cubic", "dahl-pressure"), default="dahl",
                        help="dahl: (mu_D, G_D, G_E) [default]; dahl-cubic: adds G_NL gamma^3; "
                             "dahl-pressure: Coulomb threshold mu_D (P0 + R gamma^2) from the measured P(t)")
    parser.add_argument("--skip-cycles", type=int, default=1, metavar="K",
                        help="transient cycles dropped before fitting (default 1; 0 fits all)")
    parser.add_argument("--free-n-D", action="store_true", help="also fit the Dahl exponent n_D (default: n_D = 1)")
    parser.add_argument("--G-NL", dest="G_NL", choices=("fit", "reynolds", "zero"), default=None,
                        help="cubic term G_NL: fit it (default of dahl-cubic), fix it to R G_T / 3P from the "
                             "Reynolds fit of P(gamma) (dahl-pressure: R G_T / 3P0, the law's nonlinear "
                             "elasticity), or zero (default of dahl and dahl-pressure)")
    parser.add_argument("--tau-column", default="tau", metavar="NAME",
                        help="column fitted as tau (default tau, the work-conjugate stress)")
    parser.add_argument("--plot", metavar="FIT.png", help="plot the data loop with the fitted model, its Dahl and linear parts")
    parser.add_argument("--maps", metavar="MAPS.png", help="plot RMSE maps in the (mu_D, G_E), (mu_D, G_D), (G_D, G_E) planes")
    parser.add_argument("--force", action="store_true", help="overwrite existing output files")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="no progress messages (the 'wrote' lines): only the fit report, warnings and errors")
    parser.set_defaults(func=run)


def _check_outputs(args) -> None:
    from beamdamp.output.paths import check_output_path

    for option, path in (("-o", args.output), ("--plot", args.plot), ("--maps", args.maps)):
        if path is not None:
            check_output_path(path, option)
        if path is not None and Path(path).exists() and not args.force:
            raise FileExistsError(17, "output exists (use --force to overwrite)", str(path))
    if args.skip_cycles < 0:
        raise ValueError(f"--skip-cycles: must be an integer >= 0, got {args.skip_cycles}")


def run(args) -> int:
    import numpy as np

    from beamdamp import __version__
    from constitutive.fit import FitError, fit_loop
    from constitutive.loopdata import check_units, read_loop
    from constitutive.material import write_material

    _check_outputs(args)
    if args.pressure is not None and not (np.isfinite(args.pressure) and args.pressure > 0.0):
        raise ValueError(f"--pressure: must be a finite value > 0 Pa, got {args.pressure}")
    loop = read_loop(args.input, tau_column=args.tau_column)
    for warning in check_units(loop, args.pressure):       # raises for a strain column in percent
        print(f"warning: {warning}", file=sys.stderr)
    try:
        result = fit_loop(loop, model=args.model, pressure=args.pressure, skip_cycles=args.skip_cycles,
                          free_n_D=args.free_n_D, G_NL=args.G_NL)
    except FitError as error:
        print(f"beamdamp calibrate: fit failed, nothing written: {error}", file=sys.stderr)
        return 1
    print(format_report(result))
    provenance = {
        "input": str(Path(args.input).resolve()),
        "input_file": "timeseries.csv" if Path(args.input).is_dir() else Path(args.input).name,
        "sha256": loop.sha256,
        "tau_column": loop.tau_column,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "version": __version__,
        "command": _command_line(args),
    }
    write_material(args.output, result.law, fit=result.fit_table(), provenance=provenance,
                   model=result.model, overwrite=args.force)
    say = (lambda line: None) if args.quiet else print
    say(f"wrote {args.output}")
    if args.plot:
        plot_fit(result, loop, args.plot)
        say(f"wrote {args.plot}")
    if args.maps:
        plot_maps(result, loop, args.maps)
        say(f"wrote {args.maps}")
    return 0


def _command_line(args) -> str:
    """The options that determined this calibration, as a reproducible command line."""
    parts = ["beamdamp calibrate", str(args.input), f"--model {args.model}", f"--skip-cycles {args.skip_cycles}"]
    if args.pressure is not None:
        parts.append(f"--pressure {args.pressure!r}")
    if args.free_n_D:
        parts.append("--free-n-D")
    if args.G_NL is not None:
        parts.append(f"--G-NL {args.G_NL}")
    if args.tau_column != "tau":
        parts.append(f"--tau-column {args.tau_column}")
    parts.append(f"-o {args.output}")
    return " ".join(parts)


def format_report(result) -> str:
    """A short text table: parameters with standard errors, RMSE, pressure source, loop metrics."""
    units = {"mu_D": "-", "G_D": "Pa", "G_E": "Pa", "G_NL": "Pa", "n_D": "-"}
    start, end = result.window
    lines = [
        f"model {result.model}: fitted cycles {result.skip_cycles + 1}-{len(result.cycles)} of {len(result.cycles)} "
        f"(samples {start}..{end})",
        f"P = {result.pressure:.4g} Pa ({result.pressure_source})"
        + ("; the law's threshold is mu_D (P0 + R gamma^2)" if result.model == "dahl-pressure" else ""),
        f"  {'parameter':<10}{'value':>13}  {'std. error':>10}  unit",
    ]
    law = result.law
    for name in ("mu_D", "G_D", "G_E", "G_NL", "n_D"):
        value = getattr(law, name, None)
        if value is None:
            continue
        if name in result.stderr:
            err = f"{result.stderr[name]:10.3g}"
        else:
            err = f"{'(fixed)':>10}"
        lines.append(f"  {name:<10}{value:13.5g}  {err}  {units[name]}")
    lines.append(f"RMSE C (Eq. A3) = {100 * result.rmse:.3g} %   (initial guess {100 * result.initial_rmse:.3g} %)")
    lines.append(f"G_T = {result.G_T:.4g} Pa, xi = {result.xi:.4g}, Psi = {result.Psi:.4g}, gamma_m = {result.gamma_m:.4g}")
    if result.G_NL_source:
        lines.append(f"G_NL: {result.G_NL_source}")
    if result.reynolds is not None:
        r = result.reynolds
        lines.append(f"Reynolds fit P = P0 + R gamma^2: P0 = {r.P0:.4g} Pa, R = {r.R:.4g} +- {r.R_stderr:.2g} Pa, "
                     f"rho = R gamma_m^2/3P = {r.rho:.4g}")
    if result.metrics_data:
        lines.append(f"  {'loop':<6}{'E_diss J/m^3':>14}{'E_stored J/m^3':>16}{'eta':>8}{'tau_m Pa':>12}")
        for label, m in (("data", result.metrics_data), ("model", result.metrics_model)):
            lines.append(f"  {label:<6}{m['e_diss']:14.4g}{m['e_stored']:16.4g}{m['eta']:8.4f}{m['tau_m']:12.4g}")
    for warning in result.warnings:
        lines.append(f"warning: {warning}")
    return "\n".join(lines)


def _model_parts(result, loop):
    """Strain window, data, model total, and its Dahl and elastic parts on the fitted samples."""
    from constitutive.fit import fitted_stress
    from constitutive.integrate import reduced_stress

    start, end = result.window
    g = loop.gamma[start : end + 1]
    tau_model = fitted_stress(result, loop)
    elastic = reduced_stress(0.0, g, result.law.G_E, result.law.G_NL)
    return g, loop.tau[start : end + 1], tau_model, tau_model - elastic, elastic


def plot_fit(result, loop, path) -> None:
    """Data loop with the fitted model, its Dahl part tau_D and its elastic part (like paper Fig. 3d)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g, tau, model, dahl, elastic = _model_parts(result, loop)
    fig, ax = plt.subplots(figsize=(5.5, 4.2), constrained_layout=True)
    ax.plot(g, tau / 1e6, color="0.55", lw=2.5, label="data")
    ax.plot(g, dahl / 1e6, ":", color="purple", lw=1.5, label=r"Dahl part $\tau_D$")
    label = r"elastic part $G_E\gamma$" + (r" + $G_{NL}\gamma^3$" if result.law.G_NL > 0 else "")
    ax.plot(g, elastic / 1e6, "-", color="tab:blue", lw=1.2, label=label)
    ax.plot(g, model / 1e6, "--", color="tab:red", lw=1.5, label=f"model ({result.model}), C = {100 * result.rmse:.2g} %")
    ax.set_xlabel(r"shear strain $\gamma$")
    ax.set_ylabel(r"shear stress $\tau$ (MPa)")
    ax.set_title(rf"$\mu_D$ = {result.law.mu_D:.3g}, $G_D$ = {result.law.G_D / 1e9:.3g} GPa, "
                 rf"$G_E$ = {result.law.G_E / 1e9:.3g} GPa", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _map_axis(result, name, values):
    """Axis values, label and optimum position of one map axis."""
    optimum = result.parameters[name]
    if optimum > 0.0:
        return values / optimum, f"{name} / {optimum:.3g}", 1.0
    return values / 1e9, f"{name} (GPa; optimum 0)", 0.0


def plot_maps(result, loop, path, n: int = 31, span: float = 0.5) -> None:
    """RMSE C maps in the three planes of (mu_D, G_D, G_E), scaled by the optimum (paper Fig. 3a-c)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from constitutive.fit import rmse_map

    planes = (("mu_D", "G_E"), ("mu_D", "G_D"), ("G_D", "G_E"))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    for ax, (x, y) in zip(axes, planes):
        vx, vy, C = rmse_map(result, loop, x, y, span=span, n=n)
        # scaled by the optimum like the paper; a parameter whose optimum is 0 is shown in its units
        (sx, lx, ox), (sy, ly, oy) = (_map_axis(result, name, v) for name, v in ((x, vx), (y, vy)))
        im = ax.pcolormesh(sx, sy, 100 * C, shading="auto", cmap="viridis")
        levels = np.geomspace(max(100 * C.min(), 1e-3), 100 * C.max(), 8)
        if levels[-1] > levels[0]:
            ax.contour(sx, sy, 100 * C, levels=levels, colors="w", linewidths=0.5)
        ax.plot([ox], [oy], "r+", ms=10)
        ax.set_xlabel(lx)
        ax.set_ylabel(ly)
        fig.colorbar(im, ax=ax, label="C (%)")
    fig.suptitle(f"RMSE C (Eq. A3) around the optimum, model {result.model}", fontsize=10)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
