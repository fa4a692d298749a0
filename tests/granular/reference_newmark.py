"""The Python Newton loops of the two schemes (energy-consistent, HHT-alpha; ``beamdamp.newmark.PythonStep``,
which also steps the plane2d model): the reference the compiled steps (beamdamp.nonlinear.kernels.make_stepper, CoreBeam.step) are checked against.

``PythonStep(structure)`` is a ``newmark.Structure.step`` written with the structure's own
``internal`` / ``internal_mean`` / ``solver`` (read at call time); ``Structure(**fields)`` a
``newmark.Structure`` that steps with it; ``reference(structure, **changes)`` a copy of a structure
(e.g. a CoreBeam's) stepping with it, without a compiled run.
"""

from __future__ import annotations

import dataclasses

from beamdamp import newmark
from beamdamp.newmark import PythonStep, default_solver   # noqa: F401  (the loops live in the package)


def Structure(**fields):
    """A newmark.Structure stepping with the Python loops (``solver`` default: sparse or dense LU)."""
    fields.setdefault("solver", default_solver)
    s = newmark.Structure(**fields)
    s.step = PythonStep(s)
    return s


def reference(structure, **changes):
    """A copy of ``structure`` (with ``changes``) stepping with the Python loops, without a run."""
    s = dataclasses.replace(structure, run=None, **changes)
    s.step = PythonStep(s)
    return s
