"""Speed and accuracy of the granular-core analyses (issue 7), for the example cantilever.

Measures, side by side in one run (ratios are what to compare on a loaded machine):

1. accuracy: loss factor and frequency versus tip amplitude from the equivalent-linear model and
   from transient free decays (Hilbert envelope), their difference as a function of xi;
   writes beamdamp/nonlinear/trade.json (read by ``fidelity = "auto"``; ``trade_table``, with the
   command, commit and date that produced it);
2. time step: transient loss factor versus steps per period (energy-consistent theta and HHT),
   and the second-order convergence of the scheme on a nearly linear core;
3. element count: equivalent-linear loss factor and frequency versus the number of elements;
4. speed: transient of a 100-element beam (ms per step including Newton, 1e4 steps, the scene
   defaults) as ``simulate`` runs it (compiled runs of steps), against the compiled single step
   driven by Newmark.step, the Python Newton loop (same equations) and scipy's sparse LU as the
   Newton solver (baselines), interleaved, with a cost breakdown; equivalent-linear curves of
   30 amplitudes x 3 modes.

Usage::

    python benchmarks/bench_granular.py            # everything (~2-4 min on a quiet machine)
    python benchmarks/bench_granular.py --quick    # smaller sizes, for a smoke run
    python benchmarks/bench_granular.py --trade-only   # only the accuracy part: trade.json (~1 min)

Writes docs/granular-core/summary.json (binned tables), docs/granular-core/*.png,
beamdamp/nonlinear/trade.json (read by fidelity = "auto") and runs/bench_granular.json (every
window; not committed).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "granular-core"
TRADE_FILE = ROOT / "beamdamp" / "nonlinear" / "trade.json"


def load_example(elements: int):
    from beamdamp.scene import MODELS, load_scene

    scene = load_scene(ROOT / "examples" / "granular_cantilever.toml")
    scene.model["elements"] = elements
    return scene, MODELS["beam1d"].build(scene), scene.core.law


def free_decay(core, amplitude, periods, spp, theta=0.005, alpha=-0.05):
    from beamdamp.nonlinear.transient import linear_shape, simulate

    beam, law = core.beam, core.law
    shape, f = linear_shape(beam, law, 1)
    return simulate(core, shape * amplitude, np.zeros(beam.n), None, 1.0 / (f * spp), periods * spp,
                    theta=theta, alpha=alpha, probes=beam.deflection_operator([beam.reference_point]))


def accuracy(core, starts, periods, spp):
    """EL versus transient free decay: rows with amplitude, xi, eta/f of both, differences."""
    from beamdamp.damping import envelope_decay
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves
    from beamdamp.nonlinear.fidelity import xi

    rows, t_tr, n_steps = [], 0.0, 0
    for A0 in starts:
        res = free_decay(core, A0, periods, spp)
        t_tr += res["wall_s"]
        n_steps += periods * spp
        # drop two periods: the first cycles after the virgin-loading start decay faster
        for d in envelope_decay(res["t"], res["w"][:, 0], trim_periods=2.0):
            rows.append({"start": A0, "amplitude": d["amplitude"], "f_tr": d["frequency_hz"],
                         "periods": d["time"] * d["frequency_hz"],
                         "eta_tr": d["loss_factor"],
                         "algorithmic_share": res["newmark"].energy().algorithmic / res["newmark"].energy().work_in})
    rows.sort(key=lambda r: r["amplitude"])
    t0 = time.perf_counter()
    el = amplitude_curves(core, [r["amplitude"] for r in rows], modes=[1])[0]
    t_el = time.perf_counter() - t0
    for r, e in zip(rows, el):
        r.update(f_el=e["frequency_hz"], eta_el=e["loss_factor"], gamma_max=e["gamma_max"],
                 xi=float(xi(core.law, e["gamma_max"])),
                 d_eta=e["loss_factor"] / r["eta_tr"] - 1.0, d_f=e["frequency_hz"] / r["f_tr"] - 1.0)
    return rows, {"transient_s": t_tr, "transient_steps": n_steps, "equivalent_linear_s": t_el,
                  "equivalent_linear_points": len(rows)}


XI_EDGES = (0.005, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 100.0)
SETTLED = 5.0     # periods after the release: the first cycles still remember the virgin start


def binned(rows, settled_only: bool):
    """Accuracy rows grouped by xi: median and largest |difference| of eta and f per bin."""
    out = []
    sel = [r for r in rows if r["periods"] >= SETTLED] if settled_only else rows
    for lo, hi in zip(XI_EDGES[:-1], XI_EDGES[1:]):
        b = [r for r in sel if lo <= r["xi"] < hi]
        if not b:
            continue
        de = np.array([r["d_eta"] for r in b])
        df = np.array([r["d_f"] for r in b])
        out.append({"xi_lo": lo, "xi_hi": hi, "n": len(b), "xi": float(np.sqrt(lo * hi)),
                    "d_eta_median": float(np.median(de)), "d_eta": float(de[np.argmax(np.abs(de))]),
                    "d_f": float(df[np.argmax(np.abs(df))]),
                    "eta_tr_median": float(np.median([r["eta_tr"] for r in b])),
                    "amplitude_median": float(np.median([r["amplitude"] for r in b]))})
    return out


def provenance(argv) -> dict:
    """What produced a measurement: the command, the commit of the code (``-dirty`` with
    uncommitted changes to tracked files, ``unknown`` outside a git checkout) and the UTC date."""
    def git(*args):
        try:
            return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                                  timeout=30, check=True).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None

    commit = git("rev-parse", "HEAD") or "unknown"
    if commit != "unknown" and git("status", "--porcelain", "--untracked-files=no"):
        commit += "-dirty"
    return {"command": " ".join(["python", "benchmarks/bench_granular.py", *argv]), "commit": commit,
            "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}


def trade_table(elements=40, starts=(3e-6, 1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3), periods=25, spp=200, argv=()):
    """The measured equivalent-linear error (trade.json, read by ``fidelity = "auto"``): free decays of
    the example cantilever from each start amplitude (m), their settled envelope windows against the
    equivalent-linear curve, binned by xi; with the settings and provenance that produced it.
    Returns (table, every window, cost)."""
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.fidelity import TRADE_FORMAT

    made_by = provenance(argv)          # the code as it is when the measurement starts
    _, beam, law = load_example(elements)
    rows, cost = accuracy(CoreBeam(beam, law), starts, periods, spp)
    table = {"format": TRADE_FORMAT,
             "source": f"benchmarks/bench_granular.py: examples/granular_cantilever.toml, {elements} elements, "
                       f"transient free decays (energy-consistent, theta = 0.005, {spp} steps per period), "
                       "peak-envelope windows (beamdamp.damping.envelope_decay) at least "
                       f"{SETTLED:g} periods after the release, against the equivalent-linear mode 1",
             "provenance": made_by,
             "settings": {"scene": "examples/granular_cantilever.toml", "elements": elements, "mode": 1,
                          "start_amplitudes_m": list(starts), "periods": periods, "steps_per_period": spp,
                          "theta": 0.005, "settled_after_periods": SETTLED, "xi_edges": list(XI_EDGES)},
             "rows": binned(rows, True)}
    return table, rows, cost


def time_step_study(core, A0, periods):
    from beamdamp.damping import envelope_decay

    out = []
    for label, theta, alpha in (("energy-consistent theta=0.005", 0.005, None),
                                ("energy-consistent theta=0.02", 0.02, None),
                                ("energy-consistent theta=0", 0.0, None),
                                ("hht alpha=-0.05", None, -0.05)):
        for spp in (50, 100, 200, 400):
            res = free_decay(core, A0, periods, spp, theta=theta, alpha=alpha)
            e = res["newmark"].energy()
            d = envelope_decay(res["t"], res["w"][:, 0], trim_periods=2.0)
            mid = min(d, key=lambda r: abs(r["amplitude"] - 0.5 * A0)) if d else {}
            out.append({"scheme": label, "steps_per_period": spp,
                        "dissipated_share": e.dissipated / e.work_in,
                        "algorithmic_share": e.algorithmic / e.work_in,
                        "balance_error": e.balance_error,
                        "eta_at_half": mid.get("loss_factor"), "amplitude": mid.get("amplitude"),
                        "newton_mean": float(res["newton"].mean()), "ms_per_step": 1e3 * res["wall_s"] / (periods * spp)})
    return out


def order_study(beam):
    """Tip deflection after 1.25 periods (a zero crossing: the phase error shows at first order
    there, at a peak only at second), nearly linear core (P -> large), dt halving."""
    from constitutive import DahlLaw

    from beamdamp.nonlinear.core import CoreBeam

    law = DahlLaw(G_E=18e6, G_D=39e6, mu_D=0.14, P=1e12)
    core = CoreBeam(beam, law)
    tips = {}
    from beamdamp.nonlinear.transient import linear_shape, simulate

    shape, f = linear_shape(beam, law, 1)
    for spp in (24, 48, 96, 192, 384):
        res = simulate(core, shape * 1e-4, np.zeros(beam.n), None, 1.0 / (f * spp), 5 * spp // 4, theta=0.0,
                       probes=beam.deflection_operator([beam.reference_point]))
        tips[spp] = float(res["w"][-1, 0])
    ref = tips[384]
    errs = {k: abs(v - ref) for k, v in tips.items() if k != 384}
    ks = sorted(errs)
    orders = [float(np.log2(errs[a] / errs[b])) for a, b in zip(ks[:-1], ks[1:])]
    return {"steps_per_period": ks, "error_m": [errs[k] for k in ks], "orders": orders}


def element_study(amplitudes):
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves

    out = []
    for n in (5, 10, 20, 40, 80, 160):
        scene, beam, law = load_example(n)
        c = amplitude_curves(CoreBeam(beam, law), amplitudes, modes=[1, 2])
        out.append({"elements": n, **{f"mode{m + 1}_A{a:g}": {"f": r["frequency_hz"], "eta": r["loss_factor"]}
                                     for m in range(2) for a, r in zip(amplitudes, c[m])}})
    return out


def _piece_timers(point):
    """Numba loops that time one piece of the compiled Newton step m times (no dispatch in the
    timing); ``point`` the law's point kernel."""
    from numba import njit

    from beamdamp.nonlinear import kernels as K

    @njit
    def residual(B, Bt, base, u, g, tau_w, Btau, Ad, p, g0, z0, z1, m):
        nq = g0.size
        for _ in range(m):
            K.csr_matvec(B[0], B[1], B[2], u, g)
            for q in range(nq):
                td, t, psi, d = point(p, q, g0[q], g[q], z0, z1)
                tau_w[q] = td + t + psi + d
            K.csr_matvec(Bt[0], Bt[1], Bt[2], tau_w, Btau)
            K.band_matvec(base, u, Ad)

    @njit
    def factor(base, S, tan2, ab, m):
        flat, bflat = ab.reshape(-1), base.reshape(-1)
        for _ in range(m):
            flat[:] = bflat
            K.add_core_band(S[0], S[1], S[2], S[3], S[4], 0.5, tan2, flat)
            K.band_cholesky(ab)

    @njit
    def solve(ab, x, m):
        for _ in range(m):
            K.band_solve(ab, x)

    @njit
    def per_step(band_M, band_Kf, u, y, m):         # K_faces v_n, K_faces u, M v: once per step
        for _ in range(m):
            K.band_matvec(band_Kf, u, y)
            K.band_matvec(band_Kf, u, y)
            K.band_matvec(band_M, u, y)

    return residual, factor, solve, per_step


