"""Near fields by probing (mcepm.sim.probing): the classes are a partition whose members lie far
apart, a class of one element is that element's column bit for bit, the subtraction of the other
members' continuum fields is what makes larger classes accurate, and the parameters that select it
are checked (and leave earlier cache keys alone)."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.sim.model import build_mesh, build_model
from mcepm.sim.parameters import DynamicsParameters, MeshParameters, RunParameters, preset
from mcepm.sim.periodic_kernel import _nearest_image
from mcepm.sim.probing import probe_classes, probe_near_fields, probing_error
from mcepm.sim.simulation import parameters_hash


def _parameters(n, backend="near_field", **dynamics):
    changes = {f"dynamics__{key}": value for key, value in dynamics.items()}
    return RunParameters(mesh=MeshParameters(n=n), seed=3).replace(
        dynamics__response_backend=backend, **changes
    )


def test_classes_partition_the_elements_and_their_members_lie_far_apart():
    """Every element is in one class, and no two members of a class are nearer than the
    guaranteed separation (nearest image), which is the tile side less one cell."""
    mesh = build_mesh(_parameters(48))
    centroids = mesh.centroids()
    classes = probe_classes(centroids, mesh.lx, mesh.ly, separation=16 * mesh.h, cell=mesh.h)
    assert classes.tiles == (3, 3)
    assert np.array_equal(np.sort(classes.members), np.arange(mesh.n_el))
    assert classes.min_separation == pytest.approx(15 * mesh.h)
    sizes = np.diff(classes.offsets)
    assert sizes.max() == 9 and sizes.min() >= 1
    # at most 1.7 times as many classes as elements per tile (cells of one spacing hold ~2 each)
    assert classes.count <= 1.7 * mesh.n_el / 9
    closest = np.inf
    for q in range(classes.count):
        members = classes.members_of(q)
        assert np.all(np.diff(members) > 0)
        d = centroids[members][:, None, :] - centroids[members][None, :, :]
        d[..., 0] = _nearest_image(d[..., 0], mesh.lx)
        d[..., 1] = _nearest_image(d[..., 1], mesh.ly)
        r = np.hypot(d[..., 0], d[..., 1])[~np.eye(members.size, dtype=bool)]
        if r.size:
            closest = min(closest, r.min())
    assert closest >= classes.min_separation


def test_a_cell_of_a_whole_number_of_separations_is_cut_into_that_many_tiles():
    """160 h / 32 h is 4.99999... in floating point: still five tiles of side 32 h (the tile
    side may equal the separation)."""
    mesh = build_mesh(_parameters(20))
    scale = mesh.lx / 160.0
    centroids = mesh.centroids()
    classes = probe_classes(
        centroids, mesh.lx, mesh.ly, separation=32.0 * scale, cell=mesh.lx / 40.0
    )
    assert classes.tiles == (5, 5)


def test_a_cell_smaller_than_two_separations_gives_classes_of_one():
    mesh = build_mesh(_parameters(24))
    classes = probe_classes(mesh.centroids(), mesh.lx, mesh.ly, separation=13 * mesh.h, cell=mesh.h)
    assert classes.tiles == (1, 1) and classes.min_separation == np.inf
    assert classes.count == mesh.n_el and np.all(np.diff(classes.offsets) == 1)


@pytest.mark.parametrize("backend", ["near_field", "continuum_far_field", "coarse_far_field"])
def test_classes_of_one_give_the_on_demand_near_fields_bit_for_bit(backend):
    """On a cell smaller than two probe separations every class is one element: probing solves
    the same blocks of right-hand sides as the on-demand construction, so every stored near field
    has the same bits (weights of the far-field backends included, and the coarse backend's own
    coarse field taken off alike)."""
    probed = build_model(_parameters(24, backend, near_field_construction="probing")).near_field
    on_demand = build_model(_parameters(24, backend)).near_field
    assert probed.computed.all() and not on_demand.computed.any()
    on_demand._ensure(np.arange(on_demand.computed.size))
    assert np.array_equal(probed.values, on_demand.values)
    assert probed._saved.all()  # rebuilt on resume, never stored beside a checkpoint
    if backend != "near_field":  # the weights freed once all are made, rebuilt alike
        assert probed._near_weight is None and on_demand._near_weight is not None
        assert np.array_equal(probed.near_weight(), on_demand.near_weight())
        fresh = build_model(_parameters(24, backend)).near_field
        with pytest.raises(ValueError, match="not made yet"):
            fresh.release_weights()
    else:
        assert probed.near_weight() is None


def test_the_subtraction_makes_shared_solves_accurate():
    """n = 48, R = 4h, classes 15h apart (3 x 3 tiles): with the other members' continuum fields
    subtracted every probed near field is within 1e-3 of its element's self term of the exact
    column (measured 2.0e-4 median, 3.4e-4 largest, 2026-12-24); without the subtraction the
    other members' fields stay in, ten times more (3.3e-3 median, 4.0e-3 largest)."""
    parameters = _parameters(
        48, near_radius=4.0, near_field_construction="probing", probe_separation=16.0
    )
    model = build_model(parameters)
    elements = np.random.default_rng(0).choice(model.n_el, 24, replace=False)
    subtracted = probing_error(model.near_field, elements)
    assert subtracted.max() < 1e-3
    from mcepm.sim.periodic_kernel import periodic_eshelby_kernel

    kernel = periodic_eshelby_kernel(
        model.problem.moduli, model.mesh.lx, model.mesh.ly, volumetric=False
    )
    counts = probe_near_fields(
        model.near_field, kernel, separation=16.0 * model.mesh.h, subtract=False
    )
    assert counts["tiles"] == (3, 3) and counts["right_hand_sides"] == 2 * counts["classes"]
    raw = probing_error(model.near_field, elements)
    assert np.median(raw) > 5 * np.median(subtracted)


