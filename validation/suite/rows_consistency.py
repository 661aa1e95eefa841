"""Rows ``angle_consistency_<case>``: the measured ``cos 2theta_sh / cos 2theta_max`` against the
theory's 2 (:mod:`mcepm.validation.observables.consistency`, tolerance by
:func:`mcepm.validation.suite.tolerances.angle_consistency_tolerance`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from mcepm.validation.observables.consistency import angle_consistency_measurement
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis
from mcepm.validation.suite.plan import Case, SuitePreset
from mcepm.validation.suite.report import Row, check_within
from mcepm.validation.suite.tolerances import ANGLE_CONSISTENCY_THEORY, angle_consistency_tolerance

#: Cases with a consistency row (the names fixed when the rows were added, 3b47ca3).
CONSISTENCY_CASES = ("phi65", "phi30")


def _theta_max_bias(case: Case, analyses: Sequence[RunAnalysis], settings: AnalysisSettings):
    """The theta_max estimator's lobe-bias bracket (degrees) on these runs' grid and annulus, as
    the theta_max rows compute it."""
    from mcepm.validation.observables.bias import lobe_bias

    geometry = analyses[0].geometry
    shape = geometry.element_map(settings.cells_per_h).shape
    s = math.sin(math.radians(case.phi_deg)) + case.dilatancy
    try:
        bias = lobe_bias(
            shape,
            geometry.box,
            s,
            settings.far_r_min_h * geometry.h,
            settings.far_r_max_l * min(geometry.box),
            estimator="harmonic",
            kmax=settings.kmax,
            radial_power=settings.far_radial_power,
        )
    except ValueError:  # annulus empty on this mesh
        return 0.0, 0.0
    return bias.low, bias.high


def angle_consistency_rows(
    case: Case,
    analyses: Sequence[RunAnalysis],
    preset: SuitePreset,
    settings: AnalysisSettings,
    rng: np.random.Generator,
    *,
    name: str | None = None,
) -> list[Row]:
    """``angle_consistency_<case>`` (or ``name``) from the runs ``analyses`` (both angles from the
    same runs, paired bootstrap); details: both angles, ``D = cos 2theta_sh - 2 cos 2theta_max``
    and ``s`` from each angle alone. A biaxial run's rows take ``settings.for_window()`` (its
    window's maps and annulus)."""
    name = name or f"angle_consistency_{case.key}"
    if not analyses:
        return [Row(name, ANGLE_CONSISTENCY_THEORY, None, note="no run available", check=True)]
    bias = _theta_max_bias(case, analyses, settings)
    tolerance, bias_low, bias_high = angle_consistency_tolerance(case.phi_deg, case.dilatancy, bias)
    m = angle_consistency_measurement(analyses, rng, settings=settings, n_boot=preset.n_boot)
    passed, band = check_within(
        ANGLE_CONSISTENCY_THEORY, m.ratio, m.ci, tolerance, bias_low=bias_low, bias_high=bias_high
    )

    def s_from(theta, factor):
        return None if theta is None else -factor * math.cos(2.0 * math.radians(theta))

    details = dict(
        m.details,
        theta_max_deg=m.theta_max_deg,
        theta_sh_deg=m.theta_sh_deg,
        difference_cos2sh_minus_2cos2max=m.difference,
        s_from_theta_max=s_from(m.theta_max_deg, 4.0),
        s_from_theta_sh=s_from(m.theta_sh_deg, 2.0),
        per_beta=m.per_beta,
        n_runs=m.n_runs,
        theta_max_bias_deg=list(bias),
        case=dataclasses.asdict(case),
    )
    angles = (
        ""
        if None in (m.theta_max_deg, m.theta_sh_deg)
        else f"theta_max {m.theta_max_deg:.2f}, theta_sh {m.theta_sh_deg:.2f} deg; "
    )
    note = (
        "cos 2theta_sh / cos 2theta_max of the same runs (theta_max: far-field harmonic "
        f"estimator in {list(settings.window_frac)} eps_y; theta_sh: two-Gaussian fit of the "
        "late windows), paired bootstrap over runs stratified by beta; theory 2 for every "
        f"(phi, d); {angles}tolerance: the theta rows' +-2/+-3 deg propagated in quadrature, "
        f"bias: theta_max's lobe bracket propagated; {band}"
        + (f" [not measured: {m.details['reason']}]" if "reason" in m.details else "")
    )
    return [
        Row(
            name,
            ANGLE_CONSISTENCY_THEORY,
            m.ratio,
            *m.ci,
            paper=None,
            tolerance=tolerance,
            passed=passed,
            check=True,
            note=note,
            details=details,
        )
    ]


__all__ = ["CONSISTENCY_CASES", "angle_consistency_rows"]
