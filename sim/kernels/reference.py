"""numpy reference implementations of the kernels of :mod:`mcepm.sim.kernels`.

These are the model's arithmetic as written for numpy (one array pass per operation); the numba
kernels of :mod:`mcepm.sim.kernels.compiled` perform the same IEEE-754 operations in the same order.
Shapes: ``n_el`` elements, ``m = 3 n_el`` component-major Voigt entries, ``k`` selected elements.
"""

from __future__ import annotations

import numpy as np

from mcepm.sim.next_yield import strain_to_next_yield_general as strain_to_next_yield_general


def sum_columns(slab, slots, coefficients, out):
    """float32 ``out (m,) = sum_i sum_mode coefficients[mode, i] slab[slots[i], mode]``, summed in
    the order ``(i, mode)``; slab ``(s, n_modes, m)``, slots ``(k,)``, coefficients
    ``(n_modes, k)``."""
    out[:] = 0.0
    scratch = np.empty_like(out)
    for index, slot in enumerate(slots):
        for mode in range(coefficients.shape[0]):
            np.multiply(slab[slot, mode], coefficients[mode, index], out=scratch)
            out += scratch
    return out


def invariants(stress):
    """``(p, sigma, sigma_xy, tau_m)`` of Voigt stresses ``(3, n)``, each ``(n,)``."""
    s_xx, s_yy, s_xy = stress
    sigma = 0.5 * (s_xx - s_yy)
    return -0.5 * (s_xx + s_yy), sigma, s_xy, np.sqrt(sigma * sigma + s_xy * s_xy)


def strength(pressure, cohesion, sin_phi, cos_phi):
    """Mohr-Coulomb strength with the tension rule, ``sin_phi max(p, 0) + cos_phi c``."""
    return sin_phi * np.maximum(pressure, 0.0) + cos_phi * cohesion


def yield_candidates(stress, cohesion, active, sin_phi, cos_phi):
    """Sorted elements ``(j,)`` not ``active`` with ``tau_m - S >= 0`` at ``stress (3, n_el)``."""
    pressure, _, _, tau_m = invariants(stress)
    margin = tau_m - strength(pressure, cohesion, sin_phi, cos_phi)
    return np.flatnonzero(~active & (margin >= 0.0))


def shift_stress(stress, change, cohesion, active, sin_phi, cos_phi):
    """``stress += change`` in place (float32 to float64 is exact), then
    :func:`yield_candidates`."""
    stress += change
    return yield_candidates(stress, cohesion, active, sin_phi, cos_phi)


def plastic_increment(stress, elements, tau_final, dt, two_mu, dilatancy):
    """Voigt eigenstrain increments ``(3, k)`` and ``d eps_p (k,)`` of ``elements (k,)`` along their
    current deviatoric stress, ``d eps_p = max(tau_m - tau_final, 0) dt / (2 mu)``."""
    _, sigma, sigma_xy, tau_m = invariants(stress[:, elements])
    gap = np.maximum(tau_m - tau_final[elements], 0.0)
    d_eps_p = gap * dt / two_mu
    safe_tau = np.where(tau_m > 0.0, tau_m, 1.0)
    cos_2w, sin_2w = sigma / safe_tau, sigma_xy / safe_tau
    half_volumetric = dilatancy * d_eps_p  # eps_v / 2 = d |d eps_p|
    increment = np.stack(
        [
            d_eps_p * cos_2w + half_volumetric,
            -d_eps_p * cos_2w + half_volumetric,
            2.0 * d_eps_p * sin_2w,
        ]
    )
    return increment, d_eps_p


def ended_events(stress, elements, tau_final, tau_yield, tolerance):
    """The ``elements (k,)`` whose ``tau_m <= tau_final + tolerance (tau_yield - tau_final)``."""
    _, _, _, tau_m = invariants(stress[:, elements])
    final = tau_final[elements]
    return elements[tau_m <= final + tolerance * (tau_yield[elements] - final)]


def strain_to_next_yield(stress, cohesion, active, d_sigma, d_sigma_xy, sin_phi, cos_phi):
    """Smallest ``x >= 0`` with ``|tau(eps + x)| = S`` over elastic elements, and that element
    (first of equal minima); ``(inf, first element)`` if every element is active."""
    pressure, sigma, sigma_xy, tau_m = invariants(stress)
    a = d_sigma * d_sigma + d_sigma_xy * d_sigma_xy
    b = sigma * d_sigma + sigma_xy * d_sigma_xy
    c = tau_m * tau_m - strength(pressure, cohesion, sin_phi, cos_phi) ** 2
    increment = np.where(c < 0.0, -c / (b + np.sqrt(np.maximum(b * b - a * c, 0.0))), 0.0)
    increment = np.where(active, np.inf, increment)
    element = int(np.argmin(increment))
    return float(increment[element]), element


def column_stress(stress_matrix, u, element, mode_stress, out):
    """Response column ``out`` float32 ``(n_modes, m)`` of ``element``: ``S u[:, mode]`` (float64,
    stress matrix ``S`` CSR ``(m, n_dofs)``, fluctuations ``u (n_dofs, n_modes)``) less the
    eigenstress ``mode_stress[:, mode]`` on the element's own rows, rounded to float32."""
    n_el = out.shape[1] // 3
    for mode in range(u.shape[1]):
        response = stress_matrix @ np.ascontiguousarray(u[:, mode])
        response[element::n_el] -= mode_stress[:, mode]  # rows c n_el + element
        out[mode] = response
    return out


