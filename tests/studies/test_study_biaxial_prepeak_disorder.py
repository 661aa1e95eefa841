"""The prepared-disorder study's pre-registered reading (studies/biaxial_prepeak_disorder): the pick
rule on the pre-peak pairs alone, the realized-spread and strength arithmetic, on constructed
tables whose answers are worked out by hand; the refusal to read angles before the pick is
recorded; the cells' runs are the angle command's; the preparation replay is the preparation."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from studies.biaxial_prepeak_disorder import run as study

# ---- constructed tables -------------------------------------------------------------------------


def _run(seed, pairs, *, starts=None, q_peak=40.0, q_r=14.0, s_r=28.0, dev_sd=0.6, halved=0.0):
    """A run record of a cell table with every key the reading uses."""
    return {
        "seed": seed,
        "activity": {
            "pairs": pairs,
            "starts": pairs // 2 if starts is None else starts,
            "nonempty_bins": 3,
            "avalanches_in_window": 3,
            "window_starts_before_peak": 10,
            "sample_starts_before_peak": 12,
            "peak_strain_over_eps_y": 1.0,
            "first_avalanche_over_eps_y": 0.3,
        },
        "prepared": {
            "dev_sd": dev_sd,
            "tau_sd": 0.4,
            "p_sd": 0.3,
            "tau_max": 2.0,
            "margin_min": 5.0,
            "offender_fraction": halved,
            "global_halvings": 0,
        },
        "strength": {
            "q_peak": q_peak,
            "q_r": q_r,
            "phi_r_secant_deg": study.secant_phi_deg(q_r, s_r),
            "peak_strain_over_eps_y": 1.0,
        },
    }


def _cell(value, pairs, **changes):
    """A cell table of ``value``: one run per seed of the plan with these pairs."""
    runs = []
    for k, (seed, p) in enumerate(zip(study.SEEDS, pairs, strict=True)):
        per_run = {key: v[k] if isinstance(v, list) else v for key, v in changes.items()}
        runs.append(_run(seed, p, **per_run))
    return {"stress_spread": value, "runs": runs}


def _write(path, document):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(document))


#: Pairs per run of the constructed scan: Q = 4 x median = 40, 1200, 2400, 4000, 4000, 8000.
SCAN_PAIRS = {
    1.0: [0, 0, 5, 10, 10, 20, 30, 900],
    1.5: [0, 0, 10, 200, 400, 500, 900, 5000],
    2.0: [100, 200, 500, 600, 600, 700, 800, 900],
    2.6: [1000] * 8,
    3.5: [1000] * 8,
    5.0: [2000] * 8,
}


@pytest.fixture
def scan(tmp_path, monkeypatch):
    """A complete constructed scan in a temporary study folder (7.0 dropped by the preparation)."""
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    _write(study.prepared_path(), {"dropped": [7.0], "records": []})
    for value, pairs in SCAN_PAIRS.items():
        dev_sd = 0.6 * value if value <= 2.0 else 1.5
        _write(study.cell_path(value), _cell(value, pairs, dev_sd=dev_sd))
    return tmp_path


def _angle_table(value, cell, *, pairs_offset=0):
    pairs = sum(r["activity"]["pairs"] for r in cell["runs"]) + pairs_offset
    starts = sum(r["activity"]["starts"] for r in cell["runs"])
    return {
        "preset": {
            "biaxial_n": 48,
            "biaxial_samples": 8,
            "seed": 22000,
            "overrides": [["preparation.stress_spread", value]],
        },
        "run_errors": [],
        "rows": [
            {
                "name": "theta_max_biaxial_phi65",
                "theory": 51.55,
                "measured": 51.0,
                "ci_low": 50.0,
                "ci_high": 52.0,
                "check": True,
                "passed": True,
                "details": {"n_pairs": pairs, "n_events": starts},
            },
            {
                "name": "theta_sh_biaxial_phi65",
                "theory": 58.47,
                "measured": 60.0,
                "ci_low": None,
                "ci_high": None,
                "check": True,
                "passed": None,
                "details": {},
            },
        ],
        "verdicts": {"theta_max_biaxial_phi65": {"verdict": "PASS", "expected": None}},
    }


# ---- the plan's constants and runs --------------------------------------------------------------


def test_the_constants_are_the_plans():
    from mcepm.validation.observables.run_analysis import AnalysisSettings

    assert study.VALUES == (1.0, 1.5, 2.0, 2.6, 3.5, 5.0, 7.0)
    assert study.SEEDS == tuple(range(22000, 22008))
    assert (study.PAIRS_THRESHOLD, study.BLOCK_RUNS) == (2400, 4)
    settings = AnalysisSettings()
    assert study.ROW_MIN_PAIRS == settings.min_pairs
    assert settings.window_frac == (0.25, 1.0)  # the row's window the pick counts in
    plan = (study.FOLDER / "plan.md").read_text()
    for text in ("1.0, 1.5, 2.0, 2.6, 3.5, 5.0, 7.0", "22000-22007", "T = 2400", "--biaxial-n 48"):
        assert text in plan


def test_a_cells_runs_are_those_of_its_angle_command():
    """make runs the 8 parameter sets that ``mcepm validate`` plans from the angle command (the
    same run files); ``--only biaxial`` would plan 68."""
    from mcepm.cli.analysis_commands import parse_assignment
    from mcepm.sim.parameters import yield_strain_multiple
    from mcepm.sim.simulation import parameters_hash
    from mcepm.validation.suite.plan import plan_runs
    from mcepm.validation.suite.validate import suite_preset

    command = study.angle_command(2.6, study.FOLDER, 1)
    text = " ".join(command)
    for token in (
        "validate --preset quick",
        "--only theta_max_biaxial_phi65,theta_sh_biaxial_phi65",
        "--biaxial-n 48",
        "--samples 8",
        "--seed 22000",
        "--set preparation.stress_spread=2.6",
    ):
        assert token in text
    assignment = command[command.index("--set") + 1]
    cli = suite_preset(
        "quick", samples=8, biaxial_n=48, seed=22000, overrides=(parse_assignment(assignment),)
    )
    cli_runs = [
        s.parameters for s in plan_runs(cli, ["theta_max_biaxial_phi65", "theta_sh_biaxial_phi65"])
    ]
    ours = study.cell_parameters(2.6)
    assert [parameters_hash(p) for p in ours] == [parameters_hash(p) for p in cli_runs]
    assert [p.seed for p in ours] == list(study.SEEDS)
    for p in ours:
        assert (p.mesh.geometry, p.mesh.n, p.material.phi_deg, p.loading.pressure) == (
            "biaxial",
            48,
            65.0,
            8.0,
        )
        assert p.preparation.stress_spread == 2.6
        assert p.loading.strain_max == pytest.approx(yield_strain_multiple(p, 1.5))
    # the pick is the presets' preparation (mcepm.sim.presets.BIAXIAL_STRESS_SPREAD) since it was
    # made: the pick's cell has the same runs as the plan without --set
    default = suite_preset("quick", samples=8, biaxial_n=48, seed=22000)
    assert [parameters_hash(p) for p in study.cell_parameters(2.0)] == [
        parameters_hash(s.parameters) for s in plan_runs(default, ["theta_max_biaxial_phi65"])
    ]
    # "biaxial" (every biaxial family) would plan the two cases, the envelope and the round trip
    # (8 + 3 x 4 runs for each of its two held-out cases)
    assert len(plan_runs(study.suite_plan(2.6), ["biaxial"])) == 8 + 8 + 3 * 4 + 2 * (8 + 3 * 4)


# ---- the pick -----------------------------------------------------------------------------------


def test_median_and_the_block_statistic_by_hand():
    """Pairs 0, 0, 10, 200, 400, 500, 900, 5000: median (200 + 400) / 2 = 300, Q = 4 x 300 = 1200
    < 2400 (4 x mean = 4 x 876.25 = 3505 would qualify: one large avalanche does not carry a
    cell)."""
    pairs = [5000, 0, 10, 900, 200, 0, 500, 400]
    assert study.median(pairs) == 300.0
    assert study.median([3, 1, 2]) == 2.0
    cell = study.pick_setting({1.5: pairs})["cells"][0]
    assert cell["pairs_median"] == 300.0 and cell["pairs_per_block"] == 1200.0
    assert cell["qualifies"] is False
    assert 4 * sum(pairs) / 8 == 3505.0
    with pytest.raises(ValueError):
        study.median([])


def test_the_pick_is_the_smallest_qualifying_value():
    """Q = 40, 1200, 2400, 4000, 4000, 8000: 2.0 reaches T exactly and is picked; every larger
    value qualifies; the row's floor 100 is first reached at 1.5; the largest Q is at 5.0."""
    pick = study.pick_setting(SCAN_PAIRS)
    assert [c["pairs_per_block"] for c in pick["cells"]] == [40, 1200, 2400, 4000, 4000, 8000]
    assert pick["pick"] == 2.0 and pick["qualifying"] == [2.0, 2.6, 3.5, 5.0]
    assert pick["every_larger_qualifies"] is True
    assert pick["floor_value"] == 1.5
    assert pick["largest"] == {"stress_spread": 5.0, "pairs_per_block": 8000.0}


