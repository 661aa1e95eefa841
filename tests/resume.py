"""Shared check of the run files' checkpoint/resume: a run interrupted at a checkpoint and resumed
ends with the same state and records, bit for bit, as the same run made in one go."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import run_simulation


class Interrupted(Exception):
    """Raised from the checkpoint callback to stop a run part-way."""


def assert_resume_is_bit_identical(parameters, folder, *, at: int = 3, on_interrupt=None):
    """Run ``parameters`` (with a short ``output.checkpoint_seconds``) once in one go and once
    interrupted at its ``at``-th checkpoint (``on_interrupt(state)`` called there first) then
    resumed, in ``folder``; assert equal final states and records; returns both ``RunFile``s
    ``(resumed, uninterrupted)``."""
    reference = folder / "reference.h5"
    run_simulation(parameters, reference)
    count = {"n": 0}

    def interrupt(state, *_):
        count["n"] += 1
        if count["n"] == at:
            if on_interrupt is not None:
                on_interrupt(state)
            raise Interrupted

    out = folder / "run.h5"
    with pytest.raises(Interrupted):
        run_simulation(parameters, out, on_checkpoint=interrupt)
    run_simulation(parameters, out, resume=True)
    resumed, uninterrupted = read_run(out), read_run(reference)
    assert resumed.state.equal(uninterrupted.state)
    for name, values in uninterrupted.records.items():
        assert np.array_equal(resumed.records[name], values), name
    return resumed, uninterrupted
