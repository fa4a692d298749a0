"""One law from the loops of all strain amplitudes: joint fit, seed uncertainty, pressure dependence.

Input: the permanent cycles of DEM runs (``AmplitudeLoop``: one run each, keyed by the campaign's
target pressure, its strain amplitude gamma_m and seed; work-conjugate stress tau in Pa). At each
pressure three candidate laws are fitted to all amplitudes at once:

- ``dahl``: the paper's reduced law tau = tau_D + G_E gamma, d tau_D/d gamma = G_D [1 - tau_D
  sign(gamma_dot)/(mu_D P)] (``DahlLaw``, n_D = 1), fitted to the stress samples of every loop
  jointly: the cost is the mean over the loops of the paper's Eq. A3_RMSE with a free stress
  offset per loop (a prepared packing's residual shear stress; eliminated in closed form),
  C^2 = (1/K) sum_k <(r_k - <r_k>)^2> / var(tau_k), r_k = tau_model,k - tau_k, so each amplitude
  weighs the same whatever its stress level (the machinery of ``constitutive.fit``: its problems, parameter
  transforms, bounds; the start is the best of the single-loop fits of ``fit_loop``);
- ``masing``: the Masing law with the modified-hyperbolic backbone (``constitutive.masing.MasingLaw``:
  G_sec/G_max = 1/(1 + (gamma_m/gamma_r)^a), Masing damping from the backbone, Darendeli 2001),
  fitted to the modulus-reduction and damping curves: least squares of
  ln(G_sec,model/G_sec,k) and ln(eta_model/eta_k) over the amplitudes k (seed means; a seed's
  own fit: over its loops), with the law's own exact steady-loop closed forms;
- ``masing-split``: the same fit for the Masing law on the generalised hyperbola (b = 1:
  G_sec/G_max = (1 + x^a)^(-1/a)) with the parallel elastic branch G_E(A) = G_E/(1 + A/gamma_E)
  (A the largest |gamma| so far): five parameters (G_max, gamma_r, a, G_E, gamma_E). No Masing
  law can hold both curves when tau_m flattens while eta stays well below 4/pi (at amplitude
  gamma_m a Masing loop dissipates 8 int_0^gamma_m tau_m - 4 gamma_m tau_m(gamma_m), fixed by
  the modulus reduction alone); the branch adds stress without dissipation, the more at small
  amplitudes, which the paper's amplitude-dependent split Psi(xi) expresses.

Misfit of a law at amplitude gamma_m: the relative errors of G_secant = tau_m/gamma_m and of the
paper's eta = E_diss/(pi tau_m gamma_m) of its steady loop against the seed means of the data.
Model rule (``model="auto"``): of the candidates whose largest misfit over all amplitudes and
pressures is <= ``MISFIT_LIMIT`` (10 %), the one with the fewest parameters (dahl, masing,
masing-split in this order); when none holds it, the one with the smallest largest misfit, with
a warning. A warning also says when the Dahl law cannot hold 10 %. ``"dahl"``, ``"masing"`` or
``"masing-split"`` forces one, as do the two Masing variants it was tested against:
``"masing-gh"`` (b = 1, no branch) and ``"masing-elastic"`` (MKZ plus a linear G_E; still a
Masing law). Material files store every Masing variant as model "masing" (with b, G_E, gamma_E
when set).

Uncertainty: each seed's loops are fitted alone (same procedure, started at the pooled optimum);
the std over seeds of each parameter is its seed scatter (0 with one seed, with a warning).
Pressure dependence (several pressures): every fitted parameter p follows
p = a (P/P_ref)^b, a straight line in log-log by least squares (P: the mean measured pressure of
each pressure's runs, P_ref their geometric mean), with the standard error of b from three
pressures on. ``CampaignFit.law_at(P)`` evaluates it (through ``constitutive.material.law_at_pressure``,
the one evaluator the scenes also use) inside the calibrated pressures only.

Example::

    loops = [AmplitudeLoop.from_run_folder(f) for f in run_folders]
    campaign = fit_campaign(loops)            # model="auto"
    campaign.summary()["model"], campaign.law_at(2e6)
    campaign.write_material("material.toml", density=4710.0, provenance={"campaign": "runs/"})
    campaign.plot("plots")
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from constitutive import fit as _fit
from constitutive.dimensionless import psi_of_xi
from constitutive.laws import DahlLaw
from constitutive.loopdata import LoopData, read_loop
from constitutive.loops import loop_metrics
from constitutive.masing import MasingLaw

__all__ = ["AmplitudeLoop", "CampaignFit", "PressureFit", "fit_campaign", "steady_metrics", "misfit_text",
           "MISFIT_LIMIT", "CAMPAIGN_MODELS"]

MISFIT_LIMIT = 0.10
#: masing-gh (b = 1, no branch) and masing-elastic (MKZ + a linear G_E) are the two Masing
#: variants the split law was tested against (docs/material-from-grains.md); forced only
CAMPAIGN_MODELS = ("auto", "dahl", "masing", "masing-split", "masing-gh", "masing-elastic")
_CANDIDATES = ("dahl", "masing", "masing-split")     # fewest parameters first (the model rule's order)
_PARAMS = {"dahl": ("mu_D", "G_D", "G_E"), "masing": ("G_max", "gamma_r", "a"),
           "masing-split": ("G_max", "gamma_r", "a", "G_E", "gamma_E"),
           "masing-gh": ("G_max", "gamma_r", "a"), "masing-elastic": ("G_max", "gamma_r", "a", "G_E")}
#: bounds of the curvature a: MKZ (b = a) needs a <= 1; the generalised hyperbola (b = 1) any a > 0
_A_BOUNDS = {"masing": (0.05, 1.0), "masing-split": (0.05, 10.0), "masing-gh": (0.05, 10.0),
             "masing-elastic": (0.05, 1.0)}
#: the material file's [law] model of a candidate (all Masing variants are MasingLaw)
_FILE_MODEL = {"masing-split": "masing", "masing-gh": "masing", "masing-elastic": "masing"}


# ----------------------------------------------------------------------------------------------
# input
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class AmplitudeLoop:
    """One DEM run's shear record at one strain amplitude (SI units).

    pressure: the campaign's target confining pressure (Pa), the key that groups runs;
    gamma_m: the imposed strain amplitude (-); seed: the packing's random seed; P_mean: the
    measured mean pressure during shear (Pa); gamma, tau: the whole shear record (tau
    work-conjugate, Pa), starting from the unsheared state; samples_per_cycle; skip_cycles:
    the transient cycles left out (the rest are the permanent cycles); source: where it came from.

    Example::

        g = 1e-3 * np.sin(np.linspace(0, 6 * np.pi, 601))
        AmplitudeLoop(1e6, 1e-3, 0, 1e6, g, law.stress_history(g), 200, 1)
    """

    pressure: float
    gamma_m: float
    seed: int
    P_mean: float
    gamma: np.ndarray
    tau: np.ndarray
    samples_per_cycle: int
    skip_cycles: int
    source: str = ""

    def __post_init__(self):
        for name in ("pressure", "gamma_m", "P_mean"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"{name}: must be a finite value > 0, got {value}")
            object.__setattr__(self, name, value)
        loop = LoopData(gamma=self.gamma, tau=self.tau)  # validates: finite, 1D, same length
        object.__setattr__(self, "gamma", loop.gamma)
        object.__setattr__(self, "tau", loop.tau)
        if int(self.samples_per_cycle) != self.samples_per_cycle or self.samples_per_cycle < 8:
            raise ValueError(f"samples_per_cycle: must be an integer >= 8, got {self.samples_per_cycle}")
        if int(self.skip_cycles) != self.skip_cycles or self.skip_cycles < 0:
            raise ValueError(f"skip_cycles: must be an integer >= 0, got {self.skip_cycles}")
        n_cycles = (self.gamma.size - 1) // int(self.samples_per_cycle)
        if n_cycles <= self.skip_cycles:
            raise ValueError(f"gamma: the record holds {n_cycles} full cycle(s) of {self.samples_per_cycle} samples; "
                             f"it needs more than skip_cycles = {self.skip_cycles}")
        object.__setattr__(self, "samples_per_cycle", int(self.samples_per_cycle))
        object.__setattr__(self, "skip_cycles", int(self.skip_cycles))
        object.__setattr__(self, "seed", int(self.seed))

    @classmethod
    def from_run_folder(cls, folder, pressure=None) -> "AmplitudeLoop":
        """Read a DEM run folder (``timeseries.csv`` + ``run.json`` of ``dem.run_shear``).

        ``pressure`` (Pa): the campaign key; default run.json ``inputs.pressure``, else
        ``metrics.P_mean``. gamma_m, seed, samples_per_cycle, skip_cycles from ``inputs``; P_mean
        from ``metrics`` (else the mean of the P column over the permanent cycles). A run whose
        ``status`` is not "done" is refused (ValueError).
        Example: ``AmplitudeLoop.from_run_folder("runs/P1e6/g1e-3/s0")``
        """
        loop = read_loop(folder)
        run = loop.run_json
        if run is None:
            raise FileNotFoundError(2, "not a DEM run folder (no run.json)", str(folder))
        if run.get("status", "done") != "done":
            raise ValueError(f"{folder}: status: the run is {run.get('status')!r}, not 'done' (resume or rerun it)")
        inputs = run.get("inputs") or {}
        metrics = run.get("metrics") or {}
        for key in ("gamma_m", "samples_per_cycle"):
            if key not in inputs:
                raise ValueError(f"{folder}: run.json inputs.{key} missing")
        spc = int(inputs["samples_per_cycle"])
        skip = int(inputs.get("skip_cycles", 1))
        P_mean = metrics.get("P_mean")
        if P_mean is None:
            if loop.P is None:
                raise ValueError(f"{folder}: no metrics.P_mean in run.json and no P column")
            n = (loop.gamma.size - 1) // spc
            P_mean = float(np.mean(loop.P[skip * spc : n * spc]))
        if pressure is None:
            pressure = inputs.get("pressure") if inputs.get("pressure") is not None else P_mean
        return cls(pressure=float(pressure), gamma_m=float(inputs["gamma_m"]), seed=int(inputs.get("seed", 0)),
                   P_mean=float(P_mean), gamma=loop.gamma, tau=loop.tau, samples_per_cycle=spc,
                   skip_cycles=skip, source=str(folder))

    @property
    def window(self) -> tuple[int, int]:
        """First and last sample (inclusive) of the permanent cycles."""
        n = (self.gamma.size - 1) // self.samples_per_cycle
        return self.skip_cycles * self.samples_per_cycle, n * self.samples_per_cycle

    @property
    def tau_offset(self) -> float:
        """The centre of the permanent loops, the time average of tau over the permanent cycles (Pa).

        A prepared packing may carry a residual shear stress (the preparation is not exactly
        isotropic); the laws' steady loops are centred on tau = 0, so the time-domain fits and the
        loop plots use tau - tau_offset, the joint fit a free offset per loop (its residual
        centred, which is the best offset). The loop metrics do not depend on it.
        """
        a, b = self.window
        return float(np.mean(self.tau[a:b]))  # whole periods sampled uniformly: the time average

    @property
    def tau_centred(self) -> np.ndarray:
        """tau - tau_offset (Pa), the record the time-domain fits compare with."""
        return self.tau - self.tau_offset

    def metrics(self) -> dict:
        """Loop metrics of the permanent cycles (``constitutive.loop_metrics``): e_diss, e_stored,
        eta, tau_m, gamma_m (J/m^3, Pa, -) and G_sec = tau_m/gamma_m (Pa)."""
        a, b = self.window
        m = loop_metrics(self.gamma[a : b + 1], self.tau[a : b + 1])
        return {"e_diss": m.e_diss, "e_stored": m.e_stored, "eta": m.eta, "tau_m": m.tau_m,
                "gamma_m": m.gamma_m, "G_sec": m.tau_m / m.gamma_m}


# ----------------------------------------------------------------------------------------------
# steady-loop metrics of a law
# ----------------------------------------------------------------------------------------------
def steady_metrics(law, gamma_m) -> tuple[np.ndarray, np.ndarray]:
    """(G_sec, eta) of a law's steady loop at the amplitudes gamma_m (Pa, -), broadcasts.

    G_sec = tau_m/gamma_m, eta = E_diss/(pi tau_m gamma_m) (the paper's loss factor). MasingLaw:
    its closed forms. Dahl family: tau_m = the steady cusp (``constitutive.linearise.steady_cusp``)
    + G_E gamma_m + G_NL gamma_m^3, E_diss = pi gamma_m^2 G'' (``law.complex_modulus``).
    Example: ``steady_metrics(DahlLaw(2.3e9, 9.7e9, 0.24, 929e6), [0.01, 0.15])``
    """
    g = np.atleast_1d(np.asarray(gamma_m, dtype=float))
    if isinstance(law, MasingLaw):
        return np.asarray(law.secant_modulus(g)), np.asarray(law.loss_factor(g))
    from constitutive.integrate import reduced_stress
    from constitutive.linearise import steady_cusp

    tau_m = reduced_stress(steady_cusp(law, g), g, law.G_E, law.G_NL)
    e_diss = np.pi * g * g * np.imag(np.asarray(law.complex_modulus(g)))
    return tau_m / g, e_diss / (np.pi * tau_m * g)


# ----------------------------------------------------------------------------------------------
# the fits at one pressure
# ----------------------------------------------------------------------------------------------
def _centred(r: np.ndarray) -> np.ndarray:
    return r - np.mean(r)


def _centred_cost(tau_data: np.ndarray, tau_model: np.ndarray) -> float:
    """Eq. A3's C with a free stress offset: rms of the centred residual / rms of the centred data."""
    return float(np.sqrt(np.mean(_centred(tau_model - tau_data) ** 2) / np.var(tau_data)))


def _dahl_problems(loops, P):
    problems = []
    for loop in loops:
        data = LoopData(gamma=loop.gamma, tau=loop.tau)
        problem, *_ = _fit._prepare(data, "dahl", P, loop.skip_cycles, False, None)
        problems.append(problem)
    return problems


def _dahl_joint(problems, starts: list[dict]):
    """Joint least squares of (mu_D, G_D, G_E) over the loops; returns (params, C_joint, C per loop)."""
    names = _PARAMS["dahl"]
    # each loop's offset (the packing's residual shear stress) is a free constant, eliminated in
    # closed form: the best offset of a loop is the mean of its residual, so residuals are centred
    norms = [math.sqrt(float(np.var(p.tau)) * p.tau.size * len(problems)) for p in problems]

    def model(params):
        return [_fit._model_stress(p, params) for p in problems]

    def costs(params):
        return np.array([_centred_cost(p.tau, t) for p, t in zip(problems, model(params))])

    start = min(starts, key=lambda s: float(np.mean(costs(s) ** 2)))
    scales = _fit._scales(problems[0], start)
    lo, hi = _fit._bounds(names, start, scales)

    def residual(z):
        params = _fit._from_z(names, z, scales)
        return np.concatenate([_centred(t - p.tau) / n for p, t, n in zip(problems, model(params), norms)])

    z0 = np.clip(_fit._to_z(names, start, scales), lo, hi)
    try:
        sol = least_squares(residual, z0, bounds=(lo, hi), method="trf", x_scale="jac",
                            ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=400)
    except ValueError as error:
        raise _fit.FitError(f"the joint Dahl fit failed: {error}") from None
    if sol.status <= 0 or not np.all(np.isfinite(sol.fun)):
        raise _fit.FitError(f"the joint Dahl fit did not converge ({sol.message})")
    params = _fit._from_z(names, sol.x, scales)
    if sol.x[2] <= lo[2] + 1e-9:
        params["G_E"] = 0.0
    c = costs(params)
    return params, float(np.sqrt(np.mean(c**2))), c


def _masing_residual(model, params, gammas, G_data, eta_data):
    G, eta = steady_metrics(_law(model, params, 0.0), gammas)
    return np.concatenate([np.log(G / G_data), np.log(eta / eta_data)])


def _masing_starts(model, gammas, G_data):
    """Starting points of the curve fits: the hyperbola through the modulus reduction, and for
    masing-split a grid over the curvature a and the elastic branch's strain gamma_E."""
    G0 = 1.05 * float(np.max(G_data))
    ratio = G_data / G0
    gamma_r = float(np.median(gammas * ratio / np.clip(1.0 - ratio, 1e-6, None)))
    if model == "masing":
        return [{"G_max": G0, "gamma_r": gamma_r, "a": 0.9}]
    if model == "masing-gh":
        return [{"G_max": G0, "gamma_r": gamma_r, "a": a} for a in (0.9, 2.0)]
    if model == "masing-elastic":
        return [{"G_max": (1.0 - f) * G0, "gamma_r": gamma_r, "a": 0.9, "G_E": f * G0} for f in (0.01, 0.1)]
    g_lo, g_hi = float(np.min(gammas)), float(np.max(gammas))
    return [{"G_max": 0.6 * G0, "gamma_r": gr, "a": a, "G_E": 0.4 * G0, "gamma_E": gE}
            for gr in (gamma_r, 3.0 * gamma_r) for a in (0.9, 2.0)
            for gE in (math.sqrt(g_lo * g_hi) / 10.0, math.sqrt(g_lo * g_hi))]


def _masing_fit(model, gammas, G_data, eta_data, start: dict | None = None):
    """Least squares of ln(G_sec) and ln(eta) misfits over the parameters of ``model`` (all in
    log), from ``start`` or the best of ``_masing_starts``; returns params."""
    names = _PARAMS[model]
    starts = [start] if start is not None else _masing_starts(model, gammas, G_data)
    a_lo, a_hi = _A_BOUNDS[model]
    best = None
    for s in starts:
        z0 = np.log([s[n] if n != "a" else min(max(s[n], a_lo * 1.01), a_hi * 0.999) for n in names])
        lo = np.array([{"G_max": z0[0] - math.log(1e3), "gamma_r": math.log(1e-8), "a": math.log(a_lo),
                        "G_E": z0[0] - math.log(1e4), "gamma_E": math.log(1e-8)}[n] for n in names])
        hi = np.array([{"G_max": z0[0] + math.log(1e3), "gamma_r": math.log(10.0), "a": math.log(a_hi),
                        "G_E": z0[0] + math.log(1e3), "gamma_E": math.log(10.0)}[n] for n in names])
        z0 = np.clip(z0, lo + 1e-9, hi - 1e-9)

        def residual(z):
            return _masing_residual(model, dict(zip(names, np.exp(z))), gammas, G_data, eta_data)

        sol = least_squares(residual, z0, bounds=(lo, hi), method="trf", x_scale="jac",
                            ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=400)
        if np.all(np.isfinite(sol.fun)) and (best is None or sol.cost < best.cost):
            best = sol
    if best is None:
        raise _fit.FitError(f"the {model} fit did not converge")
    return {n: float(v) for n, v in zip(names, np.exp(best.x))}


def _law(model: str, params: dict, P: float):
    if model == "dahl":
        return DahlLaw(G_E=params["G_E"], G_D=params["G_D"], mu_D=params["mu_D"], P=P)
    if model in ("masing-split", "masing-gh"):
        return MasingLaw(**params, b=1.0)
    return MasingLaw(**params)


@dataclass
class PressureFit:
    """The fits at one pressure (SI units).

    pressure: the campaign key (Pa); P: mean measured pressure of its runs (Pa), the law's P;
    seeds; amplitudes: rows per amplitude (gamma_m, data means and seed std of G_sec and eta,
    n_loops, tau_offset); params / laws / seed_std / per_seed: per model; misfits: per model, per
    amplitude {G_sec, eta} relative errors and {G_sec_in_std, eta_in_std} in seed std (None: one seed); max_misfit per model; rmse: per model, the joint C over the loops;
    single: the single-loop Dahl fits (one per amplitude: mu_D, G_D, G_E, xi, Psi, C), with the
    paper's amplitude-dependent split Psi_paper = beta xi/(1 + beta xi) at the same xi for comparison.
    """

    pressure: float
    P: float
    seeds: list
    amplitudes: list
    params: dict = field(default_factory=dict)
    laws: dict = field(default_factory=dict)
    seed_std: dict = field(default_factory=dict)
    per_seed: dict = field(default_factory=dict)
    misfits: dict = field(default_factory=dict)
    max_misfit: dict = field(default_factory=dict)
    rmse: dict = field(default_factory=dict)
    single: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


def _group(values, rtol=1e-6):
    """Group indices of nearly equal positive floats; returns [(representative value, [indices])]."""
    groups = []
    for i, v in enumerate(values):
        for rep, members in groups:
            if abs(v - rep) <= rtol * rep:
                members.append(i)
                break
        else:
            groups.append((v, [i]))
    return sorted(groups)


def _in_std(difference, std):
    return float(abs(difference) / std) if std > 0 else None


def _loop_rmse(law, loop: AmplitudeLoop) -> float:
    a, b = loop.window
    return _centred_cost(loop.tau[a : b + 1], law.stress_history(loop.gamma[: b + 1])[a:])


def _fit_pressure(loops: list[AmplitudeLoop], models: tuple[str, ...]) -> PressureFit:
    P = float(np.mean([loop.P_mean for loop in loops]))
    metrics = [loop.metrics() for loop in loops]
    gam = np.array([m["gamma_m"] for m in metrics])
    G = np.array([m["G_sec"] for m in metrics])
    eta = np.array([m["eta"] for m in metrics])
    seeds = sorted({loop.seed for loop in loops})
    rows, amp_members = [], []
    for rep, members in _group([loop.gamma_m for loop in loops]):
        amp_members.append(members)
        rows.append({"gamma_m_imposed": rep, "gamma_m": float(np.mean(gam[members])),
                     "G_sec": float(np.mean(G[members])), "G_sec_std": float(np.std(G[members], ddof=1)) if len(members) > 1 else 0.0,
                     "eta": float(np.mean(eta[members])), "eta_std": float(np.std(eta[members], ddof=1)) if len(members) > 1 else 0.0,
                     "n_loops": len(members),
                     "tau_offset": float(np.mean([loops[i].tau_offset for i in members]))})
    if np.any(eta <= 0) or np.any(G <= 0):
        raise ValueError(f"tau: a loop at P = {P:.4g} Pa dissipates no energy or has tau_m <= 0; "
                         "the loops must run clockwise with tau in Pa")
    out = PressureFit(pressure=loops[0].pressure, P=P, seeds=seeds, amplitudes=rows)
    off = [abs(loop.tau_offset) / m["tau_m"] for loop, m in zip(loops, metrics)]
    if max(off) > 0.05:
        out.warnings.append(f"P = {P:.4g} Pa: the loops are centred off tau = 0 by up to {max(off):.3g} tau_m (a "
                            "residual shear stress of the prepared packing); the time-domain fits take a free offset per loop")
    if len(seeds) < 2:
        out.warnings.append(f"P = {P:.4g} Pa: one seed only, the seed scatter (uncertainty) is not measured")
    if len(rows) < 3:
        out.warnings.append(f"P = {P:.4g} Pa: {len(rows)} amplitude(s) only; a law over the amplitude range needs >= 3")
    by_seed = {s: [i for i, loop in enumerate(loops) if loop.seed == s] for s in seeds}

    if "dahl" in models:
        problems = _dahl_problems(loops, P)
        starts = []
        for members in amp_members:
            i = members[0]
            try:
                r = _fit.fit_loop(LoopData(gamma=loops[i].gamma, tau=loops[i].tau_centred), pressure=P,
                                  skip_cycles=loops[i].skip_cycles)
            except (_fit.FitError, ValueError):
                continue
            starts.append(dict(r.parameters))
            out.single.append({"gamma_m": float(gam[i]), **{k: float(v) for k, v in r.parameters.items()},
                               "xi": r.xi, "Psi": r.Psi, "Psi_paper": float(psi_of_xi(r.xi)), "rmse": r.rmse})
        if not starts:
            raise _fit.FitError(f"P = {P:.4g} Pa: no single loop could be fitted to start the joint Dahl fit")
        params, c_joint, _ = _dahl_joint(problems, starts)
        out.params["dahl"], out.rmse["dahl"] = params, c_joint
        out.per_seed["dahl"] = [_dahl_joint([problems[i] for i in idx], [params])[0] for idx in by_seed.values()]
    for model in models:
        if model == "dahl":
            continue
        # the pooled fit is to the seed means per amplitude, the values its misfits are measured against
        params = _masing_fit(model, *(np.array([r[k] for r in rows]) for k in ("gamma_m", "G_sec", "eta")))
        out.params[model] = params
        out.per_seed[model] = [_masing_fit(model, gam[idx], G[idx], eta[idx], params) for idx in by_seed.values()]
    for model in models:
        law = _law(model, out.params[model], P)
        out.laws[model] = law
        out.seed_std[model] = {k: float(np.std([s[k] for s in out.per_seed[model]], ddof=1))
                               if len(seeds) > 1 else 0.0 for k in _PARAMS[model]}
        Gm, em = steady_metrics(law, np.array([r["gamma_m"] for r in rows]))
        out.misfits[model] = [{"gamma_m": r["gamma_m"], "G_sec": float(Gm[j] / r["G_sec"] - 1.0),
                               "eta": float(em[j] / r["eta"] - 1.0),
                               # the misfit in seed standard deviations (None with one seed)
                               "G_sec_in_std": _in_std(Gm[j] - r["G_sec"], r["G_sec_std"]),
                               "eta_in_std": _in_std(em[j] - r["eta"], r["eta_std"])} for j, r in enumerate(rows)]
        out.max_misfit[model] = float(max(max(abs(m["G_sec"]), abs(m["eta"])) for m in out.misfits[model]))
        if model != "dahl":
            out.rmse[model] = float(np.sqrt(np.mean([_loop_rmse(law, loop) ** 2 for loop in loops])))
    return out


# ----------------------------------------------------------------------------------------------
# campaign
# ----------------------------------------------------------------------------------------------
def _power_law(P, values, P_ref):
    """a, b, b_stderr of values = a (P/P_ref)^b by least squares in log-log (b = 0 for one pressure)."""
    x = np.log(np.asarray(P) / P_ref)
    y = np.log(np.asarray(values))
    if x.size == 1:
        return float(np.exp(y[0])), 0.0, float("nan")
    A = np.column_stack([np.ones_like(x), x])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    b_se = float("nan")
    if x.size > 2:
        r = y - A @ coef
        cov = np.linalg.inv(A.T @ A) * float(r @ r) / (x.size - 2)
        b_se = float(math.sqrt(max(cov[1, 1], 0.0)))
    return float(math.exp(coef[0])), float(coef[1]), b_se


@dataclass
class CampaignFit:
    """A campaign's fitted law: per pressure the fits (``PressureFit``), across pressures the
    power laws p = a (P/P_ref)^b of the chosen model's parameters.

    model: the chosen law ("dahl" | "masing" | "masing-split", or a forced variant); reason: why; pressures: PressureFit per pressure
    (ascending P); P_ref (Pa); power_laws: {name: {a, b, b_stderr}}; validity: gamma_min,
    gamma_max (measured amplitudes), pressure_min, pressure_max (Pa: the loops' mean measured
    pressures and their campaign keys);
    warnings. Example: ``fit_campaign(loops).law_at(2e6)``.
    """

    model: str
    reason: str
    pressures: list
    P_ref: float
    power_laws: dict
    validity: dict
    warnings: list
    candidates: tuple
    _loops: list = field(default_factory=list, repr=False)

    def _pressure_dependence(self) -> dict:
        return {"P_ref": self.P_ref, "parameters": {k: {"a": v["a"], "b": v["b"]} for k, v in self.power_laws.items()}}

    def _law_table(self) -> dict:
        from constitutive.material import law_table

        ref = self.pressures[0].laws[self.model]
        return law_table(ref, _FILE_MODEL.get(self.model, self.model))

    def law_at(self, P):
        """The fitted law at the confining pressure P (Pa): the power laws evaluated at P.

        Raises ValueError naming P and the calibrated range when P lies outside it.
        Example: ``campaign.law_at(1e6).G_T``
        """
        from constitutive.material import law_at_pressure

        return law_at_pressure(self._law_table(), self._pressure_dependence(), P, self.validity)

    def uncertainty(self) -> dict:
        """The ``[uncertainty]`` table: seed scatter of each parameter (std over the per-seed fits)."""
        rel = {}
        for k in _PARAMS[self.model]:
            r = [pf.seed_std[self.model][k] / abs(pf.params[self.model][k])
                 for pf in self.pressures if pf.params[self.model][k] != 0.0]
            rel[k] = float(max(r)) if r else float("nan")
        return {
            "method": "seed scatter: std (ddof 1) over the seeds of the per-seed fits (all amplitudes of one seed), "
                      "at each pressure; relative = the largest std/value over the pressures",
            "n_seeds": [len(pf.seeds) for pf in self.pressures],
            "relative": rel,
            "exponent_stderr": {k: v["b_stderr"] for k, v in self.power_laws.items()},
            "per_pressure": [{"P": pf.P, "std": dict(pf.seed_std[self.model])} for pf in self.pressures],
        }

    def summary(self) -> dict:
        """Everything as a JSON-able dict (model, reason, warnings, validity, power laws, per pressure;
        non-finite numbers as None)."""
        out = {
            "model": self.model, "reason": self.reason, "candidates": list(self.candidates),
            "misfit_limit": MISFIT_LIMIT, "warnings": list(self.warnings), "validity": dict(self.validity),
            "P_ref": self.P_ref, "power_laws": self.power_laws, "uncertainty": self.uncertainty(),
            "pressures": [{
                "pressure": pf.pressure, "P": pf.P, "seeds": pf.seeds, "amplitudes": pf.amplitudes,
                "params": pf.params, "seed_std": pf.seed_std, "per_seed": pf.per_seed,
                "misfits": pf.misfits, "max_misfit": pf.max_misfit, "rmse": pf.rmse,
                "single_loop_dahl": pf.single,
            } for pf in self.pressures],
        }
        return _json_safe(json.loads(json.dumps(out, default=float)))

    def write_material(self, path, density, provenance: dict, overwrite: bool = False) -> Path:
        """Write material.toml: [law] at P_ref, density (kg/m^3), [validity], [uncertainty],
        [pressure_dependence] (two or more pressures), [calibration] (model choice, misfits),
        [provenance] (the caller's, e.g. spec, commit, campaign path; plus date, n_runs and the
        runs' folders unless given). FileExistsError unless ``overwrite``.

        Example: ``campaign.write_material("m.toml", density=0.64 * 7850, provenance={"campaign": "runs/"})``"""
        from constitutive.material import write_material

        law = self.law_at(self.P_ref)
        calibration = {
            "method": "constitutive.fit_amplitudes.fit_campaign", "model": self.model, "reason": self.reason,
            "candidates": list(self.candidates), "misfit_limit": MISFIT_LIMIT, "warnings": list(self.warnings),
            "pressures": [{"P": pf.P, "pressure": pf.pressure, "seeds": len(pf.seeds),
                           "amplitudes": [r["gamma_m"] for r in pf.amplitudes],
                           "max_misfit": pf.max_misfit, "rmse": pf.rmse,
                           "params": pf.params[self.model],
                           # the chosen law's per amplitude (relative, and in seed std with several seeds)
                           "misfits": pf.misfits[self.model]} for pf in self.pressures],
        }
        pd = self._pressure_dependence() if len(self.pressures) > 1 else None
        from datetime import datetime, timezone

        provenance = {"date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                      "n_runs": len(self._loops), "runs": [loop.source for loop in self._loops if loop.source],
                      **(provenance or {})}
        return write_material(path, law, provenance=provenance, model=_FILE_MODEL.get(self.model, self.model),
                              overwrite=overwrite,
                              density=density, validity=self.validity, uncertainty=self.uncertainty(),
                              pressure_dependence=pd, calibration=calibration)

    def plot(self, outdir) -> list[Path]:
        """PNG figures in ``outdir``: per pressure the G_sec/G_max and eta curves versus gamma_m and
        the normalised loops with the fit; the parameters versus P (two or more pressures)."""
        from constitutive.plots_amplitudes import plot_campaign

        return plot_campaign(self, outdir)


def misfit_text(fit: CampaignFit) -> str:
    """The per-amplitude misfits of every candidate as a text table (relative error of G_sec and
    eta against the seed means, and in seed standard deviations when there are several seeds).
    Example: ``print(misfit_text(fit_campaign(loops)))``
    """
    lines = []
    for pf in fit.pressures:
        lines.append(f"misfits at P = {pf.P:.5g} Pa (model - data) / data, [in seed std]; chosen: {fit.model}")
        lines.append(f"  {'candidate':<13} {'gamma_m':>8} {'G_sec':>16} {'eta':>16}")
        for model in fit.candidates:
            for m in pf.misfits[model]:
                cells = [f"{m[k]:+8.1%}" + (f" [{m[k + '_in_std']:4.1f}]" if m[k + "_in_std"] is not None else "")
                         for k in ("G_sec", "eta")]
                lines.append(f"  {model:<13} {m['gamma_m']:8.2g} {cells[0]:>16} {cells[1]:>16}")
            lines.append(f"  {model:<13} largest {pf.max_misfit[model]:.1%}")
    return "\n".join(lines)


def _json_safe(value):
    """NaN and infinities (e.g. an exponent's standard error from two pressures) become None."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def fit_campaign(loops: list[AmplitudeLoop], model: str = "auto") -> CampaignFit:
    """Fit one law to the loops of all amplitudes, at every pressure of the campaign (module docstring).

    ``model``: "auto" (the model rule) or one of ``CAMPAIGN_MODELS``' candidates. Raises ValueError for an empty list,
    an unknown model, or unusable loops; FitError when a fit does not converge.
    Example: ``fit_campaign([AmplitudeLoop.from_run_folder(f) for f in folders]).summary()``
    """
    if model not in CAMPAIGN_MODELS:
        raise ValueError(f"model: must be one of {', '.join(CAMPAIGN_MODELS)}, got {model!r}")
    loops = list(loops)
    if not loops:
        raise ValueError("loops: no loop given")
    if not all(isinstance(loop, AmplitudeLoop) for loop in loops):
        raise ValueError("loops: must be AmplitudeLoop objects")
    candidates = _CANDIDATES if model == "auto" else (model,)
    pressures = [_fit_pressure([loops[i] for i in members], candidates)
                 for _, members in _group([loop.pressure for loop in loops])]
    pressures.sort(key=lambda pf: pf.P)
    warnings = [w for pf in pressures for w in pf.warnings]
    worst = {m: max(pf.max_misfit[m] for pf in pressures) for m in candidates}
    listed = ", ".join(f"{m} {worst[m]:.1%}" for m in candidates)
    holding = [m for m in candidates if worst[m] <= MISFIT_LIMIT]
    if model != "auto":
        chosen = model
        reason = f"forced (model = {model!r}); largest misfit {worst[model]:.1%}"
    elif holding:
        chosen = holding[0]   # the candidate with the fewest parameters that holds the limit
        reason = (f"auto: {chosen} holds G_sec and eta within {worst[chosen]:.1%} <= {MISFIT_LIMIT:.0%} over the "
                  f"amplitudes, with the fewest parameters of those that do (largest misfits: {listed})")
    else:
        chosen = min(candidates, key=lambda m: worst[m])
        reason = f"auto: no candidate holds {MISFIT_LIMIT:.0%} (largest misfits: {listed}); {chosen} has the smallest"
    if model == "auto" and worst["dahl"] > MISFIT_LIMIT:
        warnings.append(f"the Dahl law cannot hold both eta and G_secant within {MISFIT_LIMIT:.0%} over the "
                        f"amplitude range (largest misfit {worst['dahl']:.1%}); using the {chosen} law "
                        f"(largest misfit {worst[chosen]:.1%})")
    if worst[chosen] > MISFIT_LIMIT:
        z = [m[k] for pf in pressures for m in pf.misfits[chosen] for k in ("G_sec_in_std", "eta_in_std")]
        scatter = ("; every misfit lies within 2 seed standard deviations of the data" if z and
                   all(v is not None and v <= 2.0 for v in z) else "")
        warnings.append(f"the {chosen} law misses G_sec or eta by up to {worst[chosen]:.1%} "
                        f"(> {MISFIT_LIMIT:.0%}) at some amplitude: see the per-amplitude misfits{scatter}")
    Ps = np.array([pf.P for pf in pressures])
    P_ref = float(np.exp(np.mean(np.log(Ps))))
    power_laws = {}
    for name in _PARAMS[chosen]:
        values = np.array([pf.params[chosen][name] for pf in pressures])
        if np.all(values > 0):
            a, b, b_se = _power_law(Ps, values, P_ref)
        else:
            a, b, b_se = float(np.mean(values)), 0.0, float("nan")
            if len(pressures) > 1:
                warnings.append(f"{name} is 0 at some pressure: held at its mean {a:.4g} (no power law)")
        power_laws[name] = {"a": a, "b": b, "b_stderr": b_se}
    if chosen in _A_BOUNDS and len(pressures) > 1:
        ends = power_laws["a"]["a"] * (np.array([Ps.min(), Ps.max()]) / P_ref) ** power_laws["a"]["b"]
        a_max = _A_BOUNDS[chosen][1]
        if np.any(ends > a_max):
            # the curvature a is bounded (concave backbone): a power law crossing it is replaced
            values = np.array([pf.params[chosen]["a"] for pf in pressures])
            power_laws["a"] = {"a": float(np.exp(np.mean(np.log(values)))), "b": 0.0, "b_stderr": float("nan")}
            warnings.append(f"the power law of a exceeds its bound {a_max:g} inside the pressure range: a is held at "
                            f"the geometric mean {power_laws['a']['a']:.4g} of its fitted values")
    if len(pressures) > 1:
        pred = {name: power_laws[name]["a"] * (Ps / P_ref) ** power_laws[name]["b"] for name in power_laws}
        for name in power_laws:
            values = np.array([pf.params[chosen][name] for pf in pressures])
            dev = np.max(np.abs(pred[name] / np.where(values != 0, values, 1.0) - 1.0))
            if np.all(values > 0) and dev > MISFIT_LIMIT:
                warnings.append(f"the power law of {name} misses its fitted values by up to {dev:.1%}: "
                                "P-dependence not a clean power law")
    gammas = [r["gamma_m"] for pf in pressures for r in pf.amplitudes]
    # the pressures the loops were measured at, and the campaign's own keys (targets): a single-pressure
    # material is valid from its target to the loops' mean stresses, not at one measured point only
    measured = [float(lp.P_mean) for lp in loops] + [float(lp.pressure) for lp in loops]
    validity = {"gamma_min": float(min(gammas)), "gamma_max": float(max(gammas)),
                "pressure_min": float(min(measured)), "pressure_max": float(max(measured))}
    return CampaignFit(model=chosen, reason=reason, pressures=pressures, P_ref=P_ref, power_laws=power_laws,
                       validity=validity, warnings=warnings, candidates=candidates, _loops=loops)
