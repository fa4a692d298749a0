"""File writing shared by the three packages: atomic replacement and ParaView collections.

``constitutive`` is the package that ``dem``, ``constitutive`` and ``beamdamp`` may all import
(dependencies run beamdamp -> constitutive, dem -> constitutive; docs/design.md), so the one
atomic writer and the one ``.pvd`` writer live here.

Example::

    write_atomic("run.json", json.dumps(data))                       # text
    write_atomic("checkpoint.npz", lambda f: np.savez(f, **arrays))  # a binary writer
    write_pvd("series.pvd", [(0.0, "frames/f_0.vtu"), (1e-3, "frames/f_1.vtu")])
"""

from __future__ import annotations

import os
from pathlib import Path
from xml.sax.saxutils import quoteattr

TMP_SUFFIX = ".tmp"


def temporary_name(path) -> Path:
    """The name ``write_atomic`` writes ``path`` under before renaming it (``path`` + ".tmp"):
    a fixed name, so that a folder's cleanup (``--force``) can list it."""
    path = Path(path)
    return path.with_name(path.name + TMP_SUFFIX)


def write_atomic(path, content) -> Path:
    """Replace ``path`` with ``content`` so that a reader (or a process killed meanwhile) sees the
    old file or the new one, never half of one: written to ``temporary_name(path)``, then
    ``os.replace``.  ``content``: str (UTF-8 text), bytes, or ``write(handle)`` writing to a
    binary file handle (e.g. ``lambda f: np.savez(f, **arrays)``).  The temporary file is removed
    when writing fails.  Returns ``path``.

    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "a.txt"
    >>> write_atomic(p, "one\\n").read_text()
    'one\\n'
    """
    path = Path(path)
    tmp = temporary_name(path)
    try:
        with open(tmp, "wb") as handle:
            if isinstance(content, str):
                handle.write(content.encode("utf-8"))
            elif isinstance(content, (bytes, bytearray)):
                handle.write(content)
            else:
                content(handle)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_pvd(path, entries) -> Path:
    """ParaView collection (``.pvd``, written atomically) of ``entries``: (timestep, file) or
    (timestep, file, part), file relative to the collection; the timestep written exactly
    (``repr``: s, Hz or a mode number, as the series means it).

    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "s.pvd"
    >>> 'timestep="0.5" part="1" file="b.vtu"' in write_pvd(p, [(0.5, "b.vtu", 1)]).read_text()
    True
    """
    lines = ['<?xml version="1.0"?>', '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
             "  <Collection>"]
    for entry in entries:
        t, name, part = (*entry, 0) if len(entry) == 2 else entry
        lines.append(f'    <DataSet timestep="{float(t)!r}" part="{int(part)}" file={quoteattr(str(name))}/>')
    lines += ["  </Collection>", "</VTKFile>", ""]
    return write_atomic(path, "\n".join(lines))
