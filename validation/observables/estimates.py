"""Angle estimates over runs: the result type, grouping by loading angle, stratified bootstrap.

Shared by :mod:`mcepm.validation.observables.theta_max` and
:mod:`mcepm.validation.observables.theta_sh`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.bootstrap import BootstrapResult, bootstrap_ci


def group_by_beta(items: Sequence, beta_of) -> dict[float, list]:
    """``{beta (deg, rounded to 1e-9): [items]}`` sorted by beta; ``beta_of(item)`` gives it."""
    groups: dict[float, list] = {}
    for item in items:
        groups.setdefault(round(float(beta_of(item)), 9), []).append(item)
    return dict(sorted(groups.items()))


def stratified_bootstrap(
    items: list, betas: list, statistic, rng, n_boot: int, level: float
) -> BootstrapResult | None:
    """Bootstrap stratified by beta when every beta has >= 2 items; unstratified otherwise;
    None with fewer than 2 items."""
    if len(items) < 2 or n_boot <= 0:
        return None
    counts: dict = {}
    for b in betas:
        counts[b] = counts.get(b, 0) + 1
    groups = betas if min(counts.values()) >= 2 else None
    try:
        return bootstrap_ci(
            items,
            statistic,
            rng,
            n_boot=n_boot,
            level=level,
            groups=groups,
            max_failed_fraction=0.2,
        )
    except FitFailedError:
        return None


@dataclass(frozen=True)
class AngleMeasurement:
    """An angle estimate (degrees, loading frame) with its bootstrap interval and per-beta values.

    ``estimate`` is ``None`` if the estimator failed on the full sample; ``bootstrap`` is ``None``
    without enough runs (or too many failed resamples). ``per_beta`` maps beta to the estimate of
    that beta's runs alone (``None`` where it failed). ``details`` holds estimator-specific extras.
    """

    estimate: float | None
    bootstrap: BootstrapResult | None
    per_beta: dict
    n_runs: int
    details: dict = field(default_factory=dict)

    @property
    def ci(self) -> tuple[float | None, float | None]:
        """``(ci_low, ci_high)``, ``(None, None)`` without a bootstrap (:func:`interval`)."""
        return interval(self.bootstrap)


def value_or_none(fn, *args):
    """``fn(*args)``, or None where the fit fails or the input is unusable."""
    try:
        return fn(*args)
    except (FitFailedError, ValueError):
        return None


def mean_with_ci(
    values: Sequence[float], rng: np.random.Generator, *, n_boot: int = 1000, level: float = 0.9
) -> tuple[float, BootstrapResult | None]:
    """Mean of per-run values and its bootstrap interval (None with fewer than 2 values)."""
    vals = [float(v) for v in values]
    if not vals:
        raise ValueError("values must not be empty")
    mean = float(np.mean(vals))
    if len(vals) < 2:
        return mean, None
    return mean, bootstrap_ci(vals, lambda s: float(np.mean(s)), rng, n_boot=n_boot, level=level)


def interval(result: BootstrapResult | None) -> tuple[float | None, float | None]:
    """``(ci_low, ci_high)`` of a bootstrap result, ``(None, None)`` without one."""
    return (result.ci_low, result.ci_high) if result is not None else (None, None)


__all__ = [
    "AngleMeasurement",
    "group_by_beta",
    "interval",
    "mean_with_ci",
    "stratified_bootstrap",
    "value_or_none",
]
