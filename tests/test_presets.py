"""Every named preset resolves to the parameters it resolved to before the preset registry.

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


@pytest.mark.parametrize("part", ["run", "suite", "suite_runs", "sample_sets", "figure_runs"])
def test_each_named_preset_resolves_as_before(now, base, part):
    assert set(now[part]) == set(base[part])
    for key in base[part]:
        assert now[part][key] == base[part][key], f"{part}: {key}"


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
