"""Periodic irregular mesh: conformity, quality, reproducibility and input validation."""

import numpy as np
import pytest

from mcepm.sim.mesh import PeriodicMesh, build_periodic_mesh
from mcepm.sim.mesh_checks import check_conformity, element_angles_deg, mesh_quality


def _mesh(n, seed=0, **kwargs):
    return build_periodic_mesh(n, rng=np.random.default_rng(seed), **kwargs)


@pytest.fixture(scope="module")
def mesh_80():
    return _mesh(80)


@pytest.mark.parametrize(
    "n, lx, ly", [(8, 1.0, 1.0), (16, 1.0, 1.0), (40, 1.0, 1.0), (24, 1.5, 1.0), (20, 0.5, 2.0)]
)
def test_mesh_is_a_conforming_periodic_tiling(n, lx, ly):
    mesh = _mesh(n, lx=lx, ly=ly)
    check_conformity(mesh)
    assert mesh.n_el == 2 * mesh.n_nodes
    assert np.all((mesh.nodes >= 0) & (mesh.nodes < mesh.box))
    assert np.all((mesh.centroids() >= 0) & (mesh.centroids() < mesh.box))
    assert set(np.unique(mesh.shifts)) <= {-1, 0, 1}
    assert mesh.h == pytest.approx(np.sqrt(lx * ly) / n, rel=0.05)


def test_square_mesh_has_2n2_triangles_and_exact_area(mesh_80):
    check_conformity(mesh_80)
    assert mesh_80.n_el == 2 * 80**2
    assert mesh_80.h == pytest.approx(1.0 / 80)
    assert np.sum(mesh_80.areas()) == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("n", [40, 80])
def test_mesh_quality_is_good_and_not_crystalline(n, mesh_80):
    quality = mesh_quality(mesh_80 if n == 80 else _mesh(n))
    assert quality.n_el == 2 * n * n
    assert quality.min_angle_deg > 20.0
    assert quality.mean_min_angle_deg > 45.0
    assert quality.six_fold_fraction < 0.75
    assert quality.area_max_over_min < 10.0
    assert quality.area_cv < 0.3


def test_angles_sum_to_180():
    angles = element_angles_deg(_mesh(16))
    assert np.allclose(angles.sum(axis=1), 180.0, rtol=0, atol=1e-10)


def test_vertex_positions_follow_shifts():
    mesh = _mesh(16)
    expected = mesh.nodes[mesh.triangles] + mesh.shifts * np.array([mesh.lx, mesh.ly])
    assert np.array_equal(mesh.vertex_positions(), expected)


def test_same_seed_gives_bit_identical_mesh_and_other_seed_does_not():
    first, second, other = _mesh(24, seed=7), _mesh(24, seed=7), _mesh(24, seed=8)
    for name in ("nodes", "triangles", "shifts"):
        assert np.array_equal(getattr(first, name), getattr(second, name))
    assert not np.array_equal(first.nodes, other.nodes)


def test_mesh_arrays_are_read_only():
    mesh = _mesh(8)
    with pytest.raises(ValueError):
        mesh.nodes[0, 0] = 0.5


def _replace(mesh, triangles, shifts, nodes=None):
    return PeriodicMesh(mesh.nodes if nodes is None else nodes, triangles, shifts, mesh.lx, mesh.ly)


def test_conformity_check_detects_a_flipped_element():
    mesh = _mesh(12)
    triangles = mesh.triangles.copy()
    triangles[0] = triangles[0, ::-1]
    shifts = mesh.shifts.copy()
    shifts[0] = shifts[0, ::-1]
    with pytest.raises(ValueError, match="non-positive signed area"):
        check_conformity(_replace(mesh, triangles, shifts))


def test_conformity_check_detects_a_missing_element():
    mesh = _mesh(12)
    with pytest.raises(ValueError, match="total element area"):
        check_conformity(_replace(mesh, mesh.triangles[1:], mesh.shifts[1:]))


def test_conformity_check_detects_a_hanging_node():
    """Split one interior triangle at an edge midpoint without splitting its neighbour: areas stay
    exact but the two half edges and the neighbour's edge are unmatched."""
    mesh = _mesh(12)
    element = int(np.flatnonzero(np.all(mesh.shifts == 0, axis=(1, 2)))[0])
    a, b, c = mesh.triangles[element]
    nodes = np.vstack([mesh.nodes, 0.5 * (mesh.nodes[a] + mesh.nodes[b])])
    m = len(nodes) - 1
    triangles = np.vstack([np.delete(mesh.triangles, element, axis=0), [[a, m, c], [m, b, c]]])
    shifts = np.concatenate(
        [np.delete(mesh.shifts, element, axis=0), np.zeros((2, 3, 2), dtype=np.int64)]
    )
    broken = _replace(mesh, triangles, shifts, nodes)
    with pytest.raises(ValueError, match="single triangle"):
        check_conformity(broken)


def test_conformity_check_detects_a_wrapped_element():
    mesh = _mesh(12)
    shifts = mesh.shifts.copy()
    shifts[0, 0, 0] += 1
    shifts[0, 1, 0] += 1
    with pytest.raises(ValueError, match="signed area|total element area|half the box"):
        check_conformity(_replace(mesh, mesh.triangles, shifts))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(n=7), "n"),
        (dict(n=8.5), "n"),
        (dict(n=True), "n"),
        (dict(n=16, lx=0.0), "lx"),
        (dict(n=16, lx=float("inf")), "lx"),
        (dict(n=16, ly=-1.0), "ly"),
        (dict(n=16, smoothing_sweeps=-1), "smoothing_sweeps"),
        (dict(n=16, lx=10.0, ly=0.1), "aspect ratio"),
    ],
)
def test_invalid_build_parameters_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        build_periodic_mesh(rng=np.random.default_rng(0), **kwargs)


def test_rng_must_be_a_generator():
    with pytest.raises(TypeError, match="rng"):
        build_periodic_mesh(16, rng=0)


@pytest.mark.parametrize(
    "field, value, name",
    [
        ("nodes", np.full((4, 2), 1.5), "nodes"),
        ("nodes", np.zeros((4, 3)), "nodes"),
        ("triangles", np.array([[0, 1, 9]]), "triangles"),
        ("triangles", np.array([[0.0, 1.0, 2.0]]), "triangles"),
        ("shifts", np.zeros((2, 3, 2), dtype=int), "shifts"),
        ("lx", 0.0, "lx"),
    ],
)
def test_invalid_mesh_arrays_raise_value_error_naming_them(field, value, name):
    arrays = dict(
        nodes=np.array([[0.1, 0.1], [0.6, 0.1], [0.1, 0.6], [0.6, 0.6]]),
        triangles=np.array([[0, 1, 2]]),
        shifts=np.zeros((1, 3, 2), dtype=int),
    )
    arrays[field] = value
    with pytest.raises(ValueError, match=name):
        PeriodicMesh(**arrays)