def test_probing_parameters_are_checked_and_earlier_keys_unchanged():
    for kwargs, name in (
        (dict(near_field_construction="fft"), "near_field_construction"),
        (dict(near_field_construction="probing"), "near_field_construction"),  # exact backend
        (
            dict(
                response_backend="near_field",
                near_field_construction="probing",
                probe_separation=20.0,
            ),
            "probe_separation",
        ),
        (dict(probe_separation=float("nan")), "probe_separation"),
    ):
        with pytest.raises(ValueError, match=name):
            DynamicsParameters(**kwargs)
    with pytest.raises(ValueError, match="biaxial"):
        preset("quick", "biaxial").replace(
            dynamics__response_backend="near_field", dynamics__near_field_construction="probing"
        )
    near = preset("quick", dynamics__response_backend="near_field")
    # the key of on-demand runs made before probing existed (tests/test_sim_near_field.py)
    assert parameters_hash(near) == parameters_hash(near.replace(dynamics__probe_separation=40.0))
    probing = near.replace(dynamics__near_field_construction="probing")
    assert parameters_hash(probing) != parameters_hash(near)
    assert parameters_hash(probing.replace(dynamics__probe_separation=40.0)) != parameters_hash(
        probing
    )


def test_mcepm_run_makes_probed_near_fields_and_refuses_them_between_platens(tmp_path, capsys):
    """``mcepm run --near-fields probing`` records the construction in the run file; in the
    biaxial sample it is refused in one line naming the parameter (no traceback, no file)."""
    from mcepm.cli import main
    from mcepm.sim.run_file import read_run

    out = tmp_path / "p.h5"
    common = ["run", "--n", "16", "--backend", "near_field", "--near-fields", "probing"]
    assert main([*common, "--strain-max", "0.02", "--out", str(out), "--quiet"]) == 0
    assert read_run(out).parameters.dynamics.near_field_construction == "probing"
    bad = tmp_path / "b.h5"
    assert main([*common, "--geometry", "biaxial", "--out", str(bad), "--quiet"]) != 0
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "near_field_construction" in error[0]
    assert not bad.exists()


