"""theta_sh from the one-time S(r) maps of runs of one case (paper Sec. 4.1, eq:thetaSH).

``S(theta)``: loading-frame annulus mean on ``3 h <= r < L/4``, averaged over ``beta``, mirror-
symmetrised, fitted with two Gaussians on 45-135 deg (see :mod:`mcepm.validation.observables`).

A run enters either as a :class:`RunAnalysis` (its S maps, ``s_maps``) or as a reduced record
holding each window's annulus profile instead of the map (``s_profiles`` of
:class:`StructureProfile`, :mod:`mcepm.validation.suite.ledger`). The annulus mean is linear in
the map, so the profile of the ``n_samples``-weighted average of maps equals the same weighted
average of their profiles (up to rounding): runs of either kind can be pooled, and where any item
of a pool is a profile every map of that pool is reduced to its profile first.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.angular import angular_profile, symmetrised_profile
from mcepm.validation.observables.correlation import CorrelationMap, average_maps
from mcepm.validation.observables.estimates import (
    AngleMeasurement,
    group_by_beta,
    stratified_bootstrap,
    value_or_none,
)
from mcepm.validation.observables.peak_fit import TwoPeakFit, fit_two_peaks
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis


@dataclass(frozen=True, eq=False)
class StructureProfile:
    """The loading-frame annulus profile of one run's S map of one window (not symmetrised).

    Parameters
    ----------
    theta_deg : numpy.ndarray, shape (n_bins,)
        Bin centres ``k * 180 / n_bins`` (:func:`angular_profile`).
    profile : numpy.ndarray, shape (n_bins,)
        Annulus mean of the map per bin on ``r_min <= r < r_max``, angles from ``frame_deg``.
    n_samples : int
        The map's weight (``CorrelationMap.n_samples``).
    r_min, r_max : float
        The annulus, in the map's length unit (``s_r_min_h h`` and ``s_r_max_l min(box)``).
    frame_deg : float
        The run's loading angle beta.
    """

    theta_deg: np.ndarray
    profile: np.ndarray
    n_samples: int
    r_min: float
    r_max: float
    frame_deg: float

    def __post_init__(self) -> None:
        theta = np.asarray(self.theta_deg, dtype=float)
        profile = np.asarray(self.profile, dtype=float)
        if theta.ndim != 1 or profile.shape != theta.shape or not np.all(np.isfinite(profile)):
            raise ValueError(
                f"profile must be a finite array of the shape of theta_deg {theta.shape}, "
                f"got {profile.shape}"
            )
        if not (isinstance(self.n_samples, int) and self.n_samples >= 1):
            raise ValueError(f"n_samples must be an integer >= 1, got {self.n_samples!r}")
        if not 0.0 < self.r_min < self.r_max:
            raise ValueError(f"need 0 < r_min < r_max, got {self.r_min!r}, {self.r_max!r}")
        object.__setattr__(self, "theta_deg", theta)
        object.__setattr__(self, "profile", profile)


class StructureRun(Protocol):
    """What the S(theta) statistics read of a run: a :class:`RunAnalysis`, a ledger entry
    (:class:`mcepm.validation.suite.ledger.LedgerEntry`) or a synthetic run
    (:class:`mcepm.validation.observables.band_bias.SyntheticRun`); its windows are
    ``s_maps`` or ``s_profiles`` (:func:`structure_windows`), its geometry has ``h`` and ``box``."""

    @property
    def beta_deg(self) -> float: ...

    @property
    def geometry(self) -> Any: ...


def structure_windows(run) -> dict:
    """``eps_c -> S map`` (a RunAnalysis) or ``eps_c -> StructureProfile`` (a reduced record)."""
    profiles = getattr(run, "s_profiles", None)
    return run.s_maps if profiles is None else profiles


def _annulus(settings: AnalysisSettings, h: float, l_min: float) -> tuple[float, float]:
    return settings.s_r_min_h * h, settings.s_r_max_l * l_min


def map_profile(
    corr: CorrelationMap, beta_deg: float, h: float, l_min: float, settings: AnalysisSettings
) -> StructureProfile:
    """The :class:`StructureProfile` of one S map on the annulus of ``settings`` (``h``: the run's
    mesh spacing, ``l_min``: the shorter side of its box or window)."""
    r_min, r_max = _annulus(settings, h, l_min)
    theta, prof = angular_profile(
        corr.values, corr.x, corr.y, r_min, r_max, settings.s_bins, frame_deg=beta_deg
    )
    return StructureProfile(theta, prof, int(corr.n_samples), r_min, r_max, float(beta_deg))


def _pooled_profile(
    items, beta: float, h: float, l_min: float, settings: AnalysisSettings
) -> tuple[np.ndarray, np.ndarray]:
    """Profile of the ``n_samples``-weighted average of one loading angle's items
    ``(beta, map or StructureProfile, h, l_min)`` (``beta``: their common loading angle)."""
    sources = [it[1] for it in items]
    r_min, r_max = _annulus(settings, h, l_min)
    if all(isinstance(source, CorrelationMap) for source in sources):
        m = average_maps(sources)
        return angular_profile(m.values, m.x, m.y, r_min, r_max, settings.s_bins, frame_deg=beta)
    profiles = [
        source
        if isinstance(source, StructureProfile)
        else map_profile(source, beta, h, l_min, settings)
        for source in sources
    ]
    for profile in profiles:
        if (
            profile.theta_deg.size != settings.s_bins
            or not np.isclose(profile.r_min, r_min, rtol=1e-12)
            or not np.isclose(profile.r_max, r_max, rtol=1e-12)
            or not np.isclose(profile.frame_deg, beta, rtol=0.0, atol=1e-9)
        ):
            raise ValueError(
                f"a stored profile (annulus [{profile.r_min:g}, {profile.r_max:g}), "
                f"{profile.theta_deg.size} bins, beta {profile.frame_deg:g}) was not made with "
                f"these settings (annulus [{r_min:g}, {r_max:g}), {settings.s_bins} bins, "
                f"beta {beta:g})"
            )
    weights = np.array([p.n_samples for p in profiles], dtype=float)
    values = np.tensordot(weights, np.stack([p.profile for p in profiles]), axes=1)
    return profiles[0].theta_deg, values / weights.sum()


def average_structure_map(analyses: Sequence[RunAnalysis], centre: float) -> CorrelationMap:
    """Realisation average of the ``S(r)`` maps of the window ``centre`` (paper Figs. 4-5).

    Maps are in the box frame, so all runs must share one loading angle ``beta``; runs without that
    window are skipped. The maps are as :func:`analyse_run` kept them (cropped to the largest
    annulus radius of its settings, ``L/4`` by default)."""
    maps = [a.s_maps[centre] for a in analyses if centre in a.s_maps]  # maps only (figures)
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
    analyses: Sequence[StructureRun],
    centres: Sequence[float],
    *,
    settings: AnalysisSettings = AnalysisSettings(),
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Beta-averaged, loading-frame, symmetrised ``S(theta)`` of the windows ``centres``.

    Returns ``(theta_deg, profile, per_beta_profiles)`` (per-beta profiles symmetrised too).
    """
    items = [
        (a.beta_deg, structure_windows(a)[c], a.geometry.h, min(a.geometry.box))
        for a in analyses
        for c in centres
        if c in structure_windows(a)
    ]
    if not items:
        raise FitFailedError("no S map in the requested windows")
    return _structure_profile(items, settings)


