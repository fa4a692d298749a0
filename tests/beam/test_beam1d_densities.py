"""Beam1D assembles each energy density blockwise (its expansion on ``Field``s, one scalar form per
product of derivatives); scikit-fem evaluates the same density numerically as a form of the
``ElementComposite`` of the three fields. The two must give the same matrices to round-off, on a
beam with unequal faces and every term present (rotary inertia on)."""

from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, BilinearForm, ElementComposite, ElementLineHermite, ElementLineP2, asm

from beamdamp.beam1d import (FIELDS, Beam1D, Field, axial_inertia, face_strain_energy, kinetic_energy, slope,
                             transverse_inertia)

GEOMETRY = dict(length=0.3, width=0.02, h_bottom=1.2e-3, h_core=0.5e-3, h_top=0.8e-3,
                E_bottom=70e9, E_top=200e9, rho_bottom=2700.0, rho_core=1000.0, rho_top=7800.0)


def _close_scaled(new, ref):
    s = np.sqrt(np.abs(np.outer(np.diag(ref), np.diag(ref))))
    assert np.all(np.abs(new - ref) <= 1e-12 * s)


@pytest.mark.parametrize("support", ["free-free", "cantilever"])
def test_blockwise_assembly_equals_the_composite_element_forms(support):
    beam = Beam1D(**GEOMETRY, support=support, n_elements=5, rotary_inertia=True)
    composite = Basis(beam.mesh, ElementComposite(ElementLineHermite(), ElementLineP2(), ElementLineP2()),
                      intorder=6)
    split = composite.split_indices()
    for field, dofs in zip(FIELDS, split):       # the same dofs, in each field's own numbering
        np.testing.assert_array_equal(composite.doflocs[0, dofs], beam.bases[field].doflocs[0])
    order = np.concatenate(split)                # composite dof of each of Beam1D's dofs
    p = beam._form_parameters()

    def composite_matrix(density):
        return asm(BilinearForm(density), composite, **p).toarray()[np.ix_(order, order)]

    _close_scaled(beam.K_faces_full.toarray(), composite_matrix(face_strain_energy))
    _close_scaled(beam.M_transverse_full.toarray(), composite_matrix(transverse_inertia))
    _close_scaled(beam.M_full.toarray(), composite_matrix(kinetic_energy))
    # the axial and rotary part is ~1e-4 of M's diagonal on the slope dofs: a 1e-6 error in it shows
    _close_scaled(beam.M_full.toarray(),
                  composite_matrix(transverse_inertia) + composite_matrix(axial_inertia))


def test_field_algebra_expands_a_density_into_products_of_derivatives():
    w, u = Field.of("w", "u"), Field.of("u_b", "u")
    v_w, v = Field.of("w", "v"), Field.of("u_b", "v")
    u_1, v_1 = u - 0.5 * slope(w), v - 0.5 * slope(v_w)
    assert 3.0 * u_1 * v_1 == {(("u_b", 0), ("u_b", 0)): 3.0, (("u_b", 0), ("w", 1)): -1.5,
                               (("w", 1), ("u_b", 0)): -1.5, (("w", 1), ("w", 1)): 0.75}
    with pytest.raises(TypeError, match="one trial by one test"):
        w * u
