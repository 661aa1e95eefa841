"""HDF5 run files, checkpoints, bit-identical resume and the ``mcepm run`` command."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from mcepm.cli import main
from mcepm.sim.parameters import MeshParameters, RunParameters
from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import cached_run, checkpoint_path, parameters_hash, run_simulation

PARAMETERS = RunParameters(mesh=MeshParameters(n=12), seed=5).replace(
    loading__strain_max=5.0, output__snapshot_strains=(1.0, 4.5)
)


class Interrupted(Exception):
    pass


def _datasets(path):
    with h5py.File(path, "r") as handle:
        out = {}
        handle.visititems(
            lambda name, item: (
                out.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None
            )
        )
        attributes = {k: handle.attrs[k] for k in handle.attrs}
        state_attributes = {k: handle["state"].attrs[k] for k in handle["state"].attrs}
    return out, attributes, state_attributes


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reference") / "run.h5"
    run_simulation(PARAMETERS, out)
    return out


def test_run_file_contents_and_provenance(reference_run):
    run = read_run(reference_run)
    assert run.complete and run.parameters == PARAMETERS
    assert run.attributes["seed"] == str(PARAMETERS.seed)
    assert run.attributes["mcepm_version"] and run.attributes["git_revision"]
    assert json.loads(run.attributes["parameters"])["mesh"]["n"] == 12
    assert run.mesh["triangles"].shape == (2 * 12**2, 3) and run.mesh["min_angle_deg"] > 20
    assert len(run.snapshots) == 2 and run.snapshots[0]["stress"].shape == (3, 2 * 12**2)
    records = run.records
    assert records["strain"][-1] == pytest.approx(PARAMETERS.loading.strain_max)
    assert records["event_element"].size == records["event_d_eps_p"].size > 0
    assert not checkpoint_path(reference_run).exists()


def test_reading_without_records_gives_the_same_final_state_and_mesh(reference_run):
    full, final = read_run(reference_run), read_run(reference_run, with_records=False)
    assert final.records == {} and final.snapshots == [] and len(full.snapshots) == 2
    assert final.parameters == full.parameters and final.attributes == full.attributes
    assert final.state.equal(full.state) and final.rng_state == full.rng_state
    assert set(final.mesh) == set(full.mesh)
    for name, values in full.mesh.items():
        assert np.array_equal(final.mesh[name], values), name


def test_resume_after_interruption_is_bit_identical(reference_run, tmp_path):
    out = tmp_path / "run.h5"
    parameters = PARAMETERS.replace(output__checkpoint_seconds=0.01)
    count = {"n": 0}

    def interrupt(state, *_):
        count["n"] += 1
        if count["n"] == 3:
            assert 0 < state.strain < PARAMETERS.loading.strain_max
            raise Interrupted

    with pytest.raises(Interrupted):
        run_simulation(parameters, out, on_checkpoint=interrupt)
    assert not out.exists() and checkpoint_path(out).exists()
    assert read_run(checkpoint_path(out)).attributes["status"] == "checkpoint"
    run_simulation(parameters, out, resume=True)
    resumed, _, resumed_state = _datasets(out)
    uninterrupted, _, reference_state = _datasets(reference_run)
    assert resumed.keys() == uninterrupted.keys()
    for name in uninterrupted:
        assert np.array_equal(resumed[name], uninterrupted[name]), name
    assert resumed_state == reference_state  # rng state and scalars


def test_resume_refuses_other_parameters(tmp_path):
    out = tmp_path / "run.h5"
    parameters = PARAMETERS.replace(output__checkpoint_seconds=0.01)

    def interrupt(*_):
        raise Interrupted

    with pytest.raises(Interrupted):
        run_simulation(parameters, out, on_checkpoint=interrupt)
    with pytest.raises(ValueError, match="other parameters"):
        run_simulation(parameters.replace(material__phi_deg=30.0), out, resume=True)


def test_killed_process_resumes_to_the_same_result(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text(
        "seed = 6\n[mesh]\nn = 16\n[loading]\nstrain_max = 14.0\n"
        "[output]\ncheckpoint_seconds = 0.1\n"
    )
    reference = tmp_path / "reference.h5"
    assert main(["run", "--config", str(config), "--out", str(reference), "--quiet"]) == 0
    out = tmp_path / "killed.h5"
    command = [
        sys.executable,
        "-m",
        "mcepm.cli",
        "run",
        "--config",
        str(config),
        "--out",
        str(out),
        "--quiet",
    ]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not checkpoint_path(out).exists() and time.monotonic() < deadline:
        assert process.poll() is None, "the run exited before its first checkpoint"
        time.sleep(0.01)
    assert checkpoint_path(out).exists(), "no checkpoint within 120 s"
    time.sleep(0.05)
    assert process.poll() is None, "the run finished before it could be killed"
    os.kill(process.pid, signal.SIGKILL)  # at an arbitrary moment, possibly mid-checkpoint
    process.wait()
    assert not out.exists()
    assert main(["run", "--config", str(config), "--out", str(out), "--resume", "--quiet"]) == 0
    resumed, _, _ = _datasets(out)
    uninterrupted, _, _ = _datasets(reference)
    for name in uninterrupted:
        assert np.array_equal(resumed[name], uninterrupted[name]), name


def test_cli_run_with_overrides(tmp_path, capsys):
    out = tmp_path / "cli.h5"
    assert (
        main(
            [
                "run",
                "--preset",
                "quick",
                "--n",
                "10",
                "--phi",
                "30",
                "--pressure",
                "4",
                "--strain-max",
                "2.0",
                "--seed",
                "2",
                "--beta",
                "15",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    run = read_run(out)
    assert (
        run.parameters.mesh.n,
        run.parameters.material.phi_deg,
        run.parameters.loading.pressure,
        run.parameters.loading.beta_deg,
        run.parameters.seed,
    ) == (10, 30.0, 4.0, 15.0, 2)
    assert str(out) in capsys.readouterr().out


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        (["--phi", "95"], "material.phi_deg"),
        (["--n", "4"], "mesh.n"),
        (["--pressure", "nan"], "loading.pressure"),
    ],
)
def test_cli_run_rejects_bad_input_cleanly(tmp_path, capsys, arguments, fragment):
    out = tmp_path / "bad.h5"
    assert main(["run", "--out", str(out), "--quiet", *arguments]) == 2
    assert fragment in capsys.readouterr().err
    assert not out.exists()


def test_read_run_rejects_other_files(tmp_path):
    path = tmp_path / "other.h5"
    path.write_bytes(b"not hdf5")
    with pytest.raises(ValueError, match="not a readable HDF5 run file"):
        read_run(path)


def test_cached_run_simulates_once_and_keys_on_the_parameters(tmp_path):
    parameters = RunParameters(mesh=MeshParameters(n=10), seed=2).replace(loading__strain_max=2.0)
    first = cached_run(parameters, tmp_path)
    modified = first.stat().st_mtime_ns
    assert cached_run(parameters, tmp_path) == first and first.stat().st_mtime_ns == modified
    other = cached_run(parameters.replace(seed=3), tmp_path)
    assert other != first and parameters_hash(parameters) in first.name
    assert read_run(other).parameters.seed == 3
    # Speed-only settings do not change the key; settings that change the bits do.
    assert cached_run(parameters.replace(dynamics__cache_megabytes=10.0), tmp_path) == first
    assert parameters_hash(
        parameters.replace(dynamics__incremental_max_active=0)
    ) != parameters_hash(parameters)
