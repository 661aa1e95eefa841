"""The backend comparison's pre-registered arithmetic (validation/backend_comparison.py), checked
against the near_field study's published table (validation/studies/near_field_backend.md, session
6: D and its interval were computed by hand there) and on constructed tables."""

from __future__ import annotations

import json
from importlib import resources

import pytest

from mcepm.validation.backend_comparison import accepted, compare_backends, main


def _study(name: str) -> str:
    return str(resources.files("mcepm.validation").joinpath("studies", "near_field_backend", name))


def test_the_published_near_field_table_is_reproduced():
    comparison = {
        row["row"]: row
        for row in compare_backends(_study("exact.json"), _study("near_field_2d35c97.json"))
    }
    published = {
        "theta_max_phi65": (+0.645, -0.588, +1.878, False),
        "theta_sh_phi65": (-0.086, -0.867, +0.696, True),
        "sigma_y_p8": (-0.001, -0.022, +0.019, True),
        "peak_strain_p8": (-0.001, -0.046, +0.044, True),
    }
    for name, (difference, low, high, within) in published.items():
        row = comparison[name]
        assert row["D"] == pytest.approx(difference, abs=6e-4)
        assert row["low"] == pytest.approx(low, abs=6e-4)
        assert row["high"] == pytest.approx(high, abs=6e-4)
        assert row["indistinguishable"] and row["within_tolerance"] == within
    assert accepted(list(comparison.values()))


def _table(path, **rows):
    path.write_text(
        json.dumps(
            {
                "rows": [
                    {"name": name, "measured": m, "ci_low": lo, "ci_high": hi}
                    for name, (m, lo, hi) in rows.items()
                ]
            }
        )
    )
    return path


def test_a_shift_beyond_the_intervals_is_distinguishable_and_not_accepted(tmp_path):
    limits = {"theta_sh_phi65": ("absolute", 1.5), "sigma_y_p8": ("relative", 0.02)}
    reference = _table(
        tmp_path / "a.json", theta_sh_phi65=(60.0, 59.5, 60.5), sigma_y_p8=(6.5, 6.49, 6.51)
    )
    moved = _table(
        tmp_path / "b.json", theta_sh_phi65=(62.0, 61.5, 62.5), sigma_y_p8=(6.5, 6.49, 6.51)
    )
    rows = {row["row"]: row for row in compare_backends(reference, moved, limits=limits)}
    assert not rows["theta_sh_phi65"]["indistinguishable"]
    assert not rows["theta_sh_phi65"]["within_tolerance"]
    assert rows["sigma_y_p8"]["indistinguishable"] and rows["sigma_y_p8"]["within_tolerance"]
    assert rows["sigma_y_p8"]["limit"] == pytest.approx(0.13)
    assert not accepted(list(rows.values()))


def test_a_missing_row_is_one_clear_error(tmp_path, capsys):
    reference = _table(tmp_path / "a.json", theta_sh_phi65=(60.0, 59.5, 60.5))
    with pytest.raises(ValueError, match="a.json.*theta_max_phi65"):
        compare_backends(reference, reference)
    with pytest.raises(SystemExit) as stop:
        main([str(reference), str(tmp_path / "missing.json")])
    assert stop.value.code == 2 and "missing.json" in capsys.readouterr().err
    assert main([_study("exact.json"), _study("near_field.json")]) == 0
