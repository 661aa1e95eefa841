"""The named approximate backend ``near_field`` (mcepm.sim.near_field): its operator equals the
exact one (near now + far at the flush), its neighbour lists, its invariants in a run (the exact
stress at every avalanche end), bit-identical resume, and the parameters that select it."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.sim import compiled_substeps, kernels
from mcepm.sim.model import build_model
from mcepm.sim.near_field import _scatter_near_numpy, near_pairs, scatter_near
from mcepm.sim.parameters import (
    DynamicsParameters,
    MeshParameters,
    RunParameters,
    nominal_yield_strain,
    preset,
)
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_file import read_run
from mcepm.sim.run_loop import advance
from mcepm.sim.simulation import parameters_hash

from resume import assert_resume_is_bit_identical

NEAR = dict(dynamics__response_backend="near_field")


@pytest.fixture(scope="module")
def model_24():
    return build_model(RunParameters(mesh=MeshParameters(n=24), seed=3).replace(**NEAR))


def test_near_now_plus_far_at_the_flush_is_the_exact_change(model_24):
    """For random increments on k <= incremental_max_active elements, the near part applied now
    plus the far part of the flush equals the exact operator's change (one solve) to the float32
    rounding of the stored columns (relative 1e-6 of the largest change); k = 60 > the flush's
    sparse limit 48 flushes by one solve."""
    near_field, exact = model_24.near_field, model_24.response
    rng = np.random.default_rng(0)
    assert near_field.max_sparse == 48
    for k in (1, 5, 30, 60):
        elements = np.sort(rng.choice(model_24.n_el, k, replace=False))
        increments = rng.normal(0, 1e-3, (3, k))
        increments[1] = -increments[0]  # deviatoric (no dilatancy modes in this model)
        pending = np.zeros((3, model_24.n_el))
        now = near_field.apply(elements, increments, pending=pending)
        assert np.array_equal(pending[:, elements], increments)
        later = near_field.flush(pending)
        assert not pending.any() and near_field.flush(pending) is None
        expected = exact.full(elements, increments)
        scale = np.abs(expected).max()
        assert np.abs(now + later - expected).max() < 1e-6 * scale
        outside = np.ones(model_24.n_el, dtype=bool)
        for element in elements:
            outside[
                near_field.indices[near_field.offsets[element] : near_field.offsets[element + 1]]
            ] = False
        assert not now[:, outside].any()  # nothing beyond R before the flush


def test_a_large_avalanche_is_deferred_too_and_flushed_by_one_solve(model_24):
    """More active elements than the flush's sparse limit: the near part now, the rest by one
    solve at the flush; together the exact change."""
    rng = np.random.default_rng(1)
    elements = np.sort(rng.choice(model_24.n_el, 200, replace=False))
    increments = rng.normal(0, 1e-3, (3, 200))
    increments[1] = -increments[0]
    pending = np.zeros((3, model_24.n_el))
    now = model_24.near_field.apply(elements, increments, pending=pending)
    later = model_24.near_field.flush(pending)
    expected = model_24.response.full(elements, increments)
    assert np.abs(now + later - expected).max() < 1e-12 * np.abs(expected).max()


def test_near_pairs_are_the_elements_within_the_radius_by_nearest_image(model_24):
    mesh = model_24.mesh
    radius = 5.0 * mesh.h
    offsets, indices = near_pairs(mesh, radius)
    centroids = mesh.centroids()
    for element in (0, 17, mesh.n_el - 1):
        offset = centroids - centroids[element]
        offset -= np.round(offset / mesh.box) * mesh.box
        expected = np.flatnonzero(np.hypot(offset[:, 0], offset[:, 1]) <= radius)
        assert np.array_equal(indices[offsets[element] : offsets[element + 1]], expected)


def test_near_pairs_of_the_biaxial_sample_do_not_wrap():
    model = build_model(preset("quick", "biaxial", mesh__n=8).replace(**NEAR))
    mesh = model.mesh
    offsets, indices = near_pairs(mesh, 3.0 * mesh.h)
    centroids = mesh.centroids()
    corner = int(np.argmin(centroids.sum(axis=1)))
    distance = np.hypot(*(centroids - centroids[corner]).T)
    assert np.array_equal(
        indices[offsets[corner] : offsets[corner + 1]], np.flatnonzero(distance <= 3.0 * mesh.h)
    )


@pytest.mark.skipif(kernels.compiled is None, reason="numba not installed")
def test_numba_scatter_is_bit_identical_to_its_numpy_twin(model_24):
    near_field = model_24.near_field
    rng = np.random.default_rng(2)
    sources = np.sort(rng.choice(model_24.n_el, 12, replace=False))
    near_field.near_change(sources, np.zeros((3, 12)))  # fills their near fields
    coefficients = rng.normal(0, 1, (2, 12))
    args = (near_field.offsets, near_field.indices, near_field.values, sources, coefficients)
    compiled = scatter_near(*args, np.zeros((3, model_24.n_el)))
    assert np.array_equal(compiled, _scatter_near_numpy(*args, np.zeros((3, model_24.n_el))))


def _run(parameters):
    model = build_model(parameters)
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    recorder = RunRecorder()
    return model, advance(model, state, rng, recorder), recorder


@pytest.mark.parametrize(("interval", "dilatancy"), [(1, 0.0), (16, 0.0), (16, 0.2)])
def test_the_stress_is_exact_whenever_an_avalanche_has_ended(interval, dilatancy):
    """With no element plastic (the run's end, after its last avalanche) nothing is pending and the
    stress is the exact solution for the eigenstrains, to the float32 rounding of the increments
    added since the last exact re-solve (relative 1e-5); with dilatancy too (three modes, blocks of
    two elements)."""
    base = preset("quick", mesh__n=16, seed=4, material__dilatancy=dilatancy)
    eps_y = nominal_yield_strain(base.material, base.loading)
    parameters = base.replace(
        loading__strain_max=2.0 * eps_y, dynamics__far_field_interval=interval, **NEAR
    )
    model, state, recorder = _run(parameters)
    assert recorder.avalanches and not state.active.any() and not state.far_pending.any()
    exact = model.exact_stress(state.strain, state.eigenstrain)
    assert np.abs(state.stress - exact).max() < 1e-5 * np.abs(exact).max()
    assert model.near_field.flushes > 0


def test_resume_with_the_near_field_backend_is_bit_identical(tmp_path):
    base = preset("quick", mesh__n=12, seed=5)
    parameters = base.replace(
        loading__strain_max=2.0 * nominal_yield_strain(base.material, base.loading),
        output__checkpoint_seconds=0.01,
        **NEAR,
    )

    assert compiled_substeps.applies(build_model(parameters))  # resumed between compiled calls

    def pending_exists(state):
        assert state.far_pending is not None

    resumed, _ = assert_resume_is_bit_identical(parameters, tmp_path, on_interrupt=pending_exists)
    assert resumed.state.far_pending is not None


def test_backend_parameters_are_checked_and_exact_cache_keys_unchanged():
    for kwargs, name in (
        (dict(response_backend="fft"), "response_backend"),
        (dict(near_radius=0.5), "near_radius"),
        (dict(far_field_interval=0), "far_field_interval"),
    ):
        with pytest.raises(ValueError, match=name):
            DynamicsParameters(**kwargs)
    # Keys of exact runs made before the backend existed (computed with 3fb8afa's code): the
    # backend's options do not enter them, so cached exact runs stay valid.
    assert parameters_hash(preset("quick")) == "5b5396d4c5f5973f"
    assert parameters_hash(preset("paper", mesh__n=48)) == "d38b61fb89b25f51"
    assert parameters_hash(preset("quick", dynamics__near_radius=4.0)) == "5b5396d4c5f5973f"
    near = parameters_hash(preset("quick", **NEAR))
    assert near != "5b5396d4c5f5973f"
    assert parameters_hash(preset("quick", dynamics__far_field_interval=4, **NEAR)) != near


def test_a_near_field_that_cannot_fit_is_refused_naming_its_parameters():
    from mcepm.sim.memory import check_model_fits, near_field_bytes

    parameters = preset(
        "paper", mesh__n=160, dynamics__response_backend="near_field", dynamics__near_radius=150.0
    )
    assert near_field_bytes(preset("paper", mesh__n=160)) == 0.0
    assert near_field_bytes(parameters) == pytest.approx(51_200**2 * 28)  # capped: all pairs
    with pytest.raises(ValueError, match="dynamics.near_radius"):
        check_model_fits(parameters, available=8 * 2**30)


def test_cli_runs_the_biaxial_sample_with_the_near_field_backend_and_records_it(tmp_path):
    """The backend needs nothing periodic: a biaxial run through ``mcepm run --backend``; the run
    file names the backend (parameters and root attribute) and its state carries the pending
    far field, empty after the last avalanche."""
    from mcepm.cli import main

    out = tmp_path / "b.h5"
    assert (
        main(
            [
                "run",
                "--geometry",
                "biaxial",
                "--n",
                "8",
                "--backend",
                "near_field",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    run = read_run(out)
    assert run.parameters.dynamics.response_backend == "near_field"
    assert run.attributes["response_backend"] == "near_field"
    assert run.attributes["near_field_bytes"] > 0
    assert run.state.far_pending is not None and not run.state.far_pending.any()
    assert run.records["avalanche_element"].size > 0


def test_a_blocked_column_has_the_same_bits_alone_or_with_others(model_24):
    """The premise of the backend's blocked column solves: at a fixed block size (8 right-hand
    sides) a column's bits do not depend on its position in the block or on the other columns, so
    results do not depend on which neighbours happened to be computed with it (nor on resume)."""
    exact = model_24.response
    assert exact.block_rhs == 8
    shape = (2, 3 * model_24.n_el)
    group = [5, 77, 301, 402]
    together = [np.empty(shape, np.float32) for _ in group]
    exact.compute_columns(group, together)
    reversed_order = [np.empty(shape, np.float32) for _ in group]
    exact.compute_columns(group[::-1], reversed_order)
    for index, element in enumerate(group):
        alone = exact.compute_column(element, np.empty(shape, np.float32))
        assert np.array_equal(alone, together[index])
        assert np.array_equal(alone, reversed_order[len(group) - 1 - index])
    with pytest.raises(ValueError, match="block_rhs"):
        exact.compute_columns([1, 2, 3, 4, 5], [np.empty(shape, np.float32)] * 5)


def test_a_mesh_too_large_for_its_full_columns_flushes_by_solves(monkeypatch):
    """Above SPARSE_FLUSH_BYTES of full columns (here forced to 0) the backend keeps no column
    cache and every flush is one solve; near now plus far at the flush is still the exact change."""
    from mcepm.sim import near_field as near_field_module

    monkeypatch.setattr(near_field_module, "SPARSE_FLUSH_BYTES", 0)
    model = build_model(RunParameters(mesh=MeshParameters(n=16), seed=3).replace(**NEAR))
    near_field = model.near_field
    assert not near_field.sparse_flush and model.response.store.capacity == 0
    rng = np.random.default_rng(8)
    elements = np.sort(rng.choice(model.n_el, 6, replace=False))
    increments = rng.normal(0, 1e-3, (3, 6))
    increments[1] = -increments[0]
    pending = np.zeros((3, model.n_el))
    now = near_field.apply(elements, increments, pending=pending)
    later = near_field.flush(pending)
    expected = model.response.full(elements, increments)
    assert np.abs(now + later - expected).max() < 1e-12 * np.abs(expected).max()


@pytest.mark.parametrize("implementation", ["numba", "numpy"])
def test_near_only_columns_have_the_bits_of_the_full_columns_entries(model_24, implementation):
    """Meshes whose full columns are never kept (n = 160) form only the near entries of a block's
    columns; they are those entries of the full columns bit for bit, in either kernel
    implementation, with and without the continuum backend's weights."""
    near_field, exact = model_24.near_field, model_24.response
    group = [7, 100, 101, 555]
    previous = kernels.implementation
    try:
        kernels.select(implementation)
        full = [np.empty((2, 3 * model_24.n_el), dtype=np.float32) for _ in group]
        exact.compute_columns(group, full)
        pairs = [slice(near_field.offsets[e], near_field.offsets[e + 1]) for e in group]
        near = [np.empty((p.stop - p.start, 2, 3), dtype=np.float32) for p in pairs]
        exact.compute_near_columns(group, [near_field.indices[p] for p in pairs], near)
    finally:
        kernels.select(previous)
    for column, p, values in zip(full, pairs, near, strict=True):
        expected = column.reshape(2, 3, -1)[:, :, near_field.indices[p]].transpose(2, 0, 1)
        assert np.array_equal(values, expected)
    with pytest.raises(ValueError, match="block_rhs"):
        exact.compute_near_columns(
            list(range(5)),
            [near_field.indices[:3]] * 5,
            [np.empty((3, 2, 3), dtype=np.float32)] * 5,
        )


