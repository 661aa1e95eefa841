"""Bootstrap confidence intervals over realisations.

The statistic is recomputed on resamples of the *realisations* (independent runs), drawn with
replacement, which keeps every correlation inside a run intact. A typical statistic averages the
per-realisation correlation maps of the resample
(:func:`mcepm.validation.observables.correlation.average_maps`), takes the angular profile and fits
the peak (:mod:`mcepm.validation.observables.peak_fit`); a resample on
which the fit fails (:class:`~mcepm.validation.errors.FitFailedError`) is counted in
``n_failed_fits`` and left out of the percentiles.

With ``groups`` (e.g. the loading angle beta of each run), each group is resampled separately,
so every resample holds the same number of runs of each group (a stratified bootstrap).

**Resample size ``n_h - 1``.** Each group of ``n_h`` realisations is resampled with ``n_h - 1``
draws (the rescaled bootstrap of McCarthy & Snowden 1985 / Rao & Wu 1988 with ``m_h = n_h - 1``),
not ``n_h``: the bootstrap variance of a mean from ``n_h`` draws is ``(n_h - 1)/n_h`` times the
unbiased one, which halves it for the quick preset's two runs per loading angle. Measured on
normal samples (400 trials each, 90 % intervals of the mean, 2026-12-14, 07eb6c2): with ``n_h``
draws the coverage was 0.62 (3 groups of 2), 0.82 (4 of 4), 0.88 (4 of 8); see
``tests/test_validation_bootstrap_coverage.py`` for the coverage with ``n_h - 1`` draws. Very
small groups still undercover somewhat (percentile intervals ignore the t correction).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from mcepm.validation._checks import finite_float, int_at_least
from mcepm.validation.errors import FitFailedError

T = TypeVar("T")


@dataclass(frozen=True)
class BootstrapResult:
    """Percentile bootstrap confidence interval.

    Parameters
    ----------
    estimate : float
        Statistic of the full set of realisations.
    ci_low, ci_high : float
        Quantiles ``(1 - level) / 2`` and ``(1 + level) / 2`` of the successful replicates,
        ``ci_low <= ci_high``.
    level : float
        Confidence level in (0, 1).
    n_boot : int
        Number of resamples drawn (>= 1), failed ones included.
    n_failed_fits : int
        Resamples whose statistic raised ``FitFailedError``, ``0 <= n_failed_fits < n_boot``.
    """

    estimate: float
    ci_low: float
    ci_high: float
    level: float
    n_boot: int
    n_failed_fits: int

    def __post_init__(self) -> None:
        finite_float("estimate", self.estimate)
        if not finite_float("ci_low", self.ci_low) <= finite_float("ci_high", self.ci_high):
            raise ValueError(f"ci_low must be <= ci_high, got ({self.ci_low}, {self.ci_high})")
        _check_level(self.level)
        n_boot = int_at_least("n_boot", self.n_boot, 1)
        failed = int_at_least("n_failed_fits", self.n_failed_fits, 0)
        if failed >= n_boot:
            raise ValueError(f"n_failed_fits must be < n_boot={n_boot}, got {failed}")


def _check_level(level: float) -> float:
    value = finite_float("level", level)
    if not 0.0 < value < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")
    return value


def _strata(n: int, groups: Sequence[Hashable] | None) -> list[np.ndarray]:
    """Index arrays of the strata (one stratum of all indices when groups is None)."""
    if n < 2:
        raise ValueError(f"realisations must hold >= 2 items, got {n}")
    if groups is None:
        strata = [np.arange(n)]
    else:
        labels = list(groups)
        if len(labels) != n:
            raise ValueError(f"groups must have one label per realisation ({n}), got {len(labels)}")
        order: dict[Hashable, list[int]] = {}
        for i, label in enumerate(labels):
            order.setdefault(label, []).append(i)
        strata = [np.array(idx) for idx in order.values()]
    smallest = min(idx.size for idx in strata)
    if smallest < 2:
        raise ValueError(
            "groups: every group needs >= 2 realisations (a single one cannot be resampled), "
            f"got a group of {smallest}"
        )
    return strata


def bootstrap_ci(
    realisations: Sequence[T],
    statistic: Callable[[list[T]], float],
    rng: np.random.Generator,
    *,
    n_boot: int = 1000,
    level: float = 0.9,
    groups: Sequence[Hashable] | None = None,
    max_failed_fraction: float = 0.1,
) -> BootstrapResult:
    """Percentile bootstrap confidence interval of ``statistic`` over realisations.

    Parameters
    ----------
    realisations : sequence, length n_real >= 2
        One item per independent realisation (e.g. a ``CorrelationMap``, or a tuple holding
        whatever the statistic needs, such as the loading angle).
    statistic : callable
        ``statistic(items) -> float`` for a list of items (a resample: repeats allowed; with
        groups the items come group by group, groups in order of first appearance). It may raise
        ``FitFailedError``; any other exception propagates. It must return a finite number.
    rng : numpy.random.Generator
        Source of the resampling indices.
    n_boot : int, default 1000
        Number of resamples (>= 1).
    level : float, default 0.9
        Confidence level in (0, 1).
    groups : sequence of hashable, length n_real, optional
        Group label of each realisation; resampling is done within each group (>= 2 members each).
    max_failed_fraction : float, default 0.1
        Largest accepted fraction of failed resamples, in [0, 1).

    Returns
    -------
    BootstrapResult

    Raises
    ------
    FitFailedError
        If the statistic fails on the full set, or on more than ``max_failed_fraction`` of the
        resamples (the surviving replicates would then be a biased subset).
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    items = list(realisations)
    strata = _strata(len(items), groups)
    n = int_at_least("n_boot", n_boot, 1)
    lev = _check_level(level)
    max_failed = finite_float("max_failed_fraction", max_failed_fraction)
    if not 0.0 <= max_failed < 1.0:
        raise ValueError(f"max_failed_fraction must lie in [0, 1), got {max_failed_fraction!r}")

    def evaluate(sample: list[T]) -> float:
        value = float(statistic(sample))
        if not math.isfinite(value):
            raise ValueError(f"statistic returned a non-finite value {value!r}")
        return value

    estimate = evaluate([items[i] for i in np.concatenate(strata)])
    replicates = []
    failed = 0
    for _ in range(n):
        idx = np.concatenate([rng.choice(s, size=s.size - 1, replace=True) for s in strata])
        try:
            replicates.append(evaluate([items[i] for i in idx]))
        except FitFailedError:
            failed += 1
    if failed > max_failed * n or not replicates:
        raise FitFailedError(
            f"statistic failed on {failed} of {n} resamples (max_failed_fraction={max_failed})"
        )
    low, high = np.quantile(replicates, [0.5 * (1.0 - lev), 0.5 * (1.0 + lev)])
    return BootstrapResult(
        estimate=estimate,
        ci_low=float(low),
        ci_high=float(high),
        level=lev,
        n_boot=n,
        n_failed_fits=failed,
    )
