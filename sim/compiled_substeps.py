"""Runs of relaxation sub-steps of the near-field backends in one compiled call.

:func:`mcepm.sim.dynamics.relax_in_place` costs, besides its kernels, about a hundred
microseconds of interpreter a sub-step (numpy calls on a few elements, set operations on the
plastic list, the records' appends), which at n = 160 is 40 % of a run of the fast configuration
and more than its arithmetic. :func:`relax_batch` performs the same sub-steps in numba: the
plastic increments, the near change added in place and yield-tested at the elements it reaches
(the kernel of :meth:`~mcepm.sim.near_field.NearFieldResponse.apply_in_place`), the events' ends
with their new cohesions, the starts with their stress drops (drawn from the run's own
``numpy.random.Generator``, whose state numba advances with NumPy's algorithms: the same numbers),
and the records of every sub-step in buffers that :class:`~mcepm.sim.records.RunRecorder` takes
over afterwards. It stops, and the run loop goes on in Python, where a sub-step needs what
only Python does:

* a **flush** (every ``interval`` sub-steps, or when the avalanche would end without it): the
  compiled call does the sub-step up to the flush and hands its tail to
  :func:`mcepm.sim.dynamics.finish_substep` (``status`` :data:`FLUSH`);
* an exact **re-solve** (every ``resolve_interval`` sub-steps), a plastic element whose **near
  field** is not made yet (on-demand construction), or full record buffers: it stops before the
  sub-step and the loop does that sub-step with :func:`~mcepm.sim.dynamics.relax_in_place`
  (``status`` :data:`BEFORE`);
* the **count** it was given (the run loop's progress and avalanche-length checks): ``status``
  :data:`COUNT`.

Every operation is the one the Python path performs, in the same order, on the same float64
values (tested: states and records of whole runs bit for bit, resume included), so this is a
speed-only path. The records' area-mean stress is ``np.dot(stress, areas)``, which numba passes
to the same BLAS ``dgemv`` as NumPy's ``stress @ areas`` (tested bit for bit here; a BLAS that
summed differently would move the records' last bits, never the dynamics, which do not read them).

It applies (:func:`applies`) to the periodic cell's quasi-static protocol with the near-field
backends' in-place sub-steps and the numba kernels, with no column prefetching; everything else
takes the Python path.
"""

from __future__ import annotations

import numpy as np

from mcepm.sim import dynamics as dynamics_module
from mcepm.sim import kernels
from mcepm.sim import near_field as near_field_module
from mcepm.sim.model import Model, WorkingState
from mcepm.sim.records import RunRecorder

try:
    import numba
except ImportError:  # numba is optional (mcepm.sim.kernels): then nothing here is used
    numba = None

compiled = kernels.compiled
_jit = (lambda function: function) if numba is None else numba.njit(cache=True, nogil=True)

#: ``status`` of :func:`relax_batch`: it ran the sub-steps it was given.
COUNT = 0
#: It stopped before a sub-step that Python must make whole (re-solve, missing near field, full
#: record buffers).
BEFORE = 1
#: It stopped inside a sub-step at its flush; ``last_*`` hold that sub-step's elements,
#: increments, starts and ends for :func:`mcepm.sim.dynamics.finish_substep`.
FLUSH = 2

#: Use the compiled sub-steps where they apply (tests set it False to compare with the Python
#: path; the same bits either way).
ENABLED = True


def applies(model: Model) -> bool:
    """Whether :func:`advance_avalanche` may run the sub-steps of ``model``'s runs."""
    near = model.near_field
    parameters = model.parameters
    return (
        ENABLED
        and numba is not None
        and near is not None
        and not dynamics_module._DENSE_NEAR_FIELD
        and kernels.implementation == "numba"
        and not model.biaxial
        and parameters.dynamics.protocol == "quasistatic"
        and not model.response.prefetching
        and near.values.shape[1] in (2, 3)
        and (near.values.shape[1] == 3 or parameters.material.dilatancy == 0.0)
    )


@_jit
def _merge_sorted(first, count, second, out):
    """Sorted union of ``first[:count]`` and ``second`` (both sorted) into ``out``; its size."""
    i = j = size = 0
    while i < count or j < second.size:
        if j == second.size or (i < count and first[i] < second[j]):
            value = first[i]
            i += 1
        elif i == count or second[j] < first[i]:
            value = second[j]
            j += 1
        else:
            value = first[i]
            i += 1
            j += 1
        out[size] = value
        size += 1
    return size