def test_a_backend_without_a_column_cache_stores_the_same_near_fields(model_24):
    """The near-only path of ``_ensure`` (no full column kept) gives the stored near fields of
    the full-column path."""
    import copy

    def fresh(cached: bool):
        twin = copy.copy(model_24.near_field)  # model_24 has a column cache: full-column path
        if not cached:
            twin.exact = copy.copy(twin.exact)
            twin.exact._store = type(twin.exact.store)(0, 2, 3 * model_24.n_el, model_24.n_el)
        twin.values = np.zeros_like(twin.values)
        twin.computed = np.zeros_like(twin.computed)
        return twin

    sources = np.array([3, 400, 401])
    near_field, bare = fresh(True), fresh(False)
    assert near_field.exact.store.capacity and not bare.exact.store.capacity
    near_field.near_change(sources, np.zeros((3, 3)))
    bare.near_change(sources, np.zeros((3, 3)))
    assert np.array_equal(bare.computed, near_field.computed)
    for element in np.flatnonzero(bare.computed):
        pairs = slice(near_field.offsets[element], near_field.offsets[element + 1])
        assert near_field.computed[element]
        assert np.array_equal(bare.values[pairs], near_field.values[pairs])


@pytest.mark.parametrize("backend", ["near_field", "continuum_far_field", "coarse_far_field"])
def test_saved_near_fields_reload_with_their_bits(tmp_path, backend):
    """``save_computed`` appends only what is new; ``load_computed`` restores values and marks
    exactly, and refuses the near fields of another run."""
    parameters = RunParameters(mesh=MeshParameters(n=16), seed=3).replace(
        dynamics__response_backend=backend
    )
    first, second = build_model(parameters), build_model(parameters)
    near = first.near_field
    near._ensure(np.array([3, 40, 41]))
    path = tmp_path / "near.h5"
    assert near.save_computed(path, "key") == int(near.computed.sum()) > 0
    assert near.save_computed(path, "key") == 0  # nothing new
    near._ensure(np.array([200]))
    assert near.save_computed(path, "key") > 0
    assert second.near_field.load_computed(path, "key") == int(near.computed.sum())
    assert np.array_equal(second.near_field.computed, near.computed)
    assert np.array_equal(second.near_field.values, near.values)  # bit for bit
    with pytest.raises(ValueError, match="another run"):
        build_model(parameters).near_field.load_computed(path, "other key")


