"""Ledger entries are checked when read: one that is not an entry (an array, NaN, a string, a key
missing, a value of the wrong type or not finite) is named, moved aside to ``*.corrupt-<timestamp>``
like a damaged run file, and its run analysed again; what a ``--ledger`` table needs of a run (an S
map with a profile on the settings' annulus: a size) is checked before the first run.

Until 2026-12-24 (c893ec7) an entry holding ``[]`` raised ``AttributeError: 'list' object has no
attribute 'get'``, NaN or a string an error without the file's name, and ``mcepm validate --only
stress_strain --n 16 --ledger D`` made its runs before finding that none could be ledgered."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from mcepm.cli import main
from mcepm.sweep.runner import run_file_name
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.stress_strain import StressStrainSummary
from mcepm.validation.observables.theta_sh import StructureProfile
from mcepm.validation.suite import PRESETS, run_suite
from mcepm.validation.suite.ledger import LedgerEntry, LedgerGeometry, RunLedger
from mcepm.validation.suite.plan import plan_runs

SETTINGS = AnalysisSettings()
PRESET = PRESETS["quick"].replace(n=24, postpeak_betas=(0.0,), postpeak_samples=1, seed=5)


def _entry(run: str) -> LedgerEntry:
    """A well-formed entry of ``run`` (its numbers are made up; only the form matters here)."""
    bins = SETTINGS.s_bins
    return LedgerEntry(
        run=run,
        label=f"{run}.h5",
        parameters=plan_runs(PRESET, ["stress_strain"])[0].parameters.to_dict(),
        settings=dataclasses.asdict(SETTINGS),
        geometry=LedgerGeometry((1.0, 1.0), 24, 0.0),
        summary=StressStrainSummary(10.0, 18.0, 5.0, 4.5, 1.1, 7.0, 15.0, (9.0, 12.0), 12.0, 8.0),
        eps_y=4.5,
        s_counts={1.2: 100},
        s_profiles={
            1.2: StructureProfile(
                np.arange(bins) * (180.0 / bins), np.ones(bins), 3, 0.1, 0.25, 0.0
            )
        },
        persistence=None,
        band=None,
        flow_rotation_deg=None,
        band_angle_deg=58.0,
        provenance={"run": {}, "analysis": {}},
    )


def _document(run: str) -> dict:
    return json.loads(json.dumps(_entry(run).to_dict()))


def _damaged(document: dict, damage: str):
    """``document`` with ``damage`` done; returns what to write as JSON text."""
    if damage in ("array", "nan", "string"):
        return {"array": "[]", "nan": "NaN", "string": '"an entry"'}[damage]
    if damage == "no_summary":
        del document["summary"]
    elif damage == "nan_value":
        document["eps_y"] = math.nan
    elif damage == "infinite_profile":
        document["s_profiles"][0][1]["profile"][3] = math.inf
    elif damage == "wrong_type":
        document["summary"]["sigma_peak"] = "ten"
    elif damage == "not_json":
        return '{"format": "mcepm-ledger-entry", '
    return json.dumps(document)


@pytest.mark.parametrize(
    "damage, reason",
    [
        ("array", "must be a JSON object (a mcepm-ledger-entry), got an array"),
        ("nan", "must be a JSON object (a mcepm-ledger-entry), got the number nan"),
        ("string", "must be a JSON object (a mcepm-ledger-entry), got a string"),
        ("no_summary", "the entry lacks the key(s) ['summary']"),
        ("nan_value", "entry.eps_y is not a finite number"),
        ("infinite_profile", "entry.s_profiles[0][1].profile[3] is not a finite number"),
        ("wrong_type", "summary.sigma_peak must be a number, got a string"),
        ("not_json", "not JSON"),
    ],
)
def test_a_bad_entry_is_named_moved_aside_and_its_run_analysed_again(tmp_path, damage, reason):
    book = RunLedger(tmp_path / "ledger", SETTINGS)
    parameters = plan_runs(PRESET, ["stress_strain"])[0].parameters
    run = run_file_name(parameters).removesuffix(".h5")
    path = book.path(run)
    path.parent.mkdir()
    path.write_text(_damaged(_document(run), damage))
    with pytest.warns(UserWarning) as caught:
        assert book.get(parameters) is None  # as if absent: the run is analysed again
    (message,) = [str(w.message) for w in caught]
    assert message.startswith(f"{path}: not a readable ledger entry (") and reason in message
    assert "\n" not in message and "moved to" in message
    assert not path.exists()
    (moved,) = path.parent.glob(f"{path.name}.corrupt-*")
    assert moved.read_text() == _damaged(_document(run), damage)
    assert book.entries() == []


def test_a_good_entry_reads_back_and_entries_skip_the_bad_ones(tmp_path):
    book = RunLedger(tmp_path / "ledger", SETTINGS)
    book.add(_entry("run-0000000000000001"))
    bad = book.path("run-0000000000000002")
    bad.write_text("[]")
    with pytest.warns(UserWarning, match="got an array"):
        (entry,) = book.entries()
    assert entry.run == "run-0000000000000001" and entry.eps_y == 4.5
    from mcepm.validation.suite.ledger import check_document

    check_document(_document("run-x"))  # the form itself passes


def test_an_entry_of_another_run_is_moved_aside_too(tmp_path):
    book = RunLedger(tmp_path / "ledger", SETTINGS)
    path = book.add(_entry("run-0000000000000001"))
    stranger = book.path("run-0000000000000002")
    path.rename(stranger)
    with pytest.warns(UserWarning, match="holds the entry of run-0000000000000001"):
        assert book.get_file("run-0000000000000002.h5") is None
    assert list(stranger.parent.glob("*.corrupt-*"))


def test_an_entry_that_would_not_read_back_is_not_written(tmp_path):
    book = RunLedger(tmp_path / "ledger", SETTINGS)
    entry = dataclasses.replace(_entry("run-0000000000000001"), eps_y=math.nan)
    with pytest.raises(ValueError, match="run-0000000000000001.h5: its ledger entry would be"):
        book.add(entry)
    assert not (tmp_path / "ledger").exists()


def test_a_damaged_entry_in_a_suite_run_is_made_again(tmp_path):
    ledger, runs = tmp_path / "ledger", tmp_path / "runs"
    quiet = dict(workers=1, only=["stress_strain"], ledger=ledger, log=lambda _: None)
    first = run_suite(PRESET, runs, **quiet)
    (path,) = ledger.glob("run-*.json")
    good = path.read_text()
    path.write_text("[]")
    with pytest.warns(UserWarning, match="moved to .*corrupt-.*analysed again"):
        again = run_suite(PRESET, runs, **quiet)
    # the same entry, made again from the cached run: equal but for when the analysis was made
    # (its provenance's creation time, to the second)
    made_again, before = json.loads(path.read_text()), json.loads(good)
    for entry in (made_again, before):
        entry["provenance"]["analysis"].pop("created_utc")
    assert made_again == before
    assert [r.measured for r in again.rows] == [r.measured for r in first.rows]


def _no_run(*args, **kwargs):
    raise AssertionError("a run started before the ledger's needs were checked")


def test_a_size_the_ledger_cannot_take_is_refused_before_any_run(tmp_path, monkeypatch, capsys):
    from mcepm.validation.suite import acceptance

    monkeypatch.setattr(acceptance, "execute", _no_run)
    small = PRESETS["quick"].replace(n=16)
    with pytest.raises(ValueError, match="a periodic run of n = 16 cannot be ledgered"):
        run_suite(small, tmp_path / "runs", workers=1, only=["stress_strain"], ledger=tmp_path)
    arguments = ["validate", "--only", "stress_strain", "--n", "16", "--workers", "1"]
    arguments += ["--ledger", str(tmp_path / "ledger"), "--workdir", str(tmp_path / "runs")]
    assert main(arguments) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("mcepm: error: ledger: a periodic run of n = 16 cannot be")
    assert "take a larger n" in err[-1] and not any("Traceback" in line for line in err)
    assert not (tmp_path / "runs").exists() or not list((tmp_path / "runs").glob("run-*"))