def test_probing_shared_between_processes_gives_the_same_bits():
    """n = 48, classes 15 h apart (shared solves): two forked workers write every near field
    into shared memory with the bits of one process, and the build records how many it used;
    the worker count is a speed setting (not in the run's key)."""
    parameters = _parameters(
        48,
        "continuum_far_field",
        near_radius=4.0,
        near_field_construction="probing",
        probe_separation=16.0,
    )
    from mcepm.sim.probing import prepare_fork

    one = build_model(parameters.replace(dynamics__probe_workers=1)).near_field
    two = build_model(parameters.replace(dynamics__probe_workers=2)).near_field
    assert one.probe_counts["workers"] == 1
    assert two.probe_counts["workers"] == (2 if prepare_fork() else 1)
    assert two.computed.all() and np.array_equal(one.values, two.values)
    # back in the process's own memory after the children wrote
    assert two._shared_buffer is None and two.values.flags.owndata
    assert parameters_hash(parameters.replace(dynamics__probe_workers=2)) == parameters_hash(
        parameters
    )
    with pytest.raises(ValueError, match="dynamics.probe_workers must be an integer >= 1"):
        DynamicsParameters(probe_workers=0)
    # a process running other threads does not fork: one worker, the same bits
    import threading

    release = threading.Event()
    thread = threading.Thread(target=release.wait)
    thread.start()
    try:
        threaded = build_model(parameters.replace(dynamics__probe_workers=2)).near_field
    finally:
        release.set()
        thread.join()
    assert threaded.probe_counts["workers"] == 1 and np.array_equal(one.values, threaded.values)


def _open_descriptors() -> int:
    import os

    return len(os.listdir("/proc/self/fd"))


def _all_reaped(pids) -> bool:
    """Whether every one of ``pids`` (children of this process) has been waited for."""
    import os

    for pid in pids:
        try:
            os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            continue
        return False
    return True


@pytest.mark.skipif(not __import__("os").path.isdir("/proc/self/fd"), reason="needs /proc")
def test_run_forked_cleans_up_when_the_parent_or_a_fork_fails(monkeypatch):
    """The parent's own part raising stops the children at once (not after their whole part) and
    reaps them; a fork failing midway closes its pipe and reaps the children already forked; no
    descriptor or zombie is left either way."""
    import os
    import time

    from mcepm.sim.probing import run_forked

    def work(part):
        if part == "parent fails":
            raise KeyError("the parent's part")
        time.sleep(30)  # a child's long part

    real_fork, forked = os.fork, []

    def recorded_fork():
        pid = real_fork()
        if pid:
            forked.append(pid)
        return pid

    monkeypatch.setattr(os, "fork", recorded_fork)
    before = _open_descriptors()
    started = time.perf_counter()
    with pytest.raises(KeyError, match="the parent's part"):
        run_forked(work, ["parent fails", "slow", "slow"])
    assert time.perf_counter() - started < 10
    assert len(forked) == 2 and _all_reaped(forked) and _open_descriptors() == before

    forked.clear()

    def fork_once_then_fail():
        if forked:
            raise OSError(11, "Resource temporarily unavailable")
        return recorded_fork()

    monkeypatch.setattr(os, "fork", fork_once_then_fail)
    with pytest.raises(OSError, match="temporarily unavailable"):
        run_forked(work, ["parent", "slow", "slow"])
    assert len(forked) == 1 and _all_reaped(forked) and _open_descriptors() == before


def test_share_and_unshare_keep_the_values():
    """share_values / unshare_values: the same bits through shared memory and back, in chunks
    smaller than the array (several releases of the mapping)."""
    model = build_model(_parameters(24, "continuum_far_field"))
    near_field = model.near_field
    near_field._ensure(np.arange(40))
    expected = near_field.values.copy()
    near_field.share_values()
    assert near_field._shared_buffer is not None and np.array_equal(near_field.values, expected)
    near_field.values[0, 0, 0] += 1.0  # writable
    near_field.values[0, 0, 0] -= 1.0
    near_field.unshare_values(chunk_bytes=4096)
    assert near_field._shared_buffer is None and np.array_equal(near_field.values, expected)
    near_field.unshare_values()  # nothing shared: nothing to do


def test_a_failing_probing_worker_is_reported_by_the_parent():
    """run_forked: a child's exception reaches the parent as one RuntimeError with the child's
    message, after the parent's own part ran and every child was waited for."""
    from mcepm.sim.probing import run_forked

    done = []

    def work(part):
        if part == "bad":
            raise ValueError("block 7 could not be solved")
        done.append(part)

    with pytest.raises(RuntimeError, match="block 7 could not be solved"):
        run_forked(work, ["good", "bad"])

    def killed(part):
        if part == "child":
            import os
            import signal

            os.kill(os.getpid(), signal.SIGKILL)  # no traceback to send: the exit code says it

    with pytest.raises(RuntimeError, match="exit code -9"):
        run_forked(killed, ["parent", "child"])
    assert done == ["good"]  # the parent's part; the child's list is its own
    run_forked(work, ["first", "second"])  # no failure: nothing raised
