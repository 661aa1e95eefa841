"""Paper Fig. 6: (a) stress-strain curves at p = 4, 8, 12, 16 c_bar (phi = 65 deg), symbols at the
points used for the residual strength; (b) residual strength sigma_r vs p with the macroscopic
Mohr-Coulomb fit (slope sin phi_r) and the local envelope (slope sin phi).

(a) Mean curve over the samples of each pressure, ``sigma/c_bar`` against ``eps/eps_y(p)``, where
``eps_y(p) = sigma_y(p)/(2 mu)`` and ``sigma_y(p)`` is the measured mean peak stress of that
pressure's samples (the paper's definition, per pressure). The symbols mark the stress points
averaged into the residual strength: the last quarter of the loading
(:func:`mcepm.validation.observables.stress_strain.stress_strain_summary`, strain-weighted mean).
(b) One small dot per sample ``(p_r, sigma_r)``, the pressure means with their sample standard
deviation, the least-squares line ``sigma_r = p sin(phi_r) + c_r cos(phi_r)`` through all samples
(:func:`mcepm.validation.observables.envelope.fit_envelope`) and, in red, the local envelope
``p sin(phi) + c_bar cos(phi)``. ``theta_MC = 45 + phi_r/2``. The same fit of the peak stresses is
reported in the summary (the paper's footnote: "very similar results" with peaks).

Run ``python -m mcepm.paper_figs.fig6_envelope --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, panel_label, save_figure, styled
from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.material import strength
from mcepm.sim.parameters import MaterialParameters
from mcepm.theory import theta_mc
from mcepm.validation.observables.envelope import fit_envelope
from mcepm.validation.observables.stress_strain import mean_curve, stress_strain_summary

NAME = "fig6_envelope"
MARKERS = ("o", "s", "^", "D", "v", "<", ">")
GRID_POINTS = 400
RESIDUAL_MARKS = 6  # symbols per curve inside the residual window


def reduce_runs(groups: dict) -> dict:
    """Per pressure: mean curve, peaks, residual strengths; the envelope fits of residuals and
    peaks."""
    first = next(iter(groups.values()))[0]
    material = first.parameters.material
    moduli, scale = ElasticModuli(mu=material.mu, K=material.K), material.cohesion_mean
    per_pressure = []
    for pressure, runs in groups.items():
        summaries = [stress_strain_summary(r) for r in runs]
        sigma_y, eps_y = reduce.measured_yield([s.sigma_peak for s in summaries], moduli)
        strain_end = min(r.records["strain"][-1] for r in runs)
        grid = np.linspace(0.0, strain_end, GRID_POINTS)
        curve, spread = mean_curve(runs, grid)
        lo, hi = summaries[0].residual_range
        marks = np.linspace(lo, hi, RESIDUAL_MARKS)
        per_pressure.append(
            {
                "pressure": pressure,
                "n": len(runs),
                "sigma_y": sigma_y,
                "eps_y": eps_y,
                "grid": grid,
                "curve": curve,
                "spread": spread,
                "marks": marks,
                "mark_values": mean_curve(runs, marks)[0],
                "sigma_r": np.array([s.sigma_r for s in summaries]),
                "p_r": np.array([s.p_r for s in summaries]),
                "peaks": np.array([s.sigma_peak for s in summaries]),
                "peak_strain_over_eps_y": np.array([s.strain_peak for s in summaries]) / eps_y,
                "residual_range_over_eps_y": (lo / eps_y, hi / eps_y),
            }
        )
    p_r = np.concatenate([g["p_r"] for g in per_pressure])
    sigma_r = np.concatenate([g["sigma_r"] for g in per_pressure])
    p_0 = np.concatenate([np.full(g["n"], g["pressure"]) for g in per_pressure])
    peaks = np.concatenate([g["peaks"] for g in per_pressure])
    return {
        "groups": per_pressure,
        "scale": scale,
        "phi_deg": first.parameters.material.phi_deg,
        "mesh_n": first.parameters.mesh.n,
        "fit": fit_envelope(p_r / scale, sigma_r / scale),
        "peak_fit": fit_envelope(p_0 / scale, peaks / scale),
    }


def draw(reduced: dict):
    """The figure: (a) curves on the left, (b) the envelope on the right."""
    scale, fit = reduced["scale"], reduced["fit"]
    material = MaterialParameters(phi_deg=reduced["phi_deg"])
    with styled():
        figure = new_canvas(2 * COLUMN_WIDTH_IN, 0.85 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(1, 2, wspace=0.28, left=0.07, right=0.98, bottom=0.16, top=0.93)
        curves, envelope = figure.add_subplot(grid[0]), figure.add_subplot(grid[1])
        colors = []
        for index, group in enumerate(reduced["groups"]):
            marker = MARKERS[index % len(MARKERS)]
            (line,) = curves.plot(
                group["grid"] / group["eps_y"],
                group["curve"] / scale,
                lw=0.8,
                label=rf"$p = {group['pressure'] / scale:g}\,\bar c$",
            )
            colors.append(line.get_color())
            curves.plot(
                group["marks"] / group["eps_y"],
                group["mark_values"] / scale,
                marker,
                ms=3.5,
                color=line.get_color(),
                mfc="white",
                mew=0.8,
            )
        curves.set_xlim(0.0, None)
        curves.set_ylim(0.0, None)
        curves.set_xlabel(r"$\epsilon/\epsilon_y$  ($\epsilon_y(p) = \sigma_y(p)/2\mu$, mean peak)")
        curves.set_ylabel(r"$\sigma/\bar c$")
        curves.legend(loc="lower right", fontsize=6, frameon=False, ncol=2)
        counts = sorted({g["n"] for g in reduced["groups"]})
        curves.set_title(
            f"n = {reduced['mesh_n']}, samples per p: {'/'.join(map(str, counts))}; "
            "symbols: residual window",
            fontsize=6.5,
            loc="right",
        )
        panel_label(curves, "(a)")

        p_top = 1.1 * max(g["pressure"] for g in reduced["groups"]) / scale
        pressures = np.linspace(0.0, p_top, 2)
        envelope.plot(
            pressures,
            strength(pressures, 1.0, material),  # c = c_bar, the unit
            color="red",
            lw=0.8,
            label=rf"local: $p\sin\phi + \bar c\cos\phi$, "
            rf"slope $\sin {reduced['phi_deg']:g}^\circ$",
        )
        envelope.plot(
            pressures,
            fit.curve(pressures),
            color="black",
            lw=0.8,
            label=rf"fit: slope $\sin\phi_r$, $\phi_r = {fit.phi_r_deg:.1f}^\circ$, "
            rf"$c_r = {fit.c_r:.2f}\,\bar c$",
        )
        for index, (group, color) in enumerate(zip(reduced["groups"], colors, strict=True)):
            marker = MARKERS[index % len(MARKERS)]
            envelope.plot(
                group["p_r"] / scale, group["sigma_r"] / scale, ".", color=color, ms=2.0, zorder=4
            )
            envelope.errorbar(
                group["p_r"].mean() / scale,
                group["sigma_r"].mean() / scale,
                yerr=group["sigma_r"].std(ddof=1) / scale if group["n"] > 1 else None,
                fmt=marker,
                color=color,
                mfc="white",
                mew=0.8,
                ms=4,
                capsize=2,
                lw=0.8,
            )
        envelope.set_xlim(0.0, p_top)
        envelope.set_ylim(0.0, None)
        envelope.set_xlabel(r"$p/\bar c$")
        envelope.set_ylabel(r"$\sigma_r/\bar c$")
        envelope.legend(loc="upper left", fontsize=6, frameon=False, bbox_to_anchor=(0.08, 1.0))
        envelope.text(
            0.97,
            0.04,
            rf"$\theta_{{\rm MC}} = 45^\circ + \phi_r/2 = {theta_mc(fit.phi_r_deg):.1f}^\circ$",
            transform=envelope.transAxes,
            ha="right",
            va="bottom",
            fontsize=6.5,
        )
        panel_label(envelope, "(b)")
    return figure


def numbers(reduced: dict) -> dict:
    """The key numbers shown (units of c_bar)."""
    scale, fit, peak_fit = reduced["scale"], reduced["fit"], reduced["peak_fit"]
    per_p = {}
    for g in reduced["groups"]:
        per_p[f"{g['pressure'] / scale:g}"] = {
            "n_samples": g["n"],
            "sigma_y_over_c": round(g["sigma_y"] / scale, 4),
            "eps_y": round(g["eps_y"], 4),
            "peak_strain_over_eps_y_mean": round(float(g["peak_strain_over_eps_y"].mean()), 4),
            "sigma_r_over_c_mean": round(float(g["sigma_r"].mean()) / scale, 4),
            "sigma_r_over_c_std": round(float(g["sigma_r"].std(ddof=1)) / scale, 4)
            if g["n"] > 1
            else None,
            "p_r_over_c_mean": round(float(g["p_r"].mean()) / scale, 4),
            "residual_range_over_eps_y": [round(v, 4) for v in g["residual_range_over_eps_y"]],
        }
    return {
        "mesh_n": reduced["mesh_n"],
        "phi_deg": reduced["phi_deg"],
        "pressures": per_p,
        "phi_r_deg": round(fit.phi_r_deg, 3),
        "c_r_over_c": round(fit.c_r, 4),
        "theta_mc_deg": round(theta_mc(fit.phi_r_deg), 3),
        "peak_fit_phi_deg": round(peak_fit.phi_r_deg, 3),
        "peak_fit_c_over_c": round(peak_fit.c_r, 4),
        "fit": "mcepm.validation.observables.envelope.fit_envelope (least squares, all samples)",
    }


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    groups = data.fig6_runs(preset, cache, workers=workers)
    reduced = reduce_runs(groups)
    files = save_figure(
        draw(reduced),
        out_dir,
        NAME,
        {
            "preset": preset,
            "pressures": list(groups),
            **data.run_provenance([r for runs in groups.values() for r in runs]),
        },
    )
    return {"files": [str(f) for f in files], "numbers": numbers(reduced)}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig6_envelope.{pdf,png}`` in ``--out``; returns the written paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
