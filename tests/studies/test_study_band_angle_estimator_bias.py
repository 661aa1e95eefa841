"""The final-band estimator and the per-run estimator check (mcepm.validation.observables.
biaxial_analysis.band_fit and the study runner studies.band_angle_estimator_bias.run).

Exact properties: ``band_angle`` is ``band_fit``'s centre, as the analysis records it; a cell's
paired difference is the mean of its positions' differences. The estimator property asserted is
the continuum limit, as for theta_sh (tests/test_validation_band_bias.py): a band much narrower
than the annulus' inner radius comes back from both estimators within a quarter of the 2.5 deg
bins.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import studies.band_angle_estimator_bias.run as study
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.band_bias import band_activity, band_points
from mcepm.validation.observables.biaxial_analysis import (
    band_angle,
    band_fit_settings,
)
from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.band_angle_estimator_bias.run import (
    MIN_POSITIONS,
    band_fit_of,
    estimator_cell,
    main,
    reading,
    run_study,
)
from studies.shared.runner import STUDY as STUDIES  # the committed studies of the checkout
from studies.shared.runner import real_run_files, row_entries

from synthetic_runs import biaxial_window_sample

N = 32
SETTINGS = AnalysisSettings()


@pytest.fixture(scope="module")
def sample():
    return biaxial_window_sample(N, 3, SETTINGS)


def _strain(sample, theta0, width_h):
    window, centroids, areas = sample
    point = band_points(window, 1)[0]
    activity = band_activity(centroids, areas, window.inside, theta0, width_h * window.h, point)
    return activity / areas


def test_band_angle_is_the_band_fits_centre(sample):
    window, _, areas = sample
    strain = _strain(sample, 61.0, 1.0)
    angle = band_angle(window, strain, areas, **band_fit_settings(SETTINGS))
    assert angle == band_fit_of(window, strain, areas, SETTINGS).theta_sh_deg
    assert abs(angle - 61.0) < 0.625


def test_band_angle_is_none_where_no_peaks_fit_and_raises_on_a_bad_field(sample):
    window, _, areas = sample
    flat = np.ones_like(areas)  # no structure: the high-passed field is zero
    assert band_angle(window, flat, areas, **band_fit_settings(SETTINGS)) is None
    with pytest.raises(FitFailedError):
        band_fit_of(window, flat, areas, SETTINGS)
    with pytest.raises(ValueError):  # a field of the wrong length is an error, not "no band"
        band_angle(window, flat[:-1], areas, **band_fit_settings(SETTINGS))


@pytest.mark.parametrize("theta0", [55.0, 60.0, 65.0])
def test_a_narrow_band_comes_back_from_both_estimators(sample, theta0):
    window, centroids, areas = sample
    cell = estimator_cell(window, centroids, areas, SETTINGS, theta0, 0.5)
    assert cell["failed_s"] == cell["failed_band"] == 0
    assert abs(cell["b_s_deg"]) < 0.625
    assert abs(cell["b_band_deg"]) < 0.625
    # the same band seen through the same annulus: the high-pass at W/4 does not widen a narrow
    # band's peaks (measured: 2.21 and 2.20 deg at N = 80)
    assert cell["sigma_band_deg"] == pytest.approx(cell["sigma_s_deg"], rel=0.1)


def test_a_cells_paired_difference_is_the_mean_of_its_positions(sample):
    window, centroids, areas = sample
    cell = estimator_cell(window, centroids, areas, SETTINGS, 58.47, 1.0, n_positions=5)
    assert len(cell["theta_s_deg"]) == len(cell["theta_band_deg"]) == 5
    pairs = [a - b for a, b in zip(cell["theta_s_deg"], cell["theta_band_deg"], strict=True)]
    assert cell["d_deg"] == pytest.approx(np.mean(pairs), abs=1e-12)
    assert cell["b_s_deg"] == pytest.approx(np.mean(cell["theta_s_deg"]) - 58.47, abs=1e-12)


def test_failed_positions_are_counted_and_left_out(sample, monkeypatch):
    window, centroids, areas = sample
    calls = {"n": 0}
    real_fit = study.band_fit_of

    def every_other_fails(*args):
        calls["n"] += 1
        if calls["n"] % 2:
            raise FitFailedError("made to fail")
        return real_fit(*args)

    monkeypatch.setattr(study, "band_fit_of", every_other_fails)
    cell = estimator_cell(window, centroids, areas, SETTINGS, 58.47, 1.0, n_positions=8)
    assert cell["failed_band"] == 4 and cell["failed_s"] == 0
    kept = [k for k, t in enumerate(cell["theta_band_deg"]) if t is not None]
    assert kept == [1, 3, 5, 7]
    pairs = [cell["theta_s_deg"][k] - cell["theta_band_deg"][k] for k in kept]
    assert cell["d_deg"] == pytest.approx(np.mean(pairs), abs=1e-12)
    assert cell["b_band_deg"] == pytest.approx(
        np.mean([cell["theta_band_deg"][k] for k in kept]) - 58.47, abs=1e-12
    )


def test_a_cell_of_too_few_positions_has_no_values(sample):
    window, centroids, areas = sample
    cell = estimator_cell(
        window, centroids, areas, SETTINGS, 58.47, 1.0, n_positions=MIN_POSITIONS - 1
    )
    assert all(v is not None for v in cell["theta_s_deg"] + cell["theta_band_deg"])
    assert all(
        cell[k] is None for k in ("b_s_deg", "b_band_deg", "d_deg", "sigma_s_deg", "sigma_band_deg")
    )


def test_the_match_is_at_the_theory_angle_and_skips_empty_cells():
    grid = [
        {"theta0_deg": 58.47, "width_h": 1.0, "sigma": 4.0, "bias": 0.0},
        {"theta0_deg": 58.47, "width_h": 2.0, "sigma": None, "bias": None},
        {"theta0_deg": 58.47, "width_h": 3.0, "sigma": 8.0, "bias": 1.0},
        {"theta0_deg": 60.0, "width_h": 2.0, "sigma": 6.0, "bias": 9.0},
    ]
    match = study._match(grid, "sigma", "bias", 6.0)
    assert match == {"width_h": 2.0, "bias_deg": 0.5, "inside_grid": True}
    with pytest.raises(FitFailedError):
        study._match(grid[1:], "sigma", "bias", 6.0)


def test_reading_follows_the_plan():
    assert reading(0.299) == "negligible"
    assert reading(-0.299) == "negligible"
    assert reading(0.3) == "not negligible"
    assert reading(-1.0) == "not negligible"


def test_run_files_are_checked_before_anything_is_computed(tmp_path):
    import h5py

    entries = row_entries(STUDIES / "biaxial_theta_sh" / "ledger_n80_exact", SETTINGS, None)
    with pytest.raises(ValueError, match="no run file"):
        real_run_files(entries[:1], tmp_path)
    path = tmp_path / f"{entries[0].run}.h5"
    path.write_bytes(b"not hdf5")
    with pytest.raises(ValueError, match="not a run file"):
        real_run_files(entries[:1], tmp_path)
    path.unlink()
    with h5py.File(path, "w") as handle:
        handle.attrs["parameters"] = json.dumps(entries[1].parameters)
        handle.attrs["status"] = "complete"
    with pytest.raises(ValueError, match="other parameters"):
        real_run_files(entries[:1], tmp_path)
    with h5py.File(path, "w") as handle:
        handle.attrs["parameters"] = json.dumps(entries[0].parameters)
        handle.attrs["status"] = "checkpoint"
    with pytest.raises(ValueError, match="not a complete run"):
        real_run_files(entries[:1], tmp_path)


def test_the_study_needs_the_plans_runs(tmp_path):
    ledger = STUDIES / "biaxial_theta_sh" / "ledger_n80_exact"
    partial = tmp_path / "ledger"
    partial.mkdir()
    for entry in sorted(ledger.glob("*.json"))[:3]:
        shutil.copy(entry, partial / entry.name)
    with pytest.raises(ValueError, match="seeds"):
        run_study(partial, tmp_path)


def test_study_runner_names_a_missing_folder(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["--runs", str(tmp_path / "none")])
    assert stop.value.code == 2
    assert "--runs" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path), "--ledger", str(tmp_path / "none")])
    assert "--ledger" in capsys.readouterr().err
