"""The DEM run folder (docs/design.md "Files and formats"): written incrementally, readable after a kill.

Layout of a run folder::

    run.json          inputs, derived values, metrics, checks, performance, progress (atomic rewrite)
    timeseries.csv    one row per shear sample, header of named columns (SI, units in run.json)
    preparation.csv   one row per sample of the compression and relaxation
    packing.csv       x, y, z, r of the relaxed packing; box bounds in '#' header lines
    prepared.npz      the whole relaxed state (another run shears it: packing = ".../prepared.npz")
    sheared.npz       the same after the last cycle (an amplitude sequence on one packing)
    checkpoint.npz    engine state (+ checkpoint.prev.npz, the one before) for --resume
    snapshots/        optional VTK snapshots (.vtu + .pvd)

Every file is either replaced atomically (write to a temporary name, then ``os.replace``) or
appended whole lines at a time and flushed, so a process killed at any moment leaves a folder that
:func:`read_run` and :func:`read_timeseries` read (an incomplete last line is ignored).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np

from constitutive.files import write_atomic

RUN_FORMAT = "beamdamp-dem-run/1"
PACKING_FORMAT = "beamdamp-packing/1"

#: Files this package writes in a run folder; --force removes these (and snapshots/) only.
RUN_FILES = (
    "run.json",
    "timeseries.csv",
    "preparation.csv",
    "packing.csv",
    "prepared.npz",
    "prepared.npz.tmp",
    "sheared.npz",
    "sheared.npz.tmp",
    "checkpoint.npz",
    "checkpoint.prev.npz",
    "checkpoint.npz.tmp",
    "run.json.tmp",
)


def create_run_folder(path: str | os.PathLike, force: bool = False) -> Path:
    """Create an empty run folder at ``path``.

    An existing non-empty folder raises FileExistsError unless ``force``; with ``force`` only the
    files a run writes (:data:`RUN_FILES`, ``snapshots/``) are deleted, never anything else.

    >>> import tempfile; d = Path(tempfile.mkdtemp()) / "run"
    >>> create_run_folder(d).is_dir()
    True
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise FileExistsError(f"output {folder} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()):
        if not force:
            raise FileExistsError(f"output folder {folder} exists and is not empty (use --force to overwrite, --resume to continue)")
        for name in RUN_FILES:
            (folder / name).unlink(missing_ok=True)
        shutil.rmtree(folder / "snapshots", ignore_errors=True)
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def write_json_atomic(path: str | os.PathLike, data: dict) -> None:
    """Write ``data`` as JSON to ``path`` via a temporary file and ``os.replace`` (never half-written)."""
    write_atomic(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def read_run(folder: str | os.PathLike) -> dict:
    """Read ``run.json`` of a run folder, rejecting unknown ``format`` versions with a clear error."""
    path = Path(folder) / "run.json"
    if not path.is_file():
        raise FileNotFoundError(2, "not a DEM run folder (no run.json)", str(folder))
    with open(path) as handle:
        data = json.load(handle)
    if data.get("format") != RUN_FORMAT:
        raise ValueError(f"{path}: format {data.get('format')!r} is not supported (expected {RUN_FORMAT!r})")
    return data


class CsvAppender:
    """Append blocks of rows to a CSV file with a fixed header, one flushed write per block.

    ``append(rows)`` writes whole lines only, so a kill leaves at most the block being written
    incomplete, and readers drop a last line that lacks its newline.
    """

    def __init__(self, path: str | os.PathLike, columns: list[str]):
        self.path = Path(path)
        self.columns = list(columns)
        if not self.path.exists() or self.path.stat().st_size == 0:
            with open(self.path, "w") as handle:
                handle.write(",".join(self.columns) + "\n")
        else:
            with open(self.path) as handle:
                header = handle.readline().strip().split(",")
            if header != self.columns:
                raise ValueError(f"{self.path}: existing columns {header} differ from {self.columns}")

    def append(self, rows: np.ndarray) -> None:
        rows = np.atleast_2d(np.asarray(rows, dtype=float))
        if rows.size == 0:
            return
        if rows.shape[1] != len(self.columns):
            raise ValueError(f"rows have {rows.shape[1]} columns, expected {len(self.columns)}")
        text = "".join(",".join(repr(float(v)) for v in row) + "\n" for row in rows)
        with open(self.path, "a") as handle:
            handle.write(text)
            handle.flush()


def read_csv_columns(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run-folder CSV into ``{column: array}``; an incomplete trailing line (a kill) is ignored."""
    with open(path) as handle:
        text = handle.read()
    lines = [line for line in text.split("\n")[: None if text.endswith("\n") else -1] if line and not line.startswith("#")]
    if not lines:
        raise ValueError(f"{path}: empty CSV (no header)")
    columns = lines[0].split(",")
    rows = [line.split(",") for line in lines[1:]]
    rows = [row for row in rows if len(row) == len(columns)]
    data = np.array(rows, dtype=float).reshape(len(rows), len(columns))
    return {name: data[:, k].copy() for k, name in enumerate(columns)}


def read_timeseries(folder: str | os.PathLike) -> dict[str, np.ndarray]:
    """The shear samples of a run folder as ``{column: array}`` (SI units; see run.json ``columns``)."""
    return read_csv_columns(Path(folder) / "timeseries.csv")


def truncate_csv_rows(path: str | os.PathLike, n_rows: int) -> None:
    """Keep the header and the first ``n_rows`` complete data rows of a CSV (for resume)."""
    path = Path(path)
    with open(path) as handle:
        lines = handle.read().split("\n")
    complete = lines[:-1]  # the last element follows the final newline (or is a partial line)
    kept = complete[: 1 + n_rows]
    if len(kept) < 1 + n_rows:
        raise ValueError(f"{path}: has {len(complete) - 1} rows, fewer than the {n_rows} of the checkpoint")
    write_atomic(path, "\n".join(kept) + "\n")


def write_packing(path: str | os.PathLike, x: np.ndarray, r: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """Write a packing: '#' header lines with format and box bounds (m), then columns x, y, z, r (m).

    >>> import tempfile; p = Path(tempfile.mkdtemp()) / "packing.csv"
    >>> write_packing(p, np.array([[-0.5, 0, 0], [0.5, 0, 0]]), np.full(2, 0.4), -np.ones(3), np.ones(3))
    >>> read_packing(p)[3].tolist()
    [1.0, 1.0, 1.0]
    """
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    lines = [
        f"# format: {PACKING_FORMAT}",
        "# box_lo: " + " ".join(repr(float(v)) for v in lo),
        "# box_hi: " + " ".join(repr(float(v)) for v in hi),
        "x,y,z,r",
    ]
    lines += [",".join(repr(float(v)) for v in (*xi, ri)) for xi, ri in zip(np.asarray(x), np.asarray(r))]
    write_atomic(path, "\n".join(lines) + "\n")


def read_packing(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Read ``(x, r, lo, hi)`` from a packing file written by :func:`write_packing` or another code.

    The file needs columns ``x, y, z, r`` (m) and header lines ``# box_lo: x y z`` and
    ``# box_hi: x y z`` (m).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "packing file not found", str(path))
    box = {}
    with open(path) as handle:
        for line in handle:
            if line.startswith("#") and ":" in line:
                key, value = line[1:].split(":", 1)
                box[key.strip()] = value.strip()
    if "box_lo" not in box or "box_hi" not in box:
        raise ValueError(f"packing {path}: needs header lines '# box_lo: x y z' and '# box_hi: x y z' (m)")
    lo = np.array(box["box_lo"].split(), dtype=float)
    hi = np.array(box["box_hi"].split(), dtype=float)
    data = read_csv_columns(path)
    missing = {"x", "y", "z", "r"} - set(data)
    if missing:
        raise ValueError(f"packing {path}: missing columns {sorted(missing)} (needs x, y, z, r)")
    x = np.column_stack([data["x"], data["y"], data["z"]])
    r = data["r"]
    if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
        raise ValueError(f"packing {path}: box_hi must exceed box_lo in x, y and z")
    if len(r) < 2 or np.any(r <= 0):
        raise ValueError(f"packing {path}: needs >= 2 grains with r > 0")
    return x, r, lo, hi
