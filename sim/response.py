"""Stress response to eigenstrain increments: a full solve, or cached per-element columns.

The stress change caused by eigenstrain increments ``d_eig`` (component-major Voigt ``(3, n_el)``)
is linear: ``d_sigma = C : (B K^-1 f(d_eig) - d_eig)``. Two ways to evaluate it give the same
result up to rounding (tested):

* :meth:`StressResponse.full` -- one back-substitution (~1 ms at n = 80) whatever the number of
  changed elements;
* :meth:`StressResponse.sparse` -- a sum over the changed elements of precomputed *response
  columns* (the stress change everywhere per unit eigenstrain mode of that element, one
  multi-right-hand-side solve each, computed on first use and kept in a bounded LRU cache). For
  ``k`` changed elements this costs O(k n_el) instead of a solve. Columns are stored and summed in
  float32 (memory bandwidth is the cost), so this path carries a relative rounding error ~1e-7 per
  increment; drivers bound its accumulation by periodic exact re-solves.

Modes of an element's eigenstrain: ``dev = [1, -1, 0]`` (axial shear ``e_xx = -e_yy``),
``shear = [0, 0, 1]`` (engineering shear ``2 e_xy``) and, when the model has dilatancy,
``vol = [1, 1, 0]``; their coefficients are ``((d_xx - d_yy)/2, d_gamma, (d_xx + d_yy)/2)``.
A column is computed the same way (same right-hand-side shape) whether it is new or recomputed after
eviction, so results never depend on the cache's history: this keeps runs bit-reproducible across
checkpoint/resume.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from scipy import sparse as sp_sparse

from mcepm.sim.assembly import shape_function_gradients
from mcepm.sim.elasticity import ElasticProblem

_DEVIATORIC_MODES = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
_ALL_MODES = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])


class StressResponse:
    """Stress response operator on one :class:`ElasticProblem`.

    Parameters
    ----------
    problem : ElasticProblem
    volumetric : bool
        Whether eigenstrain increments may have a trace (dilatancy); adds the third mode.
    cache_bytes : float
        Memory bound of the column cache (0 disables caching: columns are recomputed each use).
    """

    def __init__(self, problem: ElasticProblem, *, volumetric: bool, cache_bytes: float):
        self.problem = problem
        self.modes = _ALL_MODES if volumetric else _DEVIATORIC_MODES
        n_el = problem.mesh.n_el
        self.column_bytes = self.modes.shape[0] * 3 * n_el * 4  # float32
        self.max_columns = int(cache_bytes // self.column_bytes)
        self._columns: OrderedDict[int, np.ndarray] = OrderedDict()
        self.column_solves = 0
        self._gradients = shape_function_gradients(problem.mesh)  # (n_el, 3 vertices, 2)
        self._mode_stress = problem.moduli.hooke(self.modes.T)  # (3, n_modes): C : mode
        # (C (x) I) B: fluctuation dofs -> component-major Voigt element stresses, one sparse product.
        voigt = problem.moduli.voigt_matrix()
        self._stress_matrix = (sp_sparse.kron(sp_sparse.csr_matrix(voigt), sp_sparse.identity(n_el))
                               @ problem.strain_matrix).tocsr()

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

    def _solve(self, loads):
        problem = self.problem
        displacements = np.zeros_like(loads)
        displacements[problem.free_dofs] = problem.factor.solve(loads[problem.free_dofs])
        return displacements

    def full(self, elements, delta_eig_elements):
        """Stress change ``(3, n_el)`` of increments ``(3, k)`` on ``elements`` by one solve."""
        elements = np.asarray(elements, dtype=np.int64)
        eigen_stress = self.problem.moduli.hooke(np.asarray(delta_eig_elements, dtype=float))
        u = self._solve(self._element_loads(elements, eigen_stress[:, :, None]))[:, 0]
        stress = (self._stress_matrix @ u).reshape(3, -1)
        stress[:, elements] -= eigen_stress
        return stress

    def column(self, element: int):
        """Response column of ``element``: float32 ``(n_modes, 3, n_el)``, stress change per unit mode."""
        cached = self._columns.get(element)
        if cached is not None:
            self._columns.move_to_end(element)
            return cached
        n_el, n_modes = self.problem.mesh.n_el, self.modes.shape[0]
        loads = self._element_loads(np.array([element]), self._mode_stress[:, None, :])
        stresses = self._stress_matrix @ self._solve(loads)  # (3 n_el, n_modes)
        columns = np.empty((n_modes, 3, n_el), dtype=np.float32)
        for mode in range(n_modes):
            response = stresses[:, mode].reshape(3, n_el)
            response[:, element] -= self._mode_stress[:, mode]
            columns[mode] = response
        self.column_solves += 1
        if self.max_columns > 0:
            self._columns[element] = columns
            while len(self._columns) > self.max_columns:
                self._columns.popitem(last=False)
        return columns

    def mode_coefficients(self, delta_eig_elements):
        """Mode coefficients ``(n_modes, k)`` of Voigt increments ``(3, k)`` of ``k`` elements."""
        d_xx, d_yy, d_gamma = delta_eig_elements
        coefficients = [0.5 * (d_xx - d_yy), d_gamma]
        if self.modes.shape[0] == 3:
            coefficients.append(0.5 * (d_xx + d_yy))
        elif np.any(d_xx + d_yy):
            raise ValueError("volumetric eigenstrain increment on a deviatoric-only StressResponse")
        return np.array(coefficients)

    def sparse(self, elements, delta_eig_elements):
        """Stress change ``(3, n_el)`` of increments ``(3, k)`` on ``elements`` ``(k,)``, from columns."""
        coefficients = self.mode_coefficients(np.asarray(delta_eig_elements, dtype=float))
        coefficients = coefficients.astype(np.float32)
        total = np.zeros((3, self.problem.mesh.n_el), dtype=np.float32)
        scratch = np.empty_like(total)
        for index, element in enumerate(np.asarray(elements, dtype=np.int64)):
            columns = self.column(int(element))
            for mode in range(coefficients.shape[0]):
                np.multiply(columns[mode], coefficients[mode, index], out=scratch)
                total += scratch
        return total.astype(np.float64)

    def apply(self, elements, delta_eig_elements, *, max_sparse: int):
        """Stress change of increments on ``elements``: :meth:`sparse` if ``k <= max_sparse`` else
        :meth:`full`. The choice depends only on ``k``, never on the cache contents."""
        elements = np.asarray(elements, dtype=np.int64)
        if elements.size == 0:
            return np.zeros((3, self.problem.mesh.n_el))
        if elements.size <= max_sparse:
            return self.sparse(elements, delta_eig_elements)
        return self.full(elements, delta_eig_elements)
