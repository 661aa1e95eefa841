"""The theta_sh estimator on synthetic bands in a biaxial window (mcepm.validation.observables.
band_bias and the study runner mcepm.validation.theta_sh_bias).

Exact properties: the synthetic activity is a distribution over the window for every band fraction
f, and without noise the fitted centre does not depend on f (the connected map scales by f^2);
the pooled fit is the row's own statistic. The one estimator property asserted is its continuum
limit: a band much narrower than the annulus' inner radius gives peaks of width ~ w / r well
inside the fit's bounds, and its direction comes back within a quarter of the 2.5 deg bins (the
tolerance of tests/test_validation_bands.py, for the same fit).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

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
from mcepm.validation.study_runs import entry_backend, interpolate_match, row_entries
from mcepm.validation.theta_sh_bias import bias_grid, main, reading
from strategies_validation import examples
from synthetic_runs import biaxial_window_sample

N = 32
SETTINGS = AnalysisSettings()
#: the committed ledgers of the checkout (not package data: an installed mcepm has none)
STUDIES = Path(__file__).resolve().parents[1] / "validation" / "studies"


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


def test_match_interpolates_linearly_and_flags_the_ends():
    widths, sigmas, biases = [1.0, 2.0, 4.0], [5.0, 9.0, 17.0], [0.0, 0.4, 1.2]
    w, b, inside = interpolate_match(widths, sigmas, biases, 13.0)
    assert (w, b, inside) == (pytest.approx(3.0), pytest.approx(0.8), True)
    assert interpolate_match(widths, sigmas, biases, 2.0) == (1.0, 0.0, False)
    assert interpolate_match(widths, sigmas, biases, 30.0) == (4.0, 1.2, False)
    with pytest.raises(ValueError, match="widths must increase"):
        interpolate_match([2.0, 1.0], [1.0, 2.0], [0.0, 0.0], 1.5)


def test_reading_follows_the_plan():
    assert reading(0.2, (59.05, 60.57), 58.47) == "negligible"
    assert reading(-0.2, (59.05, 60.57), 58.47) == "negligible"
    assert reading(1.0, (59.05, 60.57), 58.47).endswith("explains the gap")
    assert reading(0.4, (59.05, 60.57), 58.47).endswith("part of the gap")


def test_study_runner_names_a_missing_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--ledger", str(tmp_path / "nowhere")])
    assert stop.value.code == 2
    assert "--ledger" in capsys.readouterr().err


def test_study_runner_names_a_backend_the_ledger_lacks(capsys):
    ledger = STUDIES / "biaxial_backend_n48" / "ledger"
    with pytest.raises(SystemExit) as stop:
        main(["--ledger", str(ledger), "--backend", "continuum_far_field"])
    assert stop.value.code == 2
    error = capsys.readouterr().err
    assert "no entry for these analysis settings" in error
    assert "and backend 'continuum_far_field'" in error


def test_entry_backend_reads_the_runs_parameters():
    from mcepm.validation.ledger import RunLedger

    entries = RunLedger(STUDIES / "biaxial_backend_n48" / "ledger").entries()
    assert sorted({entry_backend(e) for e in entries}) == ["exact", "near_field"]
    assert sum(entry_backend(e) == "exact" for e in entries) == 16


def test_a_failed_fit_is_a_recorded_grid_cell(sample):
    # at N = 32 a band 8 h wide gives S(theta) peaks wider than the fit's 22.5 deg bound
    window, centroids, areas = sample
    grid = bias_grid(window, centroids, areas, SETTINGS, thetas_deg=(58.47,), widths_h=(0.5, 8.0))
    narrow, wide = grid
    assert narrow["estimate_deg"] is not None and "fit_failed" not in narrow
    assert narrow["bias_deg"] == pytest.approx(narrow["estimate_deg"] - 58.47, abs=1e-12)
    assert wide["estimate_deg"] is None and wide["bias_deg"] is None
    assert "peak width" in wide["fit_failed"]


def test_row_entries_are_the_rows_case_and_one_backend():
    ledger = STUDIES / "biaxial_backend_n48" / "ledger"
    with pytest.raises(ValueError, match="name one with --backend"):
        row_entries(ledger, SETTINGS, None)
    exact = row_entries(ledger, SETTINGS, "exact")
    assert len(exact) == 16 and {entry_backend(e) for e in exact} == {"exact"}
    # a ledger of several cases: only the phi = 65, p = 8 runs are the row's
    rows = STUDIES / "biaxial_theta_sh" / "ledger_rows_n80"
    case = row_entries(rows, SETTINGS, None)
    assert case and all(
        (e.case["phi_deg"], e.case["pressure"], e.case["dilatancy"]) == (65.0, 8.0, 0.0)
        for e in case
    )


def test_sample_window_names_a_bad_size(sample):
    _, centroids, _ = sample
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        sample_window(centroids, (1.0, 2.0), 0, SETTINGS)
