"""VTK output: the beam drawn as its 2D x–z section, three layers of quads (written with meshio).

Points lie at (x, 0, z), z = 0 at the bottom of the bottom face. The displacement of a point
follows the layerwise kinematics (beamdamp/beam1d.py):

    face k (mid-line z_k):  u = u_k(x) - (z - z_k) w'(x),          w = w(x)
    core:                   u linear in z from u_b - (h_b/2) w' to u_t + (h_t/2) w'

Point data ``displacement`` (m, the real part; ``displacement_imag`` for complex shapes); cell
data ``layer`` (0 bottom, 1 core, 2 top), ``core_shear_strain`` gamma and ``core_shear_stress``
Re(G* gamma) (Pa) at the cell centres (0 in the faces). A series is one ``.vtu`` per shape plus a
``.pvd`` collection whose ``timestep`` is the mode number or the frequency (Hz).

Other analyses add their own fields with ``write_vtu(..., core_data=..., cell_data=...,
point_data=...)``: ``core_data`` holds values at the core quadrature points (``beam.x_core``),
written on the core cells (e.g. the nonlinear transient's ``core_shear_stress`` of the law and
its ``core_dissipation_density``, J/m^3).

Example (pyvista)::

    import pyvista as pv
    mesh = pv.read("out/modes/mode_01.vtu")
    mesh.warp_by_vector("displacement", factor=0.02).plot(scalars="core_shear_strain")
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from constitutive.files import write_pvd

CELLS_PER_ELEMENT = 4
Z_CELLS = (2, 1, 2)  # bottom face, core, top face


def section_grid(beam, cells_per_element: int = CELLS_PER_ELEMENT, z_cells=Z_CELLS):
    """x samples (nx,), z levels (nz,), layer of each z interval, points (nx*nz, 3), quads."""
    x = np.linspace(0.0, beam.length, beam.n_elements * cells_per_element + 1)
    hb, hc, ht = beam.h_bottom, beam.h_core, beam.h_top
    z = np.concatenate([
        np.linspace(0.0, hb, z_cells[0] + 1),
        np.linspace(hb, hb + hc, z_cells[1] + 1)[1:],
        np.linspace(hb + hc, hb + hc + ht, z_cells[2] + 1)[1:],
    ])
    layer_of_interval = np.repeat([0, 1, 2], z_cells)
    X, Z = np.meshgrid(x, z, indexing="ij")
    points = np.column_stack([X.ravel(), np.zeros(X.size), Z.ravel()])
    nx, nz = x.size, z.size
    i, k = np.meshgrid(np.arange(nx - 1), np.arange(nz - 1), indexing="ij")
    p0 = (i * nz + k).ravel()
    quads = np.column_stack([p0, p0 + nz, p0 + nz + 1, p0 + 1])
    layers = np.broadcast_to(layer_of_interval, i.shape).ravel()
    return x, z, layers, points, quads


def section_fields(beam, u, G_q=None, cells_per_element: int = CELLS_PER_ELEMENT, z_cells=Z_CELLS):
    """Point displacements (n_points, 3) and cell data of the free-dof vector ``u`` (may be complex)."""
    x, z, layers, points, quads = section_grid(beam, cells_per_element, z_cells)
    w = beam.field_operator("w", x) @ u
    dw = beam.field_operator("w", x, derivative=1) @ u
    u_b = beam.field_operator("u_b", x) @ u
    u_t = beam.field_operator("u_t", x) @ u
    hb, hc, ht = beam.h_bottom, beam.h_core, beam.h_top
    u1, u2 = u_b - 0.5 * hb * dw, u_t + 0.5 * ht * dw
    Zc = z[None, :]
    ux = np.where(
        Zc <= hb, u_b[:, None] - (Zc - 0.5 * hb) * dw[:, None],
        np.where(
            Zc <= hb + hc,
            u1[:, None] + (Zc - hb) / hc * (u2 - u1)[:, None],
            u_t[:, None] - (Zc - (hb + hc + 0.5 * ht)) * dw[:, None],
        ),
    )
    disp = np.stack([ux, np.zeros_like(ux), np.broadcast_to(w[:, None], ux.shape)], axis=-1).reshape(-1, 3)
    x_mid = 0.5 * (x[:-1] + x[1:])
    gamma = beam.gamma_operator(x_mid) @ u
    G_cell = np.zeros_like(x_mid) if G_q is None else core_point_values(beam, G_q, x_mid)
    n_z = len(layers) // (x.size - 1)
    core = (layers == 1).astype(float)
    gamma_cells = np.repeat(gamma, n_z) * core
    tau_cells = np.repeat(G_cell * gamma, n_z) * core
    return points, quads, disp, layers, gamma_cells, tau_cells


def core_point_values(beam, values_q, x):
    """Values given at the core quadrature points (scalar or (n_q,)) read at the abscissae ``x``:
    the first quadrature point at or after each x (the last one past the end)."""
    values_q = np.broadcast_to(np.asarray(values_q), beam.x_core.shape)
    return values_q[np.clip(np.searchsorted(beam.x_core, x), 0, beam.x_core.size - 1)]


def core_cell_data(beam, layers, quads, points, values_q) -> np.ndarray:
    """Per-cell array of quadrature-point values on the core cells (0 in the faces)."""
    x_cells = 0.5 * (points[quads[:, 0], 0] + points[quads[:, 1], 0])
    return np.where(layers == 1, core_point_values(beam, values_q, x_cells), 0.0)


def write_vtu(path: Path, beam, u, G_q=None, core_data=None, cell_data=None, point_data=None) -> Path:
    """One ``.vtu`` of the three-layer section displaced by the free-dof vector ``u``.

    Extra fields: ``core_data`` {name: values at the core quadrature points} (on the core cells,
    0 in the faces; a name already written, such as ``core_shear_stress``, is replaced),
    ``cell_data`` {name: (n_cells,) array}, ``point_data`` {name: (n_points,) or (n_points, k)}."""
    import meshio

    points, quads, disp, layers, gamma, tau = section_fields(beam, u, G_q)
    points_out = {"displacement": np.ascontiguousarray(disp.real)}
    if np.iscomplexobj(disp):
        points_out["displacement_imag"] = np.ascontiguousarray(disp.imag)
    cells_out = {
        "layer": [layers.astype(np.int32)],
        "core_shear_strain": [np.ascontiguousarray(np.real(gamma))],
        "core_shear_stress": [np.ascontiguousarray(np.real(tau))],
    }
    if np.iscomplexobj(gamma):
        cells_out["core_shear_strain_amplitude"] = [np.abs(gamma)]
    extra = {name: core_cell_data(beam, layers, quads, points, values_q)
             for name, values_q in (core_data or {}).items()}
    extra.update(cell_data or {})
    for name, values in extra.items():
        values = np.asarray(values)
        if values.shape[0] != quads.shape[0]:
            raise ValueError(f"cell data {name!r} has {values.shape[0]} values for {quads.shape[0]} cells")
        cells_out[name] = [np.ascontiguousarray(values)]
    for name, values in (point_data or {}).items():
        values = np.asarray(values)
        if values.shape[0] != points.shape[0]:
            raise ValueError(f"point data {name!r} has {values.shape[0]} values for {points.shape[0]} points")
        points_out[name] = np.ascontiguousarray(values)
    meshio.write(str(path), meshio.Mesh(points, [("quad", quads)], point_data=points_out, cell_data=cells_out))
    return Path(path)


def write_plane2d_vtu(path: Path, model, u, cell_data=None) -> Path:
    """One ``.vtu`` of a ``plane2d`` model (``beamdamp.plane2d.model.Plane2D``): its own mesh, one
    9-node ``quad9`` cell per element at the scalar dofs (``basis.doflocs``, at (x, 0, z)), point
    data ``displacement`` (u, 0, w) in m (``displacement_imag`` for complex shapes), cell data
    ``layer`` (0 bottom, 1 core, 2 top) and, per element (``Plane2D.cell_fields``, real parts),
    ``stress_xx``, ``stress_zz``, ``stress_xz`` and ``mean_stress`` p (Pa, compression positive),
    ``dissipation_density`` (J/m^3 per cycle of the written amplitude). ``cell_data`` {name: (n_el,)}
    adds fields or replaces these (a granular core's own, ``GranularCore2D.cell_fields``)."""
    import meshio

    x, z = model.basis.doflocs
    points = np.column_stack([x, np.zeros_like(x), z])
    ux, wz = model.displacements(u)
    disp = np.column_stack([ux, np.zeros_like(ux), wz])
    points_out = {"displacement": np.ascontiguousarray(disp.real)}
    if np.iscomplexobj(disp):
        points_out["displacement_imag"] = np.ascontiguousarray(disp.imag)
    cells = np.ascontiguousarray(model.basis.element_dofs.T)   # 4 corners, 4 edge midpoints, centre: VTK's order
    fields = model.cell_fields(u)
    cells_out = {"layer": [model.element_layer.astype(np.int32)],
                 "dissipation_density": [np.ascontiguousarray(fields["dissipation_density"])]}
    for name, values in (("stress_xx", fields["stress"][:, 0]), ("stress_zz", fields["stress"][:, 1]),
                         ("stress_xz", fields["stress"][:, 2]), ("mean_stress", fields["mean_stress"])):
        cells_out[name] = [np.ascontiguousarray(values.real)]
    for name, values in (cell_data or {}).items():
        cells_out[name] = [np.ascontiguousarray(np.real(values))]
    meshio.write(str(path), meshio.Mesh(points, [("quad9", cells)], point_data=points_out, cell_data=cells_out))
    return Path(path)


def write_series(outdir: Path, name: str, beam, vectors, labels, steps, G_q=None, normalise=True) -> list[Path]:
    """``outdir/name/<label>.vtu`` per column of ``vectors`` and ``outdir/name.pvd``; mode shapes
    are normalised to max |w| = 1 (``normalise``), responses written as they are (m per unit load)."""
    folder = Path(outdir) / name
    folder.mkdir(parents=True, exist_ok=True)
    files, entries = [], []
    for j, (label, step) in enumerate(zip(labels, steps)):
        u = vectors[:, j]
        u = beam.normalise_shape(u) if normalise else u
        if beam.model_kind == "plane2d":   # its own 2D mesh
            files.append(write_plane2d_vtu(folder / f"{label}.vtu", beam, u))
        else:
            files.append(write_vtu(folder / f"{label}.vtu", beam, u, G_q))
        entries.append((float(step), f"{name}/{label}.vtu"))
    files.append(write_pvd(Path(outdir) / f"{name}.pvd", entries))
    return files
