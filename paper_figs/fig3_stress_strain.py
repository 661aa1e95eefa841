"""Paper Fig. 3: (a) stress-strain curves of three samples at p = 8 c_bar, phi = 65 deg; (b-e) maps
of active sites at eps/eps_y = 1.25, 1.6, 2.5, 3.7.

(a) ``sigma/c_bar`` (macroscopic ``(s_xx - s_yy)/2`` in the loading frame) against ``eps/eps_y``
for each sample (thin line: the full quasi-static curve; symbols, one kind per sample, on a regular
strain grid). ``eps_y = sigma_y/(2 mu)`` with ``sigma_y`` the *measured* mean peak stress of the
samples shown (the paper's definition), not the nominal local estimate used to set run lengths.
(b-e) Solid dots at the centroids of the elements of sample 1 (seed 0) that started an event within
``eps = eps_map +- WINDOW_HALF_WIDTH eps_y`` (quasi-static protocol: an avalanche happens at one
strain, so the active sites "at" a strain are those of the avalanches in a narrow window; tension
events included); each map is the full periodic box ``L x L``, x the extension axis.

Run
``python -m mcepm.paper_figs.fig3_stress_strain --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, panel_label, save_figure, styled
from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.validation.observables.stress_strain import mean_curve, stress_strain_summary

NAME = "fig3_stress_strain"
MAP_STRAINS = (1.25, 1.6, 2.5, 3.7)  # eps/eps_y of panels (b-e)
WINDOW_HALF_WIDTH = 0.02  # in units of eps_y
MARKERS = ("o", "s", "^", "D", "v")
GRID_POINTS = 40


def reduce_runs(runs) -> dict:
    """Curves, peaks, eps_y and the active-site maps of the Fig. 3 samples."""
    material = runs[0].parameters.material
    moduli = ElasticModuli(mu=material.mu, K=material.K)
    scale = runs[0].parameters.material.cohesion_mean
    summaries = [stress_strain_summary(r) for r in runs]
    peaks = [(s.sigma_peak, s.strain_peak) for s in summaries]
    sigma_y, eps_y = reduce.measured_yield([p for p, _ in peaks], moduli)
    maps = []
    first = runs[0]
    box = (float(first.mesh["lx"]), float(first.mesh["ly"]))
    reached = first.records["strain"][-1] / eps_y
    for target in MAP_STRAINS:
        elements = reduce.active_sites(first, target * eps_y, WINDOW_HALF_WIDTH * eps_y)
        maps.append(
            {"strain_over_eps_y": target, "reached": bool(target <= reached), "elements": elements}
        )
    return {
        "runs": runs,
        "summaries": summaries,
        "peaks": peaks,
        "sigma_y": sigma_y,
        "eps_y": eps_y,
        "scale": scale,
        "maps": maps,
        "centroids": np.mod(first.mesh["centroids"], box),
        "box": box,
        "n_elements": first.mesh["centroids"].shape[0],
    }


def draw(reduced: dict):
    """The figure: (a) on the left, the four maps in a 2x2 block on the right."""
    eps_y, scale = reduced["eps_y"], reduced["scale"]
    with styled():
        figure = new_canvas(2 * COLUMN_WIDTH_IN, 0.95 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(
            2,
            4,
            width_ratios=(1.0, 1.0, 0.9, 0.9),
            wspace=0.08,
            hspace=0.08,
            left=0.07,
            right=0.99,
            bottom=0.14,
            top=0.97,
        )
        curves = figure.add_subplot(grid[:, :2])
        for index, run in enumerate(reduced["runs"]):
            strain, sigma = run.records["strain"], run.records["sigma"]
            (line,) = curves.plot(strain / eps_y, sigma / scale, lw=0.4, alpha=0.6)
            marks = np.linspace(0.0, strain[-1], GRID_POINTS)
            curves.plot(
                marks / eps_y,
                mean_curve([run], marks)[0] / scale,
                MARKERS[index % len(MARKERS)],
                ms=3,
                mfc="none",
                mew=0.7,
                color=line.get_color(),
                label=f"sample {index + 1} (peak {reduced['peaks'][index][0] / scale:.2f})",
            )
        for letter, item in zip("bcde", reduced["maps"], strict=True):
            curves.axvline(item["strain_over_eps_y"], color="0.6", lw=0.5, ls=":")
            curves.text(
                item["strain_over_eps_y"],
                0.03,
                f"({letter})",
                transform=curves.get_xaxis_transform(),
                ha="center",
                fontsize=6,
                color="0.4",
                bbox={"facecolor": "white", "lw": 0, "pad": 0.5},
            )
        curves.axhline(reduced["sigma_y"] / scale, color="0.3", lw=0.6, ls="--")
        curves.text(
            0.98,
            reduced["sigma_y"] / scale,
            rf"$\sigma_y = {reduced['sigma_y'] / scale:.2f}\,\bar c$",
            transform=curves.get_yaxis_transform(),
            ha="right",
            va="bottom",
            fontsize=6,
            color="0.3",
        )
        curves.set_xlim(0.0, None)
        curves.set_ylim(0.0, None)
        curves.set_xlabel(
            r"$\epsilon/\epsilon_y$  ($\epsilon_y = \sigma_y/2\mu$, $\sigma_y$ = mean peak)"
        )
        curves.set_ylabel(r"$\sigma/\bar c$")
        curves.legend(loc="lower right", fontsize=6, frameon=False, bbox_to_anchor=(1.0, 0.08))
        p0 = reduced["runs"][0].parameters.loading.pressure / scale
        phi = reduced["runs"][0].parameters.material.phi_deg
        curves.set_title(
            rf"$p = {p0:g}\,\bar c$, $\phi = {phi:g}^\circ$, "
            f"n = {reduced['runs'][0].parameters.mesh.n}; maps (b-e): sample 1, "
            rf"$\pm{WINDOW_HALF_WIDTH:g}\,\epsilon_y$",
            fontsize=7,
            loc="right",
        )
        panel_label(curves, "(a)")
        lx, ly = reduced["box"]
        centroids = reduced["centroids"]
        for letter, item, cell in zip(
            "bcde", reduced["maps"], ((0, 2), (0, 3), (1, 2), (1, 3)), strict=True
        ):
            axis = figure.add_subplot(grid[cell])
            chosen = centroids[item["elements"]]
            axis.plot(chosen[:, 0], chosen[:, 1], "o", color="black", ms=1.2, mew=0)
            axis.set_xlim(0.0, lx)
            axis.set_ylim(0.0, ly)
            axis.set_aspect("equal")
            axis.set_xticks([])
            axis.set_yticks([])
            panel_label(axis, rf"({letter}) $\epsilon/\epsilon_y = {item['strain_over_eps_y']:g}$")
            if not item["reached"]:
                axis.text(
                    0.5,
                    0.5,
                    "not reached",
                    transform=axis.transAxes,
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="0.4",
                )
    return figure


def numbers(reduced: dict) -> dict:
    """The key numbers shown (units of c_bar; strains in eps_y)."""
    scale, eps_y = reduced["scale"], reduced["eps_y"]
    runs = reduced["runs"]
    finals = [s.sigma_r / scale for s in reduced["summaries"]]
    return {
        "n_samples": len(runs),
        "mesh_n": runs[0].parameters.mesh.n,
        "pressure_over_c": runs[0].parameters.loading.pressure / scale,
        "phi_deg": runs[0].parameters.material.phi_deg,
        "peak_stress_over_c": [round(p / scale, 4) for p, _ in reduced["peaks"]],
        "peak_strain_over_eps_y": [round(e / eps_y, 4) for _, e in reduced["peaks"]],
        "sigma_y_over_c": round(reduced["sigma_y"] / scale, 4),
        "eps_y": round(eps_y, 4),
        "strain_max_over_eps_y": round(runs[0].records["strain"][-1] / eps_y, 4),
        "residual_stress_over_c": [round(v, 4) for v in finals],
        "residual_range_over_eps_y": [
            round(v / eps_y, 4) for v in reduced["summaries"][0].residual_range
        ],
        "map_window_half_width_over_eps_y": WINDOW_HALF_WIDTH,
        "active_sites": {
            f"{m['strain_over_eps_y']:g}": int(m["elements"].size) for m in reduced["maps"]
        },
        "n_elements": int(reduced["n_elements"]),
    }


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    reduced = reduce_runs(data.fig3_runs(preset, cache, workers=workers))
    summary = numbers(reduced)
    files = save_figure(
        draw(reduced),
        out_dir,
        NAME,
        {
            "preset": preset,
            **data.run_provenance(reduced["runs"]),
            "map_strains_over_eps_y": MAP_STRAINS,
            "window_half_width": WINDOW_HALF_WIDTH,
            "eps_y": reduced["eps_y"],
        },
    )
    return {"files": [str(f) for f in files], "numbers": summary}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig3_stress_strain.{pdf,png}`` in ``--out``; returns the written
    paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
