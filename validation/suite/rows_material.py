"""Rows of the elastic and macroscopic checks: FEM far field, stress-strain, failure envelope."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcepm.validation.observables.estimates import interval, mean_with_ci
from mcepm.validation.observables.run_analysis import RunAnalysis
from mcepm.validation.suite.plan import SuitePreset
from mcepm.validation.suite.report import Row
from mcepm.validation.suite.tolerances import FAR_FIELD_TOLERANCE, PAPER


def far_field_rows(preset: SuitePreset, rng: np.random.Generator) -> list[Row]:
    """``far_field_{pressure,shear}_{8,12,16}h`` (shear source) and ``far_field_dilation_shear_*``
    (dilation source): mean ring amplitude over source elements, bootstrap over sources."""
    from mcepm.sim.elastic_moduli import ElasticModuli
    from mcepm.sim.elasticity import ElasticProblem
    from mcepm.sim.mesh import build_periodic_mesh
    from mcepm.validation.observables.bootstrap import bootstrap_ci
    from mcepm.validation.observables.far_field import single_inclusion_check

    mesh = build_periodic_mesh(preset.far_field_n, rng=np.random.default_rng([preset.seed, 0]))
    problem = ElasticProblem(mesh, ElasticModuli(mu=1.0, K=2.0))
    rows = []
    for kind, components in (("shear", ("pressure", "shear")), ("dilation", ("shear",))):
        check = single_inclusion_check(
            preset.far_field_n,
            seed=preset.seed,
            n_sources=preset.far_field_sources,
            kind=kind,
            problem=problem,
        )
        for component in components:
            amps = getattr(check, component)
            for j, r0 in enumerate(check.ring_starts_h):
                values = amps[:, j]
                boot = bootstrap_ci(list(values), lambda s: float(np.mean(s)), rng, n_boot=1000)
                measured = float(np.mean(values))
                prefix = "far_field" if kind == "shear" else "far_field_dilation"
                name = f"{prefix}_{component}_{r0:g}h"
                rows.append(
                    Row(
                        name=name,
                        theory=1.0,
                        measured=measured,
                        ci_low=boot.ci_low,
                        ci_high=boot.ci_high,
                        paper=None,
                        tolerance=FAR_FIELD_TOLERANCE,
                        passed=bool(abs(measured - 1.0) <= FAR_FIELD_TOLERANCE),
                        check=True,
                        note=(
                            f"FEM/exact amplitude of {component} on ring "
                            f"[{r0:g}, {r0 + check.width_h:g})h, {kind} source, n = {check.n}, "
                            f"{values.size} source elements, periodic-image sum"
                        ),
                        details={
                            "per_source": values.tolist(),
                            "sources": check.sources.tolist(),
                            "psi_deg": check.psi_deg.tolist(),
                            "spread": [float(values.min()), float(values.max())],
                        },
                    )
                )
    return rows


def stress_strain_rows(
    analyses: Sequence[RunAnalysis], rng: np.random.Generator, pressure: float = 8.0
) -> list[Row]:
    """``sigma_y_p8`` and ``peak_strain_p8`` (peak strain in units of the measured eps_y)."""
    tag = f"p{pressure:g}"
    if not analyses:
        return []
    rows = []
    for key, name, note in (
        (
            "sigma_peak",
            f"sigma_y_{tag}",
            "mean peak shear stress sigma_y / c (no theory value: compared with the paper's ~8)",
        ),
        (
            "peak_strain_over_eps_y",
            f"peak_strain_{tag}",
            "strain at the peak in units of eps_y = sigma_y / (2 mu) (paper: peak 'around eps_y')",
        ),
    ):
        values = [getattr(a.summary, key) for a in analyses]
        mean, boot = mean_with_ci(values, rng)
        ci = interval(boot)
        rows.append(
            Row(
                name,
                None,
                mean,
                *ci,
                paper=PAPER.get(name),
                passed=None,
                note=note,
                details={"per_run": values, "n_runs": len(values)},
            )
        )
    return rows


def envelope_rows(
    analyses: Sequence[RunAnalysis], rng: np.random.Generator, n_boot: int
) -> list[Row]:
    """``phi_r``, ``c_r``, ``theta_mc`` from a linear Mohr-Coulomb fit of (p_r, sigma_r)."""
    from mcepm.theory import theta_mc
    from mcepm.validation.errors import FitFailedError
    from mcepm.validation.observables.envelope import envelope_with_ci

    pressures = [a.summary.pressure for a in analyses]
    counts = {p: pressures.count(p) for p in set(pressures)}
    if len(counts) < 2 or min(counts.values()) < 2:
        return [
            Row(
                name,
                None,
                None,
                paper=PAPER[name],
                note="needs >= 2 pressures with >= 2 samples each",
            )
            for name in ("phi_r", "c_r", "theta_mc")
        ]
    p_r = [a.summary.p_r for a in analyses]
    sigma_r = [a.summary.sigma_r for a in analyses]
    per_pressure = {
        f"{p:g}": {
            "sigma_r": float(
                np.mean([s for q, s in zip(pressures, sigma_r, strict=True) if q == p])
            ),
            "p_r": float(np.mean([s for q, s in zip(pressures, p_r, strict=True) if q == p])),
            "sigma_peak": float(
                np.mean([a.summary.sigma_peak for a in analyses if a.summary.pressure == p])
            ),
            "n": counts[p],
        }
        for p in sorted(counts)
    }
    # bootstrap strata: the nominal pressures; abscissa: the measured (strain-averaged) p_r
    try:
        result = envelope_with_ci(p_r, sigma_r, rng, groups=pressures, n_boot=n_boot)
    except FitFailedError as error:
        return [
            Row(name, None, None, paper=PAPER[name], note=f"envelope fit failed: {error}")
            for name in ("phi_r", "c_r", "theta_mc")
        ]
    residual = (
        "residual sigma_r = strain average of sigma over the last quarter of each run; "
        "linear fit sigma_r = p sin(phi_r) + c_r cos(phi_r) over "
        f"{len(analyses)} runs at p = {sorted(counts)}; no theory value"
    )
    details = {
        "per_pressure": per_pressure,
        "slope": result.fit.slope,
        "intercept": result.fit.intercept,
    }
    return [
        Row(
            "phi_r",
            None,
            result.fit.phi_r_deg,
            result.phi_r.ci_low,
            result.phi_r.ci_high,
            paper=PAPER["phi_r"],
            note=residual,
            details=details,
        ),
        Row(
            "c_r",
            None,
            result.fit.c_r,
            result.c_r.ci_low,
            result.c_r.ci_high,
            paper=PAPER["c_r"],
            note="macroscopic cohesion from the same fit (units of c)",
        ),
        Row(
            "theta_mc",
            None,
            theta_mc(result.fit.phi_r_deg),
            result.theta_mc.ci_low,
            result.theta_mc.ci_high,
            paper=PAPER["theta_mc"],
            note="theta_MC = 45 + phi_r/2 (mcepm.theory.theta_mc) of the measured phi_r; the "
            "paper's point is that it differs from theta_sh",
        ),
    ]


__all__ = ["envelope_rows", "far_field_rows", "stress_strain_rows"]
