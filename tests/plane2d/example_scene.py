"""The thick-core example scene (examples/plane2d_thick_core.toml) as a dict, for the plane2d tests
that change one table of it (no VTK, no plots)."""

import tomllib
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "plane2d_thick_core.toml"


def example_scene(**tables) -> dict:
    """The example's tables, ``tables`` (e.g. ``model={...}``, ``analysis={...}``) replacing its own."""
    with open(EXAMPLE, "rb") as handle:
        data = tomllib.load(handle)
    data.update(tables)
    data["output"] = {"vtk": False, "plots": False}
    return data
