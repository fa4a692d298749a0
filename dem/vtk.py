"""VTK snapshots of a simulation with meshio: spheres as points, walls as quads, a .pvd series.

Render in pyvista with spheres as glyphs (see docs/dem-engine.md)::

    import pyvista as pv
    blocks = pv.get_reader("snapshots/series.pvd").read()       # MultiBlock: particles, walls
    grains = blocks[0].glyph(geom=pv.Sphere(), scale="radius", factor=2.0, orient=False)
"""

from __future__ import annotations

from pathlib import Path
import numpy as np

from constitutive.files import write_pvd


def _wall_quads(sim, margin: float):
    """Corners (nw, 4, 3) of a rectangle on each wall plane covering the grains' projection."""
    points, normals, _ = sim.wall_planes()
    quads = np.empty((points.shape[0], 4, 3))
    for k in range(points.shape[0]):
        n = normals[k]
        e = np.eye(3)[int(np.argmin(np.abs(n)))]
        t1 = np.cross(n, e)
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        rel = sim.x - points[k]
        u, w = rel @ t1, rel @ t2
        lo_u, hi_u = u.min() - margin, u.max() + margin
        lo_w, hi_w = w.min() - margin, w.max() + margin
        for c, (a, b) in enumerate(((lo_u, lo_w), (hi_u, lo_w), (hi_u, hi_w), (lo_u, hi_w))):
            quads[k, c] = points[k] + a * t1 + b * t2
    return quads


def write_snapshot(sim, path, overwrite: bool = False) -> tuple[Path, Path]:
    """Write `path` (.vtu: spheres as vertices with point data radius (m), velocity (m/s),
    angular_velocity (rad/s), force (N, contact force), contact_count) and `path` with suffix
    ``_walls.vtu`` (walls as quads with cell data wall_force (N)). Returns both paths."""
    import meshio

    path = Path(path)
    wpath = path.with_name(path.stem + "_walls.vtu")
    for p in (path, wpath):
        if p.exists() and not overwrite:
            raise FileExistsError(17, "snapshot exists (pass overwrite=True)", str(p))
    n = sim.n
    mesh = meshio.Mesh(
        sim.x.copy(),
        [("vertex", np.arange(n).reshape(-1, 1))],
        point_data={
            "radius": sim.r.copy(),
            "velocity": sim.v.copy(),
            "angular_velocity": sim.w.copy(),
            "force": sim.f.copy(),
            "contact_count": sim.contact_count().astype(np.int32),
        },
    )
    mesh.write(path)
    quads = _wall_quads(sim, margin=float(sim.r.max()))
    nw = quads.shape[0]
    walls = meshio.Mesh(
        quads.reshape(-1, 3),
        [("quad", np.arange(4 * nw).reshape(nw, 4))],
        cell_data={"wall_force": [sim.wall_force.copy()], "wall_id": [np.arange(nw, dtype=np.int32)]},
    )
    walls.write(wpath)
    return path, wpath


class SnapshotSeries:
    """A folder of snapshots with a ParaView/pyvista ``series.pvd`` index (part 0 spheres, part 1
    walls), rewritten after each snapshot so an interrupted run leaves a readable series.
    Resumes an existing series in the folder (appends).

    Example: ``series = SnapshotSeries("run/snapshots"); series.write(sim)``
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.pvd = self.folder / "series.pvd"
        self.entries: list[tuple[float, str, str]] = []
        if self.pvd.exists():
            self.entries = _read_pvd(self.pvd)

    def write(self, sim) -> Path:
        """Write the snapshot of `sim` at its current time and update series.pvd."""
        index = len(self.entries)
        path, wpath = write_snapshot(sim, self.folder / f"particles_{index:06d}.vtu")
        self.entries.append((sim.t, path.name, wpath.name))
        write_pvd(self.pvd, [e for t, p, w in self.entries for e in ((t, p, 0), (t, w, 1))])
        return path


def _read_pvd(pvd: Path):
    import xml.etree.ElementTree as ET

    entries = {}
    for ds in ET.parse(pvd).getroot().iter("DataSet"):
        t = float(ds.get("timestep"))
        entries.setdefault(t, ["", ""])[int(ds.get("part", "0"))] = ds.get("file")
    return [(t, p, w) for t, (p, w) in sorted(entries.items())]
