"""Periodic irregular triangular (P1) meshes of an ``lx x ly`` cell.

Recipe (see ``design-notes.md``): jitter an ``nx x ny`` grid of points by up to half a grid cell,
Delaunay-triangulate the points together with their periodic images inside a pad around the box,
keep the triangles whose centroid lies in the half-open box ``[0, lx) x [0, ly)``, and store for
each kept triangle its periodic node ids plus the integer image shift of each vertex. Then repeat
``smoothing_sweeps`` times: move every node to the area-weighted mean of the circumcentres of its
triangles (optimal-Delaunay-triangulation smoothing) and re-triangulate.

A periodic triangulation of ``N`` points on a torus has exactly ``2 N`` triangles (Euler), which the
builder checks; the full conformity check lives in :mod:`mcepm.sim.mesh_checks`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

MIN_CELLS = 8
"""Smallest number of grid cells along either side of the box accepted by the builder."""

_PAD_CELLS = 4.0
"""Width, in grid cells, of the band of periodic images added around the box before Delaunay."""


def _positive_length(name, value):
    if (
        isinstance(value, bool)
        or not isinstance(value, numbers.Real)
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ValueError(f"{name} must be a finite real number > 0, got {value!r}")
    return float(value)


def _integer_array(name, value, shape_text, ndim, trailing):
    array = np.asarray(value)
    if not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"{name} must be an integer array of shape {shape_text}, got dtype {array.dtype}"
        )
    if array.ndim != ndim or array.shape[1:] != trailing:
        raise ValueError(f"{name} must have shape {shape_text}, got {array.shape}")
    return np.array(array, dtype=np.int64, order="C")


def _read_only(array):
    array.setflags(write=False)
    return array


def wrap_into_box(points, box):
    """Wrap points periodically into the half-open box ``[0, lx) x [0, ly)``.

    Parameters
    ----------
    points : ndarray, shape ``(..., 2)``
        Any positions.
    box : ndarray, shape ``(2,)``
        ``(lx, ly)``.

    Returns
    -------
    ndarray, shape ``(..., 2)``
        Positions in the box; a value that rounds onto the upper edge is mapped to 0.
    """
    wrapped = np.mod(points, box)
    return np.where(wrapped >= box, 0.0, wrapped)


def signed_areas(corners):
    """Signed areas of triangles, positive for counter-clockwise vertex order.

    Parameters
    ----------
    corners : ndarray, shape ``(n_el, 3, 2)``
        Vertex positions (unwrapped: one periodic copy of each triangle).

    Returns
    -------
    ndarray, shape ``(n_el,)``
    """
    d1 = corners[:, 1] - corners[:, 0]
    d2 = corners[:, 2] - corners[:, 0]
    return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


class TriangleMeshGeometry:
    """What every triangle mesh of the package has, from ``nodes (n_nodes, 2)``, ``triangles
    (n_el, 3)``, ``shifts (n_el, 3, 2)`` (periodic images; all zero without periodicity) and the
    box ``lx, ly``: the box, the counts, the vertex positions and the signed areas."""

    @property
    def box(self):
        """ndarray, shape ``(2,)``: ``(lx, ly)``."""
        return np.array([self.lx, self.ly])

    @property
    def n_nodes(self):
        """int: number of nodes."""
        return len(self.nodes)

    @property
    def n_el(self):
        """int: number of triangles."""
        return len(self.triangles)

    def vertex_positions(self):
        """Unwrapped vertex positions, ndarray of shape ``(n_el, 3, 2)``."""
        return self.nodes[self.triangles] + self.shifts * self.box

    def areas(self):
        """Signed element areas (positive: counter-clockwise), ndarray of shape ``(n_el,)``."""
        return signed_areas(self.vertex_positions())


@dataclass(frozen=True, eq=False)
class PeriodicMesh(TriangleMeshGeometry):
    """Conforming periodic triangulation of the ``lx x ly`` cell.

    Attributes
    ----------
    nodes : ndarray of float, shape ``(n_nodes, 2)``
        Node positions in ``[0, lx) x [0, ly)``; one entry per periodic node.
    triangles : ndarray of int64, shape ``(n_el, 3)``
        Node ids of each triangle, counter-clockwise.
    shifts : ndarray of int64, shape ``(n_el, 3, 2)``
        Periodic image of each vertex: the vertex positions of triangle ``e`` are
        ``nodes[triangles[e]] + shifts[e] * (lx, ly)``.
    lx, ly : float
        Box side lengths, > 0.

    All arrays are stored as read-only copies. Validation here checks shapes, id ranges and that
    nodes lie in the box; geometric conformity is checked by
    :func:`mcepm.sim.mesh_checks.check_conformity`.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    shifts: np.ndarray
    lx: float = 1.0
    ly: float = 1.0

    def __post_init__(self):
        lx = _positive_length("lx", self.lx)
        ly = _positive_length("ly", self.ly)
        nodes = np.array(self.nodes, dtype=float, order="C")
        if nodes.ndim != 2 or nodes.shape[1] != 2 or len(nodes) < 3:
            raise ValueError(f"nodes must have shape (n_nodes >= 3, 2), got {nodes.shape}")
        if (
            not np.all(np.isfinite(nodes))
            or np.any(nodes < 0.0)
            or np.any(nodes >= np.array([lx, ly]))
        ):
            raise ValueError("nodes must be finite and lie in [0, lx) x [0, ly)")
        triangles = _integer_array("triangles", self.triangles, "(n_el, 3)", 2, (3,))
        if len(triangles) == 0 or triangles.min() < 0 or triangles.max() >= len(nodes):
            raise ValueError(f"triangles must be non-empty with node ids in [0, {len(nodes)})")
        shifts = _integer_array("shifts", self.shifts, "(n_el, 3, 2)", 3, (3, 2))
        if len(shifts) != len(triangles):
            raise ValueError(f"shifts must have shape ({len(triangles)}, 3, 2), got {shifts.shape}")
        for name, value in (
            ("lx", lx),
            ("ly", ly),
            ("nodes", _read_only(nodes)),
            ("triangles", _read_only(triangles)),
            ("shifts", _read_only(shifts)),
        ):
            object.__setattr__(self, name, value)

    @property
    def h(self):
        """float: mean node spacing ``sqrt(lx ly / n_nodes)`` (``L / n`` for the built meshes)."""
        return math.sqrt(self.lx * self.ly / self.n_nodes)

    def centroids(self):
        """Element centroids wrapped into the box, ndarray of shape ``(n_el, 2)``."""
        return wrap_into_box(self.vertex_positions().mean(axis=1), self.box)


