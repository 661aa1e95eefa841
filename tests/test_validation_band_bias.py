"""The theta_sh estimator on synthetic bands in a biaxial window (mcepm.validation.observables.
band_bias and the study runner studies.theta_sh_estimator_bias.run).

Exact properties: the synthetic activity is a distribution over the window for every band fraction
f, and without noise the fitted centre does not depend on f (the connected map scales by f^2);
the pooled fit is the row's own statistic. The one estimator property asserted is its continuum
limit: a band much narrower than the annulus' inner radius gives peaks of width ~ w / r well
inside the fit's bounds, and its direction comes back within a quarter of the 2.5 deg bins (the
tolerance of tests/test_validation_bands.py, for the same fit).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.observables.band_bias import (
    band_activity,
    band_points,
    mean_width_deg,
    pooled_fit,
    synthetic_run,
)
from mcepm.validation.observables.biaxial_analysis import sample_window
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.theta_sh import two_gaussian_theta_sh

from strategies_validation import examples
from synthetic_runs import biaxial_window_sample

N = 32
SETTINGS = AnalysisSettings()


@pytest.fixture(scope="module")
def sample():
    return biaxial_window_sample(N, 3, SETTINGS)


def _runs(sample, theta0, width_h, settings=SETTINGS, **draw):
    window, centroids, areas = sample
    fraction = draw.pop("fraction", 1.0)
    return [
        synthetic_run(
            window,
            areas,
            band_activity(
                centroids, areas, window.inside, theta0, width_h * window.h, p, fraction=fraction
            ),
            settings,
            **draw,
        )
        for p in band_points(window, 8)
    ]


@examples(25)
@given(
    fraction=st.floats(0.0, 1.0),
    theta0=st.floats(50.0, 130.0),
    width_h=st.floats(0.3, 8.0),
    k=st.integers(0, 7),
)
def test_band_activity_is_a_distribution_over_the_window(sample, fraction, theta0, width_h, k):
    window, centroids, areas = sample
    point = band_points(window, 8)[k]
    a = band_activity(
        centroids, areas, window.inside, theta0, width_h * window.h, point, fraction=fraction
    )
    assert a.shape == areas.shape and np.all(a >= 0.0)
    assert np.sum(a[window.inside]) == pytest.approx(1.0, rel=1e-12)


def test_without_the_band_the_activity_is_uniform_per_area(sample):
    window, centroids, areas = sample
    a = band_activity(centroids, areas, window.inside, 60.0, window.h, (0.5, 1.0), fraction=0.0)
    per_area = a / areas
    assert np.ptp(per_area) <= 1e-12 * per_area.max()


def test_noise_free_centre_does_not_depend_on_the_band_fraction(sample):
    full = pooled_fit(_runs(sample, 58.47, 1.0), SETTINGS)
    diluted = pooled_fit(_runs(sample, 58.47, 1.0, fraction=0.3), SETTINGS)
    assert diluted.theta_sh_deg == pytest.approx(full.theta_sh_deg, abs=1e-6)
    assert mean_width_deg(diluted) == pytest.approx(mean_width_deg(full), abs=1e-6)


def test_pooled_fit_is_the_rows_statistic(sample):
    runs = _runs(sample, 60.0, 1.0, n_windows=2)
    row = two_gaussian_theta_sh(runs, [1.0, 2.0], SETTINGS.for_window())
    assert pooled_fit(runs, SETTINGS).theta_sh_deg == row


@pytest.mark.parametrize("theta0", [55.0, 60.0, 65.0])
def test_a_band_far_narrower_than_the_inner_radius_comes_back(sample, theta0):
    # w = 0.25 h against r_min = 8 h: peak widths ~ w / r <= 1.8 deg, inside the fit's bounds
    settings = dataclasses.replace(SETTINGS, s_r_min_h=8.0)
    fit = pooled_fit(_runs(sample, theta0, 0.25, settings), settings)
    assert abs(fit.theta_sh_deg - theta0) <= 0.625


def test_poisson_windows_hold_the_drawn_events_and_need_a_generator(sample):
    window, centroids, areas = sample
    a = band_activity(centroids, areas, window.inside, 60.0, window.h, (0.5, 1.0), fraction=0.3)
    run = synthetic_run(
        window,
        areas,
        a,
        SETTINGS,
        n_windows=2,
        events=5000,
        rng=np.random.default_rng(1),
    )
    assert sorted(run.s_profiles) == [1.0, 2.0]
    assert all(0 < run.s_counts[c] <= 5000 for c in (1.0, 2.0))
    with pytest.raises(ValueError, match="rng"):
        synthetic_run(window, areas, a, SETTINGS, events=10)
    with pytest.raises(ValueError, match="n_windows must be an integer >= 1"):
        synthetic_run(window, areas, a, SETTINGS, n_windows=0)
    with pytest.raises(ValueError, match="finite and non-negative"):
        synthetic_run(window, areas, np.full_like(a, np.nan), SETTINGS)
    with pytest.raises(ValueError, match="positive somewhere inside"):
        synthetic_run(window, areas, np.zeros_like(a), SETTINGS)


def test_band_points_span_the_middle_half_of_the_window(sample):
    window = sample[0]
    x0, y0, x1, y1 = window.bounds
    points = np.array(band_points(window, 8))
    assert np.allclose(points[:, 0], 0.5 * (x0 + x1))
    assert np.allclose(points[:, 1] + points[::-1, 1], y0 + y1)
    assert points[:, 1].min() >= y0 + 0.25 * (y1 - y0)
    assert points[:, 1].max() <= y1 - 0.25 * (y1 - y0)
    assert np.allclose(np.diff(points[:, 1]), (y1 - y0) / 16)
    with pytest.raises(ValueError, match="n_runs must be an integer >= 1"):
        band_points(window, 0)


def test_invalid_synthetic_bands_are_clear_errors(sample):
    window, centroids, areas = sample
    with pytest.raises(ValueError, match="fraction must lie in"):
        band_activity(centroids, areas, window.inside, 60.0, window.h, (0.5, 1.0), fraction=1.5)
    with pytest.raises(ValueError, match="width"):
        band_activity(centroids, areas, window.inside, 60.0, -1.0, (0.5, 1.0))
    with pytest.raises(ValueError, match="does not cross the window"):
        band_activity(centroids, areas, window.inside, 0.0, 1e-4, (0.5, 50.0))


def test_sample_window_names_a_bad_size(sample):
    _, centroids, _ = sample
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        sample_window(centroids, (1.0, 2.0), 0, SETTINGS)
