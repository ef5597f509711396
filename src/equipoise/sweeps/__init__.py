"""Sweeps: thousands of variants of a simulation, co-simulation or prediction, resumable, on real engines.

* :mod:`.spec`: the sweep file (:func:`load_sweep`, :class:`SweepSpec`);
* :mod:`.sampling`: grid, random, Latin hypercube and table variants, each keyed by a hash of its inputs;
* :mod:`.variants`: what a worker runs (:func:`run_chunk`), kernels built once per worker;
* :mod:`.executors`: local processes (default) or Dask distributed, behind one seam;
* :mod:`.runner`: :func:`run_sweep` (one file per variant, written atomically; Parquet/CSV/JSON summaries);
* :mod:`.report`: the sweep's report.html.
"""

from equipoise.sweeps.executors import DaskExecutor, LocalProcesses
from equipoise.sweeps.runner import SweepResult, run_sweep
from equipoise.sweeps.spec import SweepSpec, load_sweep, spec_from_dict

__all__ = ["DaskExecutor", "LocalProcesses", "SweepResult", "SweepSpec", "load_sweep", "run_sweep",
           "spec_from_dict"]
