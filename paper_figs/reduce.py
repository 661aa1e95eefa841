"""Data reductions of the paper figures that :mod:`mcepm.validation` does not provide (pure numpy
on run records; unit-tested). Stress-strain observables (peak, residual strength, mean curves),
activity windows and the envelope fit come from ``mcepm.validation.observables.stress_strain``,
``mcepm.validation.observables.activity`` and ``mcepm.validation.observables.envelope``, so the
figures show the numbers ``mcepm validate`` checks.

Conventions (see :mod:`mcepm.sim.records`): the stress-strain table has one row per recorded
instant with non-decreasing ``substep``; ``start_*`` arrays log every event start (element,
strain, sub-step, whether ``p < 0``).
"""

from __future__ import annotations

import numpy as np

from mcepm.sim.elastic_moduli import ElasticModuli


def measured_yield(peaks, moduli: ElasticModuli) -> tuple[float, float]:
    """The paper's ``(sigma_y, eps_y)`` of periodic-cell samples: ``sigma_y`` the mean peak stress
    of the samples shown and ``eps_y = sigma_y / (2 mu)``
    (:meth:`~mcepm.sim.elastic_moduli.ElasticModuli.loading_strain`)."""
    peaks = np.asarray(peaks, dtype=float)
    if peaks.size == 0:
        raise ValueError("need at least one peak stress")
    sigma_y = float(peaks.mean())
    return sigma_y, moduli.loading_strain(sigma_y)


