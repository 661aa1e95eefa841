"""Irregular triangular (P1) meshes of a ``W x H`` rectangle with named boundary sets.

The sample of the biaxial test (:mod:`mcepm.sim.boundary`): ``W = lx`` wide, ``H = ly`` tall,
``n`` cells across ``W`` (``h = W / n``) and ``round(H / h)`` cells up. Recipe, the rectangle's
version of :mod:`mcepm.sim.mesh`: an ``(n + 1) x (n_y + 1)`` grid of points; interior points are
jittered by up to :data:`JITTER` of a cell in both directions, edge points along their edge only,
corners stay; Delaunay triangulation of the (convex) point set; then ``smoothing_sweeps`` times:
every interior node moves to the area-weighted mean of the circumcentres of its triangles
(optimal-Delaunay smoothing), clamped to stay a quarter cell inside the rectangle; every edge node
slides along its side to the same mean's coordinate along the side (kept within 0.75 cell of its
grid place and inside the side); corners stay; then the points are re-triangulated. The side sets
are sorted along their sides at the end.
Every side stays a straight line of nodes.

Node ids of each side are stored sorted along the side (``bottom``, ``top``: by x; ``left``,
``right``: by y); corners belong to both of their sides. ``shifts`` is all zeros (no periodic
images), so every operator written for :class:`~mcepm.sim.mesh.PeriodicMesh` applies unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay

from mcepm.sim.mesh import (
    TriangleMeshGeometry,
    _circumcentres,
    _positive_length,
    _read_only,
    check_builder_arguments,
    signed_areas,
)

#: Largest jitter of a grid point, in cells (interior points in x and y, edge points along it).
JITTER = 0.4
#: Interior nodes are kept at least this many cells inside the rectangle by the smoothing.
_INSIDE_MARGIN = 0.25
MIN_CELLS = 4
SIDES = ("bottom", "top", "left", "right")


@dataclass(frozen=True, eq=False)
class RectangleMesh(TriangleMeshGeometry):
    """Conforming triangulation of ``[0, lx] x [0, ly]`` with named boundary node sets.

    Attributes
    ----------
    nodes : ndarray of float, shape ``(n_nodes, 2)``
    triangles : ndarray of int64, shape ``(n_el, 3)``, counter-clockwise
    shifts : ndarray of int64, shape ``(n_el, 3, 2)``, all zero (interface of ``PeriodicMesh``)
    lx, ly : float
        Width ``W`` and height ``H``.
    n : int
        Cells across the width: ``h = lx / n``.
    boundary : dict ``side -> ndarray of int64`` for ``SIDES``, sorted along the side.
    """

    nodes: np.ndarray
    triangles: np.ndarray
    lx: float
    ly: float
    n: int
    boundary: dict

    def __post_init__(self):
        nodes = np.array(self.nodes, dtype=float, order="C")
        triangles = np.array(self.triangles, dtype=np.int64, order="C")
        if nodes.ndim != 2 or nodes.shape[1] != 2:
            raise ValueError(f"nodes must have shape (n_nodes, 2), got {nodes.shape}")
        if (
            triangles.ndim != 2
            or triangles.shape[1] != 3
            or triangles.size == 0
            or triangles.min() < 0
            or triangles.max() >= len(nodes)
        ):
            raise ValueError(f"triangles must have shape (n_el, 3) with ids in [0, {len(nodes)})")
        boundary = {
            side: _read_only(np.array(self.boundary[side], dtype=np.int64)) for side in SIDES
        }
        object.__setattr__(self, "nodes", _read_only(nodes))
        object.__setattr__(self, "triangles", _read_only(triangles))
        object.__setattr__(self, "boundary", boundary)
        object.__setattr__(
            self, "shifts", _read_only(np.zeros((len(triangles), 3, 2), dtype=np.int64))
        )

    @property
    def h(self):
        """float: the nominal element size ``W / n``."""
        return self.lx / self.n

    def centroids(self):
        """Element centroids, ndarray of shape ``(n_el, 2)``."""
        return self.vertex_positions().mean(axis=1)

    def boundary_edges(self, side: str) -> np.ndarray:
        """Consecutive node pairs ``(k, 2)`` along ``side`` (the element edges on it)."""
        ids = self.boundary[side]
        return np.column_stack([ids[:-1], ids[1:]])


def build_rectangle_mesh(n, *, lx=1.0, ly=2.0, rng, smoothing_sweeps=20) -> RectangleMesh:
    """Irregular mesh of the ``lx x ly`` rectangle with ``n`` cells across ``lx`` (see module).

    Parameters
    ----------
    n : int, >= 4 (and ``ly / (lx / n)`` rounds to >= 4 cells)
    lx, ly : float, > 0
    rng : numpy.random.Generator
        Source of the jitter; the same state gives a bit-identical mesh.
    smoothing_sweeps : int, >= 0
    """
    check_builder_arguments(n, smoothing_sweeps, rng, MIN_CELLS)
    lx, ly = _positive_length("lx", lx), _positive_length("ly", ly)
    nx, ny = int(n), round(ly / (lx / n))
    if ny < MIN_CELLS:
        raise ValueError(
            f"n = {n} with lx = {lx}, ly = {ly} gives {ny} cells up; need >= "
            f"{MIN_CELLS} (increase n or the aspect ratio)"
        )
    cell = np.array([lx / nx, ly / ny])
    ix, iy = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    ix, iy = ix.ravel(), iy.ravel()
    points = np.column_stack([ix, iy]) * cell
    on_x_edge = (ix == 0) | (ix == nx)
    on_y_edge = (iy == 0) | (iy == ny)
    jitter = rng.uniform(-JITTER, JITTER, size=points.shape) * cell
    jitter[on_x_edge, 0] = 0.0  # points on the left/right sides move only along y
    jitter[on_y_edge, 1] = 0.0  # points on the bottom/top move only along x
    points = points + jitter
    edge = on_x_edge | on_y_edge
    corner = on_x_edge & on_y_edge
    # Edge nodes (not corners) slide along their side: x for bottom/top, y for left/right, between
    # their neighbours on the side (the grid order, which sliding keeps).
    slide_axis = np.where(on_y_edge, 0, 1)
    slide_index = np.where(on_y_edge, ix, iy)
    slide_count = np.where(on_y_edge, nx, ny)
    sliding = edge & ~corner
    triangles = _delaunay(points)
    low, high = _INSIDE_MARGIN * cell, np.array([lx, ly]) - _INSIDE_MARGIN * cell
    for _ in range(smoothing_sweeps):
        moved = _circumcentre_mean(points, triangles)
        points = np.where(edge[:, None], points, np.clip(moved, low, high))
        along = moved[np.arange(len(points)), slide_axis]
        spacing = cell[slide_axis]
        lower = (slide_index - 1 + _INSIDE_MARGIN) * spacing
        upper = (slide_index + 1 - _INSIDE_MARGIN) * spacing
        bounded = np.clip(along, np.maximum(lower, 0.0), np.minimum(upper, slide_count * spacing))
        points[sliding, slide_axis[sliding]] = bounded[sliding]
        triangles = _delaunay(points)
    boundary = {
        "bottom": np.flatnonzero(iy == 0),
        "top": np.flatnonzero(iy == ny),
        "left": np.flatnonzero(ix == 0),
        "right": np.flatnonzero(ix == nx),
    }
    boundary = {
        side: ids[np.argsort(points[ids, 0 if side in ("bottom", "top") else 1])]
        for side, ids in boundary.items()
    }
    return RectangleMesh(points, triangles, lx, ly, nx, boundary)


def _delaunay(points):
    """Counter-clockwise Delaunay triangles ``(n_el, 3)`` using every point, none degenerate."""
    triangulation = Delaunay(points)
    if len(triangulation.coplanar):
        raise RuntimeError(f"Delaunay left {len(triangulation.coplanar)} points out of the mesh")
    simplices = triangulation.simplices.astype(np.int64)
    areas = signed_areas(points[simplices])
    scale = np.ptp(points, axis=0).prod() / len(simplices)
    simplices = simplices[np.abs(areas) > 1e-9 * scale]  # collinear edge points: no slivers
    clockwise = signed_areas(points[simplices]) < 0.0
    simplices[clockwise] = simplices[clockwise][:, ::-1]
    return simplices


def _circumcentre_mean(points, triangles):
    """Area-weighted mean of the circumcentres of each node's triangles, shape ``(n_nodes, 2)``."""
    corners = points[triangles]
    weights = np.repeat(signed_areas(corners), 3)
    centres = np.repeat(_circumcentres(corners), 3, axis=0)
    ids = triangles.ravel()
    total = np.bincount(ids, weights=weights, minlength=len(points))
    return (
        np.column_stack(
            [
                np.bincount(ids, weights=weights * centres[:, k], minlength=len(points))
                for k in range(2)
            ]
        )
        / total[:, None]
    )