def test_a_non_monotone_scan_keeps_the_smallest_and_says_so():
    pick = study.pick_setting({1.0: [700] * 8, 2.0: [500] * 8, 3.0: [900] * 8})
    assert pick["pick"] == 1.0 and pick["qualifying"] == [1.0, 3.0]
    assert pick["every_larger_qualifies"] is False


def test_no_qualifying_value_picks_nothing():
    pick = study.pick_setting({1.0: [0] * 8, 2.0: [100] * 8, 3.0: [100] * 8})
    assert pick["pick"] is None and pick["qualifying"] == []
    assert pick["every_larger_qualifies"] is None
    # the largest Q (400, a tie) is reported at the smaller value
    assert pick["largest"] == {"stress_spread": 2.0, "pairs_per_block": 400.0}
    assert pick["floor_value"] == 2.0
    assert study.pick_setting({1.0: [0] * 8})["floor_value"] is None


def test_the_pick_reads_the_pairs_alone():
    """Tables that differ in everything but the pairs give the same pick; the pick reads nothing
    else of a run (a run holding only its seed and pairs is enough)."""
    a = {v: _cell(v, p) for v, p in SCAN_PAIRS.items()}
    b = {
        v: _cell(v, p, q_peak=10.0 * v, q_r=1.0, s_r=2.0, dev_sd=9.0, halved=0.5, starts=0)
        for v, p in SCAN_PAIRS.items()
    }
    assert study.pick_from_tables(a) == study.pick_from_tables(b)
    bare = {
        v: {
            "runs": [
                {"seed": s, "activity": {"pairs": x}} for s, x in zip(study.SEEDS, p, strict=True)
            ]
        }
        for v, p in SCAN_PAIRS.items()
    }
    assert study.pick_from_tables(bare) == study.pick_from_tables(a)
    shifted = {**SCAN_PAIRS, 2.0: [0] * 8}
    assert study.pick_setting(shifted)["pick"] == 2.6
    with pytest.raises(ValueError, match="seeds"):
        study.activity_columns({"runs": [{"seed": 1, "activity": {"pairs": 0}}]})


