"""summary.json: the machine-readable headline numbers of a run (``format = 1``).

Keys: ``format``, ``scene`` (name), ``analysis`` (type), ``model`` (kind, elements, dofs),
``fidelity`` (which model answered: {choice, requested, reason, expected_error, ..., model}, the
last the model in words), the analysis's own keys (``modes``: a
list of {index, frequency_hz, loss_factor, kind, ...}; ``peaks`` for an FRF), ``files``,
``timings_s``, ``beamdamp_version``.

Example::

    summary = read_summary("out/summary.json")
    summary["modes"][0]["loss_factor"]
"""

from __future__ import annotations

import json
from pathlib import Path

from constitutive.files import write_atomic

FORMAT = 1


def write_summary(path: Path, summary: dict) -> Path:
    """Write ``summary`` (with ``format`` first) as indented JSON; returns the path."""
    data = {"format": FORMAT, **{k: v for k, v in summary.items() if k != "format"}}
    return write_atomic(path, json.dumps(data, indent=2, allow_nan=True) + "\n")


def read_summary(path: Path) -> dict:
    """Read a summary.json, rejecting unknown format versions."""
    try:
        data = json.loads(Path(path).read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else data
        raise ValueError(f"{path}: format must be {FORMAT} (got {got!r})")
    return data


# ---------------------------------------------------------------------- printout
_NOT_RESULTS = ("format", "scene", "analysis", "files", "timings_s", "beamdamp_version")


def _g(x, digits: int = 4) -> str:
    return "-" if x is None else f"{x:.{digits}g}"


def _sample(rows: list, n: int) -> list:
    """At most ``n`` rows, evenly spread, first and last kept."""
    if len(rows) <= n:
        return list(rows)
    idx = sorted({round(i * (len(rows) - 1) / (n - 1)) for i in range(n)})
    return [rows[i] for i in idx]


def _law_line(law: dict) -> str:
    if not law:
        return "core law: -"
    name = f"{law.get('material', '?')} ({law.get('material_model', '?')}, {law.get('class', '?')})"
    if "threshold_pa" in law:
        return (f"core law: {name}: G_T = {_g(law.get('G_T'))} Pa, G_E = {_g(law.get('G_E'))} Pa, "
                f"mu_D P = {_g(law['threshold_pa'])} Pa")
    parts = [f"{k} = {_g(law[k])}" + (" Pa" if k.startswith("G") else "") for k in ("G", "eta") if k in law]
    return f"core law: {name}: " + ", ".join(parts or [f"G_T = {_g(law.get('G_T'))} Pa"])


def _fidelity_line(fidelity: dict) -> str:
    text = f"fidelity: {fidelity.get('choice')} (requested {fidelity.get('requested')}): {fidelity.get('reason')}"
    err = fidelity.get("expected_error") or {}
    if isinstance(err.get("loss_factor"), (int, float)) and err.get("source") != "exact":
        against = f" vs {err['against']}" if err.get("against") else ""
        text += (f"; expected error{against}: loss factor {err['loss_factor']:.1%}"
                 + (f", frequency {err['frequency']:.1%}" if isinstance(err.get("frequency"), (int, float)) else ""))
    elif err.get("source") and err.get("source") != "exact":
        text += f"; error: {err['source']}"
    return text


def _modal_lines(s: dict) -> list[str]:
    modes = s.get("modes", [])
    curves = [m.get("curve") for m in modes]
    lines = []
    amplitude_dependent = any("peak_loss_factor" in m for m in modes)   # a nonlinear core's curves
    if amplitude_dependent:
        lines.append("linear modes of the core at G_T (the small-amplitude limit, where the loss factor -> 0):")
        for m in modes:
            lines.append(f"mode {m['index']:2d}  {m['frequency_hz']:12.5g} Hz  {m['kind']}")
        amps = sorted({c["amplitude"] for curve in curves if curve for c in curve})
        lines.append(f"frequency (Hz) and loss factor versus amplitude ({s.get('amplitude_definition', 'm')}):")
        lines.append("  amplitude m" + "".join(f" | {'mode %d f Hz' % m['index']:>11} {'eta':>7}" for m in modes))
        for a in amps:
            row = f"  {a:11.4g}"
            for curve in curves:
                c = next((r for r in curve or [] if r["amplitude"] == a), None)
                row += " | " + (f"{c['frequency_hz']:11.5g} {c['loss_factor']:7.4f}" if c else f"{'-':>11} {'-':>7}")
            lines.append(row)
        if all(c["loss_factor"] == 0 for curve in curves if curve for c in curve):
            lines.append("(fidelity linear: the core is taken as elastic with G_T at these amplitudes, "
                         "loss factor 0; see the fidelity line)")
            return lines
        for m in modes:
            top = m.get("peak_loss_factor")
            if top:
                where = " (an end of the amplitudes asked: the peak may lie outside)" if top["at_range_end"] else ""
                lines.append(f"mode {m['index']:2d}: peak loss factor {top['loss_factor']:.4g} at amplitude "
                             f"{top['amplitude']:.3g} m, f = {top['frequency_hz']:.5g} Hz{where}")
        return lines
    for m in modes:
        lines.append(f"mode {m['index']:2d}  {m['frequency_hz']:12.5g} Hz  "
                     f"loss factor {m['loss_factor']:.4g}  {m['kind']}")
    if any(curves):
        lines.append("(linear core: the same at every amplitude asked)")
    return lines


def _frf_lines(s: dict) -> list[str]:
    lines = []
    if s.get("force_n") is not None:
        lines.append(f"equivalent-linear receptance at a force of {s['force_n']:g} N at x = {s['force_at']:g} m:")
    for peak in s.get("peaks", []):
        lines.append(f"peak at x = {peak['response_at']:g} m  {peak['frequency_hz']:12.5g} Hz  "
                     f"half-power loss factor {peak['loss_factor']:.4g}")
    if not s.get("peaks"):
        lines.append("no resonance peak in the frequency range")
    for c in s.get("transient_check", []):
        lines.append(f"transient check at {c['frequency_hz']:g} Hz: amplitude {c['amplitude_transient']:.4g} m "
                     f"(equivalent-linear {c['amplitude_equivalent_linear']:.4g} m, difference "
                     f"{c['difference']:+.2%}), energy-per-cycle loss factor {c['loss_factor_energy_per_cycle']:.4g}")
    return lines


def _transient_lines(s: dict) -> list[str]:
    e = s.get("energy", {})
    lines = [f"transient: {s['excitation']['kind']} ({s.get('excitation_description', '')}), {s['steps']} steps "
             f"of {s['time_step_s']:.4g} s, {s['scheme']}, {s.get('wall_s', 0):.3g} s wall"
             + (f" ({s['ms_per_step']:.3g} ms per step after the first call of {s['first_call_s']:.3g} s, "
                "which compiles the kernels on a first run)" if "first_call_s" in s else "")]
    if e:
        lines.append(f"energy (J): work in {e['work_in']:.4g} = kinetic {e['kinetic']:.4g} + elastic "
                     f"{e['elastic']:.4g} + dissipated {e['dissipated']:.4g} + algorithmic "
                     f"{e['algorithmic']:.4g}; balance error {e['balance_error']:.2g}")
    decay = s.get("decay")
    if decay:
        lines.append(f"free decay (peak envelope at x = {s['response_at'][0]:g} m), "
                     f"{len(decay)} windows{', 8 of them shown' if len(decay) > 8 else ''} (all: summary.json decay):")
        lines.append("      time s   amplitude m  frequency Hz  loss factor")
        for d in _sample(decay, 8):
            lines.append(f"  {d['time']:10.4g}  {d['amplitude']:12.4g}  {d['frequency_hz']:12.5g}  {d['loss_factor']:11.4g}")
    elif "decay" in s:
        lines.append("free decay: no envelope (see warnings)")
    st = s.get("steady")
    if st:
        lines.append(f"steady cycle at {st['frequency_hz']:g} Hz: amplitude {st['amplitude']:.4g} m, "
                     f"energy-per-cycle loss factor {st['loss_factor']:.4g}")
    rows = s.get("sweep_response")
    if rows:
        top = max(rows, key=lambda r: r["amplitude"])
        lines.append(f"sine sweep: largest response {top['amplitude']:.4g} m near {top['frequency_hz']:.5g} Hz "
                     f"({len(rows)} bins in sweep_response)")
    return lines


def _sweep_lines(s: dict) -> list[str]:
    lines = [f"sweep of {s['parameter']}: loss factor of mode {s['mode']} at amplitude {s['target_amplitude']:g} m"]
    lines.append(f"  {'value':>11}  frequency Hz  loss factor  {'xi':>8}")
    for r in s.get("sweep", []):
        lines.append(f"  {r['value']:11.4g}  {r['frequency_hz']:12.5g}  {r['loss_factor']:11.4g}  {_g(r.get('xi'), 3):>8}")
    b = s["best"]
    end = " (an end of the range: widen it)" if b["at_range_end"] else ""
    lines.append(f"best {s['parameter']} = {b['value']:.4g} (parabola through the best three samples; best "
                 f"sample {b['sampled_value']:.4g}, loss factor {b['loss_factor']:.4g}){end}")
    return lines


_ANALYSIS_LINES = {"modal": _modal_lines, "frf": _frf_lines, "transient": _transient_lines, "sweep": _sweep_lines}


def _files_line(files: list[str]) -> str:
    """Files, those inside a folder counted per folder."""
    top, folders = [], {}
    for f in files:
        head, _, rest = f.partition("/")
        if rest:
            folders[head] = folders.get(head, 0) + 1
        else:
            top.append(f)
    return ", ".join(top + [f"{d}/ ({n} files)" for d, n in folders.items()])


def model_choice_line(choice: dict) -> str:
    """The printout's line for ``fidelity.model_choice`` (``[model] kind = "auto"``)."""
    text = f"model choice: {choice.get('choice')} (kind = auto): {choice.get('reason')}"
    err = choice.get("expected_error") or {}
    if err.get("source"):
        text += f"; expected error of beam1d from the {err['source']}"
    return text


def header_line(scene: str | None, analysis: str | None, model: dict) -> str:
    """The first line of the printout (also printed before the analysis starts)."""
    m = model
    return (f"scene {scene}: {analysis} analysis, {m.get('kind')} {m.get('elements')} elements "
            f"({m.get('dofs')} dofs), {m.get('support')}")


def headline(summary: dict, outdir: str | Path | None = None) -> list[str]:
    """The lines ``beamdamp simulate`` prints: model, core law, fidelity, the analysis's headline
    numbers, warnings, and where the rest is (summary.json keys, files)."""
    s = summary
    lines = [header_line(s.get("scene"), s.get("analysis"), s.get("model", {})),
             _law_line(s.get("law", {})), _fidelity_line(s.get("fidelity", {}))]
    if (s.get("fidelity") or {}).get("model_choice"):
        lines.insert(1, model_choice_line(s["fidelity"]["model_choice"]))
    lines += _ANALYSIS_LINES.get(s.get("analysis"), lambda _: [])(s)
    for w in s.get("warnings", []) or []:
        lines.append(f"warning: {w}")
    where = f"{outdir}/summary.json" if outdir is not None else "summary.json"
    lines.append(f"wrote {where}: keys " + ", ".join(k for k in s if k not in _NOT_RESULTS))
    files = [f for f in s.get("files", []) if f != "summary.json"]
    if files:
        lines.append("files: " + _files_line(files))
    return lines
