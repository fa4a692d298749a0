"""Which model answers a scene's question: ``[model] fidelity = auto | linear | equivalent-linear | transient``.

The core's regime is measured by the paper's xi = mu_D P / (G_T gamma_a) at the strain amplitudes
the scene asks for (gamma_a from the linear mode shape scaled to each requested amplitude; for the
pressure-coupled law the threshold is mu_D (P0 + R gamma_a^2)):

- xi large: the Dahl stress stays far below mu_D P, the loop is thin and the core is nearly
  linear with G_T, but never loss-free (G'' grows like gamma_a).  ``small-amplitude`` (what
  ``auto`` picks there) keeps the G_T mode shapes and takes the law's own first-harmonic modulus
  G*(gamma_a,q) at each core point in the Rayleigh quotient: lambda = phi^T K(G*) phi / phi^T M phi
  (first-order perturbation of the G_T modes; ``equivalent_linear.small_amplitude_curves``).  It
  is chosen when the relative modulus change max_q |G*(gamma_a,q)/G_T - 1| is within the 2 %
  target: the mode shape then moves by that order and the loss factor and frequency of the
  perturbation answer differ from the converged equivalent-linear ones by less than it (measured:
  docs/granular-core.md, "fidelity").  ``linear`` (only on request) is the elastic G_T core: loss
  factor 0.
- otherwise ``equivalent-linear`` (first-harmonic G* per point, iterated: the steady-vibration
  model): its error against the transient free decay was measured for one granular-core
  cantilever, mode 1, by ``benchmarks/bench_granular.py`` and stored in ``trade.json`` next to
  this file, keyed by the xi of the equivalent-linear strain (``gamma_max`` of the iterated
  solution, not of the linear shape: 2.3x apart at 1 mm); the expected error quoted is that
  measurement at the scene's xi (nearest measured xi outside the range).
- ``transient``: time histories (the ``transient`` analysis always is one), or an explicit request.

Example::

    choice = choose(law, gamma_a=np.array([1e-6, 1e-4]), question="modal", requested="auto")
    choice["choice"], choice["reason"], choice["expected_error"]
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FIDELITIES = ("auto", "linear", "equivalent-linear", "transient")
CHOICES = ("small-amplitude",) + FIDELITIES[1:]   # auto picks one of these
TARGET = 0.02            # accuracy target of "auto" (relative, on eta and f)
TRADE_FILE = Path(__file__).with_name("trade.json")
TRADE_FORMAT = "beamdamp-trade/1"


def threshold(law, gamma_a) -> np.ndarray | None:
    """Coulomb threshold of the Dahl stress at gamma_a (Pa): mu_D P (DahlLaw), mu_D (P0 + R gamma_a^2)
    (PressureDahlLaw); None for a law without one."""
    g = np.asarray(gamma_a, dtype=float)
    if hasattr(law, "threshold_at"):
        return np.asarray(law.threshold_at(g), dtype=float)
    if hasattr(law, "mu_D") and hasattr(law, "P"):
        return np.full(g.shape, law.mu_D * law.P)
    return None


def xi(law, gamma_a) -> np.ndarray:
    """xi = mu_D P / (G_T gamma_a) (inf at gamma_a = 0; nan for a law without a Coulomb threshold)."""
    g = np.asarray(gamma_a, dtype=float)
    c = threshold(law, g)
    if c is None or not hasattr(law, "G_T"):
        return np.full(g.shape, np.nan)
    with np.errstate(divide="ignore"):
        return c / (law.G_T * g)


def is_nonlinear(law) -> bool:
    """True for a history-dependent (amplitude-dependent) core law: the Dahl family (mu_D) or a
    law that says so (``hysteretic = True``, e.g. constitutive.masing.MasingLaw)."""
    return hasattr(law, "update") and (hasattr(law, "mu_D") or bool(getattr(law, "hysteretic", False)))


def load_trade(path=TRADE_FILE) -> list[dict]:
    """The measured equivalent-linear vs transient differences: xi bins (xi_lo, xi_hi, d_eta, d_f)
    of trade.json (``TRADE_FORMAT``: rows, settings, and the provenance of the measurement: command,
    commit, date; written by benchmarks/bench_granular.py ``trade_table``)."""
    path = Path(path)
    if not path.is_file():
        return []
    data = json.loads(path.read_text())
    if data.get("format") != TRADE_FORMAT:
        raise ValueError(f"{path}: format must be {TRADE_FORMAT!r} (got {data.get('format')!r}); "
                         "regenerate it with python benchmarks/bench_granular.py --trade-only")
    return data["rows"]


def expected_equivalent_linear_error(xi_min: float, xi_max: float) -> dict:
    """Largest measured |eta_EL/eta_TR - 1| and |f_EL/f_TR - 1| over the xi bins of trade.json
    that overlap [xi_min, xi_max] (the nearest bin when none does)."""
    rows = load_trade()
    if not rows:
        return {"loss_factor": None, "frequency": None,
                "source": "no measurement available (run benchmarks/bench_granular.py)"}
    inside = [r for r in rows if r["xi_hi"] > xi_min and r["xi_lo"] <= xi_max]
    note = ("measured by benchmarks/bench_granular.py on one granular-core cantilever, mode 1 only "
            "(examples/granular_cantilever.toml; transient free decays, steady decay windows, as few as "
            "2 windows per xi bin near the damping peak): other beams and modes are not measured")
    if not inside:
        nearest = min(rows, key=lambda r: min(abs(np.log(r["xi"] / xi_min)), abs(np.log(r["xi"] / xi_max))))
        inside = [nearest]
        note += (f"; the scene's xi is outside the measured range "
                 f"[{rows[0]['xi_lo']:g}, {rows[-1]['xi_hi']:g}], nearest measured bin used")
    return {"loss_factor": float(max(abs(r["d_eta"]) for r in inside)),
            "frequency": float(max(abs(r["d_f"]) for r in inside)), "source": note,
            "against": "a transient free decay",
            "note": ("the equivalent-linear loss factor is that of a steady (constant-amplitude) vibration; "
                     "a free decay near the damping peak decays faster, as its core points dissipate more "
                     "than the steady loop (benchmarks/decay_memory.py), and the first periods after a "
                     "sudden release up to ~13 % faster (docs/granular-core.md)")}


def linear_error(law, gamma_a) -> dict:
    """Error of the elastic G_T model at the strain amplitudes: frequency ~ sqrt(|G*|/G_T) - 1 of
    the core-dominated mode (an upper bound: the faces carry part of the stiffness), loss factor
    the material's G''/G' (the linear model says 0)."""
    G = np.asarray(law.complex_modulus(np.asarray(gamma_a, dtype=float)), dtype=complex)
    G_T = float(law.G_T)
    return {"frequency": float(np.max(np.abs(np.sqrt(np.abs(G) / G_T) - 1.0))),
            "loss_factor_absolute": float(np.max(G.imag / G.real))}


def modulus_change(law, gamma_a) -> float:
    """max |G*(gamma_a)/G_T - 1|: the relative change of the core modulus from its small-amplitude
    limit (the size of the perturbation the ``small-amplitude`` model neglects in the shapes)."""
    G = np.asarray(law.complex_modulus(np.asarray(gamma_a, dtype=float)), dtype=complex)
    G_T = float(law.G_T)
    return float(np.max(np.abs(G / G_T - 1.0)))


def choose(law, gamma_a, question: str, requested: str = "auto") -> dict:
    """Pick the analysis for ``question`` in {"modal", "frf", "transient"} (module docstring).

    ``gamma_a``: the largest core strain amplitude at each requested amplitude. Returns
    {choice, requested, reason, expected_error, xi_range}.
    """
    if requested not in FIDELITIES:
        raise ValueError(f"model.fidelity must be one of {', '.join(FIDELITIES)} (got {requested!r})")
    g = np.atleast_1d(np.asarray(gamma_a, dtype=float))
    x = xi(law, g)
    xi_range = [float(np.nanmin(x)), float(np.nanmax(x))] if np.any(np.isfinite(x)) else None
    out = {"requested": requested, "xi_range": xi_range, "target": TARGET}
    if question == "transient":
        out.update(choice="transient", reason="the scene asks for time histories",
                   expected_error={"source": "time-integration error: see energy.balance_error"})
        if requested not in ("auto", "transient"):
            out["reason"] += f" (fidelity = {requested!r} does not apply to a transient analysis)"
        return out
    if not is_nonlinear(law):
        out.update(choice="linear", reason="the core law is linear: the complex modes are exact",
                   expected_error={"loss_factor": 0.0, "frequency": 0.0, "source": "exact"})
        return out
    lin = linear_error(law, g)
    # the measured errors are keyed by the Dahl law's xi; a law without a Coulomb threshold
    # (e.g. the Masing law) has no xi, and no measurement applies to it
    el = (expected_equivalent_linear_error(*xi_range) if xi_range else
          {"loss_factor": None, "frequency": None,
           "source": f"not measured for a {type(law).__name__} core (the measured equivalent-linear errors "
                     "are keyed by the Dahl law's xi)"})
    xi_text = f"xi >= {xi_range[0]:.3g}" if xi_range else "small strain"
    if requested == "auto":
        change = modulus_change(law, g)
        if change <= TARGET:
            out.update(choice="small-amplitude",
                       expected_error={"loss_factor": change, "frequency": change,
                                       "source": "bound: the relative change max |G*/G_T - 1| of the core "
                                                 "modulus, which the G_T shapes neglect (measured below it: "
                                                 "docs/granular-core.md, fidelity)",
                                       "against": "the equivalent-linear iteration"},
                       reason=f"{xi_text}: the core is nearly elastic (|G*/G_T - 1| = {change:.2g} <= "
                              f"{TARGET:.0%}); the G_T modes with the law's first-harmonic G*(gamma_a) in the "
                              "Rayleigh quotient (loss factor ~ gamma_a, never 0)")
        else:
            out.update(choice="equivalent-linear", expected_error=el,
                       reason=(f"xi from {xi_range[0]:.3g} to {xi_range[1]:.3g}" if xi_range else "large strain")
                              + ": amplitude-dependent core; modal/FRF questions are answered by the "
                                "first-harmonic model")
    elif requested == "linear":
        out.update(choice="linear", expected_error=lin, reason="requested")
    elif requested == "equivalent-linear":
        out.update(choice="equivalent-linear", expected_error=el, reason="requested")
    else:
        out.update(choice="transient", reason="requested: free decays in the time domain",
                   expected_error={"source": "peak-envelope estimator (beamdamp.damping.envelope_decay), see docs/granular-core.md"})
    return out
