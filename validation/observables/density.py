"""Activity density of plastically active elements on a fine regular periodic grid.

The paper (Sec. 4.1) interpolates the density of active sites onto a regular grid by a Voronoi
analysis before Fourier-transforming it. Here every grid cell takes the value of the element whose
centroid is nearest to the cell centre under the periodic minimum-image distance (the Voronoi cell
of the centroid, rasterised), divided by that element's area:

    rho[iy, ix] = activity[e] / area[e],   e = nearest element to the centre of cell (iy, ix).

Conventions
-----------
* Box ``[0, lx) x [0, ly)``, periodic in both directions.
* Grid of shape ``(ny, nx)``; array index ``[iy, ix]``; cell ``(iy, ix)`` is centred at
  ``x = (ix + 1/2) lx / nx``, ``y = (iy + 1/2) ly / ny``.
* The nearest-element index map depends only on the mesh and the grid, so it is built once
  (:meth:`NearestElementMap.build`) and reused for every snapshot of that mesh.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mcepm.validation._checks import box_lengths, finite_array, frozen_copy, int_at_least


@dataclass(frozen=True, eq=False)
class NearestElementMap:
    """Index of the nearest element centroid for every cell of a periodic grid.

    Parameters
    ----------
    box : tuple of float
        Periodic box lengths ``(lx, ly)``, both > 0.
    index : numpy.ndarray of int, shape (ny, nx)
        ``index[iy, ix]`` is the element nearest (periodic minimum image) to the centre of grid
        cell ``(iy, ix)``; values in ``[0, n_elements)``; ``ny, nx >= 2``.
    n_elements : int
        Number of elements of the mesh (>= 1). Every element must own at least one grid cell
        (else ``ValueError``: the grid is too coarse for the mesh).
    """

    box: tuple[float, float]
    index: np.ndarray
    n_elements: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "box", box_lengths("box", self.box))
        n_el = int_at_least("n_elements", self.n_elements, 1)
        index = np.asarray(self.index)
        if index.ndim != 2 or min(index.shape) < 2:
            raise ValueError(f"index must have shape (ny, nx) with ny, nx >= 2, got {index.shape}")
        if not np.issubdtype(index.dtype, np.integer):
            raise ValueError(f"index must hold integers, got dtype {index.dtype}")
        if index.min() < 0 or index.max() >= n_el:
            raise ValueError(f"index values must lie in [0, n_elements={n_el})")
        owned = np.bincount(index.ravel(), minlength=n_el)
        if np.any(owned == 0):
            raise ValueError(
                f"shape {index.shape} is too coarse: {int(np.sum(owned == 0))} of {n_el} elements "
                "own no grid cell, so their activity would be lost; use a finer grid"
            )
        object.__setattr__(self, "index", frozen_copy(index.astype(np.int64)))

    @classmethod
    def build(
        cls, centroids: np.ndarray, box: Sequence[float], shape: Sequence[int]
    ) -> NearestElementMap:
        """Build the map from element centroids.

        Parameters
        ----------
        centroids : array_like, shape (n_el, 2)
            Element centroids ``(x, y)`` inside the box: ``0 <= x < lx``, ``0 <= y < ly``.
        box : pair of float
            Periodic box lengths ``(lx, ly)``.
        shape : pair of int
            Grid shape ``(ny, nx)``, both >= 2.

        Returns
        -------
        NearestElementMap

        Raises
        ------
        ValueError
            If a centroid lies outside the box, or if the grid is so coarse that some element owns
            no grid cell. Sufficient for every element to own one: a grid-cell diagonal no longer
            than the smallest distance between two centroids.
        """
        lx, ly = box_lengths("box", box)
        pts = finite_array("centroids", centroids, 2)
        if pts.shape[1] != 2:
            raise ValueError(f"centroids must have shape (n_el, 2), got {pts.shape}")
        if np.any(pts < 0.0) or np.any(pts[:, 0] >= lx) or np.any(pts[:, 1] >= ly):
            raise ValueError(f"centroids must lie in [0, lx) x [0, ly) = [0, {lx}) x [0, {ly})")
        try:
            ny, nx = shape
        except (TypeError, ValueError):
            raise ValueError(f"shape must be a pair (ny, nx), got {shape!r}") from None
        ny = int_at_least("shape[0] (ny)", ny, 2)
        nx = int_at_least("shape[1] (nx)", nx, 2)
        xc = (np.arange(nx) + 0.5) * (lx / nx)
        yc = (np.arange(ny) + 0.5) * (ly / ny)
        gx, gy = np.meshgrid(xc, yc)  # (ny, nx) each
        tree = cKDTree(pts, boxsize=(lx, ly))
        _, nearest = tree.query(np.column_stack([gx.ravel(), gy.ravel()]), k=1)
        return cls(box=(lx, ly), index=nearest.reshape(ny, nx), n_elements=pts.shape[0])

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape ``(ny, nx)``."""
        return self.index.shape

    @property
    def cell_area(self) -> float:
        """Area of one grid cell, ``lx ly / (nx ny)``."""
        return self.box[0] * self.box[1] / self.index.size

    @property
    def x(self) -> np.ndarray:
        """Cell-centre x coordinates, shape (nx,)."""
        nx = self.index.shape[1]
        return (np.arange(nx) + 0.5) * (self.box[0] / nx)

    @property
    def y(self) -> np.ndarray:
        """Cell-centre y coordinates, shape (ny,)."""
        ny = self.index.shape[0]
        return (np.arange(ny) + 0.5) * (self.box[1] / ny)


