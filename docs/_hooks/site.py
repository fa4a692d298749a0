"""MkDocs hook (``hooks:`` in mkdocs.yml): the pages of the site that are generated, not written.

- **API reference** (``reference/``): one page per public module of the three packages, rendered
  by mkdocstrings from the docstrings (static analysis with griffe: nothing is imported or run).
  A module is public when no part of its dotted name starts with ``_``; ``__main__`` is left out.
  Its navigation replaces the ``reference/`` entry of mkdocs.yml's nav.
- **Gallery** (``gallery/``): one page per example, ``examples/*.py`` and ``examples/*.toml``:
  what it does (the script's docstring, the scene's leading comments), how to run it, the figures
  it makes, and its source. The build runs no example: their figures are the committed files
  listed in :data:`FIGURES` (the command that remakes each is given on its page), because running
  them all (DEM runs, Numba compilation of the granular solver) takes minutes on a 2-core machine;
  the test suite runs the examples themselves (tests/*/test_example*.py).

The pages are made from the repository as it is at build time, so a new module or example gets
its page (and nav entry: ``gallery/`` in mkdocs.yml's nav) with no edit here; a figure is attached to an example by one line in :data:`FIGURES`.
"""

from __future__ import annotations

import ast
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("beamdamp", "constitutive", "dem")

#: Committed figures of the examples (paths relative to docs/) and the command that makes each;
#: commands run from the repository root.
FIGURES: dict[str, list[tuple[str, str]]] = {
    "law_loop.py": [
        ("figures/gallery/law_loop/loop.png", "python examples/law_loop.py docs/figures/gallery/law_loop"),
        ("figures/gallery/law_loop/modulus.png", "python examples/law_loop.py docs/figures/gallery/law_loop"),
    ],
    "law_loss_factor.py": [("figures/law-loss-factor-xi.png", "python examples/law_loss_factor.py docs/figures")],
    "fit_amplitudes.py": [
        ("figures/fit-amplitudes-curves.png", "python examples/fit_amplitudes.py OUTDIR  # OUTDIR/plots/curves_P1.png (P = 1 MPa)"),
    ],
    "granular_cantilever.toml": [
        ("figures/gallery/granular_cantilever/amplitude_curves.png",
         "beamdamp simulate examples/granular_cantilever.toml -o OUT  # OUT/amplitude_curves.png"),
    ],
    "granular_cantilever_decay.toml": [
        ("figures/gallery/granular_cantilever_decay/response.png",
         "beamdamp simulate examples/granular_cantilever_decay.toml -o OUT  # OUT/response.png"),
        ("figures/gallery/granular_cantilever_decay/decay_curves.png",
         "beamdamp simulate examples/granular_cantilever_decay.toml -o OUT  # OUT/decay_curves.png"),
    ],
    "granular_pressure_sweep.toml": [
        ("figures/gallery/granular_pressure_sweep/sweep.png",
         "beamdamp simulate examples/granular_pressure_sweep.toml -o OUT  # OUT/sweep.png"),
    ],
    "iwan_cantilever.toml": [
        ("figures/gallery/iwan_cantilever/amplitude_curves.png",
         "beamdamp simulate examples/iwan_cantilever.toml -o OUT  # OUT/amplitude_curves.png"),
    ],
    "plane2d_thick_core.toml": [
        ("figures/gallery/plane2d_thick_core/modes.png",
         "beamdamp simulate examples/plane2d_thick_core.toml -o OUT  # OUT/modes.png"),
    ],
    "ss_benchmark.toml": [
        ("figures/beam_ss_modes.png", "beamdamp simulate examples/ss_benchmark.toml -o OUT  # OUT/modes.png"),
    ],
    "elastomer_cantilever.toml": [
        ("figures/beam_cantilever_frf.png",
         "beamdamp simulate examples/elastomer_cantilever.toml -o OUT  # OUT/frf.png"),
    ],
}


