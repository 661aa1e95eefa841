"""The study ``studies/activity_cross_time/plan.md``: the correlation angle of a run's
activity in two different late S windows, against the within-window angle.

Per biaxial run (a run file with its event records): the activity of its late S windows as
densities on the measurement window, the connected cross-correlation maps of window pairs
(:func:`cross_maps`: lag 0.5 eps_y, the mean of (2.0, 2.5) and (2.5, 3.0); lag 1.0 eps_y,
(2.0, 3.0)), each fitted like an S map (:func:`map_angle`). ``D_x = theta_S - theta_x(0.5)`` carries
the plan's criterion. The plan's amendment (80bf1e7, :data:`AMENDED_PAIRS`) takes lag 0.5 from the
(2.0, 2.5) pair alone (most runs end before the 3.0 window); the result holds both readings.

``python -m studies.activity_cross_time.run --runs DIR [--secondary-runs DIR] [--ledger DIR]
[--secondary-ledger DIR] [--band-field JSON] [--pairs plan|amendment|both] [--json OUT]``
(defaults: the checkout's committed ledgers and ``band_field_estimators`` result, both
readings). Angles in degrees from the extension axis.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.activity import LedgerGeometry
from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.shared.activity_pairs import paired_difference
from studies.shared.runner import (
    PRIMARY_LEDGER,
    SECONDARY_LEDGER,
    STUDY,
    case_entries,
    check_reproduced,
    print_sets,
    real_run_files,
    run_folder_options,
    run_sets,
    set_block,
    shown_interval,
    shown_value,
    study_command,
)

#: Window pairs per lag: ``lag -> ((centre, centre), ...)`` (units of eps_y).
WindowPairs = dict[float, tuple[tuple[float, float], ...]]
#: The plan's fixed choices (activity_cross_time/plan.md).
PAIRS: WindowPairs = {0.5: ((2.0, 2.5), (2.5, 3.0)), 1.0: ((2.0, 3.0),)}
#: The plan's amendment (80bf1e7): lag 0.5 is the (2.0, 2.5) pair alone, which every run holds (most
#: runs end before the 3.0 eps_y window); lag 1.0 unchanged.
AMENDED_PAIRS: WindowPairs = {0.5: ((2.0, 2.5),), 1.0: ((2.0, 3.0),)}
#: The readings the result file holds, by name.
PAIR_SETS: dict[str, WindowPairs] = {"plan": PAIRS, "amendment": AMENDED_PAIRS}
BAND_FIELD_RESULT = STUDY / "band_field_estimators" / "result.json"


@dataclasses.dataclass(frozen=True)
class MapRun:
    """One cross map presented to the S(theta) statistic as a run with one S window
    (``s_maps {1.0: map}``, the window's ``geometry``, ``beta_deg = 0``)."""

    s_maps: dict
    geometry: LedgerGeometry
    beta_deg: float = 0.0


def cross_maps(
    window,
    activities: dict[float, np.ndarray],
    areas: np.ndarray,
    crop: float,
    pairs: WindowPairs = PAIRS,
):
    """``{lag: CorrelationMap}`` of the window pairs ``pairs`` (lag -> pairs of centres, the
    plan's :data:`PAIRS` by default; the maps of a lag's pairs averaged) among
    ``activities`` (``centre -> (n_el,)`` event starts per element), connected, without wrap,
    cropped to ``crop``; a lag any of whose windows is missing or empty is left out."""
    from mcepm.validation.observables.correlation import average_maps, crop_map
    from mcepm.validation.observables.window import window_correlation

    out = {}
    for lag, lag_pairs in pairs.items():
        if not all(
            c in activities and activities[c][window.inside].sum() > 0 for p in lag_pairs for c in p
        ):
            continue
        maps = [
            window_correlation(
                window,
                window.density(activities[first], areas),
                window.density(activities[second], areas),
            )
            for first, second in lag_pairs
        ]
        out[lag] = crop_map(average_maps(maps), crop)
    return out


def map_angle(cmap, window, settings: AnalysisSettings) -> tuple[float | None, float | None]:
    """``(theta, sigma)`` of the two-Gaussian fit of ``cmap``'s symmetrised whole-annulus
    profile (``settings.for_window()``); ``(None, None)`` where it fails."""
    from mcepm.validation.observables.band_bias import mean_width_deg
    from mcepm.validation.observables.theta_sh import two_gaussian_fit

    geometry = LedgerGeometry(box=window.size, n=0, beta_deg=0.0, spacing=window.h)
    try:
        fit = two_gaussian_fit([MapRun({1.0: cmap}, geometry)], [1.0], settings.for_window())
    except FitFailedError:
        return None, None
    return fit.theta_sh_deg, mean_width_deg(fit)


def analyse_runs(
    entries: Sequence,
    runs: Path,
    settings: AnalysisSettings,
    theta_f: dict[str, float],
    pair_sets: dict[str, WindowPairs],
) -> dict[str, list[dict[str, Any]]]:
    """``{reading: records}`` for each window-pair set of ``pair_sets`` (name -> pairs, as
    :data:`PAIR_SETS`), each run file read and analysed once for all of them. One record per
    ledger entry: ``run``, ``seed``, ``theta_s_deg`` (checked against the entry), ``theta_f_deg``
    (``theta_f[run]``), and per lag of the set's pairs (:func:`cross_maps`) ``theta_x_deg``,
    ``sigma_x_deg`` (None where the fit fails or a window is missing)."""
    from mcepm.sim.run_file import read_run
    from mcepm.validation.observables.biaxial_analysis import (
        analyse_biaxial_run,
        measurement_window,
    )
    from mcepm.validation.observables.run_analysis import map_crop, structure_windows
    from studies.shared.activity_pairs import one_run_angle

    window_settings = settings.for_window()
    records: dict[str, list[dict[str, Any]]] = {name: [] for name in pair_sets}
    for entry, path in zip(entries, real_run_files(entries, runs), strict=True):
        run = read_run(path)
        analysis = analyse_biaxial_run(run, settings, label=path.name)
        theta_s = one_run_angle(analysis, settings, settings.late_centres)
        check_reproduced(
            path.name, theta_s, [one_run_angle(entry, settings, settings.late_centres)]
        )
        window = measurement_window(run, window_settings)
        areas = np.asarray(run.mesh["areas"], dtype=float)
        activities = dict(
            structure_windows(run, window_settings, analysis.eps_y, analysis.summary.strain_max)
        )
        crop = map_crop(window_settings, window.size)
        for name, pairs in pair_sets.items():
            maps = cross_maps(window, activities, areas, crop, pairs)
            lags: dict[str, Any] = {}
            for lag in pairs:
                theta, sigma = (
                    (None, None) if lag not in maps else map_angle(maps[lag], window, settings)
                )
                lags[str(lag)] = {"theta_x_deg": theta, "sigma_x_deg": sigma}
            records[name].append(
                {
                    "run": entry.run,
                    "seed": int(entry.parameters["seed"]),
                    "theta_s_deg": theta_s,
                    "theta_f_deg": theta_f.get(entry.run),
                    "lags": lags,
                }
            )
    return records


def field_angles(path: Path, block: str) -> dict[str, float]:
    """``run -> theta_F`` of the committed ``band_field_estimators`` result's ``block``."""
    try:
        document = json.loads(Path(path).read_text())
        return {
            r["run"]: r["theta_f_deg"]
            for r in document[block]["runs"]
            if r["theta_f_deg"] is not None
        }
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"{path}: no {block} runs of a band_field result ({error})") from None