def activity_density(
    element_map: NearestElementMap, activity: np.ndarray, areas: np.ndarray | None = None
) -> np.ndarray:
    """Activity density of one snapshot on the grid of ``element_map``.

    Parameters
    ----------
    element_map : NearestElementMap
        Nearest-element map of the mesh the snapshot belongs to.
    activity : array_like, shape (n_el,)
        Activity of each element: a boolean "active" mask or non-negative counts/weights.
    areas : array_like, shape (n_el,), optional
        Element areas (> 0). Default: equal areas ``lx ly / n_el``.

    Returns
    -------
    numpy.ndarray, shape (ny, nx)
        ``rho[iy, ix] = activity[e] / areas[e]`` with ``e = element_map.index[iy, ix]``; with
        areas summing to the box area, ``rho.sum() * cell_area`` approximates the total activity.
    """
    n_el = element_map.n_elements
    act = finite_array("activity", np.asarray(activity, dtype=float), 1)
    if act.shape != (n_el,):
        raise ValueError(f"activity must have shape (n_el,) = ({n_el},), got {act.shape}")
    if np.any(act < 0.0):
        raise ValueError("activity must be >= 0 (a boolean mask or non-negative counts)")
    if areas is None:
        per_area = act * (n_el / (element_map.box[0] * element_map.box[1]))
    else:
        area = finite_array("areas", areas, 1)
        if area.shape != (n_el,):
            raise ValueError(f"areas must have shape (n_el,) = ({n_el},), got {area.shape}")
        if np.any(area <= 0.0):
            raise ValueError("areas must be > 0")
        per_area = act / area
    return per_area[element_map.index]


def density_fluctuation(rho: np.ndarray) -> np.ndarray:
    """Fluctuation ``rho - <rho>`` of one or several density fields about their own grid mean.

    Parameters
    ----------
    rho : array_like, shape (ny, nx) or (n_fields, ny, nx)
        Density field(s) on a regular grid.

    Returns
    -------
    numpy.ndarray, same shape as ``rho``
        Each field minus its spatial mean over the grid (the paper's ``rho(r) - N/V``, with
        ``N/V`` taken as the grid mean so that the fluctuation has exactly zero mean).
    """
    field = finite_array("rho", rho, (2, 3))
    return field - field.mean(axis=(-2, -1), keepdims=True)
