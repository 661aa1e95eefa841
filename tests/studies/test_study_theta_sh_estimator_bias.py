"""The theta_sh estimator-bias study (``studies/theta_sh_estimator_bias/run.py``) and the shared
runner's ledger helpers, on the committed ledgers and synthetic bands."""

from __future__ import annotations

import pytest

from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.shared.runner import STUDY as STUDIES  # the committed studies of the checkout
from studies.shared.runner import entry_backend, interpolate_match, row_entries
from studies.theta_sh_estimator_bias.run import bias_grid, main, reading

from synthetic_runs import biaxial_window_sample

N = 32
SETTINGS = AnalysisSettings()


@pytest.fixture(scope="module")
def sample():
    return biaxial_window_sample(N, 3, SETTINGS)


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
    from mcepm.validation.suite.ledger import RunLedger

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
    rows = STUDIES / "biaxial_rows_n80" / "ledger_rows_n80"
    case = row_entries(rows, SETTINGS, None)
    assert case and all(
        (e.case["phi_deg"], e.case["pressure"], e.case["dilatancy"]) == (65.0, 8.0, 0.0)
        for e in case
    )
