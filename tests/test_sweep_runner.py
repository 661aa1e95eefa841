"""run_sweep on a small in-process Dask cluster: results identical to runs made alone, the same
files as cached_run (a cache hit both ways), a failing run isolated, nothing recomputed, interrupted
runs resumed from their checkpoints, half-written files never reported as done."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

import mcepm.sim.simulation as sim_runner
from mcepm.sim.parameters import RunParameters, nominal_yield_strain
from mcepm.sim.simulation import cached_run, checkpoint_path, parameters_hash, run_simulation
from mcepm.sweep import read_index, run_sweep
from mcepm.sweep.runner import SweepError, is_complete, run_file_name, sweep_status

BASE = RunParameters().replace(mesh__n=8)
EPS_Y = nominal_yield_strain(BASE.material, BASE.loading)
#: About 0.2-0.5 s each on one core.
RUNS = [
    BASE.replace(material__phi_deg=phi, loading__strain_max=1.5 * EPS_Y, seed=seed)
    for phi in (30.0, 65.0)
    for seed in (0, 1)
]
#: Valid parameters (the spec accepts them) that fail when the model is built: no element 10^6.
FAILING = BASE.replace(output__probe_elements=(10**6,), loading__strain_max=EPS_Y)


def run_contents(path):
    """Every dataset and attribute of a run file, less the provenance stamps that may differ between
    two runs of the same parameters (time; commit and dirty flag of a checkout being edited)."""
    with h5py.File(path, "r") as handle:
        items = {}
        handle.visititems(
            lambda name, item: (
                items.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None
            )
        )
        attributes = {}
        handle.visititems(
            lambda name, item: attributes.update({f"{name}@{k}": v for k, v in item.attrs.items()})
        )
        attributes.update(
            {k: v for k, v in handle.attrs.items() if k not in ("created_utc", "git_revision")}
        )
    return items, attributes


def assert_same_run(path, reference):
    items, attributes = run_contents(path)
    expected, expected_attributes = run_contents(reference)
    assert items.keys() == expected.keys()
    for name in expected:
        assert np.array_equal(items[name], expected[name]), name
    assert attributes.keys() == expected_attributes.keys()
    for name in expected_attributes:
        assert np.array_equal(attributes[name], expected_attributes[name]), name


def mtimes(folder):
    return {p.name: p.stat().st_mtime_ns for p in folder.glob("run-*.h5")}


@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    )
    connected = Client(cluster)
    yield connected
    connected.close()
    cluster.close()


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """Each run of RUNS made alone with cached_run (no Dask)."""
    folder = tmp_path_factory.mktemp("alone")
    return {parameters_hash(p): cached_run(p, folder) for p in RUNS}


@pytest.fixture(scope="module")
def swept(client, tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    labels = [{"material.phi_deg": p.material.phi_deg, "seed": p.seed} for p in RUNS] + [{"bad": 1}]
    result = run_sweep(RUNS + [FAILING], folder, client=client, progress=False, labels=labels)
    return folder, result


def test_results_are_identical_to_each_run_made_alone(swept, alone):
    folder, result = swept
    assert [o.status for o in result.outcomes] == ["done"] * 4 + ["failed"]
    for outcome, parameters in zip(result.outcomes[: len(RUNS)], RUNS, strict=True):
        assert (
            outcome.path == folder / run_file_name(parameters) == folder / alone[outcome.key].name
        )
        assert not outcome.cached and outcome.seconds > 0
        assert_same_run(outcome.path, alone[outcome.key])
    assert not list(folder.glob("*.checkpoint.h5")) and not list(folder.glob(".*"))


def test_a_failing_run_is_recorded_with_its_error_and_the_others_finish(swept):
    folder, result = swept
    assert not result.ok and result.counts() == {"total": 5, "done": 4, "cached": 0, "failed": 1}
    (failed,) = result.failed
    assert failed.error.startswith("ValueError: output.probe_elements must lie in [0, 128)")
    assert result.paths[-1] is None and all(result.paths[:4])
    entries = read_index(folder)
    assert entries[failed.key].status == "failed" and entries[failed.key].error == failed.error
    assert entries[failed.key].varied == {"bad": 1}
    assert "build_model" in entries[failed.key].traceback
    assert [entries[o.key].status for o in result.outcomes[:4]] == ["done"] * 4
    index = json.loads(result.index.read_text())
    assert index["counts"] == {"pending": 0, "done": 4, "failed": 1}
    assert json.loads(index["provenance"]["parameters"]) == {"runs": 5}
    with pytest.raises(SweepError, match="1 of 5 runs failed"):
        result.raise_for_failures()


def test_a_sweep_folder_is_a_run_cache_and_a_rerun_recomputes_nothing(swept, client, monkeypatch):
    folder, _ = swept
    before = mtimes(folder)

    def no_simulation(*args, **kwargs):
        raise AssertionError("a finished run was recomputed")

    monkeypatch.setattr(sim_runner, "run_simulation", no_simulation)
    for parameters in RUNS:  # cached_run finds the sweep's files
        assert cached_run(parameters, folder) == folder / run_file_name(parameters)
    again = run_sweep(RUNS, folder, client=client, progress=False)
    assert again.ok and all(o.cached and o.seconds == 0 for o in again.outcomes)
    skipped = run_sweep(
        RUNS + [FAILING], folder, scheduler="inline", progress=False, retry_failed=False
    )
    assert skipped.outcomes[-1].status == "failed" and skipped.outcomes[-1].seconds == 0
    assert mtimes(folder) == before
    statuses = [row["status"] for row in sweep_status(RUNS + [FAILING], folder)]
    assert statuses == ["done"] * 4 + ["failed"]


def test_runs_of_cached_run_are_hits_for_a_sweep_and_other_entries_of_the_index_are_kept(tmp_path):
    existing = cached_run(RUNS[0], tmp_path)
    stamp = existing.stat().st_mtime_ns
    result = run_sweep(RUNS[:2] + [RUNS[0]], tmp_path, scheduler="inline", progress=False)
    assert [o.cached for o in result.outcomes] == [True, False, True]
    assert result.outcomes[0] is result.outcomes[2] and result.counts()["total"] == 2
    assert existing.stat().st_mtime_ns == stamp
    run_sweep(RUNS[2:3], tmp_path, scheduler="inline", progress=False)
    assert set(read_index(tmp_path)) == {parameters_hash(p) for p in RUNS[:3]}


def test_an_interrupted_run_resumes_from_its_checkpoint(client, tmp_path, monkeypatch):
    parameters = RUNS[1].replace(output__checkpoint_seconds=0.01)
    reference = run_simulation(parameters, tmp_path / "alone" / "run.h5")
    out = tmp_path / run_file_name(parameters)

    class Interrupted(Exception):
        pass

    def interrupt(state, *_):
        raise Interrupted

    with pytest.raises(Interrupted):
        run_simulation(parameters, out, on_checkpoint=interrupt)
    assert checkpoint_path(out).exists() and not out.exists()
    assert [row["status"] for row in sweep_status([parameters], tmp_path)] == ["interrupted"]
    read = []
    original = sim_runner.read_run
    monkeypatch.setattr(sim_runner, "read_run", lambda path: read.append(path) or original(path))
    result = run_sweep([parameters], tmp_path, client=client, progress=False)
    assert result.ok and checkpoint_path(out) in read and not checkpoint_path(out).exists()
    assert_same_run(out, reference)


def test_half_written_or_foreign_files_are_never_reported_done_but_recomputed(tmp_path, alone):
    # A checkpoint renamed to the final name (status "checkpoint"): not complete, so not done.
    parameters = RUNS[2]
    out = tmp_path / run_file_name(parameters)
    out.write_bytes(alone[parameters_hash(parameters)].read_bytes())
    with h5py.File(out, "r+") as handle:
        handle.attrs["status"] = "checkpoint"
    truncated = tmp_path / run_file_name(RUNS[3])
    truncated.write_bytes(alone[parameters_hash(RUNS[3])].read_bytes()[:5000])
    assert not is_complete(out, parameters_hash(parameters))
    assert not is_complete(truncated, parameters_hash(RUNS[3]))
    # Neither is reused nor a permanent failure: both are moved aside and recomputed.
    with pytest.warns(UserWarning, match="recomputed"):
        result = run_sweep([parameters, RUNS[3]], tmp_path, scheduler="inline", progress=False)
    assert [o.status for o in result.outcomes] == ["done", "done"]
    assert [e.status for e in read_index(tmp_path).values()] == ["done", "done"]
    assert len(list(tmp_path.glob("*.corrupt-*"))) == 2
    for run in (parameters, RUNS[3]):
        key = parameters_hash(run)
        assert is_complete(tmp_path / run_file_name(run), key)
        with h5py.File(tmp_path / run_file_name(run)) as new, h5py.File(alone[key]) as reference:
            assert np.array_equal(new["records/sigma"][()], reference["records/sigma"][()])


def test_an_index_that_says_done_without_the_file_is_corrected(tmp_path):
    run_sweep(RUNS[:1], tmp_path, scheduler="inline", progress=False)
    (tmp_path / run_file_name(RUNS[0])).unlink()
    assert [row["status"] for row in sweep_status(RUNS[:1], tmp_path)] == ["pending"]
    result = run_sweep(RUNS[:1], tmp_path, scheduler="inline", progress=False)
    assert result.ok and not result.outcomes[0].cached


def count_records(path):
    with h5py.File(path, "r") as handle:
        return int(handle["records/strain"].shape[0])


def test_analyse_runs_on_the_worker_for_new_and_finished_runs(swept, client):
    folder, _ = swept
    result = run_sweep(RUNS[:2], folder, client=client, progress=False, analyse=count_records)
    assert result.ok and all(o.cached for o in result.outcomes)
    assert [o.value for o in result.outcomes] == [count_records(o.path) for o in result.outcomes]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"workers": 0}, "workers must be an integer >= 1"),
        ({"labels": [{}]}, "labels must have one entry per parameter set"),
        ({"scheduler": "tcp://127.0.0.1:1", "workers": 2}, "workers sizes a local cluster"),
        ({"client": object(), "scheduler": "inline"}, "either client or scheduler"),
        (
            {"scheduler": "cluster"},
            "scheduler must be 'local', 'inline' or a Dask scheduler address",
        ),
    ],
)
def test_invalid_arguments(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        run_sweep(RUNS[:2], tmp_path, progress=False, **kwargs)
    with pytest.raises(ValueError, match=r"parameter_sets\[0\] must be a RunParameters"):
        run_sweep([{"seed": 1}], tmp_path, progress=False)


def test_a_local_cluster_does_not_warn_when_another_holds_the_default_port():
    """Two mcepm jobs at once: the second one's cluster takes a free port for its HTTP server
    instead of warning that 8787 (distributed's default) is in use."""
    import socket
    import warnings

    from mcepm.sweep.runner import _connect

    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))  # fails if something already holds it: just as good
        holder.listen()
    except OSError:
        pass
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            client, to_close = _connect(None, None, 1, False)
            try:
                assert client.submit(abs, -3).result() == 3
            finally:
                for thing in to_close:
                    thing.close()
        assert not [w for w in caught if "already in use" in str(w.message)]
    finally:
        holder.close()
