"""The study ``studies/theta_sh_estimator_bias/plan.md``: the theta_sh estimator on synthetic
bands in the biaxial window of real runs.

``python -m studies.theta_sh_estimator_bias.run [--ledger DIR] [--table JSON] [--backend NAME]
[--mesh-seed S] [--json OUT]`` rebuilds the mesh and window of the ledger's run of seed ``S``
(default 300; only runs of backend ``NAME`` are read when given: :func:`mcepm.sim.model.build_mesh`,
:func:`~mcepm.validation.observables.biaxial_analysis.sample_window`), computes the noise-free bias
grid ``b(w, theta0)``, the fitted peak width of the real runs' pooled profile, the matched width and
bias, the Poisson check and the plan's reading, prints them and writes them with provenance.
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
from studies.shared.runner import (
    CASE,
    ROW,
    STUDY,
    add_ledger_options,
    entry_backend,
    entry_window,
    interpolate_match,
    mean_interval,
    row_entries,
    shown_path,
    study_command,
)

#: The plan's fixed choices (theta_sh_estimator_bias/plan.md).
THETAS_DEG = (58.47, 60.0)
WIDTHS_H = (0.5, 1.0, 2.0, 3.0, 4.0, 6.0)
N_RUNS = 8
N_WINDOWS = 3
POISSON_POOLS = 20
POISSON_EVENTS = 50_000
POISSON_FRACTION = 0.3
POISSON_SEED = 20261222
NEGLIGIBLE_DEG = 0.3
MESH_SEED = 300


def reading(b_star: float, ci: Sequence[float], theory: float) -> str:
    """The plan's reading of the matched bias ``b_star`` for the row's interval ``ci``."""
    if abs(b_star) < NEGLIGIBLE_DEG:
        return "negligible"
    explains = ci[0] - b_star <= theory <= ci[1] - b_star
    return "resolved: the estimator explains the gap" if explains else "resolved: part of the gap"


def bias_grid(
    window,
    centroids: np.ndarray,
    areas: np.ndarray,
    settings: AnalysisSettings,
    *,
    thetas_deg: Sequence[float] = THETAS_DEG,
    widths_h: Sequence[float] = WIDTHS_H,
    n_runs: int = N_RUNS,
) -> list[dict[str, Any]]:
    """The noise-free grid: for each ``theta0`` and ``w / h`` the pool of ``n_runs`` bands at
    :func:`band_points`, its estimate, bias and mean fitted peak width; a cell whose fit fails is
    recorded with ``fit_failed`` (its reason) and no values."""
    points = band_points(window, n_runs)
    grid: list[dict[str, Any]] = []
    for theta0 in thetas_deg:
        for width_h in widths_h:
            cell: dict[str, Any] = {"theta0_deg": float(theta0), "width_h": float(width_h)}
            runs = [
                synthetic_run(
                    window,
                    areas,
                    band_activity(centroids, areas, window.inside, theta0, width_h * window.h, p),
                    settings,
                )
                for p in points
            ]
            try:
                fit = pooled_fit(runs, settings)
            except FitFailedError as error:  # a failed cell has no bias; the match skips it
                cell.update(estimate_deg=None, bias_deg=None, peak_width_deg=None)
                cell["fit_failed"] = str(error)
            else:
                cell.update(
                    estimate_deg=fit.theta_sh_deg,
                    bias_deg=fit.theta_sh_deg - theta0,
                    peak_width_deg=mean_width_deg(fit),
                )
            grid.append(cell)
    return grid


def run_study(
    ledger: Path,
    table: Path,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    backend: str | None = None,
    mesh_seed: int = MESH_SEED,
) -> dict:
    """Everything the plan computes, as a JSON-ready dict (see the module docstring): the real
    runs are the ledger's entries of the row's case (of ``backend`` only, when given), the mesh
    that of the entry of seed ``mesh_seed``; the table must be of the same size and backend."""
    from mcepm.sim.parameters import RunParameters
    from mcepm.theory import theta_sh
    from mcepm.validation.observables.theta_sh import two_gaussian_fit
    from mcepm.validation.suite.tables import read_suite_rows, table_backend

    entries = row_entries(ledger, settings, backend)
    backend_of_runs = entry_backend(entries[0])
    centres = settings.late_centres
    real_fit = two_gaussian_fit(entries, centres, settings.for_window())
    sigma_real = mean_width_deg(real_fit)
    entry = next((e for e in entries if int(e.parameters.get("seed", -1)) == mesh_seed), None)
    if entry is None:
        raise ValueError(f"ledger {ledger}: no run of the case with seed {mesh_seed}")
    parameters = RunParameters.from_dict(entry.parameters)
    row = read_suite_rows([table], ROW, size_key="biaxial_n")[0]
    if row["n"] != parameters.mesh.n or table_backend(table) != backend_of_runs:
        raise ValueError(
            f"table {table}: size {row['n']} and backend {table_backend(table)!r}, but the "
            f"ledger's runs are N = {parameters.mesh.n} with backend {backend_of_runs!r}"
        )
    window, centroids, areas = entry_window(entry, settings)
    h = window.h
    grid = bias_grid(window, centroids, areas, settings)
    at_theory = [
        g for g in grid if g["theta0_deg"] == THETAS_DEG[0] and g["estimate_deg"] is not None
    ]
    if len(at_theory) < 2:
        failed = [g["width_h"] for g in grid if g["theta0_deg"] == THETAS_DEG[0]]
        raise FitFailedError(f"fewer than 2 grid widths fit at theta0 = {THETAS_DEG[0]}: {failed}")
    peak_widths = [g["peak_width_deg"] for g in at_theory]
    w_star, b_star, inside = interpolate_match(
        [g["width_h"] for g in at_theory],
        peak_widths,
        [g["bias_deg"] for g in at_theory],
        sigma_real,
    )
    nearest = min((g["width_h"] for g in at_theory), key=lambda w: abs(w - w_star))
    noise_free = next(g for g in at_theory if g["width_h"] == nearest)
    rng = np.random.default_rng(POISSON_SEED)
    poisson = []
    activities = [  # one per band position, the same in every pool
        band_activity(
            centroids,
            areas,
            window.inside,
            THETAS_DEG[0],
            nearest * h,
            point,
            fraction=POISSON_FRACTION,
        )
        for point in band_points(window, N_RUNS)
    ]
    for activity in activities * POISSON_POOLS:
        poisson.append(
            synthetic_run(
                window,
                areas,
                activity,
                settings,
                n_windows=N_WINDOWS,
                events=POISSON_EVENTS,
                rng=rng,
            )
        )
    estimates = [
        pooled_fit(poisson[k : k + N_RUNS], settings).theta_sh_deg
        for k in range(0, len(poisson), N_RUNS)
    ]
    spread = mean_interval(estimates)
    p_mean, p_se = spread["mean"], spread["se"]
    p_agrees = abs(p_mean - noise_free["estimate_deg"]) <= NEGLIGIBLE_DEG + 2.0 * p_se
    late_counts = [int(e.s_counts[c]) for e in entries for c in centres if c in e.s_counts]
    theory = float(theta_sh(CASE["phi_deg"], CASE["dilatancy"]))
    return {
        "study": "studies/theta_sh_estimator_bias/plan.md",
        "window": {"bounds": list(window.bounds), "h": h, "raster": list(window.shape)},
        "annulus": [settings.s_r_min_h * h, settings.window_r_max_frac * min(window.size)],
        "grid": grid,
        "peak_width_monotone": bool(np.all(np.diff(peak_widths) > 0)),
        "real": {
            "ledger": shown_path(ledger),
            "backend": backend_of_runs,
            "mesh_seed": mesh_seed,
            "n": int(parameters.mesh.n),
            "n_runs": len(entries),
            "late_windows_per_run": sorted(
                {sum(c in e.s_counts for c in centres) for e in entries}
            ),
            "late_window_events": [min(late_counts), max(late_counts)],
            "theta_sh_deg": real_fit.theta_sh_deg,
            "peak_width_deg": sigma_real,
        },
        "match": {"width_h": w_star, "bias_deg": b_star, "inside_grid": inside},
        "poisson": {
            "width_h": nearest,
            "events_per_window": POISSON_EVENTS,
            "fraction": POISSON_FRACTION,
            "estimates_deg": estimates,
            "mean_deg": p_mean,
            "se_deg": p_se,
            "noise_free_deg": noise_free["estimate_deg"],
            "agrees": bool(p_agrees),
        },
        "row": {"estimate": row["estimate"], "ci": list(row["ci"]), "table": shown_path(table)},
        "theory_deg": theory,
        "corrected": {
            "estimate": row["estimate"] - b_star,
            "ci": [row["ci"][0] - b_star, row["ci"][1] - b_star],
        },
        "reading": reading(b_star, row["ci"], theory),
    }


def main(argv=None) -> int:
    """``python -m studies.theta_sh_estimator_bias.run [--ledger DIR] [--table JSON]
    [--backend B] [--mesh-seed S] [--json OUT]``: the study's reading, printed
    (:func:`~studies.shared.runner.study_command`)."""

    def add_options(parser):
        add_ledger_options(parser, MESH_SEED)
        parser.add_argument(
            "--table", type=Path, default=STUDY / "biaxial_theta_sh" / "biaxial_theta_sh_n80.json"
        )

    def run(arguments):
        for name in ("ledger", "table"):
            if not getattr(arguments, name).exists():
                raise ValueError(f"--{name}: {getattr(arguments, name)} does not exist")
        return run_study(
            arguments.ledger,
            arguments.table,
            backend=arguments.backend,
            mesh_seed=arguments.mesh_seed,
        )

    return study_command(
        argv,
        description="theta_sh estimator bias on the biaxial window",
        run=run,
        report=_report,
        add_options=add_options,
        seed=POISSON_SEED,
    )


def _report(result: dict, arguments) -> None:
    for g in result["grid"]:
        if g["estimate_deg"] is None:
            print(f"theta0 {g['theta0_deg']:6.2f}  w {g['width_h']:3.1f} h  {g['fit_failed']}")
            continue
        print(
            f"theta0 {g['theta0_deg']:6.2f}  w {g['width_h']:3.1f} h  estimate "
            f"{g['estimate_deg']:7.3f}  bias {g['bias_deg']:+6.3f}  peak width "
            f"{g['peak_width_deg']:5.2f}"
        )
    real, match, poisson = result["real"], result["match"], result["poisson"]
    print(f"real: theta_sh {real['theta_sh_deg']:.3f}, peak width {real['peak_width_deg']:.2f} deg")
    print(
        f"match: w* = {match['width_h']:.2f} h, b* = {match['bias_deg']:+.3f} deg"
        f"{'' if match['inside_grid'] else ' (outside the grid: nearest end)'}"
    )
    print(
        f"poisson ({poisson['width_h']:g} h): {poisson['mean_deg']:.3f} +- {poisson['se_deg']:.3f}"
        f" vs noise-free {poisson['noise_free_deg']:.3f}: agrees {poisson['agrees']}"
    )
    corrected = result["corrected"]
    print(
        f"corrected row: {corrected['estimate']:.3f} [{corrected['ci'][0]:.3f}, "
        f"{corrected['ci'][1]:.3f}] vs {result['theory_deg']:.2f}: {result['reading']}"
    )


if __name__ == "__main__":
    raise SystemExit(main())
