"""Voronoi (nearest-centroid, periodic) interpolation of activity onto a grid."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.observables.density import (
    NearestElementMap,
    activity_density,
    density_fluctuation,
)

from strategies_validation import examples, seeds


def brute_force_nearest(centroids, box, shape):
    """Nearest centroid of every cell centre by explicit minimum-image distances, (ny, nx)."""
    lx, ly = box
    ny, nx = shape
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * lx / nx, (np.arange(ny) + 0.5) * ly / ny)
    dx = gx[..., None] - centroids[:, 0]
    dy = gy[..., None] - centroids[:, 1]
    dx -= lx * np.round(dx / lx)
    dy -= ly * np.round(dy / ly)
    return np.argmin(dx**2 + dy**2, axis=-1)


@examples(40)
@given(
    seed=seeds,
    n_el=st.integers(2, 25),
    lx=st.floats(0.5, 3.0),
    ly=st.floats(0.5, 3.0),
    nx=st.integers(4, 40),
    ny=st.integers(4, 40),
)
def test_map_matches_brute_force_minimum_image(seed, n_el, lx, ly, nx, ny):
    rng = np.random.default_rng(seed)
    centroids = rng.random((n_el, 2)) * [lx, ly]
    expected = brute_force_nearest(centroids, (lx, ly), (ny, nx))
    if np.unique(expected).size < n_el:
        with pytest.raises(ValueError, match="too coarse"):
            NearestElementMap.build(centroids, (lx, ly), (ny, nx))
        return
    emap = NearestElementMap.build(centroids, (lx, ly), (ny, nx))
    np.testing.assert_array_equal(emap.index, expected)
    activity = rng.integers(0, 4, n_el)
    areas = rng.uniform(0.5, 2.0, n_el)
    rho = activity_density(emap, activity, areas)
    np.testing.assert_allclose(rho, (activity / areas)[expected], rtol=1e-15)


def test_nearest_element_across_the_periodic_boundary():
    # cell centres at x = 0.05 + 0.1 i; the last one (x = 0.95) is 0.1 from the centroid at
    # x = 0.05 through the boundary but 0.35 from the one at x = 0.6
    centroids = np.array([[0.05, 0.5], [0.6, 0.5]])
    emap = NearestElementMap.build(centroids, (1.0, 1.0), (2, 10))
    assert emap.index[0, -1] == 0
    assert emap.index[0, 4] == 1  # x = 0.45: 0.15 from element 1, 0.4 from element 0


def test_equal_area_default_conserves_total_activity_on_a_commensurate_lattice():
    # 4 x 5 centroids at the centres of 4 x 5 blocks of a 12 x 20 grid: every element owns 12
    # cells, equal to its true area, so sum(rho) * cell_area equals the total activity exactly
    lx, ly = 2.0, 1.5
    cx, cy = np.meshgrid((np.arange(5) + 0.5) * lx / 5, (np.arange(4) + 0.5) * ly / 4)
    centroids = np.column_stack([cx.ravel(), cy.ravel()])
    emap = NearestElementMap.build(centroids, (lx, ly), (12, 20))
    assert np.all(np.bincount(emap.index.ravel()) == 12)
    active = np.zeros(20, dtype=bool)
    active[[0, 7, 13]] = True
    rho = activity_density(emap, active)
    assert rho.sum() * emap.cell_area == pytest.approx(3.0, rel=1e-12)
    assert rho.max() == pytest.approx(20 / (lx * ly), rel=1e-12)
    assert emap.x[0] == pytest.approx(0.05) and emap.y[-1] == pytest.approx(1.5 - 0.0625)


def test_fluctuation_has_zero_mean_per_field():
    rng = np.random.default_rng(3)
    fields = rng.random((3, 6, 8)) + np.array([0.0, 5.0, -2.0])[:, None, None]
    delta = density_fluctuation(fields)
    assert delta.shape == fields.shape
    np.testing.assert_allclose(delta.mean(axis=(1, 2)), 0.0, atol=1e-14)
    np.testing.assert_allclose(density_fluctuation(fields + 7.0), delta, atol=1e-14)
    np.testing.assert_allclose(density_fluctuation(fields[2]), delta[2], atol=1e-14)


def test_map_is_frozen():
    emap = NearestElementMap.build(np.array([[0.2, 0.2], [0.7, 0.7]]), (1.0, 1.0), (4, 4))
    with pytest.raises(ValueError):
        emap.index[0, 0] = 1
    with pytest.raises(AttributeError):
        emap.n_elements = 3


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"centroids": [[1.2, 0.5]]}, "centroids"),
        ({"centroids": [[0.5, -0.1]]}, "centroids"),
        ({"centroids": [[0.5, np.nan]]}, "centroids"),
        ({"centroids": [0.5, 0.5]}, "centroids"),
        ({"box": (1.0, 0.0)}, "box"),
        ({"shape": (1, 8)}, "shape"),
        ({"shape": (4.5, 8)}, "shape"),
        ({"centroids": [[0.48, 0.5], [0.5, 0.5], [0.52, 0.5]], "shape": (4, 4)}, "shape"),
    ],
)
def test_build_rejects_invalid_input(kwargs, name):
    args = {"centroids": [[0.25, 0.5], [0.75, 0.5]], "box": (1.0, 1.0), "shape": (8, 8)} | kwargs
    with pytest.raises(ValueError, match=rf"^{name}"):
        NearestElementMap.build(args["centroids"], args["box"], args["shape"])


@pytest.mark.parametrize(
    ("activity", "areas", "name"),
    [
        ([1.0, 2.0, 3.0], None, "activity"),
        ([1.0, -1.0], None, "activity"),
        ([1.0, np.inf], None, "activity"),
        ([1.0, 1.0], [1.0, 0.0], "areas"),
        ([1.0, 1.0], [1.0], "areas"),
    ],
)
def test_density_rejects_invalid_input(activity, areas, name):
    emap = NearestElementMap.build(np.array([[0.25, 0.5], [0.75, 0.5]]), (1.0, 1.0), (8, 8))
    with pytest.raises(ValueError, match=rf"^{name}"):
        activity_density(emap, activity, areas)