# ---- the arithmetic of the reported numbers -----------------------------------------------------


def test_prepared_statistics_by_hand():
    """Four elements at p = 8: sigma = +-1, sigma_xy = +-2 (zero means): var 1 and 4, so dev_sd =
    sqrt(5 / 2) = 1.5811 and tau_m = sqrt(5) everywhere (tau_sd 0); in units of c_mean = 2:
    0.7906. phi = 30: S = 8 sin 30 + c cos 30 = 4 at c = 0, so min(S - tau) = (4 - sqrt 5) / 2.
    Halved elements 1 and 3: area fraction 1/2 with equal areas, (1 + 3) / 6 with areas 1, 1, 1,
    3."""
    from mcepm.sim.parameters import MaterialParameters

    material = MaterialParameters(phi_deg=30.0, cohesion_mean=2.0)
    sigma = np.array([1.0, -1.0, 1.0, -1.0])
    stress = np.array([-8.0 + sigma, -8.0 - sigma, np.array([2.0, 2.0, -2.0, -2.0])])
    cohesion = np.array([1.0, 1.0, 1.0, 0.0])
    halvings = np.array([0, 1, 0, 2])
    out = study.prepared_statistics(
        stress, cohesion, np.ones(4), material, halvings=halvings, global_halvings=0, rounds=3
    )
    assert out["dev_sd"] == pytest.approx(math.sqrt(2.5) / 2)
    assert out["sigma_sd"] == pytest.approx(0.5) and out["sigma_xy_sd"] == pytest.approx(1.0)
    assert out["tau_sd"] == pytest.approx(0.0, abs=1e-12) and out["p_sd"] == pytest.approx(0.0)
    assert out["tau_mean"] == pytest.approx(math.sqrt(5) / 2)
    assert out["margin_min"] == pytest.approx((4.0 - math.sqrt(5)) / 2)
    assert out["offender_fraction"] == pytest.approx(0.5)
    assert (out["halvings_max"], out["global_halvings"], out["rounds"]) == (2, 0, 3)
    weighted = study.prepared_statistics(
        stress,
        cohesion,
        np.array([1.0, 1.0, 1.0, 3.0]),
        material,
        halvings=halvings,
        global_halvings=0,
        rounds=3,
    )
    assert weighted["offender_fraction"] == pytest.approx(4.0 / 6.0)
    assert study.same_statistics(out, dict(out, dev_sd=out["dev_sd"] * (1 + 1e-12)))
    assert not study.same_statistics(out, dict(out, dev_sd=out["dev_sd"] * 1.001))
    assert not study.same_statistics(out, dict(out, rounds=4))


