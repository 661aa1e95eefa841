"""The preset registry; every named preset resolves to the parameters it resolved to before it.

``tests/data/presets_base.json`` holds, for every reader of a preset name, what each name meant at
commit c893ec7, the last commit before the names were read from one registry: it was written by
running *that* commit's code (``python tests/test_presets.py`` there, which calls
:func:`resolved_presets` and writes the file), not typed in. The readers are the run presets
(:func:`mcepm.sim.parameters.preset` in both geometries, also with changes, and
:func:`mcepm.preset`), the acceptance suite's plans (:func:`mcepm.validation.suite.validate.
suite_preset` and every run :func:`mcepm.validation.suite.plan_runs` makes of them), the figures'
sample sets (:func:`mcepm.paper_figs.data.sample_set`, the suite plan behind each, and every run
:func:`mcepm.paper_figs.data.required_runs` makes) and the sweep spec's ``preset``. Runs are
compared by the fields a preset sets (size, geometry, pressure, friction, dilatancy, loading
angle, length, seed), so a new parameter elsewhere does not move the pin; the lengths are compared
exactly (JSON keeps a float's every bit).

Two changes since the pin are intended and applied to it before the comparison
(:func:`_intended_changes`): every suite plan has the fields ``biaxial_stress_spread`` (2.0 in every
named plan, :data:`mcepm.sim.presets.BIAXIAL_STRESS_SPREAD`) and ``families`` (None), the quick
plan runs 8 biaxial samples per case instead of 4 (seeds 4-7 added to its biaxial groups and to
Fig. 9's runs), Fig. 9 reads the plan's ``biaxial:phi30`` runs too (its pre-peak panel), and the
biaxial round trip's groups (``roundtrip_biaxial*``) are new. The ``biaxial_*`` presets are new and
not pinned (their own test is below).

The other tests check the registry itself (:mod:`mcepm.sim.presets`): which names each reader
offers, one definition and one lookup per name, the one error for an unknown name, and the one
helper for ``k`` nominal yield strains in either geometry.
"""

from __future__ import annotations

import dataclasses
import json
import re
import sys
from pathlib import Path

import pytest

BASE_FILE = Path(__file__).parent / "data" / "presets_base.json"
RUN_NAMES = ("quick", "paper")
FIGURE_NAMES = ("quick", "paper", "tiny")
BIAXIAL_NAMES = ("biaxial_quick", "biaxial_paper")
GEOMETRIES = ("periodic", "biaxial")
#: A length change applied to a run preset: its length follows the pressure and the friction.
CHANGES = {"loading__pressure": 4.0, "material__phi_deg": 30.0}


def _run_fields(parameters) -> list:
    """What a preset sets in a run (JSON-able; floats exact)."""
    return [
        parameters.mesh.n,
        parameters.mesh.geometry,
        parameters.loading.pressure,
        parameters.material.phi_deg,
        parameters.material.dilatancy,
        parameters.loading.beta_deg,
        parameters.loading.strain_max,
        parameters.seed,
    ]


def _plain(value):
    """Tuples as lists, recursively (as JSON stores them)."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def resolved_presets() -> dict:
    """What every preset name means to every reader (only public calls that exist before and
    after the registry)."""
    import mcepm
    from mcepm.paper_figs import data
    from mcepm.paper_figs.data import SIMULATED_FIGURES
    from mcepm.sim.parameters import preset
    from mcepm.sweep.spec import spec_from_dict
    from mcepm.validation.suite.plan import FAMILIES, plan_runs
    from mcepm.validation.suite.validate import suite_preset

    out: dict = {"run": {}, "suite": {}, "suite_runs": {}, "sample_sets": {}, "figure_runs": {}}
    for name in RUN_NAMES:
        for geometry in GEOMETRIES:
            out["run"][f"{name}/{geometry}"] = _run_fields(preset(name, geometry))
            out["run"][f"{name}/{geometry}/changed"] = _run_fields(
                preset(name, geometry, **CHANGES)
            )
            out["run"][f"{name}/{geometry}/api"] = _run_fields(mcepm.preset(name, geometry))
        out["run"][f"{name}/sweep"] = _run_fields(spec_from_dict({"preset": name}).base)
        plan = suite_preset(name)
        out["suite"][name] = _plain(dataclasses.asdict(plan))
    for name in FIGURE_NAMES:
        plan = data.suite_preset(name)
        out["suite"][f"figures/{name}"] = _plain(dataclasses.asdict(plan))
        out["suite_runs"][name] = [
            [spec.group, *_run_fields(spec.parameters)] for spec in plan_runs(plan, list(FAMILIES))
        ]
        out["sample_sets"][name] = _plain(dataclasses.asdict(data.sample_set(name)))
        out["figure_runs"][name] = [
            _run_fields(p) for p in data.required_runs(name, SIMULATED_FIGURES + ("fig9",))
        ]
    return out


@pytest.fixture(scope="module")
def now() -> dict:
    return resolved_presets()


@pytest.fixture(scope="module")
def base() -> dict:
    return json.loads(BASE_FILE.read_text())


def _added_biaxial_seed(run: list, offset: int) -> bool:
    """Whether ``run`` (``_run_fields``, after ``offset`` leading entries) is one of the quick
    plan's added biaxial samples (seed 4-7)."""
    return run[offset + 1] == "biaxial" and run[offset + 7] >= 4


