"""The study ``studies/biaxial_prepeak_disorder/plan.md``: which prepared disorder
(``preparation.stress_spread``) gives the biaxial sample (N = 48, phi = 65, p = 8) the pre-peak
activity that the ``theta_max_biaxial_phi65`` row needs?

``python -m studies.biaxial_prepeak_disorder.run ACTION`` from the checkout's root, in the plan's
order:

* ``prepared`` -- the preparation table ``prepared.json``: every value of :data:`VALUES` and seed
  of :data:`SEEDS` prepared on its own mesh (no loading) and its realized spread measured; a value
  whose preparation fails for a seed is dropped before any run;
* ``make --workdir DIR [--workers W] [--value S]`` -- the missing cells, one table per value
  (``cells/spread<S>.json``, written atomically when its 8 runs are made and reduced; a cell whose
  table exists is not run again, and ``DIR`` caches finished runs): the runs of
  :func:`cell_parameters` (those of :func:`angle_command`) run or loaded by the suite's
  :func:`~mcepm.validation.suite.execution.execute`, each reduced to its pre-peak activity as the
  theta_max row counts it, its prepared state (rebuilt and checked against the run file) and its
  strength; no angle is kept;
* ``pick`` -- the pick rule (:func:`pick_setting`) on the cells' pre-peak pairs alone, recorded in
  ``pick.json`` with the SHA-256 of every cell table it read;
* ``angles --workdir DIR`` -- only once the pick is recorded: per value the ``mcepm validate``
  command :func:`angle_command` on the same run folder, one table per value in ``angles/``;
* ``read [--angles]`` -- the reading: preparation, activity and the pick (computed from the pairs
  only), strength; the angles only with ``--angles``, which refuses until the recorded pick matches
  the cell tables.

Pick rule (fixed in the plan): ``Q(s) = 4 x median`` over the 8 runs of the row's pre-peak pairs;
the smallest ``s`` with ``Q(s) >= 2400`` is picked, none if no value qualifies.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from studies.shared.runner import STUDY as STUDIES
from studies.shared.runner import mean_interval

PLAN = "studies/biaxial_prepeak_disorder/plan.md"
FOLDER = STUDIES / "biaxial_prepeak_disorder"

#: The scanned values of ``preparation.stress_spread`` (units of the mean cohesion), increasing.
VALUES = (1.0, 1.5, 2.0, 2.6, 3.5, 5.0, 7.0)
#: The default preparation: the reference of the paired differences and of the linearity ratio.
REFERENCE = 1.0
SETTING = "preparation.stress_spread"
FIRST_SEED = 22000
SAMPLES = 8
SEEDS = tuple(range(FIRST_SEED, FIRST_SEED + SAMPLES))
BIAXIAL_N = 48
PRESET = "quick"
#: The suite family whose runs a cell is (``biaxial:phi65``), and the families of the angle tables.
FAMILY = "theta_max_biaxial_phi65"
ANGLE_FAMILIES = ("theta_max_biaxial_phi65", "theta_sh_biaxial_phi65")
ANGLE_ROWS = (
    "theta_max_biaxial_phi65",
    "theta_sh_biaxial_phi65",
    "theta_sh_biaxial_phi65_plastic_field",
)
#: The pick rule: ``BLOCK_RUNS x median`` pre-peak pairs per run must reach ``PAIRS_THRESHOLD``.
BLOCK_RUNS = 4
PAIRS_THRESHOLD = 2400
#: The row's own floor (``AnalysisSettings.min_pairs``): reported, not the rule.
ROW_MIN_PAIRS = 100
#: A biaxial run's pre-peak window ends just before the peak avalanche (as the row's reduction).
PEAK_CUT = 1.0 - 1e-9

#: A rebuilt prepared state must reproduce the run's to this relative tolerance: the run and the
#: rebuild may sum the area means with BLAS on different thread counts (last bits only).
REPRODUCE_RTOL = 1e-9


def prepared_path() -> Path:
    """The preparation table (made before any run)."""
    return FOLDER / "prepared.json"


def pick_path() -> Path:
    """The recorded pick (made before any angle)."""
    return FOLDER / "pick.json"


def label(value: float) -> str:
    """The file stem of a value's tables: ``spread2.6``."""
    return f"spread{float(value):.1f}"


def cell_path(value: float) -> Path:
    """The activity table of the cell ``value``."""
    return FOLDER / "cells" / f"{label(value)}.json"


def angle_path(value: float) -> Path:
    """The ``mcepm validate`` table of the cell ``value`` (made after the pick)."""
    return FOLDER / "angles" / f"{label(value)}.json"


def suite_plan(value: float):
    """The suite plan of a cell: the quick preset at N = 48, 8 samples from seed 22000, the
    preparation set to ``value`` (what ``mcepm validate`` makes of :func:`angle_command`)."""
    from mcepm.validation.suite.validate import suite_preset

    return suite_preset(
        PRESET,
        samples=SAMPLES,
        biaxial_n=BIAXIAL_N,
        seed=FIRST_SEED,
        overrides=((SETTING, float(value)),),
    )


def cell_parameters(value: float) -> list:
    """The :class:`~mcepm.sim.parameters.RunParameters` of the cell's 8 runs, in seed order."""
    from mcepm.validation.suite.plan import plan_runs

    return [spec.parameters for spec in plan_runs(suite_plan(value), [FAMILY])]


