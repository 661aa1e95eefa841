"""Stress response to eigenstrain increments: a full solve, or cached per-element columns.

The stress change caused by eigenstrain increments ``d_eig`` (component-major Voigt ``(3, n_el)``)
is linear: ``d_sigma = C : (B K^-1 f(d_eig) - d_eig)``. Two ways to evaluate it give the same
result up to rounding (tested):

* :meth:`StressResponse.full` -- one back-substitution (~1 ms at n = 80) whatever the number of
  changed elements;
* :meth:`StressResponse.sparse` -- a sum over the changed elements of precomputed *response
  columns* (the stress change everywhere per unit eigenstrain mode of that element, one
  multi-right-hand-side solve each, computed on first use and kept in a bounded LRU
  :class:`~mcepm.sim.column_cache.ColumnStore`). For ``k`` changed elements this costs O(k n_el)
  instead of a solve. Columns are stored and summed in float32 (memory bandwidth is the cost;
  :func:`mcepm.sim.kernels.sum_columns` reads each once), so this path carries a relative rounding
  error ~1e-7 per increment; drivers bound its accumulation by periodic exact re-solves.

Modes of an element's eigenstrain: ``dev = [1, -1, 0]`` (axial shear ``e_xx = -e_yy``),
``shear = [0, 0, 1]`` (engineering shear ``2 e_xy``) and, when the model has dilatancy,
``vol = [1, 1, 0]``; their coefficients are ``((d_xx - d_yy)/2, d_gamma, (d_xx + d_yy)/2)``.
A column is computed the same way (same right-hand-side shape) whether it is new or recomputed after
eviction, so results never depend on the cache's history: this keeps runs bit-reproducible across
checkpoint/resume.
"""

from __future__ import annotations

import threading

import numpy as np
from scipy import sparse as sp_sparse

from mcepm.sim import kernels
from mcepm.sim.assembly import shape_function_gradients
from mcepm.sim.column_cache import ColumnStore
from mcepm.sim.elasticity import ElasticProblem

_DEVIATORIC_MODES = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
_ALL_MODES = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])


def mode_coefficients(delta_eig_elements, n_modes: int) -> np.ndarray:
    """Mode coefficients ``(n_modes, k)`` of Voigt eigenstrain increments ``(3, k)``
    ``[d_xx, d_yy, d_gamma]`` of ``k`` elements in the basis of the modes (the rows of
    ``_ALL_MODES``, the first two with ``n_modes = 2``): ``(d_xx - d_yy) / 2``, ``d_gamma`` and,
    with ``n_modes = 3``, ``(d_xx + d_yy) / 2``. With ``n_modes = 2`` (deviatoric only) a
    volumetric increment is a ValueError. The compiled sub-steps repeat this arithmetic inline."""
    d_xx, d_yy, d_gamma = delta_eig_elements
    coefficients = [0.5 * (d_xx - d_yy), d_gamma]
    if n_modes == 3:
        coefficients.append(0.5 * (d_xx + d_yy))
    elif np.any(d_xx + d_yy):
        raise ValueError("volumetric eigenstrain increment on a deviatoric-only StressResponse")
    return np.array(coefficients)


