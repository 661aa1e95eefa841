"""The study ``validation/studies/theta_sh_estimator_bias.md``: the theta_sh estimator on synthetic
bands in the biaxial window of real runs.

``python -m mcepm.validation.theta_sh_bias [--ledger DIR] [--table JSON] [--backend NAME]
[--mesh-seed S] [--json OUT]`` rebuilds the mesh and window of the ledger's run of seed ``S``
(default 300; only runs of backend ``NAME`` are read when given: :func:`mcepm.sim.model.build_mesh`,
:func:`~mcepm.validation.observables.biaxial_analysis.sample_window`), computes the noise-free bias
grid ``b(w, theta0)``, the fitted peak width of the real runs' pooled profile, the matched width and
bias, the Poisson check and the plan's reading, prints them and writes them with provenance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.validation.observables.band_bias import (
    band_activity,
    band_points,
    mean_width_deg,
    pooled_fit,
    synthetic_run,
)
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.run_analysis import AnalysisSettings

STUDY = Path(__file__).resolve().parent / "studies"
#: The plan's fixed choices (theta_sh_estimator_bias.md).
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


def interpolate_match(widths: Sequence[float], sigmas: Sequence[float], biases, target: float):
    """``(w*, b*, inside)``: the width at which the synthetic mean peak width ``sigmas(w)`` equals
    ``target`` and the bias there, linear in ``w`` between grid points (the first bracketing pair);
    outside the grid's range the nearest end (``inside`` False)."""
    w = np.asarray(widths, dtype=float)
    s = np.asarray(sigmas, dtype=float)
    b = np.asarray(biases, dtype=float)
    if not (w.shape == s.shape == b.shape and w.size >= 2 and np.all(np.diff(w) > 0)):
        raise ValueError("widths must increase and match sigmas and biases in length (>= 2)")
    for k in range(w.size - 1):
        lo, hi = sorted((s[k], s[k + 1]))
        if lo <= target <= hi and s[k + 1] != s[k]:
            t = (target - s[k]) / (s[k + 1] - s[k])
            return float(w[k] + t * (w[k + 1] - w[k])), float(b[k] + t * (b[k + 1] - b[k])), True
    end = 0 if abs(target - s[0]) <= abs(target - s[-1]) else -1
    return float(w[end]), float(b[end]), False


def reading(b_star: float, estimate: float, ci: Sequence[float], theory: float) -> str:
    """The plan's reading of the matched bias ``b_star`` for the row's ``estimate`` and ``ci``."""
    if abs(b_star) < NEGLIGIBLE_DEG:
        return "negligible"
    low, high = ci[0] - b_star, ci[1] - b_star
    explains = low <= theory <= high
    return "resolved: the estimator explains the gap" if explains else "resolved: part of the gap"


def entry_backend(entry) -> str:
    """The response backend of a ledger entry's run (``"exact"`` unless its parameters say)."""
    return str(entry.parameters.get("dynamics", {}).get("response_backend", "exact"))


def _real_width(
    ledger: Path, settings: AnalysisSettings, backend: str | None
) -> tuple[float, float, list]:
    from mcepm.validation.ledger import RunLedger
    from mcepm.validation.observables.peak_fit import fit_two_peaks
    from mcepm.validation.observables.theta_sh import structure_profile

    # Any: LedgerEntry borrows RunAnalysis's beta_deg property, which mypy does not match to
    # StructureRun's
    entries: list[Any] = [
        e
        for e in RunLedger(ledger, settings).entries()
        if backend is None or entry_backend(e) == backend
    ]
    if not entries:
        raise ValueError(
            f"ledger {ledger}: no entry for these analysis settings"
            + ("" if backend is None else f" and backend {backend!r}")
        )
    centres = [c for c in settings.s_centres_frac if c >= settings.late_min_frac]
    theta, profile, _ = structure_profile(entries, centres, settings=settings.for_window())
    fit = fit_two_peaks(theta, profile)
    return mean_width_deg(fit), fit.theta_sh_deg, entries


