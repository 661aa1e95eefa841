"""Regenerate the paper's figures with one command and write ``summary.json`` of the numbers shown.

``python -m mcepm.paper_figs.make --preset quick|paper --out DIR [--cache DIR] [--only fig3 ...]
[--workers 2]`` first simulates every missing run the selected figures need (all of them together,
on ``--workers`` Dask worker processes via :func:`mcepm.sweep.run_sweep`, content-hashed cache,
see :mod:`mcepm.paper_figs.data`), then runs each figure script and writes ``DIR/summary.json``
atomically::

    {"provenance": {...}, "preset": ..., "paper": {the paper's values},
     "key_numbers": {flat: sigma_y, eps_y, peak strain, residual, phi_r, c_r, theta_MC, ...},
     "figures": {"fig3": {"files": [...], "numbers": {...}}, ...}}

With ``--only``, the entries of the other figures are kept from an existing ``summary.json`` of the
same preset (so partial re-plots do not drop numbers). ``tiny`` is a test-size preset.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from mcepm.common import atomic_output_path, check_folder, provenance
from mcepm.common.cache import DEFAULT_CACHE
from mcepm.paper_figs import (
    data,
    fig1_far_fields,
    fig2_mohr_coulomb,
    fig3_stress_strain,
    fig4_structure_maps,
    fig5_theta_sh,
    fig6_envelope,
    fig7_two_time,
    fig8_angles_vs_friction,
    fig9_biaxial,
)
from mcepm.theory import theta_max, theta_sh

#: Figure key -> module with
#: ``produce(out_dir, *, preset, cache, workers, memo) -> {"files", "numbers"}`` (``memo``: the
#: invocation's :class:`~mcepm.paper_figs.data.AnalysisMemo`).
FIGURES = {
    "fig1": fig1_far_fields,
    "fig2": fig2_mohr_coulomb,
    "fig3": fig3_stress_strain,
    "fig4": fig4_structure_maps,
    "fig5": fig5_theta_sh,
    "fig6": fig6_envelope,
    "fig7": fig7_two_time,
    "fig8": fig8_angles_vs_friction,
    "fig9": fig9_biaxial,
}
#: Made when no ``--only`` is given: the paper's figures, Fig. 8 and Fig. 9 (the biaxial test,
#: beyond the paper; its runs are the biaxial runs of ``mcepm validate``).
DEFAULT_FIGURES = ("fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8", "fig9")
SUMMARY = "summary.json"


def key_numbers(figures: dict, phi_deg: float = 65.0) -> dict:
    """The flat headline numbers (what the README quotes next to the paper's)."""
    out = {
        "theta_max_theory_deg": round(theta_max(phi_deg), 3),
        "theta_sh_theory_deg": round(theta_sh(phi_deg), 3),
    }
    fig3 = figures.get("fig3", {}).get("numbers")
    if fig3:
        peaks = fig3["peak_stress_over_c"]
        out.update(
            {
                "sigma_y_over_c": fig3["sigma_y_over_c"],
                "eps_y": fig3["eps_y"],
                "peak_stress_over_c_min": min(peaks),
                "peak_stress_over_c_max": max(peaks),
                "peak_strain_over_eps_y_mean": round(
                    sum(fig3["peak_strain_over_eps_y"]) / len(peaks), 4
                ),
                "residual_stress_over_c_p8_mean": round(
                    sum(fig3["residual_stress_over_c"]) / len(peaks), 4
                ),
            }
        )
    fig6 = figures.get("fig6", {}).get("numbers")
    if fig6:
        out.update(
            {
                "phi_r_deg": fig6["phi_r_deg"],
                "c_r_over_c": fig6["c_r_over_c"],
                "theta_mc_deg": fig6["theta_mc_deg"],
                "peak_fit_phi_deg": fig6["peak_fit_phi_deg"],
                "sigma_r_over_c_by_p": {
                    p: v["sigma_r_over_c_mean"] for p, v in fig6["pressures"].items()
                },
                "sigma_y_over_c_by_p": {
                    p: v["sigma_y_over_c"] for p, v in fig6["pressures"].items()
                },
            }
        )
    fig4 = figures.get("fig4", {}).get("numbers")
    if fig4:
        out["theta_sh_beta0_by_strain_deg"] = fig4["theta_sh_beta0_deg"]
    fig5 = figures.get("fig5", {}).get("numbers")
    if fig5:
        late = fig5["theta_sh_late"]
        out.update(
            {
                "theta_sh_late_deg": late["estimate_deg"],
                "theta_sh_late_ci90_deg": late["ci90_deg"],
                "theta_sh_by_strain_deg": {
                    c: w["estimate_deg"] for c, w in fig5["theta_sh_by_window"].items()
                },
            }
        )
    fig7 = figures.get("fig7", {}).get("numbers")
    if fig7:
        estimators = fig7["estimators"]
        for suffix, label in (
            ("", "far_field"),
            ("_far_gauss", "far_field_gauss"),
            ("_paper_estimator", "paper_estimator"),
            ("_first_generation", "first_generation"),
        ):
            row = estimators.get(f"theta_max_{fig7['case']}{suffix}")
            if row is not None:
                out[f"theta_max_{label}_deg"] = (
                    None if row["estimate_deg"] is None else round(row["estimate_deg"], 3)
                )
                if suffix == "":
                    out["theta_max_far_field_ci90_deg"] = [
                        None if v is None else round(v, 3) for v in row["ci90_deg"]
                    ]
    fig8 = figures.get("fig8", {}).get("numbers")
    if fig8:
        out["angles_vs_phi_deg"] = {
            name: {"theory": p["theory_deg"], "measured": p["measured_deg"], "ci90": p["ci90_deg"]}
            for name, p in fig8["points"].items()
        }
    return out


def write_summary(path: Path, preset: str, figures: dict, settings: dict) -> Path:
    """Write the summary atomically (see the module docstring)."""
    summary = {
        "provenance": provenance(settings),
        "preset": preset,
        "paper": data.PAPER_VALUES,
        "key_numbers": key_numbers(figures),
        "figures": figures,
    }
    with atomic_output_path(path) as temporary:
        temporary.write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n")
    return path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``make`` (shared with the ``mcepm figures`` command)."""
    parser.add_argument(
        "--preset",
        choices=data.PRESETS,
        default="quick",
        help="sample set: quick (minutes), paper (hours), tiny (tests)",
    )
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output folder")
    parser.add_argument(
        "--cache",
        type=Path,
        default=None,
        help=f"run cache folder (default $MCEPM_CACHE or {DEFAULT_CACHE})",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        choices=sorted(FIGURES),
        default=None,
        help="make only these figures (default: fig1-fig8; fig9, the biaxial "
        "test, only when named)",
    )
    parser.add_argument("--workers", type=int, default=2, help="simulation processes (>= 1)")


def main(argv: list[str] | None = None) -> dict:
    """Command line (see the module docstring); returns the summary's ``figures`` entries."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(parser)
    return make(parser.parse_args(argv))


def make(arguments: argparse.Namespace) -> dict:
    """Make the selected figures and the summary for parsed :func:`add_arguments` options."""
    if arguments.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {arguments.workers}")
    selected = arguments.only or list(DEFAULT_FIGURES)
    out = check_folder(arguments.out, name="--out")  # before any run
    cache = check_folder(data.cache_dir(arguments.cache), name="--cache")
    started = time.perf_counter()
    data.ensure_runs(
        data.required_runs(arguments.preset, selected), cache, workers=arguments.workers
    )
    figures = {}
    summary_path = out / SUMMARY
    if arguments.only and summary_path.exists():
        try:
            previous = json.loads(summary_path.read_text())
        except (OSError, ValueError):
            previous = {}
        if previous.get("preset") == arguments.preset:
            figures.update(previous.get("figures", {}))
    memo = data.AnalysisMemo()  # analyses shared by the figures of this invocation only
    for key in selected:
        began = time.perf_counter()
        figures[key] = FIGURES[key].produce(
            out, preset=arguments.preset, cache=cache, workers=arguments.workers, memo=memo
        )
        print(
            f"[mcepm figures] {key}: {', '.join(Path(f).name for f in figures[key]['files'])} "
            f"({time.perf_counter() - began:.1f} s)",
            file=sys.stderr,
            flush=True,
        )
    figures = {key: figures[key] for key in FIGURES if key in figures}
    write_summary(
        summary_path,
        arguments.preset,
        figures,
        {"preset": arguments.preset, "figures": selected, "cache": str(cache)},
    )
    print(
        f"[mcepm figures] wrote {summary_path} ({time.perf_counter() - started:.0f} s in all)",
        file=sys.stderr,
        flush=True,
    )
    return figures


if __name__ == "__main__":
    main()
