"""numba versions of the kernels of :mod:`mcepm.sim.kernels` (imported only when numba is).

Each function performs, per element, exactly the IEEE-754 operations of its twin in
:mod:`mcepm.sim.kernels.reference`, in the same order: compiled without ``fastmath`` (so no
reassociation and no fused multiply-add), loops written so that LLVM can still vectorise them.
Compiled code is cached on disk (``cache=True``). Shapes as in :mod:`mcepm.sim.kernels.reference`.
"""

from __future__ import annotations

import numba
import numpy as np

# The sub-step kernels live with the compiled sub-step that calls them (numba renews a function's
# disk cache when its own file changes, not when a file it calls into does); re-exported here.
from mcepm.sim.kernels.compiled_flush import clear_near as clear_near
from mcepm.sim.kernels.compiled_flush import own_field as own_field
from mcepm.sim.kernels.compiled_flush import read_rows as read_rows
from mcepm.sim.kernels.compiled_flush import read_shift as read_shift
from mcepm.sim.kernels.compiled_flush import spread_increments as spread_increments
from mcepm.sim.kernels.compiled_substep import add_increments as add_increments
from mcepm.sim.kernels.compiled_substep import area_weighted_trace as area_weighted_trace
from mcepm.sim.kernels.compiled_substep import ended_events as ended_events
from mcepm.sim.kernels.compiled_substep import plastic_increment as plastic_increment
from mcepm.sim.kernels.compiled_substep import shift_stress as shift_stress
from mcepm.sim.kernels.compiled_substep import yield_candidates as yield_candidates

#: Entries of the output summed together in :func:`sum_columns` (fits the L1 cache in float32).
BLOCK = 2048

#: ``error_model="numpy"``: a division by zero gives inf/nan as in the numpy twins (numba's default
#: "python" model raises ZeroDivisionError, e.g. for an element one float step below its strength
#: whose stress rate points away from yield: its next-yield strain is +inf).
_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def sum_columns(slab, slots, coefficients, out):
    """See :func:`mcepm.sim.kernels.reference.sum_columns` (one read of each column, blocked)."""
    out[:] = 0.0
    for start in range(0, out.size, BLOCK):
        block = out[start : start + BLOCK]
        for index in range(slots.size):
            for mode in range(coefficients.shape[0]):
                coefficient = coefficients[mode, index]
                column = slab[slots[index], mode, start : start + BLOCK]
                for j in range(block.size):
                    block[j] += coefficient * column[j]
    return out


@_jit
def strain_to_next_yield(stress, cohesion, active, d_sigma, d_sigma_xy, sin_phi, cos_phi):
    """See :func:`mcepm.sim.kernels.reference.strain_to_next_yield` (NaN, if any, wins like
    argmin)."""
    a = d_sigma * d_sigma + d_sigma_xy * d_sigma_xy
    best, element = np.inf, -1
    for e in range(cohesion.size):
        if active[e]:
            value = np.inf
        else:
            s_xx, s_yy, s_xy = stress[0, e], stress[1, e], stress[2, e]
            sigma = 0.5 * (s_xx - s_yy)
            tau_m = np.sqrt(sigma * sigma + s_xy * s_xy)
            pressure = -0.5 * (s_xx + s_yy)
            b = sigma * d_sigma + s_xy * d_sigma_xy
            s = sin_phi * max(pressure, 0.0) + cos_phi * cohesion[e]
            c = tau_m * tau_m - s * s
            if c < 0.0:
                value = -c / (b + np.sqrt(max(b * b - a * c, 0.0)))
            else:
                value = 0.0
        if value != value:
            return value, e
        if element < 0 or value < best:
            best, element = value, e
    return best, element


@_jit
def _first_root(a, b, c):
    """See :func:`mcepm.sim.next_yield._first_root`, for one element."""
    discriminant = b * b - a * c
    # np.maximum(x, 0.0) is x if x > 0 or x is NaN, else +0.0 (also for x = -0.0)
    root = np.sqrt(discriminant if (discriminant > 0.0 or discriminant != discriminant) else 0.0)
    denominator = b + root
    if discriminant >= 0.0 and denominator > 0.0:
        return -c / denominator
    return np.inf


@_jit
def _piece(sigma, sigma_xy, strength, d_sigma, d_sigma_xy, d_strength):
    """See :func:`mcepm.sim.next_yield._piece`, for one element."""
    a = d_sigma * d_sigma + d_sigma_xy * d_sigma_xy - d_strength * d_strength
    b = sigma * d_sigma + sigma_xy * d_sigma_xy - strength * d_strength
    c = sigma * sigma + sigma_xy * sigma_xy - strength * strength
    if c < 0.0:
        return _first_root(a, b, c)
    return 0.0


