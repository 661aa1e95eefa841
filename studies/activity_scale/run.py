"""The study ``studies/activity_scale/plan.md``: each run's activity-correlation angle on
short and on long distances, paired.

Per run (a biaxial run file, reduced by
:func:`~mcepm.validation.observables.biaxial_analysis.analyse_biaxial_run` with the suite's
settings, maps out to ``L_w / 2``), the one-run theta_sh statistic of its late S windows is fitted
on three annuli of its window (``L_w`` the window's shorter side, ``h`` the mesh spacing):
``inner`` ``3 h <= r < L_w / 4``, ``outer`` ``L_w / 4 <= r < L_w / 2`` and the suite's ``whole``
``3 h <= r < L_w / 2`` (:func:`annulus_settings`). The statistic is the mean of ``theta_inner -
theta_outer`` over runs with both (:func:`~studies.shared.activity_pairs.paired_difference`);
the estimator's own inner - outer difference ``d*`` on straight synthetic bands of the real runs'
whole-annulus peak width (:func:`synthetic_cell`, matched by
:func:`~studies.shared.runner.match_cells`) is subtracted before the plan's reading
(:func:`reading`).

``python -m studies.activity_scale.run --runs DIR [--ledger DIR] [--expected JSON]
[--secondary-runs DIR] [--secondary-ledger DIR] [--json OUT]``. Angles in degrees from the
extension axis.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.extrapolation import Z90
from mcepm.validation.observables.run_analysis import AnalysisSettings
from studies.shared.activity_pairs import paired_difference
from studies.shared.runner import (
    PRIMARY_LEDGER,
    PRIMARY_SEEDS,
    SECONDARY_LEDGER,
    SECONDARY_SEEDS,
    STUDY,
    case_entries,
    check_reproduced,
    entry_window,
    match_cells,
    real_run_files,
    shown_path,
    shown_value,
    study_command,
)

#: The plan's fixed choices (activity_scale/plan.md).
SPLIT_FRAC = 0.25
ANNULI = ("inner", "outer", "whole")
THETA0_DEG = 58.47
WIDTHS_H = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0)
N_POSITIONS = 8
MIN_POSITIONS = 4
SCALE_FREE_DEG = 1.0
EARLY_CENTRE = 1.2
MESH_SEED = 324
PRIMARY_EXPECTED = STUDY / "activity_turning" / "result.json"


def annulus_settings(
    settings: AnalysisSettings, annulus: str, h: float, l_min: float
) -> AnalysisSettings:
    """Settings whose :meth:`~AnalysisSettings.for_window` annulus is ``annulus`` of a window of
    spacing ``h`` and shorter side ``l_min``: ``inner`` ends at ``SPLIT_FRAC l_min``
    (``window_r_max_frac``), ``outer`` starts there (``s_r_min_h``), ``whole`` is ``settings``."""
    if not SPLIT_FRAC * l_min > settings.s_r_min_h * h:
        raise ValueError(
            f"the window is too small to split: L_w / 4 = {SPLIT_FRAC * l_min:g} is not above "
            f"the inner radius {settings.s_r_min_h:g} h = {settings.s_r_min_h * h:g}"
        )
    if annulus == "inner":
        return dataclasses.replace(settings, window_r_max_frac=SPLIT_FRAC)
    if annulus == "outer":
        return dataclasses.replace(settings, s_r_min_h=SPLIT_FRAC * l_min / h)
    if annulus == "whole":
        return settings
    raise ValueError(f"annulus must be one of {ANNULI}, got {annulus!r}")


def _fit(runs: Sequence, centres: Sequence[float], settings: AnalysisSettings):
    from mcepm.validation.observables.theta_sh import structure_windows, two_gaussian_fit

    if not any(c in structure_windows(run) for run in runs for c in centres):
        return None
    try:
        return two_gaussian_fit(runs, centres, settings.for_window())
    except FitFailedError:
        return None


def run_angles(run, settings: AnalysisSettings, centres: Sequence[float]) -> dict[str, Any]:
    """``{annulus: {"theta_deg", "sigma_deg"}}`` of one run's S windows ``centres`` (a
    :class:`~mcepm.validation.observables.run_analysis.RunAnalysis` with maps out to ``L_w / 2``):
    the two-Gaussian fit's centre and mean peak width per annulus, both None where that fit
    fails or the run has none of the windows."""
    from mcepm.validation.observables.band_bias import mean_width_deg

    h, l_min = run.geometry.h, min(run.geometry.box)
    out: dict[str, Any] = {}
    for annulus in ANNULI:
        fit = _fit([run], centres, annulus_settings(settings, annulus, h, l_min))
        out[annulus] = {
            "theta_deg": None if fit is None else fit.theta_sh_deg,
            "sigma_deg": None if fit is None else mean_width_deg(fit),
        }
    return out


def synthetic_cell(
    window,
    centroids: np.ndarray,
    areas: np.ndarray,
    settings: AnalysisSettings,
    width_h: float,
    *,
    theta0_deg: float = THETA0_DEG,
    n_positions: int = N_POSITIONS,
) -> dict[str, Any]:
    """The three annuli's fits of straight expected-activity bands of direction ``theta0_deg``
    and width ``width_h`` h at the ``n_positions`` points of
    :func:`~mcepm.validation.observables.band_bias.band_points` (``centroids (n_el, 2)``,
    ``areas (n_el,)``).

    Returns ``width_h``, per-position ``theta_deg`` per annulus (None where a fit fails), the
    ``failed`` counts, ``b_deg`` (mean angle less ``theta0``) per annulus, ``d_deg`` (mean of
    inner - outer over positions with both), ``sigma_whole_deg`` (mean whole-annulus peak
    width, what the plan matches) and ``sigma_deg`` (mean peak width per annulus); a mean over
    fewer than :data:`MIN_POSITIONS` positions is None."""
    from mcepm.validation.observables.band_bias import (
        band_activity,
        band_points,
        mean_width_deg,
        pooled_fit,
        synthetic_run,
    )

    theta: dict[str, list[float | None]] = {a: [] for a in ANNULI}
    sigma: dict[str, list[float]] = {a: [] for a in ANNULI}
    for point in band_points(window, n_positions):
        activity = band_activity(
            centroids, areas, window.inside, theta0_deg, width_h * window.h, point
        )
        for annulus in ANNULI:
            annulus_setting = annulus_settings(settings, annulus, window.h, min(window.size))
            try:
                fit = pooled_fit(
                    [synthetic_run(window, areas, activity, annulus_setting)], annulus_setting
                )
            except FitFailedError:
                theta[annulus].append(None)
                continue
            theta[annulus].append(fit.theta_sh_deg)
            sigma[annulus].append(mean_width_deg(fit))

    def mean(values) -> float | None:
        kept = [v for v in values if v is not None]
        return float(np.mean(kept)) if len(kept) >= MIN_POSITIONS else None

    means = {a: mean(theta[a]) for a in ANNULI}
    return {
        "theta0_deg": float(theta0_deg),
        "width_h": float(width_h),
        "theta_deg": theta,
        "failed": {a: sum(t is None for t in theta[a]) for a in ANNULI},
        "b_deg": {a: None if m is None else m - theta0_deg for a, m in means.items()},
        "d_deg": mean(
            a - b
            for a, b in zip(theta["inner"], theta["outer"], strict=True)
            if a is not None and b is not None
        ),
        "sigma_whole_deg": mean(sigma["whole"]),
        "sigma_deg": {a: mean(sigma[a]) for a in ANNULI},
    }


def shifted(result: dict[str, Any], d_star: float) -> dict[str, Any]:
    """``result`` of :func:`paired_difference` with its mean and interval less ``d_star``
    (``D_c``, ``low_c``, ``high_c``; None where not done)."""
    if result["D"] is None:
        return {"D_c": None, "low_c": None, "high_c": None}
    return {
        "D_c": result["D"] - d_star,
        "low_c": result["low"] - d_star,
        "high_c": result["high"] - d_star,
    }


def reading(corrected: dict[str, Any]) -> str:
    """The plan's reading of ``R_c`` (:func:`shifted`'s ``low_c``, ``high_c``)."""
    low, high = corrected["low_c"], corrected["high_c"]
    if low is None:
        return "not done"
    if low > 0.0:
        return "short distances steeper"
    if high < 0.0:
        return "long distances steeper"
    if -SCALE_FREE_DEG <= low and high <= SCALE_FREE_DEG:
        return f"no scale dependence resolved; scale-independent within {SCALE_FREE_DEG:g} deg"
    return "no scale dependence resolved; not resolved"


def _theta(record: dict, window: str, name: str) -> float | None:
    return record["theta_band_deg"] if name == "band" else record[window][name]["theta_deg"]


def paired(per_run: Sequence[dict], window: str, first: str, second: str) -> dict[str, Any]:
    """:func:`~studies.shared.activity_pairs.paired_difference` of ``first - second`` over the
    per-run records of :func:`analyse_runs` (``window``: ``"late"`` or ``"early"``; ``first``,
    ``second``: an annulus or ``"band"``, the run's final band direction)."""
    return paired_difference(
        [(_theta(r, window, first), _theta(r, window, second)) for r in per_run], z=Z90
    )


def analyse_runs(
    entries: Sequence,
    runs: Path,
    settings: AnalysisSettings,
    *,
    expected: dict[str, float] | None = None,
) -> list[dict[str, Any]]:
    """One record per ledger entry, from its run file in ``runs``
    (:func:`~studies.shared.runner.real_run_files` checked first): ``run``, ``seed``,
    ``theta_band_deg`` and :func:`run_angles` of its late windows (``late``) and of the window at
    :data:`EARLY_CENTRE` (``early``).

    Each run's whole-annulus late angle must equal its ledger entry's one-run angle
    (:func:`~studies.shared.activity_pairs.one_run_angle`) and ``expected[run]`` where given,
    within :data:`REPRODUCE_DEG`, and its band the entry's; ValueError otherwise (the file is not
    the run the ledger reduced)."""
    from mcepm.sim.run_file import read_run
    from mcepm.validation.observables.biaxial_analysis import analyse_biaxial_run
    from studies.shared.activity_pairs import one_run_angle

    records = []
    for entry, path in zip(entries, real_run_files(entries, runs), strict=True):
        analysis = analyse_biaxial_run(read_run(path), settings, label=path.name)
        late = run_angles(analysis, settings, settings.late_centres)
        references = [one_run_angle(entry, settings, settings.late_centres)]
        if expected is not None:
            if entry.run not in expected:
                raise ValueError(f"the expected result has no angle for the run {entry.run}")
            references.append(expected[entry.run])
        check_reproduced(path.name, late["whole"]["theta_deg"], references)
        if analysis.band_angle_deg != entry.band_angle_deg:
            raise ValueError(
                f"{path}: band {analysis.band_angle_deg} is not the ledger's {entry.band_angle_deg}"
            )
        records.append(
            {
                "run": entry.run,
                "seed": int(entry.parameters["seed"]),
                "theta_band_deg": entry.band_angle_deg,
                "late": late,
                "early": run_angles(analysis, settings, [EARLY_CENTRE]),
            }
        )
    return records


def expected_angles(path: Path) -> dict[str, float]:
    """``run -> theta_s_deg`` of a committed activity-band result (``runs`` list)."""
    try:
        document = json.loads(Path(path).read_text())
        return {r["run"]: float(r["theta_s_deg"]) for r in document["runs"]}
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"--expected: {path} is not an activity-band result ({error})") from None