def test_the_prepeak_window_is_the_rows():
    """[0.25 eps_y, min(eps_y, strain_peak (1 - 1e-9))): a brittle run ends at eps_y, a run that
    softens before its peak ends at eps_y too (before its peak), a peak below eps_y cuts it."""
    assert study.prepeak_window(10.0, 10.001) == (2.5, 10.0)
    assert study.prepeak_window(10.0, 12.0) == (2.5, 10.0)
    lo, hi = study.prepeak_window(10.0, 8.0)
    assert lo == 2.5 and hi == pytest.approx(8.0) and hi < 8.0
    strains = np.array([1.0, 2.5, 3.0, 9.99, 10.0, 11.0])
    assert study.count_in(strains, 2.5, 10.0) == 3
    assert study.count_in(strains, 2.5, 10.0, np.array([1, 1, 0, 1, 1, 1], dtype=bool)) == 2
    assert study.count_in(strains, -math.inf, 10.0) == 4


def test_strength_and_paired_differences_by_hand():
    """q_peak 40 + k at s = 1.0 (mean 43.5, sd sqrt 6, se sqrt(6 / 8)); at s = 2.6 q_peak =
    36 + k + 0.5 (-1)^k: paired D = -4 + 0.5 (-1)^k, mean -4, se = 0.5 sqrt(8/7) / sqrt 8 =
    0.5 / sqrt 7. q_r / s_r = 1/2 gives phi_r = 30 deg."""
    ks = list(range(8))
    tables = {
        1.0: _cell(1.0, [0] * 8, q_peak=[40.0 + k for k in ks]),
        2.6: _cell(2.6, [0] * 8, q_peak=[36.0 + k + 0.5 * (-1) ** k for k in ks]),
    }
    rows = {r["stress_spread"]: r for r in study.strength_summary(tables)}
    reference = rows[1.0]["q_peak"]
    assert reference["mean"] == pytest.approx(43.5)
    assert reference["se"] == pytest.approx(math.sqrt(6.0 / 8.0))
    difference = rows[2.6]["q_peak_vs_reference"]
    assert difference["mean"] == pytest.approx(-4.0)
    assert difference["se"] == pytest.approx(0.5 / math.sqrt(7.0))
    assert difference["low"] == pytest.approx(-4.0 - 1.6448536 * 0.5 / math.sqrt(7.0))
    assert rows[1.0]["phi_r_secant_deg"]["mean"] == pytest.approx(30.0)
    assert rows[1.0]["q_peak_vs_reference"]["mean"] == pytest.approx(0.0)
    assert study.strength_summary({2.6: tables[2.6]})[0]["q_peak_vs_reference"] is None


