"""The whole suite's environment, set before any test module imports numpy."""

import os
import sys
import warnings

# OpenBLAS's threads cost far more than they give on the small supernodes of the plane2d FRF's
# complex sparse LU (6800 dofs: 3.0 s CPU a factorisation with its default 2 threads, 0.2 s with
# one, measured in one process each, same machine): one thread unless the caller set it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

if "numpy" in sys.modules:        # too late: OpenBLAS has started its threads (the tests pass, slower)
    warnings.warn("numpy was imported before tests/conftest.py: OPENBLAS_NUM_THREADS = 1 has no effect")
