"""The per-element loops of the dynamics, compiled with numba when it is installed.

Every kernel has a numpy twin (:mod:`mcepm.sim.kernels.reference`, the reference arithmetic) and a
numba version (:mod:`mcepm.sim.kernels.compiled`) that performs the same IEEE-754 operations in the
same order (no reassociation, no fused multiply-add), so a run gives bit-identical results with
either (tested). numba only fuses the passes: one sweep over the elements instead of one numpy pass
per operation, and one read of each response column per sub-step instead of a multiply and an add
through a scratch array.

Kernels (``n_el`` elements, ``m = 3 n_el`` component-major Voigt entries, ``k`` selected elements):

* :func:`sum_columns` -- float32 ``sum_i sum_mode c[mode, i] column[slot_i, mode]``, ``(m,)``;
* :func:`column_stress` -- a response column ``(n_modes, m)`` from its fluctuations;
* :func:`shift_stress` -- ``stress += change`` ``(3, n_el)`` in place, returning the elastic
  elements at or above yield; :func:`yield_candidates` -- the latter for a given stress;
* :func:`plastic_increment` -- eigenstrain increments ``(3, k)`` and ``d eps_p (k,)``, and
  :func:`add_increments`, which adds them to the element fields;
* :func:`ended_events` -- the plastic elements whose relaxation reached its target;
* :func:`strain_to_next_yield` -- the elastic loading step to the next yield and its element;
  :func:`strain_to_next_yield_general` -- the same along a path that also changes the pressure
  (the biaxial sample; twin: :func:`mcepm.sim.next_yield.strain_to_next_yield_general`);
* :func:`area_weighted_trace` -- the area-weighted sum of the total strain's trace (the biaxial
  record's eps_v), summed in element order;
* :func:`spread_increments`, :func:`read_shift` and :func:`clear_near` -- the coarse far field's
  flush (:mod:`mcepm.sim.coarse_far_field`): fine increments spread onto the coarse mesh, and the
  coarse stress read back, its sources' own part taken off, shifted and yield-tested in one pass;
  :func:`read_rows` -- the coarse stress read at some fine elements only; :func:`own_field` -- a
  fine element's own coarse field from the coarse mesh's columns.

``select("numpy")`` switches to the twins (``MCEPM_KERNELS=numpy`` at import does the same); the
default is ``"numba"`` when numba can be imported.
"""

from __future__ import annotations

import os

import numpy as np

from mcepm.sim.kernels import reference

try:
    from mcepm.sim.kernels import compiled
except ImportError:  # numba is optional: the numpy twins give the same results
    compiled = None

IMPLEMENTATIONS = ("numba", "numpy")
_NAMES = (
    "sum_columns",
    "shift_stress",
    "yield_candidates",
    "plastic_increment",
    "add_increments",
    "ended_events",
    "strain_to_next_yield",
    "strain_to_next_yield_general",
    "area_weighted_trace",
    "spread_increments",
    "read_shift",
    "clear_near",
    "read_rows",
    "own_field",
)
_active = {}
implementation = "numpy"


def select(name: str) -> None:
    """Use the ``"numba"`` kernels or their ``"numpy"`` twins (ImportError if numba is missing)."""
    global implementation
    if name not in IMPLEMENTATIONS:
        raise ValueError(f"kernel implementation must be one of {IMPLEMENTATIONS}, got {name!r}")
    if name == "numba" and compiled is None:
        raise ImportError("the numba kernels need the numba package (pip install numba)")
    module = compiled if name == "numba" else reference
    _active.update({kernel: getattr(module, kernel) for kernel in _NAMES})
    implementation = name


def _from_environment() -> str:
    """``$MCEPM_KERNELS`` (``numba`` or ``numpy``); unset: numba when it can be imported."""
    requested = os.environ.get("MCEPM_KERNELS", "").strip()
    if requested and requested not in IMPLEMENTATIONS:
        raise ValueError(
            f"MCEPM_KERNELS must be one of {IMPLEMENTATIONS} (or unset), got {requested!r}"
        )
    return requested or ("numba" if compiled is not None else "numpy")


select(_from_environment())


