"""The biaxial families of the acceptance suite: selection, planned runs, preset checks."""

from __future__ import annotations

import pytest

from mcepm.validation.suite.plan import (
    BIAXIAL_FAMILIES,
    DEFAULT_FAMILIES,
    FAMILIES,
    PRESETS,
    family_rng,
    plan_runs,
    selected_families,
)

PUBLISHED_ORDER = [
    "far_field",
    "theta_max_phi65",
    "theta_max_phi30",
    "theta_max_phi0",
    "theta_max_phi65_dilatancy0.2",
    "theta_sh_phi65",
    "theta_sh_phi65_dilatancy0.2",
    "theta_sh_phi30",
    "stress_strain",
    "envelope",
    "theta_sh_biaxial_phi65",
    "theta_sh_biaxial_phi30",
    "theta_max_biaxial_phi65",
    "phi_r_biaxial",
    "angle_consistency_phi65",
    "angle_consistency_phi30",
    "inverse_roundtrip",
    "theta_max_biaxial_phi30",
    "angle_consistency_biaxial_phi65",
    "angle_consistency_biaxial_phi30",
    "inverse_roundtrip_biaxial",
]


def test_biaxial_families_run_by_default_and_are_named_by_one_word():
    assert set(BIAXIAL_FAMILIES) <= set(FAMILIES)
    assert selected_families(None) == list(FAMILIES) == list(DEFAULT_FAMILIES)
    assert selected_families(None, PRESETS["quick"]) == list(FAMILIES)
    assert selected_families(None, PRESETS["biaxial_quick"]) == list(BIAXIAL_FAMILIES)
    assert selected_families(["theta_sh_phi65"], PRESETS["biaxial_quick"]) == ["theta_sh_phi65"]
    assert selected_families(["biaxial"]) == list(BIAXIAL_FAMILIES)
    assert selected_families(["theta_sh_biaxial_phi30", "biaxial"])[0] == "theta_sh_biaxial_phi30"
    # every family keeps its position, hence its bootstrap stream (family_rng): new families are
    # appended. The order as published (016a324: periodic, then biaxial; 3b47ca3: the consistency
    # rows; 2e5c4c5: the inverse round trip; then the biaxial theta_max at phi = 30, the
    # biaxial consistency rows and the biaxial round trip):
    assert list(FAMILIES) == PUBLISHED_ORDER
    assert (
        family_rng(PRESETS["quick"], "envelope").random()
        == family_rng(PRESETS["quick"], "envelope").random()
    )


def test_biaxial_runs_of_the_quick_plan():
    preset = PRESETS["quick"]
    specs = plan_runs(preset, ["biaxial"])
    groups = {}
    for spec in specs:
        groups.setdefault(spec.group, []).append(spec.parameters)
    assert len(groups["biaxial:phi65"]) == len(groups["biaxial:phi30"]) == preset.biaxial_samples
    for pressure in preset.envelope_pressures:
        runs = groups[f"biaxial_envelope:p{pressure:g}"]
        assert len(runs) == preset.biaxial_envelope_samples
        assert all(p.loading.pressure == pressure for p in runs)
    for parameters in (p for runs in groups.values() for p in runs):
        assert parameters.mesh.geometry == "biaxial" and parameters.mesh.n == preset.biaxial_n
        assert parameters.loading.beta_deg == 0.0
    phi30 = groups["biaxial:phi30"][0]
    assert phi30.material.phi_deg == 30.0
    assert (
        {p.preparation.stress_spread for runs in groups.values() for p in runs}
        == {preset.biaxial_stress_spread}
        == {2.0}
    )
    # seeds differ within a group
    assert len({p.seed for p in groups["biaxial:phi65"]}) == preset.biaxial_samples


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"biaxial_n": 4}, "biaxial_n must be an integer >= 8"),
        ({"biaxial_samples": 0}, "biaxial_samples must be an integer >= 1"),
        ({"biaxial_strain_frac": 0.0}, "biaxial_strain_frac must be > 0"),
        ({"biaxial_stress_spread": -1.0}, "biaxial_stress_spread must be a number >= 0"),
        ({"families": "biaxial"}, "families must be a sequence of row families"),
        ({"families": ("theta_sh_sideways",)}, "unknown row families"),
    ],
)
def test_bad_biaxial_sizes_are_refused(changes, fragment):
    with pytest.raises(ValueError, match=fragment):
        PRESETS["quick"].replace(**changes)


def test_the_geometry_is_the_plan_s_own():
    with pytest.raises(ValueError, match="set by the validation plan"):
        PRESETS["quick"].replace(overrides=(("mesh.geometry", "biaxial"),))


def test_a_periodic_plan_ignores_what_only_a_biaxial_one_would_refuse():
    preset = PRESETS["quick"].replace(overrides=(("mesh.ly", 2.0),))
    specs = plan_runs(preset, ["theta_sh_phi65"])
    assert specs and all(s.parameters.mesh.ly == 2.0 for s in specs)
    with pytest.raises(ValueError, match="mesh.ly is the periodic cell's height"):
        plan_runs(preset, ["biaxial"])
