"""OUTDIR/manifest.json: the files a ``beamdamp simulate`` run wrote, so that ``--force`` removes
exactly those (no stale ``modes.pvd`` of an earlier modal run beside a new ``frf.csv``) and nothing
a run did not write.

Format: ``{"format": 1, "written_by": "beamdamp simulate", "files": ["summary.json", "modes/mode_01.vtu", ...]}``
(paths relative to OUTDIR, "/"-separated). It is written when a run ends, also when it fails or is
interrupted, and lists every file that appeared in OUTDIR during the run (plus, for a resumed run,
those of the runs it continues).

Example::

    before = files_in(outdir)
    ...                                   # the run writes its files
    write_manifest(outdir, files_in(outdir) - before)
    remove_listed(outdir)                 # what --force does before the next run
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from constitutive.files import write_atomic

MANIFEST = "manifest.json"
FORMAT = 1


def files_in(folder) -> set[str]:
    """Relative ("/"-separated) paths of the regular files below ``folder``, the manifest excluded."""
    folder = Path(folder)
    if not folder.is_dir():
        return set()
    found = set()
    for root, _, names in os.walk(folder):
        for name in names:
            path = Path(root, name)
            if path.is_file() and not path.is_symlink():
                found.add(path.relative_to(folder).as_posix())
    found.discard(MANIFEST)
    return found


def read_manifest(folder) -> list[str] | None:
    """The files listed in ``folder/manifest.json``; None when there is none; ValueError naming the
    file when it is not a manifest."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        files = data["files"]
        if data.get("format") != FORMAT or not all(isinstance(f, str) for f in files):
            raise ValueError("unknown format")
    except (ValueError, KeyError, TypeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not a beamdamp manifest ({error}); remove the folder's files yourself "
                         "or choose another output folder") from None
    return list(files)


def write_manifest(folder, files) -> Path:
    """Write ``folder/manifest.json`` listing ``files`` (atomically)."""
    return write_atomic(Path(folder) / MANIFEST, json.dumps(
        {"format": FORMAT, "written_by": "beamdamp simulate", "files": sorted(set(files))}, indent=1) + "\n")


def _inside(folder: Path, relative: str) -> Path | None:
    """folder/relative if it stays inside folder (no "..", no absolute path), else None."""
    target = (folder / relative).resolve()
    root = folder.resolve()
    return target if target != root and root in target.parents else None


def remove_listed(folder) -> list[str]:
    """Delete the files ``folder/manifest.json`` lists (only regular files inside ``folder``), the
    sub-folders this leaves empty, then the manifest; returns the files removed. FileExistsError
    when ``folder`` holds files but no manifest (they were not written by a run: nothing is deleted)."""
    folder = Path(folder)
    listed = read_manifest(folder)
    if listed is None:
        if files_in(folder):
            raise FileExistsError(
                f"output folder {folder} is not empty and has no {MANIFEST}: --force only replaces the "
                "files a previous `beamdamp simulate` run listed there; choose another (or an empty) folder")
        return []
    removed = []
    for relative in listed:
        target = _inside(folder, relative)
        if target is not None and target.is_file() and not target.is_symlink():
            target.unlink()
            removed.append(relative)
    # sub-folders emptied by the removal, deepest first (a folder with other files stays)
    parents = sorted({p for r in removed for p in Path(r).parents if p != Path(".")},
                     key=lambda p: len(p.parts), reverse=True)
    for parent in parents:
        target = folder / parent
        if target.is_dir() and not target.is_symlink() and not any(target.iterdir()):
            target.rmdir()
    (folder / MANIFEST).unlink(missing_ok=True)
    return removed
