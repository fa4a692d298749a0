"""dem: Numba discrete-element simulation of a confined, cyclically sheared box of Hertz–Mindlin spheres."""

import os

# libgomp (numba's OpenMP threading layer) lets a thread that reaches a join spin before it sleeps;
# on a shared machine the spinning thread holds the core its descheduled partner needs, at every
# join: two threads of the parallel step ran at 0.16x serial beside other processes with the
# default policy and 1.65x with PASSIVE (N = 8000, docs/dem-engine.md). libgomp reads the variable
# once, when numba first loads the layer, so it is set here, before any parallel kernel runs; a
# value already in the environment wins (OMP_WAIT_POLICY=ACTIVE for a dedicated machine).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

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