def grid_shape(n, lx, ly):
    """Grid ``(nx, ny)`` with about ``n^2`` square-ish cells of side ``sqrt(lx ly) / n``.

    Raises ValueError if either side would get fewer than :data:`MIN_CELLS` cells.
    """
    spacing = math.sqrt(lx * ly) / n
    nx, ny = round(lx / spacing), round(ly / spacing)
    if min(nx, ny) < MIN_CELLS:
        raise ValueError(
            f"n = {n} with lx = {lx}, ly = {ly} gives a {nx} x {ny} grid; each side "
            f"needs >= {MIN_CELLS} cells (increase n or reduce the aspect ratio "
            "lx/ly)"
        )
    return nx, ny


def check_builder_arguments(n, smoothing_sweeps, rng, min_cells: int) -> None:
    """The checks every mesh builder makes of its ``n``, ``smoothing_sweeps`` and ``rng``."""
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < min_cells:
        raise ValueError(f"n must be an integer >= {min_cells}, got {n!r}")
    if (
        isinstance(smoothing_sweeps, bool)
        or not isinstance(smoothing_sweeps, numbers.Integral)
        or smoothing_sweeps < 0
    ):
        raise ValueError(f"smoothing_sweeps must be an integer >= 0, got {smoothing_sweeps!r}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")


