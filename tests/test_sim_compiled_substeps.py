"""The compiled sub-steps of the near-field backends (``mcepm.sim.compiled_substeps``): whole runs
bit for bit the Python path's (states, every record, the generator's state), resume included; where
they apply; and their small pieces (sorted-list updates, the records' BLAS mean, the generator's
draws) against NumPy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.sim import compiled_substeps, kernels
from mcepm.sim.model import build_model
from mcepm.sim.parameters import RunParameters, nominal_yield_strain, preset
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance

compiled_substep = pytest.importorskip("mcepm.sim.kernels.compiled_substep")  # needs numba


def _parameters(strain_max: float = 2.0, **changes):
    base = preset("paper", mesh__n=24, seed=6)
    eps_y = nominal_yield_strain(base.material, base.loading)
    return base.replace(
        loading__strain_max=strain_max * eps_y,
        output__snapshot_strains=(0.5 * eps_y, 1.5 * eps_y),
        **changes,
    )


def _run(model, monkeypatch, *, enabled: bool):
    """The run of ``model`` with the compiled sub-steps on or off; its final state, records, the
    generator's next draw, and how many sub-steps the compiled calls made. (A model serves two
    runs: its near fields do not depend on the order they are made in, tested in
    ``test_sim_near_field``.)"""
    parameters = model.parameters
    monkeypatch.setattr(compiled_substeps, "ENABLED", enabled)
    made = {"compiled": 0}
    original = compiled_substeps.CompiledSubsteps.run

    def counted(self, *args, **kwargs):
        done, in_python = original(self, *args, **kwargs)
        made["compiled"] += done
        return done, in_python

    monkeypatch.setattr(compiled_substeps.CompiledSubsteps, "run", counted)
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    recorder = RunRecorder()
    state = advance(model, state, rng, recorder, progress=lambda *_: None, progress_every=37)
    return state, recorder.to_arrays(), rng.random(), made["compiled"]


@pytest.mark.parametrize(
    "changes",
    [
        {"dynamics__response_backend": "continuum_far_field"},
        {
            "dynamics__response_backend": "continuum_far_field",
            "dynamics__near_field_construction": "probing",
            "dynamics__probe_separation": 24.0,
            "mesh__n": 48,
            "strain_max": 1.2,
        },
        {
            "dynamics__response_backend": "near_field",
            "material__dilatancy": 0.2,
            "material__stress_drop_spread": 0.05,
            "output__probe_elements": (3, 100),
        },
    ],
    ids=["continuum", "continuum-probing", "near-dilatancy-spread-probes"],
)
def test_a_run_with_compiled_sub_steps_is_the_python_run_bit_for_bit(monkeypatch, changes):
    """Paper preset to 2 eps_y (1.2 at n = 48) with two snapshots (elastic jumps, thousands of
    sub-steps, flushes every 16, exact re-solves every 500, progress calls every 37 steps), each
    model run twice: the compiled sub-steps
    give the final state (stress compared as integers), every record and the generator's state of
    the Python path, for both near-field backends, probing's near fields, dilatancy (three modes),
    drawn stress drops and probe records; most sub-steps are compiled. (Resuming from a
    checkpoint between compiled batches: ``test_sim_near_field``'s resume test, whose run takes
    this path.)"""
    parameters = _parameters(**changes)
    model = build_model(parameters)
    state, records, draw, made = _run(model, monkeypatch, enabled=True)
    reference, reference_records, reference_draw, none = _run(model, monkeypatch, enabled=False)
    assert none == 0 and made > 0.5 * state.substep
    assert state.substep > 2 * parameters.dynamics.resolve_interval
    assert state.equal(reference) and draw == reference_draw
    assert np.array_equal(state.stress.view(np.uint64), reference.stress.view(np.uint64))
    assert records.keys() == reference_records.keys()
    for name, values in reference_records.items():
        assert np.array_equal(records[name], values), name
    if parameters.output.probe_elements:
        assert records["probe_stress"].shape == (records["strain"].size, 3, 2)


def test_a_biaxial_run_with_compiled_sub_steps_is_the_python_run_bit_for_bit(monkeypatch):
    """The biaxial sample with the ``near_field`` backend (exact flushes, in Python): the same
    final state and records, the biaxial ones (eps_v, sigma_1, sigma_3 at every row) included."""
    parameters = RunParameters().replace(
        mesh__n=16,
        mesh__geometry="biaxial",
        mesh__smoothing_sweeps=5,
        loading__strain_max=80.0,
        dynamics__response_backend="near_field",
        dynamics__resolve_interval=41,
        seed=2,
    )
    model = build_model(parameters)
    assert model.biaxial and compiled_substeps.applies(model)
    state, records, draw, made = _run(model, monkeypatch, enabled=True)
    reference, reference_records, reference_draw, _ = _run(model, monkeypatch, enabled=False)
    assert made > 0.5 * state.substep and state.substep > 2 * 41
    assert state.equal(reference) and draw == reference_draw
    assert records.keys() == reference_records.keys() and "eps_v" in records
    for name, values in reference_records.items():
        assert np.array_equal(records[name], values), name


@pytest.mark.parametrize(
    ("changes", "expected"),
    [
        ({"dynamics__response_backend": "near_field"}, True),
        ({}, False),  # the exact model
        ({"dynamics__response_backend": "near_field", "dynamics__protocol": "overdamped"}, False),
        ({"dynamics__response_backend": "near_field", "mesh__geometry": "biaxial"}, True),
    ],
)
def test_the_compiled_sub_steps_apply_to_the_quasi_static_near_field_runs(changes, expected):
    """The exact model and the overdamped protocol (loading between sub-steps) take the Python
    path."""
    changes = dict(changes)
    geometry = changes.pop("mesh__geometry", None)
    parameters = preset("paper", geometry, mesh__n=16, **changes)
    assert compiled_substeps.applies(build_model(parameters)) is expected


def test_the_numpy_kernels_take_the_python_path():
    """With the numpy twins selected nothing is compiled."""
    model = build_model(preset("paper", mesh__n=16, dynamics__response_backend="near_field"))
    previous = kernels.implementation
    kernels.select("numpy")
    try:
        assert not compiled_substeps.applies(model)
    finally:
        kernels.select(previous)


def test_an_avalanche_too_long_still_stops_the_run(monkeypatch):
    """The avalanche-length limit holds across compiled batches: the same error, after the same
    number of sub-steps, as the Python path."""
    parameters = _parameters(
        dynamics__response_backend="continuum_far_field", dynamics__max_substeps_per_avalanche=5
    )
    substeps = {}
    for enabled in (True, False):
        monkeypatch.setattr(compiled_substeps, "ENABLED", enabled)
        model = build_model(parameters)
        rng = np.random.default_rng([parameters.seed, 1])
        recorder = RunRecorder()
        with pytest.raises(RuntimeError, match="did not end after 5 sub-steps"):
            advance(model, prepare(model, rng), rng, recorder)
        substeps[enabled] = recorder.row_count
    assert substeps[True] == substeps[False]


_sorted_sets = st.lists(st.integers(0, 200), max_size=60, unique=True).map(
    lambda values: np.array(sorted(values), dtype=np.int64)
)


@settings(max_examples=60, deadline=None)
@given(first=_sorted_sets, second=_sorted_sets)
def test_the_sorted_list_updates_are_union_and_difference(first, second):
    """``_merge_sorted`` is ``np.union1d`` and ``_remove_sorted`` is ``np.setdiff1d`` of a sorted
    list and a sorted subset of it, written in place."""
    out = np.empty(first.size + second.size, np.int64)
    size = compiled_substep._merge_sorted(first, first.size, second, out)
    assert np.array_equal(out[:size], np.union1d(first, second))
    subset = first[::2].copy()
    listed = first.copy()
    size = compiled_substep._remove_sorted(listed, listed.size, subset)
    assert np.array_equal(listed[:size], np.setdiff1d(first, subset))


@pytest.mark.parametrize("n_el", [7, 2048, 51_201])
def test_the_records_mean_is_the_bits_of_numpy_matmul(n_el):
    """The compiled record's area mean (``np.dot`` in numba) has the bits of
    ``Model.mean_stress``'s ``stress @ areas / total_area``, and its row the bits of
    ``Model.macroscopic_stress``."""
    rng = np.random.default_rng(n_el)
    stress = rng.normal(size=(3, n_el)) * 10.0
    areas = rng.random(n_el)
    total = float(areas.sum())
    rows, probe_rows = np.empty((1, 7)), np.empty((1, 3, 1))
    cos_b, sin_b = float(np.cos(0.6)), float(np.sin(0.6))
    compiled_substep._record_row(
        rows, probe_rows, 0, stress, areas, total, cos_b, sin_b, np.array([2]), np.arange(4.0)
    )
    mean = stress @ areas / total
    sigma = 0.5 * (mean[0] - mean[1])
    expected = (cos_b * sigma + sin_b * mean[2], -0.5 * (mean[0] + mean[1]))
    assert rows[0, 3] == expected[0] and rows[0, 4] == expected[1]
    assert rows[0, 5] == -sin_b * sigma + cos_b * mean[2]
    assert np.array_equal(probe_rows[0, :, 0], stress[:, 2])
