"""The S(theta) estimator on final plastic-strain fields (studies.band_field_estimators.run).

Exact: ``field_fit`` is the activity path of the S statistic fed the field as an activity; the
paired statistics obey ``theta_S - theta_band = D_same + D_est`` run by run; every reading branch.
Estimator: a narrow straight band comes back within a quarter of the 2.5 deg bins.
"""

from __future__ import annotations

import pytest

from mcepm.validation.observables.band_bias import (
    band_activity,
    band_points,
    pooled_fit,
    synthetic_run,
)
from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.band_field_estimators.run import field_fit, main, reading, summary
from studies.shared.runner import STUDY as STUDIES  # the committed studies of the checkout

from synthetic_runs import biaxial_window_sample

SETTINGS = AnalysisSettings()


@pytest.fixture(scope="module")
def sample():
    return biaxial_window_sample(32, 3, SETTINGS)


def test_the_field_goes_through_the_activity_path(sample):
    window, centroids, areas = sample
    activity = band_activity(
        centroids, areas, window.inside, 61.0, 0.5 * window.h, band_points(window, 1)[0]
    )
    fit = field_fit(window, activity / areas, areas, SETTINGS)
    direct = pooled_fit([synthetic_run(window, areas, activity, SETTINGS)], SETTINGS)
    assert fit.theta_sh_deg == pytest.approx(direct.theta_sh_deg, abs=1e-9)
    assert abs(fit.theta_sh_deg - 61.0) < 0.625


def test_a_flat_field_has_no_fit(sample):
    window, _, areas = sample
    assert field_fit(window, areas * 0.0 + 1.0, areas, SETTINGS) is None


def test_every_reading():
    assert reading({"low": 0.1, "high": 1.0}) == "the fields differ (activity steeper)"
    assert reading({"low": -1.0, "high": -0.1}) == "the fields differ (activity shallower)"
    assert reading({"low": -0.6, "high": 0.6}).startswith("the fields agree")
    assert reading({"low": -0.7, "high": 0.6}) == "not resolved"
    assert reading({"low": None, "high": None}) == "not done"


def test_the_paired_statistics_add_up():
    records = [
        {
            "theta_s_deg": 60.0 + 0.3 * k,
            "theta_f_deg": 59.0 + 0.1 * k,
            "theta_band_deg": 58.5,
            "sigma_f_deg": 8.0,
        }
        for k in range(7)
    ]
    block = summary(records)
    extra = block["not_in_criterion"]
    assert extra["S_minus_band"]["D"] == pytest.approx(
        block["D_same"]["D"] + extra["D_est"]["D"], abs=1e-12
    )
    assert block["reading"] == "the fields differ (activity steeper)"
    assert extra["mean_sigma_f_deg"] == 8.0
    failed = summary([{**r, "theta_f_deg": None, "sigma_f_deg": None} for r in records])
    assert (
        failed["reading"] == "not done" and failed["not_in_criterion"]["mean_sigma_f_deg"] is None
    )


def test_main_names_a_missing_folder_or_run_file(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path / "missing")])
    assert "--runs" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path), "--ledger", str(STUDIES / "activity_turning" / "ledger")])
    assert "no run file" in capsys.readouterr().err