def summary(per_run: Sequence[dict], d_star: float) -> dict[str, Any]:
    """The plan's numbers of one set of runs: ``R`` (late inner - outer) with ``R_c`` and the
    reading, and without a criterion each annulus less the band, the early window's inner -
    outer and the mean peak widths."""
    split = paired(per_run, "late", "inner", "outer")
    corrected = shifted(split, d_star)
    widths = {
        a: float(np.mean(kept))
        if (
            kept := [
                r["late"][a]["sigma_deg"] for r in per_run if r["late"][a]["sigma_deg"] is not None
            ]
        )
        else None
        for a in ANNULI
    }
    return {
        "n_runs": len(per_run),
        "R": split,
        "R_c": corrected,
        "reading": reading(corrected),
        "not_in_criterion": {
            **{f"{a}_minus_band": paired(per_run, "late", a, "band") for a in ANNULI},
            "early_inner_minus_outer": paired(per_run, "early", "inner", "outer"),
            "mean_sigma_deg": widths,
        },
    }


def own_width_match(
    grid: Sequence[dict], real_widths: dict[str, float | None], split: dict[str, Any]
) -> dict[str, Any]:
    """Not in the plan (added after its reading, reported as such): each annulus' synthetic bias
    matched to the real runs' mean peak width *on that annulus*, and ``R`` less ``b_inner* -
    b_outer*``. A match that fails (too few grid widths fit) is None."""

    cells = [
        {
            "width_h": g["width_h"],
            **{f"sigma_{a}": g["sigma_deg"][a] for a in ANNULI},
            **{f"b_{a}": g["b_deg"][a] for a in ANNULI},
        }
        for g in grid
    ]
    matches: dict[str, Any] = {}
    for annulus in ("inner", "outer"):
        target = real_widths[annulus]
        try:
            matches[annulus] = (
                None
                if target is None
                else {
                    "target_sigma_deg": target,
                    **match_cells(cells, f"sigma_{annulus}", f"b_{annulus}", target),
                }
            )
        except FitFailedError:
            matches[annulus] = None
    inner, outer = matches["inner"], matches["outer"]
    d_own = None if inner is None or outer is None else inner["bias_deg"] - outer["bias_deg"]
    return {
        "match_by_own_width": matches,
        "d_own_deg": d_own,
        "R_own_c": None if d_own is None else shifted(split, d_own),
    }


