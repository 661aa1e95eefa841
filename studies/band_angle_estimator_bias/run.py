"""The study ``studies/band_angle_estimator_bias/plan.md``: the two per-run angle estimators
of the activity-vs-band test on straight synthetic bands of known direction.

The same field (one straight band, :func:`~mcepm.validation.observables.band_bias.band_activity`)
goes to both estimators as the test applies them to one run: ``theta_S`` (two-Gaussian fit of the
field's one-window, one-run ``S(theta)``,
:func:`~mcepm.validation.observables.band_bias.pooled_fit` of one
:func:`~mcepm.validation.observables.band_bias.synthetic_run`) and ``theta_band``
(:func:`~mcepm.validation.observables.biaxial_analysis.band_fit` of the field as plastic strain per
element). Their biases are matched to the fitted peak widths of real runs and differenced:
``D_est = b_S* - b_band*`` is the estimators' part of the test's statistic.

``python -m studies.band_angle_estimator_bias.run --runs DIR [--ledger DIR] [--backend NAME]
[--mesh-seed S] [--json OUT]``: ``--ledger`` (default ``ledger_n80_exact``) gives the real runs'
entries (the row's case) and the mesh; ``--runs`` the folder of their run files (final plastic
strain). Angles in degrees from the extension axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.band_bias import (
    band_activity,
    band_points,
    mean_width_deg,
    pooled_fit,
    synthetic_run,
)
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.observables.window import MeasurementWindow
from studies.shared.runner import (
    add_ledger_options,
    entry_window,
    match_cells,
    real_run_files,
    row_entries,
    shown_path,
    shown_value,
    study_command,
)

#: The plan's fixed choices (band_angle_estimator_bias/plan.md).
THETAS_DEG = (58.47, 60.0)
WIDTHS_H = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0)
N_POSITIONS = 8
MIN_POSITIONS = 4
NEGLIGIBLE_DEG = 0.3
MESH_SEED = 300
#: The real runs whose widths are matched: seeds 300-307 of the row's case.
REAL_SEEDS = tuple(range(300, 308))


def band_fit_of(
    window: MeasurementWindow,
    plastic_strain: np.ndarray,
    areas: np.ndarray,
    settings: AnalysisSettings,
):
    """:func:`~mcepm.validation.observables.biaxial_analysis.band_fit` of ``plastic_strain,
    areas (n_el,)`` with the annulus and bins that ``analyse_biaxial_run`` uses
    (``band_fit_settings``)."""
    from mcepm.validation.observables.biaxial_analysis import band_fit, band_fit_settings

    return band_fit(window, plastic_strain, areas, **band_fit_settings(settings))


def _mean(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if len(values) >= MIN_POSITIONS else None


def estimator_cell(
    window: MeasurementWindow,
    centroids: np.ndarray,
    areas: np.ndarray,
    settings: AnalysisSettings,
    theta0_deg: float,
    width_h: float,
    *,
    n_positions: int = N_POSITIONS,
) -> dict[str, Any]:
    """One grid cell: both estimators on the ``n_positions`` bands of direction ``theta0_deg``
    and width ``width_h`` h at :func:`band_points` (``centroids (n_el, 2)``, ``areas (n_el,)``).

    Returns ``theta0_deg, width_h``, the per-position angles ``theta_s_deg``, ``theta_band_deg``
    (None where that fit fails), the counts of failed fits ``failed_s``, ``failed_band``,
    ``b_s_deg, b_band_deg`` (mean angle over the positions whose fit succeeds, less ``theta0``),
    ``d_deg`` (mean of ``theta_S - theta_band`` over positions with both) and the mean fitted
    peak widths ``sigma_s_deg, sigma_band_deg``; a mean over fewer than :data:`MIN_POSITIONS`
    positions is None."""
    theta_s: list[float | None] = []
    theta_band: list[float | None] = []
    sigma_s: list[float] = []
    sigma_band: list[float] = []
    for point in band_points(window, n_positions):
        activity = band_activity(
            centroids, areas, window.inside, theta0_deg, width_h * window.h, point
        )
        try:
            fit = pooled_fit([synthetic_run(window, areas, activity, settings)], settings)
        except FitFailedError:
            theta_s.append(None)
        else:
            theta_s.append(fit.theta_sh_deg)
            sigma_s.append(mean_width_deg(fit))
        try:
            fit = band_fit_of(window, activity / areas, areas, settings)
        except FitFailedError:
            theta_band.append(None)
        else:
            theta_band.append(fit.theta_sh_deg)
            sigma_band.append(mean_width_deg(fit))
    s_ok = [t for t in theta_s if t is not None]
    band_ok = [t for t in theta_band if t is not None]
    both = [
        a - b for a, b in zip(theta_s, theta_band, strict=True) if a is not None and b is not None
    ]
    mean_s, mean_band = _mean(s_ok), _mean(band_ok)
    return {
        "theta0_deg": float(theta0_deg),
        "width_h": float(width_h),
        "theta_s_deg": theta_s,
        "theta_band_deg": theta_band,
        "failed_s": len(theta_s) - len(s_ok),
        "failed_band": len(theta_band) - len(band_ok),
        "b_s_deg": None if mean_s is None else mean_s - theta0_deg,
        "b_band_deg": None if mean_band is None else mean_band - theta0_deg,
        "d_deg": _mean(both),
        "sigma_s_deg": _mean(sigma_s),
        "sigma_band_deg": _mean(sigma_band),
    }


def real_widths(entries: Sequence, runs: Path, settings: AnalysisSettings) -> dict[str, Any]:
    """Mean fitted peak widths of real runs, one fit per run
    (:func:`~studies.shared.runner.real_run_files` checked
    first): ``sigma_s_deg`` of each entry's own late-window S(theta) fit, ``sigma_band_deg`` of
    the band fit of its run file's final plastic strain (where ``analyse_biaxial_run`` fits one:
    a structured window); a run whose fit fails is counted, not used. No angle is returned (the
    plan: these runs' angles are not recomputed)."""
    from mcepm.sim.run_file import read_run
    from mcepm.validation.observables.biaxial_analysis import measurement_window
    from mcepm.validation.observables.theta_sh import two_gaussian_fit

    paths = real_run_files(entries, runs)
    window_settings = settings.for_window()
    per_run: list[dict[str, Any]] = []
    for entry, path in zip(entries, paths, strict=True):
        widths: dict[str, Any] = {"run": entry.run, "sigma_s_deg": None, "sigma_band_deg": None}
        try:
            fit = two_gaussian_fit([entry], settings.late_centres, window_settings)
            widths["sigma_s_deg"] = mean_width_deg(fit)
        except FitFailedError:
            pass
        run = read_run(path, with_records=False)  # the final fields only
        window = measurement_window(run, window_settings)
        strain = np.asarray(run.state.plastic_strain, dtype=float)
        if np.std(strain[window.inside]) > 0:
            areas = np.asarray(run.mesh["areas"], dtype=float)
            try:
                widths["sigma_band_deg"] = mean_width_deg(
                    band_fit_of(window, strain, areas, settings)
                )
            except FitFailedError:
                pass
        per_run.append(widths)
    sigma_s = [r["sigma_s_deg"] for r in per_run if r["sigma_s_deg"] is not None]
    sigma_band = [r["sigma_band_deg"] for r in per_run if r["sigma_band_deg"] is not None]
    if not sigma_s or not sigma_band:
        raise FitFailedError("no real run gives both widths")
    return {
        "runs": [e.run for e in entries],
        "sigma_s_deg": float(np.mean(sigma_s)),
        "sigma_band_deg": float(np.mean(sigma_band)),
        "per_run": per_run,
        "failed_fits": {
            "s": len(per_run) - len(sigma_s),
            "band": len(per_run) - len(sigma_band),
        },
    }


def reading(d_est: float) -> str:
    """The plan's reading of the estimators' part ``D_est`` of the test's statistic."""
    return "negligible" if abs(d_est) < NEGLIGIBLE_DEG else "not negligible"


def _match(grid: list[dict[str, Any]], sigma_key: str, bias_key: str, target: float):
    cells = [g for g in grid if g["theta0_deg"] == THETAS_DEG[0]]
    return match_cells(cells, sigma_key, bias_key, target)


def run_study(
    ledger: Path,
    runs: Path,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    backend: str | None = None,
    mesh_seed: int = MESH_SEED,
) -> dict[str, Any]:
    """Everything the plan computes, JSON-ready (module docstring)."""
    entries = row_entries(ledger, settings, backend)
    seeds = sorted(int(e.parameters["seed"]) for e in entries)
    if seeds != list(REAL_SEEDS):
        raise ValueError(
            f"ledger {ledger}: the case's runs have seeds {seeds}, the plan's are "
            f"{REAL_SEEDS[0]}-{REAL_SEEDS[-1]}"
        )
    entry = next((e for e in entries if int(e.parameters["seed"]) == mesh_seed), None)
    if entry is None:
        raise ValueError(f"ledger {ledger}: no run of the case with seed {mesh_seed}")
    real = real_widths(entries, runs, settings)  # the run files are checked before the grid
    window, centroids, areas = entry_window(entry, settings)
    grid = [
        estimator_cell(window, centroids, areas, settings, theta0, width_h)
        for theta0 in THETAS_DEG
        for width_h in WIDTHS_H
    ]
    match_s = _match(grid, "sigma_s_deg", "b_s_deg", real["sigma_s_deg"])
    match_band = _match(grid, "sigma_band_deg", "b_band_deg", real["sigma_band_deg"])
    d_est = match_s["bias_deg"] - match_band["bias_deg"]
    per_run = [  # not in the plan: each run's two widths matched separately
        _match(grid, "sigma_s_deg", "b_s_deg", r["sigma_s_deg"])["bias_deg"]
        - _match(grid, "sigma_band_deg", "b_band_deg", r["sigma_band_deg"])["bias_deg"]
        for r in real["per_run"]
        if r["sigma_s_deg"] is not None and r["sigma_band_deg"] is not None
    ]
    return {
        "study": "studies/band_angle_estimator_bias/plan.md",
        "window": {"bounds": list(window.bounds), "h": window.h, "raster": list(window.shape)},
        "grid": grid,
        "real": {
            "ledger": shown_path(ledger),
            "run_files": shown_path(runs),
            "mesh_seed": mesh_seed,
            **real,
        },
        "match_s": match_s,
        "match_band": match_band,
        "D_est_deg": d_est,
        "reading": reading(d_est),
        "not_in_plan": {
            "per_run_D_est_deg": per_run,
            "mean_per_run_D_est_deg": float(np.mean(per_run)),
        },
    }


def main(argv=None) -> int:
    """``python -m studies.band_angle_estimator_bias.run --runs DIR [--ledger DIR] [--backend B]
    [--mesh-seed S] [--json OUT]``: the study's reading, printed
    (:func:`~studies.shared.runner.study_command`)."""

    def add_options(parser):
        add_ledger_options(parser, MESH_SEED)
        parser.add_argument("--runs", type=Path, required=True, help="folder of the runs' files")

    def run(arguments):
        for name in ("ledger", "runs"):
            if not getattr(arguments, name).is_dir():
                raise ValueError(f"--{name}: {getattr(arguments, name)} is not a folder")
        return run_study(
            arguments.ledger,
            arguments.runs,
            backend=arguments.backend,
            mesh_seed=arguments.mesh_seed,
        )

    return study_command(
        argv,
        description="per-run angle estimators on straight bands",
        run=run,
        report=_report,
        add_options=add_options,
    )


def _report(result: dict, arguments) -> None:
    print("theta0  w/h   b_S    b_band   d      sigma_S sigma_band")
    for g in result["grid"]:
        print(
            f"{g['theta0_deg']:6.2f} {g['width_h']:4.1f} "
            + " ".join(shown_value(g[k], "+7.3f") for k in ("b_s_deg", "b_band_deg", "d_deg"))
            + " "
            + " ".join(shown_value(g[k], "7.2f") for k in ("sigma_s_deg", "sigma_band_deg"))
        )
    real = result["real"]
    print(
        f"real ({len(real['runs'])} runs): sigma_S {real['sigma_s_deg']:.2f}, sigma_band "
        f"{real['sigma_band_deg']:.2f} deg; failed fits {real['failed_fits']}"
    )
    for r in real["per_run"]:
        print(
            f"  {r['run']}: sigma_S {shown_value(r['sigma_s_deg'], '7.2f')}, sigma_band "
            f"{shown_value(r['sigma_band_deg'], '7.2f')}"
        )
    for name in ("match_s", "match_band"):
        m = result[name]
        print(
            f"{name}: w* = {m['width_h']:.2f} h, b* = {m['bias_deg']:+.3f} deg"
            f"{'' if m['inside_grid'] else ' (outside the grid: nearest end)'}"
        )
    print(f"D_est = {result['D_est_deg']:+.3f} deg: {result['reading']}")
    extra = result["not_in_plan"]
    print(
        f"not in the plan: per-run matching, mean {extra['mean_per_run_D_est_deg']:+.3f} deg "
        f"(runs {min(extra['per_run_D_est_deg']):+.3f} to {max(extra['per_run_D_est_deg']):+.3f})"
    )


__all__ = [
    "band_fit_of",
    "estimator_cell",
    "real_widths",
    "reading",
    "run_study",
]

if __name__ == "__main__":
    raise SystemExit(main())
