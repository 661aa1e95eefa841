"""Run many simulations on Dask: :func:`run_sweep`, resumable, with failures isolated.

Each distinct run is one Dask task that calls :func:`mcepm.sim.simulation.cached_run` with the sweep
folder as its cache: the file is ``<folder>/run-<parameters_hash>.h5`` (the same name ``cached_run``
uses, so a sweep folder is a run cache and a run cache a sweep folder), written atomically, and an
interrupted run resumes from its checkpoint ``run-<hash>.checkpoint.h5`` (rewritten every
``output.checkpoint_seconds``). Hence:

* a finished run is never recomputed: a run whose complete file exists is not even submitted;
* a killed sweep restarted continues: finished runs are skipped, interrupted ones resume from their
  checkpoints (bit-identical to an uninterrupted run, see :mod:`mcepm.sim.simulation`); a worker
  that dies has its task rescheduled by Dask (``distributed.scheduler.allowed-failures`` times, 3 by
  default, then the run is recorded as failed with ``KilledWorker``), again from the checkpoint;
* a run that raises is caught on the worker and recorded as failed with its error (never retried
  within the sweep; a later sweep of the same folder tries it again unless ``retry_failed=False``);
  the other runs go on -- except when a write failed for lack of space (``ENOSPC``, ``EDQUOT``:
  a full disk or quota), where every later run would fail the same way after all its work: the
  sweep stops there, records that run as failed and raises the OSError, naming the file;
* "done" means the complete run file exists: the index (:mod:`mcepm.sweep.index`) is written after
  the file (at most every ``INDEX_INTERVAL_S`` while runs finish, and when the sweep ends or is
  stopped by Ctrl-C; a killed sweep may leave it behind), and every status is re-derived from the
  files when a sweep starts.

Where runs execute: ``client`` (an existing ``distributed.Client``), else ``scheduler``: ``"local"``
(default: a ``LocalCluster`` of ``workers`` single-threaded worker processes, ``workers`` default
the machine's cores), ``"inline"`` (no Dask: one after the other in this process, for debugging and
one-worker use) or a scheduler address ``tcp://HOST:PORT``. Workers of a remote cluster must see
``folder`` at the same path (a shared file system) and have ``mcepm`` installed. A local cluster
with worker processes starts them by spawning: a script that calls this must guard its entry point
with ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import dataclasses
import errno
import json
import os
import sys
import time
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

import h5py

from mcepm.common import check_folder, provenance
from mcepm.sim.memory import available_memory_bytes, check_model_fits
from mcepm.sim.parameters import RunParameters
from mcepm.sim.run_file import FORMAT_VERSION
from mcepm.sim.simulation import cached_run, checkpoint_path, parameters_hash
from mcepm.sweep.index import IndexEntry, index_path, read_index, utc_now, write_index

#: The index is rewritten at most this often while runs finish (it holds every run's entry, so
#: writing it after each run would cost O(runs^2)), and always when the sweep ends.
INDEX_INTERVAL_S = 2.0
LOCAL = "local"
INLINE = "inline"
_CANCELLED = (asyncio.CancelledError, concurrent.futures.CancelledError)
#: The errors of a write that no later run can avoid: the sweep stops at the first.
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT)


class SweepError(RuntimeError):
    """Raised by :meth:`SweepResult.raise_for_failures` when some runs failed."""


def run_file_name(parameters: RunParameters) -> str:
    """``run-<parameters_hash>.h5``: the file name of a run in a sweep folder or a run cache."""
    return f"run-{parameters_hash(parameters)}.h5"


def is_complete(path: str | Path, key: str) -> bool:
    """Whether ``path`` is a complete run file of the current format whose parameters hash to
    ``key`` (reads only the file's attributes)."""
    try:
        with h5py.File(path, "r") as handle:
            attributes = dict(handle.attrs)
        if (
            attributes.get("status") != "complete"
            or attributes.get("format_version") != FORMAT_VERSION
        ):
            return False
        stored = RunParameters.from_dict(json.loads(attributes["parameters"]))
    except (OSError, KeyError, ValueError, TypeError):
        return False
    return parameters_hash(stored) == key


def execute_run(
    parameters: RunParameters, folder: str, analyse: Callable[[Path], Any] | None = None
) -> dict:
    """The task of one run (module-level, so workers unpickle it by reference).

    Runs ``cached_run(parameters, folder)`` and, if given, ``analyse(path)`` on the complete file.
    Never raises an ``Exception``: returns ``{"status": "done" | "failed", "path", "error",
    "traceback", "seconds", "value", "no_space"}`` (``error`` is ``"Type: message"``;
    ``no_space``: ``(errno, strerror, filename)`` of a write that failed for lack of space, else
    None), so Dask does not retry a run that fails.
    """
    start = time.monotonic()
    outcome = {
        "status": "done",
        "path": None,
        "error": None,
        "traceback": None,
        "value": None,
        "no_space": None,
    }
    try:
        outcome["path"] = str(cached_run(parameters, folder))
        if analyse is not None:
            outcome["value"] = analyse(Path(outcome["path"]))
    except Exception as error:  # noqa: BLE001 -- a failed run is recorded, whatever it raised
        prefix = "analysis failed: " if outcome["path"] is not None else ""
        outcome.update(
            status="failed",
            error=f"{prefix}{type(error).__name__}: {error}",
            traceback=traceback.format_exc(),
        )
        if isinstance(error, OSError) and error.errno in _NO_SPACE:
            outcome["no_space"] = (error.errno, error.strerror, error.filename)
    outcome["seconds"] = time.monotonic() - start
    return outcome


@dataclass(frozen=True)
class RunOutcome:
    """What became of one run. ``status``: ``"done"`` (``path`` is its complete file) or
    ``"failed"`` (``error``; ``path`` is set when only ``analyse`` failed); ``cached``: the file
    existed before this sweep; ``seconds``: wall time of this sweep's attempt (0 when cached and not
    analysed); ``value``: what ``analyse`` returned (None without it)."""

    parameters: RunParameters
    key: str
    varied: dict
    status: str
    path: Path | None
    cached: bool = False
    error: str | None = None
    seconds: float = 0.0
    value: Any = None

    @property
    def ok(self) -> bool:
        """``status == "done"``."""
        return self.status == "done"


@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`run_sweep`: ``outcomes[i]`` belongs to ``parameter_sets[i]``
    (duplicates share one run); ``index`` is the index file; ``seconds`` the sweep's wall time."""

    folder: Path
    index: Path
    outcomes: tuple
    seconds: float

    @property
    def paths(self) -> list[Path | None]:
        """Run file of each parameter set (None where the run failed)."""
        return [outcome.path if outcome.ok else None for outcome in self.outcomes]

    @property
    def failed(self) -> list[RunOutcome]:
        """The outcomes that failed (duplicates once)."""
        return list({o.key: o for o in self.outcomes if not o.ok}.values())

    @property
    def ok(self) -> bool:
        """Whether every run is done."""
        return all(outcome.ok for outcome in self.outcomes)

    def counts(self) -> dict[str, int]:
        """Distinct runs: ``{"total", "done", "cached", "failed"}`` (``cached`` counts within
        done)."""
        distinct = {o.key: o for o in self.outcomes}.values()
        return {
            "total": len(distinct),
            "done": sum(o.ok for o in distinct),
            "cached": sum(o.ok and o.cached for o in distinct),
            "failed": sum(not o.ok for o in distinct),
        }

    def raise_for_failures(self) -> "SweepResult":
        """Raise :class:`SweepError` listing every failed run; else return ``self``."""
        if self.failed:
            lines = [f"  {describe(o.varied, o.key)}: {o.error}" for o in self.failed]
            raise SweepError(
                f"{len(self.failed)} of {self.counts()['total']} runs failed "
                f"(index {self.index}):\n" + "\n".join(lines)
            )
        return self


def describe(varied: dict, key: str) -> str:
    """Short label of a run: the varied values by their short names, then the key."""
    values = " ".join(
        f"{name.rpartition('.')[2]}={value:g}"
        if isinstance(value, float)
        else f"{name.rpartition('.')[2]}={value}"
        for name, value in varied.items()
    )
    return f"{values} [{key}]" if values else f"[{key}]"


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class _Sweep:
    """Bookkeeping of one :func:`run_sweep` call: entries, index writes, progress and log lines."""

    def __init__(self, folder, runs, record, progress, log, retry_failed):
        from tqdm import tqdm

        self.folder, self.runs, self.record, self.log = folder, runs, record, log
        previous = read_index(folder)
        self.entries, self.outcomes, self.todo = {}, {}, []
        for key, (parameters, varied) in runs.items():
            entry = IndexEntry(
                key=key,
                file=run_file_name(parameters),
                parameters=parameters.to_dict(),
                varied=varied,
            )
            old = previous.get(key)
            if is_complete(folder / entry.file, key):
                # a sweep killed between the final write and the checkpoint's removal
                checkpoint_path(folder / entry.file).unlink(missing_ok=True)
                seconds = old.seconds if old is not None and old.status == "done" else None
                self.entries[key] = dataclasses.replace(entry, status="done", seconds=seconds)
                self.outcomes[key] = RunOutcome(
                    parameters, key, varied, "done", folder / entry.file, cached=True
                )
            elif old is not None and old.status == "failed" and not retry_failed:
                self.entries[key] = old
                self.outcomes[key] = RunOutcome(
                    parameters, key, varied, "failed", None, error=old.error
                )
            else:
                self.entries[key] = entry
                self.todo.append(key)
        self.store()
        self._stored_at = time.monotonic()
        finished = len(runs) - len(self.todo)
        self.bar = tqdm(
            total=len(runs),
            initial=finished,
            unit="run",
            desc="sweep",
            disable=not progress,
            file=sys.stderr,
            dynamic_ncols=True,
        )
        self._postfix()

    def _postfix(self):
        done = sum(e.status == "done" for e in self.entries.values())
        failed = sum(e.status == "failed" for e in self.entries.values())
        self.bar.set_postfix(
            done=done, failed=failed, left=len(self.runs) - done - failed, refresh=False
        )

    def store(self):
        """Merge this sweep's entries into the index on disk (another sweep may share the
        folder)."""
        try:
            current = read_index(self.folder)
        except ValueError:
            current = {}
        current.update(self.entries)
        write_index(self.folder, current, record=self.record)

    def finish(self, key: str, result: dict, *, cached: bool = False):
        """Record the result of one task (a dict of :func:`execute_run`)."""
        parameters, varied = self.runs[key]
        entry = self.entries[key]
        run_done = result["path"] is not None and is_complete(result["path"], key)
        run_error = (
            None
            if run_done
            else (result["error"] or "run file missing or incomplete after the run")
        )
        self.entries[key] = dataclasses.replace(  # a cached run keeps the time it took to make
            entry,
            status="done" if run_done else "failed",
            error=run_error,
            traceback=None if run_done else result["traceback"],
            seconds=entry.seconds if cached and run_done else round(result["seconds"], 3),
            updated_utc=utc_now(),
        )
        status = "done" if run_done and result["status"] == "done" else "failed"
        outcome = RunOutcome(
            parameters,
            key,
            varied,
            status,
            Path(result["path"]) if result["path"] else None,
            cached=cached,
            error=result["error"] or run_error,
            seconds=result["seconds"],
            value=result["value"],
        )
        self.outcomes[key] = outcome
        if time.monotonic() - self._stored_at >= INDEX_INTERVAL_S:
            self.store()
            self._stored_at = time.monotonic()
        self._postfix()
        if not cached:
            self.bar.update(1)
        if self.log is not None:
            label = describe(varied, key)
            if status == "done":
                self.log(f"[done]   {label} {result['seconds']:.1f} s -> {entry.file}")
            else:
                self.log(f"[FAILED] {label}: {outcome.error}")

    def close(self):
        """Write the index (always: the last results may be newer than the last write)."""
        try:
            self.store()
        finally:
            self.bar.close()


def _connect(client, scheduler, workers, processes):
    """``(client, [things to close, in order])`` for the requested place to run."""
    from dask.distributed import Client, LocalCluster

    if client is not None:
        return client, []
    if scheduler not in (None, LOCAL):
        try:
            connected = Client(scheduler)
        except OSError as error:  # includes the connection time-out
            raise ValueError(
                f"cannot connect to the Dask scheduler {scheduler!r} ({error})"
            ) from None
        return connected, [connected]
    # ":0": the scheduler's HTTP server (health, metrics; no dashboard without bokeh) on a free
    # port. With None it still binds the default 8787 and warns "Port 8787 is already in use"
    # whenever another cluster (a second mcepm job, a notebook's) holds it.
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=processes, dashboard_address=":0"
    )
    connected = Client(cluster)
    return connected, [connected, cluster]