def run_study(
    runs: Path,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    ledger: Path = PRIMARY_LEDGER,
    expected: Path | None = PRIMARY_EXPECTED,
    secondary_runs: Path | None = None,
    secondary_ledger: Path = SECONDARY_LEDGER,
) -> dict[str, Any]:
    """Everything the plan computes, JSON-ready (module docstring)."""

    entries = case_entries(ledger, settings, PRIMARY_SEEDS)
    secondary_entries = (
        None
        if secondary_runs is None
        else case_entries(secondary_ledger, settings, SECONDARY_SEEDS)
    )
    primary = analyse_runs(
        entries, runs, settings, expected=None if expected is None else expected_angles(expected)
    )
    secondary = (
        None
        if secondary_runs is None or secondary_entries is None
        else analyse_runs(secondary_entries, secondary_runs, settings)
    )
    mesh_entry = next(e for e in entries if int(e.parameters["seed"]) == MESH_SEED)
    window, centroids, areas = entry_window(mesh_entry, settings)
    grid = [synthetic_cell(window, centroids, areas, settings, w) for w in WIDTHS_H]
    target = summary(primary, 0.0)["not_in_criterion"]["mean_sigma_deg"]["whole"]
    if target is None:
        raise FitFailedError("no primary run has a whole-annulus late fit")
    match = match_cells(grid, "sigma_whole_deg", "d_deg", target)
    d_star = match["bias_deg"]
    real_widths = summary(primary, 0.0)["not_in_criterion"]["mean_sigma_deg"]
    result: dict[str, Any] = {
        "study": "studies/activity_scale/plan.md",
        "split_frac": SPLIT_FRAC,
        "window": {"bounds": list(window.bounds), "h": window.h, "size": list(window.size)},
        "grid": grid,
        "match": {"target_sigma_deg": target, **match},
        "d_star_deg": d_star,
        "primary": {
            "ledger": shown_path(ledger),
            "run_files": shown_path(runs),
            **summary(primary, d_star),
            "runs": primary,
        },
    }
    result["not_in_plan"] = own_width_match(grid, real_widths, result["primary"]["R"])
    if secondary is not None and secondary_runs is not None:
        result["secondary"] = {
            "ledger": shown_path(secondary_ledger),
            "run_files": shown_path(secondary_runs),
            **summary(secondary, d_star),
            "runs": secondary,
        }
    return result