def near_column_values(stress_matrix, u, element, mode_stress, near, values):
    """The entries of :func:`column_stress`'s column at the elements ``near`` ``(k,)`` only, in
    the near-field layout ``values`` float32 ``(k, n_modes, 3)`` (``values[p, mode, c]`` = row
    ``c n_el + near[p]``): the same row sums (CSR rows keep their entries' order when sliced) less
    the eigenstress on the element's own rows, rounded to float32."""
    n_el = stress_matrix.shape[0] // 3
    rows = (np.arange(3)[:, None] * n_el + np.asarray(near)[None, :]).ravel()  # (3k,) c-major
    sub = stress_matrix[rows]
    own = np.flatnonzero(np.asarray(near) == element)
    for mode in range(u.shape[1]):
        response = (sub @ np.ascontiguousarray(u[:, mode])).reshape(3, -1)
        response[:, own] -= mode_stress[:, mode][:, None]
        values[:, mode, :] = response.T
    return values


def add_increments(eigenstrain, plastic_strain, elements, increment, d_eps_p):
    """``eigenstrain[:, elements] += increment (3, k)`` and ``plastic_strain[elements] += d_eps_p``
    in place (``elements`` distinct)."""
    eigenstrain[:, elements] += increment
    plastic_strain[elements] += d_eps_p


def area_weighted_trace(stress, eigenstrain, areas, two_k):
    """``sum_e areas[e] tr(eps_e)`` in element order (a float), with the total strain trace
    ``tr(eps_e) = (sigma_xx + sigma_yy) / two_k + eps_xx + eps_yy`` (``two_k = 2 K``:
    ``tr(C^-1 sigma) = tr(sigma) / 2K`` in 2D) of Voigt ``stress`` and ``eigenstrain`` ``(3, n_el)``
    and ``areas (n_el,)``. Summed one element after the other (``cumsum``), not by BLAS: a threaded
    ``ddot`` rounds differently with its number of threads."""
    trace = (stress[0] + stress[1]) / two_k + eigenstrain[0] + eigenstrain[1]
    return float(np.cumsum(trace * areas)[-1]) if trace.size else 0.0


def spread_increments(indptr, indices, data, elements, increments, n_coarse):
    """The coarse elements ``(j,)`` (sorted) with a nonzero spread, and their Voigt eigenstrains
    ``(3, j)``, of fine ``increments`` ``(3, k)`` on ``elements`` ``(k,)``: the columns
    ``elements`` of the CSC spreading matrix ``(n_coarse, n_el)`` (``indptr``, ``indices``,
    ``data``) times the increments (:mod:`mcepm.sim.coarse_far_field`)."""
    from scipy import sparse

    matrix = sparse.csc_matrix((data, indices, indptr), shape=(n_coarse, indptr.size - 1))
    coarse = (matrix[:, elements] @ np.asarray(increments, dtype=float).T).T  # (3, n_coarse)
    touched = np.flatnonzero(np.any(coarse != 0.0, axis=0))
    return touched, coarse[:, touched]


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
    """``stress += (R coarse_stress + constant) - subtract`` in place, and the candidates of
    :func:`shift_stress`: ``R`` the CSR reading matrix ``(n_el, n_coarse)`` (``indptr``,
    ``indices``, ``data``), coarse element stresses ``(3, n_coarse)``, the uniform term
    ``constant`` ``(3,)``, ``subtract`` ``(3, n_el)`` (:mod:`mcepm.sim.coarse_far_field`)."""
    from scipy import sparse

    matrix = sparse.csr_matrix(
        (data, indices, indptr), shape=(cohesion.size, coarse_stress.shape[1])
    )
    far = ((matrix @ coarse_stress.T).T + constant[:, None]) - subtract
    return shift_stress(stress, far, cohesion, active, sin_phi, cos_phi)


def clear_near(offsets, indices, sources, out):
    """``out[:, j] = 0.0`` ``(3, n_el)`` at every near element ``j`` of ``sources`` ``(k,)`` (CSR
    near lists ``offsets``, ``indices``), in place."""
    for source in sources.tolist():
        out[:, indices[offsets[source] : offsets[source + 1]]] = 0.0


def read_rows(indptr, indices, data, rows, values):
    """``(R[rows] @ values.T).T`` ``(c, m)``: the rows ``rows`` ``(m,)`` of the CSR matrix ``R``
    (``indptr``, ``indices``, ``data``) applied to each of ``values`` ``(c, n_columns)``."""
    from scipy import sparse

    matrix = sparse.csr_matrix((data, indices, indptr), shape=(indptr.size - 1, values.shape[1]))
    return (matrix[np.asarray(rows, dtype=np.int64)] @ values.T).T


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
    """One fine ``element``'s coarse field read at the fine elements ``at`` ``(m,)``, ``(c, m)``,
    and its uniform term ``(c,)`` (``c = 3 n_modes``): the coarse columns (CSR ``offsets``,
    ``indices``, ``values`` ``(c, total)``, uniform terms ``constants`` ``(n_coarse, c)``) of the
    coarse elements in the element's column of the CSC spreading matrix, each times its weight,
    summed in order into ``scratch`` ``(c, n_coarse)`` (zero on entry and on return), then read
    by the rows ``at`` of the CSR reading matrix (:func:`read_rows`)."""
    start, stop = spread_indptr[element], spread_indptr[element + 1]
    constant = np.zeros(values.shape[0])
    reached = []
    try:
        for coarse, weight in zip(
            spread_indices[start:stop].tolist(), spread_data[start:stop].tolist(), strict=True
        ):
            near = indices[offsets[coarse] : offsets[coarse + 1]]
            scratch[:, near] += weight * values[:, offsets[coarse] : offsets[coarse + 1]]
            constant += weight * constants[coarse]
            reached.append(near)
        local = read_rows(read_indptr, read_indices, read_data, at, scratch)
    finally:
        for near in reached:
            scratch[:, near] = 0.0
    return local, constant
