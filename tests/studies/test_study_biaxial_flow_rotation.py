"""The flow rotation in biaxial bands (studies.biaxial_flow_rotation.run).

Exact: a flow field rotated by a known angle comes back as ``psi`` (sign flipped for a mirrored
band, elements outside the window ignored); the criterion's branches at the plan's thresholds
(``theta_sh_misaligned``: psi = 0 is eq:thetaSH); the interval arithmetic. Estimator: a straight
synthetic band and its mirror image are told apart by the unsymmetrised band map.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mcepm.validation.observables.band_bias import band_activity, band_points
from mcepm.validation.observables.biaxial_analysis import band_angle, band_fit_settings
from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.biaxial_flow_rotation.run import (
    PRIMARY_ROWS,
    band_orientation,
    main,
    summary,
    verdict,
    window_flow_rotation,
)
from studies.shared.runner import mean_interval

from synthetic_runs import biaxial_window_sample

SETTINGS = AnalysisSettings()


@pytest.fixture(scope="module")
def sample():
    return biaxial_window_sample(32, 3, SETTINGS)


@pytest.mark.parametrize(("theta0", "mirrored"), [(60.0, False), (120.0, True)])
def test_a_band_and_its_mirror_are_told_apart(sample, theta0, mirrored):
    window, centroids, areas = sample
    point = band_points(window, 1)[0]
    strain = band_activity(centroids, areas, window.inside, theta0, window.h, point) / areas
    folded = band_angle(window, strain, areas, **band_fit_settings(SETTINGS))
    assert abs(folded - 60.0) < 0.625
    found, contrast = band_orientation(window, strain, areas, folded, SETTINGS)
    assert found is mirrored and contrast > 0.5


def _eigenstrain(angle_deg, n):
    two_w = np.radians(2.0 * angle_deg)
    # Voigt [e_xx, e_yy, 2 e_xy]: (e_xx - e_yy) / 2 = cos 2w, e_xy = sin 2w
    return np.tile([[np.cos(two_w)], [-np.cos(two_w)], [2.0 * np.sin(two_w)]], (1, n))


def test_a_known_rotation_comes_back_signed_by_the_orientation():
    rng = np.random.default_rng(1)
    n = 400
    inside = np.zeros(n, bool)
    inside[:300] = True
    strain = rng.uniform(0.0, 1.0, n)
    eigen = _eigenstrain(5.0, n)
    eigen[:, 300:] = _eigenstrain(30.0, 100)  # outside the window: must not count
    strain[300:] = 10.0  # the most strained elements of the sample, but outside
    assert window_flow_rotation(eigen, strain, inside, False, 0.1) == pytest.approx(5.0)
    assert window_flow_rotation(eigen, strain, inside, True, 0.1) == pytest.approx(-5.0)
    with pytest.raises(ValueError, match="eigenstrain must have shape"):
        window_flow_rotation(eigen[:, :10], strain, inside, False, 0.1)


def test_the_criterion_at_the_plans_thresholds():
    aligned = verdict(0.0, PRIMARY_ROWS)
    assert aligned["theta_H1_deg"] == pytest.approx(58.473, abs=1e-3)  # eq:thetaSH
    assert aligned["verdict"] == "the account holds in the biaxial sample"
    # the plan's thresholds: band holds up to psi = 2.77, activity up to 4.88
    assert verdict(2.7, PRIMARY_ROWS)["holds"] == {"activity": True, "band": True}
    assert verdict(2.9, PRIMARY_ROWS)["verdict"] == "fails for the band"
    assert verdict(5.0, PRIMARY_ROWS)["verdict"] == "fails for the activity and fails for the band"
    assert verdict(-2.0, PRIMARY_ROWS)["verdict"] == "fails for the activity"


def test_mean_interval_and_summary_of_known_records():
    out = mean_interval([1.0, 2.0, 3.0])
    assert out["mean"] == 2.0 and out["se"] == pytest.approx(1.0 / np.sqrt(3.0))
    assert out["low"] == pytest.approx(2.0 - 1.6448536269514722 / np.sqrt(3.0))
    assert mean_interval([1.0])["mean"] is None
    records = [
        {
            "psi_deg": psi,
            "theta_band_deg": 58.0,
            "theta_outer_deg": 58.0 + 0.5 * psi,
            "theta_h1_run_deg": 58.5,
            "mirrored": psi > 1.0,
            "contrast": 0.5,
        }
        for psi in (0.0, 1.0, 2.0, 3.0)
    ]
    records.append({**records[0], "psi_deg": None, "mirrored": None, "contrast": None})
    block = summary(records, PRIMARY_ROWS)
    assert block["n_runs"] == 5 and block["n_without_band"] == 1
    assert block["psi"]["mean"] == pytest.approx(1.5)
    extra = block["not_in_criterion"]
    assert extra["pearson_psi_vs_outer_minus_band"] == pytest.approx(1.0)
    assert extra["band_minus_h1_run"]["mean"] == pytest.approx(-0.5)
    assert extra["mirrored_runs"] == 2


def test_main_names_a_missing_folder_or_run_file(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path / "missing")])
    assert "--runs" in capsys.readouterr().err
    studies = Path(__file__).resolve().parents[2] / "studies"
    with pytest.raises(SystemExit):
        main(
            [
                "--runs",
                str(tmp_path),
                "--ledger",
                str(studies / "activity_turning" / "ledger"),
                "--activity-scale",
                str(studies / "activity_scale" / "result.json"),
            ]
        )
    assert "no run file" in capsys.readouterr().err
