"""theta_max from the C(r, d_eps) maps of runs of one case (paper Sec. 4.3, eq:thetaMax).

Estimators (definitions in :mod:`mcepm.validation.observables`): ``far_field`` (harmonic
``kmax = 2`` fit on ``4 h <= r < L/4``, compared with the theory), ``far_field_gauss``, ``paper``
(the paper's Gaussian fit on ``r < L/16``) and ``first_generation`` (diagnostic). Maps are averaged
per loading angle ``beta`` and reduced in the loading frame; the interval is a bootstrap over runs,
stratified by ``beta``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.angular import (
    angular_profile,
    annulus_points,
    harmonic_fit,
    symmetrised_profile,
)
from mcepm.validation.observables.correlation import average_maps
from mcepm.validation.observables.estimates import (
    AngleMeasurement,
    group_by_beta,
    stratified_bootstrap,
    value_or_none,
)
from mcepm.validation.observables.peak_fit import fit_single_peak
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis


def _c_key(settings: AnalysisSettings, window, lag):
    """Key of ``RunAnalysis.c_maps``: (window in eps_y, lag in bins); ``None`` = the default."""
    return (tuple(window if window is not None else settings.window_frac), int(lag))


def beta_profile(
    maps: dict,
    r_min: float,
    r_max: float,
    *,
    radial_power: float = 0.0,
    bins: Sequence[int] = (36, 24, 12),
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Mirror-symmetrised loading-frame ``C(theta)`` of per-beta maps ``{beta: CorrelationMap}``:
    each map's annulus profile on ``[r_min, r_max)`` in its loading frame (``frame_deg = beta``),
    weighted by ``r**radial_power``, the mean over betas, symmetrised. The first of ``bins`` that
    leaves no bin empty is used. Returns ``(theta_deg, profile, {beta: symmetrised profile})``;
    :class:`FitFailedError` if no binning works."""
    for n_bins in bins:
        try:
            profiles = {
                beta: angular_profile(
                    m.values,
                    m.x,
                    m.y,
                    r_min,
                    r_max,
                    n_bins,
                    radial_power=radial_power,
                    frame_deg=beta,
                )
                for beta, m in maps.items()
            }
            break
        except ValueError:
            continue
    else:
        raise FitFailedError("annulus too small for any profile binning")
    theta = next(iter(profiles.values()))[0]
    mean = np.mean([prof for _, prof in profiles.values()], axis=0)
    return (
        theta,
        symmetrised_profile(theta, mean),
        {beta: symmetrised_profile(theta, prof) for beta, (_, prof) in profiles.items()},
    )


def pooled_harmonic(
    maps: dict, r_min: float, r_max: float, *, radial_power: float = 2.0, kmax: int = 2
):
    """The far-field harmonic fit: the annulus points ``[r_min, r_max)`` of each per-beta map
    ``{beta: CorrelationMap}`` in its loading frame, weighted by ``r**radial_power``, pooled and
    fitted by :func:`mcepm.validation.observables.angular.harmonic_fit` (returns its
    ``HarmonicAngle``)."""
    thetas, values = [], []
    for beta, m in maps.items():
        angles, weighted = annulus_points(
            m.values, m.x, m.y, r_min, r_max, radial_power, frame_deg=beta
        )
        thetas.append(angles)
        values.append(weighted)
    return harmonic_fit(np.concatenate(thetas), np.concatenate(values), kmax)


def _far_field_theta(maps: dict, h: float, l_min: float, settings: AnalysisSettings) -> float:
    """The far-field harmonic estimate (degrees) of per-beta averaged C ``maps``."""
    return pooled_harmonic(
        maps,
        settings.far_r_min_h * h,
        settings.far_r_max_l * l_min,
        radial_power=settings.far_radial_power,
        kmax=settings.kmax,
    ).theta_sym_deg


def far_field_theta_max(
    analyses: Sequence[RunAnalysis], settings: AnalysisSettings = AnalysisSettings()
) -> float:
    """theta_max (degrees, loading frame) of the far-field harmonic estimator on the connected C
    maps of the suite's window, the maps averaged per beta: the statistic of
    :func:`theta_max_measurement` (``estimator="far_field"``) for a sample of runs. Raises
    FitFailedError where the fit fails, KeyError for a run without the map."""
    key = _c_key(settings, None, 0)
    groups = group_by_beta(analyses, lambda a: a.beta_deg)
    maps = {
        beta: average_maps([a.c_maps[key]["connected"] for a in group])
        for beta, group in groups.items()
    }
    return _far_field_theta(maps, analyses[0].geometry.h, min(analyses[0].geometry.box), settings)