def angle_command(value: float, workdir: Path, workers: int) -> list[str]:
    """The ``mcepm validate`` command of the cell's angle table (the plan quotes it)."""
    return [
        sys.executable,
        "-m",
        "mcepm.cli",
        "validate",
        "--preset",
        PRESET,
        "--only",
        ",".join(ANGLE_FAMILIES),
        "--biaxial-n",
        str(BIAXIAL_N),
        "--samples",
        str(SAMPLES),
        "--seed",
        str(FIRST_SEED),
        "--set",
        f"{SETTING}={float(value):.1f}",
        "--workers",
        str(workers),
        "--workdir",
        str(workdir),
        "--json",
        str(angle_path(value)),
    ]


# ---- arithmetic of the reading (plain numbers in, plain numbers out) ----------------------------


def median(values: Sequence[float]) -> float:
    """The median (the mean of the two middle values of an even count); ValueError when empty."""
    data = sorted(float(v) for v in values)
    if not data:
        raise ValueError("median of no values")
    middle = len(data) // 2
    if len(data) % 2:
        return data[middle]
    return 0.5 * (data[middle - 1] + data[middle])


def _weighted_sd(x: np.ndarray, weights: np.ndarray) -> float:
    mean = float(np.sum(weights * x))
    return math.sqrt(float(np.sum(weights * (x - mean) ** 2)))