def test_a_resume_reloads_the_near_fields_kept_beside_the_checkpoint(tmp_path, monkeypatch):
    """At every checkpoint the new near fields go to ``<out>.near_fields.h5``; a resume reloads
    them (bit-identical run), the file goes when the run completes, and a damaged file is moved
    aside with a warning (the near fields are then solved for again, same bits)."""
    from mcepm.sim.near_field import NearFieldResponse
    from mcepm.sim.simulation import near_fields_path, run_simulation

    from resume import Interrupted

    base = preset("quick", mesh__n=12, seed=5)
    parameters = base.replace(
        loading__strain_max=2.0 * nominal_yield_strain(base.material, base.loading),
        output__checkpoint_seconds=0.01,
        **NEAR,
    )
    reference = read_run(run_simulation(parameters, tmp_path / "reference.h5"))
    loaded = []
    load = NearFieldResponse.load_computed

    def counting_load(self, path, key):
        loaded.append(load(self, path, key))
        return loaded[-1]

    monkeypatch.setattr(NearFieldResponse, "load_computed", counting_load)

    def interrupt_at_third(count):
        def callback(*_):
            count["n"] += 1
            if count["n"] == 3:
                raise Interrupted

        return callback

    for damaged in (False, True):
        out = tmp_path / f"run_{damaged}.h5"
        with pytest.raises(Interrupted):
            run_simulation(parameters, out, on_checkpoint=interrupt_at_third({"n": 0}))
        sidecar = near_fields_path(out)
        assert sidecar.exists()
        if damaged:
            sidecar.write_bytes(sidecar.read_bytes()[:100])
            with pytest.warns(UserWarning, match="near fields not reloaded"):
                run_simulation(parameters, out, resume=True)
            assert list(tmp_path.glob(f"{sidecar.name}.corrupt-*"))
        else:
            run_simulation(parameters, out, resume=True)
            assert loaded and loaded[-1] > 0
        assert not sidecar.exists()
        resumed = read_run(out)
        assert resumed.state.equal(reference.state)
        for name, values in reference.records.items():
            assert np.array_equal(resumed.records[name], values), name


