"""The index of a sweep folder: ``index.json``, one entry per run (parameters -> file, status,
error).

Layout::

    {"format": "mcepm-sweep-index", "version": 1,
     "provenance": {mcepm_version, git_revision, created_utc, python, parameters, seed},
     "updated_utc": "...", "counts": {"done": D, "failed": F, "pending": P},
     "runs": [{"key": "<parameters_hash>", "file": "run-<key>.h5", "status": "done",
               "error": null, "traceback": null, "seconds": 12.3, "updated_utc": "...",
               "varied": {...},
               "parameters": {... RunParameters.to_dict() ...}}, ...]}

``provenance.parameters`` holds the JSON description of the sweep that last wrote the index. The
index is a *view*: the truth is the run files (``run-<key>.h5``, written atomically by
:func:`mcepm.sim.run_file.write_run`), and the runner re-derives every status from them when a sweep
starts. The file is written to a temporary file and renamed
(:func:`mcepm.common.atomic_output_path`): a reader sees the previous index or the new one, never a
half-written one. Entries of runs that the current sweep does not contain (another sweep sharing the
folder) are kept.
"""

from __future__ import annotations

import datetime
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from mcepm.common import atomic_output_path, provenance

INDEX_NAME = "index.json"
INDEX_FORMAT = "mcepm-sweep-index"
INDEX_VERSION = 1
STATUSES = ("pending", "done", "failed")


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class IndexEntry:
    """One run of the index. ``file`` is relative to the folder; ``error`` is set iff ``status ==
    "failed"`` (``"ExceptionType: message"``, with the worker's ``traceback`` where there is one);
    ``seconds`` is the wall time of the attempt that made the file (or of the failed attempt)."""

    key: str
    file: str
    status: str = "pending"
    parameters: dict = field(default_factory=dict)
    varied: dict = field(default_factory=dict)
    error: str | None = None
    seconds: float | None = None
    updated_utc: str = field(default_factory=utc_now)
    traceback: str | None = None

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"index entry status must be one of {STATUSES}, got {self.status!r}")
        if (self.error is not None) != (self.status == "failed"):
            raise ValueError(f"index entry {self.key}: error must be given iff status is 'failed'")


def index_path(folder: str | Path) -> Path:
    """The index file of a sweep folder."""
    return Path(folder) / INDEX_NAME


def read_index(folder: str | Path) -> dict[str, IndexEntry]:
    """The entries of ``folder``'s index by key (``{}`` if it has none); ValueError if the file is
    not an index of this format."""
    path = index_path(folder)
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        if data.get("format") != INDEX_FORMAT or data.get("version") != INDEX_VERSION:
            raise ValueError(f"format {data.get('format')!r} version {data.get('version')!r}")
        entries = [IndexEntry(**entry) for entry in data["runs"]]
    except (ValueError, KeyError, TypeError, AttributeError) as error:
        raise ValueError(
            f"{path}: not a sweep index of format {INDEX_FORMAT!r} version "
            f"{INDEX_VERSION} ({error}); move it away to rebuild it"
        ) from None
    return {entry.key: entry for entry in entries}


def write_index(
    folder: str | Path,
    entries: dict[str, IndexEntry] | list[IndexEntry],
    *,
    description: dict | None = None,
    record: dict | None = None,
) -> Path:
    """Write ``folder/index.json`` atomically with provenance: ``record`` if given (a
    :func:`mcepm.common.provenance` dict made once per sweep, as the runner does), else a new one
    of ``description`` (the sweep's JSON-able description)."""
    runs = list(entries.values()) if isinstance(entries, dict) else list(entries)
    counts = {status: sum(entry.status == status for entry in runs) for status in STATUSES}
    data = {
        "format": INDEX_FORMAT,
        "version": INDEX_VERSION,
        "provenance": record if record is not None else provenance(description or {}),
        "updated_utc": utc_now(),
        "counts": counts,
        "runs": [asdict(entry) for entry in runs],
    }
    path = index_path(folder)
    text = json.dumps(data, indent=1, default=str)
    with atomic_output_path(path) as temporary:
        temporary.write_text(text)
    return path