def _theta_x(record: dict, lag: float) -> float | None:
    return record["lags"][str(lag)]["theta_x_deg"]


def reading(result: dict[str, Any]) -> str:
    """The plan's reading of ``D_x`` (:func:`paired_difference`'s interval)."""
    if result["low"] is None:
        return "not done"
    if result["low"] > 0.0:
        return "cross-window correlations shallower (the moving-line account confirmed)"
    if result["high"] < 0.0:
        return "cross-window correlations steeper"
    return "not resolved"


def summary(records: Sequence[dict]) -> dict[str, Any]:
    """``D_x`` with the reading; without a criterion the lag-1.0 difference and both cross
    angles against the final field's."""
    d_x = paired_difference([(r["theta_s_deg"], _theta_x(r, 0.5)) for r in records])
    return {
        "n_runs": len(records),
        "D_x": d_x,
        "reading": reading(d_x),
        "not_in_criterion": {
            "S_minus_x_lag1": paired_difference(
                [(r["theta_s_deg"], _theta_x(r, 1.0)) for r in records]
            ),
            "x_lag05_minus_F": paired_difference(
                [(_theta_x(r, 0.5), r["theta_f_deg"]) for r in records]
            ),
            "x_lag1_minus_F": paired_difference(
                [(_theta_x(r, 1.0), r["theta_f_deg"]) for r in records]
            ),
        },
    }


