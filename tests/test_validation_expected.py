"""The register of known deviations: its file, strict matching of verdicts, and exit statuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from mcepm.validation.suite.expected import KnownDeviation, Register, assess, load_register
from mcepm.validation.suite.plan import (
    BIAXIAL_CASES,
    FAMILIES,
    POSTPEAK_CASES,
    PREPEAK_CASES,
    PRESETS,
    ROUNDTRIP_CASES,
)
from mcepm.validation.suite.report import Row, format_table
from mcepm.validation.suite.rows_consistency import CONSISTENCY_CASES

ROOT = Path(__file__).resolve().parents[1]


def _check(name, passed):
    return Row(name, 1.0, 1.0, 0.9, 1.1, tolerance=0.1, passed=passed, check=True)


def _reported(name):
    return Row(name, None, 2.0, note="reported")


REGISTER = Register(
    (
        KnownDeviation("known_fail", "FAIL", "a known excess", "study.md", ("quick",)),
        KnownDeviation(
            "known_open", "INCONCLUSIVE", "estimator fails", "study.md", ("quick", "paper")
        ),
    )
)


def test_packaged_register_names_real_check_rows_presets_and_studies():
    register = load_register()
    check_rows = (
        {f"theta_max_{c.key}" for c in PREPEAK_CASES}
        | {f"theta_sh_{c.key}" for c in POSTPEAK_CASES}
        | {f"theta_sh_biaxial_{c.key}" for c in BIAXIAL_CASES}
        | {f"theta_max_biaxial_{c.key}" for c in BIAXIAL_CASES}
        | {f"angle_consistency_{key}" for key in CONSISTENCY_CASES}
        | {f"angle_consistency_biaxial_{c.key}" for c in BIAXIAL_CASES}
        | {f"inverse_roundtrip_{c.key}" for c in ROUNDTRIP_CASES}
        | {f"inverse_roundtrip_biaxial_{c.key}" for c in ROUNDTRIP_CASES}
    )
    assert register.entries, "the register is expected to list the theta_sh_phi65 excess"
    for entry in register.entries:
        assert entry.row in check_rows, entry.row
        assert set(entry.presets) <= set(PRESETS)
        assert (ROOT / entry.study).is_file(), entry.study
        assert any(entry.row.startswith(family) for family in FAMILIES)


def test_packaged_register_gives_one_short_line_of_reason_and_a_study_file():
    """A reader scans the register: one line of reason of at most 200 characters per row; the long
    account lives in the study it cites, a file under ``studies/``."""
    studies = (ROOT / "studies").resolve()
    for entry in load_register().entries:
        assert "\n" not in entry.reason, entry.row
        assert len(entry.reason) <= 200, f"{entry.row}: reason of {len(entry.reason)} characters"
        path = (ROOT / entry.study).resolve()
        assert studies in path.parents and path.is_file(), f"{entry.row}: {entry.study}"


def test_verdicts_of_rows():
    assert _check("a", True).verdict == "PASS"
    assert _check("a", False).verdict == "FAIL"
    assert _check("a", None).verdict == "INCONCLUSIVE"
    assert _reported("a").verdict == "REPORTED"
    assert Row("a", 1.0, None, passed=None).verdict == "REPORTED"


def test_every_row_as_registered_exits_zero():
    rows = [
        _check("plain", True),
        _check("known_fail", False),
        _check("known_open", None),
        _reported("info"),
    ]
    assessment = assess(rows, "quick", REGISTER)
    assert assessment.exit_status == 0 and not assessment.unexpected
    assert [o.name for o in assessment.known] == ["known_fail", "known_open"]
    assert "known: known_fail: FAIL (known: a known excess; study.md)" in assessment.summary()


@pytest.mark.parametrize(
    "rows, name",
    [
        ([_check("plain", False)], "plain"),  # unexpected FAIL
        ([_check("plain", None)], "plain"),  # unexpected INCONCLUSIVE
        ([_check("known_fail", True)], "known_fail"),  # unexpected PASS of a listed row (strict)
        ([_check("known_fail", None)], "known_fail"),  # listed FAIL, now inconclusive
    ],
)
def test_any_other_verdict_exits_one(rows, name):
    assessment = assess(rows, "quick", REGISTER)
    assert assessment.exit_status == 1
    assert [o.name for o in assessment.unexpected] == [name]
    assert f"UNEXPECTED: {name}" in assessment.summary()


def test_entries_apply_to_their_presets_only():
    assert assess([_check("known_fail", False)], "paper", REGISTER).exit_status == 1
    assert assess([_check("known_fail", True)], "paper", REGISTER).exit_status == 0


def test_registering_changes_no_verdict_and_no_number():
    row = _check("known_fail", False)
    before = row.as_dict()
    table = format_table([row], assess([row], "quick", REGISTER))
    assert row.as_dict() == before
    assert "FAIL (known)" in table
    assert "FAIL (unexpected)" in format_table([row], assess([row], "paper", REGISTER))


def test_failed_runs_exit_two():
    assert assess([_check("plain", True)], "quick", REGISTER, run_errors=1).exit_status == 2


@pytest.mark.parametrize(
    "text, match",
    [
        ('[r]\nverdict = "PASS"\nreason = "x"\nstudy = "s"\npresets = ["quick"]\n', "verdict"),
        ('[r]\nverdict = "FAIL"\nreason = ""\nstudy = "s"\npresets = ["quick"]\n', "reason"),
        ('[r]\nverdict = "FAIL"\nreason = "x"\nstudy = "s"\npresets = []\n', "presets"),
        ('[r]\nverdict = "FAIL"\nreason = "x"\nstudy = "s"\n', "exactly the keys"),
        ('[r]\nverdict = "FAIL"\n reason = \n', "not valid TOML"),
        ("r = 1\n", "must be a table"),
        ('[r]\nverdict = "FAIL"\nreason = "x"\nstudy = "s"\npresets = "quick"\n', "list of preset"),
        ('[r]\nverdict = "FAIL"\nreason = "x"\nstudy = "s"\npresets = 3\n', "list of preset"),
    ],
)
def test_malformed_register_files_name_the_entry(tmp_path, text, match):
    path = tmp_path / "expected.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_register(path)


def test_missing_register_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_register(tmp_path / "nope.toml")