def _print_set(name: str, block: dict[str, Any]) -> None:
    print(f"{name} ({block['n_runs']} runs, {block['run_files']}):")
    print("  seed   inner   outer   whole    band   (late)   early: inner   outer")
    for r in block["runs"]:
        late, early = r["late"], r["early"]
        print(
            f"  {r['seed']:4d} "
            + " ".join(shown_value(late[a]["theta_deg"], "7.2f") for a in ANNULI)
            + f" {shown_value(r['theta_band_deg'], '7.2f')}          "
            + " ".join(shown_value(early[a]["theta_deg"], "7.2f") for a in ("inner", "outer"))
        )
    split, corrected = block["R"], block["R_c"]
    if split["D"] is None:
        print(f"  R: not done ({split['n']} runs with both fits)")
    else:
        print(
            f"  R = inner - outer = {split['D']:+.3f} +- {split['se']:.3f} "
            f"[{split['low']:+.3f}, {split['high']:+.3f}] ({split['n']} runs, "
            f"{split['n_left_out']} left out); R_c = {corrected['D_c']:+.3f} "
            f"[{corrected['low_c']:+.3f}, {corrected['high_c']:+.3f}]: {block['reading']}"
        )
    extra = block["not_in_criterion"]
    for key in (*(f"{a}_minus_band" for a in ANNULI), "early_inner_minus_outer"):
        value = extra[key]
        shown = (
            "not done"
            if value["D"] is None
            else (
                f"{value['D']:+.3f} +- {value['se']:.3f} "
                f"[{value['low']:+.3f}, {value['high']:+.3f}]"
            )
        )
        print(f"  (no criterion) {key}: {shown} ({value['n']} runs)")
    widths = extra["mean_sigma_deg"]
    print(
        "  (no criterion) mean peak widths: "
        + ", ".join(f"{a} {shown_value(widths[a], '.2f')}" for a in ANNULI)
    )