def run_study(
    runs: Path,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    secondary_runs: Path | None = None,
    ledger: Path = PRIMARY_LEDGER,
    secondary_ledger: Path = SECONDARY_LEDGER,
    band_field: Path = BAND_FIELD_RESULT,
    readings: Sequence[str] = tuple(PAIR_SETS),
) -> dict[str, Any]:
    """Everything the plan computes, JSON-ready (module docstring): one block per name of
    ``readings`` (keys of :data:`PAIR_SETS`), each with its ``pairs`` and the primary (and
    secondary) runs' records and summary."""

    result: dict[str, Any] = {"study": "studies/activity_cross_time/plan.md"}
    for reading_name in readings:
        if reading_name not in PAIR_SETS:
            raise ValueError(f"readings: {reading_name!r} is not one of {sorted(PAIR_SETS)}")
    pair_sets = {name: PAIR_SETS[name] for name in readings}
    for name, pairs in pair_sets.items():
        result[name] = {
            "pairs": {str(lag): [list(p) for p in lag_pairs] for lag, lag_pairs in pairs.items()}
        }
    for set_name, ledger_path, seeds, folder in run_sets(
        runs, secondary_runs, ledger, secondary_ledger
    ):
        entries = case_entries(ledger_path, settings, seeds)
        theta_f = field_angles(band_field, set_name)
        by_reading = analyse_runs(entries, folder, settings, theta_f, pair_sets)
        for name, records in by_reading.items():
            result[name][set_name] = set_block(ledger_path, folder, summary(records), records)
    return result


def _print_set(name: str, block: dict[str, Any]) -> None:
    print(f"{name} ({block['n_runs']} runs, {block['run_files']}):")
    print("  seed  theta_S  x(0.5)  x(1.0)  theta_F   sigma x(0.5)")
    for r in block["runs"]:
        print(
            f"  {r['seed']:4d} {shown_value(r['theta_s_deg'])} {shown_value(_theta_x(r, 0.5))} "
            f"{shown_value(_theta_x(r, 1.0))} {shown_value(r['theta_f_deg'])}   "
            f"{shown_value(r['lags']['0.5']['sigma_x_deg'])}"
        )
    print(f"  D_x = theta_S - theta_x(0.5) = {shown_interval(block['D_x'])}: {block['reading']}")
    for key, value in block["not_in_criterion"].items():
        print(f"  (no criterion) {key} = {shown_interval(value)}")


def main(argv=None) -> int:
    """``python -m studies.activity_cross_time.run --runs DIR [--secondary-runs DIR]
    [--band-field JSON] [--pairs plan|amendment|both] [--json OUT]``: the study's readings,
    printed (:func:`~studies.shared.runner.study_command`)."""

    def add_options(parser):
        parser.add_argument("--band-field", type=Path, default=BAND_FIELD_RESULT)
        parser.add_argument(
            "--pairs",
            choices=[*PAIR_SETS, "both"],
            default="both",
            help="the plan's window pairs, its amendment's, or both (default)",
        )

    def run(arguments):
        return run_study(
            arguments.runs,
            **run_folder_options(arguments),
            band_field=arguments.band_field,
            readings=tuple(PAIR_SETS) if arguments.pairs == "both" else (arguments.pairs,),
        )

    def report(result, arguments):
        for reading_name in PAIR_SETS:
            if reading_name not in result:
                continue
            block = result[reading_name]
            print(f"== {reading_name}: window pairs {block['pairs']}")
            print_sets(block, _print_set)

    return study_command(
        argv,
        description="activity correlations across strain windows",
        run=run,
        report=report,
        add_options=add_options,
        run_folders=(PRIMARY_LEDGER, SECONDARY_LEDGER),
        provenance_parameters=lambda result, arguments: {
            "study": result["study"],
            "pairs": arguments.pairs,
        },
    )


__all__ = [
    "AMENDED_PAIRS",
    "MapRun",
    "PAIRS",
    "PAIR_SETS",
    "analyse_runs",
    "cross_maps",
    "field_angles",
    "main",
    "map_angle",
    "reading",
    "run_study",
    "summary",
]


if __name__ == "__main__":
    raise SystemExit(main())
