"""Bootstrap confidence intervals over realisations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.bootstrap import BootstrapResult, bootstrap_ci


def test_percentile_interval_covers_the_mean_at_the_nominal_rate():
    # 200 independent data sets of n = 40 normal draws; 90% percentile interval of the mean.
    # Resamples of n - 1 draws make that interval ~ mean +- 1.645 s / sqrt(n) (s the unbiased
    # standard deviation), whose exact coverage is P(|t_(n-1)| <= 1.645) = 0.893 (with n draws it
    # would be P(|t| <= 1.645 sqrt((n-1)/n)) = 0.887). The count of covering intervals is
    # binomial(200, 0.893): accept 3 sd either side.
    n, reps = 40, 200
    p = 2.0 * stats.t.cdf(1.6449, n - 1) - 1.0
    band = 3.0 * np.sqrt(reps * p * (1.0 - p))
    rng = np.random.default_rng(2024)
    covered = 0
    for _ in range(reps):
        data = list(rng.normal(3.0, 2.0, n))
        res = bootstrap_ci(data, np.mean, rng, n_boot=300, level=0.9)
        covered += res.ci_low <= 3.0 <= res.ci_high
    assert reps * p - band <= covered <= reps * p + band


def test_interval_width_matches_the_standard_error():
    # for the mean of n normal draws the 90% interval half-width approaches 1.645 s / sqrt(n), s
    # unbiased: resamples of n - 1 draws have variance sigma_hat^2 / (n - 1) = s^2 / n
    rng = np.random.default_rng(5)
    data = rng.normal(0.0, 1.0, 400)
    res = bootstrap_ci(list(data), np.mean, rng, n_boot=4000, level=0.9)
    half_width = 0.5 * (res.ci_high - res.ci_low)
    expected = 1.6449 * data.std(ddof=1) / np.sqrt(data.size)
    # Monte-Carlo error of a 5%/95% quantile from 4000 replicates is ~3% of the half-width
    assert half_width == pytest.approx(expected, rel=0.1)
    assert res.estimate == pytest.approx(data.mean())
    assert res.n_boot == 4000 and res.n_failed_fits == 0 and res.level == 0.9


def test_grouped_resampling_keeps_every_group_size():
    # with groups, each resample holds n_h - 1 items of each group of n_h (see the module
    # docstring), so a statistic counting group "a" (5 items) is 4 on every resample; without
    # groups it varies
    items = [("a", 1.0)] * 3 + [("b", 2.0)] * 5 + [("a", 1.5)] * 2
    labels = [label for label, _ in items]

    def count_a(sample):
        return sum(label == "a" for label, _ in sample)

    grouped = bootstrap_ci(items, count_a, np.random.default_rng(0), n_boot=200, groups=labels)
    assert grouped.estimate == 5 and grouped.ci_low == grouped.ci_high == 4
    free = bootstrap_ci(items, count_a, np.random.default_rng(0), n_boot=200)
    assert free.ci_low < 4.5 < free.ci_high


def test_grouped_statistic_receives_groups_in_order_of_first_appearance():
    items = ["b1", "a1", "b2", "a2", "a3"]
    labels = ["b", "a", "b", "a", "a"]
    seen = []

    def record(sample):
        seen.append([s[0] for s in sample])
        return 0.0

    bootstrap_ci(items, record, np.random.default_rng(1), n_boot=5, groups=labels)
    assert seen[0] == ["b", "b", "a", "a", "a"]  # the estimate, on the full set
    assert all(order == ["b", "a", "a"] for order in seen[1:])  # n_h - 1 per group


def test_failed_fits_are_counted_and_excluded():
    calls = {"failed": 0}

    def fragile(sample):
        if 0 not in sample:  # fails on the resamples that miss item 0 ((1 - 1/n)^(n - 1))
            calls["failed"] += 1
            raise FitFailedError("no peak")
        return float(np.mean(sample))

    rng = np.random.default_rng(3)
    res = bootstrap_ci(list(range(20)), fragile, rng, n_boot=500, max_failed_fraction=0.5)
    assert res.n_failed_fits == calls["failed"]
    # resamples of 19 draws: binomial(500, (19/20)^19 = 0.377): 189 +- 10.8; accept 3 sd either side
    assert 156 <= res.n_failed_fits <= 221
    with pytest.raises(FitFailedError, match="failed on"):
        bootstrap_ci(list(range(20)), fragile, rng, n_boot=500, max_failed_fraction=0.2)


def test_other_errors_and_non_finite_statistics_propagate():
    def broken(sample):
        raise RuntimeError("bug")

    with pytest.raises(RuntimeError, match="bug"):
        bootstrap_ci([1.0, 2.0], broken, np.random.default_rng(0), n_boot=3)
    with pytest.raises(ValueError, match="non-finite"):
        bootstrap_ci([1.0, 2.0], lambda s: np.nan, np.random.default_rng(0), n_boot=3)


def test_same_generator_state_gives_the_same_interval():
    data = list(np.random.default_rng(9).random(30))
    a = bootstrap_ci(data, np.median, np.random.default_rng(4), n_boot=100)
    b = bootstrap_ci(data, np.median, np.random.default_rng(4), n_boot=100)
    c = bootstrap_ci(data, np.median, np.random.default_rng(5), n_boot=100)
    assert a == b
    assert (a.ci_low, a.ci_high) != (c.ci_low, c.ci_high)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"n_boot": 0}, "n_boot"),
        ({"level": 1.0}, "level"),
        ({"level": 0.0}, "level"),
        ({"groups": ["a", "a", "b"]}, "groups"),
        ({"groups": ["a", "b"]}, "groups"),
        ({"max_failed_fraction": 1.0}, "max_failed_fraction"),
        ({"realisations": [1.0]}, "realisations"),
    ],
)
def test_rejects_invalid_input(kwargs, name):
    args = {"realisations": [1.0, 2.0, 3.0]} | kwargs
    data = args.pop("realisations")
    with pytest.raises(ValueError, match=rf"^{name}"):
        bootstrap_ci(data, np.mean, np.random.default_rng(0), **args)


def test_rejects_a_non_generator_rng():
    with pytest.raises(TypeError, match="^rng"):
        bootstrap_ci([1.0, 2.0], np.mean, 42)


def test_result_validates_its_fields():
    good = {"estimate": 1.0, "ci_low": 0.0, "ci_high": 1.0, "level": 0.9, "n_boot": 10}
    assert BootstrapResult(**good, n_failed_fits=9).n_failed_fits == 9
    with pytest.raises(ValueError, match="^ci_low"):
        BootstrapResult(**(good | {"ci_low": 2.0}), n_failed_fits=0)
    with pytest.raises(ValueError, match="^n_failed_fits"):
        BootstrapResult(**good, n_failed_fits=10)