class StressResponse:
    """Stress response operator on one :class:`ElasticProblem`.

    Parameters
    ----------
    problem : ElasticProblem
    volumetric : bool
        Whether eigenstrain increments may have a trace (dilatancy); adds the third mode.
    cache_bytes : float
        Memory bound of the column cache (0 disables caching: columns are recomputed each use).
    block_rhs : int
        0 (the exact model): a column is one ``n_modes``-right-hand-side solve. ``> 0``: every
        column is computed in a solve of exactly ``block_rhs`` right-hand sides (zero-padded, or
        shared with other columns by :meth:`compute_columns`). cholespy's bits for a right-hand side
        depend on the block size but not on its position or on the other columns of the block
        (tested), so both ways give the same column; blocks of 8 cost ~1.6x less per right-hand
        side than the exact model's blocks of 2 (the near_field backend uses them).
    """

    def __init__(
        self, problem: ElasticProblem, *, volumetric: bool, cache_bytes: float, block_rhs: int = 0
    ):
        self.problem = problem
        self.block_rhs = int(block_rhs)
        self.modes = _ALL_MODES if volumetric else _DEVIATORIC_MODES
        n_el = problem.mesh.n_el
        self.column_bytes = self.modes.shape[0] * 3 * n_el * 4  # float32
        self.max_columns = int(cache_bytes // self.column_bytes)
        self._store = ColumnStore(min(self.max_columns, n_el), self.modes.shape[0], 3 * n_el, n_el)
        self.lock = threading.Lock()  # store look-ups and insertions (the prefetch thread's too)
        self._prefetcher = None
        self.column_solves = 0
        self.column_uses = 0  # columns read by sparse(): hit rate = 1 - column_solves / column_uses
        self._gradients = shape_function_gradients(problem.mesh)  # (n_el, 3 vertices, 2)
        self._mode_stress = problem.moduli.hooke(self.modes.T)  # (3, n_modes): C : mode
        # (C (x) I) B: fluctuation dofs -> component-major Voigt element stresses, one sparse
        # product.
        voigt = problem.moduli.voigt_matrix()
        self._stress_matrix = (
            sp_sparse.kron(sp_sparse.csr_matrix(voigt), sp_sparse.identity(n_el))
            @ problem.strain_matrix
        ).tocsr()
        self._row_stride = kernels.row_stride(self._stress_matrix)

    def _element_loads(self, elements, stresses):
        """Nodal loads ``(n_dofs, m)`` of element stresses ``(3, k, m)`` (``f = A_e B_e^T s_e``)."""
        problem = self.problem
        gradient = self._gradients[elements]  # (k, 3, 2)
        weighted = stresses * problem.areas[elements][None, :, None]  # (3, k, m)
        s_xx, s_yy, s_xy = (component[:, None, :] for component in weighted)  # (k, 1, m)
        g_x, g_y = gradient[..., :1], gradient[..., 1:]  # (k, 3, 1)
        nodes = problem.mesh.triangles[elements].ravel()  # (3k,)
        loads = np.zeros((problem.n_dofs, stresses.shape[2]))
        np.add.at(loads, 2 * nodes, (g_x * s_xx + g_y * s_xy).reshape(-1, stresses.shape[2]))
        np.add.at(loads, 2 * nodes + 1, (g_y * s_yy + g_x * s_xy).reshape(-1, stresses.shape[2]))
        return loads

    @property
    def store(self) -> ColumnStore:
        """The column cache (look it up or change it only under :attr:`lock`)."""
        return self._store

    def _solve(self, loads, factor=None):
        problem = self.problem
        factor = problem.factor if factor is None else factor
        displacements = np.zeros_like(loads)
        displacements[problem.free_dofs] = factor.solve(loads[problem.free_dofs])
        return displacements

    def full(self, elements, delta_eig_elements):
        """Stress change ``(3, n_el)`` of increments ``(3, k)`` on ``elements`` by one solve."""
        elements = np.asarray(elements, dtype=np.int64)
        eigen_stress = self.problem.moduli.hooke(np.asarray(delta_eig_elements, dtype=float))
        u = self._solve(self._element_loads(elements, eigen_stress[:, :, None]))[:, 0]
        stress = (self._stress_matrix @ u).reshape(3, -1)
        stress[:, elements] -= eigen_stress
        return stress

    def compute_column(self, element: int, out: np.ndarray, *, factor=None) -> np.ndarray:
        """Fill ``out`` float32 ``(n_modes, 3 n_el)`` with the response column of ``element`` (one
        ``n_modes``-right-hand-side solve; always this shape, so a recomputed column is identical).
        ``factor``: another factorisation of the same matrix (a prefetch thread's own; its solves
        are bit-identical), else the problem's. Counts in :attr:`column_solves` only without it."""
        if self.block_rhs:
            self.compute_columns([element], [out], factor=factor)
            return out
        loads = self._element_loads(np.array([element]), self._mode_stress[:, None, :])
        displacements = self._solve(loads, factor)  # (n_dofs, n_modes)
        kernels.column_stress(
            self._stress_matrix, self._row_stride, displacements, element, self._mode_stress, out
        )
        if factor is None:
            self.column_solves += 1
        return out

    def _block_displacements(self, elements, factor, caller: str) -> list[np.ndarray]:
        """Fluctuations ``(n_dofs, n_modes)`` of the unit eigenstrain modes of each of
        ``elements``, from one solve of :attr:`block_rhs` right-hand sides (unused ones zero)."""
        return self.group_displacements(
            [np.array([element]) for element in elements], factor, caller
        )

    def group_displacements(self, groups, factor=None, caller="group_displacements"):
        """Fluctuations ``(n_dofs, n_modes)`` of a unit eigenstrain of each mode on *all* the
        elements of each group together (``groups``: a list of int arrays ``(k_g,)``), from one
        solve of :attr:`block_rhs` right-hand sides (unused ones zero). A group of one element
        gives that element's column solve, with its bits (:mod:`mcepm.sim.probing` uses groups
        of many)."""
        n_modes = self.modes.shape[0]
        if not self.block_rhs or len(groups) * n_modes > self.block_rhs:
            raise ValueError(
                f"{caller} needs block_rhs >= {len(groups) * n_modes}, got {self.block_rhs}"
            )
        loads = np.zeros((self.problem.n_dofs, self.block_rhs))
        for index, group in enumerate(groups):
            group = np.asarray(group, dtype=np.int64)
            stresses = np.broadcast_to(self._mode_stress[:, None, :], (3, group.size, n_modes))
            loads[:, index * n_modes : (index + 1) * n_modes] = self._element_loads(group, stresses)
        displacements = self._solve(loads, factor)
        return [
            np.ascontiguousarray(displacements[:, index * n_modes : (index + 1) * n_modes])
            for index in range(len(groups))
        ]

    def compute_columns(self, elements, outs, *, factor=None) -> None:
        """Fill each float32 ``outs[i]`` ``(n_modes, 3 n_el)`` with the response column of
        ``elements[i]`` by one solve of :attr:`block_rhs` right-hand sides (``len(elements) <=
        block_rhs // n_modes``; unused ones are zero). ``factor`` as in :meth:`compute_column`;
        counts one column solve per element without it."""
        blocks = self._block_displacements(elements, factor, "compute_columns")
        for element, block, out in zip(elements, blocks, outs, strict=True):
            kernels.column_stress(
                self._stress_matrix, self._row_stride, block, int(element), self._mode_stress, out
            )
        if factor is None:
            self.column_solves += len(elements)

    def compute_near_columns(self, elements, near_lists, outs) -> None:
        """The response columns of ``elements`` at their near elements only: ``outs[i]`` float32
        ``(len(near_lists[i]), n_modes, 3)`` gets the entries of :meth:`compute_columns`' column
        of ``elements[i]`` at the elements ``near_lists[i]``, with the same bits (one solve of
        :attr:`block_rhs` right-hand sides; the stresses of the other elements are not formed)."""
        blocks = self._block_displacements(elements, None, "compute_near_columns")
        for element, block, near, out in zip(elements, blocks, near_lists, outs, strict=True):
            self.near_values(block, int(element), near, out)
        self.column_solves += len(elements)

    def near_values(self, displacements, element: int, near, out) -> np.ndarray:
        """``out`` float32 ``(len(near), n_modes, 3)``: the stresses at the elements ``near`` of
        the fluctuations ``displacements`` ``(n_dofs, n_modes)`` of unit eigenstrain modes, less the
        eigenstress on ``element``'s own rows (:func:`mcepm.sim.kernels.near_column_values`)."""
        return kernels.near_column_values(
            self._stress_matrix,
            self._row_stride,
            displacements,
            element,
            self._mode_stress,
            near,
            out,
        )

    # -- prefetching (mcepm.sim.prefetch) -------------------------------------------------------

    def start_prefetch(self) -> None:
        """Start computing the columns of the neighbours of new events in a background thread
        (:class:`~mcepm.sim.prefetch.ColumnPrefetcher`; built on first use: a second
        factorisation and the element adjacency). Nothing to do when every column is stored."""
        from mcepm.sim.linear_solver import FactorizedSPD
        from mcepm.sim.prefetch import ColumnPrefetcher, node_neighbours

        if self._store.capacity == 0 or len(self._store) >= self._store.capacity:
            return
        if self._prefetcher is None:
            problem = self.problem
            matrix = problem.stiffness[problem.free_dofs][:, problem.free_dofs].tocsr()
            factor = FactorizedSPD(matrix, backend=problem.factor.backend)
            neighbours = node_neighbours(problem.mesh.triangles, problem.mesh.nodes.shape[0])
            self._prefetcher = ColumnPrefetcher(self, factor, neighbours)
        self._prefetcher.start()

    def stop_prefetch(self) -> None:
        """Stop the prefetch thread (if any); the columns it stored stay."""
        if self._prefetcher is not None:
            self._prefetcher.stop()

    @property
    def column_prefetches(self) -> int:
        """Columns stored by the prefetch thread so far."""
        return 0 if self._prefetcher is None else self._prefetcher.computed

    @property
    def prefetching(self) -> bool:
        """Whether column prefetching was started on this operator (:meth:`start_prefetch`):
        its sub-steps then queue the neighbours of new events (:meth:`anticipate`)."""
        return self._prefetcher is not None

    def anticipate(self, elements: np.ndarray) -> None:
        """Elements ``(k,)`` just started events: queue their neighbours' columns (if
        prefetching)."""
        if self._prefetcher is not None:
            self._prefetcher.anticipate(elements)

    def _slot_of(self, element: int) -> int:
        """The slot of ``element``'s column (marked used), computing and storing it if missing;
        waits for the prefetch thread if it is computing that very column."""
        store = self._store
        with self.lock:
            slot = store.slot(element)
            prefetcher = self._prefetcher
            pending = (
                prefetcher.done
                if (prefetcher is not None and prefetcher.in_flight == element)
                else None
            )
        if slot >= 0:
            return slot
        if pending is not None:
            pending.wait()
            with self.lock:
                slot = store.slot(element)
            if slot >= 0:
                return slot
        with self.lock:
            slot = store.insert(element)
        self.compute_column(element, store.slab[slot])
        return slot

    def _stored_columns(self, elements: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(slab, slots)``: a float32 slab ``(s, n_modes, 3 n_el)`` and slots ``(k,)`` holding the
        columns of ``elements`` ``(k,)``, computing (and storing) the missing ones in order."""
        store, n_modes, size = self._store, self.modes.shape[0], 3 * self.problem.mesh.n_el
        self.column_uses += int(elements.size)
        if elements.size <= store.capacity:
            with self.lock:
                slots = store.lookup(elements)
            if slots is not None:
                return store.slab, slots
            slots = np.empty(elements.size, dtype=np.int64)
            for index, element in enumerate(elements.tolist()):
                slots[index] = self._slot_of(element)
            return store.slab, slots
        # More columns than the store holds: gather this call's columns in a scratch slab.
        slab = np.empty((elements.size, n_modes, size), dtype=np.float32)
        for index, element in enumerate(elements.tolist()):
            with self.lock:
                slot = store.slot(element) if store.capacity else -1
            if slot >= 0:
                slab[index] = store.slab[slot]
                continue
            self.compute_column(element, slab[index])
            if store.capacity:
                with self.lock:
                    store.slab[store.insert(element)] = slab[index]
        return slab, np.arange(elements.size, dtype=np.int64)

    def column(self, element: int) -> np.ndarray:
        """Response column of ``element``: float32 ``(n_modes, 3, n_el)``, stress change per unit
        mode (a copy; computed and stored if missing)."""
        slab, slots = self._stored_columns(np.array([element], dtype=np.int64))
        return slab[slots[0]].reshape(self.modes.shape[0], 3, self.problem.mesh.n_el).copy()

    def mode_coefficients(self, delta_eig_elements):
        """Mode coefficients ``(n_modes, k)`` of Voigt increments ``(3, k)`` of ``k`` elements
        (:func:`mode_coefficients`)."""
        return mode_coefficients(delta_eig_elements, self.modes.shape[0])

    def sparse(self, elements, delta_eig_elements):
        """Stress change float32 ``(3, n_el)`` of increments ``(3, k)`` on ``elements`` ``(k,)``,
        from columns: ``sum_i sum_mode c[mode, i] column_i[mode]`` in float32, in that order."""
        coefficients = self.mode_coefficients(np.asarray(delta_eig_elements, dtype=float))
        coefficients = coefficients.astype(np.float32)
        slab, slots = self._stored_columns(np.asarray(elements, dtype=np.int64))
        n_el = self.problem.mesh.n_el
        total = kernels.sum_columns(slab, slots, coefficients, np.empty(3 * n_el, dtype=np.float32))
        return total.reshape(3, n_el)

    def apply(self, elements, delta_eig_elements, *, max_sparse: int):
        """Stress change ``(3, n_el)`` of increments on ``elements``: :meth:`sparse` (float32) if
        ``k <= max_sparse`` else :meth:`full` (float64); add it to a float64 stress (the float32 to
        float64 conversion is exact). The choice depends only on ``k``, never on the cache."""
        elements = np.asarray(elements, dtype=np.int64)
        if elements.size == 0:
            return np.zeros((3, self.problem.mesh.n_el))
        if elements.size <= max_sparse:
            return self.sparse(elements, delta_eig_elements)
        return self.full(elements, delta_eig_elements)