def _just_below_yield(model, rng, active_share=0.1):
    """A prepared state's stress with cohesions that put every element just below yield (margins
    ``-(0.1 .. 5) %`` of the mean ``tau_m``), a random ``active_share`` of the elements active,
    and the model's ``(sin phi, cos phi)``."""
    from mcepm.sim.dynamics import _friction

    sin_phi, cos_phi = _friction(model)
    stress = prepare(model, rng).stress.copy()
    pressure = -0.5 * (stress[0] + stress[1])
    tau_m = np.hypot(0.5 * (stress[0] - stress[1]), stress[2])
    gap = rng.uniform(0.001, 0.05, model.n_el) * tau_m.mean()
    cohesion = (tau_m - sin_phi * np.maximum(pressure, 0.0) + gap) / cos_phi
    active = rng.random(model.n_el) < active_share
    assert kernels.yield_candidates(stress, cohesion, active, sin_phi, cos_phi).size == 0
    return stress, cohesion, active, sin_phi, cos_phi


@pytest.fixture(scope="module")
def model_16_dilatant():
    return build_model(
        RunParameters(mesh=MeshParameters(n=16), seed=3).replace(material__dilatancy=0.2, **NEAR)
    )


@pytest.mark.parametrize("implementation", ["numba", "numpy"])
@pytest.mark.parametrize("modes", [2, 3])
def test_the_in_place_sub_step_has_the_bits_of_apply_and_shift_stress(
    request, implementation, modes
):
    """The sub-step's pass over the touched elements (``apply_in_place``: the near change added
    where it reaches, only those elements yield-tested) against the dense pass it replaces
    (``apply``'s ``(3, n_el)`` change, then ``shift_stress`` over every element), from a state
    with every elastic element just below yield (the invariant of a sub-step's start): the same
    stress bit for bit (compared as integers, so even the sign of a zero counts), pending
    increments and started elements (int64, sorted; some reached elements active, so skipped),
    in either kernel implementation, with two modes and with three (dilatancy), over three calls
    with overlapping sources; the workspace is left zero after each call, so the next one starts
    from zero as the dense pass does."""
    model = request.getfixturevalue("model_24" if modes == 2 else "model_16_dilatant")
    near_field = model.near_field
    assert near_field.values.shape[1] == modes
    rng = np.random.default_rng(11)
    stress, cohesion, active, sin_phi, cos_phi = _just_below_yield(model, rng)
    dense_stress, dense_pending = stress.copy(), np.zeros((3, model.n_el))
    sparse_stress, sparse_pending = stress.copy(), np.zeros((3, model.n_el))
    previous = kernels.implementation
    try:
        kernels.select(implementation)
        started_any = False
        for k, scale in ((3, 0.03), (8, 0.02), (20, 0.01)):
            sources = np.sort(rng.choice(np.flatnonzero(active), k, replace=False))
            increments = rng.normal(0, scale, (3, k))
            if modes == 2:
                increments[1] = -increments[0]  # deviatoric (no dilatancy mode)
            change = near_field.apply(sources, increments, pending=dense_pending)
            expected = kernels.shift_stress(
                dense_stress, change, cohesion, active, sin_phi, cos_phi
            )
            started = near_field.apply_in_place(
                sources,
                increments,
                pending=sparse_pending,
                stress=sparse_stress,
                cohesion=cohesion,
                active=active,
                sin_phi=sin_phi,
                cos_phi=cos_phi,
            )
            assert np.array_equal(sparse_stress.view(np.uint64), dense_stress.view(np.uint64))
            assert np.array_equal(sparse_pending, dense_pending)
            assert started.dtype == np.int64 and np.array_equal(started, expected)
            assert not near_field._change.any() and not near_field._reached.any()
            started_any = started_any or started.size > 0
            active[started] = True  # started, as relax_in_place does: the invariant again
    finally:
        kernels.select(previous)
    assert started_any
    assert not np.array_equal(sparse_stress, stress)


