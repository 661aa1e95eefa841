"""Compiled kernels, the column store and the in-place run loop: the same bits as the reference."""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import pytest

from mcepm.sim import kernels
from mcepm.sim.column_cache import ColumnStore
from mcepm.sim.dynamics import activate, relax_in_place, relax_substep
from mcepm.sim.kernels import reference
from mcepm.sim.model import WorkingState, build_model
from mcepm.sim.parameters import MeshParameters, RunParameters, preset
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance

try:
    from mcepm.sim.kernels import compiled
except ImportError:
    compiled = None

needs_numba = pytest.mark.skipif(compiled is None, reason="numba is not installed")
SIN_PHI, COS_PHI = float(np.sin(np.radians(65.0))), float(np.cos(np.radians(65.0)))


def _bits_equal(a, b):
    a, b = np.ascontiguousarray(a), np.ascontiguousarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _fields(rng, n_el=4000):
    # Stresses over many magnitudes, some exactly deviatoric-free (tau_m = 0) and in tension.
    stress = rng.normal(size=(3, n_el)) * 10.0 ** rng.integers(-3, 2, size=(3, n_el))
    stress[:, :5] = [[-1.0] * 5, [-1.0] * 5, [0.0] * 5]
    stress[:2, 5:50] += 4.0
    cohesion = rng.exponential(1.0, n_el)
    active = rng.random(n_el) < 0.05
    return stress, cohesion, active


@needs_numba
def test_sum_columns_is_bit_identical_to_the_numpy_order():
    rng = np.random.default_rng(1)
    m = 3 * 3001  # not a multiple of the block
    slab = (rng.normal(size=(20, 2, m)) * 10.0 ** rng.integers(-7, 3, size=(20, 2, m))).astype(
        np.float32
    )
    slots = rng.permutation(20)[:13].astype(np.int64)
    coefficients = (rng.normal(size=(2, 13)) * 10.0 ** rng.integers(-9, 0, size=(2, 13))).astype(
        np.float32
    )
    expected = reference.sum_columns(slab, slots, coefficients, np.empty(m, np.float32))
    got = compiled.sum_columns(slab, slots, coefficients, np.empty(m, np.float32))
    assert _bits_equal(got, expected)


@needs_numba
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_shift_stress_and_yield_candidates_are_bit_identical(dtype):
    rng = np.random.default_rng(2)
    stress, cohesion, active = _fields(rng)
    change = (rng.normal(size=stress.shape) * 1e-2).astype(dtype)
    first, second = stress.copy(), stress.copy()
    expected = reference.shift_stress(first, change, cohesion, active, SIN_PHI, COS_PHI)
    got = compiled.shift_stress(second, change, cohesion, active, SIN_PHI, COS_PHI)
    assert _bits_equal(second, first) and _bits_equal(got, expected) and expected.size > 10
    assert _bits_equal(
        compiled.yield_candidates(stress, cohesion, active, SIN_PHI, COS_PHI),
        reference.yield_candidates(stress, cohesion, active, SIN_PHI, COS_PHI),
    )


@needs_numba
@pytest.mark.parametrize("dilatancy", [0.0, 0.3])
def test_plastic_increment_and_ended_events_are_bit_identical(dilatancy):
    rng = np.random.default_rng(3)
    stress, _, _ = _fields(rng)
    elements = np.sort(rng.choice(stress.shape[1], 300, replace=False))
    elements[:3] = [0, 1, 2]  # tau_m = 0
    tau_final = rng.random(stress.shape[1]) * 3.0
    tau_yield = tau_final + rng.random(stress.shape[1])
    arguments = (stress, elements, tau_final, 0.7, 2.0, dilatancy)
    for got, expected in zip(
        compiled.plastic_increment(*arguments), reference.plastic_increment(*arguments), strict=True
    ):
        assert _bits_equal(got, expected)
    arguments = (stress, elements, tau_final, tau_yield, 0.01)
    ended = reference.ended_events(*arguments)
    assert _bits_equal(compiled.ended_events(*arguments), ended) and 0 < ended.size < 300
    increment, d_eps_p = reference.plastic_increment(
        stress, elements, tau_final, 0.7, 2.0, dilatancy
    )
    fields = [(rng.normal(size=stress.shape), rng.random(stress.shape[1])) for _ in range(2)]
    fields[1] = (fields[0][0].copy(), fields[0][1].copy())
    reference.add_increments(*fields[0], elements, increment, d_eps_p)
    compiled.add_increments(*fields[1], elements, increment, d_eps_p)
    assert _bits_equal(fields[0][0], fields[1][0]) and _bits_equal(fields[0][1], fields[1][1])


