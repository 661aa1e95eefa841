"""Fixed-radius neighbour lists of the element centroids (mcepm.sim.neighbour_lists).

The near-field backends store one response value per listed pair, in list order, and reload them
from files by that order, so the compiled cell list must give *the same arrays* as the k-d tree
query it replaces (scipy's ``cKDTree.query_ball_point``), not merely the same sets: checked on the
model's own meshes (periodic and biaxial) at the radii the backends use and beyond half the box,
on random points, and at the boundary ``distance == radius``, where the predicate's arithmetic
decides. The pair distances must give the continuum backend's near weights bit for bit, as the
``(pairs, 2)`` separations did.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from mcepm.sim import kernels
from mcepm.sim import neighbour_lists as lists
from mcepm.sim.far_grid import nearest_image, taper
from mcepm.sim.mesh import PeriodicMesh
from mcepm.sim.model import build_mesh
from mcepm.sim.near_field import WEIGHT_CHUNK_PAIRS, centroid_tree, near_pairs, near_weights
from mcepm.sim.parameters import MeshParameters, RunParameters

needs_numba = pytest.mark.skipif(lists.numba is None, reason="numba not installed")


def _mesh(n: int, geometry: str = "periodic"):
    return build_mesh(RunParameters(mesh=MeshParameters(n=n, geometry=geometry), seed=1))


def _box(mesh):
    return (mesh.lx, mesh.ly) if isinstance(mesh, PeriodicMesh) else None


def _compiled(points, radius, box):
    lx, ly, periodic = lists._box(box)
    return lists._neighbour_lists_numba(
        np.ascontiguousarray(points, dtype=float), float(radius), lx, ly, periodic
    )


def _assert_same_lists(got, expected):
    offsets, indices = got
    assert offsets.dtype == np.int64 and indices.dtype == np.int32
    assert np.array_equal(offsets, expected[0])
    assert np.array_equal(indices, expected[1])


@pytest.fixture
def numpy_kernels():
    """Select the numpy kernels (hence the cKDTree twin) for one test, restoring the choice."""
    before = kernels.implementation
    kernels.select("numpy")
    yield
    kernels.select(before)


@needs_numba
@pytest.mark.parametrize("n", [16, 24, 48])
@pytest.mark.parametrize("radius_h", [2.0, 8.0, 12.0])
def test_compiled_lists_equal_the_kd_tree_on_periodic_meshes(n, radius_h):
    """The arrays of the cell list and of cKDTree are identical on the model's periodic meshes at
    the backends' radii (2 h to 12 h): same lengths, same neighbours, same order."""
    mesh = _mesh(n)
    tree = centroid_tree(mesh)
    radius = radius_h * mesh.h
    expected = lists._neighbour_lists_tree(tree[1], radius, tree=tree[0])
    _assert_same_lists(_compiled(tree[1], radius, _box(mesh)), expected)


@needs_numba
@pytest.mark.parametrize("n", [16, 24])
@pytest.mark.parametrize("radius_l", [0.6, 0.75])
def test_compiled_lists_equal_the_kd_tree_beyond_half_the_box(n, radius_l):
    """A radius beyond half the box (0.6 and 0.75 of its side; the farthest image is 0.71 away)
    reaches every cell of the window: each neighbour is still listed once, by its nearest image,
    as cKDTree lists it."""
    mesh = _mesh(n)
    tree = centroid_tree(mesh)
    radius = radius_l * mesh.lx
    offsets, indices = _compiled(tree[1], radius, _box(mesh))
    _assert_same_lists((offsets, indices), lists._neighbour_lists_tree(tree[1], radius, _box(mesh)))
    if radius_l == 0.75:
        assert np.all(np.diff(offsets) == mesh.n_el)  # everything, once


@needs_numba
@pytest.mark.parametrize("radius_h", [2.0, 8.0, 12.0])
def test_compiled_lists_equal_the_kd_tree_on_the_biaxial_sample(radius_h):
    """On the biaxial rectangle nothing wraps: the lists equal cKDTree's without a box."""
    mesh = _mesh(16, "biaxial")
    centroids = mesh.centroids()
    radius = radius_h * mesh.h
    _assert_same_lists(
        _compiled(centroids, radius, None), lists._neighbour_lists_tree(centroids, radius)
    )


