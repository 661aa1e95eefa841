"""Runs of relaxation sub-steps of the near-field backends in one compiled call.

:func:`mcepm.sim.dynamics.relax_in_place` costs, besides its kernels, about a hundred
microseconds of interpreter a sub-step (numpy calls on a few elements, set operations on the
plastic list, the records' appends), which at n = 160 is 40 % of a run of the fast configuration
and more than its arithmetic. :func:`~mcepm.sim.kernels.compiled_substep.relax_batch` performs
the same sub-steps in numba: the plastic increments, the near change added in place and
yield-tested at the elements it reaches (the kernel of
:meth:`~mcepm.sim.near_field.NearFieldResponse.apply_in_place`), the events' ends with their new
cohesions, the starts with their stress drops (drawn from the run's own
``numpy.random.Generator``, whose state numba advances with NumPy's algorithms: the same
numbers), and the records of every sub-step in buffers that
:class:`~mcepm.sim.records.RunRecorder` takes over afterwards. It stops, and the run loop goes on
in Python, where a sub-step needs what only Python does:

* a **flush** (every ``interval`` sub-steps, or when the avalanche would end without it): the
  compiled call does the sub-step up to the flush and hands its tail to
  :func:`mcepm.sim.dynamics.finish_substep` (``status`` ``FLUSH``);
* an exact **re-solve** (every ``resolve_interval`` sub-steps), a plastic element whose **near
  field** is not made yet (on-demand construction), or full record buffers: it stops before the
  sub-step and the loop does that sub-step with :func:`~mcepm.sim.dynamics.relax_in_place`
  (``status`` ``BEFORE``);
* the **count** it was given (the run loop's progress and avalanche-length checks): ``status``
  ``COUNT`` (the statuses: :mod:`mcepm.sim.kernels.compiled_substep`).

Every operation is the one the Python path performs, in the same order, on the same float64
values (tested: states and records of whole runs bit for bit, resume included), so this is a
speed-only path. The records' area-mean stress is ``np.dot(stress, areas)``, which numba passes
to the same BLAS ``dgemv`` as NumPy's ``stress @ areas`` (tested bit for bit here; a BLAS that
summed differently would move the records' last bits, never the dynamics, which do not read them).

It applies (:func:`applies`) to the quasi-static protocol with the near-field backends' in-place
sub-steps (periodic cell and biaxial sample) and the numba kernels, with no column prefetching;
everything else takes the Python path.
"""

from __future__ import annotations

import numpy as np

from mcepm.sim import dynamics as dynamics_module
from mcepm.sim import kernels
from mcepm.sim.model import Model, WorkingState
from mcepm.sim.records import RunRecorder

try:
    import numba
except ImportError:  # numba is optional (mcepm.sim.kernels): then nothing here is used
    numba = None

if numba is not None:
    from mcepm.sim.kernels.compiled_substep import BEFORE, FLUSH, relax_batch

#: Use the compiled sub-steps where they apply (tests set it False to compare with the Python
#: path; the same bits either way).
ENABLED = True


def applies(model: Model) -> bool:
    """Whether :class:`CompiledSubsteps` may make the sub-steps of ``model``'s runs."""
    near = model.near_field
    parameters = model.parameters
    return (
        ENABLED
        and numba is not None
        and near is not None
        and not dynamics_module._DENSE_NEAR_FIELD
        and kernels.implementation == "numba"
        and parameters.dynamics.protocol == "quasistatic"
        and not model.response.prefetching
        and near.values.shape[1] in (2, 3)
        and (near.values.shape[1] == 3 or parameters.material.dilatancy == 0.0)
    )


