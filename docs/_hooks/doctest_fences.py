"""Griffe extension (mkdocs.yml, mkdocstrings ``extensions``): show a docstring's doctest blocks as code.

The docstrings are plain text with ``>>>`` examples, often outside a numpydoc ``Examples`` section;
rendered as Markdown, ``>>>`` would become nested quotes and ``d["key"]`` a link. Each doctest
block (a ``>>>`` line, its ``...`` continuations and its expected output, up to a blank line) is
wrapped in a ``pycon`` fence before the docstring is parsed. The docstring itself is not changed
in the source: the tests run the same blocks with doctest (tests/docs/test_doctests.py).
"""

from __future__ import annotations

import griffe


def fence_doctests(text: str) -> str:
    r"""Wrap each doctest block of ``text`` in a ```` ```pycon ```` fence (blocks already fenced stay).

    >>> fence_doctests("Sum:\n\n>>> 1 + 1\n2\n\nDone.").split("\n")
    ['Sum:', '', '```pycon', '>>> 1 + 1', '2', '```', '', 'Done.']
    """
    out, in_fence, in_block, indent = [], False, False, ""
    for line in text.split("\n"):
        stripped = line.lstrip()
        if in_block and not stripped:
            out.append(indent + "```")
            in_block = False
        if stripped.startswith("```") and not in_block:
            in_fence = not in_fence
        elif not in_fence and not in_block and stripped.startswith(">>>"):
            indent = line[: len(line) - len(stripped)]
            out.append(indent + "```pycon")
            in_block = True
        out.append(line)
    if in_block:
        out.append(indent + "```")
    return "\n".join(out)


class DoctestFences(griffe.Extension):
    """Fence the doctest blocks of every docstring as it is loaded."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = fence_doctests(obj.docstring.value)