def test_near_pairs_are_the_same_with_either_implementation(numpy_kernels):
    """``near_pairs`` follows the kernels' selection (the cKDTree twin with the numpy kernels,
    the cell list with numba) and gives the same arrays either way, with or without a tree."""
    mesh = _mesh(24)
    radius = 8.0 * mesh.h
    twin = near_pairs(mesh, radius)
    _assert_same_lists(near_pairs(mesh, radius, centroid_tree(mesh)), twin)
    if lists.numba is not None:
        kernels.select("numba")
        _assert_same_lists(near_pairs(mesh, radius), twin)
        _assert_same_lists(near_pairs(mesh, radius, centroid_tree(mesh)), twin)


def _ring(rng, centre, radius, count):
    """``count`` points at ``radius`` from ``centre`` in random directions, each coordinate moved
    by -3 to 3 ulps, so that about half lie on either side of the circle in rounded arithmetic."""
    angle = rng.uniform(0.0, 2.0 * np.pi, count)
    points = centre + radius * np.column_stack([np.cos(angle), np.sin(angle)])
    return points + rng.integers(-3, 4, points.shape) * np.spacing(points)


@needs_numba
@pytest.mark.parametrize("periodic", [False, True])
def test_the_boundary_is_cktrees_squared_distance_test(periodic):
    """At ``distance == radius`` the lists follow cKDTree's arithmetic, ``dx*dx + dy*dy <= r*r``
    (each difference wrapped by one branch on a box), which is not ``hypot(dx, dy) <= r``: on
    points a few ulps from the circle the two predicates disagree on many points, cKDTree agrees
    with the squared one on all of them, and the cell list equals cKDTree."""
    rng = np.random.default_rng(0)
    length = 1.0
    differing = 0
    for _ in range(20):
        radius = rng.uniform(0.01, 0.2)
        centre = np.array([rng.uniform(0.0, 0.05), rng.uniform(0.0, 1.0)])
        points = _ring(rng, centre, radius, 2000)
        if periodic:
            points = np.mod(points, length)
            points[points >= length] -= length
        points = np.vstack([centre, points])
        box = (length, length) if periodic else None
        tree = cKDTree(points, boxsize=[length, length] if periodic else None)
        inside = np.zeros(len(points), dtype=bool)
        inside[tree.query_ball_point(points[0], radius)] = True
        d = points - points[0]
        if periodic:
            d = np.where(d > 0.5 * length, d - length, np.where(d < -0.5 * length, d + length, d))
        squared = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= radius * radius
        assert np.array_equal(inside, squared)
        differing += int(np.count_nonzero(squared != (np.hypot(d[:, 0], d[:, 1]) <= radius)))
        offsets, indices = _compiled(points, radius, box)
        assert np.array_equal(indices[: offsets[1]], np.flatnonzero(inside))
        _assert_same_lists((offsets, indices), lists._neighbour_lists_tree(points, radius, box))
    assert differing > 100