@needs_numba
def test_strain_to_next_yield_is_bit_identical_including_ties_and_all_active():
    rng = np.random.default_rng(4)
    stress, cohesion, active = _fields(rng)
    stress[:, 100] = stress[:, 7]
    cohesion[100] = cohesion[7]
    arguments = (0.7, -0.2, SIN_PHI, COS_PHI)
    assert compiled.strain_to_next_yield(
        stress, cohesion, active, *arguments
    ) == reference.strain_to_next_yield(stress, cohesion, active, *arguments)
    everyone = np.ones_like(active)
    assert (
        compiled.strain_to_next_yield(stress, cohesion, everyone, *arguments)
        == reference.strain_to_next_yield(stress, cohesion, everyone, *arguments)
        == (np.inf, 0)
    )


@needs_numba
def test_area_weighted_trace_is_bit_identical_and_close_to_the_exact_sum():
    rng = np.random.default_rng(5)
    stress, _, _ = _fields(rng)
    eigenstrain = rng.normal(size=stress.shape) * 10.0 ** rng.integers(-9, -1, size=stress.shape)
    areas = rng.random(stress.shape[1])
    expected = reference.area_weighted_trace(stress, eigenstrain, areas, 4.0)
    got = compiled.area_weighted_trace(stress, eigenstrain, areas, 4.0)
    assert got == expected
    terms = ((stress[0] + stress[1]) / 4.0 + eigenstrain[0] + eigenstrain[1]) * areas
    exact = math.fsum(terms)
    # a sequential sum of n terms errs by at most ~n eps times the sum of their magnitudes
    assert abs(got - exact) <= stress.shape[1] * 2.3e-16 * np.abs(terms).sum()
    assert reference.area_weighted_trace(stress[:, :0], eigenstrain[:, :0], areas[:0], 4.0) == 0.0
    assert compiled.area_weighted_trace(stress[:, :0], eigenstrain[:, :0], areas[:0], 4.0) == 0.0


