"""Rows, pass/fail/inconclusive rules, table text and JSON output of the validation suite."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mcepm.validation.suite.report import (
    ROW_KEYS,
    Row,
    check_within,
    format_table,
    write_table_json,
)


def test_check_within_uses_the_bias_bracket_and_the_tolerance():
    # band [50 - 3 - 2, 50 + 0 + 2] = [45, 52]
    assert check_within(50.0, 46.0, (45.5, 46.5), 2.0, bias_low=-3.0)[0] is True
    assert check_within(50.0, 44.9, (44.5, 45.3), 2.0, bias_low=-3.0)[0] is False
    assert check_within(50.0, 52.1, (51.8, 52.4), 2.0, bias_low=-3.0)[0] is False
    passed, note = check_within(50.0, 51.0, (48.0, 54.5), 2.0)
    assert passed is None and "inconclusive" in note and "inside" in note
    assert check_within(50.0, None, (None, None), 2.0)[0] is None
    assert check_within(50.0, 50.0, (None, None), 2.0)[0] is None


def test_rows_serialise_with_the_required_keys_and_plain_json_types():
    row = Row(
        "theta_max_phi65",
        51.5,
        np.float64(50.3),
        49.2,
        51.4,
        paper=52.0,
        tolerance=2.0,
        passed=np.bool_(True),
        details={
            "per_beta": {0.0: np.float32(50.0), 15.0: None},
            "bad": float("nan"),
            "arr": np.arange(2),
        },
    )
    d = row.as_dict()
    assert set(ROW_KEYS) <= set(d)
    assert d["passed"] is True and isinstance(d["measured"], float)
    assert d["details"]["per_beta"] == {"0.0": 50.0, "15.0": None}
    assert d["details"]["bad"] is None and d["details"]["arr"] == [0, 1]
    json.dumps(d, allow_nan=False)


def test_table_lists_every_row_and_numbers_the_notes():
    rows = [
        Row("a", 1.0, 1.01, 0.99, 1.02, tolerance=0.03, passed=True, note="first"),
        Row("b_long_name", None, None, passed=None),
        Row("c", 45.0, 47.5, 47.0, 48.0, tolerance=2.0, passed=False, note="second"),
    ]
    text = format_table(rows)
    lines = text.splitlines()
    assert lines[0].split()[:3] == ["name", "theory", "measured"]
    assert any(line.startswith("a ") and "PASS (1)" in line for line in lines)
    assert any(line.startswith("c ") and "FAIL (2)" in line for line in lines)
    assert any(line.startswith("b_long_name") for line in lines)
    assert "(1) first" in text and "(2) second" in text


def test_json_is_written_atomically_with_provenance(tmp_path):
    out = write_table_json(
        tmp_path / "sub" / "t.json",
        [Row("x", 1.0, 1.0, passed=True)],
        parameters={"preset": "quick"},
        seed=3,
        extra={"runtime_s": np.float64(2.5)},
    )
    doc = json.loads(out.read_text())
    assert {"mcepm_version", "git_revision", "created_utc", "parameters", "seed"} <= set(
        doc["provenance"]
    )
    assert doc["provenance"]["seed"] == "3" and doc["runtime_s"] == 2.5
    assert [r["name"] for r in doc["rows"]] == ["x"]
    assert [p.name for p in out.parent.iterdir()] == ["t.json"]  # no temporary left behind


def test_failed_write_leaves_no_file(tmp_path):
    class Unserialisable:
        pass

    with pytest.raises(TypeError):
        write_table_json(tmp_path / "t.json", [Row("x", 1.0, 1.0, details={"o": Unserialisable()})])
    assert list(tmp_path.iterdir()) == []
