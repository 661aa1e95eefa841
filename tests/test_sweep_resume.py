"""Kill a sweep with SIGKILL mid-way, restart it: every run finishes, none that was done is
recomputed, interrupted runs resume from their checkpoints, and every file is bit-identical to the
same run made alone.

The kill is deterministic: the sweep process sends itself SIGKILL right after a checkpoint file is
written once two runs are done (``write_run`` is wrapped in the child). An earlier version raced a
poll-and-SIGSTOP loop against runs of a fraction of a second and lost on a fast CI machine, where
the whole sweep finished between two polls."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

from mcepm.sim.parameters import RunParameters, nominal_yield_strain
from mcepm.sim.simulation import checkpoint_path, run_simulation
from mcepm.sweep import read_index, run_sweep
from mcepm.sweep.runner import run_file_name, sweep_status

BASE = RunParameters().replace(mesh__n=8, output__checkpoint_seconds=0.02)
EPS_Y = nominal_yield_strain(BASE.material, BASE.loading)
#: Six runs of 0.2-0.7 s each (CI machine), checkpointed every 0.02 s: each writes several.
RUNS = [
    BASE.replace(loading__strain_max=2.0 * EPS_Y, loading__pressure=pressure, seed=seed)
    for pressure in (4.0, 8.0)
    for seed in (0, 1, 2)
]

#: Provenance that may differ between two runs of the same parameters (time; the checkout's
#: commit and dirty flag, which other work in the checkout may change meanwhile).
_PROVENANCE_STAMPS = ("created_utc", "git_revision")

#: The sweep, run in a child process that kills itself (SIGKILL: no clean-up of any kind) just
#: after a checkpoint is written once at least two runs have finished.
SCRIPT = """
import os, signal, sys
from pathlib import Path
import mcepm.sim.simulation as runner
from mcepm.sim.parameters import RunParameters
from mcepm.sweep import run_sweep
folder = Path(sys.argv[1])
write_run = runner.write_run
def write_run_then_die(path, *args, status, **kwargs):
    out = write_run(path, *args, status=status, **kwargs)
    if status == "checkpoint" and len(list(folder.glob("run-*[0-9a-f].h5"))) >= 2:
        print("self-kill after a checkpoint", flush=True)
        os.kill(os.getpid(), signal.SIGKILL)
    return out
runner.write_run = write_run_then_die
runs = [RunParameters.from_dict(d) for d in __import__("json").loads(sys.argv[2])]
run_sweep(runs, folder, workers=1, processes=False, progress=False, log=print)
"""


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def datasets(path):
    with h5py.File(path, "r") as handle:
        out = {}
        handle.visititems(
            lambda name, item: (
                out.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None
            )
        )
        attributes = {k: v for k, v in handle.attrs.items() if k not in _PROVENANCE_STAMPS}
        attributes.update({f"state@{k}": v for k, v in handle["state"].attrs.items()})
    return out, attributes


def test_a_killed_sweep_restarted_finishes_without_recomputing(tmp_path):
    folder = tmp_path / "sweep"
    payload = json.dumps([p.to_dict() for p in RUNS])
    process = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(folder), payload],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and process.poll() is None:
            try:  # the index is written atomically: a reader never sees it half-written
                read_index(folder)
            except ValueError:
                raise AssertionError("a half-written index was visible") from None
            time.sleep(0.005)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        output = process.communicate(timeout=30)[0].decode()
    assert process.returncode == -signal.SIGKILL, output
    assert "self-kill after a checkpoint" in output, output  # not the deadline's kill

    finished = {p.name: (p.stat().st_mtime_ns, digest(p)) for p in folder.glob("run-*[0-9a-f].h5")}
    statuses = {row["key"]: row["status"] for row in sweep_status(RUNS, folder)}
    assert 2 <= len(finished) < len(RUNS)
    assert list(statuses.values()).count("done") == len(finished)
    interrupted = [
        p
        for p in RUNS
        if run_file_name(p) not in finished and checkpoint_path(folder / run_file_name(p)).exists()
    ]
    assert len(interrupted) == list(statuses.values()).count("interrupted") == 1  # see SCRIPT

    result = run_sweep(RUNS, folder, workers=1, processes=False, progress=False)
    assert result.ok
    assert {o.path.name for o in result.outcomes if o.cached} == set(finished)
    for name, (mtime, content) in finished.items():  # not recomputed, not rewritten
        path = folder / name
        assert path.stat().st_mtime_ns == mtime and digest(path) == content
    assert not list(folder.glob("*.checkpoint.h5"))
    assert [e.status for e in read_index(folder).values()] == ["done"] * len(RUNS)

    for parameters, outcome in zip(
        RUNS, result.outcomes, strict=True
    ):  # each as if it had run alone
        alone = run_simulation(parameters, tmp_path / "alone" / f"{outcome.key}.h5")
        got, got_attributes = datasets(outcome.path)
        expected, expected_attributes = datasets(alone)
        assert got.keys() == expected.keys()
        for name in expected:
            assert np.array_equal(got[name], expected[name]), (outcome.key, name)
        assert got_attributes == expected_attributes
    print(
        f"killed after {len(finished)} of {len(RUNS)} runs; {len(interrupted)} resumed from a "
        "checkpoint"
    )
