"""``mcepm.analyse``: typed measurements of a set of runs
(:mod:`mcepm.validation.suite.analysis`)."""

from __future__ import annotations

from collections.abc import Sequence


def analyse(runs: Sequence, *, n_boot: int = 400, seed: int = 0):
    """Measure ``runs`` (:class:`mcepm.Run` objects and/or run-file paths, periodic cell): an
    :class:`~mcepm.validation.suite.analysis.Analysis` with, per physical case, theta_max,
    theta_sh and the stress-strain summary (each a row with estimate, 90 % bootstrap interval and
    per-beta details), the envelope over pressures, and one summary per run; ``.table()``,
    ``.rows``, ``.to_frame()``. The same numbers as ``mcepm analyze`` for the same runs and seed."""
    from mcepm.validation.suite.analysis import analyse_runs

    return analyse_runs(runs, n_boot=n_boot, seed=seed)


__all__ = ["analyse"]