def sum_columns(slab, slots, coefficients, out):
    """``out[:] = sum_i sum_mode coefficients[mode, i] * slab[slots[i], mode]`` in float32, summed
    in the order ``(i, mode)``. slab ``(s, n_modes, m)``, slots ``(k,)`` int64, coefficients
    ``(n_modes, k)`` and out ``(m,)`` float32; returns ``out``."""
    return _active["sum_columns"](slab, slots, coefficients, out)


def row_stride(matrix) -> int:
    """The number of stored entries of every row of a CSR ``matrix``, or 0 if rows differ (the
    argument ``stride`` of :func:`column_stress`)."""
    counts = np.diff(matrix.indptr)
    return int(counts[0]) if counts.size and np.all(counts == counts[0]) else 0


def column_stress(stress_matrix, stride, u, element, mode_stress, out):
    """Response column ``out`` float32 ``(n_modes, m)`` of ``element`` from the fluctuations
    ``u (n_dofs, n_modes)`` of its unit eigenstrain modes (``n_modes`` 2 or 3): ``S u`` (stress
    matrix ``S``, CSR ``(m, n_dofs)``, ``stride = row_stride(S)``) less ``mode_stress
    (3, n_modes)`` on the element's own rows; returns ``out``."""
    if implementation == "numba" and stride == compiled.ROW_STRIDE and u.shape[1] in (2, 3):
        return compiled.column_stress(
            stress_matrix.indices, stress_matrix.data, u, element, mode_stress, out
        )
    return reference.column_stress(stress_matrix, u, element, mode_stress, out)


def near_column_values(stress_matrix, stride, u, element, mode_stress, near, values):
    """:func:`column_stress`'s column of ``element`` at the elements ``near`` ``(k,)`` only, into
    ``values`` float32 ``(k, n_modes, 3)`` (the near-field layout of :mod:`mcepm.sim.near_field`);
    the same bits as those entries of the full column, in either implementation."""
    if implementation == "numba" and stride == compiled.ROW_STRIDE and u.shape[1] in (2, 3):
        return compiled.near_column_values(
            stress_matrix.indices,
            stress_matrix.data,
            u,
            element,
            mode_stress,
            stress_matrix.shape[0] // 3,
            np.asarray(near, dtype=np.int64),
            values,
        )
    if implementation == "numba" and u.shape[1] in (2, 3):
        return compiled.near_column_values_rows(
            stress_matrix.indptr,
            stress_matrix.indices,
            stress_matrix.data,
            u,
            element,
            mode_stress,
            stress_matrix.shape[0] // 3,
            np.asarray(near, dtype=np.int64),
            values,
        )
    return reference.near_column_values(stress_matrix, u, element, mode_stress, near, values)


def shift_stress(stress, change, cohesion, active, sin_phi, cos_phi):
    """Add ``change`` (float32 or float64 ``(3, n_el)``) to ``stress`` (float64 ``(3, n_el)``, in
    place) and return the sorted elements ``(j,)`` not in ``active`` whose yield function
    ``tau_m - (sin_phi max(p, 0) + cos_phi c)`` is ``>= 0`` at the new stress."""
    return _active["shift_stress"](stress, change, cohesion, active, sin_phi, cos_phi)


def yield_candidates(stress, cohesion, active, sin_phi, cos_phi):
    """The candidates of :func:`shift_stress` for the stress ``(3, n_el)`` itself (no change)."""
    return _active["yield_candidates"](stress, cohesion, active, sin_phi, cos_phi)


def plastic_increment(stress, elements, tau_final, dt, two_mu, dilatancy):
    """Voigt eigenstrain increments ``(3, k)`` and ``d eps_p (k,)`` of ``elements`` ``(k,)``: stress
    ``(3, n_el)``, tau_final ``(n_el,)``; ``d eps_p = max(tau_m - tau_final, 0) dt / two_mu``."""
    return _active["plastic_increment"](stress, elements, tau_final, dt, two_mu, dilatancy)


def add_increments(eigenstrain, plastic_strain, elements, increment, d_eps_p):
    """``eigenstrain[:, elements] += increment`` ``(3, k)`` and ``plastic_strain[elements] +=
    d_eps_p`` ``(k,)``, in place (``elements`` distinct)."""
    _active["add_increments"](eigenstrain, plastic_strain, elements, increment, d_eps_p)


