"""Where run files are cached by default, shared by ``mcepm figures``, ``mcepm validate`` and
sweeps.

Run files are named by a content hash of their parameters (:func:`mcepm.sim.simulation.cached_run`),
so one folder can hold the runs of every preset and every command: a run made by one is a cache
hit for the others.
"""

from __future__ import annotations

import os
from pathlib import Path

#: The default cache folder when neither a path nor ``$MCEPM_CACHE`` is given.
DEFAULT_CACHE = Path("~/.cache/mcepm/runs")


def run_cache_dir(path: str | os.PathLike | None = None) -> Path:
    """The run cache: ``path`` if given, else ``$MCEPM_CACHE``, else ``~/.cache/mcepm/runs``
    (``~`` expanded; the folder is not created)."""
    chosen = path if path is not None else os.environ.get("MCEPM_CACHE", DEFAULT_CACHE)
    return Path(chosen).expanduser()


__all__ = ["DEFAULT_CACHE", "run_cache_dir"]
