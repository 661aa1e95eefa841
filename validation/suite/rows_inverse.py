"""Rows ``inverse_roundtrip_<case>`` and ``inverse_roundtrip_biaxial_<case>`` (docs/inverse.md):
runs at a held-out local (phi, d) (:data:`mcepm.validation.suite.plan.ROUNDTRIP_CASES`) ->
measured theta_max, theta_sh (p = 8 runs) and phi_r (envelope over the pressures) -> (phi, d)
inferred as ``mcepm infer`` does (the theory's s from the angles, the packaged calibration's phi_r
map of the runs' geometry) -> compared with the truth (criterion:
:data:`mcepm.validation.suite.tolerances.ROUNDTRIP_LEVEL`).

The periodic rows need both angles. The biaxial rows (the experiment's geometry, its calibration
``examples/calibration_biaxial.toml``; angles on the measurement window) take theta_sh alone where
theta_max has no estimate, as ``mcepm infer`` does with one angle (fixed before their runs,
``studies/biaxial_inverse_roundtrip/plan.md``): in that sample the far-field fit finds no mirror
maximum at high friction (``theta_max_biaxial_phi65``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from mcepm.validation.inverse.local_inference import standard_error as _se
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis
from mcepm.validation.observables.theta_max import theta_max_measurement
from mcepm.validation.observables.theta_sh import theta_sh_measurement
from mcepm.validation.suite.plan import Case, SuitePreset
from mcepm.validation.suite.report import Row
from mcepm.validation.suite.rows_material import envelope_rows
from mcepm.validation.suite.tolerances import ROUNDTRIP_LEVEL


def _interval_or_none(measurement) -> list | None:
    return None if measurement.bootstrap is None else list(measurement.ci)


def _inconclusive(name: str, case: Case, reason: str, details: dict) -> list[Row]:
    return [
        Row(
            name,
            case.phi_deg,
            None,
            tolerance=None,
            passed=None,
            check=True,
            note=f"inconclusive: {reason}",
            details=details,
        )
    ]


def inverse_roundtrip_rows(
    case: Case,
    angle_runs: Sequence[RunAnalysis],
    envelope_runs: Sequence[RunAnalysis],
    preset: SuitePreset,
    settings: AnalysisSettings,
    rng: np.random.Generator,
    table=None,
    *,
    geometry: str = "periodic",
) -> list[Row]:
    """``inverse_roundtrip_<case>`` (phi inferred vs the true phi; the check) and
    ``inverse_roundtrip_<case>_dilatancy`` (d inferred vs the true d; reported, the check's
    criterion includes it); ``geometry="biaxial"``: ``inverse_roundtrip_biaxial_<case>...`` of
    biaxial runs (window settings, one angle allowed; see the module docstring). ``table``: a
    calibration table (default: the packaged one of ``geometry``)."""
    from mcepm.theory import infer_friction
    from mcepm.validation.inverse.calibration import load_table
    from mcepm.validation.inverse.local_inference import infer_local

    biaxial = geometry == "biaxial"
    name = f"inverse_roundtrip_{'biaxial_' if biaxial else ''}{case.key}"
    settings = settings.for_window() if biaxial else settings
    details: dict = {"case": dataclasses.asdict(case), "geometry": geometry}
    if not angle_runs:
        return _inconclusive(name, case, "no run available", details)
    theta_max = theta_max_measurement(angle_runs, rng, settings=settings, n_boot=preset.n_boot)
    theta_sh = theta_sh_measurement(angle_runs, rng, settings=settings, n_boot=preset.n_boot)
    envelope = {
        row.name: row
        for row in envelope_rows(list(angle_runs) + list(envelope_runs), rng, preset.n_boot)
    }
    phi_r = envelope["phi_r"]
    details.update(
        theta_max_deg=theta_max.estimate,
        theta_max_ci=_interval_or_none(theta_max),
        theta_sh_deg=theta_sh.estimate,
        theta_sh_ci=_interval_or_none(theta_sh),
        phi_r_deg=phi_r.measured,
        phi_r_ci=[phi_r.ci_low, phi_r.ci_high],
    )
    angle_se = {"max": _se(theta_max.ci), "sh": _se(theta_sh.ci)}
    measured = {
        key: m.estimate is not None and angle_se[key] is not None
        for key, m in (("max", theta_max), ("sh", theta_sh))
    }
    if not all(measured.values()) and not (biaxial and measured["sh"]):
        return _inconclusive(
            name, case, "an angle (or its interval) could not be measured", details
        )
    details["angles_used"] = [f"theta_{key}" for key, ok in measured.items() if ok]
    if phi_r.measured is None or _se((phi_r.ci_low, phi_r.ci_high)) is None:
        return _inconclusive(name, case, "phi_r (or its interval) could not be measured", details)
    try:
        table = load_table(geometry=geometry) if table is None else table
        theory = infer_friction(
            theta_max.estimate if measured["max"] else None,
            theta_sh.estimate,
            theta_max_se=angle_se["max"] if measured["max"] else None,
            theta_sh_se=angle_se["sh"],
        )
        local = infer_local(
            phi_r.measured,
            _se((phi_r.ci_low, phi_r.ci_high)),
            table,
            rng,
            s=theory.s.value,
            s_se=theory.s.se,
        )
    except (ValueError, OSError) as error:
        return _inconclusive(name, case, str(error), details)
    details.update(
        s=theory.s.as_dict(),
        consistency=None if theory.consistency is None else theory.consistency.as_dict(),
        local=local.as_dict(),
        calibration=table.provenance.get("spec_sha256"),
    )
    truth_phi, truth_d = case.phi_deg, case.dilatancy
    if local.phi_deg is None:  # the truth is inside the box: the inversion missed it
        passed = False
    elif None in local.phi_ci or None in local.dilatancy_ci:
        passed = None
    else:
        passed = bool(
            local.phi_ci[0] <= truth_phi <= local.phi_ci[1]
            and local.dilatancy_ci[0] <= truth_d <= local.dilatancy_ci[1]
        )
    d_text = (
        "no solution"
        if local.dilatancy is None
        else f"d = {local.dilatancy:.3f} [{local.dilatancy_ci[0]:.3f}, {local.dilatancy_ci[1]:.3f}]"
        if None not in local.dilatancy_ci
        else f"d = {local.dilatancy:.3f}"
    )
    theta_max_text = (
        f"{theta_max.estimate:.2f}" if measured["max"] else "not measured (theta_sh alone)"
    )
    note = (
        f"held-out local (phi, d) = ({truth_phi:g}, {truth_d:g}): theta_max "
        f"{theta_max_text}, theta_sh {theta_sh.estimate:.2f} (p = 8 runs) -> s = "
        f"{theory.s.value:.3f} +- {theory.s.se:.3f}; phi_r {phi_r.measured:.2f} (envelope) -> "
        f"inferred {d_text}; pass iff both truths lie in the {ROUNDTRIP_LEVEL:.0%} intervals"
        + (f"; {'; '.join(local.notes)}" if local.notes else "")
    )
    return [
        Row(
            name,
            truth_phi,
            local.phi_deg,
            *local.phi_ci,
            tolerance=None,
            passed=passed,
            check=True,
            note=note,
            details=details,
        ),
        Row(
            f"{name}_dilatancy",
            truth_d,
            local.dilatancy,
            *local.dilatancy_ci,
            tolerance=None,
            passed=None,
            note="the inferred d of the same inversion (reported; the check above includes it)",
        ),
    ]


__all__ = ["inverse_roundtrip_rows"]
