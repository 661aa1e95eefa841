"""The final-band estimator and the per-run estimator check (mcepm.validation.observables.
biaxial_analysis.band_fit and the study runner mcepm.validation.band_angle_bias).

Exact properties: ``band_angle`` is ``band_fit``'s centre, as the analysis records it; a cell's
paired difference is the mean of its positions' differences. The estimator property asserted is
the continuum limit, as for theta_sh (tests/test_validation_band_bias.py): a band much narrower
than the annulus' inner radius comes back from both estimators within a quarter of the 2.5 deg
bins.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcepm.sim.model import build_mesh
from mcepm.sim.parameters import RunParameters
from mcepm.validation.band_angle_bias import (
    MIN_POSITIONS,
    band_fit_of,
    estimator_cell,
    main,
    real_widths,
    reading,
)
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.band_bias import band_activity, band_points
from mcepm.validation.observables.biaxial_analysis import band_angle, sample_window
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.theta_sh_bias import row_entries

N = 32
SETTINGS = AnalysisSettings()
#: the committed ledgers of the checkout (not package data: an installed mcepm has none)
STUDIES = Path(__file__).resolve().parents[1] / "validation" / "studies"


@pytest.fixture(scope="module")
def sample():
    parameters = RunParameters.from_dict({"mesh": {"n": N, "geometry": "biaxial"}, "seed": 3})
    mesh = build_mesh(parameters)
    centroids, areas = mesh.centroids(), mesh.areas()
    window = sample_window(centroids, (mesh.lx, mesh.ly), N, SETTINGS)
    return window, centroids, areas


def _strain(sample, theta0, width_h):
    window, centroids, areas = sample
    point = band_points(window, 1)[0]
    activity = band_activity(centroids, areas, window.inside, theta0, width_h * window.h, point)
    return activity / areas


def test_band_angle_is_the_band_fits_centre(sample):
    window, _, areas = sample
    strain = _strain(sample, 61.0, 1.0)
    settings = SETTINGS.for_window()
    angle = band_angle(
        window,
        strain,
        areas,
        r_min_h=settings.s_r_min_h,
        r_max_frac=settings.s_r_max_l,
        bins=settings.s_bins,
    )
    assert angle == band_fit_of(window, strain, areas, SETTINGS).theta_sh_deg


def test_band_angle_is_none_where_no_peaks_fit(sample):
    window, centroids, areas = sample
    flat = np.ones_like(areas)  # no structure: the high-passed field is zero
    settings = SETTINGS.for_window()
    assert (
        band_angle(
            window,
            flat,
            areas,
            r_min_h=settings.s_r_min_h,
            r_max_frac=settings.s_r_max_l,
            bins=settings.s_bins,
        )
        is None
    )
    with pytest.raises((FitFailedError, ValueError)):
        band_fit_of(window, flat, areas, SETTINGS)


@pytest.mark.parametrize("theta0", [55.0, 60.0, 65.0])
def test_a_narrow_band_comes_back_from_both_estimators(sample, theta0):
    window, centroids, areas = sample
    cell = estimator_cell(window, centroids, areas, SETTINGS, theta0, 0.5)
    assert cell["b_s_deg"] is not None and cell["b_band_deg"] is not None
    assert abs(cell["b_s_deg"]) < 0.625
    assert abs(cell["b_band_deg"]) < 0.625
    assert 0.0 < cell["sigma_band_deg"] < 22.5


def test_a_cells_paired_difference_is_the_mean_of_its_positions(sample):
    window, centroids, areas = sample
    cell = estimator_cell(window, centroids, areas, SETTINGS, 58.47, 1.0, n_runs=5)
    assert len(cell["theta_s_deg"]) == len(cell["theta_band_deg"]) == 5
    pairs = [a - b for a, b in zip(cell["theta_s_deg"], cell["theta_band_deg"])]
    assert cell["d_deg"] == pytest.approx(np.mean(pairs), abs=1e-12)
    assert cell["b_s_deg"] - cell["b_band_deg"] == pytest.approx(cell["d_deg"], abs=1e-12)


def test_a_cell_of_too_few_positions_has_no_values(sample):
    window, centroids, areas = sample
    cell = estimator_cell(window, centroids, areas, SETTINGS, 58.47, 1.0, n_runs=MIN_POSITIONS - 1)
    assert all(v is not None for v in cell["theta_s_deg"])
    assert cell["b_s_deg"] is None and cell["b_band_deg"] is None and cell["d_deg"] is None


def test_reading_follows_the_plan():
    assert reading(0.299) == "negligible"
    assert reading(-0.299) == "negligible"
    assert reading(0.3) == "not negligible"
    assert reading(-1.0) == "not negligible"


def test_real_widths_name_a_missing_run_file(tmp_path):
    entries = row_entries(STUDIES / "biaxial_theta_sh" / "ledger_n80_exact", SETTINGS, None)
    with pytest.raises(ValueError, match="no run file"):
        real_widths(entries[:1], tmp_path, SETTINGS)


def test_study_runner_names_a_missing_folder(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--runs", str(tmp_path / "none")])
    assert stop.value.code == 2
    assert "--runs" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path), "--ledger", str(tmp_path / "none")])
    assert "--ledger" in capsys.readouterr().err
