"""The run loop shared by both protocols: avalanches, loading, snapshots, checkpoints.

``quasistatic``: with no plastic element, load exactly to the next yield
(:func:`strain_to_next_yield`) and trigger that element; relax the avalanche by synchronous
sub-steps at fixed strain until no element is plastic. ``overdamped``: the same, except that while
elements are plastic the strain keeps growing at ``strain_rate`` (per ``tau_pl``) during every
sub-step; with no plastic element the run jumps to the next yield (time advances by the elastic
loading time). Snapshots are taken exactly at the requested strains when they fall in an elastic
jump, else after the sub-step that crosses them.
"""

from __future__ import annotations

import time as wallclock
from typing import Callable

import numpy as np

from mcepm.sim.compiled_substeps import CompiledSubsteps
from mcepm.sim.compiled_substeps import applies as compiled_substeps_apply
from mcepm.sim.dynamics import (
    activate_in_place,
    load_in_place,
    relax_in_place,
    strain_to_next_yield,
)
from mcepm.sim.model import Model, ModelState, WorkingState
from mcepm.sim.prefetch import prefetch_enabled
from mcepm.sim.records import RunRecorder

Checkpoint = Callable[[ModelState, np.random.Generator, RunRecorder], None]
Progress = Callable[[ModelState, RunRecorder], None]


def _pending_snapshots(model: Model, recorder: RunRecorder) -> list[float]:
    requested = model.parameters.output.snapshot_strains
    return list(requested[len(recorder.snapshots) :])


def _elastic_jump(model, work, recorder, pending, target):
    """Load ``work`` elastically to ``target``, taking the snapshots that lie on the way exactly."""
    while pending and pending[0] <= target:
        load_in_place(model, work, pending.pop(0) - work.strain)
        recorder.record_snapshot(work.freeze())
    load_in_place(model, work, target - work.strain)


def advance(
    model: Model,
    state: ModelState,
    rng: np.random.Generator,
    recorder: RunRecorder,
    *,
    checkpoint: Checkpoint | None = None,
    progress: Progress | None = None,
    progress_every: int = 200,
) -> ModelState:
    """Run from ``state`` to ``loading.strain_max``; returns the final state.

    ``checkpoint(state, rng, recorder)`` is called between steps every
    ``output.checkpoint_seconds`` of wall time (it must not modify its arguments);
    ``progress(state, recorder)`` every ``progress_every`` steps and once at the end. The loop
    advances a :class:`WorkingState` copy of ``state`` in place; callbacks and snapshots get frozen
    copies.
    While it runs, response columns may be prefetched on another core
    (``dynamics.prefetch_columns``, :mod:`mcepm.sim.prefetch`; speed only).
    """
    pending = _pending_snapshots(model, recorder)
    work = WorkingState(state)
    if not recorder.row_count:
        recorder.record_stress(model, work)
    if prefetch_enabled(model.parameters.dynamics.prefetch_columns):
        model.response.start_prefetch()
    try:
        _loop(model, work, rng, recorder, pending, checkpoint, progress, progress_every)
        if progress is not None:  # the final state too: a bar ends at the run's last strain
            progress(work.freeze(), recorder)
    finally:
        model.response.stop_prefetch()
    return work.freeze(copy=False)


def _loop(model, work, rng, recorder, pending, checkpoint, progress, progress_every) -> None:
    """The body of :func:`advance` (advances ``work`` in place)."""
    parameters = model.parameters
    dynamics = parameters.dynamics
    strain_max = parameters.loading.strain_max
    overdamped = dynamics.protocol == "overdamped"
    last_checkpoint = wallclock.monotonic()
    steps = 0
    batch = CompiledSubsteps(model) if compiled_substeps_apply(model) else None
    while True:
        if not work.active.any():
            made = 1
            if work.strain >= strain_max:
                break
            increment, element = strain_to_next_yield(model, work)
            reaches_end = work.strain + increment >= strain_max
            target = strain_max if reaches_end else work.strain + increment
            elapsed = (target - work.strain) / dynamics.strain_rate if overdamped else 0.0
            _elastic_jump(model, work, recorder, pending, target)
            work.time = work.time + elapsed
            if reaches_end:
                recorder.record_stress(model, work)
                break
            activate_in_place(model, work, np.array([element]), rng)
            work.avalanche += 1
            recorder.record_avalanche(work, element)
            recorder.record_stress(model, work)
        else:
            made, in_python = 0, True
            if batch is not None:  # the same sub-steps, compiled, up to the next progress call
                made, in_python = batch.run(
                    work,
                    rng,
                    recorder,
                    min(
                        progress_every - steps % progress_every,
                        dynamics.max_substeps_per_avalanche
                        + 1
                        - recorder.substeps_in_current_avalanche(work),
                    ),
                )
            if in_python:
                if overdamped:
                    load_in_place(
                        model,
                        work,
                        min(dynamics.strain_rate * dynamics.dt, strain_max - work.strain),
                    )
                record = relax_in_place(model, work, rng)
                recorder.record_substep(model, work, record)
                made += 1
                if pending and work.strain >= pending[0]:
                    pending.pop(0)
                    recorder.record_snapshot(work.freeze())
            if recorder.substeps_in_current_avalanche(work) > dynamics.max_substeps_per_avalanche:
                raise RuntimeError(
                    f"avalanche started at strain {recorder.avalanches[-1][1]:.6g} did not end "
                    f"after {dynamics.max_substeps_per_avalanche} sub-steps "
                    f"({int(work.active.sum())} elements still plastic)"
                )
            if overdamped and work.strain >= strain_max:
                break
        before, steps = steps, steps + made
        if progress is not None and steps // progress_every > before // progress_every:
            progress(work.freeze(), recorder)
        if checkpoint is not None and (
            wallclock.monotonic() - last_checkpoint >= parameters.output.checkpoint_seconds
        ):
            checkpoint(work.freeze(), rng, recorder)
            last_checkpoint = wallclock.monotonic()
