"""Planning of the validation suite, estimator biases on ideal lobes, degenerate-input guards."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.cli import main
from mcepm.cli.analysis_commands import parse_assignment
from mcepm.sim.parameters import RunParameters, nominal_yield_strain
from mcepm.sim.run_file import read_run
from mcepm.validation.observables import AnalysisSettings, analyse_run, theta_max_measurement
from mcepm.validation.observables.bias import lobe_bias, lobe_theta_max_deg
from mcepm.validation.suite import FAMILIES, PRESETS, plan_runs, selected_families

from strategies_validation import examples
from synthetic_runs import lattice_mesh, make_run


def test_quick_plan_covers_every_group_once():
    quick = PRESETS["quick"]
    every = plan_runs(quick, list(FAMILIES))
    specs = [s for s in every if "biaxial" not in s.group]
    # pre-peak, post-peak, envelope, and the two round-trip cases (post-peak design + envelope);
    # the biaxial groups: tests/test_validation_biaxial_plan.py
    assert len(specs) == 4 * 4 * 2 + 3 * 3 * 2 + 3 * 3 + 2 * (3 * 2 + 3 * 3)
    biaxial = [s for s in every if "biaxial" in s.group]
    # two cases and the envelope; the two round-trip cases (p = 8 design + envelope)
    per_design = quick.biaxial_samples + 3 * quick.biaxial_envelope_samples
    assert len(biaxial) == 2 * quick.biaxial_samples + 3 * quick.biaxial_envelope_samples + 2 * (
        per_design
    )
    keys = [(s.parameters.to_dict().__repr__()) for s in specs]
    assert len(set(keys)) == len(keys)  # no duplicate parameter set
    groups = {s.group for s in specs}
    assert groups == {
        "prepeak:phi65",
        "prepeak:phi30",
        "prepeak:phi0",
        "prepeak:phi65_dilatancy0.2",
        "postpeak:phi65",
        "postpeak:phi65_dilatancy0.2",
        "postpeak:phi30",
        "envelope:p4",
        "envelope:p12",
        "envelope:p16",
    } | {
        f"{stage}:{case}"
        for case in ("phi40_dilatancy0.05", "phi60_dilatancy0.15")
        for stage in ("roundtrip", "roundtrip_envelope")
    }
    for spec in specs:
        p = spec.parameters
        assert p.mesh.n == quick.n
        frac = (
            quick.prepeak_strain_frac
            if spec.group.startswith("prepeak")
            else quick.postpeak_strain_frac
        )
        assert p.loading.strain_max == pytest.approx(
            frac * nominal_yield_strain(p.material, p.loading)
        )
        if spec.group == "prepeak:phi0":  # the default preparation works at phi = 0
            assert p.material.phi_deg == 0.0
            assert p.preparation.stress_spread == RunParameters().preparation.stress_spread


def test_only_selects_the_groups_a_family_needs():
    specs = plan_runs(PRESETS["quick"], ["theta_max_phi65"])
    assert {s.group for s in specs} == {"prepeak:phi65"} and len(specs) == 8
    assert sorted({s.parameters.loading.beta_deg for s in specs}) == [0.0, 15.0, 30.0, 45.0]
    assert len({s.parameters.seed for s in specs}) == 8
    assert plan_runs(PRESETS["quick"], ["far_field"]) == []
    assert selected_families(None) == list(FAMILIES)
    with pytest.raises(ValueError, match="^only"):
        selected_families(["nope"])


def test_a_fresh_seed_gives_new_samples_of_the_same_plan():
    quick = PRESETS["quick"]
    before, after = plan_runs(quick), plan_runs(quick.replace(seed=100))
    assert [s.group for s in before] == [s.group for s in after]
    for old, new in zip(before, after, strict=True):
        assert new.parameters.seed == old.parameters.seed + 100
        assert new.parameters.replace(seed=old.parameters.seed) == old.parameters


def test_overrides_change_every_run_and_only_what_they_name():
    quick = PRESETS["quick"]
    changed = quick.replace(overrides=(("material.stress_drop", 0.5), ("dynamics.dt", 0.5)))
    before, after = plan_runs(quick), plan_runs(changed)
    assert len(before) == len(after)
    for old, new in zip(before, after, strict=True):
        assert new.group == old.group
        assert (new.parameters.material.stress_drop, new.parameters.dynamics.dt) == (0.5, 0.5)
        assert new.parameters.replace(material__stress_drop=0.3, dynamics__dt=1.0) == old.parameters
    # the strain scale follows an overridden cohesion: strain_max stays 3 nominal eps_y
    softer = plan_runs(
        quick.replace(overrides=(("material.cohesion_mean", 0.5),)), ["theta_sh_phi65"]
    )
    p = softer[0].parameters
    assert p.loading.strain_max == pytest.approx(
        quick.postpeak_strain_frac * nominal_yield_strain(p.material, p.loading)
    )


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ((("material.phi_deg", 30.0),), "set by the validation plan"),
        ((("seed", 3),), "set by the validation plan"),
        ((("mesh.n", 16),), "set by the validation plan"),
        ((("material.stress_dro", 0.5),), "allowed in \\[material\\]"),
        ((("elastic.K", 2.0),), "section one of"),
        ((("material.stress_drop", 7.0),), "material.stress_drop must lie in"),
        ((("material.stress_drop", 0.5), ("material.stress_drop", 0.4)), "given twice"),
        (("material.stress_drop",), "pairs"),
    ],
)
def test_bad_overrides_are_refused_with_the_parameter_named(overrides, fragment):
    with pytest.raises(ValueError, match=fragment):
        PRESETS["quick"].replace(overrides=overrides)


@examples(15)
@given(s=st.floats(0.0, 1.2))
def test_harmonic_estimator_is_exact_on_the_signed_lobe_and_low_on_its_positive_part(s):
    bias = lobe_bias((96, 96), (1.0, 1.0), s, 4 / 24, 0.25)
    assert abs(bias.signed) < 1e-6
    assert -3.6 <= bias.positive <= 1e-6  # 0 at s = 0 (symmetric lobe), -3.3 deg at sin 65
    assert bias.low == pytest.approx(min(bias.signed, bias.positive))
    assert lobe_theta_max_deg(s) == pytest.approx(math.degrees(0.5 * math.acos(-s / 4)))


def test_gaussian_estimator_is_high_on_the_positive_lobe():
    bias = lobe_bias(
        (96, 96), (1.0, 1.0), math.sin(math.radians(65)), 4 / 24, 0.25, estimator="gaussian"
    )
    assert bias.positive == pytest.approx(1.4, abs=0.2)


def test_a_pair_free_window_is_not_fitted():
    # one event per bin: the lag-0 map has no pair at r > 0 and must not give an angle
    mesh = lattice_mesh(16, np.random.default_rng(0))
    strains = 0.25 + 1e-3 * (np.arange(300) + 0.5)
    elements = np.random.default_rng(1).integers(0, mesh["areas"].size, 300)
    run = make_run(mesh, 16, 0.0, (strains, elements, np.zeros(300, bool)), 1.0, 1.5)
    settings = AnalysisSettings(lags=(0,), extra_windows=(), far_r_min_h=2.0)
    m = theta_max_measurement(
        [analyse_run(run, settings)], np.random.default_rng(0), settings=settings, n_boot=0
    )
    assert m.estimate is None and "pairs" in m.details["reason"]


def test_average_structure_map_refuses_mixed_frames():
    from mcepm.validation.observables import average_structure_map

    mesh = lattice_mesh(16, np.random.default_rng(0))
    rng = np.random.default_rng(2)
    runs = []
    for beta in (0.0, 0.0, 30.0):
        el = rng.integers(0, mesh["areas"].size, 50)
        runs.append(
            analyse_run(
                make_run(mesh, 16, beta, (np.full(50, 2.5), el, np.zeros(50, bool)), 1.0, 3.0),
                AnalysisSettings(extra_windows=()),
            )
        )
    m = average_structure_map(runs[:2], 2.5)
    assert m.n_samples == 2
    with pytest.raises(ValueError, match="beta"):
        average_structure_map(runs, 2.5)
    with pytest.raises(ValueError, match="^centre"):
        average_structure_map(runs[:2], 1.2)


def test_each_row_family_has_its_own_bootstrap_stream():
    from mcepm.validation.suite import family_rng

    quick = PRESETS["quick"]
    draws = {
        family: family_rng(quick, family).integers(2**62, size=4).tolist() for family in FAMILIES
    }
    assert len({tuple(d) for d in draws.values()}) == len(FAMILIES)  # streams differ
    # the stream of a family does not depend on which families are selected or drawn first
    assert (
        family_rng(quick, "theta_sh_phi65").integers(2**62, size=4).tolist()
        == draws["theta_sh_phi65"]
    )
    assert (
        family_rng(quick.replace(seed=1), "far_field").integers(2**62, size=4).tolist()
        != draws["far_field"]
    )
    with pytest.raises(ValueError, match="unknown row family"):
        family_rng(quick, "theta_max_phi45")


@pytest.mark.parametrize(
    "text, expected",
    [
        ("material.stress_drop=0.5", ("material.stress_drop", 0.5)),
        (" dynamics.dt = 0.25 ", ("dynamics.dt", 0.25)),
        ("dynamics.protocol=overdamped", ("dynamics.protocol", "overdamped")),
        ('dynamics.protocol="overdamped"', ("dynamics.protocol", "overdamped")),
        ("output.snapshot_strains=[1.0, 2.5]", ("output.snapshot_strains", (1.0, 2.5))),
    ],
)
def test_set_values_are_read_as_toml_or_bare_words(text, expected):
    assert parse_assignment(text) == expected


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        (["--set", "material.phi_deg=30"], "material.phi_deg' is set by the validation plan"),
        (["--set", "material.stress_drop=1.5"], "material.stress_drop must lie in"),
        (["--set", "stress_drop"], "--set expects SECTION.NAME=VALUE"),
        (["--seed", "-1"], "--seed must be >= 0"),
    ],
)
def test_cli_validate_refuses_bad_overrides_before_any_run(tmp_path, capsys, arguments, fragment):
    assert (
        main(
            [
                "validate",
                "--only",
                "theta_sh_phi65",
                "--workdir",
                str(tmp_path / "runs"),
                *arguments,
            ]
        )
        == 2
    )
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_cli_validate_applies_overrides_and_records_them_with_the_analysis(tmp_path):
    out, runs = tmp_path / "table.json", tmp_path / "runs"
    assert (
        main(
            [
                "validate",
                "--only",
                "theta_sh_phi65",
                "--n",
                "16",
                "--samples",
                "1",
                "--betas",
                "0",
                "--set",
                "material.stress_drop=0.5",
                "--exclude-tension",
                "--workdir",
                str(runs),
                "--json",
                str(out),
            ]
        )
        == 1
    )
    table = json.loads(out.read_text())
    # one run gives no interval: INCONCLUSIVE where the register knows a FAIL, hence exit 1
    assert table["verdicts"]["theta_sh_phi65"] == {"verdict": "INCONCLUSIVE", "expected": "FAIL"}
    assert table["exit_status"] == 1
    rows = {row["name"]: row for row in table["rows"]}
    # the final band and its flow rotation are reduced from the run's state (one run: no interval)
    (band,) = rows["theta_sh_phi65_plastic_field"]["details"]["per_run"]
    assert 0.0 <= band["angle"] <= 90.0 and band["mode"] != [0, 0]
    assert math.isfinite(rows["band_flow_rotation_phi65"]["measured"])
    assert rows["band_flow_rotation_phi65"]["measured"] == band["psi"]
    assert table["preset"]["overrides"] == [["material.stress_drop", 0.5]]
    assert table["analysis"]["exclude_tension"] is True
    (run_file,) = runs.glob("run-*[0-9a-f].h5")
    assert read_run(run_file).parameters.material.stress_drop == 0.5
