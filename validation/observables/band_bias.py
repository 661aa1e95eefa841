"""Bias of the theta_sh estimator on synthetic bands of known direction in a biaxial window.

The suite's biaxial ``theta_sh`` (``theta_sh_biaxial_*`` rows) is the two-Gaussian fit of the
symmetrised annulus profile of connected activity autocorrelations ``S(r)`` taken inside the
:class:`~mcepm.validation.observables.window.MeasurementWindow` on ``[s_r_min_h h, window_r_max_frac
x window)``. This module feeds that chain, unchanged, with the *expected* activity of one straight
band of direction ``theta0`` and Gaussian cross-section ``w`` (or with events drawn from it), so
that ``estimate - theta0`` is the estimator's bias on that window and annulus
(``studies/theta_sh_estimator_bias/plan.md``).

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

from mcepm.validation._checks import finite_array, finite_float, int_at_least, positive_float
from mcepm.validation.observables.activity import LedgerGeometry
from mcepm.validation.observables.peak_fit import TwoPeakFit
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.theta_sh import map_profile, two_gaussian_fit
from mcepm.validation.observables.window import MeasurementWindow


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
    if len(point) != 2 or not all(np.isfinite(np.asarray(point, dtype=float))):
        raise ValueError(f"point must be two finite coordinates (x, y), got {point!r}")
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
    areas: np.ndarray,
    activity: np.ndarray,
    settings: AnalysisSettings,
    *,
    n_windows: int = 1,
    events: int | None = None,
    rng: np.random.Generator | None = None,
) -> SyntheticRun:
    """One run of ``n_windows`` S windows (centres ``1, 2, ...``) of the expected ``activity``
    ``(n_el,)`` (``areas (n_el,)``): each window is the expectation itself (``events`` None) or
    ``events`` events drawn with ``rng`` over the window's elements, ``Multinomial(events, a_e /
    sum_inside a)`` (the real runs' window counts are of the elements inside). The maps are made as
    :func:`~mcepm.validation.observables.biaxial_analysis.analyse_biaxial_run` makes them
    (:func:`~mcepm.validation.observables.biaxial_analysis.window_structure_map`, cropped to
    :func:`~mcepm.validation.observables.run_analysis.map_crop` of the window) and reduced as a
    ledger entry reduces them (annulus profile of ``settings.for_window()``)."""
    from mcepm.validation.observables.biaxial_analysis import window_structure_map
    from mcepm.validation.observables.run_analysis import map_crop

    window_settings = settings.for_window()
    area = np.asarray(areas, dtype=float)
    expected = np.asarray(activity, dtype=float)
    if expected.shape != area.shape or not np.all(np.isfinite(expected)) or np.any(expected < 0):
        raise ValueError(
            f"activity must be finite and non-negative of shape {area.shape}, got shape "
            f"{expected.shape}"
        )
    inside_total = float(expected[window.inside].sum())
    if not inside_total > 0.0:
        raise ValueError("activity must be positive somewhere inside the window")
    windows = int_at_least("n_windows", n_windows, 1)
    if events is not None:
        events = int_at_least("events", events, 1)
        if not isinstance(rng, np.random.Generator):
            raise ValueError("events need a numpy.random.Generator rng")
        probabilities = np.where(window.inside, expected, 0.0) / inside_total
    crop = map_crop(window_settings, window.size)
    profiles, counts = {}, {}
    for k in range(1, windows + 1):
        if events is None or rng is None:  # rng is a Generator whenever events is set
            values, count = expected, 0
        else:
            values = rng.multinomial(events, probabilities).astype(float)
            count = events
        corr = window_structure_map(window, values, area, crop)
        profiles[float(k)] = map_profile(corr, 0.0, window.h, min(window.size), window_settings)
        counts[float(k)] = count
    geometry = LedgerGeometry(box=window.size, n=0, beta_deg=0.0, spacing=window.h)
    return SyntheticRun(s_profiles=profiles, s_counts=counts, geometry=geometry)


def pooled_fit(runs: Sequence[SyntheticRun], settings: AnalysisSettings) -> TwoPeakFit:
    """The two-Gaussian fit of the pooled, symmetrised profile of ``runs`` over all their
    windows: the fit whose ``theta_sh_deg`` the suite's row statistic
    (:func:`~mcepm.validation.observables.theta_sh.two_gaussian_theta_sh`) returns."""
    centres = sorted({c for run in runs for c in run.s_profiles})
    return two_gaussian_fit(runs, centres, settings.for_window())


def band_points(window: MeasurementWindow, n_runs: int) -> list[tuple[float, float]]:
    """``n_runs`` (>= 1) points ``(x_mid, y_c)`` on the window's vertical centre line, equally
    spaced over the middle half of its height:
    ``y_c = y_mid + (k - (n_runs - 1) / 2) / n_runs x H / 2``, ``k = 0 .. n_runs - 1``."""
    count = int_at_least("n_runs", n_runs, 1)
    x0, y0, x1, y1 = window.bounds
    height = y1 - y0
    return [
        (0.5 * (x0 + x1), 0.5 * (y0 + y1) + (k - 0.5 * (count - 1)) / count * 0.5 * height)
        for k in range(count)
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