def _intended_changes(base: dict, now: dict) -> tuple[dict, dict]:
    """``(base, now)`` with the changes made on purpose since the pin taken out (see the module
    docstring): the new plan fields added to the pin, the quick plan's added biaxial runs taken
    out of ``now`` after checking they are exactly seeds 4-7 of its biaxial groups."""
    base, now = json.loads(json.dumps(base)), json.loads(json.dumps(now))
    for plan in base["suite"].values():
        plan.update(biaxial_stress_spread=2.0, families=None)
    for key in ("quick", "figures/quick"):
        base["suite"][key]["biaxial_samples"] = 8
    for name in FIGURE_NAMES:  # the biaxial round trip's groups, added with their family
        now["suite_runs"][name] = [
            r for r in now["suite_runs"][name] if not r[0].startswith("roundtrip_biaxial")
        ]
    added = [run for run in now["suite_runs"]["quick"] if _added_biaxial_seed(run, 1)]
    assert sorted((run[0], run[-1]) for run in added) == sorted(
        (group, seed) for group in ("biaxial:phi65", "biaxial:phi30") for seed in range(4, 8)
    )
    now["suite_runs"]["quick"] = [r for r in now["suite_runs"]["quick"] if r not in added]
    for name in FIGURE_NAMES:  # Fig. 9's phi = 30 panel: the plan's biaxial:phi30 runs, added
        phi30 = [r for r in now["figure_runs"][name] if r[1] == "biaxial" and r[3] == 30.0]
        samples = now["suite"][f"figures/{name}"]["biaxial_samples"]
        assert sorted(r[-1] for r in phi30) == list(range(samples))
        now["figure_runs"][name] = [r for r in now["figure_runs"][name] if r not in phi30]
    figure_added = [r for r in now["figure_runs"]["quick"] if _added_biaxial_seed(r, 0)]
    assert sorted(r[-1] for r in figure_added) == [4, 5, 6, 7]  # Fig. 9: biaxial:phi65
    now["figure_runs"]["quick"] = [r for r in now["figure_runs"]["quick"] if r not in figure_added]
    return base, now


@pytest.mark.parametrize("part", ["run", "suite", "suite_runs", "sample_sets", "figure_runs"])
def test_each_named_preset_resolves_as_before(now, base, part):
    base, now = _intended_changes(base, now)
    assert set(now[part]) == set(base[part])
    for key in base[part]:
        assert now[part][key] == base[part][key], f"{part}: {key}"


def test_the_biaxial_presets_are_the_biaxial_sample_of_their_suffix():
    """``biaxial_quick`` / ``biaxial_paper``: the run of ``quick`` / ``paper`` in the biaxial
    geometry (prepared with the registry's stress spread), their suite plan that preset's with the
    biaxial families by default, so the same runs; no periodic run."""
    import mcepm
    from mcepm.sim.parameters import preset
    from mcepm.sim.presets import BIAXIAL_STRESS_SPREAD
    from mcepm.validation.suite.plan import BIAXIAL_FAMILIES, plan_runs, selected_families
    from mcepm.validation.suite.validate import suite_preset

    for suffix in ("quick", "paper"):
        name = f"biaxial_{suffix}"
        parameters = preset(name)
        assert parameters == preset(suffix, "biaxial") == mcepm.preset(name)
        assert parameters.mesh.geometry == "biaxial"
        assert parameters.preparation.stress_spread == BIAXIAL_STRESS_SPREAD == 2.0
        assert preset(name, preparation__stress_spread=1.0).preparation.stress_spread == 1.0
        assert preset(suffix).preparation.stress_spread == 1.0  # the periodic cell: the default
        with pytest.raises(ValueError, match=rf"geometry: run preset '{name}' has no periodic"):
            preset(name, "periodic")
        plan, full = suite_preset(name), suite_preset(suffix)
        assert selected_families(None, plan) == list(BIAXIAL_FAMILIES)
        biaxial_runs = [s for s in plan_runs(full) if "biaxial" in s.group]
        assert plan_runs(plan) == biaxial_runs and biaxial_runs
        assert all(
            s.parameters.preparation.stress_spread == BIAXIAL_STRESS_SPREAD for s in biaxial_runs
        )
    changed = suite_preset("quick").replace(overrides=(("preparation.stress_spread", 1.5),))
    assert {s.parameters.preparation.stress_spread for s in plan_runs(changed)} == {1.5}


