"""Activity correlations across strain windows (studies.activity_cross_time.run).

Exact: the cross map of a window with an identical copy of itself is its S map; a missing or
empty window leaves its lag out; every reading branch. Estimator: a narrow straight band seen in
two windows, and the same band shifted sideways by 0.5 and 1 h between them, both come back at
the band's direction within a quarter of the 2.5 deg bins (a sideways shift splits the cross peak
symmetrically about the band; it does not tilt it; shifts of a few h leave no fit at the inner
radius 3 h).
"""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.validation.observables.band_bias import band_activity, band_points
from mcepm.validation.observables.biaxial_analysis import window_structure_map
from mcepm.validation.observables.run_analysis import AnalysisSettings, map_crop
from studies.activity_cross_time.run import (
    AMENDED_PAIRS,
    cross_maps,
    main,
    map_angle,
    reading,
    summary,
)

from synthetic_runs import biaxial_window_sample

SETTINGS = AnalysisSettings()
THETA0 = 58.47


@pytest.fixture(scope="module")
def sample():
    return biaxial_window_sample(40, 3, SETTINGS)


def _band(sample, shift_h=0.0):
    window, centroids, areas = sample
    x, y = band_points(window, 1)[0]
    normal = np.radians(THETA0 + 90.0)
    point = (x + shift_h * window.h * np.cos(normal), y + shift_h * window.h * np.sin(normal))
    return band_activity(centroids, areas, window.inside, THETA0, 0.25 * window.h, point)


def test_a_window_against_its_copy_is_its_s_map(sample):
    window, _, areas = sample
    crop = map_crop(SETTINGS.for_window(), window.size)
    activity = _band(sample)
    maps = cross_maps(window, {2.0: activity, 2.5: activity, 3.0: activity}, areas, crop)
    s_map = window_structure_map(window, activity, areas, crop)
    for lag in (0.5, 1.0):
        assert np.allclose(
            maps[lag].values, s_map.values, rtol=0, atol=1e-12 * np.abs(s_map.values).max()
        )
    theta, sigma = map_angle(maps[0.5], window, SETTINGS)
    assert abs(theta - THETA0) < 0.625 and sigma > 0


def test_a_sideways_shift_does_not_tilt_the_cross_angle(sample):
    window, _, areas = sample
    crop = map_crop(SETTINGS.for_window(), window.size)
    activities = {2.0: _band(sample), 2.5: _band(sample, 0.5), 3.0: _band(sample, 1.0)}
    maps = cross_maps(window, activities, areas, crop)
    for lag in (0.5, 1.0):
        theta, _ = map_angle(maps[lag], window, SETTINGS)
        assert abs(theta - THETA0) < 0.625, lag


def test_a_missing_or_empty_window_leaves_its_lag_out(sample):
    window, _, areas = sample
    crop = map_crop(SETTINGS.for_window(), window.size)
    activity = _band(sample)
    assert set(cross_maps(window, {2.0: activity, 3.0: activity}, areas, crop)) == {1.0}
    empty = np.zeros_like(activity)
    maps = cross_maps(window, {2.0: activity, 2.5: empty, 3.0: activity}, areas, crop)
    assert set(maps) == {1.0}


def test_the_amendment_keeps_lag_half_without_the_last_window(sample):
    """Most real runs end before the 3.0 eps_y window: the plan's lag 0.5 needs it, the
    amendment's (the (2.0, 2.5) pair alone) does not, and equals that pair's map."""
    window, _, areas = sample
    crop = map_crop(SETTINGS.for_window(), window.size)
    activities = {2.0: _band(sample), 2.5: _band(sample, 0.5)}
    assert cross_maps(window, activities, areas, crop) == {}
    maps = cross_maps(window, activities, areas, crop, AMENDED_PAIRS)
    assert set(maps) == {0.5}
    both = {**activities, 3.0: _band(sample, 1.0)}
    plan = cross_maps(window, both, areas, crop)[0.5]
    amended = cross_maps(window, both, areas, crop, AMENDED_PAIRS)[0.5]
    assert np.array_equal(amended.values, maps[0.5].values)
    assert not np.allclose(amended.values, plan.values)


def test_every_reading_and_the_summary_of_known_records():
    assert reading({"low": 0.1, "high": 1.0}).startswith("cross-window correlations shallower")
    assert reading({"low": -1.0, "high": -0.1}) == "cross-window correlations steeper"
    assert reading({"low": -0.1, "high": 0.1}) == "not resolved"
    assert reading({"low": None, "high": None}) == "not done"
    records = [
        {
            "theta_s_deg": 60.0 + 0.2 * k,
            "theta_f_deg": 58.0,
            "lags": {"0.5": {"theta_x_deg": 59.0}, "1.0": {"theta_x_deg": None}},
        }
        for k in range(6)
    ]
    block = summary(records)
    assert block["D_x"]["D"] == pytest.approx(1.5) and block["D_x"]["n"] == 6
    assert block["reading"].startswith("cross-window correlations shallower")
    extra = block["not_in_criterion"]
    assert extra["x_lag05_minus_F"]["D"] == pytest.approx(1.0)
    assert extra["S_minus_x_lag1"]["reading"] == "not done"


def test_main_names_a_missing_folder(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path / "missing")])
    assert "--runs" in capsys.readouterr().err


def test_main_refuses_an_unknown_pair_set(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path), "--pairs", "lag2"])
    assert "--pairs" in capsys.readouterr().err