@_jit
def strain_to_next_yield_general(stress, cohesion, active, rate, sin_phi, cos_phi):
    """See :func:`mcepm.sim.next_yield.strain_to_next_yield_general` (its numpy arithmetic per
    element, in one pass; ``rate`` ``(3, n_el)`` or ``(3, 1)``; NaN, if any, wins like argmin).
    ``n_el >= 1`` (the numpy version's argmin refuses no element; this returns ``(inf, 0)``)."""
    uniform = rate.shape[1] == 1
    best, element = np.inf, -1
    for e in range(cohesion.size):
        j = 0 if uniform else e
        s_xx, s_yy, s_xy = stress[0, e], stress[1, e], stress[2, e]
        r_xx, r_yy, r_xy = rate[0, j], rate[1, j], rate[2, j]
        sigma, pressure = 0.5 * (s_xx - s_yy), -0.5 * (s_xx + s_yy)
        d_sigma, d_pressure = 0.5 * (r_xx - r_yy), -0.5 * (r_xx + r_yy)
        compressed = (pressure > 0.0) or ((pressure == 0.0) and (d_pressure >= 0.0))
        positive = pressure if (pressure > 0.0 or pressure != pressure) else 0.0  # np.maximum
        strength = sin_phi * positive + cos_phi * cohesion[e]
        d_strength = sin_phi * d_pressure if compressed else 0.0
        first = _piece(sigma, s_xy, strength, d_sigma, r_xy, d_strength)
        crossing = np.inf
        if compressed != (d_pressure > 0.0):
            crossing = -pressure / d_pressure
        if not ((crossing > 0.0) and (d_pressure != 0.0)):
            crossing = np.inf
        value = first
        if first > crossing:
            sigma_b, sigma_xy_b = sigma + crossing * d_sigma, s_xy + crossing * r_xy
            d_strength_b = 0.0 if compressed else sin_phi * d_pressure
            value = crossing + _piece(
                sigma_b, sigma_xy_b, cos_phi * cohesion[e], d_sigma, r_xy, d_strength_b
            )
        if active[e]:
            value = np.inf
        if value != value:
            return value, e
        if element < 0 or value < best:
            best, element = value, e
    return best, max(element, 0)


#: Stored entries per row of the P1 stress matrix (3 nodes x 2 dofs) that :func:`column_stress`
#: is specialised for.
ROW_STRIDE = 6


@_jit
def _column_rows(indices, data, u, first, stop, out):
    """``out[mode, row] = float32(sum_entries data u[dof, mode])`` for rows ``[first, stop)``."""
    n_modes = u.shape[1]
    for row in range(first, stop):
        t0, t1, t2 = 0.0, 0.0, 0.0
        for entry in range(ROW_STRIDE * row, ROW_STRIDE * row + ROW_STRIDE):
            a, dof = data[entry], indices[entry]
            t0 += a * u[dof, 0]
            t1 += a * u[dof, 1]
            if n_modes == 3:
                t2 += a * u[dof, 2]
        out[0, row], out[1, row] = np.float32(t0), np.float32(t1)
        if n_modes == 3:
            out[2, row] = np.float32(t2)


@_jit
def column_stress(indices, data, u, element, mode_stress, out):
    """See :func:`mcepm.sim.kernels.reference.column_stress`, for CSR rows of :data:`ROW_STRIDE`
    entries and 2 or 3 modes: all rows, then the element's own three rows again (the same sums)
    less the eigenstress."""
    n_el = out.shape[1] // 3
    _column_rows(indices, data, u, 0, out.shape[1], out)
    for component in range(3):
        row = component * n_el + element
        for mode in range(u.shape[1]):
            total = 0.0
            for entry in range(ROW_STRIDE * row, ROW_STRIDE * row + ROW_STRIDE):
                total += data[entry] * u[indices[entry], mode]
            out[mode, row] = np.float32(total - mode_stress[component, mode])
    return out


@_jit
def near_column_values(indices, data, u, element, mode_stress, n_el, near, values):
    """See :func:`mcepm.sim.kernels.reference.near_column_values`: the rows of :func:`column_stress`
    at the elements ``near`` only, each the same sum in the same order."""
    for p in range(near.size):
        j = near[p]
        for component in range(3):
            row = component * n_el + j
            for mode in range(u.shape[1]):
                total = 0.0
                for entry in range(ROW_STRIDE * row, ROW_STRIDE * row + ROW_STRIDE):
                    total += data[entry] * u[indices[entry], mode]
                if j == element:
                    total = total - mode_stress[component, mode]
                values[p, mode, component] = np.float32(total)
    return values


@_jit
def near_column_values_rows(indptr, indices, data, u, element, mode_stress, n_el, near, values):
    """:func:`near_column_values` for CSR rows of any length (``indptr``; the biaxial sample's
    boundary rows differ): each row's sum in its stored order from ``0.0``, as scipy's
    ``csr_matvec`` forms it."""
    for p in range(near.size):
        j = near[p]
        for component in range(3):
            row = component * n_el + j
            for mode in range(u.shape[1]):
                total = 0.0
                for entry in range(indptr[row], indptr[row + 1]):
                    total += data[entry] * u[indices[entry], mode]
                if j == element:
                    total = total - mode_stress[component, mode]
                values[p, mode, component] = np.float32(total)
    return values
