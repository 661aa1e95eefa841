"""A full disk, on a real size-limited file system: one line naming the file and the cause, exit
status 1, no temporary file left, the last good checkpoint kept -- and no segmentation fault.

Until 2026-12-24 (c893ec7) a run file written straight through HDF5 crashed the process when the
disk filled: HDF5 writes a dataset's compressed chunks when h5py closes the dataset (at garbage
collection), a failed write there frees the dataset but keeps its id, and closing the file then
walks the freed dataset (:func:`mcepm.common.atomic.atomic_hdf5` says why in full). The earlier
test of this only simulated the error (a monkeypatched ``h5py.File``), which never reaches HDF5.

Each test mounts its own small tmpfs (``mount -t tmpfs -o size=1m``, as root: CI runs as root),
fills it but for a few kB and unmounts it afterwards; it is skipped, saying why, where that is not
possible. The commands run in a child process, so that a crash is an exit status, not the end of
pytest itself.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid

import numpy as np
import pytest

from mcepm.sim.parameters import RunParameters
from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import checkpoint_path, run_simulation

TINY = RunParameters().replace(mesh__n=8, loading__strain_max=2.0)  # a run file of about 50 kB


def _mount(folder, size: str) -> str | None:
    """Mount a tmpfs of ``size`` on ``folder``; the reason it cannot be done, or None."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return "mounting a size-limited tmpfs needs root (CI runs the tests as root)"
    try:
        mounted = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError) as error:
        return f"mount could not run ({error})"
    if mounted.returncode != 0:
        return f"mount -t tmpfs failed: {mounted.stderr.strip() or mounted.returncode}"
    return None


class SmallDisk:
    """A mounted tmpfs: :meth:`fill` leaves ``bytes_free`` of it free, :meth:`empty` frees it."""

    def __init__(self, folder):
        self.folder = folder
        self.filler = folder / f"filler-{uuid.uuid4().hex[:8]}"

    def free(self) -> int:
        stats = os.statvfs(self.folder)
        return stats.f_bavail * stats.f_frsize

    def fill(self, bytes_free: int) -> None:
        size = self.free() - bytes_free
        with open(self.filler, "ab") as filler:
            filler.write(b"\0" * max(size, 0))
        assert self.free() <= bytes_free + 4096

    def empty(self) -> None:
        self.filler.unlink(missing_ok=True)

    def leftovers(self) -> list[str]:
        """Every file on the disk but the filler: what a failed write must not leave."""
        return sorted(p.name for p in self.folder.iterdir() if p != self.filler)


@pytest.fixture
def small_disk(tmp_path):
    folder = tmp_path / "small_disk"
    folder.mkdir()
    reason = _mount(folder, "1m")
    if reason is not None:
        pytest.skip(reason)
    try:
        yield SmallDisk(folder)
    finally:
        subprocess.run(["umount", str(folder)], capture_output=True, timeout=30)


def _mcepm(*arguments: str, cwd) -> subprocess.CompletedProcess:
    """``mcepm ARGUMENTS`` in a child process (a crash there is an exit status here)."""
    return subprocess.run(
        [sys.executable, "-m", "mcepm.cli", *arguments],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env={**os.environ, "MCEPM_CACHE": str(cwd / "cache")},
    )


def _assert_one_line_error(completed, fragment: str) -> str:
    """The child exited 1 with a last stderr line ``mcepm: error: ...`` containing ``fragment``,
    and printed no traceback from Python or h5py; returns that line."""
    err = completed.stderr
    assert completed.returncode == 1, (completed.returncode, err[-3000:])
    for crash in ("Traceback", "Exception ignored", "Segmentation", "HDF5-DIAG"):
        assert crash not in err, err[-3000:]
    last = err.strip().splitlines()[-1]
    assert last.startswith("mcepm: error: ") and fragment in last, err[-3000:]
    return last