def test_the_reported_activity_and_preparation_by_hand(scan):
    tables = study.load_cells()
    assert sorted(tables) == [1.0, 1.5, 2.0, 2.6, 3.5, 5.0]  # 7.0 dropped
    activity = {r["stress_spread"]: r for r in study.activity_summary(tables)}
    row = activity[1.5]
    assert row["pairs_per_block_mean"] == 3505.0
    assert row["block_pairs"] == [0 + 0 + 10 + 200, 400 + 500 + 900 + 5000]
    assert row["pooled_pairs"] == 7010 and row["pooled_starts"] == sum(
        p // 2 for p in SCAN_PAIRS[1.5]
    )
    preparation = {r["stress_spread"]: r for r in study.preparation_summary(tables)}
    assert preparation[2.0]["linear_ratio"] == pytest.approx(1.0)  # dev_sd = 0.6 s
    assert preparation[5.0]["linear_ratio"] == pytest.approx(1.5 / (5.0 * 0.6))


# ---- the order: the pick before any angle -------------------------------------------------------


def test_the_reading_refuses_angles_before_the_pick_and_prints_the_pick_first(scan, capsys):
    result = study.read(False)
    assert result["pick"]["pick"] == 2.0 and "angles" not in result
    with pytest.raises(ValueError, match="no pick is recorded"):
        study.read(True)
    with pytest.raises(ValueError, match="no pick is recorded"):
        study.make_angles(scan / "runs", 1)
    recorded = study.record_pick()
    assert recorded["pick"] == 2.0 and set(recorded["cell_tables"]) == {
        study.label(v) for v in SCAN_PAIRS
    }
    with pytest.raises(ValueError, match="angle tables missing"):
        study.read(True)
    tables = study.load_cells()
    for value, cell in tables.items():
        offset = 1 if value == 3.5 else 0
        _write(study.angle_path(value), _angle_table(value, cell, pairs_offset=offset))
    result = study.read(True)
    angles = {r["stress_spread"]: r for r in result["angles"]}
    assert angles[2.0]["same_runs"] is True and angles[3.5]["same_runs"] is False
    assert angles[2.0]["theta_max_biaxial_phi65"]["verdict"] == "PASS"
    assert angles[2.0]["theta_sh_biaxial_phi65"]["verdict"] == "INCONCLUSIVE"
    assert angles[2.0]["theta_sh_biaxial_phi65_plastic_field"] is None
    study._report(dict(result, action="read"), None)
    printed = capsys.readouterr().out
    assert printed.index("pick: stress_spread = 2.0") < printed.index("angles (after")
    study._report(dict(study.read(False), action="read"), None)
    printed = capsys.readouterr().out
    assert "51.00" not in printed and "angles: not read" in printed


def test_the_pick_is_recorded_once(scan):
    first = study.record_pick()
    assert study.record_pick()["pick"] == first["pick"]  # the same tables: left as it is
    changed = json.loads(study.cell_path(2.0).read_text())
    changed["runs"][0]["activity"]["pairs"] += 1  # same pick (median unchanged), other table
    _write(study.cell_path(2.0), changed)
    with pytest.raises(ValueError, match="recorded once"):
        study.record_pick()
    with pytest.raises(ValueError, match="recorded once"):
        study.read(True)


def test_an_angle_table_of_another_plan_is_refused(scan):
    study.record_pick()
    tables = study.load_cells()
    for value, cell in tables.items():
        table = _angle_table(value, cell)
        if value == 2.6:
            table["preset"]["biaxial_n"] = 24
        _write(study.angle_path(value), table)
    with pytest.raises(ValueError, match="not the plan's table"):
        study.read(True)