@needs_numba
def test_next_yield_is_infinite_not_an_error_when_the_denominator_rounds_to_zero():
    # an element one float step below its strength whose stress rate points straight away from
    # yield: b + sqrt(b^2 - a c) rounds to 0 for some of them; the numpy twin gives +inf (never
    # yields along this path) and the numba kernel must too, not raise ZeroDivisionError
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(2000):
        pressure, cohesion = rng.uniform(1.0, 10.0), rng.exponential(1.0)
        tau = np.nextafter(SIN_PHI * pressure + COS_PHI * cohesion, 0.0)
        angle = rng.uniform(0.0, 2.0 * np.pi)
        sigma, sigma_xy = tau * np.cos(angle), tau * np.sin(angle)
        arguments = (
            np.array([[sigma - pressure], [-sigma - pressure], [sigma_xy]]),
            np.array([cohesion]),
            np.zeros(1, dtype=bool),
            -np.cos(angle),
            -np.sin(angle),
            SIN_PHI,
            COS_PHI,
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            expected = reference.strain_to_next_yield(*arguments)
        if np.isinf(expected[0]):
            hits += 1
            assert compiled.strain_to_next_yield(*arguments) == expected == (np.inf, 0)
    assert hits >= 3  # the case was exercised


@needs_numba
@pytest.mark.parametrize("volumetric", [False, True])
def test_column_stress_is_bit_identical(volumetric):
    parameters = RunParameters(mesh=MeshParameters(n=12), seed=2)
    response = build_model(
        parameters.replace(material__dilatancy=0.2 if volumetric else 0.0)
    ).response
    n_modes, size = response.modes.shape[0], 3 * response.problem.mesh.n_el
    for element in (0, 17, response.problem.mesh.n_el - 1):
        loads = response._element_loads(np.array([element]), response._mode_stress[:, None, :])
        u = response._solve(loads)
        expected = reference.column_stress(
            response._stress_matrix,
            u,
            element,
            response._mode_stress,
            np.empty((n_modes, size), np.float32),
        )
        got = compiled.column_stress(
            response._stress_matrix.indices,
            response._stress_matrix.data,
            u,
            element,
            response._mode_stress,
            np.empty((n_modes, size), np.float32),
        )
        assert _bits_equal(got, expected)


@needs_numba
@pytest.mark.parametrize("geometry", ["periodic", "biaxial"])
def test_near_column_values_are_bit_identical(geometry):
    """The near entries of a response column, compiled, give the numpy twin's bits: for the
    periodic cell's rows of one length and the biaxial sample's, whose boundary rows differ
    (the general-row kernel), the element itself among its near elements or not."""
    base = preset("quick") if geometry == "periodic" else preset("quick", "biaxial")
    response = build_model(base.replace(mesh__n=12, seed=2)).response
    matrix = response._stress_matrix
    n_el = response.problem.mesh.n_el
    rows = np.diff(matrix.indptr)
    assert bool(rows.min() == rows.max()) == (geometry == "periodic")
    n_modes = response.modes.shape[0]
    rng = np.random.default_rng(1)
    for element in (0, 17, n_el - 1):
        loads = response._element_loads(np.array([element]), response._mode_stress[:, None, :])
        u = response._solve(loads)
        near = np.sort(rng.choice(n_el, 40, replace=False))
        near = np.union1d(near, [element]) if element != 17 else near[near != 17]
        expected = reference.near_column_values(
            matrix,
            u,
            element,
            response._mode_stress,
            near,
            np.empty((near.size, n_modes, 3), np.float32),
        )
        got = kernels.near_column_values(
            matrix,
            kernels.row_stride(matrix),
            u,
            element,
            response._mode_stress,
            near,
            np.empty((near.size, n_modes, 3), np.float32),
        )
        assert _bits_equal(got, expected)


def test_column_store_evicts_like_an_ordered_dictionary():
    rng = np.random.default_rng(5)
    store, reference = ColumnStore(7, 1, 4, 30), OrderedDict()
    for _ in range(400):
        batch = rng.choice(30, rng.integers(1, 6), replace=False)
        slots = store.lookup(batch) if rng.random() < 0.5 else None
        if slots is not None:  # all present: marked as used in order
            assert all(e in reference for e in batch.tolist())
            for e in batch.tolist():
                reference.move_to_end(e)
            continue
        for e in batch.tolist():
            if store.slot(e) >= 0:
                reference.move_to_end(e)
            else:
                assert e not in reference
                store.slab[store.insert(e)] = e
                reference[e] = True
                if len(reference) > 7:
                    reference.popitem(last=False)
        assert sorted(reference) == sorted(e for e in range(30) if e in store)
    for e in reference:
        assert store.slab[store.slot(e), 0, 0] == e


def _records(parameters, implementation):
    previous = kernels.implementation
    kernels.select(implementation)
    try:
        model = build_model(parameters)
        rng = np.random.default_rng([parameters.seed, 1])
        recorder = RunRecorder()
        state = advance(model, prepare(model, rng), rng, recorder)
        return state, recorder.to_arrays(), rng.random(3)
    finally:
        kernels.select(previous)


@needs_numba
@pytest.mark.parametrize(
    "changes",
    [
        {},
        {
            "material__dilatancy": 0.2,
            "material__stress_drop_spread": 0.1,
            "dynamics__cache_megabytes": 0.05,
        },
        {
            "dynamics__protocol": "overdamped",
            "dynamics__strain_rate": 2e-3,
            "dynamics__resolve_interval": 37,
        },
    ],
)
def test_numba_and_numpy_runs_are_bit_identical(changes):
    parameters = RunParameters(mesh=MeshParameters(n=12), seed=3).replace(
        loading__strain_max=4.0, **changes
    )
    first, second = _records(parameters, "numpy"), _records(parameters, "numba")
    assert first[0].equal(second[0]) and np.array_equal(first[2], second[2])
    assert first[1].keys() == second[1].keys()
    assert all(_bits_equal(first[1][k], second[1][k]) for k in first[1])


@needs_numba
def test_numba_and_numpy_biaxial_runs_are_bit_identical():
    parameters = preset("quick", geometry="biaxial", mesh__n=8, seed=5)
    first, second = _records(parameters, "numpy"), _records(parameters, "numba")
    assert first[0].equal(second[0]) and np.array_equal(first[2], second[2])
    assert "eps_v" in first[1] and np.ptp(first[1]["eps_v"]) > 0
    assert first[1].keys() == second[1].keys()
    assert all(_bits_equal(first[1][k], second[1][k]) for k in first[1])


def test_in_place_loop_equals_pure_substeps():
    parameters = RunParameters(mesh=MeshParameters(n=12), seed=4).replace(loading__strain_max=3.0)
    model = build_model(parameters)
    rng = np.random.default_rng(0)
    state = activate(model, prepare(model, rng), np.array([3, 40]), rng)
    work, pure_rng, loop_rng = (
        WorkingState(state),
        np.random.default_rng(9),
        np.random.default_rng(9),
    )
    for _ in range(30):
        state, record = relax_substep(model, state, pure_rng)
        loop_record = relax_in_place(model, work, loop_rng)
        assert np.array_equal(record.elements, loop_record.elements)
        assert np.array_equal(record.started, loop_record.started)
        if not state.active.any():
            break
    assert work.freeze().equal(state)
    assert not np.shares_memory(work.freeze().stress, work.stress)


def test_pure_substep_leaves_its_input_unchanged():
    parameters = RunParameters(mesh=MeshParameters(n=12), seed=4)
    model = build_model(parameters)
    rng = np.random.default_rng(0)
    state = activate(model, prepare(model, rng), np.array([3, 40]), rng)
    copies = {name: getattr(state, name).copy() for name in state.ARRAYS}
    relax_substep(model, state, rng)
    assert all(np.array_equal(getattr(state, name), copies[name]) for name in state.ARRAYS)