def test_each_reader_offers_the_names_it_offered_before():
    """Run presets and sweep specs: quick, paper (and the biaxial ones); the figures: quick,
    paper, tiny; the suite's plans: those of the figures (tiny's plan was the figures' own before
    the registry) and the biaxial ones."""
    import mcepm
    from mcepm.paper_figs import data
    from mcepm.sim.parameters import PRESET_NAMES
    from mcepm.sim.presets import preset_names
    from mcepm.sweep.spec import PRESETS as SWEEP_PRESETS
    from mcepm.validation.suite.plan import PRESETS as SUITE_PRESETS

    assert preset_names("runs") == PRESET_NAMES == mcepm.PRESET_NAMES == SWEEP_PRESETS
    assert PRESET_NAMES == RUN_NAMES + BIAXIAL_NAMES
    assert preset_names("figures") == data.PRESETS == tuple(data.SAMPLE_SETS) == FIGURE_NAMES
    assert preset_names("suite") == tuple(SUITE_PRESETS) == FIGURE_NAMES + BIAXIAL_NAMES


def test_one_definition_per_name_and_one_suite_preset():
    """The suite plans and the sample sets are the registry's parts, and the figures look their
    suite plan up with the suite's own ``suite_preset``."""
    from mcepm.paper_figs import data
    from mcepm.sim.presets import PRESETS
    from mcepm.validation.suite import validate
    from mcepm.validation.suite.plan import PRESETS as SUITE_PRESETS

    assert data.suite_preset is validate.suite_preset
    for name in FIGURE_NAMES:
        plan = validate.suite_preset(name)
        assert plan is SUITE_PRESETS[name] and plan.name == name
        assert {k: getattr(plan, k) for k in PRESETS[name].suite} == dict(PRESETS[name].suite)
        sample_set = data.sample_set(name)
        assert sample_set.name == name
        assert {k: getattr(sample_set, k) for k in PRESETS[name].figures} == dict(
            PRESETS[name].figures
        )
    assert validate.suite_preset("quick", samples=1).prepeak_samples == 1
    assert SUITE_PRESETS["quick"].prepeak_samples == 2  # a changed plan is a copy


def _unknown_name_calls():
    import mcepm
    from mcepm.paper_figs import data
    from mcepm.sim.parameters import preset, preset_size
    from mcepm.sweep.spec import spec_from_dict
    from mcepm.validation.suite.validate import suite_preset

    runs, figures = str(RUN_NAMES + BIAXIAL_NAMES), str(FIGURE_NAMES + BIAXIAL_NAMES)
    return [
        (lambda name: preset(name), runs),
        (lambda name: preset(name, "biaxial"), runs),
        (lambda name: preset_size(name), runs),
        (lambda name: mcepm.preset(name), runs),
        (lambda name: spec_from_dict({"preset": name}), runs),
        (lambda name: suite_preset(name), figures),
        (lambda name: mcepm.validate(name), figures),
        (lambda name: data.sample_set(name), str(FIGURE_NAMES)),
        (lambda name: data.suite_preset(name), figures),
    ]


@pytest.mark.parametrize("index", range(9))
@pytest.mark.parametrize("name", ["huge", "Quick", ""])
def test_an_unknown_name_is_one_error_naming_the_parameter_and_the_allowed_names(index, name):
    call, allowed = _unknown_name_calls()[index]
    with pytest.raises(ValueError) as error:
        call(name)
    assert str(error.value).endswith(f"preset must be one of {allowed}, got {name!r}")


def test_tiny_is_not_a_run_preset():
    from mcepm.sim.parameters import preset

    allowed = r"\('quick', 'paper', 'biaxial_quick', 'biaxial_paper'\)"
    with pytest.raises(ValueError, match=rf"preset must be one of {allowed}, got 'tiny'"):
        preset("tiny")


