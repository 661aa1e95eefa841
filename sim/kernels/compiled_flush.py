"""numba kernels of the coarse far field (:mod:`mcepm.sim.coarse_far_field`): its flush's spread
of fine increments onto the coarse mesh and read of the coarse stress back, fused with the stress
shift and yield test; the read at some fine elements only and an element's own field from the
packed coarse columns, which its build makes for every element. Their numpy twins
(:mod:`mcepm.sim.kernels.reference`) are the same products through scipy's sparse matrices; each
kernel here performs their IEEE-754 operations in the same order (scipy's ``csc_matvecs`` and
``csr_matvecs`` loops: ``y += a x`` per stored entry in storage order, from ``0.0``), so a flush
gives the same bits either way (tested). Kept in their own file, calling nothing of another file
(numba renews a function's disk cache when its own file changes, not when a file it calls into
does).
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def spread_increments(indptr, indices, data, elements, increments, n_coarse):
    """See :func:`mcepm.sim.kernels.reference.spread_increments`."""
    spread = np.zeros((n_coarse, 3))
    for a in range(elements.size):
        element = elements[a]
        x0, x1, x2 = increments[0, a], increments[1, a], increments[2, a]
        for p in range(indptr[element], indptr[element + 1]):
            i = indices[p]
            weight = data[p]
            spread[i, 0] += weight * x0
            spread[i, 1] += weight * x1
            spread[i, 2] += weight * x2
    count = 0
    for i in range(n_coarse):
        if spread[i, 0] != 0.0 or spread[i, 1] != 0.0 or spread[i, 2] != 0.0:
            count += 1
    touched = np.empty(count, np.int64)
    values = np.empty((3, count))
    count = 0
    for i in range(n_coarse):
        if spread[i, 0] != 0.0 or spread[i, 1] != 0.0 or spread[i, 2] != 0.0:
            touched[count] = i
            values[0, count], values[1, count], values[2, count] = (
                spread[i, 0],
                spread[i, 1],
                spread[i, 2],
            )
            count += 1
    return touched, values


@_jit
def read_shift(
    indptr,
    indices,
    data,
    coarse_stress,
    constant,
    subtract,
    stress,
    cohesion,
    active,
    sin_phi,
    cos_phi,
):
    """See :func:`mcepm.sim.kernels.reference.read_shift` (the read, the uniform term, the
    subtraction, the shift and the yield test in one pass over the fine elements)."""
    n_coarse = coarse_stress.shape[1]
    coarse = np.empty((n_coarse, 3))  # each coarse element's three components together
    for j in range(n_coarse):
        coarse[j, 0], coarse[j, 1], coarse[j, 2] = (
            coarse_stress[0, j],
            coarse_stress[1, j],
            coarse_stress[2, j],
        )
    c0, c1, c2 = constant[0], constant[1], constant[2]
    n_el = cohesion.size
    margin = np.empty(n_el)
    count = 0
    for t in range(n_el):
        a0, a1, a2 = 0.0, 0.0, 0.0
        for p in range(indptr[t], indptr[t + 1]):
            j = indices[p]
            weight = data[p]
            a0 += weight * coarse[j, 0]
            a1 += weight * coarse[j, 1]
            a2 += weight * coarse[j, 2]
        xx = stress[0, t] + ((a0 + c0) - subtract[0, t])
        yy = stress[1, t] + ((a1 + c1) - subtract[1, t])
        xy = stress[2, t] + ((a2 + c2) - subtract[2, t])
        stress[0, t], stress[1, t], stress[2, t] = xx, yy, xy
        sigma = 0.5 * (xx - yy)
        tau_m = np.sqrt(sigma * sigma + xy * xy)
        pressure = -0.5 * (xx + yy)
        margin[t] = tau_m - (sin_phi * max(pressure, 0.0) + cos_phi * cohesion[t])
        if margin[t] >= 0.0 and not active[t]:
            count += 1
    found = np.empty(count, np.int64)
    count = 0
    for t in range(n_el):
        if margin[t] >= 0.0 and not active[t]:
            found[count] = t
            count += 1
    return found


@_jit
def clear_near(offsets, indices, sources, out):
    """See :func:`mcepm.sim.kernels.reference.clear_near`."""
    for a in range(sources.size):
        source = sources[a]
        for p in range(offsets[source], offsets[source + 1]):
            j = indices[p]
            out[0, j], out[1, j], out[2, j] = 0.0, 0.0, 0.0


@_jit
def read_rows(indptr, indices, data, rows, values):
    """See :func:`mcepm.sim.kernels.reference.read_rows`."""
    components = values.shape[0]
    out = np.empty((components, rows.size))
    for i in range(rows.size):
        row = rows[i]
        for component in range(components):
            total = 0.0
            for p in range(indptr[row], indptr[row + 1]):
                total += data[p] * values[component, indices[p]]
            out[component, i] = total
    return out


@_jit
def own_field(
    spread_indptr,
    spread_indices,
    spread_data,
    element,
    offsets,
    indices,
    values,
    constants,
    read_indptr,
    read_indices,
    read_data,
    at,
    scratch,
):
    """See :func:`mcepm.sim.kernels.reference.own_field` (the read as :func:`read_rows`)."""
    components = values.shape[0]
    constant = np.zeros(components)
    for p in range(spread_indptr[element], spread_indptr[element + 1]):
        coarse = spread_indices[p]
        weight = spread_data[p]
        for q in range(offsets[coarse], offsets[coarse + 1]):
            j = indices[q]
            for component in range(components):
                scratch[component, j] += weight * values[component, q]
        for component in range(components):
            constant[component] += weight * constants[coarse, component]
    local = read_rows(read_indptr, read_indices, read_data, at, scratch)
    for p in range(spread_indptr[element], spread_indptr[element + 1]):
        coarse = spread_indices[p]
        for q in range(offsets[coarse], offsets[coarse + 1]):
            for component in range(components):
                scratch[component, indices[q]] = 0.0
    return local, constant
