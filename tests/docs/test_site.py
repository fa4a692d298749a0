"""The documentation site builds with ``mkdocs build --strict`` (every link, anchor and image of
the pages resolves; every docstring renders), with one API page per public module and one
gallery page per example. Its generators (docs/_hooks/site.py) are checked on their own too.
"""

from __future__ import annotations

import ast
import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _site_module():
    spec = importlib.util.spec_from_file_location("_docs_hooks_site", ROOT / "docs" / "_hooks" / "site.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


site = _site_module()


def _documented_members(module: str) -> list[str]:
    """Public functions and classes defined in ``module`` with a docstring (what the page must show)."""
    path = ROOT / module.replace(".", "/")
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [node.name for node in tree.body
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_") and ast.get_docstring(node)]


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    # no -q: a quiet build drops the warnings before --strict counts them
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", DISABLE_MKDOCS_2_WARNING="true")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                           "-d", str(out)], cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


def test_strict_build_has_every_module_and_example(built):
    for name in site.public_modules():
        page = built / "reference" / name.replace(".", "/") / "index.html"
        assert page.is_file(), f"no API page for {name}"
        html = page.read_text(encoding="utf-8")
        for member in [name, *(f"{name}.{m}" for m in _documented_members(name))]:
            assert f'id="{member}"' in html, f"{member} is not rendered on its API page"
    examples = sorted((ROOT / "examples").glob("*.py")) + sorted((ROOT / "examples").glob("*.toml"))
    assert len(examples) >= 10
    index = (built / "gallery" / "index.html").read_text(encoding="utf-8")
    for path in examples:
        page = built / "gallery" / path.name.replace(".", "_") / "index.html"
        assert page.is_file(), f"no gallery page for examples/{path.name}"
        assert path.name in index


def test_api_page_renders_docstring_and_doctest_as_code(built):
    html = (built / "reference" / "dem" / "measure" / "index.html").read_text(encoding="utf-8")
    assert "pressure_estimate" in html and "Rough confining pressure" in html
    # the doctest block is a highlighted code block, not a nested quote
    assert "<blockquote>" not in html and "highlight" in html


def test_public_modules_leave_out_private_and_main():
    names = site.public_modules()
    assert {"beamdamp", "constitutive", "dem", "beamdamp.scene", "dem.kernels"} <= set(names)
    assert not [n for n in names if any(p.startswith("_") for p in n.split("."))]


def test_reference_nav_nests_modules_under_packages():
    pages, nav = site.reference_pages(["a", "a.b", "a.b.c", "a.d"])
    assert set(pages) == {"reference/a/index.md", "reference/a/b/index.md", "reference/a/b/c.md", "reference/a/d.md"}
    assert nav == [{"a": ["reference/a/index.md", {"a.b": ["reference/a/b/index.md", {"c": "reference/a/b/c.md"}]},
                          {"d": "reference/a/d.md"}]}]
    assert pages["reference/a/b/c.md"].endswith("::: a.b.c\n")


def test_gallery_refuses_figures_of_missing_examples():
    with pytest.raises(ValueError, match="no_such_example.py"):
        site.gallery_pages(figures={"no_such_example.py": []})


def test_gallery_figures_exist_and_every_example_has_a_page():
    pages, nav = site.gallery_pages()
    for shots in site.FIGURES.values():
        for fig, _ in shots:
            assert (ROOT / "docs" / fig).is_file(), fig
    assert len(nav) == 1 + len(list((ROOT / "examples").glob("*.py"))) + len(list((ROOT / "examples").glob("*.toml")))
    text = pages["gallery/law_loop_py.md"]
    assert "figures/gallery/law_loop/loop.png" in text and "python examples/law_loop.py" in text
