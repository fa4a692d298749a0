"""The ``>>>`` examples of the public docstrings run, and give what they print.

Modules: the public modules of beamdamp, constitutive and dem (the same list as the API
reference, docs/_hooks/site.py) that hold an example, and the site's own hooks. Only those are
imported, so the suite pays for no module without an example.
"""

from __future__ import annotations

import doctest
import importlib
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HOOKS = ROOT / "docs" / "_hooks"


def _load_path(path: Path):
    spec = importlib.util.spec_from_file_location(f"_docs_hooks_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


site = _load_path(HOOKS / "site.py")


def _source(name: str) -> Path:
    path = ROOT / name.replace(".", "/")
    return path / "__init__.py" if path.is_dir() else path.with_suffix(".py")


MODULES = [m for m in site.public_modules() if ">>>" in _source(m).read_text(encoding="utf-8")]
HOOK_FILES = sorted(p for p in HOOKS.glob("*.py") if ">>>" in p.read_text(encoding="utf-8"))


def _run_doctests(module) -> tuple[int, str]:
    """(examples attempted, failure report) of every docstring in ``module``."""
    finder, report = doctest.DocTestFinder(exclude_empty=True), []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    attempted = 0
    for test in finder.find(module, module.__name__):
        result = runner.run(test, out=report.append)
        attempted += result.attempted
    assert runner.failures == 0, "".join(report)
    return attempted, "".join(report)


def test_examples_are_found():
    # the discovery itself: modules known to hold examples are in the list
    assert {"beamdamp.damping", "dem.measure"} <= set(MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_package_doctests(name):
    attempted, _ = _run_doctests(importlib.import_module(name))
    assert attempted > 0, f"{name} has '>>>' in its source but no doctest example in a docstring"


@pytest.mark.parametrize("path", HOOK_FILES, ids=lambda p: p.name)
def test_site_hook_doctests(path):
    attempted, _ = _run_doctests(_load_path(path))
    assert attempted > 0