def _breakdown(core, u0, n_newton, n_factor, total_ms):
    """ms per step of each piece of the compiled step, times its count per step; the rest is the
    run kernel's own loops (kinematics, energy accounts, records) and Python between chunks."""
    residual, factor, solve, per_step = _piece_timers(core.kernel.point)
    n, nq = core._n, core.w.size
    ops = core._ops
    B, Bt = (ops.B_p, ops.B_i, ops.B_x), (ops.Bt_p, ops.Bt_i, ops.Bt_x)
    z0 = np.zeros((nq, core.kernel.n_internal))
    u = u0[core.perm]
    g0 = core.B @ u0
    base = core.band(np.zeros(nq), 4e9, 0.0, 0.5)
    args_r = (B, Bt, base, u, np.empty(nq), np.empty(nq), np.empty(n), np.empty(n), core.kernel.params, 0.9 * g0, z0,
              z0.copy())
    args_f = (base, core.scatter, np.full(nq, 1e6), base.copy())
    ab = core.band(np.full(nq, 1e6), 4e9, 0.0, 0.5)
    from beamdamp.nonlinear.kernels import band_cholesky

    band_cholesky(ab)
    args_s = (ab, np.random.default_rng(0).normal(size=n))
    args_p = (core.band_M, core.band_Kf, u, np.empty(n))

    def clock(fn, args, m=2000):
        fn(*args, 2)
        best = np.inf
        for _ in range(5):
            t = time.perf_counter()
            fn(*args, m)
            best = min(best, (time.perf_counter() - t) / m * 1e3)
        return best

    parts = {"residual: B u, law at the core points, B^T tau, A delta (band)": clock(residual, args_r) * (n_newton + 1),
             "Newton matrix: band of the core part + banded Cholesky": clock(factor, args_f) * n_factor,
             "banded solve": clock(solve, args_s) * n_newton,
             "per step: K_faces v_n, K_faces u, M v (band products)": clock(per_step, args_p)}
    parts["rest: kinematics, energy accounts, records, Python between chunks"] = max(total_ms - sum(parts.values()), 0.0)
    return parts


