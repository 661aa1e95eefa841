"""The size readings of the finite-size and biaxial size studies
(``studies/shared/size_readings.py``) on suite tables written here, and the table reader they
use."""

from __future__ import annotations

import json

import numpy as np
import pytest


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
    from studies.finite_size_theta_sh.run import main
    from studies.shared.size_readings import study_report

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
    for path, (n, value) in zip(
        zigzag, ((32, 57.0), (48, 63.0), (64, 57.0), (80, 63.0)), strict=True
    ):
        _table(path, n, value, value - 0.3, value + 0.3)
    report = study_report(zigzag, 58.47)
    assert not report["adequate"] and report["verdict"] == "above"
    assert report["basis"] == "largest size (n = 80), not extrapolated"
    assert main([str(p) for p in paths] + ["--json", str(tmp_path / "r.json")]) == 0
    written = json.loads((tmp_path / "r.json").read_text())
    assert written["study"] == "studies/finite_size_theta_sh/plan.md"
    assert written["verdict"] == study_report(paths, written["theory"])["verdict"]
    assert {"git_revision", "mcepm_version", "parameters"} <= set(written["provenance"])


def test_a_missing_table_is_one_line_of_error(tmp_path, capsys):
    from studies.finite_size_theta_sh.run import main

    with pytest.raises(SystemExit) as stop:
        main([str(tmp_path / "missing.json"), str(tmp_path / "also_missing.json")])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "missing.json" in err and "Traceback" not in err


def test_a_table_without_the_row_is_named(tmp_path):
    from mcepm.validation.suite.tables import read_suite_rows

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
    from studies.finite_size_theta_sh.run import main
    from studies.shared.size_readings import two_size_report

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
    from mcepm.validation.suite.tables import read_suite_rows
    from studies.shared.size_readings import two_size_report

    one = _biaxial_table(tmp_path / "a.json", 24, 59.8, 57.3, 62.5)
    again = _biaxial_table(tmp_path / "b.json", 24, 60.0, 58.0, 62.0)
    with pytest.raises(ValueError, match="exactly two different sizes"):
        two_size_report([one, again], 58.47)
    with pytest.raises(ValueError, match="exactly two different sizes"):
        two_size_report([one], 58.47)
    with pytest.raises(ValueError, match="no size 'width'"):
        read_suite_rows([one], "theta_sh_biaxial_phi65", size_key="width")


def test_the_biaxial_reading_takes_a_third_size_as_its_amendment_says(tmp_path):
    """The amendment of biaxial_theta_sh/plan.md of 2026-12-18 (0815a8b): the verdict from the
    largest size, d against the next-largest size (resolved if |d| > 1.645 se_d), the largest
    size's difference from every smaller one reported alike; two sizes give what two_size_report
    gives."""
    from studies.finite_size_theta_sh.run import main
    from studies.shared.size_readings import biaxial_size_report, two_size_report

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
    from mcepm.validation.suite.tables import table_backend
    from studies.shared.size_readings import biaxial_size_report, exact_first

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
