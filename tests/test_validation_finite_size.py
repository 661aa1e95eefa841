"""The finite-size extrapolation estimator: exact data, coverage on simulated errors, inputs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.validation.finite_size import (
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


def _table(path, n, measured, low, high):
    import json

    path.write_text(
        json.dumps(
            {
                "preset": {"n": n},
                "rows": [
                    {
                        "name": "theta_sh_phi65",
                        "measured": measured,
                        "ci_low": low,
                        "ci_high": high,
                        "details": {"per_beta": {"0.0": measured}},
                    }
                ],
            }
        )
    )
    return path


def test_study_report_reads_the_suite_tables_and_applies_the_registered_rule(tmp_path):
    from mcepm.validation.finite_size import main, study_report

    truth, slope = 58.5, 100.0
    paths = [
        _table(
            tmp_path / f"n{n}.json",
            n,
            truth + slope / n,
            truth + slope / n - 0.8,
            truth + slope / n + 0.8,
        )
        for n in (80, 32, 48, 64)
    ]
    report = study_report(paths, 58.47)
    assert [s["n"] for s in report["sizes"]] == [32, 48, 64, 80]
    assert report["inverse_n"]["theta_inf"] == pytest.approx(truth)
    assert report["adequate"] and report["slope_resolved"]
    assert report["verdict"] == "consistent" and report["basis"] == "1/n extrapolation"
    # an inadequate 1/n fit falls back on the largest size, as registered
    zigzag = [
        _table(tmp_path / f"z{n}.json", n, 60.0 + (3.0 if n % 32 else -3.0), 0, 0)
        for n in (32, 48, 64, 80)
    ]
    for path, (n, value) in zip(zigzag, ((32, 57.0), (48, 63.0), (64, 57.0), (80, 63.0))):
        _table(path, n, value, value - 0.3, value + 0.3)
    report = study_report(zigzag, 58.47)
    assert not report["adequate"] and report["verdict"] == "above"
    assert report["basis"] == "largest size (n = 80), not extrapolated"
    assert main([str(p) for p in paths] + ["--json", str(tmp_path / "r.json")]) == 0
    assert (tmp_path / "r.json").is_file()


def test_a_table_without_the_row_is_named(tmp_path):
    from mcepm.validation.finite_size import read_suite_rows

    path = _table(tmp_path / "t.json", 32, None, None, None)
    with pytest.raises(ValueError, match="t.json: row 'theta_sh_phi65' has no estimate"):
        read_suite_rows([path])
    with pytest.raises(ValueError, match="no row 'theta_sh_biaxial'"):
        read_suite_rows([path], "theta_sh_biaxial")


def _biaxial_table(path, n, measured, low, high):
    import json

    path.write_text(
        json.dumps(
            {
                "preset": {"n": 32, "biaxial_n": n},
                "rows": [
                    {
                        "name": "theta_sh_biaxial_phi65",
                        "measured": measured,
                        "ci_low": low,
                        "ci_high": high,
                        "details": {},
                    }
                ],
            }
        )
    )
    return path


def test_two_size_report_reads_the_larger_size_and_the_difference(tmp_path):
    from mcepm.validation.finite_size import main, two_size_report

    small = _biaxial_table(tmp_path / "b24.json", 24, 59.8, 57.3, 62.5)
    large = _biaxial_table(tmp_path / "b48.json", 48, 61.0, 59.0, 63.0)
    report = two_size_report([large, small], 58.47)
    assert [s["n"] for s in report["sizes"]] == [24, 48]  # the size is biaxial_n, not n
    assert report["verdict"] == "above" and report["small_reading"] == "consistent"
    se_small, se_large = 5.2 / (2 * 1.6448536269514722), 4.0 / (2 * 1.6448536269514722)
    assert report["difference"] == pytest.approx(1.2)
    assert report["difference_se"] == pytest.approx(np.hypot(se_small, se_large))
    assert not report["difference_resolved"]
    far = _biaxial_table(tmp_path / "far.json", 48, 66.0, 65.5, 66.5)
    resolved = two_size_report([small, far], 58.47)
    assert resolved["difference_resolved"] and resolved["verdict"] == "above"
    below = _biaxial_table(tmp_path / "below.json", 48, 55.0, 54.0, 56.0)
    assert two_size_report([small, below], 58.47)["verdict"] == "below"
    assert main([str(small), str(large), "--two-sizes", "--json", str(tmp_path / "r.json")]) == 0
    assert (tmp_path / "r.json").is_file()


def test_two_size_report_needs_two_different_sizes(tmp_path):
    from mcepm.validation.finite_size import read_suite_rows, two_size_report

    one = _biaxial_table(tmp_path / "a.json", 24, 59.8, 57.3, 62.5)
    again = _biaxial_table(tmp_path / "b.json", 24, 60.0, 58.0, 62.0)
    with pytest.raises(ValueError, match="exactly two different sizes"):
        two_size_report([one, again], 58.47)
    with pytest.raises(ValueError, match="exactly two different sizes"):
        two_size_report([one], 58.47)
    with pytest.raises(ValueError, match="no size 'width'"):
        read_suite_rows([one], "theta_sh_biaxial_phi65", size_key="width")


def test_the_biaxial_reading_takes_a_third_size_as_its_amendment_says(tmp_path):
    """Session-7 amendment of biaxial_theta_sh.md: the verdict from the largest size, d against
    the next-largest size (resolved if |d| > 1.645 se_d), the largest size's difference from every
    smaller one reported alike; two sizes give what two_size_report gives."""
    from mcepm.validation.finite_size import biaxial_size_report, main, two_size_report

    z = 1.6448536269514722
    small = _biaxial_table(tmp_path / "b24.json", 24, 59.5, 57.97, 61.60)
    middle = _biaxial_table(tmp_path / "b48.json", 48, 59.63, 58.29, 60.53)
    large = _biaxial_table(tmp_path / "b80.json", 80, 61.5, 60.9, 62.1)
    report = biaxial_size_report([large, small, middle], 58.47)
    assert [s["n"] for s in report["sizes"]] == [24, 48, 80]
    assert report["readings"] == ["consistent", "consistent", "above"]
    assert report["verdict"] == "above" and report["small_reading"] == "consistent"
    se_middle, se_large = (60.53 - 58.29) / (2 * z), 1.2 / (2 * z)
    assert report["difference"] == pytest.approx(61.5 - 59.63)
    assert report["difference_se"] == pytest.approx(np.hypot(se_middle, se_large))
    assert report["difference_resolved"] == (report["difference"] > z * report["difference_se"])
    assert report["difference_resolved"]
    against = {d["n"]: d for d in report["differences_from_largest"]}
    assert against[24]["difference"] == pytest.approx(2.0)
    assert against[48]["difference"] == pytest.approx(report["difference"])
    two = two_size_report([small, middle], 58.47)
    assert two == biaxial_size_report([middle, small], 58.47)
    with pytest.raises(ValueError, match="exactly two"):
        two_size_report([small, middle, large], 58.47)
    with pytest.raises(ValueError, match="at least two different sizes"):
        biaxial_size_report([small, small], 58.47)
    assert main([str(small), str(middle), str(large), "--biaxial"]) == 0


def _with_backend(path, backend):
    import json

    document = json.loads(path.read_text())
    document["preset"]["overrides"] = [["dynamics.response_backend", backend]]
    path.write_text(json.dumps(document))
    return path


def test_exact_first_reads_the_exact_table_of_a_size_and_keeps_the_other_to_draw(tmp_path):
    from mcepm.validation.finite_size import biaxial_size_report, exact_first, table_backend

    small = _biaxial_table(tmp_path / "n24.json", 24, 59.5, 58.0, 61.6)
    near = _with_backend(
        _biaxial_table(tmp_path / "n80nf.json", 80, 61.3, 60.5, 62.3), "near_field"
    )
    exact = _biaxial_table(tmp_path / "n80.json", 80, 59.0, 58.0, 60.0)
    assert table_backend(near) == "near_field" and table_backend(exact) == "exact"
    reading, drawn = exact_first([small, near, exact], size_key="biaxial_n")
    assert reading == [str(small), str(exact)] and drawn == [str(near)]
    report = biaxial_size_report(reading, 58.47)
    assert report["verdict"] == "consistent" and report["sizes"][-1]["estimate"] == 59.0
    # without the exact table, the near_field one is the size's reading
    reading, drawn = exact_first([small, near], size_key="biaxial_n")
    assert reading == [str(small), str(near)] and drawn == []
    twin = _biaxial_table(tmp_path / "n80b.json", 80, 59.1, 58.1, 60.1)
    with pytest.raises(ValueError, match="size 80: more than one table"):
        exact_first([small, exact, twin], size_key="biaxial_n")
    with pytest.raises(ValueError, match="no size 'n_missing'"):
        exact_first([small], size_key="n_missing")
