"""The study ``studies/biaxial_flow_rotation/plan.md``: the rotation ``psi`` of the plastic
flow inside the bands of biaxial runs, against the rotated-slip-line account of the periodic cell
(``theory/misaligned_band.py``).

Per run (a biaxial run file), inside its measurement window: the band's orientation
(:func:`band_orientation`: which of ``theta_band`` and ``180 - theta_band`` the unsymmetrised
final-band map favours) and ``psi`` (:func:`window_flow_rotation`,
:func:`~mcepm.validation.observables.band_flow.flow_rotation` of the window's elements at
``beta = 0``, signed by that orientation). The set's ``psi`` is the mean over runs; the plan's
criterion compares ``theta_sh_misaligned(65, psi)`` with the runs' known S(theta) and band
angles at its 2 deg tolerance (:func:`verdict`).

``python -m studies.biaxial_flow_rotation.run --runs DIR [--secondary-runs DIR] [--ledger DIR]
[--secondary-ledger DIR] [--activity-scale JSON] [--json OUT]`` (defaults: the checkout's
committed ledgers and ``activity_scale`` result; an installed package has none).
Angles in degrees from the extension (lateral, x) axis.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.shared.runner import (
    PRIMARY_LEDGER,
    SECONDARY_LEDGER,
    STUDY,
    case_entries,
    mean_interval,
    print_sets,
    real_run_files,
    run_folder_options,
    run_sets,
    set_block,
    study_command,
)

#: The plan's fixed choices (biaxial_flow_rotation/plan.md).
PHI_DEG = 65.0
TOLERANCE_DEG = 2.0
ORIENTATION_HALF_WIDTH_DEG = 10.0
#: The runs' known row angles (S(theta), final band), from the plan: primary
#: ``activity_turning/rows.json``, secondary ``biaxial_rows_n80/plan.md``'s exact N = 80 values.
PRIMARY_ROWS = {"activity": 59.53, "band": 58.21}
SECONDARY_ROWS = {"activity": 59.78, "band": 58.96}
ACTIVITY_SCALE_RESULT = STUDY / "activity_scale" / "result.json"


def band_orientation(
    window, plastic_strain: np.ndarray, areas: np.ndarray, theta_band_deg: float, settings
) -> tuple[bool, float]:
    """``(mirrored, contrast)`` of a band of direction ``theta_band_deg`` (folded into (45, 90])
    in ``window``: the unsymmetrised annulus profile of
    :func:`~mcepm.validation.observables.biaxial_analysis.band_correlation` (annulus and bins of
    ``band_fit_settings``) averaged over the bins within ``ORIENTATION_HALF_WIDTH_DEG`` of
    ``theta_band`` (``P_band``) and of ``180 - theta_band`` (``P_mirror``); ``mirrored`` if
    ``P_mirror > P_band``, ``contrast = |P_band - P_mirror| / (P_band + P_mirror)`` (with
    negative profile values, the magnitude of the sum). ``plastic_strain, areas (n_el,)``."""
    from mcepm.validation.observables.angular import angular_profile
    from mcepm.validation.observables.biaxial_analysis import band_correlation, band_fit_settings

    fit = band_fit_settings(settings)
    cmap = band_correlation(window, plastic_strain, areas)
    theta, profile = angular_profile(
        cmap.values,
        cmap.x,
        cmap.y,
        fit["r_min_h"] * window.h,
        fit["r_max_frac"] * min(window.size),
        fit["bins"],
    )

    def near(direction: float) -> float:
        distance = np.abs((theta - direction + 90.0) % 180.0 - 90.0)
        return float(profile[distance <= ORIENTATION_HALF_WIDTH_DEG].mean())

    band, mirror = near(theta_band_deg), near(180.0 - theta_band_deg)
    total = band + mirror
    contrast = abs(band - mirror) / abs(total) if total != 0.0 else 0.0
    return mirror > band, float(contrast)


def window_flow_rotation(
    eigenstrain: np.ndarray,
    plastic_strain: np.ndarray,
    inside: np.ndarray,
    mirrored: bool,
    top_fraction: float,
) -> float:
    """``psi`` (degrees) of the window's elements ``inside (n_el,)`` bool:
    :func:`~mcepm.validation.observables.band_flow.flow_rotation` of ``eigenstrain[:, inside]``
    (``(3, n_el)`` Voigt ``[e_xx, e_yy, 2 e_xy]``) and ``plastic_strain[inside]`` at ``beta = 0``,
    sign flipped for a ``mirrored`` band."""
    from mcepm.validation.observables.band_flow import BandMode, flow_rotation

    mask = np.asarray(inside, dtype=bool)
    eigen = np.asarray(eigenstrain, dtype=float)
    if eigen.ndim != 2 or eigen.shape[0] != 3 or eigen.shape[1] != mask.size:
        raise ValueError(f"eigenstrain must have shape (3, {mask.size}), got {eigen.shape}")
    band = BandMode(mode=(0, 0), angle_deg=float("nan"), mirrored=bool(mirrored), power_fraction=0)
    return flow_rotation(
        eigen[:, mask], np.asarray(plastic_strain)[mask], 0.0, band, top_fraction=top_fraction
    )


def verdict(psi_mean: float, rows: dict[str, float]) -> dict[str, Any]:
    """The plan's criterion: ``theta_H1 = theta_sh_misaligned(65, psi_mean)`` against the runs'
    known angles ``rows`` (``activity``, ``band``) at :data:`TOLERANCE_DEG`."""
    from mcepm.theory.misaligned_band import theta_sh_misaligned

    theta_h1 = theta_sh_misaligned(PHI_DEG, psi_mean)
    holds = {name: abs(value - theta_h1) <= TOLERANCE_DEG for name, value in rows.items()}
    if all(holds.values()):
        label = "the account holds in the biaxial sample"
    else:
        label = " and ".join(f"fails for the {name}" for name, ok in holds.items() if not ok)
    return {
        "theta_H1_deg": theta_h1,
        "residual_deg": {name: value - theta_h1 for name, value in rows.items()},
        "holds": holds,
        "verdict": label,
    }


def analyse_runs(
    entries: Sequence, runs: Path, settings: AnalysisSettings, outer: dict[str, float]
) -> list[dict[str, Any]]:
    """One record per ledger entry from its run file: ``run``, ``seed``, ``theta_band_deg``,
    ``mirrored``, ``contrast``, ``psi_deg`` (None without a band), ``theta_outer_deg``
    (``outer[run]``, None where absent) and ``theta_h1_run_deg`` (the rotated slip line at the
    run's own ``psi``). ValueError where a recomputed band is not the entry's."""
    from mcepm.sim.run_file import read_run
    from mcepm.theory.misaligned_band import theta_sh_misaligned
    from mcepm.validation.observables.biaxial_analysis import (
        band_angle,
        band_fit_settings,
        measurement_window,
    )

    window_settings = settings.for_window()
    records = []
    for entry, path in zip(entries, real_run_files(entries, runs), strict=True):
        run = read_run(path, with_records=False)
        window = measurement_window(run, window_settings)
        areas = np.asarray(run.mesh["areas"], dtype=float)
        strain = np.asarray(run.state.plastic_strain, dtype=float)
        band = entry.band_angle_deg
        record: dict[str, Any] = {
            "run": entry.run,
            "seed": int(entry.parameters["seed"]),
            "theta_band_deg": band,
            "theta_outer_deg": outer.get(entry.run),
            "mirrored": None,
            "contrast": None,
            "psi_deg": None,
            "theta_h1_run_deg": None,
        }
        if band is not None:
            again = band_angle(window, strain, areas, **band_fit_settings(settings))
            if again != band:
                raise ValueError(f"{path}: band {again} is not the ledger's {band}")
            mirrored, contrast = band_orientation(window, strain, areas, band, settings)
            psi = window_flow_rotation(
                run.state.eigenstrain, strain, window.inside, mirrored, settings.flow_top_fraction
            )
            record.update(
                mirrored=mirrored,
                contrast=contrast,
                psi_deg=psi,
                theta_h1_run_deg=theta_sh_misaligned(PHI_DEG, psi),
            )
        records.append(record)
    return records


def outer_angles(path: Path, block: str) -> dict[str, float]:
    """``run -> theta_outer`` (late windows) of the committed ``activity_scale`` result's
    ``block`` (``primary``/``secondary``); ValueError naming the file when it has none."""
    try:
        document = json.loads(Path(path).read_text())
        return {
            r["run"]: r["late"]["outer"]["theta_deg"]
            for r in document[block]["runs"]
            if r["late"]["outer"]["theta_deg"] is not None
        }
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path}: no {block} runs of an activity_scale result ({error})") from None


def summary(records: Sequence[dict], rows: dict[str, float]) -> dict[str, Any]:
    """The set's ``psi`` with its interval and the plan's verdict, and without a criterion the
    per-run account's paired residuals and the correlation of ``psi`` with outer - band."""
    with_band = [r for r in records if r["psi_deg"] is not None]
    psi = mean_interval([r["psi_deg"] for r in with_band])
    both = [r for r in with_band if r["theta_outer_deg"] is not None]
    excess = [r["theta_outer_deg"] - r["theta_band_deg"] for r in both]
    correlation = (
        float(np.corrcoef([r["psi_deg"] for r in both], excess)[0, 1]) if len(both) >= 3 else None
    )
    return {
        "n_runs": len(records),
        "n_without_band": len(records) - len(with_band),
        "rows": dict(rows),
        "psi": psi,
        "criterion": None if psi["mean"] is None else verdict(psi["mean"], rows),
        "not_in_criterion": {
            "band_minus_h1_run": mean_interval(
                [r["theta_band_deg"] - r["theta_h1_run_deg"] for r in with_band]
            ),
            "outer_minus_h1_run": mean_interval(
                [r["theta_outer_deg"] - r["theta_h1_run_deg"] for r in both]
            ),
            "pearson_psi_vs_outer_minus_band": correlation,
            "mirrored_runs": sum(bool(r["mirrored"]) for r in with_band),
            "mean_contrast": float(np.mean([r["contrast"] for r in with_band]))
            if with_band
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
    activity_scale: Path = ACTIVITY_SCALE_RESULT,
) -> dict[str, Any]:
    """Everything the plan computes, JSON-ready (module docstring)."""

    result: dict[str, Any] = {"study": "studies/biaxial_flow_rotation/plan.md"}
    rows_of = {"primary": PRIMARY_ROWS, "secondary": SECONDARY_ROWS}
    for name, ledger_path, seeds, folder in run_sets(
        runs, secondary_runs, ledger, secondary_ledger
    ):
        entries = case_entries(ledger_path, settings, seeds)
        records = analyse_runs(entries, folder, settings, outer_angles(activity_scale, name))
        result[name] = set_block(ledger_path, folder, summary(records, rows_of[name]), records)
    return result


def _shown(value, form: str) -> str:
    return "     -" if value is None else format(value, form)


def _print_set(name: str, block: dict[str, Any]) -> None:
    print(f"{name} ({block['n_runs']} runs, {block['n_without_band']} without a band):")
    print("  seed   band  mirrored contrast   psi   theta_H1(psi)  outer")
    for r in block["runs"]:
        print(
            f"  {r['seed']:4d} {_shown(r['theta_band_deg'], '6.2f')} {str(r['mirrored']):>8} "
            f"{_shown(r['contrast'], '8.3f')} {_shown(r['psi_deg'], '+6.2f')} "
            f"{_shown(r['theta_h1_run_deg'], '10.2f')}   {_shown(r['theta_outer_deg'], '6.2f')}"
        )
    psi = block["psi"]
    if psi["mean"] is None:
        print("  psi: too few runs")
        return
    print(
        f"  psi = {psi['mean']:+.3f} +- {psi['se']:.3f} [{psi['low']:+.3f}, {psi['high']:+.3f}] "
        f"({psi['n']} runs)"
    )
    c = block["criterion"]
    print(
        f"  theta_H1 = theta_sh_misaligned(65, psi) = {c['theta_H1_deg']:.2f}; rows "
        + ", ".join(
            f"{k} {block['rows'][k]:.2f} (residual {c['residual_deg'][k]:+.2f}, "
            f"{'holds' if c['holds'][k] else 'fails'})"
            for k in block["rows"]
        )
        + f": {c['verdict']}"
    )
    extra = block["not_in_criterion"]
    for key in ("band_minus_h1_run", "outer_minus_h1_run"):
        v = extra[key]
        shown = (
            "-"
            if v["mean"] is None
            else (f"{v['mean']:+.3f} +- {v['se']:.3f} [{v['low']:+.3f}, {v['high']:+.3f}]")
        )
        print(f"  (no criterion) {key}: {shown} ({v['n']} runs)")
    print(
        f"  (no criterion) Pearson r(psi, outer - band) = "
        f"{_shown(extra['pearson_psi_vs_outer_minus_band'], '+.3f')}; mirrored bands "
        f"{extra['mirrored_runs']}; mean contrast {_shown(extra['mean_contrast'], '.3f')}"
    )


def main(argv=None) -> int:
    """``python -m studies.biaxial_flow_rotation.run --runs DIR [--secondary-runs DIR]
    [--activity-scale JSON] [--json OUT]``: the study's reading, printed
    (:func:`~studies.shared.runner.study_command`)."""

    def add_options(parser):
        parser.add_argument(
            "--activity-scale", type=Path, default=ACTIVITY_SCALE_RESULT, help="its result.json"
        )

    def run(arguments):
        return run_study(
            arguments.runs,
            **run_folder_options(arguments),
            activity_scale=arguments.activity_scale,
        )

    return study_command(
        argv,
        description="flow rotation in biaxial bands",
        run=run,
        report=lambda result, arguments: print_sets(result, _print_set),
        add_options=add_options,
        run_folders=(PRIMARY_LEDGER, SECONDARY_LEDGER),
    )


__all__ = [
    "analyse_runs",
    "band_orientation",
    "main",
    "mean_interval",
    "outer_angles",
    "run_study",
    "summary",
    "verdict",
    "window_flow_rotation",
]


if __name__ == "__main__":
    raise SystemExit(main())
