"""The paired-angle consistency row (validation/suite/rows_consistency.py): cos 2theta_sh /
cos 2theta_max against 2."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables import AnalysisSettings, analyse_run, theta_max_measurement
from mcepm.validation.observables.consistency import (
    angle_consistency_measurement,
    cosine_ratio,
    paired_ratio_measurement,
)
from mcepm.validation.observables.theta_max import far_field_theta_max
from mcepm.validation.suite.plan import PRESETS, Case
from mcepm.validation.suite.rows_consistency import angle_consistency_rows
from mcepm.validation.suite.tolerances import (
    THETA_MAX_TOLERANCE_DEG,
    THETA_SH_TOLERANCE_DEG,
    angle_consistency_tolerance,
)

from strategies import phi_deg, small_dilatancy
from synthetic_runs import eshelby_lobe_starts, lattice_mesh, make_run


def _theta_max(s):
    return 0.5 * math.degrees(math.acos(-s / 4.0))


def _theta_sh(s):
    return 0.5 * math.degrees(math.acos(-s / 2.0))


def test_cosine_ratio_of_the_theory_angles_is_two_and_undefined_at_45_degrees():
    for s in (0.2, 0.9063, 1.4):
        assert cosine_ratio(_theta_max(s), _theta_sh(s)) == pytest.approx(2.0, rel=1e-12)
    with pytest.raises(FitFailedError):
        cosine_ratio(45.0, 50.0)


def test_the_bootstrap_is_paired_both_angles_of_a_resample_come_from_that_resample():
    # Each run carries its own s; both statistics are the theory's angles of the sample's mean s.
    # Paired, every resample gives R = 2 exactly; two independent resamples would not.
    rng = np.random.default_rng(4)
    items = list(rng.uniform(0.3, 1.5, size=12))
    betas = [0.0] * 4 + [15.0] * 4 + [30.0] * 4
    m = paired_ratio_measurement(
        items,
        betas,
        lambda xs: _theta_max(np.mean(xs)),
        lambda xs: _theta_sh(np.mean(xs)),
        rng,
        n_boot=200,
    )
    assert m.ratio == pytest.approx(2.0, rel=1e-12)
    assert m.ci[0] == pytest.approx(2.0, rel=1e-12) and m.ci[1] == pytest.approx(2.0, rel=1e-12)
    assert m.difference == pytest.approx(0.0, abs=1e-12)
    assert set(m.per_beta) == {0.0, 15.0, 30.0}
    # a statistic that fails on the full sample gives no ratio and no interval
    failed = paired_ratio_measurement(
        items, betas, lambda xs: 45.0, lambda xs: 50.0, rng, n_boot=50
    )
    assert failed.ratio is None and failed.bootstrap is None


@settings(max_examples=30, deadline=None)
@given(phi_deg.filter(lambda v: v > 5.0), small_dilatancy)
def test_the_tolerance_is_the_theta_allowances_propagated_through_the_ratio(phi, d):
    s = math.sin(math.radians(phi)) + d
    tolerance, low, high = angle_consistency_tolerance(phi, d, (-3.0, 0.0))
    step = 1e-6

    def ratio(dt_max, dt_sh):
        return cosine_ratio(_theta_max(s) + dt_max, _theta_sh(s) + dt_sh)

    d_max = (ratio(step, 0) - ratio(-step, 0)) / (2 * math.radians(step))
    d_sh = (ratio(0, step) - ratio(0, -step)) / (2 * math.radians(step))
    expected = math.hypot(
        d_max * math.radians(THETA_MAX_TOLERANCE_DEG), d_sh * math.radians(THETA_SH_TOLERANCE_DEG)
    )
    assert tolerance == pytest.approx(expected, rel=1e-5)
    # a theta_max estimated low (negative bias) makes |cos 2theta_max| smaller: R biased up
    assert low == 0.0 and high == pytest.approx(-d_max * math.radians(3.0), rel=1e-5) and high > 0


def test_the_tolerance_needs_a_ratio():
    with pytest.raises(ValueError, match="s = sin"):
        angle_consistency_tolerance(0.0, 0.0, (0.0, 0.0))


@pytest.fixture(scope="module")
def lobe_analyses():
    rng = np.random.default_rng(1)
    n = 32
    mesh = lattice_mesh(n, rng)
    s65 = math.sin(math.radians(65.0))
    runs = []
    for seed, beta in enumerate((0.0, 0.0, 30.0, 30.0)):
        starts, avalanches = eshelby_lobe_starts(mesh, n, beta, s65, 800, (0.25, 1.0), rng)
        runs.append(
            make_run(
                mesh, n, beta, starts, eps_y=1.0, strain_end=1.5, seed=seed, avalanches=avalanches
            )
        )
    analysis_settings = AnalysisSettings(lags=(0,), extra_windows=())
    return [analyse_run(r, analysis_settings) for r in runs], analysis_settings


def test_the_theta_max_statistic_is_the_suite_estimator(lobe_analyses):
    analyses, analysis_settings = lobe_analyses
    rng = np.random.default_rng(0)
    suite = theta_max_measurement(analyses, rng, settings=analysis_settings, n_boot=0).estimate
    assert far_field_theta_max(analyses, analysis_settings) == suite


def test_runs_without_late_windows_give_no_ratio_and_an_inconclusive_row(lobe_analyses):
    # the synthetic lobe runs end at 1.5 eps_y: no theta_sh window, so no consistency
    analyses, analysis_settings = lobe_analyses
    m = angle_consistency_measurement(
        analyses, np.random.default_rng(0), settings=analysis_settings, n_boot=10
    )
    assert m.ratio is None and "reason" in m.details
    (row,) = angle_consistency_rows(
        Case("phi65", 65.0), analyses, PRESETS["quick"], analysis_settings, np.random.default_rng(0)
    )
    assert row.name == "angle_consistency_phi65" and row.theory == 2.0
    assert row.check and row.passed is None and row.measured is None
