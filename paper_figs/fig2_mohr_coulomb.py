"""Paper Fig. 2: the Mohr-Coulomb envelope in the (p, tau_m) plane, one element's stress history.

Envelope lines ``tau_m = p sin(phi) + c cos(phi)`` for a few cohesions ``c`` (the cohesion of an
element is redrawn, exponentially with mean ``c_bar``, after each of its events), and our tension
branch ``tau_m = c cos(phi)`` for ``p < 0`` (friction dropped; the paper is silent on tension).
Red: the simulated stress trajectory ``(p, tau_m)`` of one element (probe) of a quick-size run at
``p = 8 c_bar``, ``phi = 65 deg``; white dots: its states at the start of each of its events (yield
points), so each dot lies on the envelope of the cohesion it had then. The element is chosen
deterministically: the one with the most events among those that never yielded in tension, in the
same run without probes (:func:`mcepm.paper_figs.reduce.most_active_element`). Only its first
``MAX_YIELDS`` events are drawn (the trajectory up to the next one), to keep the sketch readable.

Run ``python -m mcepm.paper_figs.fig2_mohr_coulomb --out DIR [--preset quick] [--cache DIR]``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, save_figure, styled
from mcepm.sim.material import strength, stress_invariants
from mcepm.sim.parameters import MaterialParameters
from mcepm.sim.run_file import read_run

NAME = "fig2_mohr_coulomb"
COHESIONS = (0.5, 1.0, 2.0)  # in units of c_bar
LINE_STYLES = ("--", "-", "-.")
MAX_YIELDS = 8


def trajectory(preset: str, cache=None, *, workers: int = 2) -> dict:
    """Choose the element, run the probe run, and return its trajectory and yield points."""
    selection = data.load_runs([data.fig2_selection_parameters(preset)], cache, workers=workers)[0]
    records = selection.records
    n_elements = selection.mesh["centroids"].shape[0]
    element = reduce.most_active_element(
        records["start_element"], records["start_tension"], n_elements
    )
    path = data.ensure_runs([data.fig2_probe_parameters(preset, (element,))], cache, workers=1)[0]
    run = read_run(path)
    records = run.records
    p, _, _, tau_m = stress_invariants(records["probe_stress"][:, :, 0].T)
    rows = reduce.yield_rows(
        records["substep"], records["start_substep"], records["start_element"], element
    )
    shown = rows[:MAX_YIELDS]
    end = rows[MAX_YIELDS] if rows.size > MAX_YIELDS else p.size
    scale = run.parameters.material.cohesion_mean
    return {
        "element": element,
        "n_events": int(rows.size),
        "p": p[:end] / scale,
        "tau_m": tau_m[:end] / scale,
        "yield_p": p[shown] / scale,
        "yield_tau": tau_m[shown] / scale,
        "yield_strain": records["strain"][shown],
        "phi_deg": run.parameters.material.phi_deg,
        "p0": run.parameters.loading.pressure / scale,
        "parameters": run.parameters,
    }


def draw(track: dict):
    """The figure (one panel); returns the matplotlib figure."""
    phi = math.radians(track["phi_deg"])
    material = MaterialParameters(phi_deg=track["phi_deg"])  # the model's own strength rule
    with styled():
        figure = new_canvas(COLUMN_WIDTH_IN, 0.8 * COLUMN_WIDTH_IN)
        axis = figure.add_subplot()
        p_max = 1.1 * max(track["p"].max(), 1.0)
        p_min = min(-0.22 * p_max, 1.1 * track["p"].min())
        pressures = np.linspace(0.0, p_max, 2)
        for c, line in zip(COHESIONS, LINE_STYLES, strict=True):
            axis.plot(
                pressures,
                strength(pressures, c, material),
                color="0.3",
                lw=0.9,
                ls=line,
                label=rf"$c = {c:g}\,\bar c$",
            )
            tension = np.array([p_min, 0.0])  # friction dropped for p < 0
            axis.plot(tension, strength(tension, c, material), color="0.3", lw=0.9, ls=line)
        axis.text(
            0.5 * p_min,
            1.25 * COHESIONS[-1] * math.cos(phi),
            "tension\nbranch",
            fontsize=5.5,
            ha="center",
            va="bottom",
            color="0.3",
        )
        anchor = 0.08 * p_max
        axis.text(
            anchor,
            anchor * math.sin(phi) + 1.5 * COHESIONS[-1] * math.cos(phi),
            r"$\tau_m = p\,\sin\phi + c\,\cos\phi$",
            rotation=math.degrees(math.atan(math.sin(phi))),
            transform_rotates_text=True,
            rotation_mode="anchor",
            fontsize=6,
            color="0.3",
            ha="left",
            va="bottom",
        )
        axis.axvline(0.0, color="0.7", lw=0.5)
        axis.plot(
            track["p"],
            track["tau_m"],
            color="red",
            lw=0.8,
            label=f"element {track['element']} (first {track['yield_p'].size} of "
            f"{track['n_events']} events)",
        )
        axis.plot(track["p"][0], track["tau_m"][0], "s", color="red", ms=3.5)
        axis.plot(
            track["yield_p"],
            track["yield_tau"],
            "o",
            mfc="white",
            mec="black",
            mew=0.7,
            ms=4.5,
            zorder=5,
            label="yield points (event starts)",
        )
        axis.set_xlim(p_min, p_max)
        axis.set_ylim(
            0.0,
            1.1 * max(track["tau_m"].max(), p_max * math.sin(phi) + COHESIONS[0] * math.cos(phi)),
        )
        axis.set_xlabel(r"$p/\bar c$")
        axis.set_ylabel(r"$\tau_m/\bar c$")
        axis.set_title(
            rf"$\phi={track['phi_deg']:g}^\circ$, $p_0 = {track['p0']:g}\,\bar c$",
            fontsize=7,
            loc="right",
        )
        axis.legend(loc="upper left", fontsize=5.5, frameon=False)
    return figure


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    track = trajectory(preset, cache, workers=workers)
    parameters = track["parameters"]
    files = save_figure(
        draw(track),
        out_dir,
        NAME,
        {
            "preset": preset,
            "run": parameters.to_dict(),
            "element": track["element"],
            "max_yields": MAX_YIELDS,
        },
    )
    numbers = {
        "element": track["element"],
        "n_events_of_element": track["n_events"],
        "yield_points_shown": int(track["yield_p"].size),
        "yield_p_over_c": [round(float(v), 4) for v in track["yield_p"]],
        "yield_tau_m_over_c": [round(float(v), 4) for v in track["yield_tau"]],
        "mesh_n": parameters.mesh.n,
        "seed": parameters.seed,
    }
    return {"files": [str(f) for f in files], "numbers": numbers}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig2_mohr_coulomb.{pdf,png}`` in ``--out``; returns the written
    paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
