"""Every command-line error is one line ``mcepm: error: ...`` -- argparse's own too (the usage block
is for ``--help``) -- with exit status 2 for bad input; warnings are one line ``mcepm: warning:``;
a missing file is a FileNotFoundError to Python callers.

Until 2026-12-24 (c893ec7) argparse printed its 5-9-line usage block before ``mcepm run: error:
...``, and ``mcepm.load("missing.h5")`` raised ValueError."""

from __future__ import annotations

import subprocess
import sys
import warnings

import pytest

import mcepm
from mcepm.cli import main


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        (["run", "--platens", "sticky", "--out", "r.h5"], "argument --platens: invalid choice"),
        (["run", "--geometry", "foo", "--out", "r.h5"], "argument --geometry: invalid choice"),
        (["run", "--n", "3.5", "--out", "r.h5"], "argument --n: invalid int value: '3.5'"),
        (["run", "--n", "8"], "the following arguments are required: --out"),
        (["validate", "--preset", "nosuch"], "argument --preset: invalid choice: 'nosuch'"),
        (["figures", "--only", "nosuch"], "argument --only: invalid choice: 'nosuch'"),
        (["theory"], "the following arguments are required: ACTION"),
        ([], "the following arguments are required: COMMAND"),
        (["nosuch"], "argument COMMAND: invalid choice: 'nosuch'"),
        (["run", "--out", "r.h5", "--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_argparse_errors_are_one_line_with_status_2(capsys, arguments, fragment):
    with pytest.raises(SystemExit) as exited:
        main(arguments)
    assert exited.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("mcepm: error: ") and captured.err.count("\n") == 1
    assert fragment in captured.err and "usage:" not in captured.err


def test_the_usage_is_still_there_on_request(capsys):
    with pytest.raises(SystemExit) as exited:
        main(["run", "--help"])
    assert exited.value.code == 0 and "usage: mcepm run" in capsys.readouterr().out


def test_the_console_script_says_the_same(tmp_path):
    completed = subprocess.run(
        [sys.executable, "-m", "mcepm.cli", "run", "--platens", "sticky", "--out", "r.h5"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert completed.returncode == 2
    assert completed.stderr == (
        "mcepm: error: argument --platens: invalid choice: 'sticky' "
        "(choose from 'frictionless', 'rough')\n"
    )


def test_a_warning_is_one_line(tmp_path, capsys, monkeypatch):
    from mcepm.cli import run_command

    def warn_and_finish(arguments):
        warnings.warn("something the user should know", UserWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(run_command, "run_command", warn_and_finish)
    assert main(["run", "--n", "8", "--out", str(tmp_path / "r.h5")]) == 0
    assert capsys.readouterr().err == "mcepm: warning: something the user should know\n"


def test_missing_files_are_file_not_found_errors_from_the_api(tmp_path):
    missing = tmp_path / "missing.h5"
    with pytest.raises(FileNotFoundError, match="run file .*missing.h5 does not exist") as raised:
        mcepm.load(missing)
    assert raised.value.filename == str(missing) and raised.value.errno == 2
    with pytest.raises(FileNotFoundError, match="missing.h5 does not exist"):
        mcepm.analyse([missing])
    with pytest.raises(FileNotFoundError, match="register .*nothing.toml does not exist"):
        mcepm.validate("quick", workdir=tmp_path / "runs", register=tmp_path / "nothing.toml")
    from mcepm.sim.parameters import load_toml

    with pytest.raises(FileNotFoundError, match="config file .*run.toml does not exist"):
        load_toml(tmp_path / "run.toml")


def test_a_missing_input_file_is_still_bad_input_on_the_command_line(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "missing.h5")]) == 2
    err = capsys.readouterr().err
    assert err == f"mcepm: error: run file {tmp_path / 'missing.h5'} does not exist\n"
