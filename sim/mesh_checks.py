"""Diagnostics of a :class:`~mcepm.sim.mesh.PeriodicMesh`: element quality, periodic conformity."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mcepm.sim.mesh import PeriodicMesh

_SIX_FOLD = 6


@dataclass(frozen=True)
class MeshQuality:
    """Summary of element shapes and node valences.

    Attributes
    ----------
    n_el : int
        Number of triangles.
    h : float
        Mean node spacing ``sqrt(lx ly / n_nodes)``.
    min_angle_deg : float
        Smallest interior angle over all triangles, degrees.
    mean_min_angle_deg : float
        Mean over triangles of each triangle's smallest angle, degrees (60 for equilateral).
    area_cv : float
        Coefficient of variation of element areas, ``std / mean``.
    area_max_over_min : float
        Largest over smallest element area.
    six_fold_fraction : float
        Fraction of nodes shared by exactly 6 triangles; close to 1 means a nearly crystalline
        (triangular-lattice) mesh, whose preferred directions would bias band angles.
    """

    n_el: int
    h: float
    min_angle_deg: float
    mean_min_angle_deg: float
    area_cv: float
    area_max_over_min: float
    six_fold_fraction: float


def element_angles_deg(mesh):
    """Interior angles of every triangle, degrees.

    Parameters
    ----------
    mesh : PeriodicMesh

    Returns
    -------
    ndarray, shape ``(n_el, 3)``
        Column ``k`` is the angle at vertex ``k``; each row sums to 180.
    """
    corners = mesh.vertex_positions()
    to_next = np.roll(corners, -1, axis=1) - corners
    to_prev = np.roll(corners, 1, axis=1) - corners
    cross = to_next[..., 0] * to_prev[..., 1] - to_next[..., 1] * to_prev[..., 0]
    dot = np.sum(to_next * to_prev, axis=-1)
    return np.degrees(np.arctan2(np.abs(cross), dot))


def mesh_quality(mesh):
    """Quality summary of a mesh.

    Parameters
    ----------
    mesh : PeriodicMesh

    Returns
    -------
    MeshQuality
    """
    min_angles = element_angles_deg(mesh).min(axis=1)
    areas = mesh.areas()
    valence = np.bincount(mesh.triangles.ravel(), minlength=mesh.n_nodes)
    return MeshQuality(
        n_el=mesh.n_el,
        h=mesh.h,
        min_angle_deg=float(min_angles.min()),
        mean_min_angle_deg=float(min_angles.mean()),
        area_cv=float(areas.std() / areas.mean()),
        area_max_over_min=float(areas.max() / areas.min()),
        six_fold_fraction=float(np.mean(valence == _SIX_FOLD)),
    )


def check_conformity(mesh, *, rtol=1e-12):
    """Check that a mesh is a conforming, counter-clockwise tiling of the periodic cell.

    Checks, in order: every signed area > 0; total area equals ``lx * ly`` to ``rtol`` relative;
    no element uses the same periodic node twice or spans half a box or more (a degenerate wrap
    around the torus); every periodic edge (node pair plus relative image shift) is shared by
    exactly two triangles, traversed in opposite directions.

    Parameters
    ----------
    mesh : PeriodicMesh
    rtol : float
        Relative tolerance on the total area.

    Raises
    ------
    ValueError
        Naming the first violated condition.
    """
    if not isinstance(mesh, PeriodicMesh):
        raise TypeError(f"mesh must be a PeriodicMesh, got {type(mesh).__name__}")
    areas = mesh.areas()
    if not np.all(areas > 0.0):
        raise ValueError(
            f"{int(np.sum(areas <= 0.0))} elements have non-positive signed area "
            "(clockwise or degenerate)"
        )
    total, cell = math.fsum(areas), mesh.lx * mesh.ly
    if abs(total - cell) > rtol * cell:
        raise ValueError(f"total element area {total!r} differs from lx * ly = {cell!r}")
    tri = mesh.triangles
    if np.any((tri[:, 0] == tri[:, 1]) | (tri[:, 1] == tri[:, 2]) | (tri[:, 2] == tri[:, 0])):
        raise ValueError("an element uses the same periodic node twice (degenerate periodic wrap)")
    corners = mesh.vertex_positions()
    if np.any(np.ptp(corners, axis=1) >= 0.5 * mesh.box):
        raise ValueError("an element spans half the box or more (degenerate periodic wrap)")
    head = np.roll(tri, -1, axis=1).ravel()
    tail = tri.ravel()
    offset = (np.roll(mesh.shifts, -1, axis=1) - mesh.shifts).reshape(-1, 2)
    edges = _edge_keys(tail, head, offset, mesh.n_nodes)
    if len(np.unique(edges)) != len(edges):
        raise ValueError(
            "a directed edge appears twice: an edge is shared by two triangles with "
            "the same orientation, or by more than two triangles"
        )
    if not np.all(np.isin(_edge_keys(head, tail, -offset, mesh.n_nodes), edges)):
        raise ValueError("an edge belongs to a single triangle (hole or unmatched periodic edge)")


def _edge_keys(tail, head, offset, n_nodes):
    """Unique int64 key of directed periodic edges; offsets are within [-2, 2] by the span check."""
    code = (offset + 2).astype(np.int64)
    return ((tail * n_nodes + head) * 5 + code[:, 0]) * 5 + code[:, 1]