def _failure(error: BaseException) -> dict:
    """The result dict of a task that did not return (worker lost, cancelled, ...)."""
    return {
        "status": "failed",
        "path": None,
        "error": f"{type(error).__name__}: {error}",
        "traceback": None,
        "value": None,
        "seconds": 0.0,
        "no_space": None,
    }


def _stop_if_no_space(result: dict) -> None:
    """Raise the OSError of a run whose write failed for lack of space (see the module
    docstring)."""
    if result.get("no_space") is not None:
        code, message, filename = result["no_space"]
        raise OSError(code, message, filename)


def run_sweep(
    parameter_sets: Sequence[RunParameters],
    folder: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    processes: bool = True,
    progress: bool = True,
    labels: Sequence[dict] | None = None,
    analyse: Callable[[Path], Any] | None = None,
    retry_failed: bool = True,
    log: Callable[[str], None] | None = None,
    description: dict | None = None,
) -> SweepResult:
    """Make sure every run of ``parameter_sets`` has its complete file in ``folder``; see the module
    docstring for where runs execute and what is guaranteed.

    ``labels[i]``: the values that vary (``{"section.name": value, "seed": s}``, as
    :meth:`mcepm.sweep.spec.SweepRun.varied`), shown in log lines and stored in the index (default:
    the seed). ``analyse(path)`` (picklable, e.g. a module-level function or a ``functools.partial``
    of one) runs on the worker after the run, also for runs already done; its result is
    ``outcome.value``. ``progress``: a tqdm bar on stderr (runs finished / total, counts of done,
    failed and left); ``log(line)`` gets one line per finished run (default: under the bar when
    ``progress``, else none). ``processes=False`` makes the local cluster use threads (tests).
    ``description``: JSON-able description of the sweep for the index's provenance. A failed run
    does not raise: check ``result.ok`` or call ``result.raise_for_failures()``; a write that
    failed for lack of space stops the sweep with its OSError (the index is written first).
    """
    start = time.monotonic()
    parameter_sets = list(parameter_sets)
    for i, parameters in enumerate(parameter_sets):
        if not isinstance(parameters, RunParameters):
            raise ValueError(f"parameter_sets[{i}] must be a RunParameters, got {parameters!r}")
    if labels is None:
        labels = [{"seed": p.seed} for p in parameter_sets]
    labels = [dict(label) for label in labels]
    if len(labels) != len(parameter_sets):
        raise ValueError(
            f"labels must have one entry per parameter set ({len(parameter_sets)}), "
            f"got {len(labels)}"
        )
    if client is not None and scheduler is not None:
        raise ValueError("give either client or scheduler, not both")
    if scheduler not in (None, LOCAL, INLINE) and (
        not isinstance(scheduler, str) or "://" not in scheduler
    ):
        raise ValueError(
            f"scheduler must be {LOCAL!r}, {INLINE!r} or a Dask scheduler address "
            f"such as 'tcp://HOST:8786', got {scheduler!r}"
        )
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, int) or workers < 1
    ):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if workers is not None and (client is not None or scheduler not in (None, LOCAL)):
        raise ValueError(
            "workers sizes a local cluster; an existing cluster (client or a scheduler "
            "address) has its own workers"
        )
    folder = check_folder(Path(folder).resolve(), name="folder")
    keys = [parameters_hash(p) for p in parameter_sets]
    runs = {}
    for key, parameters, label in zip(keys, parameter_sets, labels, strict=True):
        runs.setdefault(key, (parameters, label))
    if client is None and scheduler in (None, LOCAL, INLINE):  # runs on this machine
        available = available_memory_bytes()
        for key, (parameters, _) in runs.items():  # a run too large for it: before any run
            if not is_complete(folder / run_file_name(parameters), key):
                check_model_fits(parameters, available=available)
    if log is None and progress:
        from tqdm import tqdm

        log = lambda line: tqdm.write(line, file=sys.stderr)  # noqa: E731
    record = provenance(description if description is not None else {"runs": len(runs)})
    sweep = _Sweep(folder, runs, record, progress, log, retry_failed)
    todo = list(sweep.todo)
    if analyse is not None:  # the analysis also runs on the runs already done
        todo += [key for key, outcome in sweep.outcomes.items() if outcome.ok]
    cached = {key for key, outcome in sweep.outcomes.items() if outcome.ok}
    try:
        if todo and scheduler == INLINE:
            for key in todo:
                result = execute_run(runs[key][0], str(folder), analyse)
                sweep.finish(key, result, cached=key in cached)
                _stop_if_no_space(result)
        elif todo:
            _run_on_dask(
                sweep,
                todo,
                cached,
                folder,
                analyse,
                client,
                scheduler,
                min(workers or default_workers(), len(todo)),
                processes,
            )
    finally:
        sweep.close()
    outcomes = tuple(sweep.outcomes[key] for key in keys)
    return SweepResult(folder, index_path(folder), outcomes, time.monotonic() - start)


