"""numba kernels of one relaxation sub-step, and :func:`relax_batch`, which runs many sub-steps of
the near-field backends in one call (driven by :mod:`mcepm.sim.compiled_substeps`; see there).

The kernels that :func:`relax_batch` calls are in this file with it: numba renews a function's
disk cache when the function's own file changes, not when a file it calls into does, so a kernel
kept elsewhere could be changed under a stale cached :func:`relax_batch`.
:mod:`mcepm.sim.kernels.compiled` re-exports the kernels that have numpy twins in
:mod:`mcepm.sim.kernels.reference`; each performs its twin's IEEE-754 operations in the same order
(no ``fastmath``).
"""

from __future__ import annotations

import numba
import numpy as np

#: As in :mod:`mcepm.sim.kernels.compiled`: cached, GIL released, divisions by zero give inf/nan.
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")

#: ``status`` of :func:`relax_batch`: it ran the sub-steps it was given.
COUNT = 0
#: It stopped before a sub-step that Python must make whole (re-solve, missing near field, full
#: record buffers).
BEFORE = 1
#: It stopped inside a sub-step at its flush; ``last`` holds that sub-step's elements,
#: increments, starts and ends for :func:`mcepm.sim.dynamics.finish_substep`.
FLUSH = 2


@_jit
def _margins(stress, cohesion, sin_phi, cos_phi, margin):
    s_xx, s_yy, s_xy = stress[0], stress[1], stress[2]
    for e in range(margin.size):
        sigma = 0.5 * (s_xx[e] - s_yy[e])
        tau_m = np.sqrt(sigma * sigma + s_xy[e] * s_xy[e])
        pressure = -0.5 * (s_xx[e] + s_yy[e])
        margin[e] = tau_m - (sin_phi * max(pressure, 0.0) + cos_phi * cohesion[e])
    return margin


@_jit
def _candidates(margin, active):
    count = 0
    for e in range(margin.size):
        if margin[e] >= 0.0 and not active[e]:
            count += 1
    found = np.empty(count, np.int64)
    count = 0
    for e in range(margin.size):
        if margin[e] >= 0.0 and not active[e]:
            found[count] = e
            count += 1
    return found


@_jit
def yield_candidates(stress, cohesion, active, sin_phi, cos_phi):
    """See :func:`mcepm.sim.kernels.reference.yield_candidates`."""
    margin = _margins(stress, cohesion, sin_phi, cos_phi, np.empty(cohesion.size))
    return _candidates(margin, active)


@_jit
def shift_stress(stress, change, cohesion, active, sin_phi, cos_phi):
    """See :func:`mcepm.sim.kernels.reference.shift_stress` (the shift and yield test in one
    pass)."""
    s_xx, s_yy, s_xy = stress[0], stress[1], stress[2]
    c_xx, c_yy, c_xy = change[0], change[1], change[2]
    margin = np.empty(cohesion.size)
    for e in range(margin.size):
        xx = s_xx[e] + np.float64(c_xx[e])
        yy = s_yy[e] + np.float64(c_yy[e])
        xy = s_xy[e] + np.float64(c_xy[e])
        s_xx[e], s_yy[e], s_xy[e] = xx, yy, xy
        sigma = 0.5 * (xx - yy)
        tau_m = np.sqrt(sigma * sigma + xy * xy)
        pressure = -0.5 * (xx + yy)
        margin[e] = tau_m - (sin_phi * max(pressure, 0.0) + cos_phi * cohesion[e])
    return _candidates(margin, active)


@_jit
def plastic_increment(stress, elements, tau_final, dt, two_mu, dilatancy):
    """See :func:`mcepm.sim.kernels.reference.plastic_increment`."""
    k = elements.size
    increment = np.empty((3, k))
    d_eps_p = np.empty(k)
    for i in range(k):
        e = elements[i]
        s_xx, s_yy, s_xy = stress[0, e], stress[1, e], stress[2, e]
        sigma = 0.5 * (s_xx - s_yy)
        tau_m = np.sqrt(sigma * sigma + s_xy * s_xy)
        gap = max(tau_m - tau_final[e], 0.0)
        d = gap * dt / two_mu
        safe_tau = tau_m if tau_m > 0.0 else 1.0
        cos_2w, sin_2w = sigma / safe_tau, s_xy / safe_tau
        half_volumetric = dilatancy * d
        increment[0, i] = d * cos_2w + half_volumetric
        increment[1, i] = -d * cos_2w + half_volumetric
        increment[2, i] = 2.0 * d * sin_2w
        d_eps_p[i] = d
    return increment, d_eps_p


@_jit
def ended_events(stress, elements, tau_final, tau_yield, tolerance):
    """See :func:`mcepm.sim.kernels.reference.ended_events`."""
    ended = np.empty(elements.size, np.int64)
    count = 0
    for i in range(elements.size):
        e = elements[i]
        sigma = 0.5 * (stress[0, e] - stress[1, e])
        tau_m = np.sqrt(sigma * sigma + stress[2, e] * stress[2, e])
        final = tau_final[e]
        if tau_m <= final + tolerance * (tau_yield[e] - final):
            ended[count] = e
            count += 1
    return ended[:count].copy()


@_jit
def add_increments(eigenstrain, plastic_strain, elements, increment, d_eps_p):
    """See :func:`mcepm.sim.kernels.reference.add_increments`."""
    for i in range(elements.size):
        e = elements[i]
        eigenstrain[0, e] += increment[0, i]
        eigenstrain[1, e] += increment[1, i]
        eigenstrain[2, e] += increment[2, i]
        plastic_strain[e] += d_eps_p[i]