def run_study(
    ledger: Path,
    table: Path,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    backend: str | None = None,
    mesh_seed: int = MESH_SEED,
) -> dict:
    """Everything the plan computes, as a JSON-ready dict (see the module docstring): the real
    runs are the ledger's entries (of ``backend`` only, when given), the mesh that of the entry
    of seed ``mesh_seed``."""
    from mcepm.sim.model import build_mesh
    from mcepm.sim.parameters import RunParameters
    from mcepm.theory import theta_sh
    from mcepm.validation.finite_size import read_suite_rows
    from mcepm.validation.observables.biaxial_analysis import sample_window

    sigma_real, theta_real, entries = _real_width(ledger, settings, backend)
    entry = next((e for e in entries if int(e.parameters.get("seed", -1)) == mesh_seed), None)
    if entry is None:
        raise ValueError(f"ledger {ledger}: no run of seed {mesh_seed}")
    parameters = RunParameters.from_dict(entry.parameters)
    mesh = build_mesh(parameters)
    centroids, areas = mesh.centroids(), mesh.areas()
    window = sample_window(centroids, (mesh.lx, mesh.ly), parameters.mesh.n, settings)
    h = window.h
    points = band_points(window, N_RUNS)

    def pool(theta0, width, **draw):
        runs = [
            synthetic_run(
                window,
                centroids,
                areas,
                band_activity(
                    centroids,
                    areas,
                    window.inside,
                    theta0,
                    width,
                    point,
                    fraction=draw.get("fraction", 1.0),
                ),
                settings,
                n_windows=draw.get("n_windows", 1),
                events=draw.get("events"),
                rng=draw.get("rng"),
            )
            for point in points
        ]
        return pooled_fit(runs, settings)

    grid = []
    for theta0 in THETAS_DEG:
        for width_h in WIDTHS_H:
            cell: dict[str, Any] = {"theta0_deg": theta0, "width_h": width_h}
            try:
                fit = pool(theta0, width_h * h)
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
    at_theory = [
        g for g in grid if g["theta0_deg"] == THETAS_DEG[0] and g["estimate_deg"] is not None
    ]
    w_star, b_star, inside = interpolate_match(
        [g["width_h"] for g in at_theory],
        [g["peak_width_deg"] for g in at_theory],
        [g["bias_deg"] for g in at_theory],
        sigma_real,
    )
    nearest = min((g["width_h"] for g in at_theory), key=lambda w: abs(w - w_star))
    noise_free = next(g for g in at_theory if g["width_h"] == nearest)
    rng = np.random.default_rng(POISSON_SEED)
    poisson = []
    for _ in range(POISSON_POOLS):
        fit = pool(
            THETAS_DEG[0],
            nearest * h,
            fraction=POISSON_FRACTION,
            n_windows=N_WINDOWS,
            events=POISSON_EVENTS,
            rng=rng,
        )
        poisson.append(fit.theta_sh_deg)
    p_mean = float(np.mean(poisson))
    p_se = float(np.std(poisson, ddof=1) / math.sqrt(len(poisson)))
    p_agrees = abs(p_mean - noise_free["estimate_deg"]) <= NEGLIGIBLE_DEG + 2.0 * p_se
    row = read_suite_rows([table], "theta_sh_biaxial_phi65", size_key="biaxial_n")[0]
    theory = float(theta_sh(65.0))
    return {
        "study": "validation/studies/theta_sh_estimator_bias.md",
        "window": {"bounds": list(window.bounds), "h": h, "raster": list(window.shape)},
        "annulus": [settings.s_r_min_h * h, settings.window_r_max_frac * min(window.size)],
        "grid": grid,
        "real": {
            "ledger": str(ledger),
            "backend": backend,
            "mesh_seed": mesh_seed,
            "n": int(parameters.mesh.n),
            "n_runs": len(entries),
            "theta_sh_deg": theta_real,
            "peak_width_deg": sigma_real,
        },
        "match": {"width_h": w_star, "bias_deg": b_star, "inside_grid": inside},
        "poisson": {
            "width_h": nearest,
            "estimates_deg": poisson,
            "mean_deg": p_mean,
            "se_deg": p_se,
            "noise_free_deg": noise_free["estimate_deg"],
            "agrees": bool(p_agrees),
        },
        "row": {"estimate": row["estimate"], "ci": list(row["ci"]), "table": str(table)},
        "theory_deg": theory,
        "corrected": {
            "estimate": row["estimate"] - b_star,
            "ci": [row["ci"][0] - b_star, row["ci"][1] - b_star],
        },
        "reading": reading(b_star, row["estimate"], row["ci"], theory),
    }


def main(argv=None) -> int:
    import argparse
    import json

    from mcepm.common import atomic_output_path, provenance

    parser = argparse.ArgumentParser(description="theta_sh estimator bias on the biaxial window")
    parser.add_argument(
        "--ledger", type=Path, default=STUDY / "biaxial_theta_sh" / "ledger_n80_exact"
    )
    parser.add_argument(
        "--table", type=Path, default=STUDY / "biaxial_theta_sh" / "biaxial_theta_sh_n80.json"
    )
    parser.add_argument(
        "--backend", default=None, help="only the ledger's runs of this response backend"
    )
    parser.add_argument("--mesh-seed", type=int, default=MESH_SEED, help="seed of the mesh's run")
    parser.add_argument("--json", type=Path, default=None, help="write the result here")
    arguments = parser.parse_args(argv)
    for name in ("ledger", "table"):
        if not getattr(arguments, name).exists():
            parser.error(f"--{name}: {getattr(arguments, name)} does not exist")
    try:
        result = run_study(
            arguments.ledger,
            arguments.table,
            backend=arguments.backend,
            mesh_seed=arguments.mesh_seed,
        )
    except ValueError as error:
        parser.error(str(error))
    result["provenance"] = provenance({"study": result["study"]}, seed=POISSON_SEED)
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
    if arguments.json is not None:
        arguments.json.parent.mkdir(parents=True, exist_ok=True)
        with atomic_output_path(arguments.json) as temporary:
            temporary.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
