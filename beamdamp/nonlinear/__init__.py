"""The granular (nonlinear, history-dependent) core in the beam.

- ``core``: the beam with its core law as a ``newmark.Structure`` (internal force, consistent
  tangent, exact mean stress, energies), a banded Cholesky Newton solver and the whole Newton loop
  of a step of either scheme compiled from the law's point kernel (``kernels.make_stepper``);
- ``equivalent_linear``: amplitude-dependent complex modes (backbone and damping curves);
- ``transient``: the ``transient`` analysis (free decay, forced, sweep, impulse; checkpoints);
- ``recorders``: what a transient run writes as it goes, as observers of ``transient.simulate``
  (CSV rows, VTK frames, checkpoints, progress);
- ``analyses``: ``modal`` and ``frf`` of a hysteretic core (called by beamdamp.analyses), ``sweep`` over a
  scene parameter;
- ``fidelity``: the choice of model (``[model] fidelity``) and its measured expected error
  (``trade.json``, written by benchmarks/bench_granular.py);
- ``materials``: the ``dahl``, ``file`` and ``granular`` core materials of scenes;
- ``plots``: decay with envelope, eta and f versus amplitude, a core point's loop, sweeps.

See docs/granular-core.md.
"""
