"""Stress-strain observables and the Mohr-Coulomb failure envelope on synthetic data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.envelope import envelope_with_ci, fit_envelope
from mcepm.validation.observables.stress_strain import (
    mean_curve,
    strain_average,
    stress_strain_summary,
)

from strategies_validation import examples, seeds
from synthetic_runs import lattice_mesh, make_run


def _sawtooth(rng, n_jumps=40, end=3.0):
    """A quasistatic-like record: elastic rises of slope 2 between avalanche strains, drops at
    fixed strain (two rows per strain), as mcepm.sim records it."""
    jumps = np.sort(rng.uniform(0.2, end - 0.1, n_jumps))
    strain, sigma = [0.0], [0.0]
    level = 0.0
    last = 0.0
    for e in jumps:
        level += 2.0 * (e - last)
        strain.append(e)
        sigma.append(level)
        level *= rng.uniform(0.7, 1.0)
        strain.append(e)
        sigma.append(level)
        last = e
    strain.append(end)
    sigma.append(level + 2.0 * (end - last))
    return np.array(strain), np.array(sigma)


@examples(25)
@given(seed=seeds, lo=st.floats(0.0, 1.4), width=st.floats(0.05, 1.5))
def test_strain_average_is_exact_for_piecewise_linear_records(seed, lo, width):
    strain, sigma = _sawtooth(np.random.default_rng(seed))
    hi = min(lo + width, strain[-1])
    # reference: the same curve sampled densely (value after a jump is irrelevant: zero width)
    grid = np.linspace(lo, hi, 200001)
    idx = np.clip(np.searchsorted(strain, grid, side="right") - 1, 0, strain.size - 2)
    nxt = idx + 1
    dw = strain[nxt] - strain[idx]
    frac = np.where(dw > 0, (grid - strain[idx]) / np.where(dw > 0, dw, 1), 0)
    values = sigma[idx] + frac * (sigma[nxt] - sigma[idx])
    reference = float(np.mean(0.5 * (values[1:] + values[:-1])))
    assert strain_average(strain, sigma, lo, hi) == pytest.approx(reference, rel=1e-4, abs=1e-6)


def test_strain_average_rejects_bad_ranges():
    with pytest.raises(ValueError, match="^lo, hi"):
        strain_average([0.0, 1.0], [0.0, 1.0], 0.5, 1.5)
    with pytest.raises(ValueError, match="^strain"):
        strain_average([1.0, 0.0], [0.0, 1.0], 0.1, 0.5)


def test_stress_strain_summary_of_a_known_curve():
    run = make_run(
        lattice_mesh(8, np.random.default_rng(0)),
        8,
        0.0,
        (np.zeros(0), np.zeros(0, int), np.zeros(0, bool)),
        eps_y=1.5,
        strain_end=4.0,
    )
    summary = stress_strain_summary(run)
    assert summary.sigma_peak == pytest.approx(3.0)
    assert summary.eps_y == pytest.approx(1.5)
    assert summary.strain_peak == pytest.approx(1.5)
    assert summary.peak_strain_over_eps_y == pytest.approx(1.0)
    assert summary.residual_range == (3.0, 4.0)
    assert summary.sigma_r == pytest.approx(2.7)  # held at 0.9 sigma_peak after the drop
    assert summary.p_r == pytest.approx(8.0)
    mean, std = mean_curve([run, run], np.array([0.75, 1.5, 3.0]))
    np.testing.assert_allclose(mean, [1.5, 2.7, 2.7])  # right after the drop at 1.5
    np.testing.assert_allclose(std, 0.0)


@examples(30)
@given(phi_r=st.floats(5.0, 70.0), c_r=st.floats(0.0, 3.0))
def test_envelope_fit_recovers_exact_parameters(phi_r, c_r):
    p = np.array([4.0, 8.0, 12.0, 16.0])
    s = p * math.sin(math.radians(phi_r)) + c_r * math.cos(math.radians(phi_r))
    fit = fit_envelope(p, s)
    assert fit.phi_r_deg == pytest.approx(phi_r, abs=1e-9)
    assert fit.c_r == pytest.approx(c_r, abs=1e-9)


def test_envelope_without_friction_angle_fails_clearly():
    with pytest.raises(FitFailedError, match="slope"):
        fit_envelope([1.0, 2.0], [0.0, 3.0])
    with pytest.raises(ValueError, match="distinct"):
        fit_envelope([1.0, 1.0], [0.0, 3.0])


def test_envelope_bootstrap_intervals_cover_the_truth_at_about_the_stated_rate():
    # 40 synthetic experiments of 4 pressures x 4 samples with Gaussian noise; the 90% stratified
    # percentile interval of phi_r must cover the truth in 70-100% of them (binomial 90% -
    # 3 sigma for 40 trials is 76%, widened for the percentile bootstrap's known undercoverage
    # at 4 samples per stratum).
    rng = np.random.default_rng(42)
    phi_r, c_r = 40.0, 0.5
    p = np.repeat([4.0, 8.0, 12.0, 16.0], 4)
    truth = p * math.sin(math.radians(phi_r)) + c_r * math.cos(math.radians(phi_r))
    covered = 0
    trials = 40
    for _ in range(trials):
        s = truth + rng.normal(0.0, 0.3, p.size)
        result = envelope_with_ci(p, s, rng, n_boot=200)
        covered += result.phi_r.ci_low <= phi_r <= result.phi_r.ci_high
        assert result.theta_mc.ci_low == pytest.approx(45 + result.phi_r.ci_low / 2, abs=1.0)
    assert 0.7 * trials <= covered <= trials


def test_envelope_groups_may_differ_from_the_abscissa():
    # measured pressures scatter around the nominal ones; the strata are the nominal ones
    rng = np.random.default_rng(0)
    nominal = np.repeat([4.0, 8.0], 3)
    measured = nominal + rng.normal(0, 1e-3, nominal.size)
    s = 0.6 * measured + 0.4
    result = envelope_with_ci(measured, s, rng, groups=nominal, n_boot=50)
    assert result.fit.slope == pytest.approx(0.6)
    with pytest.raises(ValueError, match="groups"):
        envelope_with_ci(measured, s, rng, n_boot=50)  # each measured value its own stratum