def ended_events(stress, elements, tau_final, tau_yield, tolerance):
    """The sorted ``elements`` ``(k,)`` (subset) whose ``tau_m`` has reached
    ``tau_final + tolerance (tau_yield - tau_final)``; tau arrays ``(n_el,)``."""
    return _active["ended_events"](stress, elements, tau_final, tau_yield, tolerance)


def strain_to_next_yield(stress, cohesion, active, d_sigma, d_sigma_xy, sin_phi, cos_phi):
    """``(x, element)``: the smallest strain step ``x >= 0`` that brings an element not in
    ``active`` to yield, for the stress rates ``d_sigma, d_sigma_xy`` per unit strain."""
    return _active["strain_to_next_yield"](
        stress, cohesion, active, d_sigma, d_sigma_xy, sin_phi, cos_phi
    )


def strain_to_next_yield_general(stress, cohesion, active, rate, sin_phi, cos_phi):
    """``(x, element)`` of :func:`strain_to_next_yield` along Voigt stress rates ``rate``
    ``(3, n_el)`` or ``(3, 1)`` per unit strain that may change the pressure (the strength moves
    with it: :mod:`mcepm.sim.next_yield`)."""
    x, element = _active["strain_to_next_yield_general"](
        stress, cohesion, active, rate, sin_phi, cos_phi
    )
    return float(x), int(element)


def area_weighted_trace(stress, eigenstrain, areas, two_k):
    """``sum_e areas[e] ((sigma_xx + sigma_yy) / two_k + eps_xx + eps_yy)_e``, a float, summed in
    element order (both implementations; no BLAS, whose threaded sums depend on the thread count)
    for Voigt ``stress`` and ``eigenstrain`` ``(3, n_el)`` float64, ``areas (n_el,)``, ``two_k = 2
    K``."""
    return float(_active["area_weighted_trace"](stress, eigenstrain, areas, two_k))


def spread_increments(indptr, indices, data, elements, increments, n_coarse):
    """``(touched, values)``: the coarse elements ``(j,)`` (sorted) with a nonzero spread of fine
    Voigt ``increments`` ``(3, k)`` on ``elements`` ``(k,)``, and their eigenstrains ``(3, j)``;
    ``indptr``, ``indices``, ``data``: the CSC spreading matrix ``(n_coarse, n_el)``."""
    return _active["spread_increments"](indptr, indices, data, elements, increments, n_coarse)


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
    """Add ``(R coarse_stress + constant) - subtract`` to ``stress`` (float64 ``(3, n_el)``, in
    place) and return the candidates of :func:`shift_stress`: ``R`` the CSR reading matrix
    ``(n_el, n_coarse)`` (``indptr``, ``indices``, ``data``), ``coarse_stress`` ``(3,
    n_coarse)``, ``constant`` ``(3,)``, ``subtract`` float64 ``(3, n_el)``."""
    return _active["read_shift"](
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
    )


def clear_near(offsets, indices, sources, out):
    """Zero ``out`` ``(3, n_el)`` at every element of the near lists (CSR ``offsets``,
    ``indices``) of ``sources`` ``(k,)``, in place."""
    _active["clear_near"](offsets, indices, sources, out)


def read_rows(indptr, indices, data, rows, values):
    """``(R[rows] @ values.T).T`` float64 ``(c, m)``: the rows ``rows`` ``(m,)`` of the CSR matrix
    ``R`` (``indptr``, ``indices``, ``data``) applied to each of ``values`` ``(c, n_columns)``,
    each row's sum in its stored order from ``0.0``."""
    return _active["read_rows"](
        indptr, indices, data, np.asarray(rows, dtype=np.int64), np.ascontiguousarray(values)
    )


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
    """``(local (c, m), constant (c,))``: fine ``element``'s coarse field at the fine elements
    ``at`` and its uniform term, ``c = 3 n_modes`` (:mod:`mcepm.sim.coarse_far_field`'s column
    table; ``scratch`` ``(c, n_coarse)`` zero on entry and on return)."""
    return _active["own_field"](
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
    )
