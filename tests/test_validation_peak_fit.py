"""Gaussian peak fits: recovery, error calibration, failure on peakless data, input checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.peak_fit import GaussianPeak, fit_single_peak, fit_two_peaks

from strategies_validation import examples, seeds

THETA = np.arange(72) * 2.5  # bin centres of a 72-bin profile, degrees


def gaussians(theta_deg, background, *peaks):
    """background + sum of wrapped Gaussians (amplitude, centre_deg, width_deg)."""
    out = np.full(theta_deg.shape, background, dtype=float)
    for amp, mu, w in peaks:
        d = (theta_deg - mu + 90.0) % 180.0 - 90.0
        out += amp * np.exp(-0.5 * (d / w) ** 2)
    return out


# Coverage of a nominal 90% interval over 200 independent fits: the count is binomial(200, 0.9),
# sd = sqrt(200 * 0.9 * 0.1) = 4.24; accept 3 sd either side, [168, 192] of 200.
N_REPS, Z90, COVER_LO, COVER_HI = 200, 1.6449, 168, 192


@pytest.mark.parametrize(
    ("known_sigma", "lower_range", "upper_range", "seed"),
    [
        (True, (52.0, 68.0), (112.0, 128.0), 11),
        (False, (52.0, 68.0), (112.0, 128.0), 12),
        # overlapping peaks: the two centres are correlated, and theta_sh's error must carry
        # that covariance (without it the coverage here is ~0.985)
        (True, (74.0, 80.0), (100.0, 106.0), 14),
    ],
)
def test_two_peak_errors_cover_the_truth_at_the_nominal_rate(
    known_sigma, lower_range, upper_range, seed
):
    rng = np.random.default_rng(seed)
    noise = 0.05
    hits_1 = hits_sh = 0
    for _ in range(N_REPS):
        t1, t2 = rng.uniform(*lower_range), rng.uniform(*upper_range)
        truth = gaussians(THETA, 0.3, (1.0, t1, rng.uniform(7, 10)), (0.8, t2, rng.uniform(7, 10)))
        values = truth + noise * rng.standard_normal(THETA.size)
        fit = fit_two_peaks(THETA, values, sigma=noise if known_sigma else None)
        hits_1 += abs(fit.lower.center_deg - t1) <= Z90 * fit.lower.center_err_deg
        hits_sh += abs(fit.theta_sh_deg - 0.5 * (t1 + 180.0 - t2)) <= Z90 * fit.theta_sh_err_deg
    assert COVER_LO <= hits_1 <= COVER_HI
    assert COVER_LO <= hits_sh <= COVER_HI


def test_errors_scale_with_the_stated_noise():
    # a known sigma is taken at face value (absolute_sigma): doubling it doubles every error,
    # while without sigma the errors come from the residuals
    rng = np.random.default_rng(4)
    truth = gaussians(THETA, 0.0, (1.0, 60.0, 8.0), (1.0, 120.0, 8.0))
    values = truth + 0.05 * rng.standard_normal(THETA.size)
    one = fit_two_peaks(THETA, values, sigma=0.05)
    two = fit_two_peaks(THETA, values, sigma=0.10)
    assert two.theta_sh_err_deg == pytest.approx(2.0 * one.theta_sh_err_deg, rel=1e-6)
    assert two.lower.amplitude_err == pytest.approx(2.0 * one.lower.amplitude_err, rel=1e-6)
    free = fit_two_peaks(THETA, values)
    model = gaussians(
        THETA,
        free.background,
        (free.lower.amplitude, free.lower.center_deg, free.lower.width_deg),
        (free.upper.amplitude, free.upper.center_deg, free.upper.width_deg),
    )
    in_window = (THETA >= 45.0) & (THETA <= 135.0)
    residual_sd = np.sqrt(np.sum((values - model)[in_window] ** 2) / (in_window.sum() - 7))
    # equal up to the (tiny) difference between the two fits' Jacobians
    expected = one.theta_sh_err_deg * residual_sd / 0.05
    assert free.theta_sh_err_deg == pytest.approx(expected, rel=1e-2)


def test_single_peak_errors_cover_the_truth_at_the_nominal_rate():
    rng = np.random.default_rng(13)
    noise = 0.05
    hits = 0
    for _ in range(N_REPS):
        mu = rng.uniform(40.0, 60.0)
        truth = gaussians(THETA, -0.2, (1.0, mu, rng.uniform(6, 12)))
        fit = fit_single_peak(THETA, truth + noise * rng.standard_normal(THETA.size), sigma=noise)
        hits += abs(fit.peak.center_deg - mu) <= Z90 * fit.peak.center_err_deg
    assert COVER_LO <= hits <= COVER_HI


@examples(25)
@given(
    t1=st.floats(50.0, 80.0),
    t2=st.floats(100.0, 130.0),
    w1=st.floats(4.0, 12.0),
    w2=st.floats(4.0, 12.0),
    background=st.floats(-1.0, 1.0),
    scale=st.floats(1e-6, 1e6),
)
def test_noise_free_two_peaks_are_recovered_exactly(t1, t2, w1, w2, background, scale):
    # no noise and the exact model: the fit must land on the truth (least-squares tolerance),
    # whatever the units of the profile
    values = scale * gaussians(THETA, background, (1.0, t1, w1), (0.6, t2, w2))
    fit = fit_two_peaks(THETA, values)
    assert fit.lower.center_deg == pytest.approx(t1, abs=1e-5)
    assert fit.upper.center_deg == pytest.approx(t2, abs=1e-5)
    assert fit.lower.width_deg == pytest.approx(w1, rel=1e-5)
    assert fit.upper.amplitude == pytest.approx(0.6 * scale, rel=1e-5)
    assert fit.background == pytest.approx(background * scale, abs=1e-5 * scale)
    assert fit.theta_sh_deg == pytest.approx(0.5 * (t1 + 180.0 - t2), abs=1e-5)


@examples(20)
@given(mu=st.floats(0.0, 180.0, exclude_max=True), width=st.floats(4.0, 15.0), seed=seeds)
def test_single_peak_window_wraps_through_0_and_180(mu, width, seed):
    noise = 0.02
    rng = np.random.default_rng(seed)
    values = gaussians(THETA, 0.1, (1.0, mu, width)) + noise * rng.standard_normal(THETA.size)
    fit = fit_single_peak(THETA, values, window_deg=(mu - 40.0, mu + 40.0), sigma=noise)
    assert 0.0 <= fit.peak.center_deg < 180.0
    # 5 standard errors: a wrong wrap would be off by tens of degrees
    err = (fit.peak.center_deg - mu + 90.0) % 180.0 - 90.0
    assert abs(err) <= 5 * fit.peak.center_err_deg


def test_flat_profile_fails():
    with pytest.raises(FitFailedError, match="flat"):
        fit_single_peak(THETA, np.full(THETA.size, 3.0))


def test_monotonic_profile_has_no_interior_peak():
    rng = np.random.default_rng(0)
    ramp = THETA / 90.0 + 0.01 * rng.standard_normal(THETA.size)
    with pytest.raises(FitFailedError, match="fit failed"):
        fit_single_peak(THETA, ramp, window_deg=(10.0, 80.0))


def test_two_peak_fit_fails_when_one_side_has_no_peak():
    rng = np.random.default_rng(1)
    values = gaussians(THETA, 0.0, (1.0, 60.0, 8.0)) + 0.01 * rng.standard_normal(THETA.size)
    with pytest.raises(FitFailedError, match="fit failed"):
        fit_two_peaks(THETA, values)


def test_weak_peak_is_rejected_by_the_significance_threshold():
    rng = np.random.default_rng(2)
    noise = 0.1
    values = gaussians(THETA, 0.0, (0.15, 50.0, 8.0)) + noise * rng.standard_normal(THETA.size)
    fit = fit_single_peak(THETA, values, sigma=noise, min_amplitude_z=0.0)
    z = fit.peak.amplitude / fit.peak.amplitude_err
    with pytest.raises(FitFailedError, match="no significant peak"):
        fit_single_peak(THETA, values, sigma=noise, min_amplitude_z=z + 0.5)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"window_deg": (90.0, 45.0)}, "window_deg"),
        ({"window_deg": (0.0, 200.0)}, "window_deg"),
        ({"window_deg": (100.0, 135.0)}, "window_deg"),
        ({"window_deg": (45.0,)}, "window_deg"),
        ({"values": np.ones(5)}, "values"),
        ({"values": np.full(72, np.nan)}, "values"),
        ({"theta_deg": np.full(72, np.inf)}, "theta_deg"),
        ({"sigma": 0.0}, "sigma"),
        ({"sigma": np.ones(3)}, "sigma"),
        ({"min_amplitude_z": -1.0}, "min_amplitude_z"),
        ({"window_deg": (85.0, 95.0)}, "theta_deg"),
    ],
)
def test_two_peak_fit_rejects_invalid_input(kwargs, name):
    args = {"theta_deg": THETA, "values": gaussians(THETA, 0.0, (1, 60, 8), (1, 120, 8))} | kwargs
    theta, values = args.pop("theta_deg"), args.pop("values")
    with pytest.raises(ValueError, match=rf"^{name}"):
        fit_two_peaks(theta, values, **args)


def test_result_dataclasses_validate_their_fields():
    good = {
        "center_deg": 50.0,
        "center_err_deg": 0.1,
        "width_deg": 5.0,
        "amplitude": 1.0,
        "amplitude_err": 0.1,
    }
    assert GaussianPeak(**good).center_deg == 50.0
    for change, name in (
        ({"center_deg": 190.0}, "center_deg"),
        ({"width_deg": 0.0}, "width_deg"),
        ({"center_err_deg": np.nan}, "center_err_deg"),
        ({"amplitude": -1.0}, "amplitude"),
    ):
        with pytest.raises(ValueError, match=rf"^{name}"):
            GaussianPeak(**(good | change))
