"""Is the grains-to-law chain right at a real core's pressure? The runs of docs/validation-grains.md.

Three checks, each a set of ``beamdamp dem shear`` runs (:func:`dem.protocol.run_shear`) into
OUT/<part>/<case>/ (a finished run is skipped, an interrupted one resumed from its checkpoint):

- ``steel``: the paper's steel at phi = 0.70, gamma_m = 0.15 (volume control), then the same grains
  under pressure control (``pressure=``) at the phi runs' mean relaxed pressure: do both routes give
  the same loop (eta, tau_m, P_mean, E_diss, phi, Z) within the seed scatter?
- ``glass``: glass beads under pressure control at P = 1 kPa ... 1 MPa, small amplitude: the
  small-strain secant modulus G_secant = tau_m / gamma_m against P (exponent n of G ~ P^n), the
  effective-medium G0/Ginf (constitutive.emt with the measured phi, Z) and published G_max formulas.
- ``reduction``: the same glass beads at one pressure, gamma_m 1e-5 ... 1e-2, every amplitude
  sheared from the ``glass`` preparation's packing.csv (as ``beamdamp material from-grains`` does):
  G_secant / G_max and the damping ratio D = eta / 2 against Darendeli's (2001) and Menq's (2003)
  curves for dry sand at that confining pressure.

    python benchmarks/validate_grains.py run --out /tmp/vg --part steel --n 250 --seeds 3 --target 1.57e9
    python benchmarks/validate_grains.py run --out /tmp/vg --part glass --n 250 --seeds 1 --cycles 2 --pressures 1e5 1e6
    python benchmarks/validate_grains.py run --out /tmp/vg --part glass --n 250 --seeds 1 --cycles 2 --pressures 1e4 \\
        --relax-tol 1e-5
    python benchmarks/validate_grains.py run --out /tmp/vg --part glass --n 250 --seeds 1 --cycles 2 --compression-mu 0
    python benchmarks/validate_grains.py run --out /tmp/vg --part reduction --n 250 --seeds 1 [--compression-mu 0]
    python benchmarks/validate_grains.py report --out /tmp/vg --json docs/figures/grains-validation.json \\
        --plot docs/figures/grains-modulus-reduction.png

``report`` prints the Markdown tables of docs/validation-grains.md from the run folders. The
``--relax-tol`` and ``--compression-mu`` variants go to folders tagged ``_rt<x>`` / ``_cmu<x>``
(why they exist: the open problems of docs/validation-grains.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

STEEL = dict(E=210e9, nu=0.27, rho=7850.0, mu=0.15, radius=1e-3, polydispersity=0.25)
GLASS = dict(E=63e9, nu=0.23, rho=2500.0, mu=0.3, radius=0.5e-3, polydispersity=0.2)
GLASS_PRESSURES = (1e3, 1e4, 1e5, 1e6)
GLASS_GAMMA_M = 1e-5
REDUCTION_PRESSURE = 1e5
REDUCTION_GAMMA_M = (1e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
#: atmospheric pressure, the reference stress of the geotechnical formulas (kPa)
P_ATM_KPA = 101.325


# ---------------------------------------------------------------------------------------------
# runs


def _run(inputs, folder: Path, log) -> dict:
    """run.json of a finished run in ``folder``: run it, resume it, or read it."""
    from dem.protocol import resume_shear, run_shear
    from dem.runfolder import read_run

    if (folder / "run.json").exists():
        if read_run(folder).get("status") == "done":
            return read_run(folder)
        log(f"resume {folder}")
        return resume_shear(folder, progress=False, log=log).run
    log(f"run {folder}")
    return run_shear(inputs, folder, progress=False, log=log).run


def run_steel(out: Path, n: int, seeds: int, cycles: int, log, target: float | None = None) -> None:
    from dem.protocol import ShearInputs

    common = dict(n=n, gamma_m=0.15, cycles=cycles, yes=True, **STEEL)
    P = []
    for seed in range(seeds):
        run = _run(ShearInputs(phi=0.70, seed=seed, **common), out / "steel" / f"phi070_s{seed}", log)
        P.append(run["derived"]["P_relaxed"])
    if target is None:  # the phi runs' mean relaxed pressure, 3 significant digits
        target = float(f"{np.mean(P):.3g}")
    for seed in range(seeds):
        _run(ShearInputs(pressure=target, seed=seed, **common), out / "steel" / f"P{target:.3g}_s{seed}", log)


def _variant(relax_tol: float | None, compression_mu: float | None) -> tuple[dict, str]:
    """ShearInputs overrides of a variant of the glass runs and the tag of its folders: relax_tol
    (default: the protocol's 1e-6) works around the servo's end criterion at low P, compression_mu
    = 0 prepares a denser packing (docs/validation-grains.md)."""
    extra, tag = {}, ""
    if relax_tol is not None:
        extra["relax_tol"], tag = relax_tol, tag + f"_rt{relax_tol:g}"
    if compression_mu is not None:
        extra["compression_mu"], tag = compression_mu, tag + f"_cmu{compression_mu:g}"
    return extra, tag


def run_glass(out: Path, n: int, seeds: int, cycles: int, log, pressures=GLASS_PRESSURES,
              relax_tol: float | None = None, compression_mu: float | None = None) -> None:
    from dem.protocol import ShearInputs

    extra, tag = _variant(relax_tol, compression_mu)
    for P in pressures:
        for seed in range(seeds):
            _run(ShearInputs(n=n, pressure=P, gamma_m=GLASS_GAMMA_M, cycles=cycles, seed=seed, yes=True, **GLASS,
                             **extra), out / "glass" / f"P{P:g}_s{seed}{tag}", log)


def run_reduction(out: Path, n: int, seeds: int, cycles: int, log, gammas=REDUCTION_GAMMA_M,
                  relax_tol: float | None = None, compression_mu: float | None = None) -> None:
    from dem.protocol import ShearInputs

    P = REDUCTION_PRESSURE
    extra, tag = _variant(relax_tol, compression_mu)
    for seed in range(seeds):
        packing = out / "glass" / f"P{P:g}_s{seed}{tag}" / "packing.csv"
        if not packing.exists():
            raise SystemExit(f"{packing} missing: run --part glass first (the amplitudes start from its packing)")
        for gm in sorted(gammas, reverse=True):
            _run(ShearInputs(n=n, pressure=P, gamma_m=gm, cycles=cycles, seed=seed, packing=str(packing), yes=True,
                             **GLASS, **extra), out / f"reduction{tag}" / f"P{P:g}_s{seed}_gm{gm:g}", log)


# ---------------------------------------------------------------------------------------------
# published oracles (closed forms; sources in docs/validation-grains.md)


def void_ratio(phi):
    """e = (1 - phi) / phi."""
    return (1.0 - np.asarray(phi)) / np.asarray(phi)


def hardin_richart_round(P_kpa, e):
    """G_max (kPa) of round-grained Ottawa sand, Hardin & Richart (1963): 6908 (2.17 - e)^2 / (1 + e) P^0.5 (P in kPa)."""
    return 6908.0 * (2.17 - e) ** 2 / (1.0 + e) * np.asarray(P_kpa) ** 0.5


def hardin_1978(P_kpa, e):
    """G_max (kPa), Hardin (1978): 625 / (0.3 + 0.7 e^2) p_a^0.5 P^0.5 (OCR = 1, P and p_a in kPa)."""
    return 625.0 / (0.3 + 0.7 * e**2) * P_ATM_KPA**0.5 * np.asarray(P_kpa) ** 0.5


def darendeli(gamma, P_kpa, PI=0.0, OCR=1.0, freq=1.0, cycles=10):
    """Darendeli (2001) modified hyperbolic model: (G/G_max, damping ratio D) at shear strain gamma (-).

    gamma_r = (0.0352 + 0.0010 PI OCR^0.3246) (sigma'_0 / p_a)^0.3483 %, a = 0.9190,
    G/G_max = 1 / (1 + (gamma / gamma_r)^a); D = b (G/G_max)^0.1 D_Masing + D_min with
    D_min = (0.8005 + 0.0129 PI OCR^-0.1069) (sigma'_0/p_a)^-0.2889 (1 + 0.2919 ln f) %,
    b = 0.6329 - 0.0057 ln N, and D_Masing the a-corrected hyperbolic Masing damping.
    """
    g = np.asarray(gamma, dtype=float) * 100.0  # percent
    s = P_kpa / P_ATM_KPA
    gr = (0.0352 + 0.0010 * PI * OCR**0.3246) * s**0.3483
    a = 0.9190
    ratio = 1.0 / (1.0 + (g / gr) ** a)
    d1 = 100.0 / np.pi * (4.0 * (g - gr * np.log((g + gr) / gr)) / (g**2 / (g + gr)) - 2.0)
    c1 = -1.1143 * a**2 + 1.8618 * a + 0.2523
    c2 = 0.0805 * a**2 - 0.0710 * a - 0.0095
    c3 = -0.0005 * a**2 + 0.0002 * a + 0.0003
    d_masing = c1 * d1 + c2 * d1**2 + c3 * d1**3
    d_min = (0.8005 + 0.0129 * PI * OCR**-0.1069) * s**-0.2889 * (1.0 + 0.2919 * np.log(freq))
    b = 0.6329 - 0.0057 * np.log(cycles)
    return ratio, (b * ratio**0.1 * d_masing + d_min) / 100.0, gr / 100.0


def menq(gamma, P_kpa, Cu=1.25, D50_mm=1.0, cycles=10):
    """Menq (2003) for sands and gravels: (G/G_max, D) with gamma_r = 0.12 Cu^-0.6 (sigma'/p_a)^(0.5 Cu^-0.15) %,
    a = 0.86 + 0.1 log10(sigma'/p_a), D_min = 0.55 Cu^0.1 D50^-0.3 (sigma'/p_a)^-0.08 %, the rest as Darendeli's."""
    g = np.asarray(gamma, dtype=float) * 100.0
    s = P_kpa / P_ATM_KPA
    gr = 0.12 * Cu**-0.6 * s ** (0.5 * Cu**-0.15)
    a = 0.86 + 0.1 * np.log10(s)
    ratio = 1.0 / (1.0 + (g / gr) ** a)
    d1 = 100.0 / np.pi * (4.0 * (g - gr * np.log((g + gr) / gr)) / (g**2 / (g + gr)) - 2.0)
    c1 = -1.1143 * a**2 + 1.8618 * a + 0.2523
    c2 = 0.0805 * a**2 - 0.0710 * a - 0.0095
    c3 = -0.0005 * a**2 + 0.0002 * a + 0.0003
    d_masing = c1 * d1 + c2 * d1**2 + c3 * d1**3
    d_min = 0.55 * Cu**0.1 * D50_mm**-0.3 * s**-0.08
    b = 0.6329 - 0.0057 * np.log(cycles)
    return ratio, (b * ratio**0.1 * d_masing + d_min) / 100.0, gr / 100.0


# ---------------------------------------------------------------------------------------------
# report


def _row(folder: Path) -> dict | None:
    p = folder / "run.json"
    if not p.exists():
        return None
    run = json.loads(p.read_text())
    if run.get("status") != "done":
        return None
    m, d, inp = run["metrics"], run["derived"], run["inputs"]
    return dict(name=folder.name, seed=inp["seed"], gamma_m=inp["gamma_m"], P_target=inp.get("pressure"),
                P_relaxed=d["P_relaxed"], P_mean=m["P_mean"], phi=d["phi_achieved"], eta=m["eta"], tau_m=m["tau_m"],
                e_diss=m["e_diss"], G_secant=m["tau_m"] / inp["gamma_m"], Z=m["Z_mean"], Z_nr=m["Z_no_rattlers_mean"],
                n_rattlers=d.get("n_rattlers"), eta_noise_floor=m.get("eta_noise_floor"),
                eta_over_noise=run["checks"].get("eta_over_noise"), dt_over_rayleigh=d.get("dt_over_rayleigh"),
                gravity=d.get("gravity_stress_ratio"), energy_error=run["checks"]["energy_balance_error"],
                cycle_change=run["checks"].get("periodicity_e_diss_change"), warnings=run.get("warnings", []),
                wall_s=run["performance"]["wall_s"] if run.get("performance") else None)


def _rows(out: Path, part: str) -> list[dict]:
    base = out / part
    if not base.exists():
        return []
    return [r for r in (_row(f) for f in sorted(base.iterdir()) if f.is_dir()) if r is not None]


def _ms(values, fmt="{:.4g}", scale=1.0):
    v = np.asarray(values, dtype=float) * scale
    if v.size == 1:
        return fmt.format(v[0])
    return f"{fmt.format(v.mean())} ± {fmt.format(v.std(ddof=1))}"


def report_steel(rows) -> tuple[str, dict]:
    phi_rows = [r for r in rows if r["name"].startswith("phi")]
    p_rows = [r for r in rows if r["name"].startswith("P")]
    keys = [("eta", "η", "{:.3f}", 1), ("tau_m", "τ_m (MPa)", "{:.1f}", 1e-6), ("P_relaxed", "P_relaxed (MPa)", "{:.0f}", 1e-6),
            ("P_mean", "P_mean (MPa)", "{:.0f}", 1e-6), ("e_diss", "E_diss (J/cm³)", "{:.1f}", 1e-6),
            ("phi", "φ", "{:.4f}", 1), ("Z", "Z", "{:.2f}", 1)]
    lines = ["| route | seeds | " + " | ".join(k[1] for k in keys) + " |", "|---" * (len(keys) + 2) + "|"]
    data = {}
    for label, rs in (("φ = 0.70", phi_rows), (f"P = {p_rows[0]['P_target'] / 1e6:.0f} MPa" if p_rows else "P", p_rows)):
        if not rs:
            continue
        lines.append(f"| {label} | {len(rs)} | " + " | ".join(_ms([r[k] for r in rs], f, s) for k, _, f, s in keys) + " |")
        data[label] = rs
    if phi_rows and p_rows:
        lines.append("")
        lines.append("| metric | difference of means (P − φ) | seed std (φ, P) | difference / pooled std |")
        lines.append("|---|---|---|---|")
        for k, name, f, s in keys:
            a = np.array([r[k] for r in phi_rows]) * s
            b = np.array([r[k] for r in p_rows]) * s
            sd = [float(x.std(ddof=1)) if x.size > 1 else float("nan") for x in (a, b)]
            pooled = math.sqrt(0.5 * (sd[0] ** 2 + sd[1] ** 2))
            lines.append(f"| {name} | {b.mean() - a.mean():+.4g} ({(b.mean() / a.mean() - 1):+.1%}) | "
                         f"{sd[0]:.3g}, {sd[1]:.3g} | {(b.mean() - a.mean()) / pooled:+.2f} |")
    return "\n".join(lines), data


def _law_prediction(P, phi, Z):
    """The product's prediction from the grains (constitutive.emt.predict_details, work-conjugate):
    G_T = alpha G_inf_EMT / 2 is the law's small-strain modulus, eta its loss factor at GLASS_GAMMA_M."""
    from constitutive.emt import predict_details

    return predict_details(GLASS["E"], GLASS["nu"], GLASS["mu"], GLASS["rho"], P, phi=phi, Z=Z, gamma_m=GLASS_GAMMA_M)


def glass_analysis(rows) -> dict:
    from constitutive.emt import G0_EMT, Ginf_EMT, contact_stiffnesses

    k_n, k_t = contact_stiffnesses(GLASS["E"], GLASS["nu"])
    out = []
    for P in GLASS_PRESSURES:
        rs = [r for r in rows if r["P_target"] == P]
        if not rs:
            continue
        phi = float(np.mean([r["phi"] for r in rs]))
        # phi Z (Z over all grains, rattlers included) is the EMT's contact density per volume (the runs
        # of docs/validation-grains.md predate the frictional rattler rule: their Z_no_rattlers is 0)
        Z = float(np.mean([r["Z"] for r in rs]))
        Pm = float(np.mean([r["P_mean"] for r in rs]))
        e = float(void_ratio(phi))
        G = np.array([r["G_secant"] for r in rs])
        out.append(dict(P=P, P_mean=Pm, phi=phi, e=e, Z=Z, Z_no_rattlers=float(np.mean([r["Z_nr"] for r in rs])),
                        n_rattlers=float(np.mean([r["n_rattlers"] for r in rs])),
                        G=float(G.mean()), G_std=float(G.std(ddof=1)) if G.size > 1 else None, seeds=len(rs),
                        eta=float(np.mean([r["eta"] for r in rs])),
                        eta_over_noise=[r["eta_over_noise"] for r in rs], warnings=sum((r["warnings"] for r in rs), []),
                        G0_EMT=float(G0_EMT(Pm, k_n, phi, Z)), Ginf_EMT=float(Ginf_EMT(Pm, k_n, k_t, phi, Z)),
                        G_T_law=_law_prediction(Pm, phi, Z).G_T, eta_law=_law_prediction(Pm, phi, Z).eta,
                        G_HR=float(hardin_richart_round(Pm / 1e3, e)) * 1e3, G_H78=float(hardin_1978(Pm / 1e3, e)) * 1e3,
                        gravity=float(np.mean([r["gravity"] or 0 for r in rs]))))
    fit = None
    if len(out) >= 2:
        x = np.log([o["P_mean"] for o in out])
        y = np.log([o["G"] for o in out])
        n, c = np.polyfit(x, y, 1)
        resid = y - (n * x + c)
        se = math.sqrt(resid @ resid / max(1, len(x) - 2) / ((x - x.mean()) @ (x - x.mean()))) if len(x) > 2 else None
        fit = dict(n=float(n), n_se=se, G_at_100kPa=float(math.exp(c + n * math.log(1e5))))
    return dict(points=out, fit=fit)


def report_glass(analysis) -> str:
    lines = ["| P target | P_mean | φ (e) | Z (all grains) | rattlers (run.json) | G_secant (MPa) | G0_EMT | G∞_EMT | "
             "G/G∞_EMT | law G_T (MPa) | Hardin–Richart round (MPa) | Hardin 1978 (MPa) | η | law η | η / noise floor |",
             "|---" * 15 + "|"]
    for o in analysis["points"]:
        G = f"{o['G'] / 1e6:.4g}" + (f" ± {o['G_std'] / 1e6:.2g}" if o["G_std"] is not None else "")
        noise = ", ".join("—" if v is None else f"{v:.2g}" for v in o["eta_over_noise"])
        lines.append(f"| {o['P'] / 1e3:g} kPa | {o['P_mean'] / 1e3:.4g} kPa | {o['phi']:.4f} ({o['e']:.3f}) | {o['Z']:.2f} | "
                     f"{o['n_rattlers']:.0f} | {G} | {o['G0_EMT'] / 1e6:.4g} | {o['Ginf_EMT'] / 1e6:.4g} | "
                     f"{o['G'] / o['Ginf_EMT']:.2f} | {o['G_T_law'] / 1e6:.4g} | {o['G_HR'] / 1e6:.4g} | "
                     f"{o['G_H78'] / 1e6:.4g} | {o['eta']:.3g} | {o['eta_law']:.3g} | {noise} |")
    if analysis["fit"]:
        f = analysis["fit"]
        se = f" ± {f['n_se']:.3f}" if f["n_se"] else ""
        lines.append("")
        lines.append(f"Fit G_secant = G(100 kPa) (P/100 kPa)^n over P_mean: n = {f['n']:.3f}{se}, "
                     f"G(100 kPa) = {f['G_at_100kPa'] / 1e6:.4g} MPa")
    return "\n".join(lines)


def reduction_analysis(rows) -> dict:
    rows = sorted(rows, key=lambda r: (r["seed"], r["gamma_m"]))
    gms = sorted({r["gamma_m"] for r in rows})
    pts = []
    for gm in gms:
        rs = [r for r in rows if r["gamma_m"] == gm]
        pts.append(dict(gamma_m=gm, G=float(np.mean([r["G_secant"] for r in rs])), eta=float(np.mean([r["eta"] for r in rs])),
                        P_mean=float(np.mean([r["P_mean"] for r in rs])), seeds=len(rs),
                        eta_over_noise=[r["eta_over_noise"] for r in rs], cycle_change=[r["cycle_change"] for r in rs],
                        warnings=sum((r["warnings"] for r in rs), [])))
    if not pts:
        return dict(points=[])
    G_max = pts[0]["G"]
    for p in pts:
        p["G_ratio"] = p["G"] / G_max
        p["D"] = p["eta"] / 2.0
    # reference strain: log-linear interpolation of G/G_max = 0.5
    gr = None
    for a, b in zip(pts, pts[1:]):
        if a["G_ratio"] >= 0.5 > b["G_ratio"]:
            t = (a["G_ratio"] - 0.5) / (a["G_ratio"] - b["G_ratio"])
            gr = float(math.exp(math.log(a["gamma_m"]) + t * (math.log(b["gamma_m"]) - math.log(a["gamma_m"]))))
    return dict(points=pts, G_max=G_max, gamma_r=gr, gamma_min=pts[0]["gamma_m"])


def report_reduction(analysis, P_kpa) -> str:
    if not analysis["points"]:
        return "(no reduction runs)"
    lines = ["| γ_m | P_mean (kPa) | G_secant (MPa) | G/G_max | Darendeli G/G_max | Menq G/G_max | η | D = η/2 | "
             "Darendeli D | Menq D | η / noise floor | E_diss change, last cycles |", "|---" * 12 + "|"]
    for p in analysis["points"]:
        rd, dd, _ = darendeli(p["gamma_m"], P_kpa)
        rm, dm, _ = menq(p["gamma_m"], P_kpa)
        noise = ", ".join("—" if v is None else f"{v:.2g}" for v in p["eta_over_noise"])
        cc = ", ".join("—" if v is None else f"{v:.1%}" for v in p["cycle_change"])
        lines.append(f"| {p['gamma_m']:g} | {p['P_mean'] / 1e3:.4g} | {p['G'] / 1e6:.4g} | {p['G_ratio']:.3f} | {float(rd):.3f} | "
                     f"{float(rm):.3f} | {p['eta']:.4f} | {p['D']:.4f} | {float(dd):.4f} | {float(dm):.4f} | {noise} | {cc} |")
    _, _, gr_d = darendeli(1e-4, P_kpa)
    _, _, gr_m = menq(1e-4, P_kpa)
    gr = analysis["gamma_r"]
    lines.append("")
    lines.append(f"Reference strain γ_r (G/G_max = 0.5): ours {gr:.3g}" if gr else "Reference strain: not reached")
    lines[-1] += f", Darendeli {gr_d:.3g}, Menq {gr_m:.3g} (G_max: ours at γ_m = {analysis['gamma_min']:g})"
    return "\n".join(lines)


def plot_reduction(series: dict, P_kpa, path: Path) -> None:
    """series: label -> reduction_analysis(...) of one preparation."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = np.logspace(-6, -1.7, 200)
    rd, dd, _ = darendeli(g, P_kpa)
    rm, dm, _ = menq(g, P_kpa)
    fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(14, 4.2))
    ax1.semilogx(g, rd, "k-", label=f"Darendeli (2001), clean sand, {P_kpa:g} kPa")
    ax1.semilogx(g, rm, "k--", label=f"Menq (2003), C_u = 1.25, {P_kpa:g} kPa")
    ax2.semilogx(g, dd, "k-")
    ax2.semilogx(g, dm, "k--")
    for k, (label, analysis) in enumerate(series.items()):
        pts = analysis["points"]
        if not pts:
            continue
        x = [p["gamma_m"] for p in pts]
        style = dict(marker="os"[k % 2], color=f"C{k}", linestyle=":")
        ax1.semilogx(x, [p["G_ratio"] for p in pts], label=label, **style)
        ax2.semilogx(x, [max(p["D"], 1e-5) for p in pts], **style)
        weak = [p for p in pts if any(v is None or v < 10 for v in p["eta_over_noise"])]
        if weak:  # eta within 10x of its noise floor: not resolved
            ax2.semilogx([p["gamma_m"] for p in weak], [max(p["D"], 1e-5) for p in weak], marker="o", ms=14,
                         mfc="none", color="r", linestyle="none", label="η < 10 × noise floor")
        ax3.semilogx(x, [p["P_mean"] / REDUCTION_PRESSURE for p in pts], **style)
    ax1.set_ylabel("G_secant / G_max")
    ax1.set_ylim(0, 1.1)
    ax1.legend(fontsize=7)
    ax2.set_ylabel("damping ratio D = η / 2")
    ax2.set_yscale("log")
    ax2.set_ylim(1e-4, 1)
    ax3.set_ylabel("P_mean / P_prepared (constant-volume shear)")
    ax3.set_ylim(0, None)
    ax2.legend(fontsize=7)
    for ax in (ax1, ax2, ax3):
        ax.set_xlabel("shear strain amplitude γ_m")
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"Glass beads prepared at {P_kpa:g} kPa: DEM (constant volume, N = 250, one seed) vs "
                 "published drained curves for sand", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


DENSE_TAG = "_cmu0"


def report(out: Path, json_path: Path | None, plot_path: Path | None) -> str:
    steel_text, steel = report_steel(_rows(out, "steel"))
    rows = _rows(out, "glass")
    glass = glass_analysis([r for r in rows if DENSE_TAG not in r["name"]])
    dense = glass_analysis([r for r in rows if DENSE_TAG in r["name"]])
    red = reduction_analysis(_rows(out, "reduction"))
    red_dense = reduction_analysis(_rows(out, "reduction" + DENSE_TAG))
    P_kpa = REDUCTION_PRESSURE / 1e3
    text = "\n\n".join([
        "## steel: φ route vs pressure route", steel_text,
        "## glass: G_secant(P)", report_glass(glass),
        "## glass, dense preparation (compression_mu = 0)", report_glass(dense),
        f"## reduction at {P_kpa:g} kPa", report_reduction(red, P_kpa),
        f"## reduction at {P_kpa:g} kPa, dense preparation", report_reduction(red_dense, P_kpa)])
    if json_path:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(dict(steel=steel, glass=glass, glass_dense=dense, reduction=red,
                                             reduction_dense=red_dense), indent=1, default=float) + "\n")
    if plot_path and red["points"]:
        plot_reduction({"DEM, servo with μ_p = 0.3 (φ = 0.526, Z = 3.5)": red,
                        "DEM, servo with μ = 0 (φ = 0.545, Z = 4.35)": red_dense}, P_kpa, plot_path)
    return text


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run (or resume) the DEM runs of one part")
    r.add_argument("--out", required=True, type=Path)
    r.add_argument("--part", required=True, choices=["steel", "glass", "reduction"])
    r.add_argument("--n", type=int, default=250)
    r.add_argument("--seeds", type=int, default=2)
    r.add_argument("--cycles", type=int, default=3)
    r.add_argument("--pressures", type=float, nargs="+", help="glass: only these of the pressures (Pa)")
    r.add_argument("--relax-tol", type=float, help="glass, reduction: relax_tol (default the protocol's; see the doc)")
    r.add_argument("--compression-mu", type=float, help="glass, reduction: friction while preparing (default mu)")
    r.add_argument("--gammas", type=float, nargs="+", help="reduction: only these amplitudes")
    r.add_argument("--target", type=float, help="steel: pressure of the pressure route (Pa; default: the phi runs' "
                   "mean relaxed P, 3 digits)")
    p = sub.add_parser("report", help="tables (Markdown on stdout), JSON and the modulus-reduction plot")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--json", type=Path)
    p.add_argument("--plot", type=Path)
    args = parser.parse_args(argv)
    if args.command == "report":
        print(report(args.out, args.json, args.plot))
        return 0

    def log(msg):
        print(msg, flush=True)

    if args.part == "steel":
        run_steel(args.out, args.n, args.seeds, args.cycles, log, args.target)
    elif args.part == "glass":
        run_glass(args.out, args.n, args.seeds, args.cycles, log, tuple(args.pressures or GLASS_PRESSURES),
                  args.relax_tol, args.compression_mu)
    else:
        run_reduction(args.out, args.n, args.seeds, args.cycles, log, tuple(args.gammas or REDUCTION_GAMMA_M),
                      args.relax_tol, args.compression_mu)
    return 0


if __name__ == "__main__":
    sys.exit(main())
