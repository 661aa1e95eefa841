"""Paper Fig. 4: density correlation S(r) at eps/eps_y = 1.4, 2.5, 3.7 (p = 8 c_bar, phi = 65 deg)
with the theory's theta_sh (solid) and theta_max (dash-dotted) lines.

Each panel is the realisation average (:func:`mcepm.validation.observables.average_structure_map`)
of the connected one-time correlation ``S(r)`` of the event starts in the window
``[eps_c - 0.1, eps_c + 0.1) eps_y`` (the validation suite's window width; ``eps_y`` is each run's
own measured ``sigma_peak / 2 mu``, the convention of :mod:`mcepm.validation.observables`), over
the full lag range ``|x|, |y| <= L/2`` ("the scale of each density map is L"). The samples are the
``p = 8`` samples of Fig. 6 at loading angle ``beta = 0``, so the box frame is the loading frame:
x is the extension axis and angles are measured from it. Colours: ``S(r) / S(0)`` on a symmetric
scale clipped at the 99.5th percentile of ``|S|`` beyond ``3 h`` (the zero lag is the variance);
red positive. The lines through the origin are at ``theta`` and ``180 - theta``.

In a periodic box at ``beta = 0`` a system-spanning band can only run along a lattice direction
``atan(k/m)`` of the box (45, 56.3, 59.0, 63.4 deg, ...), so the band angle of these maps is
quantised; Fig. 5 measures ``theta_sh`` averaged over loading angles.

Run
``python -m mcepm.paper_figs.fig4_structure_maps --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import (
    COLUMN_WIDTH_IN,
    angle_lines,
    lag_map,
    new_canvas,
    panel_label,
    save_figure,
    styled,
)
from mcepm.theory import theta_max, theta_sh
from mcepm.validation.observables.theta_sh import average_structure_map, theta_sh_versus_strain

NAME = "fig4_structure_maps"
MAP_STRAINS = (1.4, 2.5, 3.7)  # eps/eps_y of panels (a-c)
COLOUR_R_MIN_H = 3.0  # colour limits from the lags r >= 3 h (the S(theta) annulus starts there)
COLOUR_PERCENTILE = 99.5


def reduce_runs(analyses: list) -> dict:
    """The average S maps of the panels, their event counts and the beta = 0 two-peak angles."""
    missing = [c for c in MAP_STRAINS if c not in data.ANALYSIS.s_centres_frac]
    if missing:
        raise ValueError(f"the analysis has no S window at {missing} eps_y")
    betas = sorted({a.beta_deg for a in analyses})
    first = analyses[0]
    h = first.geometry.h
    panels = []
    for centre in MAP_STRAINS:
        holding = [a for a in analyses if centre in a.s_maps]
        entry = {
            "strain_over_eps_y": centre,
            "n_runs": len(holding),
            "n_events": int(sum(a.s_counts.get(centre, 0) for a in analyses)),
        }
        if holding:
            m = average_structure_map(analyses, centre)
            zero = float(m.values[m.y.size // 2, m.x.size // 2])
            values = m.values / zero if zero > 0 else m.values
            entry.update(
                map=m,
                values=values,
                s0=zero,
                limit=reduce.symmetric_limit(
                    values, m.x, m.y, COLOUR_R_MIN_H * h, COLOUR_PERCENTILE
                ),
            )
        panels.append(entry)
    versus = theta_sh_versus_strain(analyses, settings=data.ANALYSIS)
    phi = first.case["phi_deg"]
    dilatancy = first.case["dilatancy"]
    return {
        "analyses": analyses,
        "panels": panels,
        "betas": betas,
        "h": h,
        "box": first.geometry.box,
        "phi_deg": phi,
        "dilatancy": dilatancy,
        "case": first.case,
        "theta_sh_theory": theta_sh(phi, dilatancy),
        "theta_max_theory": theta_max(phi, dilatancy),
        "theta_sh_beta0": {c: versus.get(c) for c in MAP_STRAINS},
        "eps_y": [a.eps_y for a in analyses],
    }


def draw(reduced: dict):
    """Three square maps side by side."""
    lx, ly = reduced["box"]
    reach = max(lx, ly)  # lines run to the panel edges (clipped)
    case = reduced["case"]
    with styled():
        figure = new_canvas(2 * COLUMN_WIDTH_IN, 0.78 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(1, 3, wspace=0.06, left=0.01, right=0.99, bottom=0.13, top=0.86)
        handles, labels = [], []
        for index, (letter, panel) in enumerate(zip("abc", reduced["panels"], strict=True)):
            axis = figure.add_subplot(grid[index])
            axis.set_xlim(-0.5 * lx, 0.5 * lx)
            axis.set_ylim(-0.5 * ly, 0.5 * ly)
            axis.set_aspect("equal")
            axis.set_xticks([])
            axis.set_yticks([])
            label = rf"({letter}) $\epsilon/\epsilon_y = {panel['strain_over_eps_y']:g}$"
            if "map" not in panel:
                axis.text(
                    0.5,
                    0.5,
                    "not reached",
                    transform=axis.transAxes,
                    ha="center",
                    va="center",
                    fontsize=7,
                    color="0.4",
                )
                panel_label(axis, label)
                continue
            m = panel["map"]
            lag_map(axis, panel["values"], m.x, m.y, panel["limit"])
            angle_lines(
                axis,
                reduced["theta_sh_theory"],
                reach,
                ls="-",
                lw=0.7,
                label=rf"$\theta_{{\rm sh}} = {reduced['theta_sh_theory']:.1f}^\circ$ (theory)",
            )
            angle_lines(
                axis,
                reduced["theta_max_theory"],
                reach,
                ls="-.",
                lw=0.7,
                label=rf"$\theta_{{\rm max}} = {reduced['theta_max_theory']:.1f}^\circ$ (theory)",
            )
            panel_label(axis, label)
            axis.text(
                0.98,
                0.02,
                rf"colour $\pm{panel['limit']:.2g}\,S(0)$"
                f"\n{panel['n_runs']} runs, {panel['n_events']} events",
                transform=axis.transAxes,
                ha="right",
                va="bottom",
                fontsize=5.5,
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0, "pad": 0.8},
            )
            if not handles:
                handles, labels = axis.get_legend_handles_labels()
        figure.legend(
            handles,
            labels,
            loc="lower center",
            ncol=2,
            frameon=False,
            fontsize=6.5,
            bbox_to_anchor=(0.5, 0.0),
        )
        figure.suptitle(
            rf"$S(\vec r)$, $p = {case['pressure']:g}\,\bar c$, "
            rf"$\phi = {reduced['phi_deg']:g}^\circ$, n = {case['n']}, "
            rf"$\beta = 0$ (x = extension axis), full $L \times L$ lag range",
            fontsize=7,
            y=0.97,
        )
    return figure


def numbers(reduced: dict) -> dict:
    """The key numbers shown (angles in degrees, loading frame)."""
    eps_y = np.asarray(reduced["eps_y"])
    return {
        "mesh_n": reduced["case"]["n"],
        "n_samples": len(reduced["analyses"]),
        "betas_deg": reduced["betas"],
        "phi_deg": reduced["phi_deg"],
        "window_width_over_eps_y": data.ANALYSIS.s_width_frac,
        "per_run_eps_y_range": [round(float(eps_y.min()), 4), round(float(eps_y.max()), 4)],
        "maps": {
            f"{p['strain_over_eps_y']:g}": {
                "n_runs": p["n_runs"],
                "n_events": p["n_events"],
                "colour_limit_over_s0": round(p["limit"], 4) if "limit" in p else None,
            }
            for p in reduced["panels"]
        },
        "theta_sh_beta0_deg": {
            f"{c:g}": None if v is None else round(v, 3)
            for c, v in reduced["theta_sh_beta0"].items()
        },
        "theta_sh_beta0_note": "two-Gaussian fit of these beta = 0 maps alone (box-quantised "
        "band directions); the beta-averaged value is Fig. 5's",
        "theta_sh_theory_deg": round(reduced["theta_sh_theory"], 3),
        "theta_max_theory_deg": round(reduced["theta_max_theory"], 3),
    }


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    analyses = data.fig4_analyses(preset, cache, workers=workers, memo=memo)
    reduced = reduce_runs(analyses)
    files = save_figure(
        draw(reduced),
        out_dir,
        NAME,
        {
            "preset": preset,
            "map_strains_over_eps_y": MAP_STRAINS,
            "run_labels": [a.label for a in analyses],
            "settings": {
                "s_width_frac": data.ANALYSIS.s_width_frac,
                "cells_per_h": data.ANALYSIS.cells_per_h,
            },
        },
    )
    return {"files": [str(f) for f in files], "numbers": numbers(reduced)}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig4_structure_maps.{pdf,png}`` in ``--out``; returns the written
    paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
