"""The calibration reduction (validation/inverse/calibration.py, ``mcepm calibrate``): a
tiny sweep of the same form as examples/calibration.toml, run here at n = 16."""

from __future__ import annotations

import json

import numpy as np
import pytest

import mcepm
from mcepm.cli import main
from mcepm.sim.simulation import parameters_hash
from mcepm.sweep import load_spec
from mcepm.validation.inverse.calibration import (
    CalibrationTable,
    load_table,
    sweep_run_files,
    write_table,
)
from mcepm.validation.suite.analysis import calibrate

SPEC = """
name = "tiny calibration"
preset = "quick"
strain_unit = "eps_y"
seeds = { start = 600, count = 2 }

[base]
mesh.n = 16
loading.strain_max = 2.5

[grid]
material.phi_deg = [15.0, 65.0]
material.dilatancy = [0.0]
loading.pressure = [4.0, 8.0]
"""


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calibration")
    spec = folder / "calibration.toml"
    spec.write_text(SPEC)
    runs = folder / "runs"
    for run in load_spec(spec).runs():
        mcepm.run(
            run.parameters, runs / f"run-{parameters_hash(run.parameters)}.h5", progress=False
        )
    return spec, runs


def test_missing_runs_are_one_error_naming_how_many(tmp_path):
    spec = tmp_path / "calibration.toml"
    spec.write_text(SPEC)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="8 of the 8 runs"):
        sweep_run_files(spec, tmp_path / "empty")
    with pytest.raises(ValueError, match="does not exist"):
        sweep_run_files(spec, tmp_path / "nowhere")


def test_the_table_has_one_point_per_local_parameter_pair(tiny_sweep):
    spec, runs = tiny_sweep
    paths, record = sweep_run_files(spec, runs)
    table = calibrate(paths, n_boot=50, provenance=record)
    assert [(p.phi_deg, p.dilatancy) for p in table.points] == [(15.0, 0.0), (65.0, 0.0)]
    for point in table.points:
        assert point.n_runs == 4 and point.pressures == (4.0, 8.0) and point.n == 16
        assert point.phi_r_deg is not None and point.c_r is not None
        low, high = point.phi_r_ci
        assert low is None or low <= point.phi_r_deg <= high
    # a larger local friction gives a steeper macroscopic envelope
    assert table.points[1].phi_r_deg > table.points[0].phi_r_deg
    assert table.provenance["spec_sha256"] == record["spec_sha256"]
    assert len(table.provenance["run_hashes"]) == 8 and table.provenance["git_revision"]
    assert CalibrationTable.from_dict(json.loads(json.dumps(table.to_dict()))) == table


def test_mcepm_calibrate_writes_the_table_and_refuses_bad_input(tiny_sweep, tmp_path, capsys):
    spec, runs = tiny_sweep
    out = tmp_path / "table.json"
    assert (
        main(["calibrate", str(spec), "--sweep", str(runs), "--out", str(out), "--n-boot", "20"])
        == 0
    )
    table = load_table(out)
    assert len(table.points) == 2
    assert (
        main(["calibrate", str(tmp_path / "missing.toml"), "--sweep", str(runs), "--out", str(out)])
        == 2
    )
    assert "does not exist" in capsys.readouterr().err
    with pytest.raises(ValueError, match="not a calibration table"):
        bad = tmp_path / "bad.json"
        bad.write_text("{}")
        load_table(bad)


def test_write_table_is_atomic(tmp_path, tiny_sweep):
    spec, runs = tiny_sweep
    paths, record = sweep_run_files(spec, runs)
    table = calibrate(paths[:4], n_boot=10, provenance=record)  # phi = 15 only
    target = tmp_path / "t.json"
    write_table(table, target)
    assert load_table(target) == table
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]  # no temporary left behind


def test_mcepm_calibrate_makes_missing_runs_first(tiny_sweep, tmp_path):
    # one command regenerates the table: copy half the runs, let calibrate make the others
    import shutil

    spec, runs = tiny_sweep
    partial = tmp_path / "partial"
    partial.mkdir()
    for path in sorted(runs.glob("run-*.h5"))[:6]:
        shutil.copy(path, partial / path.name)
    out = tmp_path / "table.json"
    assert (
        main(
            [
                "calibrate",
                str(spec),
                "--sweep",
                str(partial),
                "--out",
                str(out),
                "--n-boot",
                "20",
                "--workers",
                "1",
            ]
        )
        == 0
    )
    assert len(list(partial.glob("run-*.h5"))) == 8 and len(load_table(out).points) == 2


@pytest.mark.parametrize(
    "geometry, spec", [("periodic", "calibration.toml"), ("biaxial", "calibration_biaxial.toml")]
)
def test_the_packaged_table_is_the_complete_calibration_grid(geometry, spec):
    """Each geometry's packaged table: the complete (phi, d) grid of its spec, which it names by
    the SHA-256 of the committed file, from its 144 runs; phi_r grows with the local phi."""
    import hashlib
    from pathlib import Path

    from mcepm.validation.inverse.local_inference import PhiRMap

    table = load_table(geometry=geometry)
    phi_r_map = PhiRMap.from_table(table)  # a complete (phi, d) grid with phi_r everywhere
    assert list(phi_r_map.phis) == [15.0, 30.0, 45.0, 55.0, 65.0, 75.0]
    assert list(phi_r_map.dilatancies) == [0.0, 0.1, 0.2]
    assert table.provenance["spec"] == spec
    assert len(table.provenance["run_hashes"]) == 144
    examples = Path(__file__).resolve().parents[1] / "examples" / spec
    if examples.is_file():  # a checkout (the installed package has no examples/)
        digest = hashlib.sha256(examples.read_bytes()).hexdigest()
        assert table.provenance["spec_sha256"] == digest
    # the macroscopic friction grows with the local one at every dilatancy
    assert (np.diff(phi_r_map.values, axis=1) > 0).all()
    assert load_table() == load_table(geometry="periodic")
    with pytest.raises(ValueError, match="geometry must be one of"):
        load_table(geometry="sphere")