@_jit
def _remove_sorted(listed, count, removed):
    """Remove the sorted ``removed`` (a subset) from ``listed[:count]`` in place; the new size."""
    j = size = 0
    for i in range(count):
        value = listed[i]
        if j < removed.size and removed[j] == value:
            j += 1
            continue
        listed[size] = value
        size += 1
    return size


@_jit
def _record_row(rows, probe_rows, row, stress, areas, total_area, cos_b, sin_b, probes, fields):
    """The stress-strain row ``row`` of :meth:`RunRecorder.record_stress` (``fields``: substep,
    strain, time, n_active) and its probes' stresses."""
    mean = np.dot(stress, areas) / total_area
    pressure = -0.5 * (mean[0] + mean[1])
    sigma, sigma_xy = 0.5 * (mean[0] - mean[1]), mean[2]
    rows[row, 0], rows[row, 1], rows[row, 2] = fields[0], fields[1], fields[2]
    rows[row, 3] = cos_b * sigma + sin_b * sigma_xy
    rows[row, 4] = pressure
    rows[row, 5] = -sin_b * sigma + cos_b * sigma_xy
    rows[row, 6] = fields[3]
    for q in range(probes.size):
        for component in range(3):
            probe_rows[row, component, q] = stress[component, probes[q]]


@_jit
def relax_batch(
    state,
    near,
    constants,
    counters,
    listed,
    rng,
    records,
    last,
):
    """Up to ``counters[0]`` relaxation sub-steps (see the module docstring); returns the status.

    ``state``: ``(stress (3, n_el), eigenstrain (3, n_el), plastic_strain, cohesion, active,
    tau_yield, tau_final, tension, event_count, far_pending (3, n_el))``, advanced in place.
    ``near``: ``(offsets, indices, values, computed, scratch, mark, touched)`` of the near-field
    operator. ``constants``: ``(dt, two_mu, dilatancy, tolerance, sin_phi, cos_phi,
    cohesion_mean, drop_low, drop_high, drop_spread, interval, resolve_interval, strain,
    total_area, cos_b, sin_b)`` as float64 ``(16,)``. ``counters`` int64: in ``[limit, substep,
    n_active, below_yield, n_events, n_starts, n_rows, done]``, out the same updated; time is
    ``records[8][0]``. ``listed`` int64 ``(n_el,)``: the sorted plastic elements (first
    ``n_active``). ``records``: ``(event_substep, event_element, event_d_eps_p, event_tension,
    start_substep, start_element, start_tension, rows (R, 7), clock (1,), probe_rows (R, 3, P),
    probes (P,), areas (n_el,))``. ``last``: ``(elements, d_eps_p, started, ended)`` int64/float64
    ``(n_el,)`` and sizes ``(4,)`` int64, filled when stopping at a flush."""
    stress, eigenstrain, plastic_strain, cohesion, active = state[:5]
    tau_yield, tau_final, tension, event_count, pending = state[5:]
    offsets, indices, values, computed, scratch, mark, touched = near
    dt, two_mu, dilatancy, tolerance, sin_phi, cos_phi = constants[:6]
    cohesion_mean, drop_low, drop_high, drop_spread = constants[6:10]
    interval, resolve_interval = np.int64(constants[10]), np.int64(constants[11])
    strain, total_area, cos_b, sin_b = constants[12:16]
    event_substep, event_element, event_d_eps_p, event_tension = records[:4]
    start_substep, start_element, start_tension = records[4:7]
    rows, clock, probe_rows, probes, areas = records[7:]
    last_elements, last_d_eps_p, last_started, last_ended, last_sizes = last
    limit, substep, n_active = counters[0], counters[1], counters[2]
    below_yield = counters[3] != 0
    n_events, n_starts, n_rows, done = counters[4], counters[5], counters[6], 0
    n_el = cohesion.size
    three = values.shape[1] == 3
    merged = np.empty(n_el, np.int64)
    fields = np.empty(4)
    status = COUNT
    while done < limit:
        if (substep + 1) % resolve_interval == 0:
            status = BEFORE
            break
        if (
            n_events + n_active > event_element.size
            or n_starts + n_el > start_element.size
            or n_rows >= rows.shape[0]
        ):
            status = BEFORE
            break
        missing = False
        for i in range(n_active):
            if not computed[listed[i]]:
                missing = True
        if missing:
            status = BEFORE
            break
        elements = listed[:n_active].copy()
        increment, d_eps_p = compiled.plastic_increment(
            stress, elements, tau_final, dt, two_mu, dilatancy
        )
        compiled.add_increments(eigenstrain, plastic_strain, elements, increment, d_eps_p)
        substep += 1
        k = elements.size
        coefficients = np.empty((3 if three else 2, k))
        for i in range(k):  # NearFieldResponse.apply_in_place
            e = elements[i]
            pending[0, e] += increment[0, i]
            pending[1, e] += increment[1, i]
            pending[2, e] += increment[2, i]
            coefficients[0, i] = 0.5 * (increment[0, i] - increment[1, i])
            coefficients[1, i] = increment[2, i]
            if three:
                coefficients[2, i] = 0.5 * (increment[0, i] + increment[1, i])
        started = near_field_module._shift_near_numba(
            offsets,
            indices,
            values,
            elements,
            coefficients,
            stress,
            cohesion,
            active,
            sin_phi,
            cos_phi,
            scratch,
            mark,
            touched,
        )
        if not below_yield:
            started = compiled.yield_candidates(stress, cohesion, active, sin_phi, cos_phi)
        ended = compiled.ended_events(stress, elements, tau_final, tau_yield, tolerance)
        if ended.size:
            again = np.empty(ended.size, np.int64)
            n_again = 0
            for i in range(ended.size):
                cohesion[ended[i]] = rng.exponential(cohesion_mean)
            for i in range(ended.size):
                e = ended[i]
                active[e] = False
                event_count[e] += 1
                sigma = 0.5 * (stress[0, e] - stress[1, e])
                tau_m = np.sqrt(sigma * sigma + stress[2, e] * stress[2, e])
                pressure = -0.5 * (stress[0, e] + stress[1, e])
                if tau_m - (sin_phi * max(pressure, 0.0) + cos_phi * cohesion[e]) >= 0.0:
                    again[n_again] = e
                    n_again += 1
            n_active = _remove_sorted(listed, n_active, ended)
            if n_again:
                started = np.sort(np.concatenate((started, again[:n_again])))
        if substep % interval == 0 or (started.size == 0 and n_active == 0):
            last_elements[:k] = elements
            last_d_eps_p[:k] = d_eps_p
            last_started[: started.size] = started
            last_ended[: ended.size] = ended
            last_sizes[0], last_sizes[1], last_sizes[2] = k, started.size, ended.size
            done += 1
            status = FLUSH
            break
        for i in range(k):  # the event log, with the tension flags before the new starts
            event_substep[n_events + i] = substep
            event_element[n_events + i] = elements[i]
            event_d_eps_p[n_events + i] = d_eps_p[i]
            event_tension[n_events + i] = tension[elements[i]]
        n_events += k
        clock[0] = clock[0] + dt
        for i in range(started.size):  # dynamics.activate_in_place
            e = started[i]
            sigma = 0.5 * (stress[0, e] - stress[1, e])
            tau_m = np.sqrt(sigma * sigma + stress[2, e] * stress[2, e])
            pressure = -0.5 * (stress[0, e] + stress[1, e])
            if drop_spread == 0.0:
                delta = drop_low
            else:
                delta = rng.uniform(drop_low, drop_high)
            active[e] = True
            tau_yield[e] = tau_m
            tau_final[e] = (1.0 - delta) * tau_m
            tension[e] = pressure < 0.0
            start_substep[n_starts + i] = substep
            start_element[n_starts + i] = e
            start_tension[n_starts + i] = pressure < 0.0
        n_starts += started.size
        if started.size:
            n_active = _merge_sorted(listed, n_active, started, merged)
            listed[:n_active] = merged[:n_active]
        below_yield = True
        fields[0], fields[1], fields[2], fields[3] = substep, strain, clock[0], n_active
        _record_row(
            rows, probe_rows, n_rows, stress, areas, total_area, cos_b, sin_b, probes, fields
        )
        n_rows += 1
        done += 1
    counters[1], counters[2], counters[3] = substep, n_active, below_yield
    counters[4], counters[5], counters[6], counters[7] = n_events, n_starts, n_rows, done
    return status


class CompiledSubsteps:
    """The buffers of :func:`relax_batch` for one model's run, and :meth:`run`, which advances a
    working state and its recorder by a batch of sub-steps.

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
                material.stress_drop - spread if spread else material.stress_drop,
                material.stress_drop + spread,
                spread,
                near.interval,
                dynamics.resolve_interval,
                0.0,  # the strain, set by run
                model.total_area,
                float(np.cos(2 * beta)),
                float(np.sin(2 * beta)),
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
