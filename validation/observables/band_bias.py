"""Bias of the theta_sh estimator on synthetic bands of known direction in a biaxial window.

The suite's biaxial ``theta_sh`` (``theta_sh_biaxial_*`` rows) is the two-Gaussian fit of the
symmetrised annulus profile of connected activity autocorrelations ``S(r)`` taken inside the
:class:`~mcepm.validation.observables.window.MeasurementWindow` on ``[s_r_min_h h, window_r_max_frac
x window)``. This module feeds that chain, unchanged, with the *expected* activity of one straight
band of direction ``theta0`` and Gaussian cross-section ``w`` (or with events drawn from it), so
that ``estimate - theta0`` is the estimator's bias on that window and annulus
(``validation/studies/theta_sh_estimator_bias.md``).

Synthetic activity of element ``e`` (areas ``A_e``, window area ``A``, band fraction ``f``)::

    a_e = A_e [(1 - f) / A + f g(d_e) / sum_k A_k g(d_k)],    g(d) = exp(-d^2 / (2 w^2)),

``d_e`` the distance of its centroid from the band's centre line (angle ``theta0`` from the x,
extension, axis, through ``point``), the sums over the elements inside the window. Without noise the
connected map is ``f^2`` times that of ``g`` alone, so the fitted centre does not depend on ``f``.

Conventions: angles in degrees at this module's edge, from the x axis, counter-clockwise; a band of
direction ``theta0`` and its mirror ``180 - theta0`` give the same symmetrised profile.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mcepm.validation._checks import finite_array, finite_float, positive_float
from mcepm.validation.ledger import LedgerGeometry
from mcepm.validation.observables.correlation import crop_map
from mcepm.validation.observables.peak_fit import TwoPeakFit, fit_two_peaks
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.theta_sh import map_profile, structure_profile
from mcepm.validation.observables.window import MeasurementWindow, window_correlation


def band_activity(
    centroids: np.ndarray,
    areas: np.ndarray,
    inside: np.ndarray,
    theta0_deg: float,
    width: float,
    point: Sequence[float],
    *,
    fraction: float = 1.0,
) -> np.ndarray:
    """Expected activity ``a_e`` (module docstring) of every element, shape ``(n_el,)``.

    ``centroids (n_el, 2)``, ``areas (n_el,)``, ``inside (n_el,)`` bool (the window's elements);
    ``width`` the Gaussian standard deviation ``w`` (length), ``point (2,)`` on the centre line,
    ``fraction`` ``f`` in ``[0, 1]``.
    """
    points = finite_array("centroids", centroids, 2)
    area = np.asarray(areas, dtype=float)
    mask = np.asarray(inside, dtype=bool)
    if area.shape != (points.shape[0],) or mask.shape != area.shape or not mask.any():
        raise ValueError(
            f"areas and inside must have shape ({points.shape[0]},) with an element inside, got "
            f"{area.shape} and {mask.shape}"
        )
    w = positive_float("width", width)
    f = finite_float("fraction", fraction)
    if not 0.0 <= f <= 1.0:
        raise ValueError(f"fraction must lie in [0, 1], got {fraction!r}")
    if len(point) != 2:
        raise ValueError(f"point must be (x, y), got {point!r}")
    theta = math.radians(finite_float("theta0_deg", theta0_deg))
    normal = np.array([-math.sin(theta), math.cos(theta)])
    distance = (points - np.asarray(point, dtype=float)) @ normal
    g = np.exp(-0.5 * (distance / w) ** 2)
    band_weight = float(np.sum(area[mask] * g[mask]))
    if not band_weight > 0.0:
        raise ValueError("the band does not cross the window: no element inside carries it")
    return area * ((1.0 - f) / float(np.sum(area[mask])) + f * g / band_weight)


@dataclass(frozen=True, eq=False)
class SyntheticRun:
    """A reduced record of one synthetic run, read by the row's statistic as a ledger entry is:
    ``s_profiles`` ``eps_c -> StructureProfile``, ``s_counts`` ``eps_c -> events``."""

    s_profiles: dict
    s_counts: dict
    geometry: LedgerGeometry
    beta_deg: float = 0.0


def synthetic_run(
    window: MeasurementWindow,
    centroids: np.ndarray,
    areas: np.ndarray,
    activity: np.ndarray,
    settings: AnalysisSettings,
    *,
    n_windows: int = 1,
    events: int | None = None,
    rng: np.random.Generator | None = None,
) -> SyntheticRun:
    """One run of ``n_windows`` S windows (centres ``1, 2, ...``) of the expected ``activity``
    ``(n_el,)``: each window is the expectation itself (``events`` None) or a
    ``Multinomial(events, activity / sum)`` draw with ``rng``. The maps go through the biaxial
    analysis's chain (density on the window's raster, connected autocorrelation without wrap,
    cropped as ``analyse_biaxial_run`` crops, annulus profile of ``settings.for_window()``)."""
    window_settings = settings.for_window()
    probabilities = np.asarray(activity, dtype=float)
    if probabilities.shape != np.shape(areas) or np.any(probabilities < 0):
        raise ValueError(f"activity must be non-negative of shape {np.shape(areas)}")
    if events is not None and not isinstance(rng, np.random.Generator):
        raise ValueError("events need a numpy.random.Generator rng")
    crop = max(
        window_settings.far_r_max_l, window_settings.paper_r_max_l, window_settings.s_r_max_l
    ) * min(window.size)
    profiles, counts = {}, {}
    for k in range(1, int(n_windows) + 1):
        if events is None or rng is None:  # rng is a Generator whenever events is set
            values = probabilities
        else:
            values = rng.multinomial(int(events), probabilities / probabilities.sum()).astype(float)
        density = window.density(values, areas)
        corr = crop_map(window_correlation(window, density), crop)
        centre = float(k)
        profiles[centre] = map_profile(corr, 0.0, window.h, min(window.size), window_settings)
        counts[centre] = int(values[window.inside].sum()) if events is not None else 0
    geometry = LedgerGeometry(box=window.size, n=0, beta_deg=0.0, spacing=window.h)
    return SyntheticRun(s_profiles=profiles, s_counts=counts, geometry=geometry)


def pooled_fit(runs: Sequence[SyntheticRun], settings: AnalysisSettings) -> TwoPeakFit:
    """The two-Gaussian fit of the pooled, symmetrised profile of ``runs`` over all their
    windows: the fit whose ``theta_sh_deg`` the suite's row statistic
    (:func:`~mcepm.validation.observables.theta_sh.two_gaussian_theta_sh`) returns."""
    centres = sorted({c for run in runs for c in run.s_profiles})
    theta, profile, _ = structure_profile(runs, centres, settings=settings.for_window())
    return fit_two_peaks(theta, profile)


def band_points(window: MeasurementWindow, n_runs: int) -> list[tuple[float, float]]:
    """``n_runs`` points ``(x_mid, y_c)`` on the window's vertical centre line, equally spaced over
    the middle half of its height: ``y_c = y_mid + (k - (n_runs - 1) / 2) / n_runs x H / 2``."""
    x0, y0, x1, y1 = window.bounds
    height = y1 - y0
    return [
        (0.5 * (x0 + x1), 0.5 * (y0 + y1) + (k - 0.5 * (n_runs - 1)) / n_runs * 0.5 * height)
        for k in range(int(n_runs))
    ]


def mean_width_deg(fit: TwoPeakFit) -> float:
    """Mean fitted angular width (Gaussian standard deviation, degrees) of the two peaks."""
    return 0.5 * (fit.lower.width_deg + fit.upper.width_deg)


__all__ = [
    "SyntheticRun",
    "band_activity",
    "band_points",
    "mean_width_deg",
    "pooled_fit",
    "synthetic_run",
]
