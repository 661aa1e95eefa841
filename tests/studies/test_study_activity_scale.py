"""The activity-angle-by-distance reader (studies.activity_scale.run).

Exact: the three annuli are the plan's radii; the corrected statistic is the paired mean less
``d*``; each reading branch at given numbers; the per-run record pairs what it is asked to pair.
Estimator: the continuum limit, as in tests/test_validation_band_bias.py: a band much narrower
than every annulus' inner radius comes back on each annulus within a quarter of the 2.5 deg bins
(from expected activity maps and from a synthetic cell alike).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mcepm.validation.observables.activity import LedgerGeometry
from mcepm.validation.observables.band_bias import band_activity, band_points
from mcepm.validation.observables.biaxial_analysis import window_structure_map
from mcepm.validation.observables.run_analysis import AnalysisSettings, map_crop
from studies.activity_scale.run import (
    ANNULI,
    MIN_POSITIONS,
    annulus_settings,
    expected_angles,
    main,
    paired,
    reading,
    run_angles,
    shifted,
    synthetic_cell,
)
from studies.shared.activity_pairs import paired_difference
from studies.shared.runner import (
    PRIMARY_SEEDS,
    REPRODUCE_DEG,
    SECONDARY_SEEDS,
    case_entries,
    check_reproduced,
)
from studies.shared.runner import STUDY as STUDIES  # the committed studies of the checkout

from synthetic_runs import biaxial_window_sample

SETTINGS = AnalysisSettings()
QUARTER_BIN_DEG = 0.625
TURNING = STUDIES / "activity_turning"


@pytest.fixture(scope="module")
def sample():
    # N = 40: the window's shorter side is 32 h, so the inner annulus is 3-8 h, the outer 8-16 h
    return biaxial_window_sample(40, 3, SETTINGS)


def test_the_annuli_split_the_whole_at_a_quarter_of_the_window(sample):
    window = sample[0]
    h, side = window.h, min(window.size)
    expected = {
        "inner": (3.0 * h, 0.25 * side),
        "outer": (0.25 * side, 0.5 * side),
        "whole": (3.0 * h, 0.5 * side),
    }
    for annulus, (low, high) in expected.items():
        settings = annulus_settings(SETTINGS, annulus, h, side).for_window()
        assert settings.s_r_min_h * h == pytest.approx(low, rel=1e-12), annulus
        assert settings.s_r_max_l * side == pytest.approx(high, rel=1e-12), annulus
    with pytest.raises(ValueError, match="annulus must be one of"):
        annulus_settings(SETTINGS, "middle", h, side)
    with pytest.raises(ValueError, match="too small to split"):  # L_w / 4 = 2 h < 3 h
        annulus_settings(SETTINGS, "inner", 1.0, 8.0)


@dataclasses.dataclass(frozen=True)
class _MapRun:
    s_maps: dict
    geometry: LedgerGeometry
    beta_deg: float = 0.0


def test_a_narrow_band_comes_back_on_every_annulus_of_a_runs_maps(sample):
    window, centroids, areas = sample
    theta0 = 58.47
    activity = band_activity(
        centroids, areas, window.inside, theta0, 0.25 * window.h, band_points(window, 1)[0]
    )
    crop = map_crop(SETTINGS.for_window(), window.size)
    corr = window_structure_map(window, activity, areas, crop)
    geometry = LedgerGeometry(box=window.size, n=40, beta_deg=0.0, spacing=window.h)
    run = _MapRun({2.0: corr, 2.5: corr}, geometry)
    angles = run_angles(run, SETTINGS, [2.0, 2.5])
    assert set(angles) == set(ANNULI)
    for annulus in ANNULI:
        assert abs(angles[annulus]["theta_deg"] - theta0) < QUARTER_BIN_DEG, annulus
        assert angles[annulus]["sigma_deg"] > 0
    # the same band seen on shorter distances is wider in angle
    assert angles["inner"]["sigma_deg"] > angles["outer"]["sigma_deg"]
    missing = run_angles(run, SETTINGS, [1.2])
    assert all(missing[a] == {"theta_deg": None, "sigma_deg": None} for a in ANNULI)


def test_a_synthetic_cell_of_a_narrow_band(sample):
    window, centroids, areas = sample
    cell = synthetic_cell(window, centroids, areas, SETTINGS, 0.5, n_positions=5)
    assert cell["failed"] == dict.fromkeys(ANNULI, 0)
    for annulus in ANNULI:
        assert len(cell["theta_deg"][annulus]) == 5
        assert abs(cell["b_deg"][annulus]) < QUARTER_BIN_DEG, annulus
    pairs = [
        a - b for a, b in zip(cell["theta_deg"]["inner"], cell["theta_deg"]["outer"], strict=True)
    ]
    assert cell["d_deg"] == pytest.approx(np.mean(pairs), abs=1e-12)
    assert cell["sigma_whole_deg"] > 0
    few = synthetic_cell(window, centroids, areas, SETTINGS, 0.5, n_positions=MIN_POSITIONS - 1)
    assert few["d_deg"] is None and few["sigma_whole_deg"] is None


def test_the_corrected_statistic_and_every_reading():
    result = {"D": 1.0, "low": 0.4, "high": 1.6}
    assert shifted(result, 0.25) == pytest.approx({"D_c": 0.75, "low_c": 0.15, "high_c": 1.35})
    assert shifted({"D": None, "low": None, "high": None}, 0.25)["D_c"] is None
    assert reading({"low_c": 0.15, "high_c": 1.35}) == "short distances steeper"
    assert reading({"low_c": -1.35, "high_c": -0.15}) == "long distances steeper"
    assert reading({"low_c": -0.9, "high_c": 0.9}).endswith("scale-independent within 1 deg")
    assert reading({"low_c": -1.2, "high_c": 0.9}).endswith("; not resolved")
    assert reading({"low_c": None, "high_c": None}) == "not done"


def _record(inner, outer, band, early=(None, None)):
    def angles(a, b):
        return {
            "inner": {"theta_deg": a, "sigma_deg": 5.0},
            "outer": {"theta_deg": b, "sigma_deg": 4.0},
            "whole": {"theta_deg": None if a is None else 0.5 * (a + b), "sigma_deg": 4.5},
        }

    return {"theta_band_deg": band, "late": angles(inner, outer), "early": angles(*early)}


def test_paired_pairs_annuli_or_the_band():
    records = [_record(60.0 + k, 59.0, 58.0 + 0.1 * k, early=(61.0, 60.0)) for k in range(6)]
    records.append(_record(None, 59.0, 58.0))
    split = paired(records, "late", "inner", "outer")
    assert split == paired_difference([(60.0 + k, 59.0) for k in range(6)] + [(None, 59.0)])
    assert split["n"] == 6 and split["n_left_out"] == 1
    to_band = paired(records, "late", "outer", "band")
    # the run without an inner fit still pairs its outer angle with its band
    to_band_values = [59.0 - 58.0 - 0.1 * k for k in range(6)] + [1.0]
    assert to_band["n"] == 7 and to_band["D"] == pytest.approx(np.mean(to_band_values))
    assert paired(records, "early", "inner", "outer")["D"] == pytest.approx(1.0)


def test_the_reproduction_check_names_the_run():
    check_reproduced("run-a.h5", 60.0, [60.0 + 0.5 * REPRODUCE_DEG, 60.0])
    check_reproduced("run-a.h5", None, [None])
    with pytest.raises(ValueError, match="run-a.h5"):
        check_reproduced("run-a.h5", 60.0, [60.0 + 2.0 * REPRODUCE_DEG])
    with pytest.raises(ValueError, match="run-a.h5"):
        check_reproduced("run-a.h5", None, [60.0])


def test_the_plans_runs_are_the_committed_ledgers():
    primary = case_entries(TURNING / "ledger", SETTINGS, PRIMARY_SEEDS)
    assert [int(e.parameters["seed"]) for e in primary] == list(PRIMARY_SEEDS)
    secondary = STUDIES / "biaxial_theta_sh" / "ledger_n80_exact"
    assert len(case_entries(secondary, SETTINGS, SECONDARY_SEEDS)) == 8
    with pytest.raises(ValueError, match="the plan's are 300-307"):
        case_entries(TURNING / "ledger", SETTINGS, SECONDARY_SEEDS)
    expected = expected_angles(TURNING / "result.json")
    assert set(expected) == {e.run for e in primary}


def test_bad_inputs_are_named(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"runs": [{"run": "x"}]}))
    with pytest.raises(ValueError, match="--expected"):
        expected_angles(bad)
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path / "missing")])
    error = capsys.readouterr().err
    assert "--runs" in error and "is not a folder" in error
    with pytest.raises(SystemExit):
        # no run files for the ledger's runs
        main(
            [
                "--runs",
                str(tmp_path),
                "--ledger",
                str(TURNING / "ledger"),
                "--expected",
                str(TURNING / "result.json"),
            ]
        )
    assert "no run file" in capsys.readouterr().err


def test_the_committed_result_is_the_plans():
    """The committed result holds the plan's fixed choices and its reading follows from its
    numbers (the reading itself needs the run files, which are not in the repository)."""
    result = json.loads((STUDIES / "activity_scale" / "result.json").read_text())
    assert result["split_frac"] == 0.25 and result["primary"]["n_runs"] == len(PRIMARY_SEEDS)
    assert [g["width_h"] for g in result["grid"]] == [0.5, 1.0, 2.0, 3.0, 4.0, 6.0]
    assert result["primary"]["reading"] == reading(result["primary"]["R_c"])
