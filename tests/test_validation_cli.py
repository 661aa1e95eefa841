"""``mcepm analyze`` end to end on tiny real runs, and the cheap part of ``mcepm validate``."""

from __future__ import annotations

import json

import pytest

from mcepm.cli import main
from mcepm.sim.parameters import RunParameters, nominal_yield_strain
from mcepm.sim.simulation import run_simulation
from mcepm.validation.suite.report import ROW_KEYS


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    """Two n = 12 runs (beta = 0 and 30 deg) to 2.5 nominal eps_y: a second or two each."""
    folder = tmp_path_factory.mktemp("runs")
    base = RunParameters().replace(mesh__n=12)
    eps_y = nominal_yield_strain(base.material, base.loading)
    paths = []
    for seed, beta in enumerate((0.0, 30.0)):
        params = base.replace(loading__strain_max=2.5 * eps_y, loading__beta_deg=beta, seed=seed)
        paths.append(run_simulation(params, folder / f"run{seed}.h5"))
    return paths


def test_analyze_writes_rows_and_run_summaries(tiny_runs, tmp_path, capsys):
    out = tmp_path / "analysis.json"
    assert main(["analyze", *map(str, tiny_runs), "--json", str(out), "--n-boot", "20"]) == 0
    text = capsys.readouterr().out
    assert "theta_max_phi65_p8_n12" in text and "sigma_y_p8_phi65_n12" in text
    doc = json.loads(out.read_text())
    assert "git_revision" in doc["provenance"]
    assert len(doc["runs"]) == 2 and {r["beta_deg"] for r in doc["runs"]} == {0.0, 30.0}
    for run in doc["runs"]:
        assert run["sigma_peak"] > 0 and run["eps_y"] == pytest.approx(run["sigma_peak"] / 2)
    names = {r["name"] for r in doc["rows"]}
    assert {"theta_max_phi65_p8_n12", "theta_sh_phi65_p8_n12", "sigma_y_p8_phi65_n12"} <= names
    for row in doc["rows"]:
        assert set(ROW_KEYS) <= set(row)
    # n = 12 is too small for the far-field annulus [4h, L/4): reported as inconclusive, not a
    # crash and not a pass
    theta = next(r for r in doc["rows"] if r["name"] == "theta_max_phi65_p8_n12")
    assert theta["passed"] is None


def test_analyze_rejects_a_non_run_file(tmp_path, capsys):
    bad = tmp_path / "x.h5"
    bad.write_text("not hdf5")
    assert main(["analyze", str(bad)]) == 2
    assert "not a readable HDF5 run file" in capsys.readouterr().err


def test_validate_far_field_only_prints_and_writes_the_table(tmp_path, capsys):
    out = tmp_path / "v.json"
    code = main(
        [
            "validate",
            "--preset",
            "quick",
            "--only",
            "far_field",
            "--json",
            str(out),
            "--workdir",
            str(tmp_path / "work"),
            "--workers",
            "1",
        ]
    )
    assert code == 0
    text = capsys.readouterr().out
    assert "far_field_pressure_8h" in text and "preset quick: 0 runs" in text
    doc = json.loads(out.read_text())
    assert doc["preset"]["name"] == "quick" and doc["n_runs"] == 0
    assert all(r["passed"] is True for r in doc["rows"]) and len(doc["rows"]) == 9


def test_validate_rejects_unknown_families(capsys):
    assert main(["validate", "--only", "theta_max_phi99"]) == 2
    assert "unknown row families" in capsys.readouterr().err


def test_validate_exit_status_follows_the_register(tmp_path, capsys):
    # The far-field rows pass; registering one of them as a known FAIL makes its PASS unexpected.
    register = tmp_path / "expected.toml"
    register.write_text(
        '[far_field_pressure_8h]\nverdict = "FAIL"\nreason = "test entry"\n'
        'study = "none"\npresets = ["quick"]\n'
    )
    arguments = [
        "validate",
        "--preset",
        "quick",
        "--only",
        "far_field",
        "--workers",
        "1",
        "--workdir",
        str(tmp_path / "work"),
    ]
    assert main(arguments + ["--register", str(register)]) == 1
    text = capsys.readouterr().out
    assert "PASS (unexpected)" in text
    assert "UNEXPECTED: far_field_pressure_8h: PASS (unexpected: FAIL expected)" in text
    # the same entry for another preset does not apply to quick
    register.write_text(register.read_text().replace('["quick"]', '["paper"]'))
    assert main(arguments + ["--register", str(register)]) == 0
    assert "every row has its registered verdict" in capsys.readouterr().out


def test_validate_rejects_a_malformed_register_before_any_run(tmp_path, capsys):
    register = tmp_path / "expected.toml"
    register.write_text(
        '[theta_sh_phi65]\nverdict = "MAYBE"\nreason = "x"\nstudy = "y"\npresets = ["quick"]\n'
    )
    assert main(["validate", "--register", str(register), "--workdir", str(tmp_path / "work")]) == 2
    err = capsys.readouterr().err
    assert "verdict must be one of ('FAIL', 'INCONCLUSIVE')" in err
    assert not (tmp_path / "work").exists() or not any((tmp_path / "work").iterdir())
