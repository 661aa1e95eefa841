"""The far field of eigenstrain increments from one solve on a coarser mesh of the same sample.

The ``coarse_far_field`` backend's far part (:mod:`mcepm.sim.near_field`). The biaxial sample has
no continuum kernel (its membrane changes the far field by as much as the field,
``benchmarks/bench_coarse_far_field.py`` and ``bench_biaxial_kernel.py``); a mesh of the same
sample ``factor`` times coarser, with the same boundary conditions, carries the platens and the
membrane by construction, and one solve on it costs a fraction of the sample's own (at N = 160,
factor 3: 2.3 ms against 60 ms on the busy 2-core machine, 2026-12-25). The same construction
applies to the periodic cell (a coarser periodic mesh), where it sits beside the continuum kernel.

The operator, for Voigt increments ``d`` ``(3, k)`` on fine elements:

1. **spread**: a fine element ``s`` (centroid ``x_s``, area ``A_s``) puts the eigenstrain
   ``d_s A_s w_se / A_e`` on the coarse elements ``e`` near it, ``w_se`` the weights of a moving
   least-squares linear fit at ``x_s`` over the coarse centroids within the fit radius (weight
   ``A_e (1 - (r / rho)^2)^2``); they sum to one and reproduce ``x_s``, so the source's moment
   ``A_s d_s`` and its first moment (its position) are kept exactly;
2. **solve**: the coarse mesh's exact stress change (:meth:`StressResponse.full`), one
   back-substitution;
3. **read**: at every fine centroid the same fit of the coarse element stresses (its value at the
   point): the coarse mesh's own element-to-element scatter is averaged, not interpolated; plus
   a uniform stress that makes the fine sample's mean the coarse sample's. The fit reproduces
   constant and linear fields but does not conserve the mean where its disk is cut by the
   sample's sides (a coarse element's read weight, ``sum_t A_t W_tj / A_j``, is 0.38-1.74 within
   a spacing of them at N = 48), while the coarse mesh's sample-mean stress of a spread source is
   the fine mesh's exact one to rounding (same moment, same boundary conditions; tested): without
   the uniform term the late part's mean from sources near a side was 7-55 % off.

Both steps are sparse matrices built once, ``spread`` ``(n_coarse, n_el)`` and ``read``
``(n_el, n_coarse)``. The fit radius is ``fit * h_c``, grown where a point has fewer than
:data:`MIN_NEIGHBOURS` coarse centroids within it (corners of the sample). Measured at N = 80
(``bench_coarse_far_field.py``, 2026-12-25): at factor 1.5-2 and ``fit = 1.25`` the coarse field
is as close to the fine mesh's exact columns as the periodic continuum kernel is (relative RMS
0.085-0.127 on ``[12, 24) h``, the kernel 0.089); at factor 3, 0.14-0.19.

Unlike the continuum kernel, the coarse field is not tapered: it is the field of the increments at
every element, wrong near its sources. The backend's late part must still be ``w G_c``
(``w``: :func:`mcepm.sim.far_grid.taper` of a pair's distance, 0 within ``R / 2``): a late part at
the source itself splits an element's own stress relief into a part now and a part up to
``far_field_interval - 1`` sub-steps later, which made the sub-steps overshoot and biaxial runs
diverge (measured 2026-12-25 with the untapered field). So every element also keeps its own
coarse field at its near elements times ``1 - w`` (``NearFieldResponse.far_values``, from
:meth:`CoarseFarField.own_field`: the coarse mesh's own columns, one per coarse element, kept
within reach and combined by the element's spreading weights, instead of a coarse solve per fine
element), and a flush takes those of the pending sources off the coarse field of their sum:
near part ``(1 - w) FE`` now, ``w G_c`` late, as the continuum backend hands over.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse as sp_sparse
from scipy.spatial import cKDTree

from mcepm.sim import kernels
from mcepm.sim.near_field import periodic_box
from mcepm.sim.response import StressResponse

#: A fit takes at least this many coarse centroids (its radius grows where fewer lie within it).
MIN_NEIGHBOURS = 6


def fit_weights(
    points: np.ndarray,
    centroids: np.ndarray,
    areas: np.ndarray,
    radius: float,
    box: tuple[float, float] | None = None,
) -> sp_sparse.csr_matrix:
    """Weights ``(m, n_c)`` (CSR) of the value at each of ``points`` ``(m, 2)`` of a moving
    least-squares linear fit over the ``centroids`` ``(n_c, 2)`` (weights ``areas * (1 -
    (r / rho)^2)^2``, ``rho = radius``, grown to the :data:`MIN_NEIGHBOURS`-th nearest centroid's
    distance times 1.01 where that is larger). Each row sums to one and reproduces the point:
    ``W @ centroids == points`` (to rounding; nearest-image offsets in a periodic ``box``)."""
    points = np.asarray(points, dtype=float)
    centroids = np.asarray(centroids, dtype=float)
    if not (math.isfinite(radius) and radius > 0.0):
        raise ValueError(f"radius must be a finite length > 0, got {radius!r}")
    box_array = None if box is None else np.asarray(box, dtype=float)
    wrap = (lambda x: np.mod(x, box_array)) if box_array is not None else (lambda x: x)
    tree = cKDTree(wrap(centroids), boxsize=box_array)
    nearest, _ = tree.query(wrap(points), k=MIN_NEIGHBOURS)
    rho = np.maximum(radius, 1.01 * nearest[:, -1])  # (m,)
    lists = tree.query_ball_point(wrap(points), rho)
    counts = np.fromiter((len(row) for row in lists), dtype=np.int64, count=len(lists))
    columns = np.fromiter((j for row in lists for j in row), dtype=np.int64, count=counts.sum())
    rows = np.repeat(np.arange(points.shape[0]), counts)
    offset = centroids[columns] - points[rows]  # (nnz, 2)
    if box_array is not None:
        offset -= np.round(offset / box_array) * box_array
    weight = (
        np.asarray(areas, dtype=float)[columns]
        * (1.0 - np.minimum((offset**2).sum(1) / rho[rows] ** 2, 1.0)) ** 2
    )
    basis = np.column_stack([np.ones(columns.size), offset])  # (nnz, 3)
    moment = np.zeros((points.shape[0], 3, 3))
    np.add.at(moment, rows, weight[:, None, None] * basis[:, :, None] * basis[:, None, :])
    unit = np.broadcast_to(np.array([1.0, 0.0, 0.0])[:, None], (points.shape[0], 3, 1))
    first = np.linalg.solve(moment, unit)[:, :, 0]  # (m, 3)
    values = weight * np.einsum("ij,ij->i", basis, first[rows])
    return sp_sparse.csr_matrix(
        (values, (rows, columns)), shape=(points.shape[0], centroids.shape[0])
    )


class CoarseFarField:
    """Far field ``G_c`` of eigenstrain increments on a fine mesh from one solve on a coarse mesh
    of the same sample (module docstring).

    Parameters
    ----------
    coarse : StressResponse
        The coarse mesh's exact operator (its modes must be the fine model's).
    centroids : ndarray, shape ``(n_el, 2)``
        The fine elements' centroids.
    areas : ndarray, shape ``(n_el,)``
        The fine elements' areas.
    radius : float
        ``R`` of the near fields it completes (length): the coarse columns are kept far enough
        for an element's own field at its near elements (:attr:`column_radius`).
    fit : float
        Fit radius in coarse mesh spacings (> 0).
    """

    #: The field is that of the increments everywhere, not tapered: the backend takes each
    #: source's own field near it off at a flush (``NearFieldResponse.far_values``).
    untapered = True

    def __init__(
        self,
        coarse: StressResponse,
        centroids: np.ndarray,
        areas: np.ndarray,
        *,
        radius: float,
        fit: float,
    ):
        if not (math.isfinite(radius) and radius > 0.0):
            raise ValueError(f"radius must be a finite length > 0, got {radius!r}")
        if not (math.isfinite(fit) and fit > 0.0):
            raise ValueError(f"fit must be a number of coarse spacings > 0, got {fit!r}")
        mesh = coarse.problem.mesh
        box = periodic_box(mesh)
        self.coarse = coarse
        self.radius = float(radius)
        self.n_modes = coarse.modes.shape[0]
        self.modes = coarse.modes
        self.areas = np.asarray(areas, dtype=float)
        self.n_el = self.areas.size
        coarse_centroids = mesh.centroids()
        coarse_areas = coarse.problem.areas
        self.fit_radius = float(fit) * mesh.h
        #: ``(n_el, n_coarse)``: the coarse stress read at every fine centroid
        self.read = fit_weights(centroids, coarse_centroids, coarse_areas, self.fit_radius, box)
        #: ``(n_coarse, n_el)``: the coarse eigenstrain per unit eigenstrain of a fine element
        #: (the fit's weights at the fine centroid times ``A_s / A_e``)
        self.spread = (
            sp_sparse.diags(1.0 / coarse_areas) @ self.read.T @ sp_sparse.diags(self.areas)
        ).tocsc()
        #: ``(n_coarse,)``: the coarse sample mean less the read fine one, per unit coarse stress
        self.mean_defect = (coarse_areas - self.read.T @ self.areas) / self.areas.sum()
        self.solves = 0
        self._box = None if box is None else np.asarray(box, dtype=float)
        self._coarse_centroids = coarse_centroids
        # the farthest coarse centroid any fit reaches (its radius, grown at corners)
        rows = np.repeat(np.arange(self.n_el), np.diff(self.read.indptr))
        offset = coarse_centroids[self.read.indices] - np.asarray(centroids, dtype=float)[rows]
        if self._box is not None:
            offset -= np.round(offset / self._box) * self._box
        reach = float(np.hypot(*offset.T).max()) if offset.size else 0.0
        #: coarse columns are kept within this distance of their element: enough for the field of
        #: any fine element at its near elements (``R`` plus the fit's reach at both ends)
        self.column_radius = self.radius + 2.0 * reach + 1e-9 * mesh.lx
        self._tree = cKDTree(
            coarse_centroids if self._box is None else np.mod(coarse_centroids, self._box),
            boxsize=self._box,
        )
        self._columns: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._table: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._scratch = np.zeros((self.n_modes * 3, coarse_centroids.shape[0]))

    def coarse_increments(self, elements: np.ndarray, increments: np.ndarray):
        """The coarse elements ``(j,)`` and Voigt eigenstrain ``(3, j)`` of fine ``increments``
        ``(3, k)`` on ``elements`` ``(k,)`` (:func:`mcepm.sim.kernels.spread_increments`)."""
        spread = self.spread
        return kernels.spread_increments(
            spread.indptr,
            spread.indices,
            spread.data,
            np.asarray(elements, dtype=np.int64),
            np.ascontiguousarray(increments, dtype=float),
            spread.shape[0],
        )

    def voigt_stress(self, elements: np.ndarray, increments: np.ndarray) -> np.ndarray:
        """Coarse far field ``(3, n_el)`` at every fine centroid of Voigt ``increments``
        ``(3, k)`` on ``elements`` ``(k,)`` (one coarse solve)."""
        touched, coarse_increments = self.coarse_increments(elements, increments)
        if touched.size == 0:
            return np.zeros((3, self.n_el))
        self.solves += 1
        coarse_stress = self.coarse.full(touched, coarse_increments)  # (3, n_coarse)
        return np.ascontiguousarray(self._read(self.read, coarse_stress))

    def stress(self, elements: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
        """Coarse far field ``(3, n_el)`` of the mode ``coefficients`` ``(n_modes, k)`` on
        ``elements`` ``(k,)`` (:func:`mcepm.sim.response.mode_coefficients`' inverse: the Voigt
        increments are ``modes.T @ coefficients``)."""
        return self.voigt_stress(elements, self.modes.T @ np.asarray(coefficients, dtype=float))

    def shift(self, elements, coefficients, subtract, stress, cohesion, active, sin_phi, cos_phi):
        """Add the coarse far field of the mode ``coefficients`` ``(n_modes, k)`` on ``elements``
        ``(k,)``, less ``subtract`` float64 ``(3, n_el)``, to ``stress`` ``(3, n_el)`` in place and
        return the elements not in ``active`` now at or above yield (sorted): :meth:`stress` less
        ``subtract`` shifted by :func:`mcepm.sim.kernels.shift_stress`, with its bits, in one
        pass (:func:`mcepm.sim.kernels.read_shift`)."""
        voigt = self.modes.T @ np.asarray(coefficients, dtype=float)
        touched, coarse_increments = self.coarse_increments(elements, voigt)
        if touched.size == 0:
            coarse_stress = np.zeros((3, self.read.shape[1]))
        else:
            self.solves += 1
            coarse_stress = self.coarse.full(touched, coarse_increments)  # (3, n_coarse)
        read = self.read
        return kernels.read_shift(
            read.indptr,
            read.indices,
            read.data,
            coarse_stress,
            coarse_stress @ self.mean_defect,
            subtract,
            stress,
            cohesion,
            active,
            sin_phi,
            cos_phi,
        )

    def mode_fields(self, elements: np.ndarray, at: np.ndarray, *, uniform: bool = True):
        """Coarse field ``(n_modes, 3, m)`` at the fine centroids ``at`` ``(m,)`` of a unit
        eigenstrain of each mode on every one of ``elements`` ``(k,)`` together (``n_modes``
        coarse solves): of one element, what a flush takes off near it; of a probing class, what
        probing subtracts (module docstring). ``uniform=False`` leaves out the uniform term of
        the reading (the local field alone, which probing subtracts: the term corrects the
        sample's mean, not the field at a member's near elements)."""
        local, constant = self.mode_field_parts(elements, at)
        return local + constant[:, :, None] if uniform else local

    def own_field(self, element: int, at: np.ndarray) -> np.ndarray:
        """:meth:`mode_fields` of the one fine ``element`` at fine centroids ``at`` ``(m,)``
        **within** ``R`` **of it** (its near elements), from the coarse mesh's own columns
        (:meth:`coarse_column`, each made once): the same field to rounding, without a solve per
        fine element. What the backend keeps for every element (module docstring)."""
        local, constant = self.own_field_parts(element, at)
        return local + constant[:, :, None]

    def coarse_column(self, element: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The coarse stress of a unit eigenstrain of each mode on coarse ``element``: the coarse
        elements within :attr:`column_radius` of it ``(j,)``, the stress there ``(n_modes, 3, j)``
        and the uniform term of its reading ``(n_modes, 3)`` (``n_modes`` solves, once)."""
        kept = self._columns.get(element)
        if kept is not None:
            return kept
        centre = self._coarse_centroids[element]
        if self._box is not None:
            centre = np.mod(centre, self._box)
        near = np.sort(np.asarray(self._tree.query_ball_point(centre, self.column_radius)))
        values = np.empty((self.n_modes, 3, near.size))
        constant = np.empty((self.n_modes, 3))
        for index, mode in enumerate(self.modes):
            self.solves += 1
            stress = self.coarse.full(np.array([element]), mode[:, None])  # (3, n_coarse)
            values[index] = stress[:, near]
            constant[index] = stress @ self.mean_defect
        kept = (near, values, constant)
        self._columns[element] = kept
        return kept

    def column_table(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every coarse element's :meth:`coarse_column` packed, made once (``n_modes`` solves per
        coarse element; the model makes it before any fork, so forked builders share it): CSR
        offsets ``(n_coarse + 1,)`` and coarse elements ``(total,)``, the stress there ``(n_modes
        3, total)`` and the uniform terms ``(n_coarse, n_modes 3)``."""
        if self._table is None:
            n_coarse = self._coarse_centroids.shape[0]
            columns = [self.coarse_column(element) for element in range(n_coarse)]
            offsets = np.zeros(n_coarse + 1, dtype=np.int64)
            offsets[1:] = np.cumsum([near.size for near, _, _ in columns])
            self._table = (
                offsets,
                np.concatenate([near for near, _, _ in columns]).astype(np.int64),
                np.concatenate(
                    [values.reshape(self.n_modes * 3, -1) for _, values, _ in columns], axis=1
                ),
                np.stack([constant.reshape(-1) for _, _, constant in columns]),
            )
            self._columns.clear()  # packed: the table holds them
        return self._table

    def own_field_parts(self, element: int, at) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`own_field` as its two parts, as :meth:`mode_field_parts`: the coarse columns
        (:meth:`column_table`) of the coarse elements the element's spreading touches, summed
        with its spreading weights and read at ``at`` (:func:`mcepm.sim.kernels.own_field`)."""
        offsets, indices, values, constants = self.column_table()
        spread, read = self.spread, self.read
        local, constant = kernels.own_field(
            spread.indptr,
            spread.indices,
            spread.data,
            int(element),
            offsets,
            indices,
            values,
            constants,
            read.indptr,
            read.indices,
            read.data,
            np.asarray(at, dtype=np.int64),
            self._scratch,
        )
        return local.reshape(self.n_modes, 3, -1), constant.reshape(self.n_modes, 3)

    def mode_field_parts(self, elements, at) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`mode_fields` as its two parts: the read local field ``(n_modes, 3, m)`` and the
        uniform term ``(n_modes, 3)`` (``n_modes`` coarse solves of the elements' spread sum)."""
        elements = np.asarray(elements, dtype=np.int64).reshape(-1)
        at = np.asarray(at, dtype=np.int64)
        part = np.asarray(self.spread[:, elements].sum(axis=1)).ravel()  # (n_coarse,)
        touched = np.flatnonzero(part)
        local = np.empty((self.n_modes, 3, at.size))
        constant = np.empty((self.n_modes, 3))
        for index, mode in enumerate(self.modes):
            self.solves += 1
            coarse_stress = self.coarse.full(touched, mode[:, None] * part[touched][None, :])
            local[index] = self._read_at(at, coarse_stress)
            constant[index] = coarse_stress @ self.mean_defect
        return local, constant

    def _read_at(self, at: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Coarse element values ``(c, n_coarse)`` read at the fine elements ``at`` ``(m,)``,
        ``(c, m)``, without the uniform term (:func:`mcepm.sim.kernels.read_rows`)."""
        read = self.read
        return kernels.read_rows(read.indptr, read.indices, read.data, at, values)

    def _read(self, read, coarse_stress: np.ndarray) -> np.ndarray:
        """Coarse element stresses ``(3, n_coarse)`` read by the rows ``read`` of :attr:`read`,
        ``(3, m)``, with the uniform term that makes the whole fine sample's mean the coarse one
        (module docstring)."""
        return (read @ coarse_stress.T).T + (coarse_stress @ self.mean_defect)[:, None]