def _close(a, b) -> bool:
    """Whether two float arrays agree to :data:`REPRODUCE_RTOL` (shapes equal)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = float(np.max(np.abs(b))) if b.size else 0.0
    return a.shape == b.shape and bool(
        np.allclose(a, b, rtol=REPRODUCE_RTOL, atol=REPRODUCE_RTOL * scale)
    )


def same_statistics(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    """Whether two :func:`prepared_statistics` records agree: the same keys, counts equal, floats
    to :data:`REPRODUCE_RTOL` (the preparation table and the cells' rebuilds may run on different
    thread counts)."""
    if set(a) != set(b):
        return False
    for key in a:
        x, y = a[key], b[key]
        if isinstance(x, int) and isinstance(y, int):
            if x != y:
                return False
        elif not math.isclose(float(x), float(y), rel_tol=REPRODUCE_RTOL, abs_tol=1e-12):
            return False
    return True


def prepared_statistics(
    stress: np.ndarray,
    cohesion: np.ndarray,
    areas: np.ndarray,
    material,
    *,
    halvings: np.ndarray,
    global_halvings: int,
    rounds: int,
) -> dict[str, Any]:
    """The realized prepared spread of one sample (plan), stresses in units of the mean cohesion,
    every average over the elements area-weighted.

    ``stress (3, n_el)`` Voigt, ``cohesion, areas (n_el,)``, ``material`` the run's
    :class:`~mcepm.sim.parameters.MaterialParameters`; ``halvings (n_el,)`` how often each
    element's eigenstrain was halved locally, ``global_halvings`` the rounds that halved the whole
    field, ``rounds`` the equilibration rounds. ``dev_sd`` = ``sqrt((var sigma + var sigma_xy) /
    2)`` (one deviatoric component), ``tau_sd``, ``p_sd``, ``tau_mean``, ``tau_max``,
    ``margin_min`` = ``min(S - tau_m)``, ``offender_fraction`` (area fraction halved at least
    once), ``halvings_max``."""
    from mcepm.sim.material import strength, stress_invariants

    weights = np.asarray(areas, dtype=float) / float(np.sum(areas))
    pressure, sigma, sigma_xy, tau = stress_invariants(np.asarray(stress, dtype=float))
    unit = float(material.cohesion_mean)
    sigma_sd = _weighted_sd(sigma, weights)
    sigma_xy_sd = _weighted_sd(sigma_xy, weights)
    margin = strength(pressure, np.asarray(cohesion, dtype=float), material) - tau
    halved = np.asarray(halvings) > 0
    return {
        "dev_sd": math.sqrt(0.5 * (sigma_sd**2 + sigma_xy_sd**2)) / unit,
        "sigma_sd": sigma_sd / unit,
        "sigma_xy_sd": sigma_xy_sd / unit,
        "tau_sd": _weighted_sd(tau, weights) / unit,
        "tau_mean": float(np.sum(weights * tau)) / unit,
        "tau_max": float(np.max(tau)) / unit,
        "p_sd": _weighted_sd(pressure, weights) / unit,
        "margin_min": float(np.min(margin)) / unit,
        "offender_fraction": float(np.sum(weights[halved])),
        "halvings_max": int(np.max(halvings)) if np.size(halvings) else 0,
        "global_halvings": int(global_halvings),
        "rounds": int(rounds),
    }


def prepeak_window(
    eps_y: float, strain_peak: float, window_frac: Sequence[float] = (0.25, 1.0)
) -> tuple[float, float]:
    """``(lo, hi)``: the strains of the theta_max row's pre-peak window of a biaxial run,
    ``[window_frac[0] eps_y, min(window_frac[1] eps_y, strain_peak (1 - 1e-9)))`` (as
    ``analyse_biaxial_run`` cuts it; ``eps_y`` the measured yield strain ``2 q_peak / E'``)."""
    return float(window_frac[0]) * eps_y, min(float(window_frac[1]) * eps_y, strain_peak * PEAK_CUT)


def count_in(strain: np.ndarray, lo: float, hi: float, mask: np.ndarray | None = None) -> int:
    """How many of ``strain`` lie in ``[lo, hi)`` (where ``mask`` is True, if given)."""
    strain = np.asarray(strain, dtype=float)
    selected = (strain >= lo) & (strain < hi)
    if mask is not None:
        selected &= np.asarray(mask, dtype=bool)
    return int(np.sum(selected))


def secant_phi_deg(q: float, s: float) -> float:
    """``asin(q / s)`` in degrees (the cohesionless friction angle of a Mohr circle)."""
    return math.degrees(math.asin(min(max(q / s, -1.0), 1.0)))


def run_strength(summary) -> dict[str, float]:
    """The strength of one run from its stress-strain summary (biaxial: ``sigma`` is q, ``p`` is
    s): peak and residual deviator and mean stress, peak strain, eps_y and the secant phi_r."""
    q_r, s_r = float(summary.sigma_r), float(summary.p_r)
    return {
        "q_peak": float(summary.sigma_peak),
        "s_peak": float(summary.p_peak),
        "strain_peak": float(summary.strain_peak),
        "eps_y": float(summary.eps_y),
        "peak_strain_over_eps_y": float(summary.peak_strain_over_eps_y),
        "q_r": q_r,
        "s_r": s_r,
        "phi_r_secant_deg": secant_phi_deg(q_r, s_r),
    }


def pick_setting(
    pairs: Mapping[float, Sequence[int]],
    *,
    threshold: float = PAIRS_THRESHOLD,
    block: int = BLOCK_RUNS,
    floor: float = ROW_MIN_PAIRS,
) -> dict[str, Any]:
    """The plan's pick from the pre-peak pairs alone: ``pairs[s]`` the row's pre-peak pairs of each
    run of value ``s``. Per value ``Q = block x median``; qualifies iff ``Q >= threshold``; the pick
    is the smallest qualifying value (None if none). Also: the qualifying values, whether every
    value above the pick qualifies, the value of the largest ``Q`` (the smaller value on a tie)
    and the smallest value whose ``Q`` reaches the row's ``floor`` (reported, not the rule)."""
    cells: list[dict[str, Any]] = []
    for value in sorted(float(v) for v in pairs):
        per_run = [int(p) for p in pairs[value]]
        middle = median(per_run)
        cells.append(
            {
                "stress_spread": value,
                "runs": len(per_run),
                "pairs_median": middle,
                "pairs_per_block": block * middle,
                "qualifies": bool(block * middle >= threshold),
            }
        )
    if not cells:
        raise ValueError("pick: no cell")
    qualifying = [c["stress_spread"] for c in cells if c["qualifies"]]
    pick = qualifying[0] if qualifying else None
    largest = max(cells, key=lambda c: (c["pairs_per_block"], -c["stress_spread"]))
    reaching_floor = [c["stress_spread"] for c in cells if c["pairs_per_block"] >= floor]
    return {
        "rule": (
            f"smallest stress_spread whose {block} x median pre-peak pairs per run (the "
            f"theta_max_biaxial_phi65 row's window and count) is >= {threshold:g}"
        ),
        "threshold": threshold,
        "block_runs": block,
        "cells": cells,
        "qualifying": qualifying,
        "pick": pick,
        "every_larger_qualifies": (
            None
            if pick is None
            else all(c["qualifies"] for c in cells if c["stress_spread"] > pick)
        ),
        "largest": {
            "stress_spread": largest["stress_spread"],
            "pairs_per_block": largest["pairs_per_block"],
        },
        "floor": floor,
        "floor_value": reaching_floor[0] if reaching_floor else None,
    }


def _ordered_runs(table: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The runs of a cell table in seed order; ValueError unless they are the plan's seeds."""
    runs = sorted(table["runs"], key=lambda r: int(r["seed"]))
    seeds = tuple(int(r["seed"]) for r in runs)
    if seeds != SEEDS:
        raise ValueError(
            f"cell {table.get('stress_spread')}: runs of seeds {list(seeds)}, the plan's are "
            f"{SEEDS[0]}-{SEEDS[-1]}"
        )
    return runs


def activity_columns(table: Mapping[str, Any]) -> list[int]:
    """The pick's only input from a cell table: the row's pre-peak pairs of each run, seed order."""
    return [int(r["activity"]["pairs"]) for r in _ordered_runs(table)]


def pick_from_tables(tables: Mapping[float, Mapping[str, Any]]) -> dict[str, Any]:
    """:func:`pick_setting` of the cell tables (``value -> table``), from their pairs alone."""
    return pick_setting({float(v): activity_columns(t) for v, t in tables.items()})


def preparation_summary(tables: Mapping[float, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per value the medians over the seeds of the realized spread (:func:`prepared_statistics`),
    the largest number of global halvings, and ``dev_sd(s) / (s dev_sd(REFERENCE) / REFERENCE)``
    (1 in the linear regime; None without the reference cell)."""
    keys = ("dev_sd", "tau_sd", "p_sd", "tau_max", "margin_min", "offender_fraction")
    out = []
    for value in sorted(tables):
        runs = _ordered_runs(tables[value])
        row: dict[str, Any] = {"stress_spread": float(value)}
        for key in keys:
            row[key] = median([r["prepared"][key] for r in runs])
        row["global_halvings_max"] = max(int(r["prepared"]["global_halvings"]) for r in runs)
        out.append(row)
    reference = next((r for r in out if r["stress_spread"] == REFERENCE), None)
    for row in out:
        row["linear_ratio"] = (
            None
            if reference is None or reference["dev_sd"] == 0
            else row["dev_sd"] / (row["stress_spread"] * reference["dev_sd"] / REFERENCE)
        )
    return out


def activity_summary(tables: Mapping[float, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per value the activity reported beside the pick (no criterion): medians over the runs of the
    row's starts, non-empty bins and avalanches, of the starts before the peak (window and whole
    sample), of ``strain_peak / eps_y`` and of the first avalanche over eps_y; ``block x mean``
    pairs; the pooled pairs of the two blocks of seeds; the cell's pooled pairs and starts."""
    out = []
    for value in sorted(tables):
        runs = _ordered_runs(tables[value])
        activity = [r["activity"] for r in runs]
        pairs = [int(a["pairs"]) for a in activity]
        row: dict[str, Any] = {"stress_spread": float(value)}
        for key in (
            "starts",
            "nonempty_bins",
            "avalanches_in_window",
            "window_starts_before_peak",
            "sample_starts_before_peak",
            "peak_strain_over_eps_y",
            "first_avalanche_over_eps_y",
        ):
            row[key] = median([a[key] for a in activity])
        row["pairs_per_block_mean"] = BLOCK_RUNS * sum(pairs) / len(pairs)
        row["block_pairs"] = [
            sum(pairs[k : k + BLOCK_RUNS]) for k in range(0, len(pairs), BLOCK_RUNS)
        ]
        row["pooled_pairs"] = sum(pairs)
        row["pooled_starts"] = sum(int(a["starts"]) for a in activity)
        out.append(row)
    return out


STRENGTH_KEYS = ("q_peak", "q_r", "phi_r_secant_deg", "peak_strain_over_eps_y")


def strength_summary(tables: Mapping[float, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per value and quantity of :data:`STRENGTH_KEYS`: the mean with its 90 % interval over the
    runs (:func:`studies.shared.runner.mean_interval`) and the paired difference to the
    :data:`REFERENCE` cell (same seeds), None without it. No criterion."""
    reference = tables.get(REFERENCE)
    reference_runs = None if reference is None else _ordered_runs(reference)
    out = []
    for value in sorted(tables):
        runs = _ordered_runs(tables[value])
        row: dict[str, Any] = {"stress_spread": float(value)}
        for key in STRENGTH_KEYS:
            values = [float(r["strength"][key]) for r in runs]
            row[key] = mean_interval(values)
            row[f"{key}_vs_reference"] = (
                None
                if reference_runs is None
                else mean_interval(
                    [
                        v - float(r["strength"][key])
                        for v, r in zip(values, reference_runs, strict=True)
                    ]
                )
            )
        out.append(row)
    return out


def _verdict(table: Mapping[str, Any], row: Mapping[str, Any]) -> str:
    recorded = table.get("verdicts", {}).get(row["name"], {}).get("verdict")
    if recorded is not None:
        return str(recorded)
    if not row.get("check"):
        return "REPORTED"
    return {True: "PASS", False: "FAIL", None: "INCONCLUSIVE"}[row.get("passed")]


def angle_summary(
    value: float, table: Mapping[str, Any], cell: Mapping[str, Any]
) -> dict[str, Any]:
    """The angles of one cell from its ``mcepm validate`` table (``table``), after the pick: the
    rows of :data:`ANGLE_ROWS` (estimate, interval, verdict) and whether the theta_max row's pooled
    pre-peak pairs (and starts, where it records them) are the cell table's (``cell``): the same
    runs. ValueError when the table is not the cell's plan."""
    preset = table.get("preset", {})
    overrides = {str(name): value_ for name, value_ in preset.get("overrides", [])}
    if (
        preset.get("biaxial_n") != BIAXIAL_N
        or preset.get("biaxial_samples") != SAMPLES
        or preset.get("seed") != FIRST_SEED
        or overrides.get(SETTING) is None
        or float(overrides[SETTING]) != float(value)
    ):
        raise ValueError(f"{angle_path(value)}: not the plan's table of stress_spread {value}")
    if table.get("run_errors"):
        raise ValueError(f"{angle_path(value)}: runs failed: {table['run_errors']}")
    rows = {row["name"]: row for row in table["rows"]}
    out: dict[str, Any] = {"stress_spread": float(value)}
    for name in ANGLE_ROWS:
        row = rows.get(name)
        out[name] = (
            None
            if row is None
            else {
                "measured": row.get("measured"),
                "ci_low": row.get("ci_low"),
                "ci_high": row.get("ci_high"),
                "theory": row.get("theory"),
                "verdict": _verdict(table, row),
            }
        )
    details = rows.get(FAMILY, {}).get("details", {})
    runs = _ordered_runs(cell)
    cell_pairs = sum(int(r["activity"]["pairs"]) for r in runs)
    cell_starts = sum(int(r["activity"]["starts"]) for r in runs)
    row_pairs, row_starts = details.get("n_pairs"), details.get("n_events")
    out["row_pairs"], out["row_starts"] = row_pairs, row_starts
    out["same_runs"] = bool(
        row_pairs is not None
        and int(row_pairs) == cell_pairs
        and (row_starts is None or int(row_starts) == cell_starts)
    )
    return out


# ---- files --------------------------------------------------------------------------------------


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable table ({error})") from None


def file_digest(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def load_prepared() -> dict[str, Any]:
    """The preparation table; ValueError when it has not been made."""
    if not prepared_path().exists():
        raise ValueError(
            f"{prepared_path()} does not exist: run the 'prepared' action first (plan)"
        )
    return _read_json(prepared_path())


def preparable_values(prepared: Mapping[str, Any]) -> list[float]:
    """The values of :data:`VALUES` whose preparation succeeded for every seed."""
    dropped = {float(v) for v in prepared.get("dropped", [])}
    return [v for v in VALUES if v not in dropped]


def load_cells() -> dict[float, dict[str, Any]]:
    """The cell tables of every preparable value; ValueError naming the missing ones (the plan
    reads no partial scan)."""
    values = preparable_values(load_prepared())
    missing = [str(cell_path(v)) for v in values if not cell_path(v).exists()]
    if missing:
        raise ValueError(f"{len(missing)} cell tables missing, e.g. {missing[0]}")
    return {v: _read_json(cell_path(v)) for v in values}


def cell_digests(values: Sequence[float]) -> dict[str, str]:
    """``label -> SHA-256`` of the cell tables of ``values``."""
    return {label(v): file_digest(cell_path(v)) for v in values}


def check_recorded_pick(pick: Mapping[str, Any], digests: Mapping[str, str]) -> dict[str, Any]:
    """The recorded pick (``pick.json``); ValueError unless it exists, names the same pick and was
    made from these cell tables: the angles are read only after the pick (plan)."""
    if not pick_path().exists():
        raise ValueError(
            f"no pick is recorded ({pick_path()}): the angles are made and read only after "
            "the 'pick' action (plan)"
        )
    recorded = _read_json(pick_path())
    if recorded.get("pick") != pick["pick"] or recorded.get("cell_tables") != dict(digests):
        raise ValueError(
            f"{pick_path()} records the pick {recorded.get('pick')} of other cell tables than the "
            f"present ones (pick {pick['pick']}): the pick is recorded once (an amendment of the "
            "plan removes it)"
        )
    return recorded


# ---- the runs: preparation, reduction -----------------------------------------------------------


class PreparationFails(ValueError):
    """A sample that the preparation cannot bring below yield (the run would fail)."""


def replay_preparation(model) -> tuple[Any, np.ndarray, int, int]:
    """``(state, halvings, global_halvings, rounds)``: :func:`mcepm.sim.preparation.prepare` of
    ``model`` with its run's generator ``default_rng([seed, 1])``, with its report
    (:func:`mcepm.sim.preparation.prepare_with_report`: each element's local halvings
    ``halvings (n_el,)``, the global halvings and the rounds); :class:`PreparationFails` where some
    element is still at yield after ``MAX_HALVINGS`` rounds."""
    from mcepm.sim.preparation import prepare_with_report

    parameters = model.parameters
    try:
        state, report = prepare_with_report(model, np.random.default_rng([parameters.seed, 1]))
    except RuntimeError as error:
        raise PreparationFails(
            f"stress_spread {parameters.preparation.stress_spread:g}, seed {parameters.seed}: "
            f"{error} (the preparation fails)"
        ) from error
    return state, report.halvings, report.global_halvings, report.rounds


def prepared_record(parameters) -> tuple[dict[str, Any], Any, Any]:
    """``(statistics, model, state)`` of a run's prepared sample: its model rebuilt from its
    parameters (without a response-column cache, a speed-only setting the preparation does not
    use), :func:`replay_preparation` and :func:`prepared_statistics`."""
    from mcepm.sim.model import build_model

    model = build_model(parameters.replace(dynamics__cache_megabytes=0.0))
    state, halvings, global_halvings, rounds = replay_preparation(model)
    statistics = prepared_statistics(
        state.stress,
        state.cohesion,
        model.areas,
        parameters.material,
        halvings=halvings,
        global_halvings=global_halvings,
        rounds=rounds,
    )
    return statistics, model, state


def reconstruction_check(model, prepared, final, records: Mapping[str, Any]) -> dict[str, Any]:
    """Whether a rebuilt prepared state is the run's: the run's first avalanche (element and
    strain) is the prepared state's next yield (:func:`mcepm.sim.dynamics.strain_to_next_yield`,
    the run loop's call), and every element that never yielded (no event, no plastic strain, not
    active) keeps the prepared eigenstrain and cohesion in the run's ``final`` state (floats to
    :data:`REPRODUCE_RTOL`, the cohesions exactly)."""
    from mcepm.sim.dynamics import strain_to_next_yield

    increment, element = strain_to_next_yield(model, prepared)
    strains = np.asarray(records["avalanche_strain"], dtype=float)
    elements = np.asarray(records["avalanche_element"])
    first = bool(
        strains.size > 0
        and int(elements[0]) == int(element)
        and abs(strains[0] - float(increment)) <= REPRODUCE_RTOL * abs(float(increment))
    )
    untouched = (
        (np.asarray(final.event_count) == 0)
        & (np.asarray(final.plastic_strain) == 0.0)
        & ~np.asarray(final.active, dtype=bool)
    )
    same = bool(
        _close(final.eigenstrain[:, untouched], prepared.eigenstrain[:, untouched])
        and np.array_equal(final.cohesion[untouched], prepared.cohesion[untouched])
    )
    return {
        "first_trigger_equal": first,
        "untouched_elements": int(np.sum(untouched)),
        "untouched_equal": same,
    }


def run_activity(analysis, run, settings) -> dict[str, Any]:
    """One run's pre-peak activity: the theta_max row's count of it
    (``analysis.c_counts[window_frac]``: bins, non-empty bins, starts, pairs) and, reported beside
    it, the avalanches in that window, the starts before the peak strain inside the measurement
    window and in the whole sample, the avalanches before the peak, the first avalanche's strain
    over eps_y and ``strain_peak / eps_y``."""
    from mcepm.validation.observables.biaxial_analysis import measurement_window

    window = tuple(settings.window_frac)
    if window not in analysis.c_counts:
        raise ValueError(f"{analysis.label}: the reduction has no pre-peak count {window}")
    n_bins, nonempty, starts, pairs = analysis.c_counts[window]
    summary = analysis.summary
    lo, hi = prepeak_window(analysis.eps_y, summary.strain_peak, settings.window_frac)
    cut = summary.strain_peak * PEAK_CUT
    records = run.records
    start_strain = np.asarray(records["start_strain"], dtype=float)
    start_element = np.asarray(records["start_element"], dtype=np.int64)
    avalanches = np.asarray(records["avalanche_strain"], dtype=float)
    inside = measurement_window(run, settings.for_window()).inside
    return {
        "window_strain": [lo, hi],
        "window_bins": int(n_bins),
        "nonempty_bins": int(nonempty),
        "starts": int(starts),
        "pairs": int(pairs),
        "avalanches_in_window": count_in(avalanches, lo, hi),
        "window_starts_before_peak": count_in(start_strain, -math.inf, cut, inside[start_element]),
        "sample_starts_before_peak": count_in(start_strain, -math.inf, cut),
        "avalanches_before_peak": count_in(avalanches, -math.inf, cut),
        "first_avalanche_over_eps_y": (
            float(avalanches[0] / analysis.eps_y) if avalanches.size else None
        ),
        "peak_strain_over_eps_y": float(summary.peak_strain_over_eps_y),
    }


def prepared_table() -> dict[str, Any]:
    """Make (or read, when it exists) the preparation table: every value and seed prepared, no
    loading; a value whose preparation fails for a seed is listed in ``dropped``."""
    from mcepm.common import provenance, write_json
    from mcepm.sim.simulation import parameters_hash

    if prepared_path().exists():
        return load_prepared()
    records = []
    for value in VALUES:
        for parameters in cell_parameters(value):
            entry: dict[str, Any] = {
                "stress_spread": value,
                "seed": int(parameters.seed),
                "parameters_hash": parameters_hash(parameters),
            }
            try:
                statistics, _, _ = prepared_record(parameters)
            except PreparationFails as error:
                entry.update(preparable=False, error=str(error), prepared=None)
            else:
                entry.update(preparable=True, error=None, prepared=statistics)
            records.append(entry)
    dropped = sorted({r["stress_spread"] for r in records if not r["preparable"]})
    table = {
        "study": PLAN,
        "values": list(VALUES),
        "seeds": list(SEEDS),
        "records": records,
        "dropped": dropped,
        "provenance": provenance({"study": PLAN, "action": "prepared"}),
    }
    prepared_path().parent.mkdir(parents=True, exist_ok=True)
    write_json(prepared_path(), table)
    return table


def _prepared_entry(prepared: Mapping[str, Any], value: float, seed: int) -> dict[str, Any]:
    for entry in prepared["records"]:
        if float(entry["stress_spread"]) == float(value) and int(entry["seed"]) == int(seed):
            return entry
    raise ValueError(f"{prepared_path()}: no entry of stress_spread {value}, seed {seed}")


def make_cell(value: float, workdir: Path, workers: int) -> dict[str, Any]:
    """Run (or load from ``workdir``) and reduce the 8 runs of one cell; its table (no angle)."""
    from mcepm.common import provenance
    from mcepm.sim.parameters import RunParameters
    from mcepm.sim.run_file import read_run
    from mcepm.sim.simulation import parameters_hash
    from mcepm.validation.observables.run_analysis import AnalysisSettings
    from mcepm.validation.suite.execution import execute
    from mcepm.validation.suite.ledger import run_file_provenance
    from mcepm.validation.suite.plan import plan_runs

    prepared = load_prepared()
    plan = suite_plan(value)
    specs = plan_runs(plan, [FAMILY])
    settings = AnalysisSettings()  # the suite's (mcepm validate without --exclude-tension)
    start = time.monotonic()
    groups, errors = execute(
        specs,
        workdir,
        workers=workers,
        settings=settings,
        log=lambda line: print(line, file=sys.stderr, flush=True),
    )
    if errors:
        raise RuntimeError(f"cell {value}: runs failed: " + "; ".join(errors))
    analyses = groups.get("biaxial:phi65", [])
    runs = []
    for spec, analysis in zip(specs, analyses, strict=True):
        parameters = spec.parameters
        assert isinstance(parameters, RunParameters)  # RunSpec types it as object
        path = Path(workdir) / analysis.label
        if path.name != f"run-{parameters_hash(parameters)}.h5":
            raise ValueError(f"{path}: not the run file of seed {parameters.seed}")
        run = read_run(path)
        statistics, model, state = prepared_record(parameters)
        expected = _prepared_entry(prepared, value, parameters.seed).get("prepared")
        if expected is None or not same_statistics(expected, statistics):
            raise ValueError(
                f"cell {value}, seed {parameters.seed}: the prepared state differs from "
                f"{prepared_path()}"
            )
        check = reconstruction_check(model, state, run.state, run.records)
        if not (check["first_trigger_equal"] and check["untouched_equal"]):
            raise ValueError(
                f"{path}: the rebuilt prepared state is not the run's ({check}); the realized "
                "spread would not describe it"
            )
        runs.append(
            {
                "seed": int(parameters.seed),
                "run": analysis.label,
                "parameters_hash": parameters_hash(parameters),
                "run_provenance": run_file_provenance(path),
                "prepared": statistics,
                "reconstruction": check,
                "activity": run_activity(analysis, run, settings),
                "strength": run_strength(analysis.summary),
            }
        )
    return {
        "study": PLAN,
        "stress_spread": float(value),
        "biaxial_n": BIAXIAL_N,
        "seeds": list(SEEDS),
        "suite_plan": dataclasses.asdict(plan),
        "settings": dataclasses.asdict(settings),
        "runs": runs,
        "wall_s": time.monotonic() - start,
        "provenance": provenance({"study": PLAN, "action": "make", "stress_spread": value}),
    }


def make(workdir: Path, workers: int, only: float | None = None) -> list[float]:
    """Make the missing cells in increasing value (``only``: that cell alone); returns the values
    made. Needs the preparation table; a dropped value is never run."""
    from mcepm.common import check_folder, write_json

    values = preparable_values(load_prepared())
    if only is not None:
        if float(only) not in values:
            raise ValueError(f"--value must be one of the preparable values {values}, got {only}")
        values = [float(only)]
    check_folder(workdir, name="--workdir")
    made = []
    for value in values:
        if cell_path(value).exists():
            continue
        table = make_cell(value, workdir, workers)
        cell_path(value).parent.mkdir(parents=True, exist_ok=True)
        write_json(cell_path(value), table)
        made.append(value)
    return made


def record_pick() -> dict[str, Any]:
    """Compute the pick from the cell tables' pairs and record it in ``pick.json`` (once: the same
    pick of the same tables is left as it is; another one is refused)."""
    from mcepm.common import provenance, write_json

    tables = load_cells()
    pick = pick_from_tables(tables)
    digests = cell_digests(list(tables))
    if pick_path().exists():
        return check_recorded_pick(pick, digests)
    document = {
        "study": PLAN,
        **pick,
        "cell_tables": digests,
        "provenance": provenance({"study": PLAN, "action": "pick"}),
    }
    write_json(pick_path(), document)
    return document


def make_angles(workdir: Path, workers: int) -> list[float]:
    """After the recorded pick: the missing angle tables, one ``mcepm validate`` per cell on the
    run folder of the cells; returns the values made."""
    tables = load_cells()
    check_recorded_pick(pick_from_tables(tables), cell_digests(list(tables)))
    made = []
    for value in tables:
        if angle_path(value).exists():
            continue
        angle_path(value).parent.mkdir(parents=True, exist_ok=True)
        completed = subprocess.run(angle_command(value, workdir, workers))
        # exit 1: a row's verdict differs from the register, which is data here
        if completed.returncode not in (0, 1) or not angle_path(value).exists():
            raise RuntimeError(
                f"angle table of stress_spread {value} failed (exit {completed.returncode})"
            )
        made.append(value)
    return made


def read(with_angles: bool = False) -> dict[str, Any]:
    """The plan's reading of the committed tables: preparation, activity, the pick (from the pairs
    alone), strength; with ``with_angles`` the angles too, only after the recorded pick (the angle
    tables are not opened otherwise)."""
    prepared = load_prepared()
    tables = load_cells()
    pick = pick_from_tables(tables)
    result: dict[str, Any] = {
        "study": PLAN,
        "values": [float(v) for v in tables],
        "dropped": list(prepared.get("dropped", [])),
        "seeds": list(SEEDS),
        "biaxial_n": BIAXIAL_N,
        "preparation": preparation_summary(tables),
        "activity": activity_summary(tables),
        "pick": pick,
        "strength": strength_summary(tables),
        "wall_s": {label(v): t.get("wall_s") for v, t in tables.items()},
    }
    if with_angles:
        result["recorded_pick"] = check_recorded_pick(pick, cell_digests(list(tables)))["pick"]
        missing = [str(angle_path(v)) for v in tables if not angle_path(v).exists()]
        if missing:
            raise ValueError(f"{len(missing)} angle tables missing, e.g. {missing[0]}")
        result["angles"] = [angle_summary(v, _read_json(angle_path(v)), tables[v]) for v in tables]
    return result


# ---- printing -----------------------------------------------------------------------------------


def _number(value, form: str = ".3f") -> str:
    return "-" if value is None else format(value, form)


def _interval(value: Mapping[str, Any] | None, form: str = ".2f") -> str:
    if value is None or value.get("mean") is None:
        return "-"
    return f"{value['mean']:{form}} [{value['low']:{form}}, {value['high']:{form}}]"


def _print_reading(result: Mapping[str, Any]) -> None:
    print(
        f"biaxial N = {result['biaxial_n']}, phi = 65, p = 8, seeds {result['seeds'][0]}-"
        f"{result['seeds'][-1]}; values {result['values']}; dropped by the preparation: "
        f"{result['dropped'] or 'none'}"
    )
    print("\nprepared spread (units of c_mean, medians over the seeds; no criterion)")
    print(
        "| s | dev_sd | dev_sd / (s dev_sd(1)) | tau_sd | p_sd | min(S - tau) | halved | global |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for row in result["preparation"]:
        print(
            f"| {row['stress_spread']:.1f} | {row['dev_sd']:.3f} | {_number(row['linear_ratio'])} "
            f"| {row['tau_sd']:.3f} | {row['p_sd']:.3f} | {row['margin_min']:.3f} "
            f"| {row['offender_fraction']:.4f} | {row['global_halvings_max']} |"
        )
    pick = result["pick"]
    print(
        f"\npre-peak activity in the theta_max_biaxial_phi65 window (the pick reads the pairs "
        f"alone; T = {pick['threshold']:g} pairs per {pick['block_runs']} runs)"
    )
    print(
        "| s | pairs/run (median) | Q = 4 x median | qualifies | 4 x mean | blocks | starts "
        "| bins | avalanches | starts before peak (window, sample) | peak strain / eps_y |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for cell, row in zip(pick["cells"], result["activity"], strict=True):
        print(
            f"| {cell['stress_spread']:.1f} | {cell['pairs_median']:g} "
            f"| {cell['pairs_per_block']:g} | {'yes' if cell['qualifies'] else 'no'} "
            f"| {row['pairs_per_block_mean']:.0f} | {row['block_pairs']} | {row['starts']:g} "
            f"| {row['nonempty_bins']:g} | {row['avalanches_in_window']:g} "
            f"| {row['window_starts_before_peak']:g}, {row['sample_starts_before_peak']:g} "
            f"| {row['peak_strain_over_eps_y']:.4f} |"
        )
    if pick["pick"] is None:
        print(
            f"pick: none (no value reaches {pick['threshold']:g}; largest Q "
            f"{pick['largest']['pairs_per_block']:g} at s = {pick['largest']['stress_spread']:.1f})"
        )
    else:
        print(
            f"pick: stress_spread = {pick['pick']:.1f} (every larger value qualifies: "
            f"{'yes' if pick['every_larger_qualifies'] else 'no'})"
        )
    floor_value = "none" if pick["floor_value"] is None else f"{pick['floor_value']:.1f}"
    print(
        f"reported: the row's floor of {pick['floor']:g} pairs is first reached at "
        f"s = {floor_value}"
    )
    print("\nstrength (mean [90 %] over the runs; paired difference to s = 1.0; no criterion)")
    print("| s | q_peak | q_r | secant phi_r | peak strain / eps_y | d q_peak | d q_r | d phi_r |")
    print("|---|---|---|---|---|---|---|---|")
    for row in result["strength"]:
        print(
            f"| {row['stress_spread']:.1f} | {_interval(row['q_peak'])} | {_interval(row['q_r'])} "
            f"| {_interval(row['phi_r_secant_deg'])} "
            f"| {_interval(row['peak_strain_over_eps_y'], '.4f')} "
            f"| {_interval(row['q_peak_vs_reference'])} | {_interval(row['q_r_vs_reference'])} "
            f"| {_interval(row['phi_r_secant_deg_vs_reference'])} |"
        )
    walls = ", ".join(f"{k} {_number(v, '.0f')} s" for k, v in result["wall_s"].items())
    print(f"wall time per cell (runs made or loaded, and reduced): {walls}")
    if "angles" not in result:
        print("\nangles: not read (after the recorded pick: read --angles)")
        return
    print(f"\nangles (after the recorded pick {result['recorded_pick']}; no criterion)")
    print("| s | theta_max | verdict | theta_sh | verdict | final band | row pairs | same runs |")
    print("|---|---|---|---|---|---|---|---|")
    for row in result["angles"]:
        shown = []
        for name in ANGLE_ROWS:
            entry = row[name]
            if entry is None or entry["measured"] is None:
                shown.append(("-", "-" if entry is None else entry["verdict"]))
                continue
            interval = (
                ""
                if entry["ci_low"] is None
                else f" [{entry['ci_low']:.2f}, {entry['ci_high']:.2f}]"
            )
            shown.append((f"{entry['measured']:.2f}{interval}", entry["verdict"]))
        print(
            f"| {row['stress_spread']:.1f} | {shown[0][0]} | {shown[0][1]} | {shown[1][0]} "
            f"| {shown[1][1]} | {shown[2][0]} | {row['row_pairs']} "
            f"| {'yes' if row['same_runs'] else 'NO'} |"
        )


def _report(result: Mapping[str, Any], arguments) -> None:
    action = result["action"]
    if action == "prepared":
        print(
            f"{prepared_path()}: {len(result['records'])} preparations, dropped {result['dropped']}"
        )
        return
    if action in ("make", "angles"):
        print(f"{action}: made {result['made'] or 'none'}")
        return
    if action == "pick":
        print(f"{pick_path()}: pick {result['pick']}")
        return
    _print_reading(result)


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    from studies.shared.runner import study_command

    def add_options(parser):
        parser.add_argument("action", choices=("prepared", "make", "pick", "angles", "read"))
        parser.add_argument("--workdir", type=Path, help="make, angles: folder of the run files")
        parser.add_argument("--workers", type=int, default=1, help="make, angles: parallel runs")
        parser.add_argument("--value", type=float, default=None, help="make: this cell alone")
        parser.add_argument(
            "--angles", action="store_true", help="read: the angles too (after the pick)"
        )

    def run(arguments):
        action = arguments.action
        if action in ("make", "angles") and arguments.workdir is None:
            raise ValueError(f"{action} needs --workdir")
        if arguments.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {arguments.workers}")
        if action == "prepared":
            result: dict[str, Any] = dict(prepared_table())
        elif action == "make":
            result = {"made": make(arguments.workdir, arguments.workers, arguments.value)}
        elif action == "pick":
            result = dict(record_pick())
        elif action == "angles":
            result = {"made": make_angles(arguments.workdir, arguments.workers)}
        else:
            result = read(arguments.angles)
        result.pop("provenance", None)
        result.update(study=PLAN, action=action)
        return result

    return study_command(
        argv,
        description=__doc__.splitlines()[0],
        run=run,
        report=_report,
        add_options=add_options,
        provenance_parameters=lambda result, arguments: {
            "study": PLAN,
            "action": arguments.action,
            "angles": bool(arguments.angles),
            "values": list(VALUES),
            "seeds": [SEEDS[0], SEEDS[-1]],
            "threshold": PAIRS_THRESHOLD,
        },
    )


if __name__ == "__main__":
    raise SystemExit(main())
