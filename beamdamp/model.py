"""What a model kind gives the runner, the analyses and the writers: the ``BeamModel`` protocol.

Every registered model kind (``beamdamp.scene.register_model``) builds an object with these members;
``Beam1D`` (``beamdamp.beam1d``, kind "beam1d") and ``Plane2D`` (``beamdamp.plane2d.model``, kind
"plane2d") implement them. Nothing outside a model asks which class it holds: code that must
differ per kind reads ``model_kind``.

Conventions (SI): dofs are the model's free dofs after its supports; the core modulus ``G_q`` (Pa,
complex for a viscoelastic core, G* = G'(1 + i eta)) is given at the core points ``x_core`` (or as
one value); the free vibration is ``(K(G_q) - lambda M) phi = 0`` with complex eigenvalue
lambda = omega^2 = Omega^2 (1 + i eta).

Example::

    from beamdamp.model import BeamModel
    beam = MODELS[scene.model["kind"]].build(scene)
    assert isinstance(beam, BeamModel)
    modes = beam.solve_modes(core_modulus(scene, beam), 6)      # beamdamp.analyses.modal.Modes
    summary["model"] = {"kind": beam.model_kind, **beam.summary_model()}
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class BeamModel(Protocol):
    """A beam model as the runner, analyses and writers use it (module docstring).

    Members: ``model_kind`` (summary.json ``model.kind``), ``length`` (m), ``support`` (one of
    ``beamdamp.scene.SUPPORT_NAMES``), ``n`` free dofs, ``n_elements`` along x, ``x_core`` (n_q,)
    x of the core points (m), ``M`` (n, n) mass matrix (kg), ``rigid_modes`` (n, r) the
    M-orthonormal zero-frequency motions the support leaves, ``rigid_description`` (their words).
    """

    model_kind: str
    length: float
    support: str
    n: int
    n_elements: int
    x_core: np.ndarray
    M: object
    rigid_modes: np.ndarray

    @property
    def rigid_description(self) -> str:
        """The zero-frequency motions the support leaves, in words (summary.json ``rigid_modes``)."""

    def stiffness(self, G_q) -> object:
        """K(G_q) on the free dofs (N/m): sparse, complex when G_q is."""

    def solve_modes(self, G_q, n_modes: int):
        """The ``n_modes`` lowest elastic modes (``beamdamp.analyses.modal.Modes``), sorted by Re
        lambda, rigid motions left out."""

    def deflection_operator(self, x) -> object:
        """Sparse (len(x), n): the transverse deflection w (m) at points x (m)."""

    @property
    def reference_point(self) -> float:
        """x (m) of an FRF's default force and response point (cantilever tip, else mid-span; 0 free-free)."""

    def point_force(self, x: float) -> np.ndarray:
        """(n,) load vector of a unit transverse force (1 N, +z) at x (m)."""

    def base_acceleration_load(self) -> np.ndarray:
        """(n,) load per unit base acceleration (m/s^2), coordinates relative to the moving supports."""

    def harmonic_solver(self, K, M):
        """factor(omega2) -> solve(b): x = (K - omega2 M)^{-1} b, the model's own sparse factorisation."""

    def normalise_shape(self, u: np.ndarray) -> np.ndarray:
        """``u`` scaled so that its largest displacement component is 1 and real (a mode shape to write)."""

    def summary_model(self) -> dict:
        """summary.json ``model`` besides ``kind``: elements, dofs, core_points, support, ..."""

    def description(self) -> str:
        """The mesh in words (``summary["fidelity"]["model"]``): elements, dofs, options."""
