"""Ensembles and parameter sweeps of the reference simulation on Dask (``dask.distributed``).

* :mod:`mcepm.sweep.spec` -- the TOML sweep spec (a grid and/or a list over any run parameter, plus
  seeds) and its validation: :func:`load_spec`, :class:`SweepSpec`, :class:`SpecError`.
* :mod:`mcepm.sweep.index` -- the index file ``index.json`` of an output folder (parameters -> run
  file, status, error), written atomically.
* :mod:`mcepm.sweep.runner` -- :func:`run_sweep`: one task per run on a Dask cluster (a local one
  by default), resumable, failures isolated, a progress bar; run files are the content-hashed files
  of :func:`mcepm.sim.simulation.cached_run`, so a sweep folder is also a run cache and vice versa.
"""

from mcepm.sweep.index import INDEX_NAME, IndexEntry, read_index, write_index
from mcepm.sweep.runner import RunOutcome, SweepError, SweepResult, run_sweep
from mcepm.sweep.spec import SpecError, SweepRun, SweepSpec, load_spec

__all__ = [
    "INDEX_NAME",
    "IndexEntry",
    "RunOutcome",
    "SpecError",
    "SweepError",
    "SweepResult",
    "SweepRun",
    "SweepSpec",
    "load_spec",
    "read_index",
    "run_sweep",
    "write_index",
]