def test_read_and_make_refuse_a_partial_scan(tmp_path, monkeypatch):
    monkeypatch.setattr(study, "FOLDER", tmp_path)
    with pytest.raises(ValueError, match="prepared"):
        study.read(False)
    _write(study.prepared_path(), {"dropped": [], "records": []})
    _write(study.cell_path(1.0), _cell(1.0, [0] * 8))
    with pytest.raises(ValueError, match="missing"):
        study.read(False)
    with pytest.raises(ValueError, match="--value"):
        study.make(tmp_path / "runs", 1, only=1.2)


def test_the_command_line_reads_and_refuses_bad_options(scan, capsys):
    out = scan / "reading.json"
    assert study.main(["read", "--json", str(out)]) == 0
    written = json.loads(out.read_text())
    assert written["pick"]["pick"] == 2.0 and "angles" not in written
    assert written["provenance"]["git_revision"]
    assert "pick: stress_spread = 2.0" in capsys.readouterr().out
    for argv in (["make"], ["angles"], ["read", "--workers", "0"], ["read", "--angles"]):
        with pytest.raises(SystemExit) as stopped:
            study.main(argv)
        assert stopped.value.code == 2


# ---- the preparation replay and the reconstruction check (a small biaxial sample) ---------------


def _small(**changes):
    from mcepm.sim.model import build_model
    from mcepm.sim.parameters import RunParameters

    parameters = RunParameters().replace(mesh__n=12, mesh__geometry="biaxial", seed=3, **changes)
    return build_model(parameters)


@pytest.mark.parametrize(
    "changes",
    [
        {"preparation__stress_spread": 1.0},
        {"preparation__stress_spread": 6.0},
        {"preparation__stress_spread": 1.0, "material__phi_deg": 0.0},
    ],
)
def test_the_replay_is_the_preparation(changes):
    from mcepm.sim.material import yield_function
    from mcepm.sim.preparation import LOCAL_HALVINGS, prepare

    model = _small(**changes)
    state, halvings, global_halvings, rounds = study.replay_preparation(model)
    reference = prepare(model, np.random.default_rng([model.parameters.seed, 1]))
    np.testing.assert_allclose(state.eigenstrain, reference.eigenstrain, rtol=1e-12, atol=1e-15)
    assert np.all(yield_function(state.stress, state.cohesion, model.parameters.material) < 0)
    local_rounds = min(rounds - 1, LOCAL_HALVINGS)
    assert rounds == 1 + local_rounds + global_halvings
    assert halvings.max(initial=0) <= local_rounds
    if changes["preparation__stress_spread"] == 6.0:  # tau ~ 0.7 x 6 against S >= 7.25
        assert halvings.sum() > 0


def test_the_reconstruction_check_compares_the_run_with_the_rebuild():
    from mcepm.sim.dynamics import strain_to_next_yield

    model = _small()
    prepared, _, _, _ = study.replay_preparation(model)
    increment, element = strain_to_next_yield(model, prepared)
    plastic = np.zeros(model.n_el)
    plastic[element] = 0.1
    eigenstrain = prepared.eigenstrain.copy()
    eigenstrain[:, element] += 0.01
    final = dataclasses.replace(prepared, plastic_strain=plastic, eigenstrain=eigenstrain)
    records = {"avalanche_strain": [increment], "avalanche_element": [element]}
    check = study.reconstruction_check(model, prepared, final, records)
    assert check == {
        "first_trigger_equal": True,
        "untouched_elements": model.n_el - 1,
        "untouched_equal": True,
    }
    other = (element + 1) % model.n_el
    wrong = {"avalanche_strain": [increment], "avalanche_element": [other]}
    assert study.reconstruction_check(model, prepared, final, wrong)["first_trigger_equal"] is False
    moved = eigenstrain.copy()
    moved[:, other] *= 1.01
    final = dataclasses.replace(final, eigenstrain=moved)
    assert study.reconstruction_check(model, prepared, final, records)["untouched_equal"] is False
