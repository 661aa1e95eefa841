"""The benchmarks' one timed run: build, prepare, advance; only the loop is timed."""

from __future__ import annotations

import time

import numpy as np

from mcepm.sim.model import build_model
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance


def timed_advance(parameters):
    """``(model, final state, recorder, seconds of advance)`` of one run of ``parameters``, seeded
    as ``mcepm.sim.simulation`` seeds runs (``default_rng([seed, 1])``)."""
    model = build_model(parameters)
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    recorder = RunRecorder()
    start = time.perf_counter()
    state = advance(model, state, rng, recorder)
    return model, state, recorder, time.perf_counter() - start
