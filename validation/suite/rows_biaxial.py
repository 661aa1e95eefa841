"""Rows of the biaxial test: theta_sh and theta_max in the window, the band, and the envelope.

* ``theta_sh_biaxial_<case>`` -- the periodic row's estimator (two-Gaussian fit of the symmetrised
  ``S(theta)``) on the windows of biaxial runs, against eq:thetaSH, tolerance
  :data:`~mcepm.validation.suite.tolerances.THETA_SH_BIAXIAL_TOLERANCE_DEG`. Shown next to it (in
  ``details`` and the note): the Coulomb angle ``45 + phi_r/2`` (``phi_r`` of the biaxial envelope
  when it was run for this case, else the secant angle ``asin(q_r/s_r)`` of the same runs, which
  takes ``c_r = 0``) and the Roscoe angle ``45 + psi/2`` (``psi`` the dilation angle of the
  plastic flow: 0 without dilatancy, where the records show no plastic volume change).
  Companion ``..._plastic_field``: the final band direction of each run, mean over runs.
* ``theta_max_biaxial_phi65`` -- the periodic far-field estimator of ``C(r, d_eps)`` before the
  peak, against eq:thetaMax, tolerance
  :data:`~mcepm.validation.suite.tolerances.THETA_MAX_BIAXIAL_TOLERANCE_DEG` plus the
  lobe-bias bracket.
* ``phi_r_biaxial`` (with ``c_r_biaxial``, ``theta_mc_biaxial``, ``phi_peak_biaxial``) -- Mohr
  circles at the residual (and the peak) over the envelope pressures: the linear fit
  ``q = s sin(phi_r) + c_r cos(phi_r)``, the tangent line of the circles
  ``(s, q) = ((sigma_1 + sigma_3)/2, (sigma_1 - sigma_3)/2)``. No theory value.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from mcepm.validation.observables.estimates import interval, mean_with_ci
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis
from mcepm.validation.suite.plan import Case, SuitePreset
from mcepm.validation.suite.report import Row, check_within
from mcepm.validation.suite.tolerances import THETA_SH_BIAXIAL_TOLERANCE_DEG


def _ci(measurement):
    return measurement.ci if measurement.bootstrap is not None else (None, None)


def secant_friction_deg(analyses: Sequence[RunAnalysis]) -> float:
    """``asin(mean q_r / mean s_r)`` of runs at one pressure (degrees): the friction angle of a
    cohesionless envelope through their residual state."""
    q = float(np.mean([a.summary.sigma_r for a in analyses]))
    s = float(np.mean([a.summary.p_r for a in analyses]))
    return math.degrees(math.asin(min(max(q / s, -1.0), 1.0)))


def theta_sh_biaxial_rows(
    case: Case,
    analyses: Sequence[RunAnalysis],
    preset: SuitePreset,
    settings: AnalysisSettings,
    rng: np.random.Generator,
    *,
    phi_r_deg: float | None = None,
) -> list[Row]:
    """``theta_sh_biaxial_<case>`` and ``theta_sh_biaxial_<case>_plastic_field``."""
    from mcepm.theory import theta_mc, theta_sh
    from mcepm.validation.observables.theta_sh import theta_sh_measurement

    name = f"theta_sh_biaxial_{case.key}"
    theory = theta_sh(case.phi_deg, case.dilatancy)
    if not analyses:
        return [
            Row(
                name,
                theory,
                None,
                note="no run available",
                tolerance=THETA_SH_BIAXIAL_TOLERANCE_DEG,
                check=True,
            )
        ]
    window_settings = settings.for_window()
    m = theta_sh_measurement(analyses, rng, settings=window_settings, n_boot=preset.n_boot)
    passed, band = check_within(theory, m.estimate, _ci(m), THETA_SH_BIAXIAL_TOLERANCE_DEG)
    source = "envelope phi_r"
    if phi_r_deg is None:
        phi_r_deg, source = secant_friction_deg(analyses), "secant asin(q_r/s_r), c_r = 0"
    coulomb = theta_mc(phi_r_deg)
    psi = 0.0 if case.dilatancy == 0.0 else None
    roscoe = None if psi is None else 45.0 + psi / 2.0
    roscoe_text = "n/a (dilatant: psi not measured)" if roscoe is None else f"{roscoe:.2f}"
    window = analyses[0].geometry.box
    platens = analyses[0].parameters["loading"].get("platens") or "frictionless"
    details = dict(
        m.details,
        n_runs=m.n_runs,
        case=dataclasses.asdict(case),
        coulomb_deg=coulomb,
        coulomb_phi_deg=phi_r_deg,
        coulomb_source=source,
        roscoe_deg=roscoe,
        window=list(window),
        margin_h=settings.window_margin_h,
    )
    rows = [
        Row(
            name,
            theory,
            m.estimate,
            *_ci(m),
            tolerance=THETA_SH_BIAXIAL_TOLERANCE_DEG,
            passed=passed,
            check=True,
            note=(
                f"biaxial sample ({platens} platens), window = sample less "
                f"{settings.window_margin_h:g} h ({window[0]:.3g} x {window[1]:.3g}); "
                "S(theta) without wrap on [{:g}h, {:g} x window), ".format(
                    settings.s_r_min_h, settings.window_r_max_frac
                )
                + "two-Gaussian fit, angles from the lateral (extension) axis; "
                f"next to eq:thetaSH {theory:.2f}: Coulomb 45 + phi_r/2 = {coulomb:.2f} "
                f"(phi_r = {phi_r_deg:.2f}, {source}), Roscoe 45 + psi/2 = {roscoe_text} "
                f"(psi = 0: isochoric plastic flow); {band}"
            ),
            details=details,
        )
    ]
    angles = [a.band_angle_deg for a in analyses if a.band_angle_deg is not None]
    if angles:
        mean, boot = mean_with_ci(angles, rng)
        rows.append(
            Row(
                f"{name}_plastic_field",
                theory,
                mean,
                *interval(boot),
                paper=None,
                tolerance=None,
                passed=None,
                note=(
                    "final band direction of each run: the window's plastic-strain "
                    "field less scales above W/4, autocorrelated without wrap, "
                    "two-Gaussian fit; a free direction (no box); reported, no "
                    "criterion"
                ),
                details={"per_run": angles, "coulomb_deg": coulomb, "roscoe_deg": roscoe},
            )
        )
    return rows


def theta_max_biaxial_rows(
    case: Case,
    analyses: Sequence[RunAnalysis],
    preset: SuitePreset,
    settings: AnalysisSettings,
    rng: np.random.Generator,
) -> list[Row]:
    """``theta_max_biaxial_<case>``: the periodic far-field row on the windows of biaxial runs."""
    from mcepm.validation.suite.rows_angles import theta_max_rows

    rows = theta_max_rows(
        case, analyses, preset, settings.for_window(), rng, name=f"theta_max_biaxial_{case.key}"
    )
    main = rows[0]  # tolerance: THETA_MAX_BIAXIAL_TOLERANCE_DEG, the periodic row's allowance
    counts = [a.c_counts.get(tuple(settings.window_frac)) for a in analyses]
    events = sum(c[2] for c in counts if c is not None)
    main.note = (
        f"biaxial window; {events} event starts before the peak in "
        f"{len(analyses)} runs; " + main.note
    )
    return rows[:1] + [r for r in rows[1:] if r.name.endswith("_first_generation")]


def envelope_biaxial_rows(
    analyses: Sequence[RunAnalysis], rng: np.random.Generator, n_boot: int
) -> list[Row]:
    """``phi_r_biaxial``, ``c_r_biaxial``, ``theta_mc_biaxial`` (residual) and ``phi_peak_biaxial``
    (the same fit through the peaks)."""
    from mcepm.validation.suite.rows_material import envelope_rows

    rows = envelope_rows(analyses, rng, n_boot)
    renamed = []
    for row in rows:
        row.name = f"{row.name}_biaxial"
        row.paper = None
        row.note = (
            "biaxial sample: Mohr circles at the residual, (s, q) = ((sigma_1 + "
            "sigma_3)/2, (sigma_1 - sigma_3)/2); " + row.note
        )
        renamed.append(row)
    peaks = [
        dataclasses.replace(a.summary, sigma_r=a.summary.sigma_peak, p_r=a.summary.p_peak)
        for a in analyses
    ]
    peak_analyses = [
        dataclasses.replace(a, summary=s) for a, s in zip(analyses, peaks, strict=True)
    ]
    peak = envelope_rows(peak_analyses, rng, n_boot)[0]
    peak.name, peak.paper = "phi_peak_biaxial", None
    peak.note = "the same fit through the peak Mohr circles; " + peak.note.replace(
        "residual sigma_r = strain average of sigma over the last quarter of each run; ", ""
    )
    return renamed + [peak]


__all__ = [
    "envelope_biaxial_rows",
    "secant_friction_deg",
    "theta_max_biaxial_rows",
    "theta_sh_biaxial_rows",
]
