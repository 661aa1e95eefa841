"""The run ledger (validation/suite/ledger.py): reduced runs give the rows of the full analyses (to
rounding, where profiles replace averaged maps); entries round-trip through JSON bit for bit; a
suite run with a ledger does not run what the ledger has; bad ledgers and families that need maps
are clear errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mcepm.validation.observables.band_flow import BandMode
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.theta_sh import (
    StructureProfile,
    map_profile,
    structure_profile,
    theta_sh_measurement,
)
from mcepm.validation.suite import PRESETS, run_suite
from mcepm.validation.suite.execution import execute
from mcepm.validation.suite.ledger import (
    LEDGER_FAMILIES,
    LedgerEntry,
    RunLedger,
    run_file_provenance,
    settings_digest,
)
from mcepm.validation.suite.plan import plan_runs

# the rows compared between the map path and the ledger path (estimates and intervals, degrees)
ANGLE_TOLERANCE_DEG = 1e-7


def _small(preset_name="quick", **changes):
    return PRESETS[preset_name].replace(**changes)


@pytest.fixture(scope="module")
def periodic_runs(tmp_path_factory):
    """Four small periodic post-peak runs (n = 24, beta = 0 and 45, 2 samples) and their folder."""
    folder = tmp_path_factory.mktemp("periodic_runs")
    preset = _small(n=24, postpeak_betas=(0.0, 45.0), postpeak_samples=2, seed=7)
    return preset, folder


@pytest.fixture(scope="module")
def biaxial_runs(tmp_path_factory):
    """Three small biaxial runs (N = 20) and their folder."""
    folder = tmp_path_factory.mktemp("biaxial_runs")
    preset = _small(biaxial_n=20, biaxial_samples=3, seed=11)
    return preset, folder


def _rows(result):
    return {row.name: row for row in result.rows}


def _close(a, b):
    if a is None or b is None:
        return a is None and b is None
    return abs(a - b) <= ANGLE_TOLERANCE_DEG


@pytest.mark.parametrize(
    ("fixture", "family"),
    [("periodic_runs", "theta_sh_phi65"), ("biaxial_runs", "theta_sh_biaxial_phi65")],
)
def test_the_ledger_gives_the_rows_of_the_full_analyses(request, tmp_path, fixture, family):
    preset, runs = request.getfixturevalue(fixture)
    settings = AnalysisSettings()
    full = _rows(run_suite(preset, runs, workers=1, only=[family], log=lambda line: None))
    ledger = tmp_path / "ledger"
    first = run_suite(preset, runs, workers=1, only=[family], ledger=ledger, log=lambda _: None)
    assert len(list(ledger.glob("run-*.json"))) == first.n_runs > 0
    # a fresh work folder: every run comes from the ledger, none is simulated
    empty = tmp_path / "empty"
    again = run_suite(preset, empty, workers=1, only=[family], ledger=ledger, log=lambda _: None)
    assert not empty.exists() or not list(empty.glob("run-*.h5"))
    for name, row in full.items():
        by_ledger, by_entries_only = _rows(first)[name], _rows(again)[name]
        for attribute in ("measured", "ci_low", "ci_high"):
            assert _close(getattr(row, attribute), getattr(by_ledger, attribute)), (name, attribute)
            # entries alone: the same numbers as the ledger run that wrote them, bit for bit
            assert getattr(by_ledger, attribute) == getattr(by_entries_only, attribute)
        assert row.passed == by_ledger.passed == by_entries_only.passed
    assert full[family].measured is not None  # the comparison is not between two failed fits
    assert settings_digest(settings) in next(ledger.glob("run-*.json")).name


def test_entries_round_trip_through_json_bit_for_bit(periodic_runs, tmp_path):
    preset, runs = periodic_runs
    specs = plan_runs(preset, ["theta_sh_phi65"])
    settings = AnalysisSettings()
    groups, errors = execute(specs, runs, workers=1, settings=settings)
    assert not errors
    analysis = groups["postpeak:phi65"][0]
    entry = LedgerEntry.from_analysis(
        analysis, settings, run_file_provenance(runs / analysis.label)
    )
    back = LedgerEntry.from_dict(json.loads(json.dumps(entry.to_dict())))
    assert back.summary == entry.summary and back.band == entry.band
    assert back.geometry == entry.geometry and back.geometry.h == analysis.geometry.h
    assert back.s_counts == analysis.s_counts
    for centre, profile in entry.s_profiles.items():
        assert np.array_equal(back.s_profiles[centre].profile, profile.profile)
        assert np.array_equal(back.s_profiles[centre].theta_deg, profile.theta_deg)
        assert back.s_profiles[centre].n_samples == analysis.s_maps[centre].n_samples
    assert entry.provenance["run"]["git_revision"]
    assert entry.provenance["analysis"]["mcepm_version"]
    assert back.case == analysis.case and back.beta_deg == analysis.beta_deg


def test_profiles_and_maps_pool_alike_and_can_be_mixed(periodic_runs):
    """The annulus mean is linear: the profile of the weighted map average is the weighted average
    of the profiles; a pool of maps and profiles together gives the same S(theta)."""
    preset, runs = periodic_runs
    settings = AnalysisSettings()
    groups, _ = execute(plan_runs(preset, ["theta_sh_phi65"]), runs, workers=1, settings=settings)
    analyses = groups["postpeak:phi65"]
    entries = [LedgerEntry.from_analysis(a, settings, {}) for a in analyses]
    centres = [c for c in settings.s_centres_frac if c >= settings.late_min_frac]
    _, by_maps, _ = structure_profile(analyses, centres, settings=settings)
    _, by_profiles, _ = structure_profile(entries, centres, settings=settings)
    _, mixed, _ = structure_profile(analyses[:1] + entries[1:], centres, settings=settings)
    scale = np.max(np.abs(by_maps))
    assert np.max(np.abs(by_profiles - by_maps)) <= 1e-12 * scale
    assert np.max(np.abs(mixed - by_maps)) <= 1e-12 * scale
    # and the bootstrap draws the same resamples from the same stream
    a = theta_sh_measurement(analyses, np.random.default_rng(3), settings=settings, n_boot=50)
    b = theta_sh_measurement(entries, np.random.default_rng(3), settings=settings, n_boot=50)
    assert a.estimate is not None and abs(a.estimate - b.estimate) <= ANGLE_TOLERANCE_DEG
    assert np.allclose(a.ci, b.ci, rtol=0.0, atol=ANGLE_TOLERANCE_DEG)


def test_a_profile_made_with_other_settings_is_refused(periodic_runs):
    preset, runs = periodic_runs
    settings = AnalysisSettings()
    groups, _ = execute(plan_runs(preset, ["theta_sh_phi65"]), runs, workers=1, settings=settings)
    analysis = groups["postpeak:phi65"][0]
    entry = LedgerEntry.from_analysis(analysis, settings, {})
    other = AnalysisSettings(s_r_min_h=4.0)
    centres = list(entry.s_profiles)
    with pytest.raises(ValueError, match="not made with these settings"):
        structure_profile([entry], centres, settings=other)
    corr = analysis.s_maps[centres[0]]
    h, l_min = analysis.geometry.h, min(analysis.geometry.box)
    profile = map_profile(corr, analysis.beta_deg, h, l_min, settings)
    assert np.array_equal(profile.profile, entry.s_profiles[centres[0]].profile)
    assert (profile.r_min, profile.r_max) == (3.0 * h, 0.25 * l_min)


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"n_samples": 0}, "n_samples must be an integer >= 1"),
        ({"r_min": 0.5, "r_max": 0.2}, "0 < r_min < r_max"),
        ({"profile": np.array([1.0, np.nan, 1.0, 1.0])}, "finite array"),
    ],
)
def test_bad_structure_profiles_are_refused(changes, fragment):
    arguments = dict(
        theta_deg=np.arange(4) * 45.0,
        profile=np.ones(4),
        n_samples=1,
        r_min=0.1,
        r_max=0.3,
        frame_deg=0.0,
    )
    with pytest.raises(ValueError, match=fragment):
        StructureProfile(**dict(arguments, **changes))


def test_families_that_need_maps_and_bad_ledgers_are_clear_errors(tmp_path, periodic_runs):
    preset, runs = periodic_runs
    assert "theta_max_phi65" not in LEDGER_FAMILIES
    with pytest.raises(ValueError, match=r"theta_max_phi65.*need the runs' maps"):
        run_suite(preset, runs, workers=1, only=["theta_max_phi65"], ledger=tmp_path / "l")
    afile = tmp_path / "a_file"
    afile.write_text("x")
    with pytest.raises(ValueError, match="ledger must be a folder"):
        RunLedger(afile)
    book = RunLedger(tmp_path / "damaged")
    spec = plan_runs(preset, ["theta_sh_phi65"])[0]
    from mcepm.sweep.runner import run_file_name

    path = book.path(run_file_name(spec.parameters).removesuffix(".h5"))
    path.parent.mkdir()
    path.write_text('{"format": "something else"}')
    with pytest.warns(UserWarning, match="not a readable ledger entry .* moved to .*corrupt-"):
        assert book.get(spec.parameters) is None  # moved aside: its run is analysed again
    assert list(path.parent.glob(f"{path.name}.corrupt-*"))


def test_cli_validate_with_a_ledger_records_it_and_refuses_map_families(
    periodic_runs, tmp_path, capsys
):
    from mcepm.cli import main

    _, runs = periodic_runs
    ledger, out = tmp_path / "ledger", tmp_path / "table.json"
    common = ["--n", "24", "--betas", "0,45", "--samples", "2", "--seed", "7"]
    common += ["--workdir", str(runs), "--ledger", str(ledger), "--workers", "1"]
    code = main(["validate", "--only", "theta_sh_phi65", *common, "--json", str(out)])
    table = json.loads(out.read_text())
    assert code == table["exit_status"] and table["ledger"] == str(ledger)
    assert len(list(ledger.glob("run-*.json"))) == 4
    assert main(["validate", "--only", "theta_max_phi65", *common]) == 2
    assert "need the runs' maps" in capsys.readouterr().err


def test_each_finished_run_is_ledgered_before_the_next_one_starts(periodic_runs, tmp_path):
    """A study cut off mid-way (its machine lost) keeps the entries of every run it finished: the
    entry of a run is on disk when the run reports (it is written on the worker that reduced it)."""
    preset, runs = periodic_runs
    ledger = tmp_path / "ledger"
    seen = []

    def log(line):
        if line.startswith("[done]"):
            seen.append(len(list(ledger.glob("run-*.json"))) if ledger.exists() else 0)

    result = run_suite(preset, runs, workers=1, only=["theta_sh_phi65"], ledger=ledger, log=log)
    assert seen == list(range(1, result.n_runs + 1))
    assert len(list(ledger.glob("run-*.json"))) == result.n_runs


def test_an_unwritable_ledger_is_refused_before_any_run(periodic_runs, tmp_path):
    preset, _ = periodic_runs
    afile = tmp_path / "a_file"
    afile.write_text("x")
    empty = tmp_path / "runs"
    with pytest.raises(ValueError, match="ledger: .*a_file is a file, not a folder"):
        run_suite(preset, empty, workers=1, only=["theta_sh_phi65"], ledger=afile / "sub")
    assert not empty.exists() or not list(empty.glob("run-*.h5"))


def test_numpy_scalars_in_an_entry_are_written_as_their_values(periodic_runs, tmp_path):
    import dataclasses

    preset, runs = periodic_runs
    settings = AnalysisSettings()
    groups, _ = execute(plan_runs(preset, ["theta_sh_phi65"]), runs, workers=1, settings=settings)
    entry = LedgerEntry.from_analysis(groups["postpeak:phi65"][0], settings, {})
    band = BandMode((np.int64(1), np.int64(-2)), np.float32(60.5), np.bool_(False), 0.5)
    entry = dataclasses.replace(entry, band=band, persistence=np.float32(0.75))
    book = RunLedger(tmp_path / "ledger", settings)
    path = book.add(entry)
    back = LedgerEntry.from_dict(json.loads(path.read_text()))
    assert back.band == BandMode((1, -2), 60.5, False, 0.5) and back.persistence == 0.75


def test_worker_processes_write_the_entries_too(periodic_runs, tmp_path):
    """With a Dask cluster (two worker processes) the entries are written on the workers and the
    rows equal the in-process ledger's."""
    preset, runs = periodic_runs
    one, two = tmp_path / "one", tmp_path / "two"
    quiet = dict(only=["theta_sh_phi65"], log=lambda _: None)
    inline = _rows(run_suite(preset, runs, workers=1, ledger=one, **quiet))
    cluster = _rows(run_suite(preset, runs, workers=2, ledger=two, **quiet))
    assert sorted(p.name for p in one.glob("*.json")) == sorted(p.name for p in two.glob("*.json"))
    assert inline["theta_sh_phi65"].measured == cluster["theta_sh_phi65"].measured
