"""The biaxial part of the fast-backend faithfulness study (its fourth amendment): block commands
name the plan's seeds, settings and ledgers; the reading pairs block estimates (table rows and
the mean peak q of the block's ledger entries) and applies the plan's limits, on constructed
tables whose answers are worked out by hand."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from studies.fast_backend_faithfulness import biaxial as study


def test_blocks_cover_the_plans_seeds_once():
    for size, first, last in (("biaxial_n48", 41000, 41063), ("biaxial_n80", 42000, 42015)):
        _, blocks, _, _, _, _ = study.SIZES[size]
        seeds = [seed for block in range(blocks) for seed in study.block_seeds(size, block)]
        assert seeds == list(range(first, last + 1))
    with pytest.raises(ValueError, match="block must be in"):
        study.block_seeds("biaxial_n80", 8)


def test_block_commands_carry_the_plans_seeds_settings_and_ledgers():
    text = " ".join(study.block_command("biaxial_n48", "fast", 3, Path("/runs"), 2))
    assert "--biaxial-n 48" in text and "--seed 41012" in text and "--samples 4" in text
    assert "--only theta_sh_biaxial_phi65" in text and "--preset quick" in text
    assert f"--ledger {study.ledger_path('biaxial_n48', 'fast')}" in text
    for setting in study.BIAXIAL_FAST_SETTINGS:
        assert f"--set {setting}" in text
    exact = " ".join(study.block_command("biaxial_n80", "exact", 7, Path("/runs"), 1))
    assert "--biaxial-n 80" in exact and "--seed 42014" in exact and "--samples 2" in exact
    # the exact arm sets only its column cache, a speed setting that keeps the runs paired
    assert exact.count("--set") == 1 and "--set dynamics.cache_megabytes=7000" in exact
    assert "--set" not in " ".join(study.block_command("biaxial_n48", "exact", 0, Path("/r"), 1))
    plan = (study.FOLDER / "plan.md").read_text()
    for setting in study.BIAXIAL_FAST_SETTINGS:
        assert setting in plan
    assert "41000-41063" in plan and "42000-42015" in plan


def test_the_fast_settings_make_a_valid_biaxial_model():
    """Every setting of both arms is read by ``--set``'s parser and accepted by the parameters
    (the coarse factor and fit within their ranges, the probing's separation bound at
    R = 12 h)."""
    from mcepm.cli.analysis_commands import parse_assignment
    from mcepm.validation.suite.plan import _checked_overrides

    for size in study.SIZES:
        for arm in study.ARMS:
            pairs = [parse_assignment(s) for s in study.arm_settings(size, arm)]
            assert _checked_overrides(pairs) == tuple(pairs)


def _entry(tmp_path: Path, seed: int, peak: float, run_number: int | None = None) -> None:
    """A committed ledger entry (biaxial_backend_n48's) with its seed, peak and run name
    changed."""
    source = sorted((study.FOLDER.parent / "biaxial_backend_n48" / "ledger").glob("run-*.json"))[0]
    document = json.loads(source.read_text())
    document["parameters"]["seed"] = seed
    document["summary"]["sigma_peak"] = peak
    run = f"run-{seed if run_number is None else run_number:016x}"
    document["run"] = run
    digest = source.name.rpartition("-a")[2]
    (tmp_path / f"{run}-a{digest}").write_text(json.dumps(document))


def test_peak_q_is_read_from_the_ledger_entries_by_seed(tmp_path):
    _entry(tmp_path, 41000, 30.5)
    _entry(tmp_path, 41001, 31.5)
    assert study.peak_q_by_seed(tmp_path) == {41000: 30.5, 41001: 31.5}
    _entry(tmp_path, 41001, 31.5, run_number=7)  # another run of the same seed
    with pytest.raises(ValueError, match="two entries of seed"):
        study.peak_q_by_seed(tmp_path)


def _write_block(size, arm, block, theta_sh, band):
    path = study.block_path(size, arm, block)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = [
        {"name": "theta_sh_biaxial_phi65", "measured": theta_sh},
        {"name": "theta_sh_biaxial_phi65_plastic_field", "measured": band},
    ]
    path.write_text(json.dumps({"rows": rows, "runtime_s": 100.0}))


def test_the_reading_by_hand(tmp_path, monkeypatch):
    """biaxial_n80 (8 blocks of 2): theta_sh differences alternate +0.5 / -0.1 (D = 0.2, sd
    0.3207, se 0.1134, t(7) = 1.895: |D| + t se = 0.415 <= 1.5, faithful); the final band is
    +2 in every block (se 0: not faithful); peak q 1 % higher in every run, no criterion at the
    trend size; the size is not faithful."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    peaks = {"exact": {}, "fast": {}}
    for block in range(8):
        shift = 0.5 if block % 2 == 0 else -0.1
        _write_block("biaxial_n80", "exact", block, 60.0, 58.0)
        _write_block("biaxial_n80", "fast", block, 60.0 + shift, 60.0)
        for seed in study.block_seeds("biaxial_n80", block):
            peaks["exact"][seed] = 30.0 + block
            peaks["fast"][seed] = 1.01 * (30.0 + block)
    monkeypatch.setattr(study, "peak_q_by_seed", lambda folder: peaks[folder.parent.name])
    result = study.read("biaxial_n80")
    rows = {row["row"]: row for row in result["rows"]}
    theta = rows["theta_sh_biaxial_phi65"]
    assert theta["blocks"] == 8 and theta["D"] == pytest.approx(0.2)
    assert theta["se"] == pytest.approx(0.32071349 / 8**0.5, rel=1e-6)
    assert theta["t"] == pytest.approx(1.8946, abs=1e-4) and theta["faithful"] is True
    assert rows["theta_sh_biaxial_phi65_plastic_field"]["D"] == pytest.approx(2.0)
    assert rows["theta_sh_biaxial_phi65_plastic_field"]["faithful"] is False
    assert rows["peak_q"]["D"] == pytest.approx(0.01 * 33.5)
    assert rows["peak_q"]["faithful"] is None and rows["peak_q"]["limit"] is None
    assert result["faithful"] is False
    assert result["table_runtime_s"] == {"exact": 800.0, "fast": 800.0}


def test_peak_q_has_the_relative_limit_at_the_resolution_size(tmp_path, monkeypatch):
    """biaxial_n48: peak q 0.5 % higher in every run is faithful (limit 1 % of the exact mean),
    1.5 % is not; a block whose run has no ledger entry stops the reading."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    for block in range(16):
        _write_block("biaxial_n48", "exact", block, 60.0, 58.0)
        _write_block("biaxial_n48", "fast", block, 60.1, 58.1)
    seeds = [s for b in range(16) for s in study.block_seeds("biaxial_n48", b)]
    for factor, faithful in ((1.005, True), (1.015, False)):
        peaks = {"exact": dict.fromkeys(seeds, 30.0), "fast": dict.fromkeys(seeds, 30.0 * factor)}
        monkeypatch.setattr(study, "peak_q_by_seed", lambda folder, p=peaks: p[folder.parent.name])
        result = study.read("biaxial_n48")
        peak = next(row for row in result["rows"] if row["row"] == "peak_q")
        assert peak["limit"] == pytest.approx(0.3) and peak["faithful"] is faithful
        assert result["faithful"] is faithful
    peaks["fast"].pop(seeds[5])
    with pytest.raises(ValueError, match="no entry of seeds"):
        study.read("biaxial_n48")


def test_read_refuses_a_partial_study(tmp_path, monkeypatch):
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    _write_block("biaxial_n80", "exact", 0, 60.0, 58.0)
    with pytest.raises(ValueError, match="missing"):
        study.read("biaxial_n80")
    with pytest.raises(ValueError, match="size must be one of"):
        study.read("n80")
