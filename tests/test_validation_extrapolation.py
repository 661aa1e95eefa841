"""The finite-size extrapolation estimator: exact data, coverage on simulated errors, inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.validation.observables.extrapolation import (
    Z90,
    fit_constant,
    fit_inverse_n,
    standard_error_from_interval,
    verdict,
)

SIZES = np.array([32.0, 48.0, 64.0, 80.0, 112.0])


@settings(max_examples=60, deadline=None)
@given(theta_inf=st.floats(40.0, 70.0), slope=st.floats(-300.0, 300.0), se=st.floats(0.05, 3.0))
def test_exact_data_recovers_the_parameters(theta_inf, slope, se):
    values = theta_inf + slope / SIZES
    fit = fit_inverse_n(SIZES, values, np.full(SIZES.size, se))
    assert fit.theta_inf == pytest.approx(theta_inf, abs=1e-9 * (1 + abs(slope)))
    assert fit.slope == pytest.approx(slope, abs=1e-7 * (1 + abs(slope)))
    assert fit.chi2 == pytest.approx(0.0, abs=1e-12 * (1 + slope**2) / se**2)
    assert fit.dof == 3 and fit.p_value == pytest.approx(1.0)
    np.testing.assert_allclose(fit.curve(SIZES), values, atol=1e-9 * (1 + abs(slope)))


def test_standard_errors_match_the_closed_form_of_two_points():
    # Two sizes, equal errors: theta_inf = (n1 v1 - n2 v2)/(n1 - n2), a linear map of the values.
    n1, n2, se = 32.0, 80.0, 0.5
    fit = fit_inverse_n([n1, n2], [62.5, 61.9], [se, se])
    c1, c2 = n1 / (n1 - n2), -n2 / (n1 - n2)
    assert fit.theta_inf == pytest.approx(c1 * 62.5 + c2 * 61.9)
    assert fit.theta_inf_se == pytest.approx(se * np.hypot(c1, c2))
    assert fit.dof == 0 and fit.p_value == 1.0


def test_intervals_cover_at_their_nominal_rate():
    rng = np.random.default_rng(5)
    errors = np.array([0.4, 0.5, 0.6, 0.7, 1.0])
    truth, slope, trials = 58.5, 120.0, 4000
    hits = 0
    chi2_tail = 0
    for _ in range(trials):
        values = truth + slope / SIZES + rng.normal(0.0, errors)
        fit = fit_inverse_n(SIZES, values, errors)
        low, high = fit.interval()
        hits += low <= truth <= high
        chi2_tail += fit.p_value < 0.05
    # 90 % nominal; the binomial standard error of the rate over 4000 trials is 0.5 %.
    assert abs(hits / trials - 0.90) < 0.02
    assert abs(chi2_tail / trials - 0.05) < 0.015


def test_constant_model_is_the_weighted_mean():
    values, errors = np.array([60.0, 62.0, 61.0]), np.array([1.0, 0.5, 2.0])
    fit = fit_constant([32, 48, 64], values, errors)
    weights = errors**-2
    assert fit.theta_inf == pytest.approx(np.sum(weights * values) / weights.sum())
    assert fit.theta_inf_se == pytest.approx(weights.sum() ** -0.5)
    assert fit.dof == 2 and fit.slope == 0.0 and not fit.slope_resolved()


def test_verdict_reads_the_interval():
    fit = fit_inverse_n(SIZES, 60.0 + 0.0 / SIZES, np.full(5, 0.5))
    low, high = fit.interval()
    assert verdict(fit, 60.0) == "consistent"
    assert verdict(fit, low - 0.01) == "above"
    assert verdict(fit, high + 0.01) == "below"


def test_standard_error_from_interval():
    assert standard_error_from_interval(59.0, 61.0) == pytest.approx(1.0 / Z90)
    with pytest.raises(ValueError, match="interval"):
        standard_error_from_interval(61.0, 59.0)


@pytest.mark.parametrize(
    "sizes, values, errors, match",
    [
        ([32, 32], [1.0, 2.0], [1.0, 1.0], "distinct sizes"),
        ([32, -1], [1.0, 2.0], [1.0, 1.0], "sizes must be finite and > 0"),
        ([32, 48], [1.0, np.nan], [1.0, 1.0], "values must be finite"),
        ([32, 48], [1.0, 2.0], [1.0, 0.0], "errors must be finite and > 0"),
        ([32, 48], [1.0], [1.0, 1.0], "one length"),
    ],
)
def test_bad_input_names_the_argument(sizes, values, errors, match):
    with pytest.raises(ValueError, match=match):
        fit_inverse_n(sizes, values, errors)
