"""Fixed-radius neighbour lists of points (the element centroids of the near-field backends).

For every point ``i`` of ``points`` ``(n, 2)``: the points ``j`` whose distance from it is at most
``radius`` (``i`` itself included), sorted ascending, as CSR lists ``(offsets (n + 1,) int64,
indices (pairs,) int32)``; on a periodic box ``(lx, ly)`` the distance is the nearest image's.

Two implementations give identical arrays (tested on the model's meshes):

* :func:`_neighbour_lists_numba`, a cell list compiled with numba: the points are binned in cells
  of about ``radius / 3``, and each point ``s`` scans the cells of its window whose bounding boxes
  come within ``radius`` and adds itself to the list of every point it is near; a first pass
  counts the lists, a second fills them, ``s`` in ascending order, so that every list is ascending
  without a sort, and only the output is allocated at full size (4 bytes a pair: 79 MiB at
  n = 160, R = 8 h, 20.6 M pairs; 0.31-0.69 GiB at n = 320, R = 8-12 h, 82-185 M pairs), where
  the k-d tree's query peaked near 50 bytes a pair, in Python lists
  (``benchmarks/bench_neighbour_lists.py``);
* :func:`_neighbour_lists_tree`, :meth:`scipy.spatial.cKDTree.query_ball_point` (the twin, used when
  numba is missing or the numpy kernels are selected).

**The predicate is cKDTree's, bit for bit.** scipy's ``query_ball_point`` (``ckdtree``
``query_ball_point.cxx`` with the Minkowski ``p = 2`` distance) compares *squared* distances,
``dx * dx + dy * dy <= radius * radius`` with ``dx = x_j - x_i`` (data point less query point),
and on a periodic box it wraps each difference by one branch, ``dx - lx`` if ``dx > lx / 2``,
``dx + lx`` if ``dx < -lx / 2`` (``BoxDist1D.wrap_distance``): the nearest image for points inside
the box (the value of ``dx - lx * round(dx / lx)`` except within rounding of ``|dx| = lx / 2``).
That is not ``hypot(dx, dy) <= radius``: of points placed a few ulps either side of the circle,
the two predicates disagree on a few per cent, and on every one of those cKDTree followed the
squared test (``tests/test_sim_neighbour_lists.py``), so the compiled lists make exactly that test,
with the same operations in the same order (no fused multiply-add: numba without ``fastmath`` does
not contract, nor do scipy's x86-64 wheels). Their pruning of whole cells is rigorous for that
arithmetic (a lower bound from the cell's bounding box by the same monotone rounded operations).
Like cKDTree with a ``boxsize``, a periodic box needs every point inside ``[0, lx) x [0, ly)``.

:func:`pair_distances` gives the distance of every listed pair as the continuum backend computes
it (nearest image by ``d - l * round(d / l)``, the operations of
:func:`mcepm.sim.periodic_kernel._nearest_image`, then ``hypot``; numba's ``np.hypot`` calls the C
library's ``hypot``, as numpy's does, bit-identical, tested), float64, for a range of the pairs, so
that a caller can bound its memory by chunks.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

try:
    import numba
except ImportError:  # the cKDTree twin gives the same lists
    numba = None

#: Cells per ``radius`` along each axis of the compiled cell list (cells of about ``radius / 3``;
#: fewer candidates per list than cells of ``radius``, more cells to visit).
CELLS_PER_RADIUS = 3


def _box(box) -> tuple[float, float, bool]:
    """``(lx, ly, periodic)`` of an optional box ``(lx, ly)`` (``(0, 0, False)`` for None)."""
    if box is None:
        return 0.0, 0.0, False
    lx, ly = (float(side) for side in box)
    if not (lx > 0.0 and ly > 0.0 and np.isfinite(lx) and np.isfinite(ly)):
        raise ValueError(f"box sides must be positive and finite, got {box!r}")
    return lx, ly, True


def _checked_points(points, periodic: bool, lx: float, ly: float) -> np.ndarray:
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"points must have shape (n, 2), got {points.shape}")
    if points.shape[0] >= 2**31:
        raise ValueError("the lists index points by int32: at most 2**31 - 1 points")
    if not np.isfinite(points).all():
        raise ValueError("points must be finite")
    if periodic and (
        (points < 0.0).any() or (points[:, 0] >= lx).any() or (points[:, 1] >= ly).any()
    ):
        raise ValueError("points of a periodic box must lie in [0, lx) x [0, ly)")
    return points


def _neighbour_lists_tree(points, radius: float, box=None, tree=None):
    """The twin of :func:`neighbour_lists`: :meth:`scipy.spatial.cKDTree.query_ball_point`.

    Parameters
    ----------
    points : ndarray, shape ``(n, 2)``
        The points (in the box when ``box`` is given).
    radius : float
        Largest distance of a neighbour.
    box : tuple of float or None
        ``(lx, ly)`` of a periodic box, or None.
    tree : scipy.spatial.cKDTree or None
        A tree of ``points`` (with ``boxsize = box``) if already built.

    Returns
    -------
    offsets : ndarray, shape ``(n + 1,)``, int64
    indices : ndarray, shape ``(pairs,)``, int32
    """
    if tree is None:
        lx, ly, periodic = _box(box)
        points = _checked_points(points, periodic, lx, ly)
        tree = cKDTree(points, boxsize=np.array([lx, ly]) if periodic else None)
    lists = tree.query_ball_point(points, r=radius, return_sorted=True)
    counts = np.fromiter((len(items) for items in lists), dtype=np.int64, count=len(lists))
    offsets = np.concatenate([[0], np.cumsum(counts)])
    indices = np.fromiter(
        (j for items in lists for j in items), dtype=np.int32, count=int(offsets[-1])
    )
    return offsets, indices


def _pair_distances_numpy(points, offsets, indices, lx, ly, periodic, start, stop):
    """The twin of the compiled pair distances (the continuum backend's arithmetic)."""
    sources = np.searchsorted(offsets, np.arange(start, stop), side="right") - 1
    separation = points[indices[start:stop]] - points[sources]
    if periodic:
        for axis, length in enumerate((lx, ly)):
            d = separation[:, axis]
            separation[:, axis] = d - length * np.round(d / length)
    return np.hypot(separation[:, 0], separation[:, 1])


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _wrap(d, half, full):
        """cKDTree's ``BoxDist1D.wrap_distance`` (one branch; points inside the box)."""
        if d < -half:
            return full + d
        if d > half:
            return d - full
        return d

    @numba.njit(cache=True, nogil=True)
    def _axis_bound(q, low, high, periodic, half, full):
        """A lower bound of ``|wrap(x - q)|`` over ``x`` in ``[low, high]``, in the rounded
        arithmetic of the point test (monotone operations: the tent ``|wrap|`` on an interval
        is smallest at an end, or 0 where the interval holds ``q``)."""
        a = low - q
        b = high - q
        if a <= 0.0 and b >= 0.0:
            return 0.0
        if periodic:
            return min(abs(_wrap(a, half, full)), abs(_wrap(b, half, full)))
        return min(abs(a), abs(b))

    @numba.njit(cache=True, nogil=True)
    def _axis_cells(cell, reach, count, periodic, out):
        """The cell indices of the window ``cell - reach .. cell + reach`` along an axis of
        ``count`` cells into ``out``: wrapped and each once when periodic, clipped otherwise;
        returns how many."""
        size = 0
        if periodic and 2 * reach + 1 >= count:
            for c in range(count):
                out[size] = c
                size += 1
        elif periodic:
            for o in range(-reach, reach + 1):
                out[size] = (cell + o) % count
                size += 1
        else:
            for c in range(max(cell - reach, 0), min(cell + reach, count - 1) + 1):
                out[size] = c
                size += 1
        return size

    @numba.njit(cache=True, nogil=True)
    def _pass(
        points,
        radius2,
        periodic,
        lx,
        ly,
        n_x,
        n_y,
        reach_x,
        reach_y,
        cell_of,
        cell_start,
        cell_points,
        bounds,
        cursor,
        indices,
        fill,
    ):
        """Every point ``s`` in ascending order is added to the list of each point ``i`` it lies
        within the radius of: counted (``fill`` False: ``cursor[i] += 1`` from 0) or written
        (``fill`` True: at ``cursor[i]``, from the list's start), so that each list comes out
        ascending without a sort. ``i``'s test is the one its own query makes in cKDTree
        (``d = x_s - x_i``), so the lists are cKDTree's even where the predicate's symmetry
        would need the rounding to be symmetric (it is)."""
        half_x = 0.5 * lx
        half_y = 0.5 * ly
        window_x = np.empty(n_x, dtype=np.int64)
        window_y = np.empty(n_y, dtype=np.int64)
        for s in range(points.shape[0]):
            sx = points[s, 0]
            sy = points[s, 1]
            cell = cell_of[s]
            size_x = _axis_cells(cell % n_x, reach_x, n_x, periodic, window_x)
            size_y = _axis_cells(cell // n_x, reach_y, n_y, periodic, window_y)
            for wy in range(size_y):
                cy = window_y[wy]
                for wx in range(size_x):
                    c = cy * n_x + window_x[wx]
                    first = cell_start[c]
                    last = cell_start[c + 1]
                    if first == last:
                        continue
                    bx = _axis_bound(sx, bounds[c, 0], bounds[c, 1], periodic, half_x, lx)
                    by = _axis_bound(sy, bounds[c, 2], bounds[c, 3], periodic, half_y, ly)
                    if bx * bx + by * by > radius2:
                        continue
                    for slot in range(first, last):
                        i = cell_points[slot]
                        dx = sx - points[i, 0]
                        dy = sy - points[i, 1]
                        if periodic:
                            dx = _wrap(dx, half_x, lx)
                            dy = _wrap(dy, half_y, ly)
                        if dx * dx + dy * dy <= radius2:
                            if fill:
                                indices[cursor[i]] = s
                            cursor[i] += 1

    @numba.njit(cache=True, nogil=True)
    def _neighbour_lists_numba(points, radius, lx, ly, periodic):
        """The compiled cell list of :func:`neighbour_lists` (arguments checked there)."""
        n = points.shape[0]
        radius2 = radius * radius
        if periodic:
            x0 = 0.0
            y0 = 0.0
            span_x = lx
            span_y = ly
        else:
            x0 = points[:, 0].min() if n else 0.0
            y0 = points[:, 1].min() if n else 0.0
            span_x = (points[:, 0].max() - x0) if n else 0.0
            span_y = (points[:, 1].max() - y0) if n else 0.0
        # cells of about radius / CELLS_PER_RADIUS, at most about 2 n of them in all
        target = radius / CELLS_PER_RADIUS
        floor_side = np.sqrt(max(span_x * span_y, 1e-300) / max(2 * n, 1))
        if not target > floor_side:
            target = floor_side
        n_x = 1
        n_y = 1
        if target > 0.0:
            n_x = max(1, int(min(span_x / target, 2.0 * n + 1.0)))
            n_y = max(1, int(min(span_y / target, 2.0 * n + 1.0)))
        width_x = span_x / n_x if span_x > 0.0 else 1.0
        width_y = span_y / n_y if span_y > 0.0 else 1.0
        # the window reaches every cell a point within the radius can be binned in (+1 for the
        # rounding of the binning and of the distance)
        reach_x = int(min(np.ceil(radius / width_x) + 1.0, n_x))
        reach_y = int(min(np.ceil(radius / width_y) + 1.0, n_y))
        n_cells = n_x * n_y
        cell_of = np.empty(n, dtype=np.int64)
        cell_start = np.zeros(n_cells + 1, dtype=np.int64)
        for i in range(n):
            cx = min(max(int((points[i, 0] - x0) / width_x), 0), n_x - 1)
            cy = min(max(int((points[i, 1] - y0) / width_y), 0), n_y - 1)
            cell_of[i] = cy * n_x + cx
            cell_start[cell_of[i] + 1] += 1
        for c in range(n_cells):
            cell_start[c + 1] += cell_start[c]
        # points by cell, ascending within each (a stable counting sort), and the cells' boxes
        cell_points = np.empty(n, dtype=np.int32)
        cursor = cell_start[:-1].copy()
        bounds = np.empty((n_cells, 4))
        bounds[:, 0] = np.inf
        bounds[:, 1] = -np.inf
        bounds[:, 2] = np.inf
        bounds[:, 3] = -np.inf
        for i in range(n):
            c = cell_of[i]
            cell_points[cursor[c]] = i
            cursor[c] += 1
            bounds[c, 0] = min(bounds[c, 0], points[i, 0])
            bounds[c, 1] = max(bounds[c, 1], points[i, 0])
            bounds[c, 2] = min(bounds[c, 2], points[i, 1])
            bounds[c, 3] = max(bounds[c, 3], points[i, 1])
        offsets = np.zeros(n + 1, dtype=np.int64)
        cursor = np.zeros(n, dtype=np.int64)
        indices = np.empty(0, dtype=np.int32)
        for fill in (False, True):
            if fill:
                for i in range(n):
                    offsets[i + 1] = offsets[i] + cursor[i]
                cursor[:] = offsets[:-1]
                indices = np.empty(offsets[n], dtype=np.int32)
            _pass(
                points,
                radius2,
                periodic,
                lx,
                ly,
                n_x,
                n_y,
                reach_x,
                reach_y,
                cell_of,
                cell_start,
                cell_points,
                bounds,
                cursor,
                indices,
                fill,
            )
        return offsets, indices

    @numba.njit(cache=True, nogil=True)
    def _pair_distances_numba(points, offsets, indices, lx, ly, periodic, start, stop):
        """The compiled :func:`pair_distances` (the numpy twin's operations, in its order)."""
        out = np.empty(stop - start)
        if stop <= start:
            return out
        source = np.searchsorted(offsets, start, side="right") - 1
        for p in range(start, stop):
            while offsets[source + 1] <= p:
                source += 1
            j = indices[p]
            dx = points[j, 0] - points[source, 0]
            dy = points[j, 1] - points[source, 1]
            if periodic:
                dx = dx - lx * np.rint(dx / lx)
                dy = dy - ly * np.rint(dy / ly)
            out[p - start] = np.hypot(dx, dy)
        return out


def _use_numba() -> bool:
    from mcepm.sim import kernels

    return numba is not None and kernels.implementation == "numba"


def neighbour_lists(points, radius: float, box=None, *, tree=None):
    """The points within ``radius`` of each point, as CSR lists (see the module docstring).

    Parameters
    ----------
    points : ndarray, shape ``(n, 2)``
        The points; inside ``[0, lx) x [0, ly)`` when ``box`` is given.
    radius : float
        Largest distance of a neighbour (``distance <= radius``, squared as cKDTree compares).
    box : tuple of float or None
        ``(lx, ly)``: distances to the nearest periodic image; None: no wrap.
    tree : scipy.spatial.cKDTree or None
        A tree of ``points`` with ``boxsize = box``, used by the cKDTree twin only (when numba is
        missing or the numpy kernels are selected, :func:`mcepm.sim.kernels.select`).

    Returns
    -------
    offsets : ndarray, shape ``(n + 1,)``, int64
        Point ``i``'s neighbours are ``indices[offsets[i]:offsets[i + 1]]``.
    indices : ndarray, shape ``(pairs,)``, int32
        The neighbours, ascending within each list (each list holds its own point).

    Raises
    ------
    ValueError
        Points not of shape ``(n, 2)`` or not finite, outside a periodic box, a box side not
        positive, or a radius negative or nan.
    """
    lx, ly, periodic = _box(box)
    radius = float(radius)
    if not radius >= 0.0:  # cKDTree would take a negative radius as its absolute value
        raise ValueError(f"radius must be >= 0, got {radius!r}")
    if not _use_numba():
        return _neighbour_lists_tree(points, radius, box, tree)
    points = _checked_points(points, periodic, lx, ly)
    return _neighbour_lists_numba(points, radius, lx, ly, periodic)


def pair_distances(points, offsets, indices, box=None, start: int = 0, stop: int | None = None):
    """Distances of the listed pairs ``start:stop`` (all by default), float64.

    For pair ``p`` of point ``i``'s list (``offsets[i] <= p < offsets[i + 1]``, ``j = indices[p]``):
    ``hypot`` of ``points[j] - points[i]`` with each component taken to its nearest image by
    ``d - l * round(d / l)`` when ``box`` is given, the operations of
    :func:`mcepm.sim.periodic_kernel._nearest_image` and ``numpy.hypot`` (bit-identical, tested).

    Parameters
    ----------
    points : ndarray, shape ``(n, 2)``
    offsets : ndarray, shape ``(n + 1,)``, int64
    indices : ndarray, shape ``(pairs,)``, int32
        Lists as :func:`neighbour_lists` returns them.
    box : tuple of float or None
        ``(lx, ly)`` of a periodic box, or None.
    start, stop : int
        The range of pairs (``stop`` None: ``pairs``).

    Returns
    -------
    ndarray, shape ``(stop - start,)``, float64
    """
    lx, ly, periodic = _box(box)
    points = np.ascontiguousarray(points, dtype=np.float64)
    offsets = np.ascontiguousarray(offsets, dtype=np.int64)
    indices = np.ascontiguousarray(indices, dtype=np.int32)
    stop = indices.size if stop is None else int(stop)
    start = int(start)
    if not 0 <= start <= stop <= indices.size:
        raise ValueError(f"pair range {start}:{stop} outside 0:{indices.size}")
    if _use_numba():
        return _pair_distances_numba(points, offsets, indices, lx, ly, periodic, start, stop)
    return _pair_distances_numpy(points, offsets, indices, lx, ly, periodic, start, stop)