def build_periodic_mesh(n, *, lx=1.0, ly=1.0, rng, smoothing_sweeps=20):
    """Build an irregular periodic triangular mesh with about ``2 n^2`` elements.

    Parameters
    ----------
    n : int
        Resolution, ``n >= 8``: the node spacing is ``h = sqrt(lx ly) / n``; a square box gets an
        ``n x n`` grid of nodes and exactly ``2 n^2`` triangles, a rectangular one ``nx x ny`` nodes
        with ``nx / ny ~ lx / ly`` so that elements stay about isotropic.
    lx, ly : float
        Box side lengths, > 0.
    rng : numpy.random.Generator
        Source of the grid jitter; the same generator state gives a bit-identical mesh.
    smoothing_sweeps : int
        Number of circumcentre-smoothing + re-triangulation sweeps, >= 0.

    Returns
    -------
    PeriodicMesh
    """
    check_builder_arguments(n, smoothing_sweeps, rng, MIN_CELLS)
    lx = _positive_length("lx", lx)
    ly = _positive_length("ly", ly)
    nx, ny = grid_shape(int(n), lx, ly)
    box = np.array([lx, ly])
    cell = box / (nx, ny)
    ix, iy = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    centres = (np.column_stack([ix.ravel(), iy.ravel()]) + 0.5) * cell
    nodes = wrap_into_box(centres + rng.uniform(-0.5, 0.5, size=centres.shape) * cell, box)
    pad = _PAD_CELLS * cell.max()
    triangles, shifts = _periodic_delaunay(nodes, box, pad)
    for _ in range(smoothing_sweeps):
        nodes = _circumcentre_smoothing(nodes, triangles, shifts, box)
        triangles, shifts = _periodic_delaunay(nodes, box, pad)
    return PeriodicMesh(nodes, triangles, shifts, lx, ly)


def _periodic_delaunay(nodes, box, pad):
    """Periodic Delaunay triangulation: ``(triangles (n_el, 3), shifts (n_el, 3, 2))``, CCW."""
    image_shifts = np.array(
        [(0, 0)] + [(sx, sy) for sx in (-1, 0, 1) for sy in (-1, 0, 1) if (sx, sy) != (0, 0)]
    )
    node_ids = np.arange(len(nodes))
    points, point_node, point_shift = [], [], []
    for shift in image_shifts:
        images = nodes + shift * box
        inside = np.all((images >= -pad) & (images < box + pad), axis=1)
        points.append(images[inside])
        point_node.append(node_ids[inside])
        point_shift.append(np.broadcast_to(shift, (int(inside.sum()), 2)))
    points = np.concatenate(points)
    simplices = Delaunay(points).simplices
    centroids = points[simplices].mean(axis=1)
    simplices = simplices[np.all((centroids >= 0.0) & (centroids < box), axis=1)]
    clockwise = signed_areas(points[simplices]) < 0.0
    simplices[clockwise] = simplices[clockwise][:, ::-1]
    if len(simplices) != 2 * len(nodes):
        raise RuntimeError(
            f"periodic Delaunay produced {len(simplices)} triangles for "
            f"{len(nodes)} nodes instead of {2 * len(nodes)}; the image pad "
            f"({pad:g}) is too thin for this point set"
        )
    return np.concatenate(point_node)[simplices], np.concatenate(point_shift)[simplices]


def _circumcentres(corners):
    """Circumcentres of triangles, shape ``(n_el, 2)``, from corners of shape ``(n_el, 3, 2)``."""
    d1 = corners[:, 1] - corners[:, 0]
    d2 = corners[:, 2] - corners[:, 0]
    n1 = np.sum(d1 * d1, axis=1)
    n2 = np.sum(d2 * d2, axis=1)
    denominator = 2.0 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
    offset = np.column_stack([d2[:, 1] * n1 - d1[:, 1] * n2, d1[:, 0] * n2 - d2[:, 0] * n1])
    return corners[:, 0] + offset / denominator[:, None]


def _circumcentre_smoothing(nodes, triangles, shifts, box):
    """Move each node to the area-weighted mean circumcentre of its triangles; returns new nodes."""
    corners = nodes[triangles] + shifts * box
    weights = np.repeat(signed_areas(corners), 3)
    # circumcentre as seen from the periodic copy of each vertex, shape (n_el, 3, 2)
    local = (_circumcentres(corners)[:, None, :] - shifts * box).reshape(-1, 2)
    ids = triangles.ravel()
    total = np.bincount(ids, weights=weights, minlength=len(nodes))
    moved = (
        np.column_stack(
            [
                np.bincount(ids, weights=weights * local[:, k], minlength=len(nodes))
                for k in range(2)
            ]
        )
        / total[:, None]
    )
    return wrap_into_box(moved, box)