def test_an_element_at_yield_that_no_near_field_reaches_starts_on_a_new_working_state(model_24):
    """Why ``WorkingState.below_yield`` exists: an elastic element at yield far from every active
    one (after loading, or in a state from outside) starts in the next sub-step as with the dense
    pass, because a new working state does not claim that every elastic element is below yield;
    claimed falsely, the in-place pass (which tests only the elements it reaches) would miss it."""
    from mcepm.sim import dynamics
    from mcepm.sim.dynamics import relax_in_place
    from mcepm.sim.model import WorkingState

    near_field = model_24.near_field
    rng = np.random.default_rng(12)
    stress, cohesion = _just_below_yield(model_24, rng, active_share=0.0)[:2]
    source = 0
    reached = near_field.indices[near_field.offsets[source] : near_field.offsets[source + 1]]
    far = int(np.setdiff1d(np.arange(model_24.n_el), reached)[0])
    cohesion[far] = 0.0  # at yield (tau_m > 0 = its strength, for p <= 0)
    stress[:, far] = [1.0, -1.0, 0.0]  # p = 0, tau_m = 1
    state = prepare(model_24, np.random.default_rng(13))
    active = np.zeros(model_24.n_el, dtype=bool)
    active[source] = True
    tau_m = np.hypot(0.5 * (stress[0] - stress[1]), stress[2])
    state = state.replace(
        stress=stress,
        cohesion=cohesion,
        active=active,
        tau_yield=tau_m,
        tau_final=0.5 * tau_m,
        far_pending=np.zeros((3, model_24.n_el)),
    )
    started = {}
    for name, dense, claimed in (
        ("dense", True, False),
        ("new", False, False),
        ("claimed", False, True),
    ):
        work = WorkingState(state)
        work.below_yield = claimed
        previous, dynamics._DENSE_NEAR_FIELD = dynamics._DENSE_NEAR_FIELD, dense
        try:
            started[name] = relax_in_place(model_24, work, np.random.default_rng(14)).started
        finally:
            dynamics._DENSE_NEAR_FIELD = previous
        assert work.below_yield
    assert far in started["dense"] and np.array_equal(started["new"], started["dense"])
    assert far not in started["claimed"]


