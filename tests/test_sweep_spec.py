"""The sweep spec (mcepm.sweep.spec): grids, lists, seeds, strain units and clear errors."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from mcepm.sim.parameters import RunParameters, load_toml, nominal_yield_strain, preset
from mcepm.sweep.spec import SpecError, SweepSpec, load_spec, spec_from_dict

ROOT = Path(__file__).resolve().parents[1]


def test_grid_is_the_cartesian_product_in_written_order_with_seeds_innermost():
    spec = spec_from_dict(
        {
            "seeds": [3, 4],
            "base": {"mesh": {"n": 8}},
            "grid": {
                "material": {"phi_deg": [30.0, 65.0]},
                "loading": {"pressure": [2.0, 4.0, 8.0]},
            },
        }
    )
    runs = spec.runs()
    assert len(runs) == 2 * 3 * 2
    assert [tuple(r.varied.values()) for r in runs[:4]] == [
        (30.0, 2.0, 3),
        (30.0, 2.0, 4),
        (30.0, 4.0, 3),
        (30.0, 4.0, 4),
    ]
    assert list(runs[0].varied) == ["material.phi_deg", "loading.pressure", "seed"]
    last = runs[-1].parameters
    assert (last.material.phi_deg, last.loading.pressure, last.seed, last.mesh.n) == (
        65.0,
        8.0,
        4,
        8,
    )
    assert last == RunParameters().replace(
        mesh__n=8, material__phi_deg=65.0, loading__pressure=8.0, seed=4
    )


def test_list_points_combine_with_the_grid_and_quoted_dotted_keys_work():
    spec = spec_from_dict(
        {
            "grid": {"loading.beta_deg": [0.0, 10.0]},
            "list": [
                {"material": {"dilatancy": 0.0}},
                {"material.dilatancy": 0.2, "material.phi_deg": 30.0},
            ],
        }
    )
    runs = spec.runs()
    assert len(runs) == 4
    assert runs[2].varied == {
        "material.dilatancy": 0.2,
        "material.phi_deg": 30.0,
        "loading.beta_deg": 0.0,
        "seed": 0,
    }
    assert (
        runs[3].parameters.material.phi_deg == 30.0 and runs[3].parameters.loading.beta_deg == 10.0
    )


def test_seed_range_and_default_seed():
    assert [
        r.parameters.seed for r in spec_from_dict({"seeds": {"start": 5, "count": 3}}).runs()
    ] == [5, 6, 7]
    only = spec_from_dict({"base": {"mesh": {"n": 8}}}).runs()
    assert len(only) == 1 and only[0].parameters == RunParameters().replace(mesh__n=8)


def test_strain_unit_eps_y_scales_each_run_by_its_own_yield_strain():
    spec = spec_from_dict(
        {
            "strain_unit": "eps_y",
            "base": {"loading": {"strain_max": 2.0}, "output": {"snapshot_strains": [0.5, 1.0]}},
            "grid": {"loading": {"pressure": [2.0, 8.0]}},
        }
    )
    for run in spec.runs():
        p = run.parameters
        eps_y = nominal_yield_strain(p.material, p.loading)
        assert math.isclose(p.loading.strain_max, 2.0 * eps_y)
        assert p.output.snapshot_strains == pytest.approx((0.5 * eps_y, 1.0 * eps_y))
    assert (
        spec.runs()[0].parameters.loading.strain_max != spec.runs()[1].parameters.loading.strain_max
    )


@pytest.mark.parametrize("where", ["base", "grid"])
def test_a_biaxial_sweep_in_eps_y_reaches_the_biaxial_strain_it_asks_for(where):
    """``strain_unit = "eps_y"`` over the biaxial sample is the biaxial eps_y (the axial
    shortening ``2 q_y / E'``, 61.4 at p = 8), not the periodic cell's shear strain (3.84): a
    spec asking for 1.5 eps_y runs to 92.1, not 5.75 (16 times short)."""
    geometry = {"mesh.geometry": "biaxial"} if where == "base" else {}
    grid = {"loading.pressure": [4.0, 8.0]}
    if where == "grid":
        grid = {"mesh.geometry": ["periodic", "biaxial"], **grid}
    spec = spec_from_dict(
        {
            "preset": "quick",
            "strain_unit": "eps_y",
            "base": {
                **geometry,
                "loading.strain_max": 1.5,
                "output.snapshot_strains": [0.5, 1.0],
            },
            "grid": grid,
        }
    )
    biaxial = [r.parameters for r in spec.runs() if r.parameters.mesh.geometry == "biaxial"]
    assert len(biaxial) == 2
    for p in spec.runs():
        p = p.parameters
        eps_y = nominal_yield_strain(p.material, p.loading, p.mesh.geometry)
        assert p.loading.strain_max == 1.5 * eps_y
        assert p.output.snapshot_strains == (0.5 * eps_y, 1.0 * eps_y)
    at_p8 = next(p for p in biaxial if p.loading.pressure == 8.0)
    assert at_p8.loading.strain_max == pytest.approx(1.5 * 61.4225, rel=1e-5)


def test_preset_and_relative_config(tmp_path):
    (tmp_path / "base.toml").write_text("seed = 2\n[mesh]\nn = 12\n[material]\nphi_deg = 40.0\n")
    (tmp_path / "sweep.toml").write_text(
        'config = "base.toml"\nout = "results"\n[grid]\nloading.pressure = [1.0, 2.0]\n'
    )
    spec = load_spec(tmp_path / "sweep.toml")
    assert spec.out == tmp_path / "results"
    assert spec.runs()[0].parameters == load_toml(tmp_path / "base.toml").replace(
        loading__pressure=1.0
    )
    assert spec_from_dict({"preset": "quick"}).runs()[0].parameters == preset("quick")


def test_the_example_spec_is_valid():
    spec = load_spec(ROOT / "examples" / "sweep_example.toml")
    assert len(spec.runs()) == 8 and spec.out == ROOT / "examples" / "sweep_example.sweep"
    assert spec.to_dict()["runs"] == 8


@pytest.mark.parametrize(
    "data, words",
    [
        ({"grids": {}}, ["unknown top-level keys", "'grids'", "allowed"]),
        ({"grid": {"materials": {"phi_deg": [1.0]}}}, ["'materials.phi_deg'", "section one of"]),
        (
            {"grid": {"material": {"phy_deg": [1.0]}}},
            ["'material.phy_deg'", "allowed in [material]", "phi_deg"],
        ),
        (
            {"grid": {"material": {"phi_deg": [30.0, 95.0]}}},
            ["material.phi_deg", "[0, 90)", "95", "material.phi_deg=95.0"],
        ),
        ({"grid": {"material": {"phi_deg": []}}}, ["material.phi_deg", "non-empty list"]),
        ({"grid": {"material": {"phi_deg": 30.0}}}, ["material.phi_deg", "must be a list"]),
        ({"grid": {"seed": [1, 2]}}, ["'seed' cannot be set here", "seeds"]),
        ({"list": [{"seed": 1}]}, ["'seed' cannot be set here"]),
        ({"seeds": [1, 1]}, ["seeds must be distinct"]),
        ({"seeds": [-1]}, ["seeds must be integers >= 0"]),
        ({"seeds": {"start": 0, "stop": 3}}, ["seeds must be a list", "count"]),
        ({"seeds": 3}, ["seeds must be a list"]),
        ({"preset": "huge"}, ["preset must be one of", "'quick'", "'paper'"]),
        ({"preset": "quick", "config": "x.toml"}, ["either preset or config"]),
        ({"config": "missing.toml"}, ["no such run TOML file"]),
        ({"strain_unit": "percent"}, ["strain_unit must be one of", "'eps_y'"]),
        (
            {"strain_unit": "eps_y", "preset": "quick"},
            ['strain_unit = "eps_y" needs', "loading.strain_max"],
        ),
        ({"base": {"mesh": {"n": 2}}}, ["[base]", "mesh.n must be an integer >= 8"]),
        (
            {"grid": {"material": {"phi_deg": [30.0]}}, "list": [{"material.phi_deg": 20.0}]},
            ["also a grid parameter"],
        ),
        ({"list": {"material.phi_deg": 20.0}}, ["[[list]] blocks"]),
        (
            {"grid": {"dynamics": {"protocol": ["quasistatic", "explicit"]}}},
            ["dynamics.protocol must be one of", "explicit"],
        ),
    ],
)
def test_invalid_specs_raise_one_clear_error(tmp_path, data, words):
    with pytest.raises(SpecError) as error:
        spec_from_dict(data, tmp_path)
    for word in words:
        assert word in str(error.value), (word, str(error.value))
    assert isinstance(error.value, ValueError)


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(SpecError, match="sweep spec .*absent.toml does not exist"):
        load_spec(tmp_path / "absent.toml")
    with pytest.raises(SpecError, match="sweep spec .* is a folder, not a file"):
        load_spec(tmp_path)
    (tmp_path / "binary.toml").write_bytes(b"\x89HDF\r\n\x1a\n\xff")
    with pytest.raises(SpecError, match="binary.toml: not valid TOML \\(not UTF-8 text\\)"):
        load_spec(tmp_path / "binary.toml")
    (tmp_path / "bad.toml").write_text("grid = [\n")
    with pytest.raises(SpecError, match="bad.toml: not valid TOML"):
        load_spec(tmp_path / "bad.toml")
    (tmp_path / "value.toml").write_text("[grid]\nmaterial.phi_deg = [90.0]\n")
    with pytest.raises(SpecError, match=r"value.toml: .*material.phi_deg must lie in \[0, 90\)"):
        load_spec(tmp_path / "value.toml")


def test_spec_dataclass_validates_directly():
    with pytest.raises(SpecError, match="grid: unknown parameter"):
        SweepSpec(grid=(("mesh.size", (1, 2)),))
    spec = SweepSpec(grid=(("mesh.n", [8, 10]),), seeds=(0, 1))
    assert len(spec.runs()) == 4 and spec.grid == (("mesh.n", (8, 10)),)


def test_a_preset_sweep_takes_its_geometry_from_the_preset():
    """``mesh.geometry`` in ``[base]`` picks the preset's run of that geometry (its size, length
    and preparation: ``quick``'s biaxial sample is N = 24, stress spread 2.0), instead of being
    set on top of the periodic run, and so does each value of a ``[grid]`` or ``[[list]]``."""
    (run,) = spec_from_dict({"preset": "quick", "base": {"mesh": {"geometry": "biaxial"}}}).runs()
    assert run.parameters == preset("quick", "biaxial")
    assert run.parameters.preparation.stress_spread == 2.0
    (run,) = spec_from_dict(
        {"preset": "quick", "base": {"mesh.geometry": "biaxial", "material.phi_deg": 30.0}}
    ).runs()
    # [base] applies after the preset (whose length stays absolute: phi = 65's eps_y)
    assert run.parameters == preset("quick", "biaxial").replace(material__phi_deg=30.0)
    for data in (
        {"preset": "quick", "grid": {"mesh.geometry": ["periodic", "biaxial"]}},
        {"preset": "quick", "list": [{"mesh.geometry": "periodic"}, {"mesh.geometry": "biaxial"}]},
    ):
        runs = spec_from_dict({**data, "base": {"material.phi_deg": 30.0}}).runs()
        assert [run.parameters for run in runs] == [
            preset("quick", geometry).replace(material__phi_deg=30.0)
            for geometry in ("periodic", "biaxial")
        ]
    with pytest.raises(SpecError, match="has no periodic run"):
        spec_from_dict({"preset": "biaxial_quick", "base": {"mesh.geometry": "periodic"}})
    # without a preset the geometry is a parameter like any other
    (run,) = spec_from_dict({"base": {"mesh.geometry": "biaxial", "mesh.n": 8}}).runs()
    assert run.parameters.mesh.geometry == "biaxial"