def _write_config(path, parameters: RunParameters) -> None:
    """``parameters`` as the TOML file of ``mcepm run --config``."""
    lines = []
    for section, values in parameters.to_dict().items():
        if not isinstance(values, dict):
            lines.insert(0, f"{section} = {values!r}")
            continue
        lines.append(f"[{section}]")
        for name, value in values.items():
            if value is None:
                continue
            if isinstance(value, bool):
                text = "true" if value else "false"
            elif isinstance(value, str):
                text = f'"{value}"'
            elif isinstance(value, (list, tuple)):
                text = "[" + ", ".join(repr(v) for v in value) + "]"
            else:
                text = repr(value)
            lines.append(f"{name} = {text}")
    path.write_text("\n".join(lines) + "\n")


def test_a_run_on_a_full_disk_is_one_line_and_leaves_nothing(small_disk, tmp_path):
    small_disk.fill(16_384)
    out = small_disk.folder / "r.h5"
    completed = _mcepm(
        "run", "--n", "8", "--strain-max", "2", "--out", str(out), "--quiet", cwd=tmp_path
    )
    line = _assert_one_line_error(completed, "No space left on device")
    assert line == f"mcepm: error: cannot write {out}: No space left on device"
    assert small_disk.leftovers() == []  # no r.h5, no temporary file, no checkpoint


def test_a_checkpoint_on_a_full_disk_keeps_the_last_good_one_and_resumes_bit_identically(
    small_disk, tmp_path
):
    from resume import Interrupted

    # past the peak (eps_y is about 4 here): a few tenths of a second, a checkpoint every 10 ms
    parameters = TINY.replace(loading__strain_max=8.0, output__checkpoint_seconds=0.01)
    out = small_disk.folder / "r.h5"
    count = {"n": 0}

    def interrupt(*_):
        count["n"] += 1
        if count["n"] == 2:
            raise Interrupted

    with pytest.raises(Interrupted):
        run_simulation(parameters, out, on_checkpoint=interrupt)
    saved = checkpoint_path(out)
    good = saved.read_bytes()
    small_disk.fill(8_192)  # the next checkpoint, larger than this one, does not fit
    config = tmp_path / "run.toml"
    _write_config(config, parameters)
    completed = _mcepm(
        "run", "--config", str(config), "--out", str(out), "--resume", "--quiet", cwd=tmp_path
    )
    _assert_one_line_error(completed, f"{saved}: No space left on device")
    assert small_disk.leftovers() == [saved.name]  # the checkpoint, and nothing else
    assert saved.read_bytes() == good
    small_disk.empty()
    run_simulation(parameters, out, resume=True)
    # checkpoints change no bit of a run: the reference need not write them
    uninterrupted_parameters = parameters.replace(output__checkpoint_seconds=60.0)
    reference = run_simulation(uninterrupted_parameters, tmp_path / "reference.h5")
    resumed, uninterrupted = read_run(out), read_run(reference)
    assert resumed.state.equal(uninterrupted.state)
    for name, values in uninterrupted.records.items():
        assert np.array_equal(resumed.records[name], values), name


def test_the_run_cache_on_a_full_disk_is_one_line_and_stops_the_runs(small_disk, tmp_path):
    """``mcepm validate`` makes its runs in the run cache (``--workdir``) through the sweep runner:
    the first run that finds the disk full stops them all (each later one would do its work for
    nothing) with one line naming its file."""
    small_disk.fill(24_576)  # the sweep's index fits, a run file does not
    completed = _mcepm(
        "validate",
        "--only",
        "stress_strain",
        "--n",
        "8",
        "--samples",
        "2",
        "--betas",
        "0",
        "--workers",
        "1",
        "--workdir",
        str(small_disk.folder),
        cwd=tmp_path,
    )
    line = _assert_one_line_error(completed, ": No space left on device")
    assert "run-" in line and line.endswith(".h5: No space left on device")
    assert [name for name in small_disk.leftovers() if name != "index.json"] == []
    assert completed.stderr.count("[FAILED]") == 1  # the second run was never started


def test_a_json_write_on_a_full_disk_names_its_file(small_disk):
    """Ledger entries, sweep indexes and tables are JSON written through the same atomic path:
    the OSError names the target, not the temporary file, and no temporary file stays."""
    from mcepm.common import write_json

    small_disk.fill(4_096)
    target = small_disk.folder / "entry.json"
    with pytest.raises(OSError) as raised:
        write_json(target, {"values": list(range(20_000))})
    assert raised.value.filename == str(target) and raised.value.errno == 28
    assert small_disk.leftovers() == []
