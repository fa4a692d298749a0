"""dem: Numba discrete-element simulation of a confined, cyclically sheared box of Hertz–Mindlin spheres."""

import os

# libgomp (numba's OpenMP threading layer) lets a thread that reaches a join spin before it sleeps;
# on a shared machine the spinning thread holds the core its descheduled partner needs, at every
# join: two threads of the parallel step ran at 0.16x serial beside other processes with the
# default policy and 1.65x with PASSIVE (N = 8000, docs/dem-engine.md). libgomp reads the variable
# once, when numba first loads the layer, so it is set here, before any parallel kernel runs; a
# value already in the environment wins (OMP_WAIT_POLICY=ACTIVE for a dedicated machine).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

# numba runs parallel kernels on the first threading layer it can load from THREADING_LAYER_PRIORITY
# (its default: TBB, OpenMP, work queue). TBB's workers spin between the step's two parallel
# regions: on the idle 2-core machine two threads at N = 8000 gave 1.08-1.12x serial on TBB and
# 1.35-1.44x on OpenMP with passive waiting (docs/dem-engine.md). So OpenMP comes first unless the
# environment chooses a layer or an order; numba takes the next layer where OpenMP cannot load.
if not {"NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY"} & set(os.environ):
    import numba

    numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

from dem.bodies import Material, Particles, Walls, effective_moduli
from dem.simulation import Simulation, rayleigh_dt_factor
from dem.vtk import SnapshotSeries, write_snapshot
from dem.generate import generate_cloud
from dem.protocol import ShearInputs, ShearResult, resume_shear, run_shear
from dem.runfolder import read_packing, read_run, read_timeseries, write_packing

__all__ = [
    "Material", "Particles", "Walls", "effective_moduli", "Simulation", "rayleigh_dt_factor",
    "SnapshotSeries", "write_snapshot",
    "generate_cloud", "ShearInputs", "ShearResult", "run_shear", "resume_shear",
    "read_run", "read_timeseries", "read_packing", "write_packing",
]