@_jit
def area_weighted_trace(stress, eigenstrain, areas, two_k):
    """See :func:`mcepm.sim.kernels.reference.area_weighted_trace` (one pass where the former
    arithmetic made five numpy passes and a BLAS ``ddot``)."""
    total = 0.0
    for i in range(stress.shape[1]):
        trace = (stress[0, i] + stress[1, i]) / two_k + eigenstrain[0, i] + eigenstrain[1, i]
        total += trace * areas[i]
    return total


@_jit
def shift_near(
    offsets,
    indices,
    values,
    sources,
    coefficients,
    stress,
    cohesion,
    active,
    sin_phi,
    cos_phi,
    scratch,
    mark,
    touched,
):
    """See :func:`mcepm.sim.near_field.shift_near` (the numpy twin:
    ``mcepm.sim.near_field._shift_near_numpy``)."""
    three = values.shape[1] == 3  # 2 or 3 modes (the caller checks)
    count = 0
    for a in range(sources.size):  # _scatter_near_numba into scratch, noting each new element
        source = sources[a]
        # the coefficients in registers (reloaded after every store otherwise: 1.7x slower)
        c0, c1 = coefficients[0, a], coefficients[1, a]
        c2 = coefficients[2, a] if three else 0.0
        for p in range(offsets[source], offsets[source + 1]):
            j = indices[p]
            if not mark[j]:
                mark[j] = True
                touched[count] = j
                count += 1
            for component in range(3):
                acc = 0.0 + c0 * np.float64(values[p, 0, component])
                acc = acc + c1 * np.float64(values[p, 1, component])
                if three:
                    acc = acc + c2 * np.float64(values[p, 2, component])
                scratch[component, j] += acc
    started = np.empty(count, np.int64)
    found = 0
    for t in range(count):  # the arithmetic of mcepm.sim.kernels.compiled.shift_stress
        e = touched[t]
        xx = stress[0, e] + scratch[0, e]
        yy = stress[1, e] + scratch[1, e]
        xy = stress[2, e] + scratch[2, e]
        stress[0, e], stress[1, e], stress[2, e] = xx, yy, xy
        scratch[0, e], scratch[1, e], scratch[2, e] = 0.0, 0.0, 0.0
        mark[e] = False
        if not active[e]:
            sigma = 0.5 * (xx - yy)
            tau_m = np.sqrt(sigma * sigma + xy * xy)
            pressure = -0.5 * (xx + yy)
            if tau_m - (sin_phi * max(pressure, 0.0) + cos_phi * cohesion[e]) >= 0.0:
                started[found] = e
                found += 1
    return np.sort(started[:found])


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
    strain, time, n_active) and its probes' stresses; returns the area mean ``(3,)``."""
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
    return mean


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
    total_area, cos_b, sin_b, biaxial, 2 K, p / K)`` as float64 ``(19,)`` (``biaxial`` 1.0 for
    the biaxial sample's records, else 0.0). ``counters`` int64: in ``[limit, substep,
    n_active, below_yield, n_events, n_starts, n_rows, done]``, out the same updated; time is
    ``records[8][0]``. ``listed`` int64 ``(n_el,)``: the sorted plastic elements (first
    ``n_active``). ``records``: ``(event_substep, event_element, event_d_eps_p, event_tension,
    start_substep, start_element, start_tension, rows (R, 7), clock (1,), probe_rows (R, 3, P),
    probes (P,), areas (n_el,), biaxial_rows (R, 3))``. ``last``: ``(elements, d_eps_p, started,
    ended)`` int64/float64 ``(n_el,)`` and sizes ``(4,)`` int64, filled when stopping at a flush."""
    stress, eigenstrain, plastic_strain, cohesion, active = state[:5]
    tau_yield, tau_final, tension, event_count, pending = state[5:]
    offsets, indices, values, computed, scratch, mark, touched = near
    dt, two_mu, dilatancy, tolerance, sin_phi, cos_phi = constants[:6]
    cohesion_mean, drop_low, drop_high, drop_spread = constants[6:10]
    interval, resolve_interval = np.int64(constants[10]), np.int64(constants[11])
    strain, total_area, cos_b, sin_b = constants[12:16]
    biaxial, two_k, pressure_over_k = constants[16] != 0.0, constants[17], constants[18]
    event_substep, event_element, event_d_eps_p, event_tension = records[:4]
    start_substep, start_element, start_tension = records[4:7]
    rows, clock, probe_rows, probes, areas, biaxial_rows = records[7:]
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
                break
        if missing:
            status = BEFORE
            break
        elements = listed[:n_active].copy()
        increment, d_eps_p = plastic_increment(stress, elements, tau_final, dt, two_mu, dilatancy)
        add_increments(eigenstrain, plastic_strain, elements, increment, d_eps_p)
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
        started = shift_near(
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
            started = yield_candidates(stress, cohesion, active, sin_phi, cos_phi)
        ended = ended_events(stress, elements, tau_final, tau_yield, tolerance)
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
        mean = _record_row(
            rows, probe_rows, n_rows, stress, areas, total_area, cos_b, sin_b, probes, fields
        )
        if biaxial:  # Model.biaxial_record: eps_v, sigma_1, sigma_3
            weighted = area_weighted_trace(stress, eigenstrain, areas, two_k)
            biaxial_rows[n_rows, 0] = weighted / total_area + pressure_over_k
            biaxial_rows[n_rows, 1] = -mean[1]
            biaxial_rows[n_rows, 2] = -mean[0]
        n_rows += 1
        done += 1
    counters[1], counters[2], counters[3] = substep, n_active, below_yield
    counters[4], counters[5], counters[6], counters[7] = n_events, n_starts, n_rows, done
    return status
