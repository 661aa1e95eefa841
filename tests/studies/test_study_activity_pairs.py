"""Per-run activity-correlation angle against the run's own band (studies.shared.activity_pairs).

Exact: the paired statistic on given numbers, its reading branches and the "not done" floor; a
synthetic run whose S windows are those of one narrow straight band at theta0 (whose direction the
estimator returns within 0.625 deg, tests/test_validation_band_bias.py) pairs theta0 with the band
angle it is given; the committed N = 48 ledger's runs are selected by case and backend.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from mcepm.sim.model import build_mesh
from mcepm.sim.parameters import RunParameters
from mcepm.validation.observables.band_bias import band_activity, band_points, synthetic_run
from mcepm.validation.observables.biaxial_analysis import sample_window
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.suite.ledger import RunLedger
from studies.shared.activity_pairs import (
    MIN_RUNS,
    main,
    paired_difference,
    run_pair,
    select_entries,
    turning_pair,
)
from studies.shared.runner import STUDY as STUDIES  # the committed studies of the checkout

SETTINGS = AnalysisSettings()
N48 = STUDIES / "biaxial_backend_n48" / "ledger"


def test_paired_difference_of_known_numbers():
    pairs = [(61.0, 60.0), (62.0, 60.0), (60.5, 60.0), (61.5, 60.0), (61.0, 59.0), (60.0, 59.0)]
    out = paired_difference(pairs + [(None, 60.0), (61.0, None)])
    d = np.array([1.0, 2.0, 0.5, 1.5, 2.0, 1.0])
    assert out["n"] == 6 and out["n_left_out"] == 2
    assert out["D"] == pytest.approx(d.mean(), abs=1e-12)
    assert out["se"] == pytest.approx(d.std(ddof=1) / np.sqrt(6), abs=1e-12)
    assert out["low"] == pytest.approx(out["D"] - 1.6448536269514722 * out["se"], abs=1e-9)
    assert out["reading"] == "confirmed"
    flipped = paired_difference([(b, a) for a, b in pairs])
    assert flipped["reading"] == "contradicted" and flipped["D"] == pytest.approx(-d.mean())
    mixed = paired_difference([(60.0 + x, 60.0) for x in (1, -1, 2, -2, 0.5, -0.5)])
    assert mixed["reading"] == "not resolved"


def test_fewer_than_the_floor_is_not_done():
    out = paired_difference([(61.0, 60.0)] * (MIN_RUNS - 1))
    assert out["reading"] == "not done" and out["D"] is None and out["n"] == MIN_RUNS - 1


@dataclasses.dataclass(frozen=True)
class _Run:
    s_profiles: dict
    s_counts: dict
    geometry: object
    band_angle_deg: float | None
    beta_deg: float = 0.0


@pytest.fixture(scope="module")
def band_run():
    parameters = RunParameters.from_dict({"mesh": {"n": 32, "geometry": "biaxial"}, "seed": 3})
    mesh = build_mesh(parameters)
    c, a = mesh.centroids(), mesh.areas()
    window = sample_window(c, (mesh.lx, mesh.ly), 32, SETTINGS)
    point = band_points(window, 1)[0]
    activity = band_activity(c, a, window.inside, 58.47, 0.25 * window.h, point)
    settings = dataclasses.replace(SETTINGS, s_r_min_h=8.0)
    run = synthetic_run(window, a, activity, settings, n_windows=2)
    late = dict(
        zip((2.0, 2.5), run.s_profiles.values(), strict=True)
    )  # the windows as late S windows
    return _Run(late, dict.fromkeys(late, 0), run.geometry, 57.0), settings


def test_run_pair_pairs_the_runs_own_s_angle_with_its_band(band_run):
    run, settings = band_run
    theta_s, theta_band = run_pair(run, settings)
    assert abs(theta_s - 58.47) <= 0.625 and theta_band == 57.0
    early = dataclasses.replace(run, s_profiles={1.0: run.s_profiles[2.0]})
    assert run_pair(early, settings)[0] is None
    assert run_pair(dataclasses.replace(run, band_angle_deg=None), settings)[1] is None


def test_select_entries_by_case_and_backend():
    entries = RunLedger(N48, SETTINGS).entries()
    exact = select_entries(entries, phi_deg=65.0, pressures=None, backend="exact")
    assert [int(e.parameters["seed"]) for e in exact] == list(range(308, 324))
    assert select_entries(entries, phi_deg=30.0, pressures=None, backend=None) == []
    assert select_entries(entries, phi_deg=65.0, pressures=[4.0], backend=None) == []


def test_main_writes_the_pairs_and_their_mean(tmp_path, capsys):
    out = tmp_path / "pairs.json"
    assert main([str(N48), "--backend", "exact", "--json", str(out)]) == 0
    document = json.loads(out.read_text())
    pairs = [(r["theta_s_deg"], r["theta_band_deg"]) for r in document["runs"]]
    assert document["n"] == 16 and document["n_left_out"] == 0
    assert document["D"] == pytest.approx(float(np.mean([a - b for a, b in pairs])), abs=1e-12)
    assert document["provenance"]["git_revision"]
    assert "D (late S - band) = " in capsys.readouterr().out
    assert "turning" not in document and document["study"].endswith(
        "activity_vs_band_angle/plan.md"
    )


def test_turning_pair_is_the_early_window_against_the_late_ones(band_run):
    run, settings = band_run
    late_profile = run.s_profiles[2.0]
    with_early = dataclasses.replace(
        run, s_profiles={1.2: late_profile, **run.s_profiles}, s_counts={1.2: 0, **run.s_counts}
    )
    early, late = turning_pair(with_early, settings, 1.2)
    assert early == pytest.approx(late, abs=1e-9)  # the same band in both: the same angle
    assert abs(early - 58.47) <= 0.625
    assert late == run_pair(run, settings)[0]
    assert turning_pair(run, settings, 1.2) == (None, late)  # no window at 1.2


def test_main_with_early_adds_the_turning_test(tmp_path, capsys):
    out = tmp_path / "turning.json"
    assert main([str(N48), "--backend", "exact", "--early", "1.2", "--json", str(out)]) == 0
    document = json.loads(out.read_text())
    assert (
        document["study"].endswith("activity_turning/plan.md") and document["early_centre"] == 1.2
    )
    pairs = [
        r["theta_s_early_deg"] - r["theta_s_deg"]
        for r in document["runs"]
        if r["theta_s_early_deg"] is not None and r["theta_s_deg"] is not None
    ]
    assert document["turning"]["n"] == len(pairs) >= MIN_RUNS
    assert document["turning"]["D"] == pytest.approx(float(np.mean(pairs)), abs=1e-12)
    assert document["early_minus_band"]["n"] >= MIN_RUNS
    assert "T (S(1.2) - late S) = " in capsys.readouterr().out


def test_main_names_bad_input(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path / "nowhere")])
    assert stop.value.code == 2 and "is not a folder" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main([str(N48), "--pressures", "4,x"])
    assert stop.value.code == 2 and "--pressures must be" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main([str(N48), "--early", "1.3"])
    assert stop.value.code == 2 and "--early must be one of" in capsys.readouterr().err
