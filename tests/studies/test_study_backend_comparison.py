"""The backend comparison's pre-registered arithmetic (studies/shared/backend_comparison.py),
checked against the near_field study's published table (studies/near_field_backend/plan.md,
2026-12-18, 2521956: D and its interval were computed by hand there) and on constructed tables."""

from __future__ import annotations

import json

import pytest

from mcepm.validation.observables.extrapolation import Z90
from studies.near_field_backend.run import main
from studies.shared.backend_comparison import (
    BIAXIAL_LIMITS,
    accepted,
    compare_backends,
    pooled_difference,
)
from studies.shared.runner import STUDY as STUDIES  # the committed studies of the checkout


def _study(name: str, folder: str = "near_field_backend") -> str:
    return str(STUDIES / folder / name)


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


def test_the_comparison_is_written_with_its_provenance(tmp_path):
    out = tmp_path / "comparison.json"
    assert main([_study("exact.json"), _study("near_field.json"), "--json", str(out)]) == 0
    written = json.loads(out.read_text())
    assert (
        written["study"] == "studies/near_field_backend/plan.md" and written["rows"] == "periodic"
    )
    assert written["accepted"] == accepted(written["comparison"])
    assert {"git_revision", "mcepm_version", "parameters"} <= set(written["provenance"])


def test_the_biaxial_rows_reproduce_the_n48_control():
    """biaxial_theta_sh/plan.md, control results: D_backend = +1.32 +- 1.09 at N = 48 (not
    resolved)."""
    rows = {
        row["row"]: row
        for row in compare_backends(
            _study("biaxial_theta_sh_n48.json", "biaxial_theta_sh"),
            _study("control_n48_near_field.json", "biaxial_theta_sh"),
            limits=BIAXIAL_LIMITS,
        )
    }
    theta = rows["theta_sh_biaxial_phi65"]
    assert theta["D"] == pytest.approx(1.32, abs=6e-3)
    assert (theta["high"] - theta["low"]) / (2 * Z90) == pytest.approx(1.09, abs=6e-3)
    assert theta["indistinguishable"] and not theta["within_tolerance"]
    assert accepted(list(rows.values()), ("theta_sh_biaxial_phi65",))


def test_pooling_two_equal_comparisons_halves_the_variance_and_a_single_one_is_itself():
    one = {"row": "r", "D": 1.0, "low": 1.0 - Z90 * 0.8, "high": 1.0 + Z90 * 0.8}
    two = {"row": "r", "D": 2.0, "low": 2.0 - Z90 * 0.8, "high": 2.0 + Z90 * 0.8}
    pooled = pooled_difference([one, two])
    assert pooled["D"] == pytest.approx(1.5)
    assert pooled["se"] == pytest.approx(0.8 / 2**0.5)
    assert pooled["n"] == 2 and not pooled["indistinguishable"]
    alone = pooled_difference([one])
    assert alone["D"] == pytest.approx(1.0) and alone["se"] == pytest.approx(0.8)
    assert alone["low"] == pytest.approx(one["low"]) and alone["indistinguishable"] is True
    # the weights: a comparison 3x as precise counts 9x
    precise = {"row": "r", "D": 0.0, "low": -Z90 * 0.8 / 3, "high": Z90 * 0.8 / 3}
    assert pooled_difference([one, precise])["D"] == pytest.approx(1.0 / 10.0)


def test_pooling_refuses_mixed_rows_and_empty_input():
    one = {"row": "a", "D": 1.0, "low": 0.0, "high": 2.0}
    with pytest.raises(ValueError, match="one row"):
        pooled_difference([one, dict(one, row="b")])
    with pytest.raises(ValueError, match="at least one"):
        pooled_difference([])
    with pytest.raises(ValueError, match="positive interval"):
        pooled_difference([dict(one, low=1.0, high=1.0)])


def test_the_cli_reads_biaxial_rows(capsys):
    folder = "biaxial_theta_sh"
    code = main(
        [
            "--rows",
            "biaxial",
            _study("biaxial_theta_sh_n48.json", folder),
            _study("control_n48_near_field.json", folder),
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "theta_sh_biaxial_phi65_plastic_field" in out and "+1.32" in out
    assert "accepted for physics" in out


def test_the_biaxial_backend_study_reading_is_reproduced():
    """biaxial_backend_n48/plan.md, read on 2026-12-21 (291180e): D = +0.33 [-0.40, +1.06]
    (accepted); pooled with the control of biaxial_theta_sh/plan.md (2026-12-18, b43cbde):
    +0.47 +- 0.41 (indistinguishable)."""
    new = compare_backends(
        _study("exact.json", "biaxial_backend_n48"),
        _study("near_field.json", "biaxial_backend_n48"),
        limits=BIAXIAL_LIMITS,
    )
    old = compare_backends(
        _study("biaxial_theta_sh_n48.json", "biaxial_theta_sh"),
        _study("control_n48_near_field.json", "biaxial_theta_sh"),
        limits=BIAXIAL_LIMITS,
    )
    theta = {row["row"]: row for row in new}["theta_sh_biaxial_phi65"]
    assert theta["D"] == pytest.approx(0.332, abs=6e-4)
    assert (theta["low"], theta["high"]) == pytest.approx((-0.398, 1.061), abs=6e-4)
    assert theta["indistinguishable"] and theta["within_tolerance"]
    assert accepted(new, ("theta_sh_biaxial_phi65",))
    pooled = pooled_difference([row for row in new + old if row["row"] == "theta_sh_biaxial_phi65"])
    assert pooled["D"] == pytest.approx(0.472, abs=6e-4)
    assert pooled["se"] == pytest.approx(0.411, abs=6e-4)
    assert pooled["indistinguishable"] and pooled["n"] == 2