class CompiledSubsteps:
    """The buffers of :func:`~mcepm.sim.kernels.compiled_substep.relax_batch` for one model's run,
    and :meth:`run`, which advances a working state and its recorder by a batch of sub-steps.

    Record buffers hold ``capacity`` event entries and starts (at least twice the element count,
    so that a sub-step always fits) and ``rows`` stress-strain rows; they are emptied into the
    recorder after every batch."""

    def __init__(self, model: Model, *, rows: int = 4096):
        self.model = model
        near = model.near_field
        parameters = model.parameters
        material, dynamics = parameters.material, parameters.dynamics
        n_el = model.n_el
        capacity = max(2 * n_el, 1 << 16)
        beta = parameters.loading.beta
        spread = material.stress_drop_spread
        self._constants = np.array(
            [
                dynamics.dt,
                2.0 * material.mu,
                material.dilatancy,
                dynamics.relaxation_tolerance,
                *dynamics_module._friction(model),
                material.cohesion_mean,
                material.stress_drop - spread,
                material.stress_drop + spread,
                spread,
                near.interval,
                dynamics.resolve_interval,
                0.0,  # the strain, set by run
                model.total_area,
                float(np.cos(2 * beta)),
                float(np.sin(2 * beta)),
                1.0 if model.biaxial else 0.0,
                2.0 * model.problem.moduli.K,  # boundary.macroscopic_volumetric_strain
                parameters.loading.pressure / model.problem.moduli.K,
            ],
            dtype=np.float64,
        )
        self._near = (
            near.offsets,
            near.indices,
            near.values,
            near.computed,
            near._change,
            near._reached,
            near._reached_list,
        )
        probes = np.asarray(parameters.output.probe_elements, dtype=np.int64)
        self._records = (
            np.empty(capacity, np.int64),
            np.empty(capacity, np.int32),
            np.empty(capacity, np.float64),
            np.empty(capacity, np.bool_),
            np.empty(capacity, np.int64),
            np.empty(capacity, np.int32),
            np.empty(capacity, np.bool_),
            np.empty((rows, 7), np.float64),
            np.zeros(1, np.float64),
            np.empty((rows, 3, probes.size), np.float64),
            probes,
            np.ascontiguousarray(model.areas, dtype=np.float64),
            np.empty((rows if model.biaxial else 0, 3), np.float64),
        )
        self._listed = np.empty(n_el, np.int64)
        self._last = (
            np.empty(n_el, np.int64),
            np.empty(n_el, np.float64),
            np.empty(n_el, np.int64),
            np.empty(n_el, np.int64),
            np.zeros(4, np.int64),
        )
        self._counters = np.zeros(8, np.int64)

    def run(
        self, work: WorkingState, rng: np.random.Generator, recorder: RunRecorder, limit: int
    ) -> tuple[int, bool]:
        """Advance ``work`` (plastic elements present) by at most ``limit >= 1`` sub-steps and
        record them; returns the sub-steps made and whether the next sub-step must be made by
        :func:`~mcepm.sim.dynamics.relax_in_place` (a re-solve, a missing near field, full
        buffers)."""
        if not work.stress.flags.c_contiguous:  # the same values: only the layout changes
            work.stress = np.ascontiguousarray(work.stress)
        n_active = work.active_elements.size
        self._listed[:n_active] = work.active_elements
        self._constants[12] = work.strain
        records = self._records
        records[8][0] = work.time
        counters = self._counters
        counters[:] = (limit, work.substep, n_active, work.below_yield, 0, 0, 0, 0)
        state = (
            work.stress,
            work.eigenstrain,
            work.plastic_strain,
            work.cohesion,
            work.active,
            work.tau_yield,
            work.tau_final,
            work.tension,
            work.event_count,
            work.far_pending,
        )
        status = relax_batch(
            state, self._near, self._constants, counters, self._listed, rng, records, self._last
        )
        substep, n_active, below_yield, n_events, n_starts, n_rows, done = counters[1:].tolist()
        work.substep = substep
        work.time = float(records[8][0])
        work.active_elements = self._listed[:n_active].copy()
        work.below_yield = bool(below_yield)
        recorder.extend_substeps(
            strain=work.strain,
            events=tuple(column[:n_events] for column in records[:4]),
            starts=tuple(column[:n_starts] for column in records[4:7]),
            rows=records[7][:n_rows],
            probe_rows=records[9][:n_rows] if records[10].size else None,
            biaxial_rows=records[12][:n_rows] if self.model.biaxial else None,
        )
        if status == FLUSH:
            elements, d_eps_p, started, ended, sizes = self._last
            k, j, m = sizes[:3].tolist()
            record = dynamics_module.finish_substep(
                self.model,
                work,
                rng,
                elements[:k].copy(),
                d_eps_p[:k].copy(),
                started[:j].copy(),
                ended[:m].copy(),
            )
            recorder.record_substep(self.model, work, record)
        return done, status == BEFORE