@pytest.mark.parametrize(
    ("backend", "protocol", "dilatancy"),
    [
        ("near_field", "quasistatic", 0.0),
        ("continuum_far_field", "quasistatic", 0.0),
        ("coarse_far_field", "quasistatic", 0.0),
        ("near_field", "overdamped", 0.0),
        ("near_field", "quasistatic", 0.2),
    ],
)
def test_a_run_with_the_in_place_sub_steps_is_the_dense_run_bit_for_bit(
    monkeypatch, backend, protocol, dilatancy
):
    """A whole run (paper preset, n = 24, to 3 eps_y with two snapshots on the way: elastic jumps,
    thousands of sub-steps, flushes and exact re-solves every ``resolve_interval``) with the
    sub-steps' in-place pass over the touched elements gives the final state (stress compared as
    integers) and every record of the former dense path, for both near-field backends and with
    dilatancy (three modes); the overdamped protocol loads every element between sub-steps, so
    there each sub-step yield-tests every element (without that, this run parts from the dense
    one)."""
    from mcepm.sim import dynamics

    base = preset("paper", mesh__n=24, seed=6, material__dilatancy=dilatancy)
    eps_y = nominal_yield_strain(base.material, base.loading)
    parameters = base.replace(
        loading__strain_max=3.0 * eps_y,
        output__snapshot_strains=(eps_y, 2.0 * eps_y),
        dynamics__response_backend=backend,
        dynamics__protocol=protocol,
    )
    runs = {}
    for dense in (False, True):
        monkeypatch.setattr(dynamics, "_DENSE_NEAR_FIELD", dense)
        model, state, recorder = _run(parameters)
        runs[dense] = (state, recorder.to_arrays(), model.near_field.flushes)
    (state, records, flushes), (dense_state, dense_records, dense_flushes) = runs[False], runs[True]
    assert state.substep > 10 * parameters.dynamics.resolve_interval and flushes > 0
    assert state.equal(dense_state) and flushes == dense_flushes
    assert np.array_equal(state.stress.view(np.uint64), dense_state.stress.view(np.uint64))
    assert records.keys() == dense_records.keys()
    for name, values in dense_records.items():
        assert np.array_equal(records[name], values), name


