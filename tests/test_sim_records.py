"""The run records' storage (mcepm.sim.records.GrowingTable): appends of arrays, repeated
scalars and rows across many chunks give exactly what a list of appends concatenated
would, in the column's dtype; a recorder's arrays survive from_arrays / to_arrays unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.sim.records import GrowingTable, RunRecorder


@pytest.mark.parametrize("max_chunk", [GrowingTable.MAX_CHUNK, 16])
def test_a_growing_table_equals_the_concatenation_of_its_appends(monkeypatch, max_chunk):
    """Chunks from 4 entries doubling up to ``max_chunk`` (16: hundreds of chunks, and appends
    larger than a chunk, which get one of their own)."""
    monkeypatch.setattr(GrowingTable, "MAX_CHUNK", max_chunk)
    rng = np.random.default_rng(0)
    table = GrowingTable({"a": (np.int32, 0), "x": (np.float64, 0), "row": (np.float64, 3)}, 4)
    assert table.column("row").shape == (0, 3) and table.column("a").dtype == np.int32
    parts_a, parts_x, rows = [], [], []
    for step in range(3000):  # chunks of 4, 8, 16, ... entries
        k = int(rng.integers(0, 7)) if step % 500 else 40
        a = rng.integers(0, 2**31 - 1, k)
        table.append(k, a=a, x=float(step) / 3.0, row=(step, step / 7.0, -1.0))
        parts_a.append(a.astype(np.int32))
        parts_x.append(np.full(k, float(step) / 3.0))
        rows.extend([(step, step / 7.0, -1.0)] * k)
    assert table.size == sum(p.size for p in parts_a)
    assert table.column("a").dtype == np.int32
    assert np.array_equal(table.column("a"), np.concatenate(parts_a))
    assert np.array_equal(table.column("x"), np.concatenate(parts_x))
    assert np.array_equal(table.column("row"), np.array(rows, dtype=np.float64))
    column = table.column("x")
    column[:] = 0.0  # a copy: the table is not changed through it
    assert np.array_equal(table.column("x"), np.concatenate(parts_x))


def test_records_survive_a_round_trip_through_arrays():
    arrays = {
        "substep": np.array([0, 1, 2], dtype=np.int64),
        "strain": np.array([0.0, 0.1, 0.2]),
        "time": np.array([0.0, 1.0, 2.0]),
        "sigma": np.array([1.0, 2.0, 3.0]),
        "p": np.array([8.0, 8.0, 8.0]),
        "sigma_xy": np.array([0.0, 0.5, 0.25]),
        "n_active": np.array([0, 2, 1], dtype=np.int64),
        "event_substep": np.array([1, 1, 2], dtype=np.int64),
        "event_strain": np.array([0.1, 0.1, 0.2]),
        "event_element": np.array([4, 9, 4], dtype=np.int32),
        "event_d_eps_p": np.array([1e-3, 2e-3, 5e-4]),
        "event_tension": np.array([False, True, False]),
        "start_substep": np.array([0, 1], dtype=np.int64),
        "start_strain": np.array([0.1, 0.1]),
        "start_element": np.array([4, 9], dtype=np.int32),
        "start_tension": np.array([False, True]),
        "avalanche_substep": np.array([0], dtype=np.int64),
        "avalanche_strain": np.array([0.1]),
        "avalanche_element": np.array([4], dtype=np.int64),
    }
    again = RunRecorder.from_arrays(arrays, []).to_arrays()
    assert again.keys() == arrays.keys()
    for name, values in arrays.items():
        assert again[name].dtype == values.dtype, name
        assert np.array_equal(again[name], values), name
