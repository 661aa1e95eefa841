"""Coverage of the stratified bootstrap's intervals (resample size n_h - 1 per group; see the
docstring of mcepm.validation.observables.bootstrap), on normal samples whose true mean is 0."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.validation.observables.bootstrap import bootstrap_ci


def test_two_realisations_resample_one_and_give_the_unbiased_variance_of_the_mean():
    # x = (0, 1): the unbiased variance of the mean is s^2 / n = 0.5 / 2 = 0.25; one draw per
    # resample gives replicates 0 or 1 with probability 1/2 each, variance 0.25 (n draws: 0.125)
    seen = []

    def mean(values):
        seen.append((len(values), float(np.mean(values))))
        return float(np.mean(values))

    result = bootstrap_ci([0.0, 1.0], mean, np.random.default_rng(1), n_boot=4000)
    sizes, replicates = zip(
        *seen[1:], strict=True
    )  # the first call is the estimate on the full set
    assert seen[0] == (2, 0.5) and set(sizes) == {1}
    assert np.var(replicates) == pytest.approx(0.25, abs=0.01)
    assert (result.ci_low, result.ci_high) == (0.0, 1.0)


@pytest.mark.parametrize(
    "per_group, n_groups, minimum",
    [
        (2, 4, 0.78),  # the quick preset's 2 runs per loading angle (0.62 with n_h draws at 3 x 2)
        (4, 4, 0.80),  # the paper preset's 4 runs per loading angle
    ],
)
def test_ninety_percent_intervals_of_a_mean_cover_the_truth(per_group, n_groups, minimum):
    # 400 trials: binomial standard error ~0.018 near 0.85; the minima lie ~3 standard errors
    # below the coverage measured when this test was written (0.835 and 0.858)
    rng = np.random.default_rng(1)
    labels = [i // per_group for i in range(per_group * n_groups)]
    hits = 0
    for _ in range(400):
        values = list(rng.normal(size=per_group * n_groups))
        result = bootstrap_ci(values, lambda v: float(np.mean(v)), rng, n_boot=300, groups=labels)
        hits += result.ci_low <= 0.0 <= result.ci_high
    assert hits / 400 >= minimum
