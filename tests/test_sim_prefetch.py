"""Column prefetching: the columns it stores are the bits the run loop computes, a run gives the
same records with it or without, and it never changes what a run file or cache key says."""

from __future__ import annotations

import time

import numpy as np
import pytest

import mcepm
from mcepm.sim.model import build_model
from mcepm.sim.prefetch import node_neighbours, prefetch_enabled
from mcepm.sim.simulation import parameters_hash


def _model(n=10, **changes):
    return build_model(mcepm.preset("quick", n=n, **changes))


def test_neighbours_are_the_elements_sharing_a_node():
    model = _model()
    triangles = model.mesh.triangles
    indptr, indices = node_neighbours(triangles, model.mesh.nodes.shape[0])
    for element in range(0, triangles.shape[0], 7):
        expected = [
            other
            for other in range(triangles.shape[0])
            if other != element and set(triangles[other]) & set(triangles[element])
        ]
        assert indices[indptr[element] : indptr[element + 1]].tolist() == expected
    # symmetric, and every element of a periodic P1 mesh has neighbours on all sides
    pairs = {
        (e, int(o)) for e in range(triangles.shape[0]) for o in indices[indptr[e] : indptr[e + 1]]
    }
    assert all((o, e) in pairs for e, o in pairs)
    assert np.diff(indptr).min() >= 9


def test_prefetched_columns_are_the_loop_columns_bit_for_bit():
    model = _model()
    response = model.response
    response.start_prefetch()
    try:
        response.anticipate(np.array([5]))
        indptr, indices = node_neighbours(model.mesh.triangles, model.mesh.nodes.shape[0])
        wanted = indices[indptr[5] : indptr[6]]
        deadline = time.monotonic() + 60
        while response.column_prefetches < wanted.size and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        response.stop_prefetch()
    assert response.column_prefetches == wanted.size and response.column_solves == 0
    for element in wanted.tolist():
        stored = response.store.slab[response.store.slot(element)]
        fresh = response.compute_column(element, np.empty_like(stored))
        assert np.array_equal(stored, fresh), element


def test_a_run_has_the_same_bits_with_and_without_prefetching():
    base = mcepm.preset("quick", n=12).replace(loading__strain_max=6.0)
    with_prefetch = mcepm.run(base.replace(dynamics__prefetch_columns=True))
    without = mcepm.run(base.replace(dynamics__prefetch_columns=False))
    assert not without.provenance["column_prefetch"]
    assert with_prefetch.provenance["column_prefetch"]
    assert with_prefetch.state.equal(without.state)
    for name, values in without.records.items():
        assert np.array_equal(with_prefetch.records[name], values), name


def test_the_setting_is_speed_only_and_validated():
    base = mcepm.preset("quick")
    assert parameters_hash(base) == parameters_hash(base.replace(dynamics__prefetch_columns=True))
    assert prefetch_enabled(True) and not prefetch_enabled(False)
    assert not prefetch_enabled(None)  # off unless asked for (slower on the benchmark machine)
    with pytest.raises(ValueError, match="dynamics.prefetch_columns must be true, false or unset"):
        mcepm.preset("quick", prefetch_columns="yes")


def test_no_thread_when_every_column_is_stored_or_none_can_be():
    model = _model(n=8, cache_megabytes=0.0)
    model.response.start_prefetch()  # capacity 0: nothing to fill
    assert model.response._prefetcher is None
    model.response.stop_prefetch()