# ----------------------------------------------------------------------------------------------
# API reference
# ----------------------------------------------------------------------------------------------
def public_modules(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> list[str]:
    """Dotted names of the public modules and packages of ``packages`` under ``root``, sorted.

    >>> "constitutive.laws" in public_modules() and "beamdamp.__main__" not in public_modules()
    True
    """
    names = []
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            if not (path.parent / "__init__.py").is_file() or any(p.startswith("_") for p in parts):
                continue
            names.append(".".join(parts))
    return sorted(names)


def reference_pages(modules: list[str]) -> tuple[dict[str, str], list]:
    """Pages ``reference/<dotted path>.md`` (a package: ``.../index.md``) and their nav, nested by package."""
    packages = {m for m in modules if any(o.startswith(m + ".") for o in modules)}
    pages, tree = {}, {}
    for name in modules:
        path = "reference/" + name.replace(".", "/") + ("/index.md" if name in packages else ".md")
        pages[path] = f"# `{name}`\n\n::: {name}\n"
        tree[name] = path

    def nav(prefix: str) -> list:
        items = []
        for name in modules:
            if name.rpartition(".")[0] != prefix:
                continue
            if name in packages:
                items.append({name: [tree[name], *nav(name)]})
            else:
                items.append({name.rpartition(".")[2]: tree[name]})
        return items

    return pages, nav("")


# ----------------------------------------------------------------------------------------------
# Gallery
# ----------------------------------------------------------------------------------------------
def _split_title(paragraph: str) -> tuple[str, str]:
    """(first sentence, the rest) of a paragraph, whitespace collapsed."""
    parts = re.split(r"(?<=[.?!])\s+(?=[A-Z])", " ".join(paragraph.split()), maxsplit=1)
    return parts[0], (parts[1] if len(parts) > 1 else "")


def example_text(path: Path) -> dict:
    """What the gallery says of an example: ``title``, ``description`` (Markdown), ``command`` (how to
    run it from the repository root, None for a data file) and ``look`` (its outputs, or "").

    A script: its docstring (first sentence: the title), ``python examples/NAME``, unless the
    docstring shows its own command. A scene or a campaign spec: its leading ``#`` comments, whose
    ``Run:`` and ``Look:`` lines give the command and the outputs. A data file: its format and provenance.
    """
    source = path.read_text(encoding="utf-8")
    command, look = None, []
    if path.suffix == ".py":
        doc = ast.get_docstring(ast.parse(source)) or path.stem
        if f"examples/{path.name}" not in doc:
            command = f"python examples/{path.name}"
    else:
        lines, in_look = [], False
        for line in source.splitlines():
            if not line.startswith("#"):
                break
            text = line[1:].strip()
            if text.startswith("Run:"):
                command, in_look = text.removeprefix("Run:").strip(), False
            elif line.startswith("#  ") and text.startswith("beamdamp ") and not in_look:  # a command in the text
                command = command or text
                lines.append(f"`{text}`")
            elif text.startswith("Look:") or (in_look and line.startswith("#  ")):
                look.append(text.removeprefix("Look:").strip())
                in_look = True
            else:
                lines.append(line[1:].removeprefix(" "))
                in_look = False
        doc = "\n".join(lines)
        data = tomllib.loads(source)
        if not doc:  # a data file: say what it is from its own tables
            provenance = data.get("provenance", {})
            doc = "\n\n".join([f"A `{data.get('format', 'TOML')}` file.", *(f"{k}: `{v}`" for k, v in provenance.items())])
        if command is None and data.get("format") == "beamdamp-grains/1":
            command = f"beamdamp material from-grains examples/{path.name} -o campaigns/{path.stem}"
        elif command is None and data.get("format") == 1:
            command = f"beamdamp simulate examples/{path.name} -o out-{path.stem}"
    first, _, rest = doc.partition("\n\n")
    title, more = _split_title(first)
    description = "\n\n".join(part for part in (more, rest.strip("\n").rstrip()) if part)
    return dict(title=title, description=description, command=command, look=" ".join(look))


def gallery_pages(root: Path = ROOT, figures: dict = FIGURES) -> tuple[dict[str, str], list]:
    """Pages ``gallery/<example>.md`` and the gallery's index, and their nav."""
    examples = sorted((root / "examples").glob("*.py")) + sorted((root / "examples").glob("*.toml"))
    missing = sorted(set(figures) - {p.name for p in examples})
    if missing:
        raise ValueError(f"docs/_hooks/site.py FIGURES names examples that do not exist: {missing}")
    pages, rows, nav = {}, [], ["gallery/index.md"]
    for path in examples:
        text = example_text(path)
        slug = path.name.replace(".", "_")
        lang = "python" if path.suffix == ".py" else "toml"
        body = [f"# {path.name}", "", f"**{text['title']}**", "", text["description"], ""]
        if text["command"]:
            body += ["Run it from the repository root:", "", "```", text["command"], "```", ""]
        if text["look"]:
            body += [f"Outputs: {text['look']}", ""]
        shots = figures.get(path.name, [])
        if shots:
            body += ["## Figures", ""]
            for fig, command in shots:
                made, _, output = command.partition("  # ")
                where = f" ({output})" if output else ""
                body += [f"![{Path(fig).stem}](../{fig})", "", f"Made by `{made}`{where}.", ""]
        body += ["## Source", "", f"`examples/{path.name}`:", "", f"```{lang}", path.read_text(encoding="utf-8").rstrip("\n"), "```", ""]
        pages[f"gallery/{slug}.md"] = "\n".join(body)
        thumb = f"![{path.name}](../{shots[0][0]}){{ width=160 }}" if shots else ""
        rows.append(f"| [{path.name}]({slug}.md) | {text['title']} | {thumb} |")
        nav.append({path.name: f"gallery/{slug}.md"})
    pages["gallery/index.md"] = "\n".join([
        "# Gallery of the examples", "",
        "Every script and scene of `examples/`, with the figures it makes. The pages are generated from",
        "the files themselves when the site is built (`docs/_hooks/site.py`); the figures are the committed",
        "ones, made by the command given under each (the build runs no example: together they take minutes;",
        "the test suite runs them).", "",
        "| example | what it does | figure |", "|---|---|---|", *rows, "",
    ])
    return pages, nav


# ----------------------------------------------------------------------------------------------
# MkDocs events
# ----------------------------------------------------------------------------------------------
#: nav entries of mkdocs.yml that stand for a generated section
SECTIONS = {"reference/": lambda: reference_pages(public_modules()), "gallery/": gallery_pages}
_generated: dict[str, str] = {}


def _expand(nav):
    if isinstance(nav, list):
        return [_expand(item) for item in nav]
    if isinstance(nav, dict):
        return {title: _expand(value) for title, value in nav.items()}
    if nav in SECTIONS:
        pages, section = SECTIONS[nav]()
        _generated.update(pages)
        return section
    return nav


def on_config(config):
    """MkDocs event: make the generated pages and put their nav where mkdocs.yml names the section."""
    _generated.clear()
    config.nav = _expand(config.nav)
    missing = sorted(set(SECTIONS) - {p.split("/")[0] + "/" for p in _generated})
    if missing:
        raise ValueError(f"mkdocs.yml nav must name the generated sections {missing}")
    return config


def on_files(files, config):
    """MkDocs event: add the generated pages to the site's files."""
    from mkdocs.structure.files import File

    for path, text in _generated.items():
        files.append(File.generated(config, path, content=text))
    return files
