"""DEM amplitude campaigns: one grain spec, many cyclic-shear runs, on a dask.distributed cluster.

A campaign is the calibration experiment of the paper (Sec. 2) repeated over confining states
(pressures P, or volume fractions phi), strain amplitudes gamma_m and seeds, as described by a
``beamdamp-grains/1`` TOML spec (:data:`SCHEMA`, :func:`read_spec`). Each (state, seed) is prepared
once -- generation, compression, relaxation, in ``OUTDIR/preparations/<name>`` -- and every amplitude
is sheared from that relaxed packing (``ShearInputs(packing=...)``) in ``OUTDIR/runs/<name>``, each
shear a dask task depending on its preparation. ``OUTDIR/campaign.json`` (format
:data:`CAMPAIGN_FORMAT`) is rewritten atomically as cases finish; ``resume=True`` skips finished
cases and continues interrupted ones from their checkpoints.

Per case (SI, compression positive): G_secant = tau_m / gamma_m (Pa, work-conjugate tau_m of the
permanent cycles), eta = e_diss / (2 pi e_stored), P_mean, Z_mean (from run.json ``metrics``).

Example::

    from dem.campaign import read_spec, run_campaign
    campaign = run_campaign(read_spec("examples/glass_beads_30kPa.toml"), "campaigns/glass", workers=2)
    [(c["gamma_m"], c["eta"], c["G_secant"]) for c in campaign["cases"]]
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import sys
import time
import tomllib
import uuid
from dataclasses import dataclass
from pathlib import Path

CAMPAIGN_FORMAT = "beamdamp-campaign/1"
SPEC_FORMAT = "beamdamp-grains/1"

#: Seconds a client waits for a ``--scheduler`` to answer before giving up (one-line error).
CONNECT_TIMEOUT_S = 8.0


# ---------------------------------------------------------------------------------------------
# the spec


@dataclass(frozen=True)
class Key:
    """One spec key: default, kind ("float", "int", "floats": a list of floats; "choice": one of
    the strings in lo), allowed range lo..hi (open or closed ends), the range as users read it, and
    what it means (with its unit)."""

    default: object
    kind: str
    lo: float
    hi: float
    lo_open: bool
    hi_open: bool
    range_text: str
    meaning: str


_INF = math.inf

#: The spec contract, table by table. [grains], [state], [campaign] defaults: glass beads at 30 kPa;
#: [numerics] defaults: those of dem.protocol.ShearInputs (a test checks they agree).
SCHEMA: dict[str, dict[str, Key]] = {
    "grains": {
        "E": Key(63e9, "float", 0, _INF, True, False, "> 0", "Young's modulus of the grains (Pa)"),
        "nu": Key(0.23, "float", -1, 0.5, True, True, "(-1, 0.5)", "Poisson ratio of the grains"),
        "rho": Key(2500.0, "float", 0, _INF, True, False, "> 0", "grain density (kg/m^3)"),
        "mu": Key(0.3, "float", 0, _INF, False, False, ">= 0", "inter-particle friction coefficient mu_p"),
        "radius": Key(0.5e-3, "float", 0, _INF, True, False, "> 0", "mean grain radius (m)"),
        "polydispersity": Key(0.2, "float", 0, 1, False, True, "[0, 1)",
                              "radii uniform in radius * (1 +- polydispersity)"),
    },
    "state": {
        "pressure": Key([30e3], "floats", 0, _INF, True, False, "> 0",
                        "confining pressures P (Pa): servo-controlled preparation to the mean wall stress P"),
        "phi": Key(None, "floats", 0.58, 0.75, False, False, "[0.58, 0.75]",
                   "instead of pressure: target volume fractions (volume-controlled preparation)"),
    },
    "campaign": {
        "gamma_m": Key([1e-5, 1e-4, 1e-3, 1e-2], "floats", 0, 1, True, True, "(0, 1)",
                       "shear strain amplitudes gamma_m = tan theta_m"),
        "seeds": Key(3, "int", 1, _INF, False, False, ">= 1", "packings per state (seeds 0 .. seeds-1)"),
        "n": Key(1000, "int", 8, _INF, False, False, ">= 8", "grains per packing"),
        "cycles": Key(3, "int", 2, _INF, False, False, ">= 2 and > skip_cycles", "shear cycles per run"),
        "inertial_number": Key(1e-3, "float", 0, 1, True, False, "(0, 1]",
                               "I = gamma_dot_max r_mean / sqrt(P / rho), sets the shear frequency"),
        "shear_control": Key("auto", "choice", ("auto", "volume", "pressure"), None, False, False,
                             '"auto", "volume" or "pressure"',
                             "pressure: the y walls hold the mean stress at P during the shear, every loop at P "
                             "(needs [state] pressure); volume: constant-volume shear, the paper's, the mean stress "
                             "drifts with dilatancy; auto (default): pressure with [state] pressure, volume with phi"),
    },
    "numerics": {
        "samples_per_cycle": Key(200, "int", 8, _INF, False, False, ">= 8", "samples written per cycle"),
        "skip_cycles": Key(1, "int", 0, _INF, False, False, ">= 0 and < cycles",
                           "transient cycles left out of the metrics"),
        "dt_factor": Key(1.0, "float", 0, 6.08, True, False, "(0, Rayleigh bound ~6]",
                         "c_dt in dt = c_dt r_min / sqrt(M_p / rho)"),
        "compression_speed": Key(1e-4, "float", 0, 0.1, True, False, "(0, 0.1]",
                                 "wall speed while compressing / sqrt(M_p / rho)"),
        "compression_mu": Key(None, "float", 0, _INF, False, False, ">= 0",
                              "friction while preparing (not set: [grains] mu; 0 packs denser and faster)"),
        "preparation_damping": Key(0.2, "float", 0, 1, False, True, "[0, 1)",
                                   "local damping while compressing and relaxing (never while shearing)"),
        "relax_tol": Key(1e-6, "float", 0, 1, True, True, "(0, 1)", "E_kin / E_el that ends the relaxation"),
        "max_hours": Key(2.0, "float", 0, _INF, True, False, "> 0", "refuse any single run estimated longer (h)"),
    },
}

#: Spec key -> dem.protocol.ShearInputs field, for every key that is a field there.
SHEAR_FIELDS = ("E", "nu", "rho", "mu", "radius", "polydispersity", "n", "cycles", "inertial_number", "shear_control",
                "samples_per_cycle", "skip_cycles", "dt_factor", "compression_speed", "compression_mu",
                "preparation_damping", "relax_tol", "max_hours")


def _where(source) -> str:
    return f"spec {source}: " if source else "spec: "


def _check_value(table: str, name: str, key: Key, value, source) -> object:
    """The value in normal form (float, int or a sorted list of floats), or ValueError naming it."""
    label = f"{_where(source)}[{table}] {name}"

    def number(v, integer: bool):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            kind = "an integer" if integer else "a number"
            raise ValueError(f"{label} must be {kind} {key.range_text}, got {v!r}")
        v = int(v) if integer else float(v)
        ok = math.isfinite(v) and (v > key.lo if key.lo_open else v >= key.lo) and (v < key.hi if key.hi_open else v <= key.hi)
        if not ok:
            raise ValueError(f"{label} must be {key.range_text}, got {v!r}")
        return v

    if key.kind == "choice":
        if value not in key.lo:
            raise ValueError(f"{label} must be {key.range_text}, got {value!r}")
        return value
    if key.kind == "floats":
        values = value if isinstance(value, list) else [value]
        if not values:
            raise ValueError(f"{label} must list at least one value {key.range_text}")
        values = sorted(number(v, False) for v in values)
        if len(set(values)) != len(values):
            raise ValueError(f"{label} lists a value twice: {values}")
        return values
    return number(value, key.kind == "int")


def normalize_spec(raw: dict, source=None) -> dict:
    """The spec with every key present (defaults filled in), values checked and lists sorted.

    Refuses (ValueError naming ``[table] key`` and its allowed range) unknown tables and keys,
    values of the wrong type or out of range, both or neither-with-a-table of [state] pressure/phi,
    skip_cycles >= cycles. ``source`` (a path) is named in the messages.

    >>> normalize_spec({"format": "beamdamp-grains/1", "campaign": {"seeds": 1}})["campaign"]["seeds"]
    1
    """
    if not isinstance(raw, dict):
        raise ValueError(f"{_where(source)}a TOML table is expected")
    unknown = sorted(set(raw) - set(SCHEMA) - {"format"})
    if unknown:
        raise ValueError(f"{_where(source)}unknown key or table {unknown[0]!r} (allowed: format, "
                         + ", ".join(f"[{t}]" for t in SCHEMA) + ")")
    if raw.get("format") != SPEC_FORMAT:
        raise ValueError(f"{_where(source)}format must be {SPEC_FORMAT!r}, got {raw.get('format')!r}")
    spec: dict = {"format": SPEC_FORMAT}
    for table, keys in SCHEMA.items():
        given = raw.get(table, {})
        if not isinstance(given, dict):
            raise ValueError(f"{_where(source)}[{table}] must be a table, got {given!r}")
        unknown = sorted(set(given) - set(keys))
        if unknown:
            raise ValueError(f"{_where(source)}[{table}] unknown key {unknown[0]!r} (allowed: {', '.join(keys)})")
        spec[table] = {}
        for name, key in keys.items():
            if name in given:
                spec[table][name] = _check_value(table, name, key, given[name], source)
            elif key.default is not None:
                spec[table][name] = list(key.default) if isinstance(key.default, list) else key.default
    state = spec["state"]
    if "phi" in raw.get("state", {}):
        if "pressure" in raw["state"]:
            raise ValueError(f"{_where(source)}[state] give either pressure or phi, not both")
        del state["pressure"]
    if spec["campaign"]["shear_control"] == "auto":
        spec["campaign"]["shear_control"] = "pressure" if "pressure" in state else "volume"
    if spec["numerics"]["skip_cycles"] >= spec["campaign"]["cycles"]:
        raise ValueError(f"{_where(source)}[numerics] skip_cycles must be < [campaign] cycles "
                         f"({spec['campaign']['cycles']}), got {spec['numerics']['skip_cycles']}")
    # the protocol's own checks (e.g. the Rayleigh bound at this nu) as a backstop, named by key
    try:
        preparation_inputs(spec, state_values(spec)[0], 0).validate()
    except ValueError as error:
        name = str(error).split()[0]
        table = next((t for t, keys in SCHEMA.items() if name in keys), "campaign")
        raise ValueError(f"{_where(source)}[{table}] {error}") from None
    return spec


def read_spec(path) -> dict:
    """Read and normalise a ``beamdamp-grains/1`` TOML spec file (:func:`normalize_spec`)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "spec file not found", str(path))
    try:
        with open(path, "rb") as handle:
            raw = tomllib.load(handle)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"spec {path}: not valid TOML ({error})") from None
    return normalize_spec(raw, source=path)