def main(argv=None) -> int:
    """``python -m studies.activity_scale.run --runs DIR [--ledger DIR] [--expected JSON]
    [--secondary-runs DIR] [--secondary-ledger DIR] [--json OUT]``: the study's reading, printed
    (:func:`~studies.shared.runner.study_command`)."""

    def add_options(parser):
        parser.add_argument("--expected", type=Path, default=PRIMARY_EXPECTED)

    def run(arguments):
        return run_study(
            arguments.runs,
            ledger=arguments.ledger,
            expected=arguments.expected,
            secondary_runs=arguments.secondary_runs,
            secondary_ledger=arguments.secondary_ledger,
        )

    return study_command(
        argv,
        description="activity angle on short and long distances",
        run=run,
        report=_report,
        add_options=add_options,
        run_folders=(PRIMARY_LEDGER, SECONDARY_LEDGER),
    )


def _report(result: dict, arguments) -> None:
    print("w/h    b_inner  b_outer  b_whole  d=in-out  sigma_whole  failed(in,out,whole)")
    for g in result["grid"]:
        b = g["b_deg"]
        print(
            f"{g['width_h']:4.1f} "
            + " ".join(shown_value(b[a], "+8.3f") for a in ANNULI)
            + f" {shown_value(g['d_deg'], '+8.3f')} {shown_value(g['sigma_whole_deg'], '10.2f')}   "
            + ",".join(str(g["failed"][a]) for a in ANNULI)
        )
    m = result["match"]
    print(
        f"match: real whole-annulus width {m['target_sigma_deg']:.2f} deg -> w* = "
        f"{m['width_h']:.2f} h, d* = {m['bias_deg']:+.3f} deg"
        f"{'' if m['inside_grid'] else ' (outside the grid: nearest end)'}"
    )
    _print_set("primary", result["primary"])
    extra = result["not_in_plan"]
    for annulus, m in extra["match_by_own_width"].items():
        shown = (
            "no match"
            if m is None
            else (
                f"real width {m['target_sigma_deg']:.2f} deg -> w* = {m['width_h']:.2f} h, "
                f"b* = {m['bias_deg']:+.3f}{'' if m['inside_grid'] else ' (nearest end)'}"
            )
        )
        print(f"(not in the plan) {annulus} matched on its own width: {shown}")
    if extra["R_own_c"] is not None:
        own = extra["R_own_c"]
        print(
            f"(not in the plan) d_own = {extra['d_own_deg']:+.3f}; R less it = {own['D_c']:+.3f} "
            f"[{own['low_c']:+.3f}, {own['high_c']:+.3f}]"
        )
    if "secondary" in result:
        _print_set("secondary (no criterion)", result["secondary"])


__all__ = [
    "ANNULI",
    "analyse_runs",
    "annulus_settings",
    "case_entries",
    "check_reproduced",
    "expected_angles",
    "main",
    "own_width_match",
    "paired",
    "reading",
    "run_angles",
    "run_study",
    "shifted",
    "summary",
    "synthetic_cell",
]


if __name__ == "__main__":
    raise SystemExit(main())
