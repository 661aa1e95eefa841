"""theta_sh from the one-time S(r) maps of runs of one case (paper Sec. 4.1, eq:thetaSH).

``S(theta)``: loading-frame annulus mean on ``3 h <= r < L/4``, averaged over ``beta``, mirror-
symmetrised, fitted with two Gaussians on 45-135 deg (see :mod:`mcepm.validation.observables`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcepm.validation.observables.angular import angular_profile, symmetrised_profile
from mcepm.validation.observables.correlation import CorrelationMap, average_maps
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.estimates import (
    AngleMeasurement,
    group_by_beta,
    stratified_bootstrap,
    value_or_none,
)
from mcepm.validation.observables.peak_fit import fit_two_peaks
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis


def average_structure_map(analyses: Sequence[RunAnalysis], centre: float) -> CorrelationMap:
    """Realisation average of the ``S(r)`` maps of the window ``centre`` (paper Figs. 4-5).

    Maps are in the box frame, so all runs must share one loading angle ``beta``; runs without that
    window are skipped. The maps are as :func:`analyse_run` kept them (cropped to the largest
    annulus radius of its settings, ``L/4`` by default)."""
    maps = [a.s_maps[centre] for a in analyses if centre in a.s_maps]
    if not maps:
        raise ValueError(f"centre: no run has an S map at {centre} eps_y")
    betas = {round(a.beta_deg, 9) for a in analyses if centre in a.s_maps}
    if len(betas) > 1:
        raise ValueError(
            f"analyses: box-frame maps of different beta {sorted(betas)} cannot be "
            "averaged; select one beta"
        )
    return average_maps(maps)


def structure_profile(
    analyses: Sequence[RunAnalysis],
    centres: Sequence[float],
    *,
    settings: AnalysisSettings = AnalysisSettings(),
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Beta-averaged, loading-frame, symmetrised ``S(theta)`` of the windows ``centres``.

    Returns ``(theta_deg, profile, per_beta_profiles)`` (per-beta profiles symmetrised too).
    """
    items = [
        (a.beta_deg, a.s_maps[c], a.geometry.h, min(a.geometry.box))
        for a in analyses
        for c in centres
        if c in a.s_maps
    ]
    if not items:
        raise FitFailedError("no S map in the requested windows")
    return _structure_profile(items, settings)


def _structure_profile(items, settings):
    h, l_min = items[0][2], items[0][3]
    per_beta = {}
    for beta, group in group_by_beta(items, lambda it: it[0]).items():
        m = average_maps([it[1] for it in group])
        theta, prof = angular_profile(
            m.values,
            m.x,
            m.y,
            settings.s_r_min_h * h,
            settings.s_r_max_l * l_min,
            settings.s_bins,
            frame_deg=beta,
        )
        per_beta[beta] = symmetrised_profile(theta, prof)
    mean = np.mean(list(per_beta.values()), axis=0)
    return theta, mean, per_beta


def two_gaussian_theta_sh(
    analyses: Sequence[RunAnalysis],
    centres: Sequence[float],
    settings: AnalysisSettings = AnalysisSettings(),
) -> float:
    """theta_sh (degrees) of the two-Gaussian fit of the beta-averaged S(theta) of the windows
    ``centres``: the statistic of :func:`theta_sh_measurement` for a sample of runs. Raises
    FitFailedError where the fit fails."""
    theta, profile, _ = structure_profile(analyses, centres, settings=settings)
    return fit_two_peaks(theta, profile).theta_sh_deg


def theta_sh_measurement(
    analyses: Sequence[RunAnalysis],
    rng: np.random.Generator,
    *,
    settings: AnalysisSettings = AnalysisSettings(),
    centres: Sequence[float] | None = None,
    n_boot: int = 400,
    level: float = 0.9,
) -> AngleMeasurement:
    """``theta_sh`` from the S maps of the windows ``centres`` (default: those ``>=
    late_min_frac``), bootstrapped over runs (each run's windows stay together)."""
    if centres is None:
        centres = [c for c in settings.s_centres_frac if c >= settings.late_min_frac]
    centres = list(centres)
    usable = [a for a in analyses if any(c in a.s_maps for c in centres)]
    if not usable:
        return AngleMeasurement(None, None, {}, 0, {"reason": "no run reaches these windows"})
    items = list(usable)

    def statistic(sample):
        return two_gaussian_theta_sh(sample, centres, settings)

    estimate = value_or_none(statistic, items)
    betas = [round(a.beta_deg, 9) for a in items]
    boot = (
        stratified_bootstrap(items, betas, statistic, rng, n_boot, level)
        if estimate is not None
        else None
    )
    per_beta = {
        beta: value_or_none(statistic, group)
        for beta, group in group_by_beta(items, lambda a: a.beta_deg).items()
    }
    h = usable[0].geometry.h
    details = {
        "windows_frac": centres,
        "width_frac": settings.s_width_frac,
        "r_range_h": [settings.s_r_min_h, settings.s_r_max_l * min(usable[0].geometry.box) / h],
        "n_bins": settings.s_bins,
        "symmetrised": True,
        "n_events": int(sum(a.s_counts.get(c, 0) for a in usable for c in centres)),
    }
    return AngleMeasurement(estimate, boot, per_beta, len(usable), details)


def theta_sh_versus_strain(
    analyses: Sequence[RunAnalysis], *, settings: AnalysisSettings = AnalysisSettings()
) -> dict:
    """``eps_c -> theta_sh`` (None where the two-peak fit fails), beta-averaged, per window."""
    out = {}
    for centre in settings.s_centres_frac:
        try:
            theta, prof, _ = structure_profile(analyses, [centre], settings=settings)
            out[centre] = fit_two_peaks(theta, prof).theta_sh_deg
        except (FitFailedError, ValueError):
            out[centre] = None
    return out


__all__ = [
    "two_gaussian_theta_sh",
    "average_structure_map",
    "structure_profile",
    "theta_sh_measurement",
    "theta_sh_versus_strain",
]
