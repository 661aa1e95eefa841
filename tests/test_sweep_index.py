"""The sweep index (mcepm.sweep.index): round trip, provenance, validation and atomic writes."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from mcepm.sweep.index import INDEX_NAME, IndexEntry, read_index, write_index


def _entries():
    return [
        IndexEntry(
            key="a" * 16,
            file=f"run-{'a' * 16}.h5",
            status="done",
            parameters={"seed": 1},
            varied={"material.phi_deg": 30.0, "seed": 1},
            seconds=1.5,
        ),
        IndexEntry(
            key="b" * 16, file=f"run-{'b' * 16}.h5", status="failed", error="ValueError: boom"
        ),
        IndexEntry(key="c" * 16, file=f"run-{'c' * 16}.h5"),
    ]


def test_round_trip_counts_and_provenance(tmp_path):
    path = write_index(tmp_path, _entries(), description={"name": "test sweep"})
    assert path == tmp_path / INDEX_NAME
    data = json.loads(path.read_text())
    assert data["format"] == "mcepm-sweep-index" and data["version"] == 1
    assert data["counts"] == {"pending": 1, "done": 1, "failed": 1}
    assert {"mcepm_version", "git_revision", "created_utc", "python", "parameters", "seed"} <= set(
        data["provenance"]
    )
    assert json.loads(data["provenance"]["parameters"]) == {"name": "test sweep"}
    entries = read_index(tmp_path)
    assert list(entries) == ["a" * 16, "b" * 16, "c" * 16]
    first = _entries()[0]
    assert entries["a" * 16] == dataclasses.replace(
        first, updated_utc=entries["a" * 16].updated_utc
    )
    assert entries["b" * 16].error == "ValueError: boom"


def test_missing_index_is_empty_and_a_foreign_file_is_a_clear_error(tmp_path):
    assert read_index(tmp_path) == {}
    (tmp_path / INDEX_NAME).write_text('{"format": "something else"}')
    with pytest.raises(ValueError, match="not a sweep index"):
        read_index(tmp_path)
    (tmp_path / INDEX_NAME).write_text('{"format": "mcepm-sweep-index", "version": 1, "runs": [{')
    with pytest.raises(ValueError, match="move it away to rebuild it"):
        read_index(tmp_path)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"status": "running"}, "status must be one of"),
        ({"status": "failed"}, "error must be given iff"),
        ({"status": "done", "error": "x"}, "error must be given iff"),
    ],
)
def test_entries_are_validated(changes, message):
    with pytest.raises(ValueError, match=message):
        IndexEntry(key="k", file="run-k.h5", **changes)


def test_a_write_that_fails_midway_leaves_the_previous_index_and_no_temporary(
    tmp_path, monkeypatch
):
    write_index(tmp_path, _entries()[:1])
    before = (tmp_path / INDEX_NAME).read_bytes()
    original = Path.write_text

    def half_write(self, text, *args, **kwargs):
        original(self, text[: len(text) // 2], *args, **kwargs)
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_text", half_write)
    with pytest.raises(OSError, match="disk full"):
        write_index(tmp_path, _entries())
    monkeypatch.undo()
    assert (tmp_path / INDEX_NAME).read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [INDEX_NAME]
    assert list(read_index(tmp_path)) == ["a" * 16]