def speed(n_steps, rounds=5):
    """ms per step of a 100-element beam, interleaved in rounds (this machine's speed drifts):
    the product (``simulate``: compiled runs of steps, energy accounts and records included)
    against the compiled single step driven by Newmark.step (the product before 2026-12-16
    session 4), the Python Newton loop of the tests' reference (same equations) and a scipy sparse-LU
    Newton solve (baseline)."""
    import dataclasses

    import sys

    from beamdamp.newmark import energy_consistent, integrate

    sys.path.insert(0, str(ROOT / "tests" / "granular"))
    from reference_newmark import Structure, default_solver, reference    # the Python Newton loops
    from beamdamp.nonlinear.core import CoreBeam
    from beamdamp.nonlinear.equivalent_linear import amplitude_curves
    from beamdamp.nonlinear.transient import linear_shape, simulate

    scene, beam, law = load_example(100)
    core = CoreBeam(beam, law)
    shape, f = linear_shape(beam, law, 1)
    dt = 1.0 / (200 * f)                      # the scene default: 200 steps per period, theta 0.005, rtol 1e-7
    u0 = shape * 1e-3
    probes = beam.deflection_operator([beam.reference_point])
    s = core.structure()
    Kf, B, w = beam.K_faces, beam.B_core, beam.w_core

    def sparse_solver(M, C, tangent, c_m, c_c, c_k):
        J = c_m * beam.M + c_k * (Kf + B.T @ (B.multiply((w * tangent)[:, None])))
        return default_solver(J, None, 0 * J, 1.0, 0.0, 0.0)

    def run_simulate(n, rtol=1e-7):
        t0 = time.perf_counter()
        r = simulate(core, u0, 0 * u0, None, dt, n, theta=0.005, rtol=rtol, probes=probes, point=0)
        return 1e3 * (time.perf_counter() - t0) / n, r

    def run_steps(structure, n, rtol=1e-7, **newton):
        t0 = time.perf_counter()
        r = integrate(structure, u0, 0 * u0, dt=dt, n_steps=n, state0=core.initial_state(), record_fields=False,
                      scheme=energy_consistent(0.005), rtol=rtol, observe=lambda nm: float((probes @ nm.u)[0]),
                      **newton)
        return 1e3 * (time.perf_counter() - t0) / n, r

    no_run = dataclasses.replace(s, run=None)
    variants = {
        "compiled_run": lambda: run_simulate(n_steps),
        "compiled_step": lambda: run_steps(no_run, n_steps // 2),
        "python_newton_loop": lambda: run_steps(reference(s), max(n_steps // 5, 400)),
        "scipy_sparse_lu": lambda: run_steps(Structure(M=beam.M, internal=core.internal, energy=core.energy,
                                                       internal_mean=core.internal_mean, solver=sparse_solver),
                                             max(n_steps // 20, 200)),
    }
    run_simulate(20), run_steps(no_run, 20)                   # compile / warm up
    ms = {k: [] for k in variants}
    results = {}
    for _ in range(rounds):
        for name, fn in variants.items():
            wall, r = fn()
            ms[name].append(wall)
            results[name] = r
    r = results["compiled_run"]
    n_newton = float(r["newton"].mean())
    count = core.factorisations                       # one more run to count factorisations
    run_simulate(n_steps // 5)
    n_factor = (core.factorisations - count) / (n_steps // 5)
    best = {k: min(v) for k, v in ms.items()}
    median = {k: float(np.median(v)) for k, v in ms.items()}
    tight_ms, tight = run_simulate(max(n_steps // 5, 400), rtol=1e-9)
    # equivalent-linear curves, 30 amplitudes x 3 modes, same beam
    t0 = time.perf_counter()
    amplitude_curves(core, np.geomspace(1e-6, 5e-3, 30), modes=[1, 2, 3])
    el = time.perf_counter() - t0
    return {"elements": beam.n_elements, "dofs": beam.n, "core_points": int(core.w.size), "bandwidth": core.bw,
            "steps": n_steps, "rtol": 1e-7, "rounds": rounds,
            "ms_per_step": best["compiled_run"], "ms_per_step_all_rounds": ms,
            "ms_per_step_min": best, "ms_per_step_median": median, "newton_mean": n_newton,
            "speedup_vs_compiled_step": median["compiled_step"] / median["compiled_run"],
            "speedup_vs_python_newton_loop": median["python_newton_loop"] / median["compiled_run"],
            "speedup_vs_sparse_lu": median["scipy_sparse_lu"] / median["compiled_run"],
            "rtol_1e-9": {"ms_per_step": tight_ms, "newton_mean": float(tight["newton"].mean())},
            "s_for_1e4_steps": 10.0 * best["compiled_run"],
            "factorisations_per_step": n_factor,
            "breakdown_ms_per_step": _breakdown(core, u0, n_newton, n_factor, best["compiled_run"]),
            "equivalent_linear_30x3_s": el, "balance_error": r["newmark"].energy().balance_error}


def plots(rows, steps, order, elements):
    from beamdamp.output.plots import _pyplot

    plt = _pyplot()
    DOCS.mkdir(parents=True, exist_ok=True)
    A = np.array([r["amplitude"] for r in rows])
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    ax[0].loglog(A, [r["eta_tr"] for r in rows], ".", ms=4, label="transient (Hilbert)")
    ax[0].loglog(A, [r["eta_el"] for r in rows], "-", label="equivalent-linear")
    ax[0].set_xlabel("tip amplitude (m)"); ax[0].set_ylabel("loss factor η (mode 1)")
    ax[1].semilogx(A, [r["f_tr"] for r in rows], ".", ms=4, label="transient")
    ax[1].semilogx(A, [r["f_el"] for r in rows], "-", label="equivalent-linear")
    ax[1].set_xlabel("tip amplitude (m)"); ax[1].set_ylabel("frequency (Hz)")
    X = np.array([r["xi"] for r in rows])
    settled = np.array([r["periods"] >= SETTLED for r in rows])
    D = 100 * np.array([r["d_eta"] for r in rows])
    ax[2].semilogx(X[settled], D[settled], ".", ms=4, label=f"η_EL/η_TR − 1 (≥ {SETTLED:g} periods after release)")
    ax[2].semilogx(X[~settled], D[~settled], "x", ms=3, color="C3", label="η, first periods after release")
    ax[2].semilogx(X, 100 * np.array([r["d_f"] for r in rows]), ".", ms=4, label="f_EL/f_TR − 1")
    ax[2].axhspan(-2, 2, color="0.9")
    ax[2].set_xlabel("ξ = μ_D P / (G_T γ_max)"); ax[2].set_ylabel("difference (%)")
    for a in ax:
        a.grid(alpha=0.3, which="both"); a.legend(fontsize=7)
    fig.tight_layout(); fig.savefig(DOCS / "el_vs_transient.png", dpi=110); plt.close(fig)

    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    for scheme in sorted({s["scheme"] for s in steps}):
        sel = [s for s in steps if s["scheme"] == scheme]
        ax[0].semilogx([s["steps_per_period"] for s in sel], [s["dissipated_share"] for s in sel], "o-", ms=3, label=scheme)
    ax[0].set_xlabel("steps per period"); ax[0].set_ylabel("dissipated / work in (10 periods)")
    ax[0].legend(fontsize=7); ax[0].grid(alpha=0.3, which="both")
    ax[1].loglog(order["steps_per_period"], order["error_m"], "o-", label="tip error after one period")
    k = np.array(order["steps_per_period"], dtype=float)
    ax[1].loglog(k, order["error_m"][0] * (k[0] / k) ** 2, "k--", lw=0.8, label="slope 2")
    ax[1].set_xlabel("steps per period"); ax[1].set_ylabel("error (m)")
    ax[1].legend(fontsize=7); ax[1].grid(alpha=0.3, which="both")
    fig.tight_layout(); fig.savefig(DOCS / "time_step.png", dpi=110); plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="smaller sizes (smoke run)")
    parser.add_argument("--trade-only", action="store_true",
                        help="only the accuracy part: writes beamdamp/nonlinear/trade.json")
    parser.add_argument("--speed-only", action="store_true",
                        help="only the speed part: prints it and (without --quick) replaces the speed entry of "
                             "docs/granular-core/summary.json")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    from beamdamp.nonlinear.core import CoreBeam

    load = os.getloadavg()
    if args.trade_only:
        table, _, cost = trade_table(argv=argv)
        TRADE_FILE.write_text(json.dumps(table, indent=1) + "\n")
        print(json.dumps({"cost": cost, "provenance": table["provenance"]}, indent=1))
        return 0
    if args.speed_only:
        perf = speed(2000 if args.quick else 10000)
        print(json.dumps({"speed": perf, "load_average": [load, os.getloadavg()]}, indent=1))
        if not args.quick:
            path = DOCS / "summary.json"
            summary = json.loads(path.read_text())
            summary["speed"] = perf
            summary["speed_load_average"] = [load, os.getloadavg()]
            path.write_text(json.dumps(summary, indent=1))
        return 0
    scene, beam, law = load_example(20 if args.quick else 40)
    core = CoreBeam(beam, law)
    trade, rows, cost = (trade_table(20, (1e-5, 1e-4, 1e-3), 15, argv=argv) if args.quick else trade_table(argv=argv))
    steps = time_step_study(core, 3e-4, 6 if args.quick else 10)
    order = order_study(beam)
    elements = element_study([1e-5, 1e-3])
    perf = speed(2000 if args.quick else 10000)
    summary = {"load_average_start": load, "load_average_end": os.getloadavg(), "cost": cost,
               "accuracy_all_windows": binned(rows, False), "accuracy_settled": binned(rows, True),
               "settled_after_periods": SETTLED, "time_step": steps, "order": order,
               "elements": elements, "speed": perf, "scene": "examples/granular_cantilever.toml",
               "quick": args.quick}
    DOCS.mkdir(parents=True, exist_ok=True)
    full = ROOT / "runs" / "bench_granular.json"          # every window (ignored by git)
    full.parent.mkdir(exist_ok=True)
    full.write_text(json.dumps({**summary, "accuracy": rows}, indent=1))
    if not args.quick:
        (DOCS / "summary.json").write_text(json.dumps(summary, indent=1))
        TRADE_FILE.write_text(json.dumps(trade, indent=1) + "\n")
    plots(rows, steps, order, elements)
    print(json.dumps({"speed": perf, "cost": cost, "order": order}, indent=1))
    within = [r for r in rows if abs(r["d_eta"]) <= 0.02 and abs(r["d_f"]) <= 0.02]
    if within:
        print(f"equivalent-linear within 2 % for xi in [{min(r['xi'] for r in within):.3g}, "
              f"{max(r['xi'] for r in within):.3g}] ({len(within)}/{len(rows)} windows)")
    print(f"load average {load} -> {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