def test_the_registry_is_read_only_and_checks_its_entries():
    from mcepm.sim.presets import PRESETS, Preset, RunSize, RunSizes, get_preset, preset_names

    with pytest.raises(TypeError):
        PRESETS["huge"] = PRESETS["quick"]  # type: ignore[index]
    with pytest.raises(TypeError):
        PRESETS["quick"].suite["n"] = 8  # type: ignore[index]
    with pytest.raises(dataclasses.FrozenInstanceError):
        PRESETS["quick"].name = "slow"  # type: ignore[misc]
    sizes = RunSizes(RunSize(8, 1.0), RunSize(8, 1.0))
    for bad, words in [
        (lambda: RunSize(1, 1.0), "n must be an integer >= 2"),
        (lambda: RunSize(8, 0.0), "strain must be a real number > 0"),
        (lambda: RunSize(8, 1.0, -1.0), "stress_spread must be None or a real number >= 0"),
        (lambda: RunSizes(None, None), "at least one geometry"),
        (lambda: RunSizes(RunSize(8, 1.0), (8, 1.0)), "biaxial must be a RunSize"),
        (lambda: Preset("Big", "x", runs=sizes), "ASCII snake_case"),
        (lambda: Preset("big", "", runs=sizes), "summary"),
        (lambda: Preset("big", "x"), "has no reader"),
        (lambda: Preset("big", "x", suite=[("n", 8)]), "suite must be a mapping"),
    ]:
        with pytest.raises(ValueError, match=words):
            bad()
    with pytest.raises(ValueError, match="reader must be one of"):
        preset_names("sweeps")
    assert get_preset("tiny", "figures") is PRESETS["tiny"]


def test_k_yield_strains_are_those_of_the_run_geometry():
    """One helper scales by eps_y in either geometry: the periodic cell's shear strain, the
    biaxial sample's axial shortening (3.84 and 61.4 at the defaults)."""
    from mcepm.sim.parameters import RunParameters, nominal_yield_strain, yield_strain_multiple

    periodic = RunParameters()
    biaxial = periodic.replace(mesh__geometry="biaxial")
    assert yield_strain_multiple(periodic) == pytest.approx(3.83654, rel=1e-5)
    assert yield_strain_multiple(biaxial) == pytest.approx(61.4225, rel=1e-5)
    for parameters in (periodic, biaxial, biaxial.replace(loading__pressure=2.0)):
        eps_y = nominal_yield_strain(
            parameters.material, parameters.loading, parameters.mesh.geometry
        )
        assert yield_strain_multiple(parameters, 2.5) == 2.5 * eps_y


def _json(value) -> str:
    """``value`` as indented JSON with each innermost list (a run, a tuple field) on one line."""
    text = json.dumps(value, indent=1, sort_keys=True)
    text = re.sub(r"\[\s*([^\[\]{}]*?)\s*\]", lambda m: f"[{' '.join(m.group(1).split())}]", text)
    if json.loads(text) != value:
        raise AssertionError("the compact JSON does not read back as the values")
    return text + "\n"


if __name__ == "__main__":  # writes the pin (run at the commit whose meanings it records)
    BASE_FILE.write_text(_json(resolved_presets()))
    print(f"wrote {BASE_FILE}", file=sys.stderr)


def test_a_preset_takes_its_geometry_by_argument_only():
    """``preset(name, geometry)`` picks the preset's run of a geometry; ``mesh__geometry`` among
    the changes would set a geometry on top of another geometry's size, length and preparation
    (``biaxial_quick`` as a periodic cell), so it is refused, naming the argument to use."""
    from mcepm.sim.parameters import preset
    from mcepm.sim.presets import BIAXIAL_STRESS_SPREAD
    from mcepm.validation.suite.plan import SuitePreset

    for name, geometry in (("biaxial_quick", "periodic"), ("quick", "biaxial")):
        with pytest.raises(ValueError, match=r"give the geometry as preset\(name, geometry="):
            preset(name, mesh__geometry=geometry)
    assert preset("quick", "biaxial").preparation.stress_spread == BIAXIAL_STRESS_SPREAD
    # a suite plan built by hand prepares its biaxial samples as the registry's do
    plan = SuitePreset(
        name="by_hand",
        n=8,
        prepeak_betas=(),
        prepeak_samples=0,
        prepeak_strain_frac=0.0,
        postpeak_betas=(),
        postpeak_samples=0,
        postpeak_strain_frac=0.0,
    )
    assert plan.biaxial_stress_spread == BIAXIAL_STRESS_SPREAD
    for families, fragment in (((), "families: name at least"), ((1,), "families: row family")):
        with pytest.raises(ValueError, match=fragment):
            plan.replace(families=families)
