"""The forms-assembled Beam1D against the operators of the earlier, hand-assembled one, dof by dof
to round-off. The reference (tests/beam/data/beam1d_5b83a71.npz) was written by this file run as a
script with the code of commit 5b83a71 on the path (it imports only ``Beam1D``'s public interface):

    PYTHONPATH=<checkout of 5b83a71> python tests/beam/test_beam1d_forms.py tests/beam/data/beam1d_5b83a71.npz

Dofs are matched independently of their numbering by ``dof_keys``: (kind, x) with kind 0..3 for
w, w', u_b, u_t, read off ``Beam1D.interpolate``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

GEOMETRY = dict(length=0.3, width=0.02, h_bottom=1.2e-3, h_core=0.5e-3, h_top=0.8e-3,
                E_bottom=70e9, E_top=200e9, rho_bottom=2700.0, rho_core=1000.0, rho_top=7800.0)
CASES = {
    "cantilever": dict(support="cantilever", n_elements=7),
    "simply-supported": dict(support="simply-supported", n_elements=6),
    "clamped-clamped": dict(support="clamped-clamped", n_elements=5, rotary_inertia=True),
    "free-free": dict(support="free-free", n_elements=6, rotary_inertia=True),
}
POINTS = np.array([0.0, 0.013, 0.1, 0.15, 0.2999, 0.3])
G_Q = 1e6   # scale of the per-point core modulus of ``core_stiffness``


def dof_keys(beam) -> np.ndarray:
    """(n_total, 2): (kind, x) of every dof: kind 0 w, 1 w', 2 u_b, 3 u_t; x its location (m)."""
    keys = np.full((beam.n_total, 2), np.nan)
    shift = lambda x: 1.0 + x    # noqa: E731  (nonzero on [0, L], x read back as value - 1)
    for kind, name in enumerate(("w", "dw", "u_b", "u_t")):
        v = beam.interpolate(**{name: shift})
        dofs = np.flatnonzero(v)
        keys[dofs] = np.column_stack([np.full(dofs.size, kind), v[dofs] - 1.0])
    return keys


def _full(beam, name: str, before: str):
    """A matrix on all dofs: public since the forms version, a private attribute before it."""
    return getattr(beam, name) if hasattr(beam, name) else getattr(beam, before)


def operators(beam) -> dict[str, np.ndarray]:
    """Everything Beam1D exposes, as dense arrays: full matrices on all dofs, the rest on the free ones."""
    rng = np.random.default_rng(0)
    G_q = G_Q * (1.0 + rng.random(beam.w_core.size)) * (1 + 0.3j)
    out = {
        "keys": dof_keys(beam),
        "free": beam.free_dofs,
        "M_full": _full(beam, "M_full", "_M_full").toarray(),
        "K_faces_full": _full(beam, "K_faces_full", "_K_faces_full").toarray(),
        "B_full": _full(beam, "B_core_full", "_B_full").toarray(),
        "M": beam.M.toarray(),
        "M_transverse": beam.M_transverse.toarray(),
        "K_faces": beam.K_faces.toarray(),
        "B_core": beam.B_core.toarray(),
        "K_core_unit": beam.K_core_unit.toarray(),
        "core_stiffness": beam.core_stiffness(G_q).toarray(),
        "G_q": G_q,
        "w_core": beam.w_core,
        "x_core": beam.x_core,
        "rigid_modes": beam.rigid_modes,
        "rigid_translation": beam.rigid_translation(),
        "base_acceleration_load": beam.base_acceleration_load(),
        "point_force": beam.point_force(0.1),
        "gamma_operator": beam.gamma_operator(POINTS).toarray(),
    }
    for field in ("w", "u_b", "u_t"):
        for derivative in (0, 1):
            out[f"field_operator_{field}_{derivative}"] = beam.field_operator(field, POINTS, derivative).toarray()
    return out


def build(name: str):
    from beamdamp.beam1d import Beam1D
    return Beam1D(**GEOMETRY, **CASES[name])


def write(path: Path) -> None:
    import beamdamp

    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(beamdamp.__file__).parent,
                            capture_output=True, text=True).stdout.strip()
    arrays = {"commit": np.array(commit)}
    for name in CASES:
        for key, value in operators(build(name)).items():
            arrays[f"{name}/{key}"] = value
    np.savez_compressed(path, **arrays)


REFERENCE = Path(__file__).parent / "data" / "beam1d_5b83a71.npz"
RTOL = 1e-12
#: round-off floor of the assembled matrices, relative to their largest entry: an entry assembled
#: from larger terms that cancel (a bending dof's mass) keeps their round-off, ~1e-16 of the
#: largest, which RTOL of its own small scale cannot hold (numpy 2.4.6 with scikit-fem 12.0.2 summed
#: such entries in another order than the reference: 4e-19 on a mass entry of 3e-7 in a matrix of
#: 6e-3)
FLOOR = 1e-14


def _order(keys):
    assert not np.isnan(keys).any(), "every dof has a kind and a location"
    return np.lexsort((keys[:, 1], keys[:, 0]))


def _matched(old, new):
    """Index arrays: new full dof of each old full dof, new free position of each old free one."""
    o, n = _order(old["keys"]), _order(new["keys"])
    np.testing.assert_allclose(new["keys"][n], old["keys"][o], rtol=0, atol=1e-15)
    full = np.empty_like(o)
    full[o] = n
    position = {dof: i for i, dof in enumerate(new["free"])}
    free = np.array([position[full[dof]] for dof in old["free"]])
    assert sorted(free) == list(range(len(new["free"])))
    return full, free


