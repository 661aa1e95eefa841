"""The fast-backend faithfulness study's pre-registered reading (studies/fast_backend_faithfulness):
paired block differences, their Student interval and the criterion, on constructed tables whose
answers are worked out by hand; its block commands name the plan's seeds and settings."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from studies.fast_backend_faithfulness import run as study


def test_student_quantiles_are_the_plans():
    assert study.student_quantile_95(15) == pytest.approx(1.753, abs=5e-4)
    assert study.student_quantile_95(7) == pytest.approx(1.895, abs=5e-4)


def test_paired_block_reading_by_hand():
    """Four blocks: angle differences 0.1, 0.3, -0.1, 0.1 (mean 0.1, sd 0.1633, se 0.08165,
    t(3) = 2.353): |D| + t se = 0.292 <= 0.75, faithful; a stress row whose exact mean is 6 and
    whose differences are 0.05 each (se 0) is 0.83 % of it: faithful at 1 %, and 0.07 (1.17 %)
    is not."""
    exact = [{"a": 50.0, "s": 6.0} for _ in range(4)]
    fast = [{"a": 50.0 + d, "s": 6.05} for d in (0.1, 0.3, -0.1, 0.1)]
    limits = {"a": ("absolute", 0.75), "s": ("relative", 0.01)}
    rows = {row["row"]: row for row in study.paired_blocks(exact, fast, limits, 4)}
    angle = rows["a"]
    assert angle["D"] == pytest.approx(0.1)
    assert angle["se"] == pytest.approx(math.sqrt(0.08 / 3) / 2)
    assert angle["t"] == pytest.approx(2.3534, abs=1e-4)
    assert angle["faithful"] is True and angle["indistinguishable"] is True
    assert rows["s"]["faithful"] is True and rows["s"]["limit"] == pytest.approx(0.06)
    worse = [{"a": 50.1, "s": 6.07} for _ in range(4)]
    assert study.paired_blocks(exact, worse, limits, 4)[1]["faithful"] is False


def test_missing_estimates_drop_the_block_and_too_few_blocks_are_not_measured():
    exact = [{"a": 1.0}, {"a": None}, {"a": 1.0}, {"a": 1.0}]
    fast = [{"a": 1.2}, {"a": 1.0}, {"a": None}, {"a": 1.4}]
    row = study.paired_blocks(exact, fast, {"a": ("absolute", 5.0)}, 3)[0]
    assert row["blocks"] == 2 and row["D"] == pytest.approx(0.3)
    assert row["faithful"] is None  # 2 blocks < the 3 the criterion needs
    shifted = study.paired_blocks(exact, fast, {"a": ("absolute", 5.0)}, 2)[0]
    assert shifted["faithful"] is True
    assert study.paired_blocks(exact, fast, {"a": None}, 2)[0]["faithful"] is None


def test_block_commands_carry_the_plans_seeds_and_settings():
    command = study.block_command("n48", "fast", 3, Path("/runs"), 2)
    text = " ".join(command)
    assert "--n 48" in text and "--seed 20012" in text and "--betas 0,15,30,45" in text
    for setting in study.FAST_SETTINGS:
        assert f"--set {setting}" in text
    exact = " ".join(study.block_command("n80", "exact", 7, Path("/runs"), 2))
    assert "--n 80" in exact and "--seed 21028" in exact and "--set" not in exact
    # the plan quotes the settings, seeds and limits it fixes
    plan = (study.FOLDER / "plan.md").read_text()
    for setting in study.FAST_SETTINGS:
        assert setting in plan
    assert "20000-20063" in plan and "21000-21031" in plan


def test_read_refuses_a_partial_study(tmp_path, monkeypatch):
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    path = study.block_path("n80", "exact", 0)
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps({"rows": []}))
    with pytest.raises(ValueError, match="missing"):
        study.read("n80")


def test_the_committed_n48_reading_is_reproduced_from_its_block_tables():
    """The plan's n48 result (read once, 2026-12-24) follows from the 32 committed block tables
    by the committed reading: every row's D, se and verdict, and the size's verdict."""
    committed = json.loads((study.FOLDER / "n48" / "reading.json").read_text())
    again = study.read("n48")
    assert again["faithful"] is committed["faithful"] is True
    for row, expected in zip(again["rows"], committed["rows"], strict=True):
        assert row["row"] == expected["row"] and row["blocks"] == expected["blocks"] == 16
        for key in ("D", "se", "low", "high", "limit"):
            assert row[key] == pytest.approx(expected[key], rel=1e-12, abs=1e-12), key
        assert row["faithful"] is expected["faithful"] is True


def test_a_knob_arm_is_the_fast_backend_with_one_setting_changed():
    """The amendment's arms: the fast settings with the knob's own replacing those it names,
    nothing else; each knob setting is valid for the model (the probing's separation bound) and
    quoted by the plan; each runs at its own sizes only (the first three at n80, the far-field
    arm on the fresh seeds, the re-solve arm on the fresh seeds and at n48)."""
    from mcepm.sim.parameters import RunParameters

    assert study.arm_settings("exact") == () and study.arm_settings("fast") == study.FAST_SETTINGS
    for arm, knob in study.KNOB_ARMS.items():
        settings = study.arm_settings(arm)
        names = [s.split("=")[0] for s in settings]
        fast_names = {s.split("=")[0] for s in study.FAST_SETTINGS}
        assert len(names) == len(set(names))
        assert set(names) == fast_names | {s.split("=")[0] for s in knob}
        assert set(knob) <= set(settings)
        assert set(settings) - set(knob) == {
            s
            for s in study.FAST_SETTINGS
            if s.split("=")[0] not in dict(k.split("=") for k in knob)
        }
        changes = {}
        for setting in settings:
            name, value = setting.split("=")
            key = name.replace(".", "__")
            changes[key] = (
                int(value)
                if key in ("dynamics__far_field_interval", "dynamics__resolve_interval")
                else value
                if not value.replace(".", "").isdigit()
                else float(value)
            )
        RunParameters().replace(**changes)  # a valid configuration
        for size in study.KNOB_SIZES[arm]:
            first = study.SIZES[size][2]
            command = " ".join(study.block_command(size, arm, 2, Path("/runs"), 1))
            assert f"--seed {first + 8}" in command
            assert all(f"--set {s}" in command for s in settings)
        elsewhere = [size for size in study.SIZES if size not in study.KNOB_SIZES[arm]]
        assert elsewhere
        with pytest.raises(ValueError, match="runs at"):
            study.block_command(elsewhere[0], arm, 0, Path("/runs"), 1)
    assert set(study.KNOB_SIZES) == set(study.KNOB_ARMS)
    assert study.SIZES["n80_fresh"][:3] == (80, 16, 31000)
    plan = (study.FOLDER / "plan.md").read_text()
    for arm, knob in study.KNOB_ARMS.items():
        assert arm in plan and all(setting in plan for setting in knob)
    with pytest.raises(ValueError, match="arm must be one of"):
        study.arm_settings("fast_everything")


def test_the_knob_reading_pairs_each_arm_with_the_exact_and_the_fast_tables(tmp_path, monkeypatch):
    """Constructed n80 tables: theta_sh exact 60, fast 61 in every block, a knob arm at 60 + the
    block's small scatter: knob - exact is its scatter's mean, knob - fast that less 1; theta_max
    equal in every arm."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    blocks = study.SIZES["n80"][1]
    scatter = [0.1, -0.1, 0.2, 0.0, -0.2, 0.1, 0.0, -0.1][:blocks]

    def write(arm, block, theta_sh):
        path = study.block_path("n80", arm, block)
        path.parent.mkdir(parents=True, exist_ok=True)
        rows = [
            {"name": "theta_max_phi65", "measured": 50.0},
            {"name": "theta_sh_phi65", "measured": theta_sh},
        ]
        path.write_text(json.dumps({"rows": rows}))

    for b in range(blocks):
        write("exact", b, 60.0)
        write("fast", b, 61.0)
        for arm in study.FIRST_KNOBS:
            write(arm, b, 60.0 + scatter[b])
    result = study.read_knobs("n80")
    mean = sum(scatter) / blocks
    assert set(result["knobs"]) == set(study.FIRST_KNOBS)
    for arm in study.FIRST_KNOBS:
        knob = result["knobs"][arm]
        vs_exact = {row["row"]: row for row in knob["vs_exact"]}
        vs_fast = {row["row"]: row for row in knob["vs_fast"]}
        assert vs_exact["theta_sh_phi65"]["D"] == pytest.approx(mean)
        assert vs_fast["theta_sh_phi65"]["D"] == pytest.approx(mean - 1.0)
        assert vs_exact["theta_max_phi65"]["D"] == 0.0 and vs_exact["theta_max_phi65"]["se"] == 0.0
        assert vs_fast["theta_sh_phi65"]["limit"] is None
        assert vs_exact["theta_sh_phi65"]["limit"] == 1.5
    study.block_path("n80", "fast_flush4", 0).unlink()
    with pytest.raises(ValueError, match="missing"):
        study.read_knobs("n80")


def _write_table(size, arm, block, theta_sh, theta_max=50.0):
    path = study.block_path(size, arm, block)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [
        {"name": "theta_max_phi65", "measured": theta_max},
        {"name": "theta_sh_phi65", "measured": theta_sh},
        {"name": "sigma_y_p8", "measured": 6.4},
        {"name": "peak_strain_p8", "measured": 1.2},
    ]
    path.write_text(json.dumps({"rows": rows}))


SCATTER = [0.1, -0.1, 0.2, 0.0, -0.2, 0.1, 0.0, -0.1, 0.15, -0.15, 0.05, -0.05, 0.1, -0.1, 0.0, 0.0]


@pytest.mark.parametrize(
    "fast, far, earlier_fast, replicates, far_field, verdicts",
    [
        # the shift replicates and the finite-element far field removes it
        (61.0, 60.0, 61.0, True, "carries the shift", False),
        # the shift replicates with the finite-element far field too
        (61.0, 61.0, 61.0, True, "not the continuum far field's", False),
        # no shift on the fresh seeds nor before: theta_sh verdicts may be carried
        (60.0, 60.0, 60.0, False, "not resolved", True),
        # no shift on the fresh seeds but one before: the pooled interval excludes 0
        (60.0, 60.0, 61.5, False, "not resolved", False),
        # a shift below the exact model's is no replicate; a far arm below it resolves nothing
        (59.0, 59.0, 60.0, False, "not resolved", False),
    ],
)
def test_the_second_amendments_reading_by_its_rules(
    tmp_path, monkeypatch, fast, far, earlier_fast, replicates, far_field, verdicts
):
    """Constructed tables: exact theta_sh 60 in every block, the other arms at the value given
    plus a block scatter (the far arm with the opposite scatter, so fast - far is resolved only
    where the values differ); the rules of the plan's second amendment."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    for b in range(study.SIZES["n80_fresh"][1]):
        _write_table("n80_fresh", "exact", b, 60.0)
        _write_table("n80_fresh", "fast", b, fast + SCATTER[b])
        _write_table("n80_fresh", study.FAR_FIELD_ARM, b, far - SCATTER[b])
    for b in range(study.SIZES["n80"][1]):
        _write_table("n80", "exact", b, 60.0)
        _write_table("n80", "fast", b, earlier_fast + SCATTER[b])
    result = study.read_fresh("n80_fresh")
    assert result["replicates"] is replicates
    assert result["far_field"] == far_field
    assert result["theta_sh_verdicts"] is verdicts
    pooled = {row["row"]: row for row in result["pooled_fast_vs_exact"]}
    assert pooled["theta_sh_phi65"]["blocks"] == 24
    fresh = {row["row"]: row for row in result["fast_vs_exact"]}
    assert fresh["theta_sh_phi65"]["limit"] == 1.5 and fresh["sigma_y_p8"]["limit"] is None
    # criteria only where the plan has them: the pooled and the far-field rows are read by rules
    assert (
        pooled["theta_sh_phi65"]["limit"] is None and pooled["theta_sh_phi65"]["faithful"] is None
    )
    assert all(row["limit"] is None for row in result["far_vs_exact"] + result["fast_vs_far"])
    with pytest.raises(ValueError, match="n80_fresh"):
        study.read_fresh("n80")
    study.block_path("n80_fresh", study.FAR_FIELD_ARM, 3).unlink()
    with pytest.raises(ValueError, match="missing"):
        study.read_fresh("n80_fresh")


def test_the_second_amendments_rules_give_no_verdict_below_the_least_block_count(
    tmp_path, monkeypatch
):
    """Three fresh blocks without a far-arm estimate of theta_sh leave 13 of 16 (the least is
    14): the far-field rule is not measured and no theta_sh verdict is allowed, whatever the
    values; the replicate with all 16 blocks is still read."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    for b in range(study.SIZES["n80_fresh"][1]):
        _write_table("n80_fresh", "exact", b, 60.0)
        _write_table("n80_fresh", "fast", b, 60.0 + SCATTER[b])
        far = None if b < 3 else 60.0 - SCATTER[b]
        _write_table("n80_fresh", study.FAR_FIELD_ARM, b, far)
    for b in range(study.SIZES["n80"][1]):
        _write_table("n80", "exact", b, 60.0)
        _write_table("n80", "fast", b, 60.0 + SCATTER[b])
    result = study.read_fresh("n80_fresh")
    far = {row["row"]: row for row in result["far_vs_exact"]}
    assert far["theta_sh_phi65"]["blocks"] == 13
    assert result["far_field"] == "not measured"
    assert result["replicates"] is False and result["theta_sh_verdicts"] is True
    for b in range(3):  # the fresh fast arm short too: the replicate is not measured either
        _write_table("n80_fresh", "fast", b, None)
    result = study.read_fresh("n80_fresh")
    assert result["replicates"] is None and result["theta_sh_verdicts"] is False


@pytest.mark.parametrize(
    "resolve, fast, late, faithful",
    [
        # the re-solves every 50 sub-steps remove the fast backend's shift
        (60.0, 61.0, "carries the shift", True),
        # they do not: the arm keeps the shift (beyond the trend limit)
        (61.6, 61.6, "does not carry it", False),
        # neither the arm nor the fast backend differs from the exact model
        (60.0, 60.0, "not resolved", True),
    ],
)
def test_the_third_amendments_reading_by_its_rules(
    tmp_path, monkeypatch, resolve, fast, late, faithful
):
    """Constructed tables at both sizes: exact theta_sh 60, the re-solve arm and the fast arm at
    the values given plus a block scatter (opposite signs, so fast - resolve is resolved only
    where the values differ); the late-scatter rule at n80_fresh, faithfulness at both sizes."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    for size in ("n80_fresh", "n48"):
        for b in range(study.SIZES[size][1]):
            _write_table(size, "exact", b, 60.0)
            _write_table(size, "fast", b, fast + SCATTER[b])
            _write_table(size, study.RESOLVE_ARM, b, resolve - SCATTER[b])
    result = study.read_resolve("n80_fresh")
    assert result["late_scatter"] == late and result["faithful"] is faithful
    rows = {row["row"]: row for row in result["resolve_vs_exact"]}
    assert rows["theta_sh_phi65"]["limit"] == 1.5
    assert all(row["limit"] is None for row in result["fast_vs_resolve"])
    small = study.read_resolve("n48")
    assert "late_scatter" not in small
    rows = {row["row"]: row for row in small["resolve_vs_exact"]}
    assert rows["theta_sh_phi65"]["limit"] == 0.75
    assert small["faithful"] is (resolve == 60.0)
    with pytest.raises(ValueError, match="n80_fresh and n48"):
        study.read_resolve("n80")
