"""What the studies ``studies/activity_vs_band_angle/plan.md`` and
``studies/activity_turning/plan.md`` share: each run's activity-correlation angle against its own
final band direction (and against its own early angle), paired.

Per run, ``theta_S`` is the suite's theta_sh statistic on a sample of that run alone (the
two-Gaussian fit of its pooled, symmetrised late S(theta),
:func:`~mcepm.validation.observables.theta_sh.two_gaussian_theta_sh`) and ``theta_band`` its final
plastic-strain band direction (``band_angle_deg`` of its analysis or ledger entry); the statistic
is the mean of ``theta_S - theta_band`` over runs with both, with its standard error.

``python -m studies.shared.activity_pairs LEDGER [--phi DEG] [--pressures P,...] [--backend B]
[--json OUT]`` prints the pairs, the mean difference, its 90 % interval and the plan's reading.
Angles in degrees from the extension axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.extrapolation import Z90
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.suite.ledger import run_backend
from studies.shared.runner import mean_interval, study_prog

#: Fewest kept runs for a reading (the plan's "not done" below it).
MIN_RUNS = 6


def one_run_angle(run, settings: AnalysisSettings, centres: Sequence[float]) -> float | None:
    """The one-run theta_sh statistic of ``run``'s S windows ``centres`` (units of eps_y):
    ``two_gaussian_theta_sh([run], centres, settings.for_window())``; None where the run has
    none of those windows or the fit fails."""
    from mcepm.validation.observables.theta_sh import structure_windows, two_gaussian_theta_sh

    if not any(c in structure_windows(run) for c in centres):
        return None
    try:
        return two_gaussian_theta_sh([run], centres, settings.for_window())
    except FitFailedError:
        return None


def run_pair(run, settings: AnalysisSettings) -> tuple[float | None, float | None]:
    """``(theta_S, theta_band)`` of one run (an analysis or a ledger entry): its late windows'
    :func:`one_run_angle` and its band; None where the run has no late window, its fit fails,
    or it has no band."""
    band = None if run.band_angle_deg is None else float(run.band_angle_deg)
    return one_run_angle(run, settings, settings.late_centres), band


def turning_pair(
    run, settings: AnalysisSettings, early_centre: float
) -> tuple[float | None, float | None]:
    """``(theta_S(early), theta_S(late))`` of one run: :func:`one_run_angle` of its S window
    centred at ``early_centre`` (units of eps_y) and of its late windows (as :func:`run_pair`)."""
    return (
        one_run_angle(run, settings, [float(early_centre)]),
        one_run_angle(run, settings, settings.late_centres),
    )


def paired_difference(pairs: Sequence[tuple[float | None, float | None]], *, z: float = Z90):
    """``{"n", "n_left_out", "D", "se", "low", "high", "reading"}`` of ``pairs`` ``(theta_S,
    theta_band)``: the mean of the differences of the complete pairs, ``se`` = sample standard
    deviation / sqrt(n), interval ``D +- z se``, and the plan's reading (``"confirmed"`` above 0,
    ``"contradicted"`` below, ``"not resolved"``; ``"not done"`` with fewer than
    :data:`MIN_RUNS` complete pairs, where ``D``, ``se`` and the interval are None)."""
    kept = [a - b for a, b in pairs if a is not None and b is not None]
    out: dict[str, Any] = {"n": len(kept), "n_left_out": len(pairs) - len(kept)}
    if len(kept) < MIN_RUNS:
        return dict(out, D=None, se=None, low=None, high=None, reading="not done")
    stats = mean_interval(kept, z=z)
    low, high = stats["low"], stats["high"]
    reading = "confirmed" if low > 0.0 else "contradicted" if high < 0.0 else "not resolved"
    return dict(out, D=stats["mean"], se=stats["se"], low=low, high=high, reading=reading)


def select_entries(
    entries, *, phi_deg: float, pressures: Sequence[float] | None, backend: str | None
) -> list:
    """The ledger entries of friction angle ``phi_deg``, one of ``pressures`` (all when None) and
    response backend ``backend`` (all when None), ordered by pressure and seed."""

    chosen = [
        e
        for e in entries
        if float(e.parameters["material"]["phi_deg"]) == float(phi_deg)
        and (pressures is None or float(e.parameters["loading"]["pressure"]) in pressures)
        and (backend is None or run_backend(e.parameters) == backend)
    ]
    return sorted(
        chosen,
        key=lambda e: (float(e.parameters["loading"]["pressure"]), int(e.parameters["seed"])),
    )


def main(argv=None, *, require_early: bool = False) -> int:
    """The command of both studies: with ``require_early`` (``studies.activity_turning.run``)
    ``--early`` is required, and the result is the turning study's."""
    import argparse

    from mcepm.common import provenance, write_json
    from mcepm.validation.suite.ledger import RunLedger

    parser = argparse.ArgumentParser(
        prog=study_prog(), description="activity-correlation angle vs band, per run"
    )
    parser.add_argument("ledger", type=Path, help="a run ledger folder (mcepm validate --ledger)")
    parser.add_argument("--phi", type=float, default=65.0, help="friction angle of the runs (deg)")
    parser.add_argument("--pressures", default=None, help="comma-separated pressures (default all)")
    parser.add_argument("--backend", default=None, help="response backend of the runs")
    parser.add_argument(
        "--early",
        type=float,
        default=None,
        help="also the turning test: each run's S window at this centre (eps_y) against its late "
        "windows (activity_turning/plan.md)",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the result here")
    arguments = parser.parse_args(argv)
    if require_early and arguments.early is None:
        parser.error(
            "--early is required: the turning test's early S window centre (eps_y; the plan's 1.2)"
        )
    if arguments.early is not None and arguments.early not in AnalysisSettings().s_centres_frac:
        parser.error(
            f"--early must be one of the S window centres {list(AnalysisSettings().s_centres_frac)}"
            f", got {arguments.early!r}"
        )
    if not arguments.ledger.is_dir():
        parser.error(f"ledger: {arguments.ledger} is not a folder")
    try:
        pressures = (
            None
            if arguments.pressures is None
            else [float(p) for p in arguments.pressures.split(",")]
        )
    except ValueError:
        parser.error(f"--pressures must be comma-separated numbers, got {arguments.pressures!r}")
    settings = AnalysisSettings()
    entries = select_entries(
        RunLedger(arguments.ledger, settings).entries(),
        phi_deg=arguments.phi,
        pressures=pressures,
        backend=arguments.backend,
    )
    rows = []
    for entry in entries:
        theta_s, theta_band = run_pair(entry, settings)
        row = {
            "run": entry.run,
            "seed": int(entry.parameters["seed"]),
            "pressure": float(entry.parameters["loading"]["pressure"]),
            "theta_s_deg": theta_s,
            "theta_band_deg": theta_band,
        }
        values = [theta_s, theta_band]
        if arguments.early is not None:
            # the late angle is run_pair's: only the early window is fitted again
            row["theta_s_early_deg"] = one_run_angle(entry, settings, [arguments.early])
            values.append(row["theta_s_early_deg"])
        rows.append(row)
        shown = [f"{v:7.2f}" if v is not None else "      -" for v in values]
        print(
            f"p {row['pressure']:5g}  seed {row['seed']}  S {shown[0]}  band {shown[1]}"
            + ("" if arguments.early is None else f"  S({arguments.early:g}) {shown[2]}")
        )
    result = paired_difference([(r["theta_s_deg"], r["theta_band_deg"]) for r in rows])
    by_pressure = {}
    for p in sorted({r["pressure"] for r in rows}):
        pairs = [
            r["theta_s_deg"] - r["theta_band_deg"]
            for r in rows
            if r["pressure"] == p
            and r["theta_s_deg"] is not None
            and r["theta_band_deg"] is not None
        ]
        by_pressure[str(p)] = float(np.mean(pairs)) if pairs else None
    # the activity-vs-band test's criterion; reported without one beside the turning test
    _print_reading("D (late S - band)", result, criterion=arguments.early is None)
    document: dict[str, Any] = {
        "study": "studies/activity_vs_band_angle/plan.md",
        "ledger": str(arguments.ledger),
        "selection": {
            "phi_deg": arguments.phi,
            "pressures": pressures,
            "backend": arguments.backend,
        },
        "runs": rows,
        "by_pressure_mean_D": by_pressure,
        **result,
    }
    if arguments.early is not None:
        turning = paired_difference([(r["theta_s_early_deg"], r["theta_s_deg"]) for r in rows])
        early_band = paired_difference(
            [(r["theta_s_early_deg"], r["theta_band_deg"]) for r in rows]
        )
        _print_reading(f"T (S({arguments.early:g}) - late S)", turning)
        _print_reading(f"S({arguments.early:g}) - band", early_band, criterion=False)
        document.update(
            study="studies/activity_turning/plan.md",
            early_centre=arguments.early,
            turning=turning,
            early_minus_band=early_band,
        )
    document["provenance"] = provenance({"study": Path(document["study"]).stem})
    if arguments.json is not None:
        write_json(arguments.json, document)
    return 0


def _print_reading(name: str, result: dict, *, criterion: bool = True) -> None:
    """One paired result; ``criterion`` False for a number the plan reports without one."""
    if result["D"] is None:
        print(f"{name}: {result['n']} complete pairs (< {MIN_RUNS}): not done")
        return
    print(
        f"{name} = {result['D']:+.3f} +- {result['se']:.3f} (90 % [{result['low']:+.3f}, "
        f"{result['high']:+.3f}]), n = {result['n']}, left out {result['n_left_out']}"
        + (f": {result['reading']}" if criterion else " (no criterion)")
    )


__all__ = [
    "MIN_RUNS",
    "one_run_angle",
    "paired_difference",
    "run_pair",
    "select_entries",
    "turning_pair",
]