def _close_scaled(new, old, diagonal):
    """|new - old|_ij <= RTOL sqrt(|d_i d_j|) (+ the round-off FLOOR): relative to the scale of each
    pair of dofs (in K_faces the bending entries are ~1e-4 of the stretching ones), d the diagonal of
    a positive reference."""
    s = np.sqrt(np.abs(np.outer(diagonal, diagonal)))
    assert np.all(np.abs(new - old) <= RTOL * s + FLOOR * np.abs(old).max(initial=0.0))


def _close_rows(new, old):
    """Row by row, relative to the row's largest entry and to the operator's (point and strain
    operators, vectors)."""
    new, old = np.atleast_2d(new), np.atleast_2d(old)
    scale = np.abs(old).max(axis=-1, keepdims=True)
    # + RTOL of the operator's largest entry: a row that is small by cancellation (the field at 0.1 mm
    # from a clamped end, 8e-6 beside entries of 0.74; a gamma row of 1e-12 beside rows of 1e3) keeps
    # round-off of the large entries' size (2e-13 there with scikit-fem 12.0.2's probes)
    assert np.all(np.abs(new - old) <= RTOL * (scale + np.abs(old).max(initial=0.0)))


@pytest.fixture(scope="module")
def reference():
    data = np.load(REFERENCE)
    return {name: {k.split("/", 1)[1]: data[k] for k in data.files if k.startswith(name + "/")}
            for name in CASES}


@pytest.mark.parametrize("name", CASES)
def test_operators_equal_the_hand_assembled_ones(reference, name):
    old = reference[name]
    beam = build(name)
    new = operators(beam)
    new["core_stiffness"] = beam.core_stiffness(old["G_q"]).toarray()   # the reference's random G_q
    full, free = _matched(old, new)
    ff, fr = np.ix_(full, full), np.ix_(free, free)

    _close_scaled(new["M_full"][ff], old["M_full"], np.diag(old["M_full"]))
    _close_scaled(new["K_faces_full"][ff], old["K_faces_full"], np.diag(old["K_faces_full"]))
    _close_scaled(new["M"][fr], old["M"], np.diag(old["M"]))
    _close_scaled(new["M_transverse"][fr], old["M_transverse"], np.diag(old["M"]))
    _close_scaled(new["K_faces"][fr], old["K_faces"], np.diag(old["K_faces"]))
    _close_scaled(new["K_core_unit"][fr], old["K_core_unit"], np.diag(old["K_core_unit"]))
    _close_scaled(new["core_stiffness"][fr], old["core_stiffness"], np.diag(old["core_stiffness"]))

    np.testing.assert_allclose(new["x_core"], old["x_core"], rtol=RTOL)
    np.testing.assert_allclose(new["w_core"], old["w_core"], rtol=RTOL)
    _close_rows(new["B_full"][:, full], old["B_full"])
    _close_rows(new["B_core"][:, free], old["B_core"])
    _close_rows(new["gamma_operator"][:, free], old["gamma_operator"])
    for field in ("w", "u_b", "u_t"):
        for derivative in (0, 1):
            key = f"field_operator_{field}_{derivative}"
            _close_rows(new[key][:, free], old[key])
    for key in ("rigid_translation", "base_acceleration_load", "point_force"):
        _close_rows(new[key][free], old[key])
    assert new["rigid_modes"].shape == old["rigid_modes"].shape
    _close_rows(new["rigid_modes"][free].T, old["rigid_modes"].T)

def test_sorted_mesh_line_finds_the_elements_skfem_finds():
    from skfem import MeshLine

    from beamdamp.beam1d import SortedMeshLine

    nodes = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(3).random(9)]))
    x = np.concatenate([nodes, np.random.default_rng(4).random(50)])     # on every node, and inside
    fast = SortedMeshLine.on(nodes).element_finder()(x)
    np.testing.assert_array_equal(fast, MeshLine(nodes).element_finder()(x))
    with pytest.raises(ValueError, match="outside"):
        SortedMeshLine.on(nodes).element_finder()(np.array([1.5]))


def test_slope_probes_differentiate_the_interpolants_exactly():
    # P2 holds x^2 and the Hermite cubic holds x^3 exactly: their slopes at any point are 2x, 3x^2
    from skfem import Basis, ElementLineHermite, ElementLineP2

    from beamdamp.beam1d import SlopeOf, SortedMeshLine

    mesh = SortedMeshLine.on(np.linspace(0.0, 2.0, 6))
    x = np.array([[0.0, 0.13, 0.4, 1.7, 2.0]])
    p2 = Basis(mesh, ElementLineP2())
    u = p2.doflocs[0] ** 2
    np.testing.assert_allclose(Basis(mesh, SlopeOf(ElementLineP2())).probes(x) @ u, 2 * x[0], rtol=1e-13)
    hermite = Basis(mesh, ElementLineHermite())
    w = np.empty(hermite.N)
    w[hermite.nodal_dofs[0]], w[hermite.nodal_dofs[1]] = mesh.p[0] ** 3, 3 * mesh.p[0] ** 2
    np.testing.assert_allclose(hermite.probes(x) @ w, x[0] ** 3, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Basis(mesh, SlopeOf(ElementLineHermite())).probes(x) @ w, 3 * x[0] ** 2,
                               rtol=1e-12, atol=1e-14)


if __name__ == "__main__":
    write(Path(sys.argv[1]))
