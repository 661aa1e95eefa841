"""The inverse round trip row (validation/suite/rows_inverse.py): its logic on controlled
measurements (the estimators replaced by stubs returning given angles and phi_r, a synthetic
calibration)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from test_validation_local_inference import synthetic_phi_r, synthetic_table

from mcepm.theory import theta_max, theta_sh
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.suite import rows_inverse
from mcepm.validation.suite.plan import PRESETS, ROUNDTRIP_CASES
from mcepm.validation.suite.report import Row


def _stub_measurements(monkeypatch, theta_max_deg, theta_sh_deg, phi_r_deg, half_width=0.8):
    def measurement(value):
        if value is None:  # the estimator failed: no estimate, no interval
            return SimpleNamespace(estimate=None, bootstrap=None, ci=(None, None))
        bootstrap = SimpleNamespace(ci_low=value - half_width, ci_high=value + half_width)
        return SimpleNamespace(
            estimate=value, bootstrap=bootstrap, ci=(value - half_width, value + half_width)
        )

    monkeypatch.setattr(
        rows_inverse, "theta_max_measurement", lambda runs, rng, **kw: measurement(theta_max_deg)
    )
    monkeypatch.setattr(
        rows_inverse, "theta_sh_measurement", lambda runs, rng, **kw: measurement(theta_sh_deg)
    )
    monkeypatch.setattr(
        rows_inverse,
        "envelope_rows",
        lambda runs, rng, n_boot: [Row("phi_r", None, phi_r_deg, phi_r_deg - 0.5, phi_r_deg + 0.5)],
    )


def _rows(case, geometry="periodic"):
    return rows_inverse.inverse_roundtrip_rows(
        case,
        ["run"],
        ["run"],
        PRESETS["quick"],
        AnalysisSettings(),
        np.random.default_rng(0),
        table=synthetic_table(),
        geometry=geometry,
    )


def test_exact_measurements_recover_the_held_out_truth(monkeypatch):
    for case in ROUNDTRIP_CASES:
        phi, d = case.phi_deg, case.dilatancy
        _stub_measurements(
            monkeypatch, theta_max(phi, d), theta_sh(phi, d), synthetic_phi_r(phi, d)
        )
        main, dilatancy = _rows(case)
        assert main.name == f"inverse_roundtrip_{case.key}" and main.theory == phi
        assert main.passed is True and abs(main.measured - phi) < 0.5
        assert dilatancy.theory == d and abs(dilatancy.measured - d) < 0.02


def test_a_biased_theta_sh_is_caught(monkeypatch):
    case = ROUNDTRIP_CASES[1]
    phi, d = case.phi_deg, case.dilatancy
    # theta_sh 4 deg high (the periodic cell's excess at phi = 65): s too large, the truth missed
    _stub_measurements(
        monkeypatch,
        theta_max(phi, d) + 4.0,
        theta_sh(phi, d) + 4.0,
        synthetic_phi_r(phi, d),
        half_width=0.3,
    )
    main, _ = _rows(case)
    assert main.passed is False


def test_without_runs_the_row_is_inconclusive():
    (row,) = rows_inverse.inverse_roundtrip_rows(
        ROUNDTRIP_CASES[0], [], [], PRESETS["quick"], AnalysisSettings(), np.random.default_rng(0)
    )
    assert row.check and row.passed is None and "no run" in row.note


def test_the_biaxial_rows_take_theta_sh_alone_where_theta_max_has_no_estimate(monkeypatch):
    """In the biaxial sample the far-field fit can find no mirror maximum: the biaxial rows then
    invert theta_sh alone (as ``mcepm infer`` does with one angle); the periodic rows stay
    inconclusive. Both angles exact: the same truth either way."""
    case = ROUNDTRIP_CASES[1]
    phi, d = case.phi_deg, case.dilatancy
    _stub_measurements(monkeypatch, None, theta_sh(phi, d), synthetic_phi_r(phi, d))
    (periodic,) = _rows(case)
    assert periodic.passed is None and "could not be measured" in periodic.note
    main, dilatancy = _rows(case, "biaxial")
    assert main.name == f"inverse_roundtrip_biaxial_{case.key}"
    assert dilatancy.name == f"inverse_roundtrip_biaxial_{case.key}_dilatancy"
    assert main.details["angles_used"] == ["theta_sh"] and "theta_sh alone" in main.note
    assert main.details["geometry"] == "biaxial"
    assert main.passed is True and abs(main.measured - phi) < 0.5
    _stub_measurements(monkeypatch, theta_max(phi, d), theta_sh(phi, d), synthetic_phi_r(phi, d))
    both, _ = _rows(case, "biaxial")
    assert both.details["angles_used"] == ["theta_max", "theta_sh"] and both.passed is True
    _stub_measurements(monkeypatch, theta_max(phi, d), None, synthetic_phi_r(phi, d))
    (no_sh,) = _rows(case, "biaxial")  # theta_max alone is not enough: theta_sh is required
    assert no_sh.passed is None and "could not be measured" in no_sh.note
