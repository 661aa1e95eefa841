"""Per-element activity from run records: windows, bins, tension filter, sub-steps, rasters."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sparse
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.observables.activity import (
    activity_fields,
    binned_start_activity,
    measured_yield_strain,
    nominal_yield_strain,
    plastic_activity,
    plastic_elements_at_substep,
    run_geometry,
    start_activity,
    uniform_bins,
)
from mcepm.validation.observables.density import NearestElementMap, activity_density

from strategies_validation import examples, seeds
from synthetic_runs import lattice_mesh, make_run

N = 8  # 128 fake elements


def _run(strain, element, tension, beta=0.0):
    mesh = lattice_mesh(N, np.random.default_rng(0))
    run = make_run(
        mesh,
        N,
        beta,
        (np.asarray(strain, float), np.asarray(element), np.asarray(tension, bool)),
        eps_y=1.0,
        strain_end=2.0,
    )
    return run


def test_window_is_half_open_and_counts_repeats():
    run = _run([0.1, 0.2, 0.2, 0.3], [5, 7, 7, 9], [False, False, True, False])
    act = start_activity(run, 0.2, 0.3)
    assert act.shape == (run.mesh["areas"].size,)
    assert act[7] == 2 and act.sum() == 2  # 0.2 in, 0.3 out, 0.1 out
    assert start_activity(run, 0.2, 0.3, exclude_tension=True)[7] == 1


def test_invalid_window_raises_naming_the_parameter():
    run = _run([0.1], [0], [False])
    with pytest.raises(ValueError, match="^strain_max"):
        start_activity(run, 0.3, 0.3)
    with pytest.raises(ValueError, match="^edges"):
        binned_start_activity(run, [0.1, 0.1])
    with pytest.raises(ValueError, match="^width"):
        uniform_bins(0.0, 1.0, 2.0)


@examples(30)
@given(seed=seeds, n_events=st.integers(0, 200), width=st.floats(0.01, 0.3), exclude=st.booleans())
def test_bins_partition_the_window(seed, n_events, width, exclude):
    # the rows of the binned activity add up to the activity of the whole binned range, and each
    # row equals the window activity of its own bin
    rng = np.random.default_rng(seed)
    n_el = lattice_mesh(N, rng)["areas"].size
    run = _run(
        rng.uniform(0.0, 2.0, n_events), rng.integers(0, n_el, n_events), rng.random(n_events) < 0.3
    )
    edges = uniform_bins(0.25, 1.75, width)
    counts = binned_start_activity(run, edges, exclude_tension=exclude)
    assert sparse.issparse(counts) and counts.shape == (edges.size - 1, n_el)
    total = start_activity(run, edges[0], edges[-1], exclude_tension=exclude)
    np.testing.assert_array_equal(np.asarray(counts.sum(axis=0)).ravel(), total)
    k = counts.shape[0] // 2
    np.testing.assert_array_equal(
        np.asarray(counts[k].todense()).ravel(),
        start_activity(run, edges[k], edges[k + 1], exclude_tension=exclude),
    )


def test_uniform_bins_keep_whole_bins_only():
    edges = uniform_bins(0.25, 1.0, 0.1)
    assert edges.size == 8 and edges[0] == 0.25
    np.testing.assert_allclose(np.diff(edges), 0.1)
    assert uniform_bins(0.0, 1.0, 0.25).size == 5  # exact fit is not lost to rounding


def test_plastic_elements_at_substep_and_in_a_window():
    run = _run([0.1], [0], [False])
    run.records.update(
        event_substep=np.array([3, 3, 4, 5]),
        event_strain=np.array([0.5, 0.5, 0.5, 0.9]),
        event_element=np.array([1, 2, 1, 6], np.int32),
        event_tension=np.array([False, True, False, False]),
    )
    active = plastic_elements_at_substep(run, 3)
    assert active.dtype == bool and set(np.flatnonzero(active)) == {1, 2}
    assert set(np.flatnonzero(plastic_elements_at_substep(run, 3, exclude_tension=True))) == {1}
    act = plastic_activity(run, 0.4, 0.6)
    assert act[1] == 2 and act[2] == 1 and act[6] == 0


def test_yield_strains_and_geometry():
    run = _run([0.1], [0], [False], beta=15.0)
    assert measured_yield_strain(run) == pytest.approx(1.0)
    assert nominal_yield_strain(run) == pytest.approx(
        (8 * np.sin(np.radians(65)) + np.cos(np.radians(65))) / 2
    )
    geom = run_geometry(run)
    assert geom.beta_deg == 15.0 and geom.n == N and geom.h == pytest.approx(1 / N)
    assert geom.element_map(4).shape == (4 * N, 4 * N)


def test_activity_fields_match_activity_density_row_by_row():
    rng = np.random.default_rng(3)
    mesh = lattice_mesh(N, rng)
    emap = NearestElementMap.build(mesh["centroids"], (1.0, 1.0), (32, 32))
    dense = rng.integers(0, 3, (5, mesh["areas"].size)).astype(float)
    dense[2] = 0.0
    fields, rows = activity_fields(emap, sparse.csr_matrix(dense), mesh["areas"], skip_empty=True)
    assert list(rows) == [0, 1, 3, 4]
    for f, r in zip(fields, rows, strict=True):
        np.testing.assert_array_equal(f, activity_density(emap, dense[r], mesh["areas"]))
    fields_dense, rows_dense = activity_fields(emap, dense, mesh["areas"])
    assert fields_dense.shape == (5, 32, 32) and list(rows_dense) == list(range(5))
