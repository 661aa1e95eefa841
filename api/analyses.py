"""``mcepm.analyse``: typed measurements of a set of runs
(:mod:`mcepm.validation.suite.analysis`)."""

from __future__ import annotations

from collections.abc import Sequence


def analyse(runs: Sequence, *, n_boot: int = 400, seed: int = 0):
    """Measure a set of runs: theta_max, theta_sh, the stress-strain summary and the envelope.

    The same numbers as ``mcepm analyze`` for the same runs and seed
    (:func:`mcepm.validation.suite.analysis.analyse_runs` with the suite's settings).

    Parameters
    ----------
    runs : sequence of Run or path
        :class:`mcepm.Run` objects and/or paths of complete run files, periodic cell; one run or
        one path is taken as a list of one. Runs are grouped into cases by friction angle
        (``phi_deg``, degrees), dilatancy, pressure and mesh size.
    n_boot : int, optional
        Bootstrap resamples of each interval (>= 1). Default 400.
    seed : int, optional
        Seed of the bootstrap, ``numpy.random.default_rng([seed, 13])`` (>= 0). Default 0.

    Returns
    -------
    Analysis
        An :class:`~mcepm.validation.suite.analysis.Analysis`: ``.cases`` (per case,
        theta_max and theta_sh rows in degrees -- none where the runs do not reach the
        estimators' strain windows -- and the stress-strain rows, each with its estimate, 90 %
        bootstrap interval and per-beta details), ``.envelopes`` (per friction angle, dilatancy
        and mesh size with runs at two pressures or more; pressure positive in compression) and
        ``.summaries`` (one dict per run); ``.rows``, ``.table()``, ``.to_frame()``.

    Raises
    ------
    ValueError
        If ``runs`` is empty, a path is missing, not a run file or not a complete run, or
        ``n_boot`` or ``seed`` is not an integer in range.
    TypeError
        If an item of ``runs`` is neither a path nor a run.
    """
    from mcepm.validation.suite.analysis import analyse_runs

    return analyse_runs(runs, n_boot=n_boot, seed=seed)


__all__ = ["analyse"]