@needs_numba
@settings(max_examples=60, deadline=None)
@given(
    count=st.integers(1, 300),
    radius=st.floats(0.0, 1.5),
    periodic=st.booleans(),
    aspect=st.floats(0.25, 4.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_compiled_lists_equal_the_kd_tree_on_random_points(count, radius, periodic, aspect, seed):
    """Any points, radius (0 included: only coincident points) and box shape: the same arrays.
    Points are rounded to a coarse grid so that coincident points and exact ties occur."""
    rng = np.random.default_rng(seed)
    box = (1.0, aspect)
    points = np.round(rng.uniform(0.0, 1.0, (count, 2)) * 64.0) / 64.0 * np.array(box)
    if periodic:
        points = np.mod(points, box)
    got = _compiled(points, radius, box if periodic else None)
    _assert_same_lists(got, lists._neighbour_lists_tree(points, radius, box if periodic else None))


@pytest.mark.parametrize("implementation", ["numba", "numpy"])
def test_bad_points_boxes_and_radii_are_refused_by_either_implementation(implementation):
    """Points outside the periodic box are refused, as cKDTree with a ``boxsize`` refuses them
    (the cell list bins by position in the box); so are a box side that is not positive and a
    negative or nan radius (cKDTree would take ``-r`` for ``r``)."""
    if implementation == "numba" and lists.numba is None:
        pytest.skip("numba not installed")
    before = kernels.implementation
    kernels.select(implementation)
    try:
        with pytest.raises(ValueError, match=r"box|\[0, lx\)"):
            lists.neighbour_lists(np.array([[0.5, 1.0]]), 0.1, (1.0, 1.0))
        with pytest.raises(ValueError, match="positive"):
            lists.neighbour_lists(np.array([[0.5, 0.5]]), 0.1, (0.0, 1.0))
        for radius in (-0.1, float("nan")):
            with pytest.raises(ValueError, match="radius"):
                lists.neighbour_lists(np.array([[0.5, 0.5]]), radius)
    finally:
        kernels.select(before)


def _separation_distances(mesh, offsets, indices):
    """The distances the continuum backend computed before the compiled pair distances: the
    ``(pairs, 2)`` separations, ``nearest_image`` per axis, then ``numpy.hypot``."""
    centroids = mesh.centroids()
    sources = np.repeat(np.arange(mesh.n_el), np.diff(offsets))
    separation = centroids[indices] - centroids[sources]
    separation[:, 0] = nearest_image(separation[:, 0], mesh.lx)
    separation[:, 1] = nearest_image(separation[:, 1], mesh.ly)
    return np.hypot(*separation.T)


@pytest.mark.parametrize("implementation", ["numba", "numpy"])
def test_pair_distances_and_near_weights_are_bit_identical_to_the_separations(implementation):
    """The pair distances (compiled, and the numpy twin), whole and in chunks that split lists,
    equal the separations' ``hypot`` bit for bit, and so the float32 near weights equal
    ``(1 - taper(r)).astype(float32)`` of those: the continuum backend's stored values keep their
    bits."""
    if implementation == "numba" and lists.numba is None:
        pytest.skip("numba not installed")
    before = kernels.implementation
    kernels.select(implementation)
    try:
        mesh = _mesh(24)
        radius = 12.0 * mesh.h
        offsets, indices = near_pairs(mesh, radius)
        expected = _separation_distances(mesh, offsets, indices)
        box = (mesh.lx, mesh.ly)
        centroids = mesh.centroids()
        whole = lists.pair_distances(centroids, offsets, indices, box)
        assert whole.dtype == np.float64
        assert np.array_equal(whole.view(np.int64), expected.view(np.int64))
        cuts = [0, 1, 777, 1000, 100_003, indices.size]
        parts = [
            lists.pair_distances(centroids, offsets, indices, box, a, b)
            for a, b in zip(cuts[:-1], cuts[1:], strict=True)
        ]
        assert np.array_equal(np.concatenate(parts).view(np.int64), expected.view(np.int64))
        weights = near_weights(mesh, offsets, indices, radius)
        reference = (1.0 - taper(expected, radius)).astype(np.float32)
        assert weights.dtype == np.float32
        assert np.array_equal(weights.view(np.int32), reference.view(np.int32))
    finally:
        kernels.select(before)


def test_near_weights_in_chunks_equal_the_weights_at_once(monkeypatch):
    """Chunks of :data:`WEIGHT_CHUNK_PAIRS` pairs change no bit (a chunk a few pairs long here,
    so that the test mesh spans many chunks)."""
    mesh = _mesh(16)
    radius = 8.0 * mesh.h
    offsets, indices = near_pairs(mesh, radius)
    at_once = near_weights(mesh, offsets, indices, radius)
    assert indices.size <= WEIGHT_CHUNK_PAIRS
    monkeypatch.setattr("mcepm.sim.near_field.WEIGHT_CHUNK_PAIRS", 1001)
    assert np.array_equal(near_weights(mesh, offsets, indices, radius), at_once)
