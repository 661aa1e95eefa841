"""Angular reduction of correlation maps: bin convention, symmetries, Eshelby lobes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.angular import angular_profile, harmonic_angle
from mcepm.validation.observables.correlation import density_correlation, lag_axes
from mcepm.validation.observables.peak_fit import fit_single_peak

from strategies_validation import (
    BandGeometry,
    band_fields,
    blob_field,
    eshelby_map,
    eshelby_theta_max_deg,
    examples,
    seeds,
)


def angle_map(shape, box):
    """Folded angle (rad) of every lag of a centred map, shape (ny, nx), and the lag axes."""
    x, y = lag_axes(shape, box)
    gx, gy = np.meshgrid(x, y)
    return np.mod(np.arctan2(gy, gx), np.pi), x, y


def circular_diff_deg(a, b):
    """a - b folded into [-90, 90) degrees."""
    return (np.asarray(a) - b + 90.0) % 180.0 - 90.0


@pytest.mark.parametrize("n_bins", [36, 72])
def test_bins_are_centred_on_their_labels(n_bins):
    # The mean (doubled-angle) direction of the grid points in each bin must sit at the bin
    # label; a convention with bins [k w, (k + 1) w) would put it half a bin (w / 2) off.
    # Tolerance w / 4: halfway between the two conventions.
    theta, x, y = angle_map((96, 96), (1.0, 1.0))
    labels, mean_cos = angular_profile(np.cos(2 * theta), x, y, 0.05, 0.5, n_bins)
    _, mean_sin = angular_profile(np.sin(2 * theta), x, y, 0.05, 0.5, n_bins)
    np.testing.assert_allclose(labels, np.arange(n_bins) * 180.0 / n_bins)
    mean_dir = 0.5 * np.degrees(np.arctan2(mean_sin, mean_cos))
    assert np.max(np.abs(circular_diff_deg(mean_dir, labels))) <= 0.25 * 180.0 / n_bins


def test_profile_folds_opposite_lags_together():
    theta, x, y = angle_map((64, 48), (2.0, 1.5))
    gx, gy = np.meshgrid(x, y)
    _, odd = angular_profile(gx + gy**3, x, y, 0.1, 0.75, 48)
    np.testing.assert_allclose(odd, 0.0, atol=1e-14)
    _, const = angular_profile(np.full(theta.shape, 2.5), x, y, 0.1, 0.75, 48)
    np.testing.assert_allclose(const, 2.5, rtol=1e-14)


@examples(10)
@given(seed=seeds, n_bins=st.sampled_from([36, 72]), radial_power=st.sampled_from([0.0, 2.0]))
def test_rotating_the_field_by_90_degrees_rolls_profile_and_maxima(seed, n_bins, radial_power):
    geom = BandGeometry(m=1, k=2, lx=1.0, ly=1.0, nx=64, ny=64)
    field = band_fields(geom, 1.5 * geom.h, 0.5, 1, np.random.default_rng(seed))[0]
    rotated = np.rot90(field, k=-1)  # rotated(x, y) = field(y, -x): features turn by +90 deg
    s, s_rot = density_correlation(field, geom.box), density_correlation(rotated, geom.box)
    args = (0.1, 0.5, n_bins)
    _, p = angular_profile(s.values, s.x, s.y, *args, radial_power=radial_power)
    _, p_rot = angular_profile(s_rot.values, s_rot.x, s_rot.y, *args, radial_power=radial_power)
    scale = np.abs(p).max()
    np.testing.assert_allclose(p_rot, np.roll(p, n_bins // 2), rtol=1e-9, atol=1e-12 * scale)
    h = harmonic_angle(s.values, s.x, s.y, 0.1, 0.5, radial_power=radial_power)
    h_rot = harmonic_angle(s_rot.values, s_rot.x, s_rot.y, 0.1, 0.5, radial_power=radial_power)
    assert h_rot.theta_deg == pytest.approx(h.theta_mirror_deg - 90.0, abs=1e-6)
    assert h_rot.theta_mirror_deg == pytest.approx(h.theta_deg + 90.0, abs=1e-6)


@examples(30)
@given(
    angle=st.floats(0.0, 180.0, exclude_max=True),
    width_cells=st.floats(1.0, 2.0),
    offset=st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)),
)
def test_peak_follows_an_arbitrary_rotation_of_the_input(angle, width_cells, offset):
    # One elongated blob (not periodic, well inside the box) at any angle: its S(r) is an
    # anisotropic Gaussian symmetric about that angle, so the fitted peak must sit there. The
    # only error is pixel sampling of a 1-2 cell wide blob, measured below 0.25 deg over 200
    # random draws; tolerance w / 4 = 0.625 deg with w = 2.5 deg bins, which a half-bin label
    # error (1.25 deg) or any frame error would exceed.
    n = 128
    h = 1.0 / n
    field = blob_field((n, n), (1.0, 1.0), np.array([offset]) * h, angle, 10 * h, width_cells * h)
    s = density_correlation(field, (1.0, 1.0))
    theta, prof = angular_profile(s.values, s.x, s.y, 8 * h, 40 * h, 72)
    guess = theta[np.argmax(prof)]
    fit = fit_single_peak(theta, prof, window_deg=(guess - 45.0, guess + 45.0))
    assert abs(circular_diff_deg(fit.peak.center_deg, angle)) <= 0.625


@examples(20)
@given(s=st.floats(0.0, 1.0))
def test_eshelby_yield_function_lobes_peak_at_theta_max(s):
    """rho(theta) / r^2 with rho the positive part of -(cos 4t + s cos 2t): peak at
    cos 2 theta_max = -s / 4."""
    expected = eshelby_theta_max_deg(s)
    box = (1.0, 1.0)
    n = 96
    r_min, r_max = 6.0 / n, 0.45

    # Signed field: with radial_power = 2 the weighted values are exactly a0 + a1 cos 2t +
    # a2 cos 4t, so the harmonic fit recovers theta_max to the optimiser's 1e-10 rad.
    signed, x, y = eshelby_map((n, n), box, s, positive_part=False)
    h = harmonic_angle(signed, x, y, r_min, r_max, kmax=2, radial_power=2.0)
    assert h.theta_deg == pytest.approx(expected, abs=1e-6)
    assert h.theta_mirror_deg == pytest.approx(180.0 - expected, abs=1e-6)

    # Activity (positive part): the binned profile peaks in the bin of theta_max (one bin of
    # slack for theta_max near an edge) ...
    activity, _, _ = eshelby_map((n, n), box, s, positive_part=True)
    theta, prof = angular_profile(activity, x, y, r_min, r_max, 72, radial_power=2.0)
    first_half = theta < 90.0
    assert abs(theta[first_half][np.argmax(prof[first_half])] - expected) <= 2.5
    # ... and the Gaussian fit on 0..90 deg matches the same fit of the exact continuum lobe
    # sampled at the bin centres (0.1 deg: lattice sampling, measured <= 0.05 deg over 41 values
    # of s). The lobe is asymmetric (it extends further towards 90 deg), which biases a Gaussian
    # centre upwards by 0 (s = 0) to 1.722 deg (s = 1) in the continuum.
    fit = fit_single_peak(theta, prof)
    t = np.radians(theta)
    exact = np.maximum(0.0, -np.cos(4 * t) - s * np.cos(2 * t))
    reference = fit_single_peak(theta, exact)
    assert fit.peak.center_deg == pytest.approx(reference.peak.center_deg, abs=0.1)
    assert -0.01 <= reference.peak.center_deg - expected <= 1.75


@examples(20)
@given(alpha=st.floats(1.0, 89.0), kmax=st.integers(2, 4))
def test_harmonic_angle_finds_maxima_of_a_rotated_pattern(alpha, kmax):
    # cos 4(theta - alpha) has maxima at alpha and alpha + 90 deg and lies in the span of the
    # fit (sine terms included), so the estimator must return them to the optimiser's precision
    theta, x, y = angle_map((48, 48), (1.0, 1.0))
    field = 1.0 + np.cos(4.0 * (theta - np.radians(alpha)))
    h = harmonic_angle(field, x, y, 0.1, 0.5, kmax=kmax)
    assert h.theta_deg == pytest.approx(alpha, abs=1e-6)
    assert h.theta_mirror_deg == pytest.approx(alpha + 90.0, abs=1e-6)
    assert h.theta_sym_deg == pytest.approx(45.0, abs=1e-6)
    a4 = 4.0 * np.radians(alpha)
    np.testing.assert_allclose(h.coefficients[:5], [1, 0, 0, np.cos(a4), np.sin(a4)], atol=1e-10)


def test_harmonic_angle_fails_without_an_interior_maximum():
    theta, x, y = angle_map((48, 48), (1.0, 1.0))
    with pytest.raises(FitFailedError, match="no interior maximum"):
        harmonic_angle(np.cos(2 * theta), x, y, 0.1, 0.5, kmax=1)


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"n_bins": 30}, "n_bins"),
        ({"n_bins": 0}, "n_bins"),
        ({"n_bins": 360, "r_min": 0.3, "r_max": 0.31}, "n_bins"),
        ({"r_min": 0.0}, "r_min"),
        ({"r_max": 0.55}, "r_max"),
        ({"r_min": 0.3, "r_max": 0.2}, "r_max"),
        ({"x": np.linspace(-0.5, 0.49, 48) ** 3}, "x"),
        ({"y": np.arange(48) / 48.0}, "y"),
        ({"y": (np.arange(48) + 0.5) / 48.0 - 0.5}, "y"),
        ({"field_map": np.zeros((48, 47))}, "field_map"),
        ({"radial_power": np.nan}, "radial_power"),
    ],
)
def test_angular_profile_rejects_invalid_input(change, name):
    theta, x, y = angle_map((48, 48), (1.0, 1.0))
    args = {"field_map": theta, "x": x, "y": y, "r_min": 0.1, "r_max": 0.4, "n_bins": 36} | change
    power = args.pop("radial_power", 0.0)
    with pytest.raises(ValueError, match=rf"^{name}"):
        angular_profile(**args, radial_power=power)


def test_harmonic_angle_rejects_invalid_input():
    theta, x, y = angle_map((48, 48), (1.0, 1.0))
    with pytest.raises(ValueError, match="^kmax"):
        harmonic_angle(theta, x, y, 0.1, 0.4, kmax=0)
    with pytest.raises(ValueError, match="^r_min, r_max"):
        harmonic_angle(theta, x, y, 0.02, 0.03, kmax=4)