def check_rectangle_conformity(mesh: RectangleMesh, *, rtol=1e-12) -> None:
    """Check that ``mesh`` tiles its rectangle: positive areas summing to ``lx ly``; every edge
    shared by two triangles in opposite directions except the boundary edges, which are exactly
    the consecutive node pairs of the four sides; side nodes on their lines. Raises ValueError
    naming the first violated condition."""
    areas = mesh.areas()
    if not np.all(areas > 0.0):
        raise ValueError(f"{int(np.sum(areas <= 0.0))} elements have non-positive signed area")
    total, rectangle = math.fsum(areas), mesh.lx * mesh.ly
    if abs(total - rectangle) > rtol * rectangle:
        raise ValueError(f"total element area {total!r} differs from lx * ly = {rectangle!r}")
    lines = {"bottom": (1, 0.0), "top": (1, mesh.ly), "left": (0, 0.0), "right": (0, mesh.lx)}
    for side, (axis, value) in lines.items():
        if not np.all(mesh.nodes[mesh.boundary[side], axis] == value):
            raise ValueError(f"a node of the {side} set is not on its side")
    tail, head = mesh.triangles.ravel(), np.roll(mesh.triangles, -1, axis=1).ravel()
    n = mesh.n_nodes
    directed = tail * n + head
    if len(np.unique(directed)) != len(directed):
        raise ValueError("a directed edge appears twice (inconsistent orientation or overlap)")
    unmatched = ~np.isin(head * n + tail, directed)
    single = np.sort(np.column_stack([tail[unmatched], head[unmatched]]), axis=1)
    sides = np.sort(np.concatenate([mesh.boundary_edges(s) for s in SIDES]), axis=1)
    as_keys = lambda pairs: np.unique(pairs[:, 0] * n + pairs[:, 1])  # noqa: E731
    if not np.array_equal(as_keys(single), as_keys(sides)) or len(single) != len(sides):
        raise ValueError(
            "the edges that belong to one triangle are not the sides' edges (a hole, "
            "or a side node left out of the boundary)"
        )


__all__ = ["JITTER", "RectangleMesh", "SIDES", "build_rectangle_mesh", "check_rectangle_conformity"]