def event_counts(start_element, start_tension, n_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """Per element: number of event starts, and of those started in tension (``p < 0``)."""
    start_element = np.asarray(start_element, dtype=np.int64)
    tension = np.asarray(start_tension, dtype=bool)
    return (
        np.bincount(start_element, minlength=n_elements),
        np.bincount(start_element[tension], minlength=n_elements),
    )


def most_active_element(start_element, start_tension, n_elements: int) -> int:
    """The element with the most event starts among those that never yielded in tension (all
    elements if every one did); ties go to the lowest id. Deterministic."""
    counts, tension = event_counts(start_element, start_tension, n_elements)
    candidates = np.flatnonzero(tension == 0)
    if candidates.size == 0 or counts[candidates].max() == 0:
        candidates = np.arange(n_elements)
    return int(candidates[np.argmax(counts[candidates])])  # argmax: first (lowest id) of ties


def yield_rows(substep, start_substep, start_element, element: int) -> np.ndarray:
    """Rows of the stress-strain table at which ``element`` started its events.

    An event that starts at sub-step count ``s`` is at yield in the last row recorded with
    ``substep == s`` (the trigger row of an avalanche, or the row after the sub-step in which the
    element crossed its threshold). ``substep`` must be non-decreasing.
    """
    substep = np.asarray(substep)
    starts = np.asarray(start_substep)[np.asarray(start_element) == element]
    rows = np.searchsorted(substep, starts, side="right") - 1
    if np.any(rows < 0) or np.any(substep[rows] != starts):
        raise ValueError("some event starts have no stress-strain row with their sub-step")
    return rows


def active_sites(run, strain: float, half_width: float) -> np.ndarray:
    """Sorted ids of the elements of ``run`` that started an event with
    ``strain - half_width <= eps < strain + half_width`` (absolute strains).

    The quasi-static protocol relaxes every avalanche at one strain, so "the active sites at strain
    eps" are the elements of the avalanches in a narrow window around eps (event starts of
    :func:`mcepm.validation.observables.activity.start_activity`, tension events included).
    """
    from mcepm.validation.observables.activity import start_activity

    if not half_width > 0:
        raise ValueError(f"half_width must be > 0, got {half_width}")
    return np.flatnonzero(start_activity(run, strain - half_width, strain + half_width) > 0)


# ------------------------------------------------------------------------------------------------
# Correlation figures (Figs. 4, 5, 7, 8): display reductions of the maps that
# ``mcepm.validation.observables.analyse_run`` makes. The angles themselves are measured by the
# validation estimators; these helpers only prepare what is drawn (and are checked against them).


def by_beta(analyses) -> dict[float, list]:
    """Analyses (anything with ``beta_deg``) grouped by loading angle, in increasing ``beta``
    (:func:`mcepm.validation.observables.estimates.group_by_beta`)."""
    from mcepm.validation.observables.estimates import group_by_beta

    return group_by_beta(analyses, lambda analysis: analysis.beta_deg)


def loading_frame_map(
    values, x, y, beta_deg: float, half_width: float, pixels: int
) -> tuple[np.ndarray, np.ndarray]:
    """A centred box-frame map resampled (bilinear) on the square loading-frame grid
    ``|u|, |v| <= half_width`` (``pixels`` x ``pixels``), for display.

    The loading frame's x axis (extension) points ``beta_deg`` from the box x axis, so the
    loading-frame point ``(u, v)`` is the box point ``(u cos b - v sin b, u sin b + v cos b)``.
    Points outside the map are NaN. Returns ``(u, image)`` with ``image[iv, iu]`` at
    ``(u[iu], u[iv])``.
    """
    from scipy.ndimage import map_coordinates

    values, x, y = np.asarray(values, float), np.asarray(x, float), np.asarray(y, float)
    if values.shape != (y.size, x.size):
        raise ValueError(
            f"values must have shape (ny, nx) = ({y.size}, {x.size}), got {values.shape}"
        )
    if not half_width > 0 or int(pixels) < 2:
        raise ValueError("need half_width > 0 and pixels >= 2")
    u = np.linspace(-half_width, half_width, int(pixels))
    gu, gv = np.meshgrid(u, u)
    b = np.radians(beta_deg)
    bx = gu * np.cos(b) - gv * np.sin(b)
    by = gu * np.sin(b) + gv * np.cos(b)
    ix = (bx - x[0]) / (x[1] - x[0])
    iy = (by - y[0]) / (y[1] - y[0])
    image = map_coordinates(values, [iy, ix], order=1, mode="constant", cval=np.nan)
    return u, image


def symmetric_limit(values, x, y, r_min: float, percentile: float = 99.5) -> float:
    """Colour limit of a diverging scale for a centred map: the ``percentile`` of ``|values|``
    over the lags with ``r >= r_min`` (the zero-lag variance spike would swamp the scale)."""
    values = np.asarray(values, float)
    gx, gy = np.meshgrid(np.asarray(x, float), np.asarray(y, float))
    outer = np.abs(values[np.hypot(gx, gy) >= r_min])
    outer = outer[np.isfinite(outer)]
    if outer.size == 0:
        raise ValueError(f"no finite map value at r >= {r_min}")
    limit = float(np.percentile(outer, percentile))
    return limit if limit > 0 else 1.0


def _beta_maps(analyses, key, kind: str) -> dict:
    from mcepm.validation.observables.correlation import average_maps

    usable = [a for a in analyses if key in a.c_maps]
    if not usable:
        raise ValueError(f"no analysis has the C map {key}")
    return {
        beta: average_maps([a.c_maps[key][kind] for a in group])
        for beta, group in by_beta(usable).items()
    }


def c_profile(
    analyses,
    key,
    kind: str,
    r_min: float,
    r_max: float,
    *,
    radial_power: float = 0.0,
    bins=(36, 24, 12),
) -> tuple[np.ndarray, np.ndarray, dict]:
    """Beta-averaged, loading-frame, mirror-symmetrised ``C(theta)`` of the ``kind`` (``"raw"`` or
    ``"connected"``) C maps ``key = (window, lag)``: per beta the run average map, its annulus
    profile in the loading frame (:func:`mcepm.validation.observables.angular.angular_profile` with
    ``frame_deg = beta``), the mean over betas, symmetrised -- the profile that
    :func:`mcepm.validation.observables.theta_max_measurement` fits for its Gaussian estimators
    (same fallback to fewer bins when an annulus leaves a bin empty). Returns
    ``(theta_deg, profile, {beta: symmetrised profile})``."""
    from mcepm.validation.observables.theta_max import beta_profile

    return beta_profile(
        _beta_maps(analyses, key, kind), r_min, r_max, radial_power=radial_power, bins=bins
    )


def pooled_harmonic_fit(
    analyses,
    key,
    kind: str,
    r_min: float,
    r_max: float,
    *,
    radial_power: float = 2.0,
    kmax: int = 2,
):
    """The far-field harmonic fit of :func:`mcepm.validation.observables.theta_max_measurement`
    (``estimator="far_field"``) on all the analyses: the annulus points of each beta's run-average
    map in the loading frame, pooled, fitted by
    :func:`mcepm.validation.observables.angular.harmonic_fit`. Returns its
    :class:`~mcepm.validation.observables.angular.HarmonicAngle` (coefficients for drawing)."""
    from mcepm.validation.observables.theta_max import pooled_harmonic

    return pooled_harmonic(
        _beta_maps(analyses, key, kind), r_min, r_max, radial_power=radial_power, kmax=kmax
    )


def zero_lag(analyses, centre: float) -> float:
    """``S(0)`` (the density variance) of the S window ``centre``, averaged like
    :func:`mcepm.validation.observables.structure_profile` averages ``S(theta)``: the
    ``n_samples``-weighted run average per loading angle, then the mean over loading angles."""
    per_beta = []
    for group in by_beta([a for a in analyses if centre in a.s_maps]).values():
        maps = [a.s_maps[centre] for a in group]
        weights = np.array([m.n_samples for m in maps], dtype=float)
        values = np.array([m.values[m.y.size // 2, m.x.size // 2] for m in maps])
        per_beta.append(float(np.dot(weights, values) / weights.sum()))
    if not per_beta:
        raise ValueError(f"no analysis has an S map at {centre} eps_y")
    return float(np.mean(per_beta))