def _run_on_dask(sweep, todo, cached, folder, analyse, client, scheduler, workers, processes):
    """Submit one task per key of ``todo``; record each as it completes."""
    from dask.distributed import as_completed

    connected, to_close = _connect(client, scheduler, workers, processes)
    token = uuid.uuid4().hex[:8]
    futures = {}
    try:
        for key in todo:
            future = connected.submit(
                execute_run,
                sweep.runs[key][0],
                str(folder),
                analyse,
                key=f"mcepm-run-{key}-{token}",
                pure=False,
            )
            futures[future] = key
        for future in as_completed(list(futures)):
            key = futures[future]
            try:
                result = future.result()
            except (Exception, *_CANCELLED) as error:  # noqa: BLE001 -- e.g. KilledWorker
                result = _failure(error)
            sweep.finish(key, result, cached=key in cached)
            future.release()
            _stop_if_no_space(result)
    finally:
        pending = [future for future in futures if not future.done()]
        if pending:
            connected.cancel(pending)
        for thing in to_close:
            thing.close()


def sweep_status(
    parameter_sets: Sequence[RunParameters],
    folder: str | Path,
    labels: Sequence[dict] | None = None,
) -> list[dict]:
    """Status of each distinct run without running anything, in order: dicts with ``key``,
    ``varied``, ``file``, ``status`` (``"done"``: complete file; ``"failed"``: the index records an
    error of the last attempt; ``"interrupted"``: a checkpoint exists; ``"pending"``), ``error``."""
    folder = Path(folder)
    if labels is None:
        labels = [{"seed": p.seed} for p in parameter_sets]
    try:
        entries = read_index(folder)
    except ValueError:
        entries = {}
    rows = {}
    for parameters, label in zip(parameter_sets, labels, strict=True):
        key = parameters_hash(parameters)
        if key in rows:
            continue
        file = run_file_name(parameters)
        entry = entries.get(key)
        if is_complete(folder / file, key):
            status, error = "done", None
        elif entry is not None and entry.status == "failed":
            status, error = "failed", entry.error
        elif checkpoint_path(folder / file).exists():
            status, error = "interrupted", None
        else:
            status, error = "pending", None
        rows[key] = {
            "key": key,
            "varied": dict(label),
            "file": file,
            "status": status,
            "error": error,
        }
    return list(rows.values())