def spec_hash(spec: dict) -> str:
    """sha256 of the normalised spec's canonical JSON (sorted keys): equal hashes, equal campaigns."""
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()


def spec_changes(old: dict, new: dict) -> list[str]:
    """``[table] key: old -> new`` for every key whose value differs between two normalised specs."""
    changes = []
    for table in sorted(set(old) | set(new)):
        a, b = old.get(table), new.get(table)
        if not isinstance(a, dict) or not isinstance(b, dict):
            if a != b:
                changes.append(f"{table}: {a!r} -> {b!r}")
            continue
        for name in sorted(set(a) | set(b)):
            if a.get(name) != b.get(name):
                changes.append(f"[{table}] {name}: {a.get(name)!r} -> {b.get(name)!r}")
    return changes


def state_mode(spec: dict) -> str:
    """"pressure" (servo-controlled preparation) or "phi" (volume-controlled)."""
    return "phi" if "phi" in spec["state"] else "pressure"


def state_values(spec: dict) -> list[float]:
    return list(spec["state"][state_mode(spec)])


def _name(spec: dict, state: float, seed: int, gamma_m: float | None = None) -> str:
    head = f"phi{state:g}" if state_mode(spec) == "phi" else f"p{state:g}"
    return f"{head}_seed{seed}" + ("" if gamma_m is None else f"_gm{gamma_m:g}")


