"""Local (phi, d) from phi_r and the angles (validation/inverse/local_inference.py,
``mcepm infer``), on a synthetic calibration table whose map phi_r(phi, d) is known exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.cli import main
from mcepm.theory import theta_max, theta_sh
from mcepm.validation.inverse.calibration import CalibrationPoint, CalibrationTable, write_table
from mcepm.validation.inverse.local_inference import PhiRMap, infer_local, solve

PHIS = (15.0, 30.0, 45.0, 55.0, 65.0, 75.0)
DILATANCIES = (0.0, 0.1, 0.2)


def synthetic_phi_r(phi, d):
    """A map linear in phi and d (bilinear interpolation reproduces it exactly)."""
    return 10.0 + 0.5 * phi + 20.0 * d


def synthetic_table(half_width: float = 0.5) -> CalibrationTable:
    points = tuple(
        CalibrationPoint(
            phi,
            d,
            32,
            (4.0, 8.0, 12.0, 16.0),
            8,
            synthetic_phi_r(phi, d),
            (synthetic_phi_r(phi, d) - half_width, synthetic_phi_r(phi, d) + half_width),
            0.4,
            (0.3, 0.5),
            None,
            (None, None),
            None,
            (None, None),
        )
        for phi in PHIS
        for d in DILATANCIES
    )
    return CalibrationTable(
        points, {"spec": "synthetic", "spec_sha256": "0" * 64, "git_revision": "test"}
    )


def test_the_map_interpolates_inside_the_box_and_is_nan_outside():
    phi_r_map = PhiRMap.from_table(synthetic_table())
    assert phi_r_map(50.0, 0.05) == pytest.approx(synthetic_phi_r(50.0, 0.05))
    assert np.allclose(
        phi_r_map(np.array([20.0, 70.0]), 0.15),
        [synthetic_phi_r(20.0, 0.15), synthetic_phi_r(70.0, 0.15)],
    )
    assert np.isnan(phi_r_map(10.0, 0.1)) and np.isnan(phi_r_map(50.0, 0.3))


@settings(max_examples=25, deadline=None)
@given(st.floats(20.0, 70.0), st.floats(0.02, 0.18))
def test_round_trip_from_the_angles_and_phi_r(phi, d):
    s = math.sin(math.radians(phi)) + d
    found = solve(PhiRMap.from_table(synthetic_table()), synthetic_phi_r(phi, d), s=s)
    assert len(found) == 1
    assert found[0][0] == pytest.approx(phi, abs=0.05) and found[0][1] == pytest.approx(d, abs=2e-3)


def test_intervals_cover_the_truth_and_known_d_or_phi_take_the_angles_place():
    table = synthetic_table()
    rng = np.random.default_rng(0)
    phi, d = 50.0, 0.1
    s = math.sin(math.radians(phi)) + d
    result = infer_local(synthetic_phi_r(phi, d), 0.5, table, rng, s=s, s_se=0.01, n_draws=400)
    assert result.phi_deg == pytest.approx(phi, abs=0.05)
    assert result.phi_ci[0] < phi < result.phi_ci[1]
    assert result.dilatancy_ci[0] < d < result.dilatancy_ci[1]
    known_d = infer_local(synthetic_phi_r(phi, d), 0.0, table, rng, dilatancy=d, n_draws=100)
    assert known_d.phi_deg == pytest.approx(phi, abs=0.05) and known_d.dilatancy == d
    known_phi = infer_local(synthetic_phi_r(phi, d), 0.0, table, rng, phi_deg=phi, n_draws=100)
    assert known_phi.dilatancy == pytest.approx(d, abs=1e-3)


def test_a_phi_r_outside_the_calibration_is_reported_not_invented():
    result = infer_local(80.0, 0.5, synthetic_table(), np.random.default_rng(1), s=1.0, n_draws=50)
    assert result.phi_deg is None and result.no_solution_fraction == 1.0
    assert "inconsistent with this calibration or outside it" in result.notes[0]
    with pytest.raises(ValueError, match="exactly one"):
        solve(PhiRMap.from_table(synthetic_table()), 40.0, s=1.0, dilatancy=0.1)
    with pytest.raises(ValueError, match="phi_r_se"):
        infer_local(40.0, -1.0, synthetic_table(), np.random.default_rng(1), s=1.0)


def test_mcepm_infer(tmp_path, capsys):
    table = write_table(synthetic_table(), tmp_path / "table.json")
    phi, d = 50.0, 0.1
    s = math.sin(math.radians(phi)) + d
    args = [
        "infer",
        "--phi-r",
        f"{synthetic_phi_r(phi, d)}",
        "--phi-r-se",
        "0.5",
        "--theta-max",
        f"{theta_max(phi, d)}",
        "--theta-max-se",
        "0.5",
        "--theta-sh",
        f"{theta_sh(phi, d)}",
        "--theta-sh-se",
        "0.5",
        "--table",
        str(table),
        "--draws",
        "200",
        "--json",
        str(tmp_path / "out.json"),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"s = sin(phi) + d = {s:.4f}" in out and "phi = 50.0" in out
    assert (tmp_path / "out.json").is_file()
    # angles that disagree with the theory: inconsistent, exit 1
    assert (
        main(
            [
                "infer",
                "--phi-r",
                "35",
                "--theta-max",
                "46",
                "--theta-max-se",
                "0.2",
                "--theta-sh",
                "64",
                "--theta-sh-se",
                "0.2",
                "--table",
                str(table),
                "--draws",
                "50",
            ]
        )
        == 1
    )
    assert "inconsistent" in capsys.readouterr().out
    # phi_r alone: one clear error
    assert main(["infer", "--phi-r", "35", "--table", str(table)]) == 2
    assert "--dilatancy or --phi" in capsys.readouterr().err
    # out-of-range inputs are refused naming the option, before the calibration is consulted
    for arguments, fragment in (
        (["--phi-r", "400", "--phi", "40"], "--phi-r must lie in [0, 90) degrees"),
        (["--phi-r", "35", "--phi", "95"], "--phi must lie in [0, 90) degrees"),
        (["--phi-r", "35", "--dilatancy", "nan"], "--dilatancy must be a finite real number"),
        (["--phi-r", "35", "--phi-r-se", "-1", "--phi", "40"], "--phi-r-se must lie in [0, 90]"),
        (["--phi-r", "35", "--phi", "40", "--seed", "-1"], "--seed must be an integer >= 0"),
    ):
        assert main(["infer", *arguments, "--table", str(table)]) == 2, arguments
        assert fragment in capsys.readouterr().err, arguments


def test_mcepm_infer_is_the_command_and_reads_the_geometrys_table(tmp_path):
    """:func:`mcepm.infer` gives the numbers ``mcepm infer --json`` writes for the same inputs;
    without a table it reads the packaged one of its geometry (biaxial by default)."""
    import json

    import mcepm
    from mcepm.validation.inverse.calibration import PACKAGED_TABLES, load_table

    table = write_table(synthetic_table(), tmp_path / "table.json")
    phi, d = 50.0, 0.1
    inputs = dict(
        phi_r_se=0.5,
        theta_max=theta_max(phi, d),
        theta_max_se=0.5,
        theta_sh=theta_sh(phi, d),
        theta_sh_se=0.5,
        draws=200,
        seed=3,
    )
    result = mcepm.infer(synthetic_phi_r(phi, d), table=table, **inputs)
    assert result.consistent and abs(result.local.phi_deg - phi) < 0.5
    out = tmp_path / "out.json"
    command = ["infer", "--phi-r", repr(synthetic_phi_r(phi, d)), "--table", str(table)]
    for key, value in inputs.items():
        command += [f"--{key.replace('_', '-')}", repr(value)]
    assert main([*command, "--json", str(out)]) == 0
    written = json.loads(out.read_text())
    assert written["local"] == json.loads(json.dumps(result.local.as_dict()))
    assert written["geometry"] == result.geometry == "biaxial"
    for geometry, spec in (
        ("biaxial", "calibration_biaxial.toml"),
        ("periodic", "calibration.toml"),
    ):
        assert PACKAGED_TABLES[geometry].startswith("calibration_")
        assert load_table(geometry=geometry).provenance["spec"] == spec
        inferred = mcepm.infer(40.0, phi=40.0, geometry=geometry, draws=20)
        assert inferred.calibration["spec"] == spec and inferred.geometry == geometry
    assert mcepm.infer(40.0, phi=40.0, draws=20).calibration["spec"] == "calibration_biaxial.toml"


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"geometry": "sphere"}, "geometry must be one of ('biaxial', 'periodic')"),
        ({"theta_sh": 55.0}, "give the angles, or dilatancy, or phi"),
        ({"phi": None}, "give theta_max/theta_sh, dilatancy or phi"),
        ({"draws": 0}, "draws must be an integer >= 1"),
        ({"draws": 2.0}, "draws must be an integer >= 1"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        ({"phi": None, "dilatancy": -5.0}, "dilatancy must lie in [0, 2)"),
        ({"phi": None, "dilatancy": 1e300}, "dilatancy must lie in [0, 2)"),
        ({"dilatancy": 0.1}, "give dilatancy or phi, not both"),
        ({"phi": None, "theta_sh": 120.0, "theta_sh_se": 1.0}, "theta_sh must lie in [45, 90)"),
        ({"phi": None, "theta_max": 44.0, "theta_max_se": 1.0}, "theta_max must lie in [45, 60)"),
        ({"phi": None, "theta_sh": 55.0}, "theta_sh needs its standard error theta_sh_se"),
        (
            {"phi": None, "theta_sh": 55.0, "theta_sh_se": 1.0, "theta_max_se": 1.0},
            "theta_max_se given without theta_max",
        ),
        ({"phi_r_se": None}, "phi_r_se must lie in [0, 90] degrees, got None"),
        ({"table": 5}, "table must be a path to a calibration table (JSON) or a CalibrationTable"),
        ({"phi_r_se": -1.0}, "phi_r_se must lie in [0, 90] degrees"),
        ({"phi": 95.0}, "phi must lie in [0, 90) degrees"),
    ],
)
def test_mcepm_infer_refuses_bad_input_naming_the_parameter(changes, fragment):
    import mcepm

    arguments = {"phi": 40.0, "table": synthetic_table(), **changes}
    with pytest.raises(ValueError) as error:
        mcepm.infer(40.0, **arguments)
    assert fragment in str(error.value)


def test_mcepm_infer_uses_the_checked_inputs():
    """Numbers given as numpy scalars or numeric text are taken as the numbers they are (the
    checks' coerced values are what the inference uses), with the same result."""
    import numpy as np

    import mcepm

    table = synthetic_table()
    reference = mcepm.infer(40.0, dilatancy=0.1, table=table, draws=50, seed=2)
    for phi_r, dilatancy, draws, seed in (
        ("40", "0.1", 50, 2),
        (np.float32(40.0), np.float64(0.1), np.int64(50), np.int32(2)),
    ):
        result = mcepm.infer(phi_r, dilatancy=dilatancy, table=table, draws=draws, seed=seed)
        assert result.local.as_dict() == reference.local.as_dict()


def test_a_table_answers_for_the_geometry_of_its_runs(tmp_path):
    """The packaged tables record their geometry; a table of one geometry is refused for the
    other, by name, from a path or as a table; a table without the record is taken as the
    requested geometry's."""
    import dataclasses

    import mcepm
    from mcepm.validation.inverse.calibration import PACKAGED_TABLES, load_table

    for geometry in PACKAGED_TABLES:
        assert load_table(geometry=geometry).provenance["geometry"] == geometry
    table = synthetic_table()
    periodic = dataclasses.replace(table, provenance={**table.provenance, "geometry": "periodic"})
    path = write_table(periodic, tmp_path / "periodic.json")
    for source in (path, periodic):
        with pytest.raises(ValueError, match="made in the periodic geometry, not the biaxial"):
            mcepm.infer(40.0, phi=40.0, table=source, geometry="biaxial", draws=20)
    assert mcepm.infer(40.0, phi=40.0, table=path, geometry="periodic", draws=20).geometry == (
        "periodic"
    )
    assert "geometry" not in table.provenance
    assert mcepm.infer(40.0, phi=40.0, table=table, geometry="biaxial", draws=20).geometry == (
        "biaxial"
    )
    with pytest.raises(ValueError, match="geometry must be one of"):
        load_table(path, geometry="sphere")
