"""Temporary files of a writer that was killed (``kill -9`` during a checkpoint, a killed
``mcepm figures`` leaving ``.run-*.h5`` in the run cache) are removed by the next writer of the same
target, which says so in one line; those of live processes and of other hosts are never touched.

Until 2026-12-24 (c893ec7) a temporary file was ``.<stem>.<random><suffix>``: nothing could tell
whose it was, so nothing ever removed one."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import textwrap
import warnings

import pytest

from mcepm.common.atomic import atomic_output_path, write_json
from mcepm.sim.parameters import RunParameters
from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import cached_run, checkpoint_path, parameters_hash, run_simulation

TINY = RunParameters().replace(mesh__n=8, loading__strain_max=2.0)


def _host() -> str:
    """This machine's name as temporary file names spell it (no dot: it separates their parts)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname()) or "host"


def _dead_pid() -> int:
    """The id of a process that has ended (a child that exited and was reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def _killed_mid_write(target) -> None:
    """A child process that starts the atomic write of ``target``, writes part of it and is
    killed (SIGKILL) before the rename, as ``kill -9`` during a checkpoint write is."""
    script = textwrap.dedent(
        """
        import os, signal, sys
        from pathlib import Path
        from mcepm.common.atomic import atomic_output_path
        with atomic_output_path(sys.argv[1]) as temporary:
            Path(temporary).write_bytes(b"\\x89HDF\\r\\n\\x1a\\n half an image")
            os.kill(os.getpid(), signal.SIGKILL)
        """
    )
    killed = subprocess.run([sys.executable, "-c", script, str(target)], capture_output=True)
    assert killed.returncode == -9, killed.stderr


def _temporaries(folder, stem):
    """The hidden files of target ``<stem>.*`` in ``folder``: temporary files, whatever their
    naming."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(f".{stem}."))


def test_a_temporary_file_names_its_process_and_host(tmp_path):
    with atomic_output_path(tmp_path / "r.h5") as temporary:
        name = temporary.name
        assert re.fullmatch(rf"\.r\.tmp-{os.getpid()}-{re.escape(_host())}\.\w+\.h5", name), name
    assert not (tmp_path / name).exists() and (tmp_path / "r.h5").exists()


def test_the_next_writer_removes_only_what_dead_processes_of_this_host_left(tmp_path):
    dead, host = _dead_pid(), _host()
    stale = tmp_path / f".table.tmp-{dead}-{host}.abc123.json"
    live = tmp_path / f".table.tmp-{os.getppid()}-{host}.def456.json"  # our parent: alive
    foreign = tmp_path / f".table.tmp-{dead}-{host}x.ghi789.json"  # another host's: unknowable
    other_target = tmp_path / f".table.checkpoint.tmp-{dead}-{host}.jkl012.json"
    unrelated = tmp_path / ".table.mno345.json"  # not a name this module makes
    for path in (stale, live, foreign, other_target, unrelated):
        path.write_text("{")
    with pytest.warns(UserWarning) as caught:
        write_json(tmp_path / "table.json", {"a": 1})
    (message,) = [str(w.message) for w in caught]
    assert "\n" not in message and stale.name in message and f"process(es) {dead}" in message
    assert not stale.exists()
    assert live.exists() and foreign.exists() and other_target.exists() and unrelated.exists()
    with warnings.catch_warnings():  # nothing left to remove: no warning
        warnings.simplefilter("error")
        write_json(tmp_path / "table.json", {"a": 2})


def test_a_checkpoint_write_killed_by_sigkill_is_cleaned_by_the_resume(tmp_path):
    out = tmp_path / "r.h5"
    _killed_mid_write(checkpoint_path(out))
    (left,) = _temporaries(tmp_path, "r.checkpoint")
    with pytest.warns(UserWarning, match=f"removed 1 temporary file.*{re.escape(left)}"):
        run_simulation(TINY, out, resume=True)
    assert _temporaries(tmp_path, "r.checkpoint") == [] and read_run(out).complete


def test_a_run_cache_write_killed_by_sigkill_is_cleaned_by_the_next_cached_run(tmp_path):
    """What a killed ``mcepm figures`` left in the run cache: ``.run-<hash>.tmp-...h5``."""
    stem = f"run-{parameters_hash(TINY)}"
    _killed_mid_write(tmp_path / f"{stem}.h5")
    assert len(_temporaries(tmp_path, stem)) == 1
    with pytest.warns(UserWarning, match="no longer running"):
        path = cached_run(TINY, tmp_path)
    assert _temporaries(tmp_path, stem) == [] and read_run(path).complete


def test_the_command_line_says_so_in_one_line(tmp_path):
    out = tmp_path / "r.h5"
    _killed_mid_write(out)
    (left,) = _temporaries(tmp_path, "r")
    completed = subprocess.run(
        [sys.executable, "-m", "mcepm.cli", "run", "--n", "8", "--strain-max", "2"]
        + ["--out", str(out), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    (line,) = completed.stderr.strip().splitlines()
    assert line.startswith("mcepm: warning: ") and left in line and "no longer running" in line
    assert _temporaries(tmp_path, "r") == []


def test_removal_is_quiet_and_harmless_when_there_is_nothing(tmp_path):
    from mcepm.common.atomic import remove_stale_temporaries

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert remove_stale_temporaries(tmp_path / "missing_folder" / "r.h5") == []