def campaign_cases(spec: dict) -> list[dict]:
    """Every case of the campaign: state x seed x gamma_m, with its run folder and preparation.

    >>> s = normalize_spec({"format": "beamdamp-grains/1", "campaign": {"seeds": 1, "gamma_m": [1e-3]}})
    >>> [c["folder"] for c in campaign_cases(s)]
    ['runs/p30000_seed0_gm0.001']
    """
    mode = state_mode(spec)
    cases = []
    for state in state_values(spec):
        for seed in range(spec["campaign"]["seeds"]):
            for gamma_m in spec["campaign"]["gamma_m"]:
                cases.append({
                    "pressure": state if mode == "pressure" else None,
                    "phi_target": state if mode == "phi" else None,
                    "gamma_m": gamma_m,
                    "seed": seed,
                    "folder": f"runs/{_name(spec, state, seed, gamma_m)}",
                    "preparation": f"preparations/{_name(spec, state, seed)}",
                    "status": "pending",
                })
    return cases


def _common_inputs(spec: dict) -> dict:
    values = {**spec["grains"], **spec["campaign"], **spec["numerics"]}
    return {name: values[name] for name in SHEAR_FIELDS if name in values}


def preparation_inputs(spec: dict, state: float, seed: int):
    """ShearInputs of the preparation of (state, seed): compress and relax, then one cycle at the
    smallest amplitude (a by-product; only its prepared.npz and derived values are used)."""
    from dem.protocol import ShearInputs

    fields = _common_inputs(spec)
    fields.update(cycles=1, skip_cycles=0, samples_per_cycle=8, gamma_m=min(spec["campaign"]["gamma_m"]), seed=seed)
    if state_mode(spec) == "phi":
        fields["phi"] = state
    else:
        fields["pressure"] = state
        # the by-product cycle as short as the protocol allows: no noise cycle, no minimum period
        # (the cases keep the protocol's defaults for both)
        known = {f.name for f in dataclasses.fields(ShearInputs)}
        fields.update({k: v for k, v in (("noise_cycle", False), ("min_period_transits", 0.0)) if k in known})
    return ShearInputs(**fields)


