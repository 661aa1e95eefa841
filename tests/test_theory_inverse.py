"""The inverse problem: angles -> s -> angles round trips, the consistency relation for every
(phi, d), interval coverage on simulated measurement errors, and the domain errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.theory import theta_max, theta_sh
from mcepm.theory.inverse import (
    THETA_MAX_RANGE,
    THETA_SH_RANGE,
    infer_friction,
    monte_carlo_inference,
)

phis = st.floats(0.0, 89.0)
dilatancies = st.floats(0.0, 1.0)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(phi=phis, d=dilatancies)
def test_the_consistency_relation_holds_for_every_phi_and_d(phi, d):
    s = math.sin(math.radians(phi)) + d
    if s >= 1.99:
        return  # no slip line beyond s = 2
    c_max = math.cos(2 * math.radians(theta_max(phi, d)))
    c_sh = math.cos(2 * math.radians(theta_sh(phi, d)))
    assert c_sh == pytest.approx(2 * c_max, abs=1e-12)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(phi=phis, d=dilatancies)
def test_angles_to_s_to_angles_round_trips_over_the_domain(phi, d):
    s = math.sin(math.radians(phi)) + d
    if s >= 1.99:
        return
    t_max, t_sh = theta_max(phi, d), theta_sh(phi, d)
    result = infer_friction(t_max, t_sh, theta_max_se=0.5, theta_sh_se=0.5, dilatancy=d)
    assert result.s.value == pytest.approx(s, abs=1e-9)
    assert result.s_from_theta_max.value == pytest.approx(s, abs=1e-9)
    assert result.s_from_theta_sh.value == pytest.approx(s, abs=1e-9)
    assert result.consistency.value == pytest.approx(0.0, abs=1e-9) and result.consistent
    assert result.phi_deg.value == pytest.approx(phi, abs=1e-6)
    back = infer_friction(t_max, t_sh, theta_max_se=0.5, theta_sh_se=0.5, phi=phi)
    assert back.dilatancy.value == pytest.approx(d, abs=1e-9)


def test_errors_propagate_as_the_derivatives_say():
    # s = -4 cos 2theta_max: ds/dtheta = 8 sin 2theta (radians)
    result = infer_friction(52.0, theta_max_se=1.0)
    assert result.s.se == pytest.approx(8 * math.sin(math.radians(104.0)) * math.radians(1.0))
    result = infer_friction(theta_sh=59.0, theta_sh_se=2.0)
    assert result.s.se == pytest.approx(4 * math.sin(math.radians(118.0)) * math.radians(2.0))
    # an interval is read as a 90 % normal interval
    by_interval = infer_friction(52.0, theta_max_interval=(52 - 1.6448536, 52 + 1.6448536))
    assert by_interval.s.se == pytest.approx(infer_friction(52.0, theta_max_se=1.0).s.se)


def test_analytic_intervals_agree_with_monte_carlo():
    rng = np.random.default_rng(2)
    result = infer_friction(52.0, 59.0, theta_max_se=1.0, theta_sh_se=1.5)
    sampled = monte_carlo_inference(52.0, 1.0, 59.0, 1.5, rng, samples=40000)
    assert result.s.se == pytest.approx(sampled["s"]["std"], rel=0.05)
    assert result.consistency.se == pytest.approx(sampled["consistency"]["std"], rel=0.05)
    for estimate, key in ((result.s, "s"), (result.consistency, "consistency")):
        width = estimate.interval[1] - estimate.interval[0]
        for analytic, mc in zip(estimate.interval, sampled[key]["interval"], strict=True):
            assert analytic == pytest.approx(mc, abs=0.05 * width)


def test_intervals_cover_at_their_nominal_rate_on_simulated_measurements():
    rng = np.random.default_rng(7)
    phi, d, se_max, se_sh, trials = 65.0, 0.0, 1.0, 1.5, 2000
    s_true = math.sin(math.radians(phi)) + d
    t_max, t_sh = theta_max(phi, d), theta_sh(phi, d)
    hits = {"s": 0, "consistency": 0, "phi": 0}
    for _ in range(trials):
        result = infer_friction(
            t_max + rng.normal(0, se_max),
            t_sh + rng.normal(0, se_sh),
            theta_max_se=se_max,
            theta_sh_se=se_sh,
            dilatancy=d,
        )
        hits["s"] += result.s.interval[0] <= s_true <= result.s.interval[1]
        hits["consistency"] += bool(result.consistent)
        if result.phi_deg is not None:
            hits["phi"] += result.phi_deg.interval[0] <= phi <= result.phi_deg.interval[1]
    # nominal 90 %; the binomial standard error over 2000 trials is 0.7 %, the delta method's
    # curvature adds about 1 % at these errors
    for key in hits:
        assert abs(hits[key] / trials - 0.90) < 0.03, (key, hits[key] / trials)


def test_inconsistent_angles_are_said_to_be():
    # theta_max of phi = 0 with theta_sh of phi = 65: cos 2theta_sh - 2 cos 2theta_max != 0
    result = infer_friction(45.0, 58.47, theta_max_se=0.3, theta_sh_se=0.3)
    assert result.consistent is False and any("inconsistent" in n for n in result.notes)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"theta_max": 61.0, "theta_max_se": 1.0}, "theta_max must lie in [45, 60)"),
        ({"theta_max": 44.0, "theta_max_se": 1.0}, "theta_max must lie in [45, 60)"),
        ({"theta_sh": 90.0, "theta_sh_se": 1.0}, "theta_sh must lie in [45, 90)"),
        ({"theta_max": 50.0}, "exactly one of theta_max_se and theta_max_interval"),
        ({"theta_max": 50.0, "theta_max_se": 0.0}, "theta_max_se must lie in [1e-09, 90] degrees"),
        ({"theta_max": 50.0, "theta_max_interval": (51.0, 50.0)}, "low < high"),
        ({}, "give theta_max and/or theta_sh"),
        ({"theta_sh_se": 1.0}, "given without theta_sh"),
        ({"theta_max": 50.0, "theta_max_se": 1.0, "phi": 30.0, "dilatancy": 0.1}, "not both"),
        ({"theta_max": 50.0, "theta_max_se": 1.0, "phi": 95.0}, "phi must lie in [0, 90)"),
        (
            {"theta_max": 50.0, "theta_max_se": 1.0, "dilatancy": -0.1},
            "dilatancy must lie in [0, 2)",
        ),
        ({"theta_max": 50.0, "theta_max_se": 1.0, "level": 1.0}, "level must lie in (0, 1)"),
    ],
)
def test_domain_errors_name_the_input_and_its_range(kwargs, fragment):
    with pytest.raises(ValueError) as error:
        infer_friction(**kwargs)
    assert fragment in str(error.value)


def test_the_ranges_are_those_of_s_in_0_to_2():
    assert THETA_MAX_RANGE == (45.0, 60.0) and THETA_SH_RANGE == (45.0, 90.0)
    assert theta_max(0.0) == pytest.approx(45.0) and theta_sh(0.0) == pytest.approx(45.0)


def test_cli_infer(capsys):
    import json

    from mcepm.cli import main

    assert (
        main(
            [
                "theory",
                "infer",
                "--theta-max",
                "52",
                "--theta-max-se",
                "1",
                "--theta-sh",
                "59",
                "--theta-sh-se",
                "2",
                "--dilatancy",
                "0",
                "--json",
            ]
        )
        == 0
    )
    record = json.loads(capsys.readouterr().out)
    assert record["consistent"] is True and 0.8 < record["s"]["value"] < 1.1
    assert record["phi_deg"]["value"] > 50
    assert main(["theory", "infer", "--theta-max", "70", "--theta-max-se", "1"]) == 2
    assert "--theta-max must lie in [45, 60)" in capsys.readouterr().err  # the option's name
