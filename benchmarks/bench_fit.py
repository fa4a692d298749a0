"""Benchmark: calibration of a 5-cycle x 2000-sample loop (target: under 2 s on the project machine).

Measured side by side in one run, on the same noisy loop (nominal paper parameters, 0.5 % noise):
- one model evaluation (DahlLaw.stress_history over the 10 001 samples), the unit of cost;
- the energy-matched initial guess alone (Appendix A3 grid, 61 values of mu_D);
- the full fit, `constitutive.fit.fit_loop` (guess + bounded least squares + Jacobian statistics);
- read CSV + fit + write material.toml (what `beamdamp calibrate` does, without plots);
- the dahl-pressure model: the old pure-Python walk of the path (one
  PressureDahlLaw.update(..., backend="numpy") per sample, what stress_history did before its
  Numba kernel), PressureDahlLaw.stress_history (the Numba path kernel, what the fit calls), and a
  full dahl-pressure fit;
- the paper's refinement (Matlab fminsearch = Nelder-Mead on the cost C) from the same guess,
  as the baseline the least-squares refinement replaces.
Medians over --repeat runs; prints a markdown table with ratios and the machine load.

    python benchmarks/bench_fit.py [--repeat 5] [--samples 2000]

(--samples: per cycle; the test suite's smoke run uses fewer, its timings are not read.)
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from constitutive import DahlLaw
from constitutive.fit import _initial_guess, _prepare, _window_energy, fit_loop, relative_rmse
from constitutive.loopdata import LoopData, read_loop
from constitutive.material import write_material

NOMINAL = dict(G_E=2.3e9, G_D=9.7e9, mu_D=0.24, P=929e6)


def make_loop(cycles=5, samples=2000, noise=0.005, seed=0) -> LoopData:
    g = 0.15 * np.sin(2 * np.pi * np.linspace(0.0, cycles, cycles * samples + 1))
    tau = DahlLaw(**NOMINAL).stress_history(g)
    tau = tau + noise * np.sqrt(np.mean(tau**2)) * np.random.default_rng(seed).standard_normal(tau.size)
    return LoopData(gamma=g, tau=tau)


def timed(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def nelder_mead(loop):
    """The paper's refinement: simplex minimisation of C from the energy-matched guess."""
    problem, cycles, *_ = _prepare(loop, "dahl", 929e6, 1, False, None)
    guess, _ = _initial_guess(problem, _window_energy(problem.gamma[problem.start:], problem.tau, len(cycles) - 1))
    scale = np.array([guess["mu_D"], guess["G_D"], guess["G_E"]])

    def cost(x):
        mu_D, G_D, G_E = np.abs(x) * scale
        tau = DahlLaw(G_E=G_E, G_D=G_D, mu_D=mu_D, P=929e6).stress_history(problem.gamma)[problem.start:]
        return relative_rmse(problem.tau, tau)

    res = minimize(cost, np.ones(3), method="Nelder-Mead", options={"xatol": 1e-8, "fatol": 1e-12, "maxfev": 5000})
    mu_D, G_D, G_E = np.abs(res.x) * scale
    return {"mu_D": mu_D, "G_D": G_D, "G_E": G_E}, res.nfev


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--samples", type=int, default=2000, help="samples per cycle of the loop (default 2000)")
    args = parser.parse_args(argv)
    loop = make_loop(samples=args.samples)
    law = DahlLaw(**NOMINAL)
    fit_loop(loop, pressure=929e6)  # compile / warm caches once
    t_eval, _ = timed(lambda: law.stress_history(loop.gamma), max(args.repeat, 20))

    def guess_only():
        problem, cycles, *_ = _prepare(loop, "dahl", 929e6, 1, False, None)
        return _initial_guess(problem, _window_energy(problem.gamma[problem.start:], problem.tau, len(cycles) - 1))

    t_guess, _ = timed(guess_only, args.repeat)
    t_fit, result = timed(lambda: fit_loop(loop, pressure=929e6), args.repeat)
    t_nm, (nm, nm_nfev) = timed(lambda: nelder_mead(loop), max(1, args.repeat // 2))
    with tempfile.TemporaryDirectory() as folder:
        csv = Path(folder) / "loop.csv"
        np.savetxt(csv, np.column_stack([loop.gamma, loop.tau]), delimiter=",", header="gamma,tau", comments="")

        def end_to_end():
            data = read_loop(csv)
            fitted = fit_loop(data, pressure=929e6)
            write_material(Path(folder) / "m.toml", fitted.law, fit=fitted.fit_table(), overwrite=True)

        t_e2e, _ = timed(end_to_end, args.repeat)
    # the pressure-coupled model: the law's Numba path against the old pure-Python walk (baseline)
    from constitutive import PressureDahlLaw

    plaw = PressureDahlLaw(G_E=1.0e9, G_D=4.0e9, mu_D=0.26, P0=2.2e8, R=4.49e9)

    def python_walk(gamma):
        """The baseline: the numpy reference stepped sample by sample in Python."""
        state, out = plaw.initial_state(()), np.empty(gamma.size)
        for i, gi in enumerate(gamma):
            out[i], _, state = plaw.update(state, np.asarray(gi), backend="numpy")
        return out

    t_pwalk, tau_walk = timed(lambda: python_walk(loop.gamma), 1)
    plaw.stress_history(loop.gamma)  # compile / load the cache
    t_plaw, tau_p = timed(lambda: plaw.stress_history(loop.gamma), max(args.repeat, 20))
    walk_err = float(np.max(np.abs(tau_p - tau_walk)) / np.max(np.abs(tau_walk)))
    ploop = LoopData(gamma=loop.gamma, tau=tau_p, P=plaw.P0 + plaw.R * loop.gamma**2)
    t_pfit, presult = timed(lambda: fit_loop(ploop, model="dahl-pressure"), args.repeat)
    perr = max(abs(presult.parameters[k] / getattr(plaw, k) - 1) for k in ("mu_D", "G_D", "G_E"))
    err = lambda p: max(abs(p[k] / NOMINAL[k] - 1) for k in ("mu_D", "G_D", "G_E"))
    load = os.getloadavg()
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"loop: 5 cycles x {args.samples} samples ({loop.gamma.size} samples), 0.5 % noise, fit of cycles 2-5; "
          f"median of {args.repeat}\n")
    print("| step | wall time (s) | ratio to one model evaluation | max rel. parameter error |")
    print("|---|---|---|---|")
    print(f"| one model evaluation (stress_history) | {t_eval:.2e} | 1 | |")
    print(f"| energy-matched initial guess | {t_guess:.3f} | {t_guess / t_eval:.0f} | |")
    print(f"| full fit, fit_loop (target < 2 s) | {t_fit:.3f} | {t_fit / t_eval:.0f} | {err(result.parameters):.1e} |")
    print(f"| read CSV + fit + write material.toml | {t_e2e:.3f} | {t_e2e / t_eval:.0f} | |")
    print(f"| baseline: guess + Nelder-Mead on C ({nm_nfev} evaluations) | {t_nm:.3f} | {t_nm / t_eval:.0f} | {err(nm):.1e} |")
    print(f"| dahl-pressure baseline: Python walk, update(backend='numpy') per sample | {t_pwalk:.3f} | {t_pwalk / t_eval:.0f} | |")
    print(f"| dahl-pressure: PressureDahlLaw.stress_history (Numba path kernel, used by the fit) | {t_plaw:.2e} | {t_plaw / t_eval:.1f} | |")
    print(f"| dahl-pressure: full fit (noise-free loop of the law) | {t_pfit:.3f} | {t_pfit / t_eval:.0f} | {perr:.1e} |")
    print(f"\nfull fit / baseline = {t_fit / t_nm:.2f}; least-squares model evaluations: {result.nfev} (+ Jacobians)")
    print(f"pressure law: Python walk / stress_history = {t_pwalk / t_plaw:.0f} "
          f"(max difference {walk_err:.1e} of max |tau|)")
    return {"t_fit": t_fit, "t_nm": t_nm, "t_eval": t_eval, "t_guess": t_guess, "t_pfit": t_pfit,
            "t_pwalk": t_pwalk, "t_plaw": t_plaw}


if __name__ == "__main__":
    main()