def case_inputs(spec: dict, case: dict, packing: str, phi: float):
    """ShearInputs of one case: shear the preparation's relaxed state (its prepared.npz: positions,
    velocities and contact history, so every amplitude starts from the very same grains, with no
    second servo or relaxation) at gamma_m. ``phi`` (the packing's) only feeds the cost estimate."""
    from dem.protocol import ShearInputs

    fields = _common_inputs(spec)
    fields.update(gamma_m=case["gamma_m"], seed=case["seed"], packing=str(packing), phi=phi)
    if case.get("pressure") is not None:
        fields["pressure"] = case["pressure"]
    return ShearInputs(**fields)


def estimate_campaign(spec: dict, workers: int) -> dict:
    """Steps and time of a whole campaign before it runs: :func:`dem.protocol.estimate_cost` of every
    preparation (servo or compression, relaxation, the by-product cycle) and every case (noise cycle
    and cycles from the prepared state, the box at :func:`dem.protocol.estimate_phi` under pressure).
    ``cpu_s`` is their sum; ``wall_s`` on ``workers`` single-threaded workers the larger of cpu_s /
    workers and the longest chain (a preparation and its longest case: the cases wait for it).

    >>> est = estimate_campaign(normalize_spec({"format": "beamdamp-grains/1", "campaign": {"n": 64, "seeds": 1}}), 2)
    >>> est["preparations"], est["cases"], est["wall_s"] >= est["cpu_s"] / 2
    (1, 4, True)
    """
    from dem.protocol import estimate_cost, estimate_phi

    g, c = spec["grains"], spec["campaign"]
    n, r, dr = c["n"], g["radius"], g["polydispersity"]
    volume = n * 4.0 / 3.0 * math.pi * r**3 * (1.0 + dr * dr)
    pressure = state_mode(spec) == "pressure"
    steps = cpu = chain = 0.0
    preparations = cases = 0
    for state in state_values(spec):
        for seed in range(c["seeds"]):
            inp = preparation_inputs(spec, state, seed)
            prep = estimate_cost(inp, r * (1.0 - dr), r, n, (volume / inp.phi_initial) ** (1.0 / 3.0))
            phi = estimate_phi(n, r, dr) if pressure else state
            longest = 0.0
            for gamma_m in c["gamma_m"]:
                case = {"gamma_m": gamma_m, "seed": seed, "pressure": state if pressure else None}
                est = estimate_cost(case_inputs(spec, case, "prepared.npz", phi), r * (1.0 - dr), r, n,
                                    (volume / phi) ** (1.0 / 3.0))
                steps, cpu, cases = steps + est["total_steps"], cpu + est["wall_s"], cases + 1
                longest = max(longest, est["wall_s"])
            steps, cpu, preparations = steps + prep["total_steps"], cpu + prep["wall_s"], preparations + 1
            chain = max(chain, prep["wall_s"] + longest)
    return {"preparations": preparations, "cases": cases, "total_steps": int(steps), "cpu_s": cpu,
            "wall_s": max(cpu / max(int(workers), 1), chain), "workers": int(workers)}


# ---------------------------------------------------------------------------------------------
# the tasks (run on dask workers; plain functions of picklable arguments)


def _worker_setup() -> str:
    """One numba thread per worker (the campaign's parallelism is the workers'); the worker's address.
    Outside a worker (a task called in-process: tests, serial use) the process's threads are left
    alone: setting them there changed every later Numba parallel call of that process."""
    try:
        from distributed import get_worker

        address = get_worker().address
    except (ImportError, ValueError):
        return "local"
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # effective if numba is not imported yet
    import numba

    numba.set_num_threads(1)  # and if it is (unpickling the inputs imports dem)
    return address


def _run_or_resume(inputs, folder: Path):
    """run_shear into an absent or empty folder, resume_shear one that holds a run (a retried task,
    --resume): the same code path wherever the folder stands.

    The task holds an exclusive lock (OUTDIR/locks/<name>.lock, released when its process ends) so
    that two tasks never write one folder: a task left running on a remote worker after its client
    was stopped, and the same case of a resumed campaign."""
    import fcntl

    from dem.protocol import resume_shear, run_shear

    locks = folder.parent.parent / "locks"
    locks.mkdir(exist_ok=True)
    with open(locks / f"{folder.name}.lock", "w") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(f"{folder} is being run by another task (an earlier campaign's worker?); "
                               "resume again when it has finished") from None
        if (folder / "run.json").is_file():
            return resume_shear(folder, progress=False)
        return run_shear(inputs, folder, progress=False)