def theta_max_measurement(
    analyses: Sequence[RunAnalysis],
    rng: np.random.Generator,
    *,
    settings: AnalysisSettings = AnalysisSettings(),
    estimator: str = "far_field",
    lag: int = 0,
    window=None,
    n_boot: int = 400,
    level: float = 0.9,
) -> AngleMeasurement:
    """``theta_max`` from the C maps of runs of one case (see the module docstring).

    ``estimator``: ``"far_field"`` (harmonic, compared with the theory), ``"far_field_gauss"`` or
    ``"paper"``. Runs lacking the requested map are skipped.
    """
    if estimator not in ("far_field", "far_field_gauss", "paper", "first_generation"):
        raise ValueError(
            "estimator must be far_field, far_field_gauss, paper or "
            f"first_generation, got {estimator!r}"
        )
    key = _c_key(settings, window, lag)
    if estimator == "first_generation":
        usable = [a for a in analyses if a.first_generation is not None]
    else:
        usable = [a for a in analyses if key in a.c_maps]
    if not usable:
        return AngleMeasurement(None, None, {}, 0, {"reason": "no run has this C map"})
    if estimator == "first_generation":
        n_pairs = sum(a.first_generation_counts[1] for a in usable)
    elif key[1] == 0:
        n_pairs = sum(a.c_counts.get(key[0], (0, 0, 0, 0))[3] for a in usable)
    else:
        n_pairs = None  # pairs across bins: not counted
    if n_pairs is not None and n_pairs < settings.min_pairs:
        return AngleMeasurement(
            None,
            None,
            {},
            len(usable),
            {
                "reason": f"{n_pairs} event pairs < min_pairs = {settings.min_pairs}",
                "window_frac": list(key[0]),
                "n_pairs": int(n_pairs),
            },
        )
    kind = "raw" if estimator == "paper" else "connected"
    if estimator == "first_generation":
        kind = "trigger-first generation"
        items = [(a.beta_deg, a.first_generation, a.geometry.h) for a in usable]
    else:
        items = [(a.beta_deg, a.c_maps[key][kind], a.geometry.h) for a in usable]
    h = usable[0].geometry.h
    box = usable[0].geometry.box
    l_min = min(box)

    def per_beta_maps(sample):
        groups = group_by_beta(sample, lambda it: it[0])
        return {beta: average_maps([it[1] for it in group]) for beta, group in groups.items()}

    def statistic(sample):
        maps = per_beta_maps(sample)
        if estimator in ("far_field", "first_generation"):
            return _far_field_theta(maps, h, l_min, settings)
        if estimator == "far_field_gauss":
            r_min, r_max, power = (
                settings.far_r_min_h * h,
                settings.far_r_max_l * l_min,
                settings.far_radial_power,
            )
        else:
            r_min, r_max, power = settings.paper_r_min_h * h, settings.paper_r_max_l * l_min, 0.0
        theta, prof, _ = beta_profile(
            maps, r_min, r_max, radial_power=power, bins=(settings.c_bins, 24, 12)
        )
        return fit_single_peak(theta, prof, window_deg=(0.0, 90.0)).peak.center_deg

    estimate = value_or_none(statistic, items)
    betas = [round(it[0], 9) for it in items]
    boot = (
        stratified_bootstrap(items, betas, statistic, rng, n_boot, level)
        if estimate is not None
        else None
    )
    per_beta = {
        beta: value_or_none(statistic, group)
        for beta, group in group_by_beta(items, lambda it: it[0]).items()
    }
    details = {
        "window_frac": list(key[0]),
        "lag_bins": key[1],
        "bin_width_frac": settings.bin_width_frac,
        "map": kind,
        "n_events": int(sum(a.c_counts.get(key[0], (0, 0, 0, 0))[2] for a in usable)),
        "n_nonempty_bins": int(sum(a.c_counts.get(key[0], (0, 0, 0, 0))[1] for a in usable)),
        "n_pairs": None if n_pairs is None else int(n_pairs),
    }
    if estimator == "first_generation":
        details.update(
            n_events=int(sum(a.first_generation_counts[1] for a in usable)),
            n_avalanches=int(sum(a.first_generation_counts[0] for a in usable)),
        )
        details.pop("n_nonempty_bins")
        details.pop("lag_bins")
    if estimator in ("far_field", "first_generation"):
        details.update(
            r_range_h=[settings.far_r_min_h, settings.far_r_max_l * l_min / h],
            kmax=settings.kmax,
            radial_power=settings.far_radial_power,
        )
    elif estimator == "far_field_gauss":
        details.update(
            r_range_h=[settings.far_r_min_h, settings.far_r_max_l * l_min / h],
            radial_power=settings.far_radial_power,
        )
    else:
        details.update(
            r_range_h=[settings.paper_r_min_h, settings.paper_r_max_l * l_min / h], radial_power=0.0
        )
    return AngleMeasurement(estimate, boot, per_beta, len(usable), details)


__all__ = ["beta_profile", "far_field_theta_max", "pooled_harmonic", "theta_max_measurement"]