def _structure_profile(items, settings):
    h, l_min = items[0][2], items[0][3]
    per_beta = {}
    for beta, group in group_by_beta(items, lambda it: it[0]).items():
        theta, prof = _pooled_profile(group, beta, h, l_min, settings)
        per_beta[beta] = symmetrised_profile(theta, prof)
    mean = np.mean(list(per_beta.values()), axis=0)
    return theta, mean, per_beta


def two_gaussian_fit(
    analyses: Sequence[StructureRun],
    centres: Sequence[float],
    settings: AnalysisSettings = AnalysisSettings(),
) -> TwoPeakFit:
    """The two-Gaussian fit of the beta-averaged, symmetrised S(theta) of the windows ``centres``
    pooled over ``analyses`` (:func:`structure_profile`). Raises FitFailedError where it fails."""
    theta, profile, _ = structure_profile(analyses, centres, settings=settings)
    return fit_two_peaks(theta, profile)


def two_gaussian_theta_sh(
    analyses: Sequence[StructureRun],
    centres: Sequence[float],
    settings: AnalysisSettings = AnalysisSettings(),
) -> float:
    """theta_sh (degrees) of :func:`two_gaussian_fit`: the statistic of
    :func:`theta_sh_measurement` for a sample of runs. Raises FitFailedError where the fit
    fails."""
    return two_gaussian_fit(analyses, centres, settings).theta_sh_deg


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
        centres = settings.late_centres
    centres = list(centres)
    usable = [a for a in analyses if any(c in structure_windows(a) for c in centres)]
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
            out[centre] = two_gaussian_fit(analyses, [centre], settings).theta_sh_deg
        except (FitFailedError, ValueError):
            out[centre] = None
    return out


__all__ = [
    "StructureProfile",
    "StructureRun",
    "map_profile",
    "structure_windows",
    "two_gaussian_fit",
    "two_gaussian_theta_sh",
    "average_structure_map",
    "structure_profile",
    "theta_sh_measurement",
    "theta_sh_versus_strain",
]