@pytest.mark.parametrize("implementation", ["numba", "numpy"])
def test_taking_the_pending_increments_is_the_scan_and_clear(implementation):
    """take_pending gives the columns that are not all zero (sorted), their values, and leaves
    every entry +0.0 (a -0.0 left alone by the scan too), in either implementation."""
    from mcepm.sim.near_field import _take_pending_numpy, take_pending

    if implementation == "numba" and kernels.compiled is None:
        pytest.skip("numba not installed")
    rng = np.random.default_rng(5)
    pending = np.zeros((3, 500))
    columns = np.sort(rng.choice(500, 37, replace=False))
    pending[:, columns] = rng.normal(size=(3, 37))
    pending[1, columns[:5]] = 0.0  # partly zero columns are taken
    pending[:, 3] = -0.0 if 3 not in columns else pending[:, 3]
    expected_elements, expected_increments = _take_pending_numpy(pending.copy())
    previous = kernels.implementation
    kernels.select(implementation)
    try:
        elements, increments = take_pending(pending)
    finally:
        kernels.select(previous)
    assert elements.dtype == np.int64 and np.array_equal(elements, columns)
    assert np.array_equal(elements, expected_elements)
    assert np.array_equal(increments, expected_increments)
    assert not pending.any() and not np.signbit(pending).any()


