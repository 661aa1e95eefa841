"""The theory's parameter-free relation ``cos 2theta_sh = 2 cos 2theta_max``, measured.

eq:thetaMaxDilt and eq:thetaSHDilt depend on the friction angle and the dilatancy only through
``s = sin(phi) + d``: ``cos 2theta_max = -s/4`` and ``cos 2theta_sh = -s/2``
(:mod:`mcepm.theory.inverse`), so ``R = cos 2theta_sh / cos 2theta_max = 2`` for every
``(phi, d)``. :func:`angle_consistency_measurement` measures ``R`` on runs that give both angles
(the post-peak runs pass through the pre-peak window of theta_max): theta_max by the far-field
harmonic estimator of :mod:`mcepm.validation.observables.theta_max`, theta_sh by the two-Gaussian
estimator of :mod:`mcepm.validation.observables.theta_sh`, both on the *same* bootstrap resample of
runs (a paired bootstrap: the statistic of a resample is ``R`` of its two angles, so fluctuations of
a resample that move both angles the same way are not counted twice). Also reported: the difference
``D = cos 2theta_sh - 2 cos 2theta_max`` (theory 0; better conditioned than ``R`` where
``theta_max`` nears 45 deg) and ``s`` as each angle alone gives it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.bootstrap import BootstrapResult
from mcepm.validation.observables.estimates import (
    group_by_beta,
    interval,
    stratified_bootstrap,
    value_or_none,
)
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis
from mcepm.validation.observables.theta_max import far_field_theta_max
from mcepm.validation.observables.theta_sh import two_gaussian_theta_sh


def cosine_ratio(theta_max_deg: float, theta_sh_deg: float) -> float:
    """``R = cos 2theta_sh / cos 2theta_max`` (angles in degrees); FitFailedError where
    ``|cos 2theta_max| < 1e-12`` (theta_max = 45 deg to rounding: no ratio)."""
    denominator = math.cos(2.0 * math.radians(theta_max_deg))
    if abs(denominator) < 1e-12:
        raise FitFailedError("cos 2theta_max = 0: the ratio is undefined")
    return math.cos(2.0 * math.radians(theta_sh_deg)) / denominator


@dataclass(frozen=True)
class ConsistencyMeasurement:
    """``R`` with its paired-bootstrap interval, and the two angles of the full sample.

    ``ratio`` and the angles are None where an estimator failed on the full sample;
    ``bootstrap`` is None without enough runs or with too many failed resamples.
    """

    ratio: float | None
    bootstrap: BootstrapResult | None
    theta_max_deg: float | None
    theta_sh_deg: float | None
    per_beta: dict
    n_runs: int
    details: dict = field(default_factory=dict)

    @property
    def ci(self) -> tuple[float | None, float | None]:
        """The 90 % interval of ``R`` (``(None, None)`` without a bootstrap)."""
        return interval(self.bootstrap)

    @property
    def difference(self) -> float | None:
        """``D = cos 2theta_sh - 2 cos 2theta_max`` of the full sample (theory 0)."""
        if self.theta_max_deg is None or self.theta_sh_deg is None:
            return None
        return math.cos(2.0 * math.radians(self.theta_sh_deg)) - 2.0 * math.cos(
            2.0 * math.radians(self.theta_max_deg)
        )


def paired_ratio_measurement(
    items: Sequence,
    betas: Sequence[float],
    theta_max_of: Callable[[Sequence], float],
    theta_sh_of: Callable[[Sequence], float],
    rng: np.random.Generator,
    *,
    n_boot: int,
    level: float = 0.9,
) -> ConsistencyMeasurement:
    """``R`` of ``items`` (runs) whose angles the two statistics give (degrees; each raises
    FitFailedError or ValueError where it cannot), with a bootstrap over ``items`` stratified by
    ``betas`` in which both angles of a resample come from that one resample."""
    items, betas = list(items), [round(float(b), 9) for b in betas]

    def statistic(sample):
        return cosine_ratio(theta_max_of(sample), theta_sh_of(sample))

    theta_max = value_or_none(theta_max_of, items)
    theta_sh = value_or_none(theta_sh_of, items)
    ratio = value_or_none(statistic, items) if None not in (theta_max, theta_sh) else None
    boot = (
        stratified_bootstrap(items, betas, statistic, rng, n_boot, level)
        if ratio is not None
        else None
    )
    by_beta = group_by_beta(list(zip(items, betas, strict=True)), lambda pair: pair[1])
    per_beta = {
        beta: value_or_none(statistic, [pair[0] for pair in group])
        for beta, group in by_beta.items()
    }
    return ConsistencyMeasurement(ratio, boot, theta_max, theta_sh, per_beta, len(items))


def angle_consistency_measurement(
    analyses: Sequence[RunAnalysis],
    rng: np.random.Generator,
    *,
    settings: AnalysisSettings = AnalysisSettings(),
    n_boot: int = 400,
    level: float = 0.9,
) -> ConsistencyMeasurement:
    """``R`` from the runs among ``analyses`` that have both the far-field C map of the suite's
    theta_max window and an S map of a late (theta_sh) window (see the module docstring)."""
    key = (tuple(settings.window_frac), 0)
    centres = settings.late_centres
    usable = [a for a in analyses if key in a.c_maps and any(c in a.s_maps for c in centres)]
    if len(usable) == 0:
        return ConsistencyMeasurement(
            None,
            None,
            None,
            None,
            {},
            0,
            {"reason": "no run has both a theta_max and a theta_sh map"},
        )

    measurement = paired_ratio_measurement(
        usable,
        [a.beta_deg for a in usable],
        lambda sample: far_field_theta_max(sample, settings),
        lambda sample: two_gaussian_theta_sh(sample, centres, settings),
        rng,
        n_boot=n_boot,
        level=level,
    )
    details = {
        "theta_max_window_frac": list(settings.window_frac),
        "theta_sh_windows_frac": centres,
    }
    return ConsistencyMeasurement(
        measurement.ratio,
        measurement.bootstrap,
        measurement.theta_max_deg,
        measurement.theta_sh_deg,
        measurement.per_beta,
        measurement.n_runs,
        details,
    )


__all__ = [
    "ConsistencyMeasurement",
    "angle_consistency_measurement",
    "cosine_ratio",
    "paired_ratio_measurement",
]
