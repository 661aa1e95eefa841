"""Correlation maps S(r) and C(r, d_eps): FFT against direct sums, conventions, averaging."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.observables.correlation import (
    CorrelationMap,
    average_maps,
    density_correlation,
    lag_axes,
    strain_window_pairs,
    two_time_correlation,
)

from strategies_validation import examples, seeds


def direct_cross(early, late):
    """(1/N) sum_r' early(r') late(r' + r) by explicit loops, indexed by integer lag (jy, jx)
    with jx in [-nx//2, nx - nx//2) (the centred order)."""
    ny, nx = early.shape
    out = np.empty((ny, nx))
    for iy, jy in enumerate(range(-(ny // 2), ny - ny // 2)):
        for ix, jx in enumerate(range(-(nx // 2), nx - nx // 2)):
            out[iy, ix] = np.mean(early * np.roll(late, (-jy, -jx), axis=(0, 1)))
    return out


@examples(30)
@given(seed=seeds, ny=st.integers(2, 7), nx=st.integers(2, 7))
def test_fft_correlations_match_direct_sums(seed, ny, nx):
    rng = np.random.default_rng(seed)
    box = (2.0, 3.0)
    a, b = rng.random((2, ny, nx))
    c = two_time_correlation(a, b, box)
    np.testing.assert_allclose(c.values, direct_cross(a, b), atol=1e-12)
    da, db = a - a.mean(), b - b.mean()
    cc = two_time_correlation(a, b, box, connected=True)
    np.testing.assert_allclose(cc.values, direct_cross(da, db), atol=1e-12)
    s = density_correlation(a, box)
    np.testing.assert_allclose(s.values, direct_cross(da, da), atol=1e-12)
    x, y = lag_axes((ny, nx), box)
    np.testing.assert_allclose(c.x, x)
    np.testing.assert_allclose(c.y, y)
    assert c.values[ny // 2, nx // 2] == pytest.approx(np.mean(a * b))
    assert s.values[ny // 2, nx // 2] == pytest.approx(np.var(a))


def test_lag_axes_put_zero_lag_at_the_centre():
    x, y = lag_axes((5, 8), (4.0, 2.5))
    np.testing.assert_allclose(x, 0.5 * np.arange(-4, 4))
    np.testing.assert_allclose(y, 0.5 * np.arange(-2, 3))


def test_lag_points_from_early_to_late_event():
    # the late field is the early one moved by (+3 cells in x, -2 cells in y): C peaks there
    rng = np.random.default_rng(0)
    early = rng.random((16, 20)) ** 8
    late = np.roll(early, (-2, 3), axis=(0, 1))
    c = two_time_correlation(early, late, (20.0, 16.0), connected=True)
    iy, ix = np.unravel_index(np.argmax(c.values), c.values.shape)
    assert (c.x[ix], c.y[iy]) == (3.0, -2.0)


def test_raw_and_connected_two_time_correlations_differ_by_the_product_of_means():
    rng = np.random.default_rng(1)
    early = rng.random((4, 8, 6)) * np.arange(1, 5)[:, None, None]
    late = rng.random((4, 8, 6))
    raw = two_time_correlation(early, late, (1.0, 1.0))
    conn = two_time_correlation(early, late, (1.0, 1.0), connected=True)
    offset = np.mean(early.mean(axis=(1, 2)) * late.mean(axis=(1, 2)))
    np.testing.assert_allclose(raw.values - conn.values, offset, atol=1e-12)
    assert raw.n_samples == conn.n_samples == 4


def test_average_maps_weights_by_samples_and_equals_pooling():
    rng = np.random.default_rng(2)
    fields = rng.random((5, 8, 8))
    pooled = density_correlation(fields, (1.0, 1.0))
    parts = [density_correlation(f, (1.0, 1.0)) for f in (fields[:2], fields[2:])]
    avg = average_maps(parts)
    np.testing.assert_allclose(avg.values, pooled.values, atol=1e-14)
    assert avg.n_samples == 5
    repeated = average_maps([parts[0], parts[0], parts[1]])
    expected = (4 * parts[0].values + 3 * parts[1].values) / 7
    np.testing.assert_allclose(repeated.values, expected, atol=1e-14)


def test_average_maps_rejects_mismatched_axes():
    a = density_correlation(np.random.default_rng(0).random((8, 8)), (1.0, 1.0))
    b = density_correlation(np.random.default_rng(1).random((8, 8)), (2.0, 1.0))
    with pytest.raises(ValueError, match="^maps"):
        average_maps([a, b])
    with pytest.raises(ValueError, match="^maps"):
        average_maps([])


def test_strain_window_pairs_regular_snapshots():
    strains = np.arange(100.0)  # in units of the snapshot spacing
    pairs = strain_window_pairs(strains, 5.0, 25.0, 70.0, tolerance=1e-9)
    np.testing.assert_array_equal(pairs[:, 0], np.arange(25, 71))
    np.testing.assert_array_equal(pairs[:, 1], np.arange(30, 76))


def test_strain_window_pairs_irregular_snapshots_take_the_nearest_partner():
    strains = np.array([0.0, 0.1, 0.18, 0.31, 0.39, 0.52, 0.6])
    pairs = strain_window_pairs(strains, 0.2, 0.05, 0.35, tolerance=0.03)
    # 0.1 -> 0.31 (0.01 off); 0.18 -> 0.39 (0.01 off); 0.31 -> 0.52 (0.01 off)
    np.testing.assert_array_equal(pairs, [[1, 3], [2, 4], [3, 5]])
    # a tighter tolerance drops them all
    with pytest.raises(ValueError, match="^strain_min, strain_max"):
        strain_window_pairs(strains, 0.2, 0.05, 0.35, tolerance=0.005)


@pytest.mark.parametrize(
    ("args", "name"),
    [
        (([0.0, 0.2, 0.1], 0.1, 0.0, 1.0, 0.01), "strains"),
        (([0.0, 0.1], 0.0, 0.0, 1.0, 0.01), "delta_strain"),
        (([0.0, 0.1], 0.1, 1.0, 0.0, 0.01), "strain_max"),
        (([0.0, 0.1], 0.1, 0.0, 1.0, -0.01), "tolerance"),
    ],
)
def test_strain_window_pairs_rejects_invalid_input(args, name):
    with pytest.raises(ValueError, match=rf"^{name}"):
        strain_window_pairs(*args)


def test_correlation_rejects_invalid_input():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="^late"):
        two_time_correlation(rng.random((8, 8)), rng.random((8, 9)), (1.0, 1.0))
    with pytest.raises(ValueError, match="^fields"):
        density_correlation(rng.random(8), (1.0, 1.0))
    with pytest.raises(ValueError, match="^fields"):
        density_correlation(np.full((4, 4), np.nan), (1.0, 1.0))
    with pytest.raises(ValueError, match="^box"):
        density_correlation(rng.random((4, 4)), (1.0, -1.0))
    with pytest.raises(ValueError, match="^values"):
        CorrelationMap(values=np.zeros((3, 4)), x=np.zeros(3), y=np.zeros(4), n_samples=1)
    with pytest.raises(ValueError, match="^n_samples"):
        CorrelationMap(values=np.zeros((3, 4)), x=np.zeros(4), y=np.zeros(3), n_samples=0)