@pytest.mark.parametrize("implementation", ["numba", "numpy"])
def test_the_in_place_continuum_flush_has_the_bits_of_flush_and_shift_stress(implementation):
    """The continuum backend's flush_in_place (the increments spread in compiled code, the grid
    field interpolated and added in one pass) gives the stress bits and the started elements of
    flush() followed by shift_stress, and clears the pending increments the same way."""
    if implementation == "numba" and kernels.compiled is None:
        pytest.skip("numba not installed")
    model = build_model(
        RunParameters(mesh=MeshParameters(n=24), seed=3).replace(
            dynamics__response_backend="continuum_far_field"
        )
    )
    near_field = model.near_field
    rng = np.random.default_rng(8)
    state = prepare(model, np.random.default_rng(9))
    elements = np.sort(rng.choice(model.n_el, 12, replace=False))
    pending = np.zeros((3, model.n_el))
    pending[:, elements] = rng.normal(0, 5e-2, (3, 12))
    pending[1, elements] = -pending[0, elements]
    pending[:, np.setdiff1d(np.arange(4), elements)] = -0.0  # cleared to +0.0 as by the scan
    sin_phi, cos_phi = np.sin(0.7), np.cos(0.7)
    s_xx, s_yy, s_xy = state.stress
    tau_m = np.hypot(0.5 * (s_xx - s_yy), s_xy)
    at_yield = (tau_m - sin_phi * np.maximum(-0.5 * (s_xx + s_yy), 0.0)) / cos_phi
    cohesion = state.cohesion.copy()
    cohesion[::5] = at_yield[::5] + 1e-9  # just below yield: the far field tips some over
    active = np.zeros(model.n_el, dtype=bool)
    active[elements[:3]] = True
    previous = kernels.implementation
    kernels.select(implementation)
    try:
        stress_old, pending_old = state.stress.copy(), pending.copy()
        far = near_field.flush(pending_old)
        started_old = kernels.shift_stress(stress_old, far, cohesion, active, sin_phi, cos_phi)
        stress_new, pending_new = state.stress.copy(), pending.copy()
        arguments = dict(
            stress=stress_new, cohesion=cohesion, active=active, sin_phi=sin_phi, cos_phi=cos_phi
        )
        started_new = near_field.flush_in_place(pending_new, **arguments)
        assert near_field.flush_in_place(pending_new, **arguments) is None
    finally:
        kernels.select(previous)
    assert started_old.size > 0 and np.array_equal(started_new, started_old)
    assert np.array_equal(stress_new.view(np.uint64), stress_old.view(np.uint64))
    assert np.array_equal(pending_new.view(np.uint64), pending_old.view(np.uint64))
    assert not pending_new.any() and not pending_old.any() and not np.signbit(pending_new).any()


@pytest.mark.parametrize("backend", ["near_field", "continuum_far_field", "coarse_far_field"])
def test_flush_sources_count_every_flush_by_its_pending_elements(backend, monkeypatch):
    """``flush_sources`` bins every flush by ``k``, its number of elements with pending
    increments (bin ``b``: ``2^b <= k < 2^(b+1)``), as counted independently: the
    elements whose pending increments are not all zero when a flush is asked for; empty ones
    (nothing pending) are not flushes."""
    from mcepm.sim.near_field import NearFieldResponse

    taken = []
    flush_in_place = NearFieldResponse.flush_in_place

    def counting(self, pending, **arguments):
        taken.append(int(np.any(pending != 0.0, axis=0).sum()))
        return flush_in_place(self, pending, **arguments)

    monkeypatch.setattr(NearFieldResponse, "flush_in_place", counting)
    base = preset("quick", mesh__n=16, seed=4)
    eps_y = nominal_yield_strain(base.material, base.loading)
    model, _, _ = _run(
        base.replace(loading__strain_max=2.0 * eps_y, dynamics__response_backend=backend)
    )
    sizes = np.array([k for k in taken if k > 0])
    near = model.near_field
    assert near.flushes == sizes.size > 0
    expected = np.bincount(np.floor(np.log2(sizes)).astype(int), minlength=near.flush_sources.size)
    np.testing.assert_array_equal(near.flush_sources, expected)
    assert near.flush_sources[0] > 0  # single-element flushes occur (avalanche ends)