def prepare_task(inputs, folder: str) -> dict:
    """Prepare the packing of one (state, seed) in ``folder``; its packing file and pressures.

    Refuses a pressure-controlled spec on a dem version whose protocol has no servo preparation
    (run.json ``derived`` lacks ``P_prepared``) rather than shear a packing at the wrong pressure."""
    worker = _worker_setup()
    start = time.time()
    folder = Path(folder)
    if not folder.parent.is_dir():
        raise FileNotFoundError(2, f"campaign folder not visible on worker {worker}", str(folder.parent))
    result = _run_or_resume(inputs, folder)
    derived = result.run["derived"]
    if inputs.pressure is not None and "P_prepared" not in derived:
        raise ValueError("[state] pressure: this version of dem.protocol has no pressure-controlled preparation "
                         "(run.json derived lacks P_prepared); use [state] phi")
    return {
        # the relaxed state itself (velocities, contact springs): packing.csv alone lost them, which
        # shifted P by -1 to -2 % and softened G_max by 9-22 % (measured) on reloading
        "packing": str((folder / ("prepared.npz" if (folder / "prepared.npz").exists() else "packing.csv")).resolve()),
        "P_prepared": derived.get("P_prepared", derived["P_relaxed"]),
        "P_relaxed": derived["P_relaxed"],
        "phi": derived.get("phi_achieved", derived["phi"]),
        "relaxation_converged": derived.get("relaxation_converged"),
        "worker": worker,
        "started": start,
        "finished": time.time(),
    }


def shear_task(spec: dict, case: dict, folder: str, preparation: dict) -> dict:
    """Shear the prepared packing at ``case["gamma_m"]`` in ``folder``; the case's campaign.json entry."""
    worker = _worker_setup()
    start = time.time()
    inputs = case_inputs(spec, case, preparation["packing"], preparation["phi"])
    result = _run_or_resume(inputs, Path(folder))
    entry = case_entry(result.run, case["gamma_m"])
    if preparation.get("relaxation_converged") is False:
        entry["warnings"].append("the preparation's relaxation did not converge (its run.json derived."
                                 "relaxation_criterion); the case relaxed the packing again before its shear")
    finished = time.time()
    entry.update(P_prepared=preparation["P_prepared"], worker=worker,
                 timing={"preparation_finished": preparation["finished"], "started": start, "finished": finished,
                         "task_s": finished - start})
    return entry


def case_entry(run: dict, gamma_m: float) -> dict:
    """The campaign.json numbers of a finished run.json: P_mean, phi, Z, eta, e_diss, tau_m,
    G_secant = tau_m / gamma_m (Pa), the starting P_relaxed, eta's noise floor (pressure control)
    and the run's warnings (run.json ``warnings`` and the campaign's own checks)."""
    metrics, derived, checks = run.get("metrics") or {}, run.get("derived") or {}, run.get("checks") or {}
    tau_m = metrics.get("tau_m")
    entry = {
        "status": "done" if run.get("status") == "done" and metrics else "failed",
        "P_relaxed": derived.get("P_relaxed"),
        "P_mean": metrics.get("P_mean"),
        "phi": derived.get("phi"),
        "Z": metrics.get("Z_mean"),
        "Z_no_rattlers": metrics.get("Z_no_rattlers_mean"),
        "eta": metrics.get("eta"),
        "e_diss": metrics.get("e_diss"),
        "tau_m": tau_m,
        "G_secant": tau_m / gamma_m if tau_m is not None else None,
        "eta_noise_floor": metrics.get("eta_noise_floor"),
        "wall_s": (run.get("performance") or {}).get("wall_s"),
        "warnings": list(run.get("warnings") or []),
    }
    if entry["status"] == "failed":
        entry["error"] = "run finished without metrics (cycles <= skip_cycles?)"
    if checks.get("relaxation_converged") is False:
        entry["warnings"].append("relaxation did not converge (run.json derived.relaxation_criterion)")
    balance = checks.get("energy_balance_error")
    if balance is not None and abs(balance) > 1e-2:
        entry["warnings"].append(f"energy balance error {balance:.2g} > 1e-2")
    return entry


