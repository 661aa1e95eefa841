"""The study ``studies/band_field_estimators/plan.md``: the S(theta) estimator applied to each
run's final plastic-strain field, against the run's activity angle and its band angle.

Per biaxial run: ``theta_S`` (the one-run late S(theta) statistic of its activity, from its ledger
entry), ``theta_band`` (its final-band angle: high-passed final field) and ``theta_F``
(:func:`field_fit`: the final field through the S path, no high-pass). ``D_same = theta_S -
theta_F`` (same estimator, two fields) carries the plan's criterion (:func:`reading`);
``D_est = theta_F - theta_band`` (same field, two estimators) is reported.

``python -m studies.band_field_estimators.run --runs DIR [--secondary-runs DIR] [--ledger DIR]
[--secondary-ledger DIR] [--json OUT]`` (defaults: the checkout's committed ledgers). Angles in
degrees from the extension axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.shared.activity_pairs import paired_difference
from studies.shared.runner import (
    PRIMARY_LEDGER,
    SECONDARY_LEDGER,
    case_entries,
    print_sets,
    real_run_files,
    run_folder_options,
    run_sets,
    set_block,
    shown_interval,
    shown_value,
    study_command,
)

#: The plan's fixed choices (band_field_estimators/plan.md).
AGREE_DEG = 0.65


def field_fit(window, plastic_strain: np.ndarray, areas: np.ndarray, settings: AnalysisSettings):
    """The two-Gaussian fit of the final field ``plastic_strain (n_el,)`` through the S path: the
    field as an activity (``plastic_strain x areas``, so the window density is the plastic
    strain), one window of :func:`~mcepm.validation.observables.band_bias.synthetic_run` (the
    connected autocorrelation without wrap, no high-pass, cropped and reduced as an S map) and
    :func:`~mcepm.validation.observables.band_bias.pooled_fit` on ``settings.for_window()``'s
    whole annulus. None where the fit fails."""
    from mcepm.validation.observables.band_bias import pooled_fit, synthetic_run

    strain = np.asarray(plastic_strain, dtype=float)
    run = synthetic_run(window, areas, strain * np.asarray(areas, dtype=float), settings)
    try:
        return pooled_fit([run], settings)
    except FitFailedError:
        return None


def analyse_runs(entries: Sequence, runs: Path, settings: AnalysisSettings) -> list[dict[str, Any]]:
    """One record per ledger entry from its run file (final state only): ``run``, ``seed``,
    ``theta_s_deg`` (the entry's late one-run angle), ``theta_band_deg``, ``theta_f_deg`` and
    ``sigma_f_deg`` (None where the fit fails). ValueError where a recomputed band is not the
    entry's."""
    from mcepm.sim.run_file import read_run
    from mcepm.validation.observables.band_bias import mean_width_deg
    from mcepm.validation.observables.biaxial_analysis import (
        band_angle,
        band_fit_settings,
        measurement_window,
    )
    from studies.shared.activity_pairs import one_run_angle

    records = []
    for entry, path in zip(entries, real_run_files(entries, runs), strict=True):
        run = read_run(path, with_records=False)
        window = measurement_window(run, settings.for_window())
        areas = np.asarray(run.mesh["areas"], dtype=float)
        strain = np.asarray(run.state.plastic_strain, dtype=float)
        again = band_angle(window, strain, areas, **band_fit_settings(settings))
        if again != entry.band_angle_deg:
            raise ValueError(f"{path}: band {again} is not the ledger's {entry.band_angle_deg}")
        fit = field_fit(window, strain, areas, settings)
        records.append(
            {
                "run": entry.run,
                "seed": int(entry.parameters["seed"]),
                "theta_s_deg": one_run_angle(entry, settings, settings.late_centres),
                "theta_band_deg": entry.band_angle_deg,
                "theta_f_deg": None if fit is None else fit.theta_sh_deg,
                "sigma_f_deg": None if fit is None else mean_width_deg(fit),
            }
        )
    return records


def reading(result: dict[str, Any]) -> str:
    """The plan's reading of ``D_same`` (:func:`paired_difference`'s ``low``, ``high``)."""
    low, high = result["low"], result["high"]
    if low is None:
        return "not done"
    if low > 0.0:
        return "the fields differ (activity steeper)"
    if high < 0.0:
        return "the fields differ (activity shallower)"
    if -AGREE_DEG <= low and high <= AGREE_DEG:
        return "the fields agree: the activity-band difference is the estimators'"
    return "not resolved"


def summary(records: Sequence[dict]) -> dict[str, Any]:
    """``D_same`` with the reading, and ``D_est`` and ``theta_S - theta_band`` (no criterion)."""
    same = paired_difference([(r["theta_s_deg"], r["theta_f_deg"]) for r in records])
    return {
        "n_runs": len(records),
        "D_same": same,
        "reading": reading(same),
        "not_in_criterion": {
            "D_est": paired_difference([(r["theta_f_deg"], r["theta_band_deg"]) for r in records]),
            "S_minus_band": paired_difference(
                [(r["theta_s_deg"], r["theta_band_deg"]) for r in records]
            ),
            "mean_sigma_f_deg": float(
                np.mean([r["sigma_f_deg"] for r in records if r["sigma_f_deg"] is not None])
            )
            if any(r["sigma_f_deg"] is not None for r in records)
            else None,
        },
    }


def run_study(
    runs: Path,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    secondary_runs: Path | None = None,
    ledger: Path = PRIMARY_LEDGER,
    secondary_ledger: Path = SECONDARY_LEDGER,
) -> dict[str, Any]:
    """Everything the plan computes, JSON-ready (module docstring)."""

    result: dict[str, Any] = {"study": "studies/band_field_estimators/plan.md"}
    for name, ledger_path, seeds, folder in run_sets(
        runs, secondary_runs, ledger, secondary_ledger
    ):
        records = analyse_runs(case_entries(ledger_path, settings, seeds), folder, settings)
        result[name] = set_block(ledger_path, folder, summary(records), records)
    return result


def _print_set(name: str, block: dict[str, Any]) -> None:
    print(f"{name} ({block['n_runs']} runs, {block['run_files']}):")
    print("  seed  theta_S  theta_F  theta_band  sigma_F")
    for r in block["runs"]:
        print(
            f"  {r['seed']:4d} {shown_value(r['theta_s_deg'])}  {shown_value(r['theta_f_deg'])}  "
            f"{shown_value(r['theta_band_deg'])}    {shown_value(r['sigma_f_deg'])}"
        )
    print(f"  D_same = theta_S - theta_F = {shown_interval(block['D_same'])}: {block['reading']}")
    extra = block["not_in_criterion"]
    print(f"  (no criterion) D_est = theta_F - theta_band = {shown_interval(extra['D_est'])}")
    print(f"  (no criterion) theta_S - theta_band = {shown_interval(extra['S_minus_band'])}")


def main(argv=None) -> int:
    """``python -m studies.band_field_estimators.run --runs DIR [--secondary-runs DIR]
    [--json OUT]``: the study's reading, printed (:func:`~studies.shared.runner.study_command`)."""

    return study_command(
        argv,
        description="the S(theta) estimator on final fields",
        run=lambda arguments: run_study(arguments.runs, **run_folder_options(arguments)),
        report=lambda result, arguments: print_sets(result, _print_set),
        run_folders=(PRIMARY_LEDGER, SECONDARY_LEDGER),
    )


__all__ = ["analyse_runs", "field_fit", "main", "reading", "run_study", "summary"]


if __name__ == "__main__":
    raise SystemExit(main())
