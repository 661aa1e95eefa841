"""The ``mcepm`` console script: version, ``theory angles`` and ``theory derive``."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from importlib.metadata import version

import pytest

from mcepm.cli import main


def test_version_flag_prints_installed_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"mcepm {version('mcepm')}"


def test_angles_json_has_the_fixed_keys_and_acceptance_values(capsys):
    assert main(["theory", "angles", "--phi", "65", "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert {"theta_max_deg", "theta_sh_deg", "theta_mc_deg", "phi_deg", "dilatancy"} <= set(record)
    assert round(record["theta_max_deg"], 2) == 51.55
    assert round(record["theta_sh_deg"], 2) == 58.47
    assert record["phi_deg"] == 65.0 and record["dilatancy"] == 0.0


def test_angles_with_dilatancy_and_phi_r(capsys):
    assert (
        main(["theory", "angles", "--phi", "30", "--dilatancy", "0.2", "--phi-r", "40", "--json"])
        == 0
    )
    record = json.loads(capsys.readouterr().out)
    assert record["theta_mc_deg"] == pytest.approx(65.0)
    assert (
        record["theta_max_deg"] > 45.0 + 30.0 / 8.0
    )  # dilatancy tilts beyond the frictional value


def test_angles_text_output(capsys):
    assert main(["theory", "angles", "--phi", "65"]) == 0
    output = capsys.readouterr().out
    assert "theta_max = 51.55 deg" in output and "theta_sh  = 58.47 deg" in output


def test_invalid_input_is_a_clear_error_not_a_traceback(capsys):
    assert main(["theory", "angles", "--phi", "65", "--dilatancy", "3"]) == 2
    error = capsys.readouterr().err
    assert "dilatancy" in error and "Traceback" not in error
    # each out-of-range option is named; phi = 90 is valid, but theta_MC then needs --phi-r
    for arguments, fragment in (
        (["--phi", "95"], "--phi must lie in [0, 90] degrees"),
        (["--phi", "30", "--phi-r", "90"], "--phi-r must lie in [0, 90) degrees"),
        (["--phi", "90"], "--phi-r defaults to --phi = 90"),
    ):
        assert main(["theory", "angles", *arguments]) == 2, arguments
        assert fragment in capsys.readouterr().err, arguments
    assert main(["theory", "angles", "--phi", "90", "--phi-r", "40"]) == 0


def test_derive_prints_the_chain_and_passes(capsys):
    assert main(["theory", "derive"]) == 0
    output = capsys.readouterr().out
    assert "Oseen tensor" in output and "theta_MC" in output
    assert "cos2theta_sh_equals_2cos2theta_max_for_every_phi_and_d" in output
    assert "[FAILED]" not in output and output.rstrip().endswith("All symbolic checks passed.")


def test_derive_latex(capsys):
    assert main(["theory", "derive", "--latex"]) == 0
    assert "\\frac" in capsys.readouterr().out


def test_console_script_is_installed():
    executable = shutil.which("mcepm") or str(
        __import__("pathlib").Path(sys.executable).with_name("mcepm")
    )
    completed = subprocess.run(
        [executable, "theory", "angles", "--phi", "65", "--json"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    assert round(json.loads(completed.stdout)["theta_sh_deg"], 2) == 58.47


def test_figures_command_writes_the_tiny_preset(tmp_path, capsys):
    out, cache = tmp_path / "figures", tmp_path / "cache"
    assert (
        main(
            [
                "figures",
                "--preset",
                "tiny",
                "--only",
                "fig1",
                "--out",
                str(out),
                "--cache",
                str(cache),
                "--workers",
                "1",
            ]
        )
        == 0
    )
    assert (out / "fig1_far_fields.png").stat().st_size > 10_000
    assert (out / "summary.json").exists()


def test_figures_command_rejects_zero_workers(tmp_path, capsys):
    assert main(["figures", "--preset", "tiny", "--out", str(tmp_path), "--workers", "0"]) == 2
    assert "--workers must be >= 1" in capsys.readouterr().err