# ---------------------------------------------------------------------------------------------
# the campaign folder


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def open_campaign(spec: dict, outdir, resume: bool) -> dict:
    """The campaign.json content to run: a new one, or (``resume``) the stored one with the same spec.

    Refuses (FileExistsError) an existing non-empty ``outdir`` unless ``resume``; with ``resume``,
    refuses (ValueError naming each changed key) a spec that differs from the stored one. A missing
    or empty ``outdir`` starts afresh even with ``resume`` (so a job script can always pass it).
    Nothing is written here."""
    from dem.protocol import _version

    outdir = Path(outdir)
    if outdir.exists() and not outdir.is_dir():
        raise FileExistsError(f"output {outdir} exists and is not a folder")
    busy = outdir.is_dir() and any(outdir.iterdir())
    if busy and not resume:
        raise FileExistsError(f"output folder {outdir} exists and is not empty (use --resume to continue it)")
    if busy:
        path = outdir / "campaign.json"
        if not path.is_file():
            raise FileNotFoundError(2, "--resume: not a campaign folder (no campaign.json)", str(outdir))
        with open(path) as handle:
            stored = json.load(handle)
        if stored.get("format") != CAMPAIGN_FORMAT:
            raise ValueError(f"{path}: format {stored.get('format')!r} is not {CAMPAIGN_FORMAT!r}")
        changes = spec_changes(stored["spec"], spec)
        if changes or stored.get("spec_hash") != spec_hash(spec):
            raise ValueError("--resume: the spec differs from the one this campaign was started with ("
                             + "; ".join(changes or ["spec_hash"]) + "); start a new OUTDIR instead")
        stored.setdefault("resumed", []).append({"at": _now(), "version": _version()})
        return stored
    return {"format": CAMPAIGN_FORMAT, "spec": spec, "spec_hash": spec_hash(spec), "version": _version(),
            "started": _now(), "cases": campaign_cases(spec)}


def _run_status(folder: Path) -> str | None:
    """run.json status of a case folder, None when absent or unreadable."""
    try:
        with open(folder / "run.json") as handle:
            return json.load(handle).get("status")
    except (OSError, ValueError):
        return None


def _write(outdir: Path, campaign: dict) -> None:
    from dem.runfolder import write_json_atomic

    write_json_atomic(outdir / "campaign.json", campaign)


# ---------------------------------------------------------------------------------------------
# execution


