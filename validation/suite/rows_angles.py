"""Rows of the angle checks: theta_max (eq:thetaMax) and theta_sh (eq:thetaSH) per case."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from mcepm.validation.observables.estimates import interval, mean_with_ci
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis
from mcepm.validation.observables.theta_max import theta_max_measurement
from mcepm.validation.observables.theta_sh import theta_sh_measurement, theta_sh_versus_strain
from mcepm.validation.suite.plan import Case, SuitePreset
from mcepm.validation.suite.report import Row, check_within
from mcepm.validation.suite.tolerances import (
    PAPER,
    PERSISTENCE_THRESHOLD,
    THETA_MAX_TOLERANCE_DEG,
    THETA_SH_TOLERANCE_DEG,
)


def _deg(value) -> str:
    return "fit fails" if value is None else f"{value:+.2f} deg"


def _reason(measurement) -> str:
    reason = measurement.details.get("reason") if measurement.estimate is None else None
    return f" [not measured: {reason}]" if reason else ""


def _ci(measurement):
    return measurement.ci if measurement.bootstrap is not None else (None, None)


def theta_max_rows(
    case: Case,
    analyses: Sequence[RunAnalysis],
    preset: SuitePreset,
    settings: AnalysisSettings,
    rng: np.random.Generator,
    name: str | None = None,
) -> list[Row]:
    """``theta_max_<case>`` (far-field harmonic estimator vs theory) and its companions
    ``..._far_gauss``, ``..._paper_estimator``, ``..._paper_window`` (reported, no pass/fail)."""
    from mcepm.theory import theta_max
    from mcepm.validation.observables.bias import LobeBias, lobe_bias

    name = name or f"theta_max_{case.key}"
    theory = theta_max(case.phi_deg, case.dilatancy)
    s = math.sin(math.radians(case.phi_deg)) + case.dilatancy
    if not analyses:
        return [
            Row(
                name,
                theory,
                None,
                note="no run available",
                passed=None,
                tolerance=THETA_MAX_TOLERANCE_DEG,
                check=True,
            )
        ]
    geom = analyses[0].geometry
    shape = geom.element_map(settings.cells_per_h).shape
    h, l_min = geom.h, min(geom.box)
    far = theta_max_measurement(
        analyses, rng, settings=settings, estimator="far_field", n_boot=preset.n_boot
    )
    try:
        bias = lobe_bias(
            shape,
            geom.box,
            s,
            settings.far_r_min_h * h,
            settings.far_r_max_l * l_min,
            estimator="harmonic",
            kmax=settings.kmax,
            radial_power=settings.far_radial_power,
        )
    except ValueError:  # annulus empty on this mesh (n too small)
        bias = LobeBias(theory, None, None)
    passed, band = check_within(
        theory,
        far.estimate,
        _ci(far),
        THETA_MAX_TOLERANCE_DEG,
        bias_low=bias.low,
        bias_high=bias.high,
    )
    by_lag = {}
    for lag in settings.lags:
        m = (
            theta_max_measurement(
                analyses, rng, settings=settings, estimator="far_field", lag=lag, n_boot=0
            )
            if lag
            else far
        )
        by_lag[lag * settings.bin_width_frac] = m.estimate
    details = dict(
        far.details,
        per_beta=far.per_beta,
        n_runs=far.n_runs,
        estimator_bias_deg={"signed_lobe": bias.signed, "positive_lobe": bias.positive},
        theta_by_delta_eps_frac=by_lag,
        case=dataclasses.asdict(case),
    )
    rows = [
        Row(
            name,
            theory,
            far.estimate,
            *_ci(far),
            paper=PAPER.get(name),
            tolerance=THETA_MAX_TOLERANCE_DEG,
            passed=passed,
            check=True,
            note=(
                "far-field harmonic kmax=2 fit of connected C(r, d_eps < "
                f"{settings.bin_width_frac:g} eps_y) on [{settings.far_r_min_h:g}h, "
                f"L/{1 / settings.far_r_max_l:g}), "
                f"r^2-weighted, window {list(settings.window_frac)} eps_y, "
                "beta-pooled loading frame; bias bracket "
                f"[{bias.low:.2f}, {bias.high:.2f}] deg; "
                f"{band}{_reason(far)}"
            ),
            details=details,
        )
    ]
    first = theta_max_measurement(
        analyses, rng, settings=settings, estimator="first_generation", n_boot=preset.n_boot
    )
    would, band_first = check_within(
        theory,
        first.estimate,
        _ci(first),
        THETA_MAX_TOLERANCE_DEG,
        bias_low=bias.low,
        bias_high=bias.high,
    )
    verdict = {True: "would pass", False: "would fail", None: "inconclusive"}[would]
    rows.append(
        Row(
            f"{name}_first_generation",
            theory,
            first.estimate,
            *_ci(first),
            paper=None,
            tolerance=THETA_MAX_TOLERANCE_DEG,
            passed=None,
            note=(
                "diagnostic (added after the first quick run, so not a pass/fail row): "
                "the same harmonic far-field fit of the trigger -> first-generation map "
                f"({first.details.get('n_events', 0)} events of "
                f"{first.details.get('n_avalanches', 0)} avalanches), the response to "
                "one transformation; expected near theory + positive-lobe bias "
                f"{_deg(bias.positive)}; "
                f"{verdict} the same criterion ({band_first}){_reason(first)}"
            ),
            details=dict(first.details, per_beta=first.per_beta),
            estimator="first_generation",
        )
    )
    gauss = theta_max_measurement(
        analyses, rng, settings=settings, estimator="far_field_gauss", n_boot=preset.n_boot
    )
    try:
        gbias = lobe_bias(
            shape,
            geom.box,
            s,
            settings.far_r_min_h * h,
            settings.far_r_max_l * l_min,
            estimator="gaussian",
            radial_power=settings.far_radial_power,
            n_bins=settings.c_bins,
        )
    except ValueError:
        gbias = LobeBias(theory, None, None)
    rows.append(
        Row(
            f"{name}_far_gauss",
            theory,
            gauss.estimate,
            *_ci(gauss),
            paper=None,
            tolerance=None,
            passed=None,
            note=(
                "secondary far-field estimator (Gaussian fit of the symmetrised "
                f"r^2-weighted C(theta)); ideal-lobe bias: signed {_deg(gbias.signed)}, "
                f"positive part {_deg(gbias.positive)}; not a pass/fail check"
                f"{_reason(gauss)}"
            ),
            details=dict(gauss.details, per_beta=gauss.per_beta),
            estimator="far_gauss",
        )
    )
    paper = theta_max_measurement(
        analyses, rng, settings=settings, estimator="paper", n_boot=preset.n_boot
    )
    rows.append(
        Row(
            f"{name}_paper_estimator",
            theory,
            paper.estimate,
            *_ci(paper),
            paper=PAPER.get(name),
            tolerance=None,
            passed=None,
            note=(
                "the paper's estimator: Gaussian fit of raw C(theta) on r < L/16 "
                f"(= {settings.paper_r_max_l * l_min / h:.3g} h here); near field, "
                "reported next to the paper, not compared with the far-field theory"
                f"{_reason(paper)}"
            ),
            details=dict(paper.details, per_beta=paper.per_beta),
            estimator="paper_estimator",
        )
    )
    for window in settings.extra_windows:
        extra = theta_max_measurement(
            analyses,
            rng,
            settings=settings,
            estimator="far_field",
            window=window,
            n_boot=preset.n_boot,
        )
        label = (
            "paper_window" if tuple(window) == (0.25, 0.7) else f"window{window[0]:g}_{window[1]:g}"
        )
        rows.append(
            Row(
                f"{name}_{label}",
                theory,
                extra.estimate,
                *_ci(extra),
                paper=PAPER.get(name),
                tolerance=None,
                passed=None,
                note=(
                    f"far-field estimator in the paper's window {list(window)} eps_y "
                    f"({extra.details.get('n_pairs', 0)} event pairs): the suite's "
                    f"window is {list(settings.window_frac)} because this model's "
                    f"activity before 0.7 eps_y is sparse{_reason(extra)}"
                ),
                details=dict(extra.details, per_beta=extra.per_beta),
                estimator=label,
            )
        )
    return rows


def theta_sh_rows(
    case: Case,
    analyses: Sequence[RunAnalysis],
    preset: SuitePreset,
    settings: AnalysisSettings,
    rng: np.random.Generator,
    name: str | None = None,
) -> list[Row]:
    """``theta_sh_<case>`` (vs theory, tolerance 3 deg) and ``permanent_band_<case>``."""
    from mcepm.theory import theta_sh

    name = name or f"theta_sh_{case.key}"
    band_name = name.replace("theta_sh", "permanent_band", 1)
    theory = theta_sh(case.phi_deg, case.dilatancy)
    if not analyses:
        return [
            Row(
                name,
                theory,
                None,
                note="no run available",
                tolerance=THETA_SH_TOLERANCE_DEG,
                check=True,
            )
        ]
    m = theta_sh_measurement(analyses, rng, settings=settings, n_boot=preset.n_boot)
    passed, band = check_within(theory, m.estimate, _ci(m), THETA_SH_TOLERANCE_DEG)
    versus = theta_sh_versus_strain(analyses, settings=settings)
    rows = [
        Row(
            name,
            theory,
            m.estimate,
            *_ci(m),
            paper=PAPER.get(name),
            tolerance=THETA_SH_TOLERANCE_DEG,
            passed=passed,
            check=True,
            note=(
                "two-Gaussian fit (45-135 deg) of mirror-symmetrised, beta-averaged "
                f"S(theta) on [{settings.s_r_min_h:g}h, L/{1 / settings.s_r_max_l:g}), "
                "windows "
                f"{m.details.get('windows_frac')} eps_y (width {settings.s_width_frac:g}); "
                f"{band}{_reason(m)}"
            ),
            details=dict(
                m.details,
                per_beta=m.per_beta,
                n_runs=m.n_runs,
                theta_sh_versus_strain=versus,
                case=dataclasses.asdict(case),
            ),
        )
    ]
    values = [a.persistence for a in analyses if a.persistence is not None]
    if values:
        mean, boot = mean_with_ci(values, rng)
        ci = interval(boot)
        formed = None if ci[0] is None else bool(ci[0] > PERSISTENCE_THRESHOLD)
        verdict = {True: "yes", False: "no", None: "undetermined (no interval)"}[formed]
        rows.append(
            Row(
                band_name,
                None,
                mean,
                *ci,
                paper=None,
                tolerance=None,
                passed=None,
                note=(
                    f"late-activity persistence (corr. of windows 0.5 eps_y apart); "
                    f"permanent band formed: {verdict} (criterion: 90% CI above "
                    f"{PERSISTENCE_THRESHOLD:g}); the paper reports permanent "
                    "bands at phi = 65"
                ),
                details={"per_run": values, "band_formed": formed},
                estimator="permanent_band",
            )
        )
    rows += _band_flow_rows(name, case, rows[0], analyses, settings, rng)
    return rows


def _band_flow_rows(
    name: str,
    case: Case,
    measured: Row,
    analyses: Sequence[RunAnalysis],
    settings: AnalysisSettings,
    rng: np.random.Generator,
) -> list[Row]:
    """``<name>_plastic_field`` (the runs' box-quantised final bands), ``band_flow_rotation_<case>``
    (psi; see :mod:`mcepm.validation.observables.band_flow`) and ``<name>_vs_misaligned_theory``
    (the measured theta_sh against :func:`mcepm.theory.misaligned_band.theta_sh_misaligned` at the
    measured psi), all reported without a criterion; intervals: bootstrap over runs."""
    from mcepm.theory.misaligned_band import theta_sh_misaligned

    theory = measured.theory
    banded = [a for a in analyses if a.band is not None]
    if not banded:
        return []
    angles = [a.band.angle_deg for a in banded]
    per_run = [
        {
            "beta": a.beta_deg,
            "mode": list(a.band.mode),
            "angle": a.band.angle_deg,
            "mirrored": a.band.mirrored,
            "power_fraction": a.band.power_fraction,
            "psi": a.flow_rotation_deg,
        }
        for a in banded
    ]
    mean, boot = mean_with_ci(angles, rng)
    ci = interval(boot)
    rows = [
        Row(
            f"{name}_plastic_field",
            theory,
            mean,
            *ci,
            paper=None,
            tolerance=None,
            passed=None,
            note=(
                "direction of the dominant Fourier mode (|k| <= "
                f"{settings.band_k_max} box wavenumbers) of each "
                "run's final plastic-strain field, folded to [0, 90] deg: a closed-band "
                "direction of the box by construction; reported, no criterion"
            ),
            details={"per_run": per_run},
            estimator="plastic_field",
        )
    ]
    psis = [a.flow_rotation_deg for a in banded]
    mean_psi, boot = mean_with_ci(psis, rng)
    psi_ci = interval(boot)
    rows.append(
        Row(
            name.replace("theta_sh", "band_flow_rotation", 1),
            0.0,
            mean_psi,
            *psi_ci,
            paper=None,
            tolerance=None,
            passed=None,
            note=(
                "rotation psi of the deviatoric eigenstrain of the "
                f"{settings.flow_top_fraction:.0%} most-strained elements from the "
                "loading axes, towards the band (> 0), from the final state (all events, "
                "with or without --exclude-tension); eq:thetaSH assumes aligned "
                "transformations (psi = 0); reported, no criterion"
            ),
            details={"per_run": psis},
            estimator="band_flow_rotation",
        )
    )
    if measured.measured is None:
        return rows
    try:
        predicted = theta_sh_misaligned(case.phi_deg, mean_psi, case.dilatancy)
        span = (
            [theta_sh_misaligned(case.phi_deg, v, case.dilatancy) for v in psi_ci]
            if None not in psi_ci
            else None
        )
    except (ValueError, ArithmeticError) as error:  # |psi| > 45, or the branch is lost (phi ~ 90)
        rows.append(
            Row(
                f"{name}_vs_misaligned_theory",
                None,
                measured.measured,
                measured.ci_low,
                measured.ci_high,
                paper=None,
                tolerance=None,
                passed=None,
                note=f"rotated slip line not evaluated at psi = {mean_psi:.2f}: {error}",
                details={"psi": mean_psi, "psi_ci90": list(psi_ci)},
                estimator="vs_misaligned_theory",
            )
        )
        return rows
    span_text = "" if span is None else f" ({span[0]:.2f}-{span[1]:.2f} over psi's interval)"
    rows.append(
        Row(
            f"{name}_vs_misaligned_theory",
            predicted,
            measured.measured,
            measured.ci_low,
            measured.ci_high,
            paper=None,
            tolerance=None,
            passed=None,
            note=(
                "the theta_sh estimate against eq:thetaSH extended to a line of "
                f"transformations rotated by the measured psi = {mean_psi:.2f} deg in an "
                "aligned background, local optimum continued from psi = 0 (a "
                "self-consistency statement, not which band forms: for imposed psi > 0 "
                f"the mirror band wins; theory/misaligned_band.py){span_text}; a "
                "hypothesis formed after the data were seen: reported, no criterion"
            ),
            details={"psi": mean_psi, "psi_ci90": list(psi_ci), "theory_over_psi_ci90": span},
            estimator="vs_misaligned_theory",
        )
    )
    return rows


__all__ = ["theta_max_rows", "theta_sh_rows"]