def connect(scheduler: str | None, workers: int | None):
    """A dask Client: on a new LocalCluster of ``workers`` single-threaded processes (default
    os.cpu_count()), or connected to the running scheduler at ``scheduler`` ("tcp://host:port").

    An unreachable scheduler raises ConnectionError after CONNECT_TIMEOUT_S seconds."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as error:
            raise ConnectionError(f"--scheduler {scheduler}: no dask scheduler answered within "
                                  f"{CONNECT_TIMEOUT_S:g} s ({type(error).__name__})") from None
    k = workers or os.cpu_count() or 1
    if int(k) != k or k < 1:
        raise ValueError(f"--workers must be an integer >= 1, got {workers}")
    try:
        cluster = LocalCluster(n_workers=int(k), threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": "1"})
    except (OSError, TimeoutError) as error:  # e.g. workers too slow to start on an overloaded machine
        raise ConnectionError(f"--workers {k}: the LocalCluster did not start ({type(error).__name__}: {error})") from None
    return Client(cluster)


def compile_kernels(spec: dict) -> None:
    """Compile (or load from Numba's on-disk cache) the engine's kernels in this process, on a few
    grains, before local workers start: otherwise every worker compiles the same kernels at once
    (K times the CPU of a first run) and writes the same cache entries concurrently, which has left
    entries that crash the processes loading them (seen on this project's shared machine)."""
    import dem
    from dem.generate import generate_cloud

    grains = spec["grains"]
    material = dem.Material(E=grains["E"], nu=grains["nu"], rho=grains["rho"], mu=grains["mu"])
    x, r, lo, hi = generate_cloud(8, grains["radius"], grains["polydispersity"], seed=0)
    particles = dem.Particles.from_positions(x, r, material)
    sim = dem.Simulation(particles, dem.Walls.box(lo, hi), material,
                         conventions=spec["numerics"].get("contact_conventions", "default"))
    sim.run(2)
    sim.measure()


def run_campaign(spec: dict, outdir, scheduler: str | None = None, workers: int | None = None,
                 resume: bool = False, progress: bool | None = None, log=None) -> dict:
    """Run (or ``resume``) the campaign of ``spec`` into ``outdir``; return campaign.json's content.

    Preparations and shears are dask tasks (``retries=1``; a retried or resumed task continues its
    folder's checkpoint). A case that fails is recorded with status "failed" and its error, the
    others go on. ``progress``: a tqdm bar over cases (default: when stderr is a terminal); without
    it ``log`` (e.g. ``print``) gets one line per finished case.
    """
    from distributed import as_completed

    outdir = Path(outdir)
    campaign = open_campaign(spec, outdir, resume)
    log = log or (lambda *a, **k: None)
    if progress is None:
        progress = sys.stderr.isatty()
    # finished and recorded cases are skipped; any other (pending, failed, interrupted, or done but
    # not yet recorded) goes to a task, which resumes whatever its folder holds
    todo = [c for c in campaign["cases"] if not (c.get("status") == "done" and _run_status(outdir / c["folder"]) == "done")]
    if not todo:
        _write(outdir, campaign)
        return campaign
    if scheduler is None:
        compile_kernels(spec)
    client = connect(scheduler, workers)
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "runs").mkdir(exist_ok=True)
        (outdir / "preparations").mkdir(exist_ok=True)
        campaign["workers"] = sorted(client.scheduler_info()["workers"])
        futures = _submit(client, spec, outdir, todo)
        _write(outdir, campaign)
        from tqdm import tqdm

        bar = tqdm(total=len(todo), unit="case", disable=not progress, dynamic_ncols=True, file=sys.stderr)
        done = 0
        for future in as_completed(list(futures)):
            case = futures[future]
            case.update(_outcome(future, case))
            case["timing"] = {**case.get("timing", {}), "received": time.time()}
            _write(outdir, campaign)
            done += 1
            bar.update(1)
            line = _case_line(case)
            bar.set_postfix_str(line.split(":", 1)[0], refresh=True)
            if not progress:
                log(f"[{done}/{len(todo)}] {line}")
        bar.close()
        campaign["finished"] = _now()
        _write(outdir, campaign)
    finally:
        cluster = getattr(client, "cluster", None)
        client.close()
        if cluster is not None:
            cluster.close()
    return campaign


def _submit(client, spec: dict, outdir: Path, todo: list[dict]) -> dict:
    """One preparation task per (state, seed) needed, one shear task per case depending on it;
    larger amplitudes (longer cycles) first. Keys are unique, so campaigns can share a scheduler."""
    token = uuid.uuid4().hex[:8]
    preparations = {}
    futures = {}
    order = sorted(spec["campaign"]["gamma_m"])
    for case in todo:
        prep = case["preparation"]
        if prep not in preparations:
            state = case["pressure"] if case["pressure"] is not None else case["phi_target"]
            preparations[prep] = client.submit(
                prepare_task, preparation_inputs(spec, state, case["seed"]), str(outdir / prep),
                key=f"prepare-{Path(prep).name}-{token}", pure=False, retries=1, priority=len(order) + 1)
        case["status"] = "submitted"
        case["timing"] = {"submitted": time.time()}
        future = client.submit(shear_task, spec, _case_spec(case), str(outdir / case["folder"]), preparations[prep],
                               key=f"shear-{Path(case['folder']).name}-{token}", pure=False, retries=1,
                               priority=order.index(case["gamma_m"]) + 1)
        future.preparation = preparations[prep]
        futures[future] = case
    return futures


def _case_spec(case: dict) -> dict:
    return {k: case[k] for k in ("pressure", "phi_target", "gamma_m", "seed")}


def _outcome(future, case: dict) -> dict:
    """The campaign.json fields of a finished future: its entry, or status "failed" and the error."""
    try:
        entry = future.result()
    except Exception as error:  # a case's failure is data: recorded, the campaign goes on
        prep = future.preparation
        where = "preparation " + Path(case["preparation"]).name + " failed: " if prep.status == "error" else ""
        return {"status": "failed", "error": f"{where}{type(error).__name__}: {error}"}
    timing = {**case.get("timing", {}), **entry.pop("timing")}
    return {"error": None, **entry, "timing": timing}


def _case_line(case: dict) -> str:
    name = Path(case["folder"]).name
    if case["status"] != "done":
        return f"{name}: {case['status']}: {case.get('error')}"
    task = case.get("timing", {}).get("task_s", 0.0)
    return (f"{name}: eta {case['eta']:.4g}, G_secant {case['G_secant']:.4g} Pa, P_mean {case['P_mean']:.4g} Pa "
            f"({task:.1f} s on {case.get('worker')})")


# ---------------------------------------------------------------------------------------------
# results


def summary_rows(campaign: dict) -> list[dict]:
    """Per (state, gamma_m): mean and seed standard deviation (ddof = 1; None for one seed) of eta
    and G_secant over the finished cases, with the numbers of finished and all cases."""
    import numpy as np

    groups: dict = {}
    for case in campaign["cases"]:
        state = case["pressure"] if case.get("pressure") is not None else case.get("phi_target")
        groups.setdefault((state, case["gamma_m"]), []).append(case)
    rows = []
    for (state, gamma_m), members in sorted(groups.items()):
        done = [c for c in members if c.get("status") == "done"]
        row = {"state": state, "gamma_m": gamma_m, "done": len(done), "cases": len(members)}
        for key in ("eta", "G_secant", "P_mean"):
            values = np.array([c[key] for c in done], dtype=float)
            row[key] = float(values.mean()) if values.size else None
            row[key + "_std"] = float(values.std(ddof=1)) if values.size > 1 else None
        rows.append(row)
    return rows


def summary_text(campaign: dict) -> str:
    """The summary table: per state and amplitude, eta and G_secant as mean +- seed std."""
    mode = state_mode(campaign["spec"])
    head = "P (Pa)" if mode == "pressure" else "phi"

    def pm(mean, std, fmt):
        if mean is None:
            return "-"
        return format(mean, fmt) + (" +- " + format(std, fmt) if std is not None else "")

    lines = [f"{head:>10}  {'gamma_m':>8}  {'eta':>20}  {'G_secant (Pa)':>22}  {'P_mean (Pa)':>11}  done"]
    for r in summary_rows(campaign):
        lines.append(f"{r['state']:>10.4g}  {r['gamma_m']:>8.2g}  {pm(r['eta'], r['eta_std'], '.4f'):>20}  "
                     f"{pm(r['G_secant'], r['G_secant_std'], '.4g'):>22}  "
                     f"{(format(r['P_mean'], '.4g') if r['P_mean'] is not None else '-'):>11}  {r['done']}/{r['cases']}")
    for case in campaign["cases"]:
        if case.get("status") != "done":
            lines.append(f"not done: {case['folder']}: {case.get('status')}: {case.get('error')}")
        for warning in case.get("warnings") or []:
            lines.append(f"warning: {case['folder']}: {warning}")
    return "\n".join(lines)


def fit_material(campaign: dict, outdir, overwrite: bool = False, model: str = "auto",
                 source: str = "beamdamp material from-grains") -> dict:
    """Fit the reduced law across amplitudes (constitutive.fit_amplitudes.fit_campaign, ``model``
    "auto" or a candidate it names) to the finished cases and write OUTDIR/material.toml and OUTDIR/plots/.

    Returns {"material", "plots", "model", "reason", "warnings", "misfits" (text: the table of
    ``constitutive.fit_amplitudes.misfit_text``), "excluded"}, {"skipped": reason} (no fit module,
    no finished case) or {"failed": reason} (the fit refused the data or did not converge). The loops are keyed by
    the target pressure; in a phi campaign by the mean prepared pressure of each phi (the seeds of
    one phi share a key). material.toml ``density`` = rho_grains x the packings' mean phi (kg/m^3).
    An existing material.toml is replaced only with ``overwrite`` (a resumed campaign).
    ``source``: the command recorded in ``[provenance]``, with the fitting code's version
    (``fit_version``; ``version`` is the campaign's, the code that ran the DEM).
    """
    try:
        from constitutive.fit import FitError
        from constitutive.fit_amplitudes import AmplitudeLoop, fit_campaign, misfit_text
    except ImportError as error:  # INTEGRATION POINT: the fit module is developed separately
        return {"skipped": f"constitutive.fit_amplitudes not available ({error})"}
    outdir = Path(outdir)
    if (outdir / "material.toml").exists() and not overwrite:  # refused before the fit (~30 s), not after
        raise FileExistsError(17, "output exists (use --force to overwrite)", str(outdir / "material.toml"))
    done = [c for c in campaign["cases"] if c.get("status") == "done"]
    if not done:
        return {"skipped": "no finished case"}
    keys: dict = {}
    for case in done:
        if case.get("pressure") is None:
            keys.setdefault(case["phi_target"], []).append(case["P_prepared"])
    from dem.protocol import SHEAR_DRIFT_WARN, _version

    loops, excluded = [], []
    for case in done:
        key = case["pressure"] if case.get("pressure") is not None else sum(keys[case["phi_target"]]) / len(keys[case["phi_target"]])
        # a loop whose mean stress left its key during the constant-volume shear belongs to another
        # pressure: fitted under this key it would give a law that is silently wrong
        drift = case["P_mean"] / key - 1.0 if case.get("P_mean") and key else None
        if drift is not None and abs(drift) > SHEAR_DRIFT_WARN:
            excluded.append(f"{case['folder']}: P_mean {case['P_mean']:.4g} Pa is {drift:+.0%} off {key:.4g} Pa")
            continue
        loops.append(AmplitudeLoop.from_run_folder(outdir / case["folder"], pressure=key))
    if not loops:
        return {"failed": "every finished case drifted off its pressure during the shear: " + "; ".join(excluded),
                "excluded": excluded}
    try:
        fit = fit_campaign(loops, model=model)
    except (ValueError, FitError) as error:  # e.g. too few amplitudes: the campaign stands, the fit is reported
        return {"failed": f"{type(error).__name__}: {error}"}
    spec = campaign["spec"]
    phi = sum(c["phi"] for c in done) / len(done)
    provenance = {"source": source, "fit_version": _version(), "campaign": str((outdir / "campaign.json").resolve()),
                  "spec": json.dumps(spec, sort_keys=True), "spec_hash": campaign["spec_hash"],
                  "version": campaign["version"], "cases": len(done), "cases_total": len(campaign["cases"]),
                  "phi_mean": phi, "excluded": excluded}
    material = fit.write_material(outdir / "material.toml", density=spec["grains"]["rho"] * phi,
                                  provenance=provenance, overwrite=overwrite)
    fit.plot(outdir / "plots")
    return {"material": str(material), "plots": str(outdir / "plots"), "model": fit.model, "reason": fit.reason,
            "warnings": list(fit.warnings), "misfits": misfit_text(fit), "excluded": excluded}
