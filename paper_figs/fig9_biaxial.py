"""Fig. 9 (beyond the paper): the biaxial test, where the band direction is free of any box.

(a-d) Active sites (elements that started an event within ``eps_a = eps_map +- WINDOW_HALF_WIDTH
eps_y``) of the first sample at four strains ``eps_a / eps_y`` (``eps_y = 2 q_peak / E'``, the
measured yield strain of the biaxial sample), the whole ``W x H`` sample with the measurement
window dashed; lines through the window centre at eq:thetaSH (solid) and at the Coulomb angle
``theta_MC = 45 + phi_r/2`` of the biaxial envelope (dotted), angles from the lateral (extension)
axis. (e) The final band direction of every sample (the window estimator of
:mod:`mcepm.validation.observables.biaxial_analysis`) with eq:thetaSH, the Coulomb angle and the
Roscoe angle ``45 + psi/2`` (``psi = 0``: isochoric flow) marked. (f) ``q`` and ``eps_v`` against
``eps_a / eps_y``.

The runs are the suite's ``biaxial:phi65`` and ``biaxial_envelope`` groups
(:mod:`mcepm.validation.suite.plan`), so they are shared with ``mcepm validate --only biaxial``.
Not in the default set of ``mcepm figures`` (its runs take minutes more): ``--only fig9``.

Run ``python -m mcepm.paper_figs.fig9_biaxial --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, panel_label, save_figure, styled

NAME = "fig9_biaxial"
MAP_STRAINS = (1.05, 1.5, 2.0, 2.8)  # eps_a / eps_y of panels (a-d)
WINDOW_HALF_WIDTH = 0.05  # in units of eps_y


def _groups(preset: str):
    from mcepm.validation.suite.plan import plan_runs

    specs = plan_runs(data.suite_preset(preset), ["phi_r_biaxial"])
    main = [s.parameters for s in specs if s.group == "biaxial:phi65"]
    envelope = [s.parameters for s in specs if s.group.split(":")[0] == "biaxial_envelope"]
    return main, envelope


def required_runs(preset: str) -> list:
    """The runs Fig. 9 needs."""
    main, envelope = _groups(preset)
    return main + envelope


def reduce_runs(preset: str, cache=None, *, workers: int = 2, memo=None) -> dict:
    """Maps, band angles, curves and the three predicted angles (analyses through ``memo``, a
    :class:`~mcepm.paper_figs.data.AnalysisMemo`, or a fresh one)."""
    from mcepm.theory import theta_mc, theta_sh
    from mcepm.validation.observables.biaxial_analysis import measurement_window
    from mcepm.validation.suite.plan import family_rng
    from mcepm.validation.suite.rows_biaxial import envelope_biaxial_rows

    main, envelope = _groups(preset)
    runs = data.load_runs(main, cache, workers=workers)
    analyses = data.analyse(
        main + envelope, cache, settings=data.ANALYSIS, workers=workers, memo=memo
    )
    suite = data.suite_preset(preset)
    env_rows = envelope_biaxial_rows(analyses, family_rng(suite, "phi_r_biaxial"), suite.n_boot)
    phi_r = env_rows[0].measured
    first = runs[0]
    eps_y = analyses[0].eps_y
    maps = []
    for target in MAP_STRAINS:
        elements = reduce.active_sites(first, target * eps_y, WINDOW_HALF_WIDTH * eps_y)
        maps.append(
            {
                "strain_over_eps_y": target,
                "reached": bool(target * eps_y <= first.records["strain"][-1]),
                "elements": elements,
            }
        )
    window = measurement_window(first, data.ANALYSIS.for_window())
    phi = first.parameters.material.phi_deg
    return {
        "runs": runs,
        "analyses": analyses[: len(main)],
        "maps": maps,
        "eps_y": eps_y,
        "centroids": np.asarray(first.mesh["centroids"]),
        "sample": (float(first.mesh["lx"]), float(first.mesh["ly"])),
        "window": window.bounds,
        "theta_sh": theta_sh(phi),
        "theta_mc": None if phi_r is None else theta_mc(phi_r),
        "phi_r": phi_r,
        "roscoe": 45.0,
        "band_angles": [a.band_angle_deg for a in analyses[: len(main)]],
    }


def _line(axis, centre, angle_deg, reach, **style):
    t = np.radians(angle_deg)
    for sign in (1.0, -1.0):  # the band and its mirror image about the compression axis
        dx, dy = sign * np.cos(t), np.sin(t)
        axis.plot(
            [centre[0] - reach * dx, centre[0] + reach * dx],
            [centre[1] - reach * dy, centre[1] + reach * dy],
            **style,
        )


def draw(reduced: dict):
    with styled():
        figure = new_canvas(2 * COLUMN_WIDTH_IN, 1.15 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(
            2,
            6,
            width_ratios=(1, 1, 1, 1, 0.15, 2.2),
            wspace=0.1,
            hspace=0.45,
            left=0.03,
            right=0.98,
            bottom=0.1,
            top=0.96,
        )
        width, height = reduced["sample"]
        x0, y0, x1, y1 = reduced["window"]
        centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
        for index, entry in enumerate(reduced["maps"]):
            axis = figure.add_subplot(grid[:, index])
            points = reduced["centroids"][entry["elements"]]
            axis.plot(points[:, 0], points[:, 1], ".", ms=1.2, color="black")
            axis.plot([0, width, width, 0, 0], [0, 0, height, height, 0], color="0.3", lw=0.6)
            axis.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="0.5", lw=0.5, ls="--")
            _line(axis, centre, reduced["theta_sh"], 0.6 * height, color="tab:blue", lw=0.8)
            if reduced["theta_mc"] is not None:
                _line(
                    axis, centre, reduced["theta_mc"], 0.6 * height, color="tab:red", lw=0.8, ls=":"
                )
            axis.set_xlim(-0.02 * width, 1.02 * width)
            axis.set_ylim(-0.02 * height, 1.02 * height)
            axis.set_aspect("equal")
            axis.set_xticks([])
            axis.set_yticks([])
            reached = "" if entry["reached"] else " (not reached)"
            axis.set_title(f"{entry['strain_over_eps_y']:g} $\\epsilon_y${reached}", fontsize=7)
            panel_label(axis, f"({'abcd'[index]})")
        bands = figure.add_subplot(grid[0, 5])
        angles = [a for a in reduced["band_angles"] if a is not None]
        if angles:
            bands.plot(angles, np.arange(len(angles)), "ko", ms=3, label="samples")
        for value, label, style in (
            (reduced["theta_sh"], "eq:thetaSH", "-"),
            (reduced["theta_mc"], "Coulomb", ":"),
            (reduced["roscoe"], "Roscoe", "--"),
        ):
            if value is not None:
                bands.axvline(value, ls=style, color="0.2", lw=0.8, label=f"{label} {value:.1f}")
        bands.set_xlim(40, 75)
        bands.set_xlabel("band angle (deg)")
        bands.set_yticks([])
        bands.legend(fontsize=5, loc="upper left")
        panel_label(bands, "(e)")
        curves = figure.add_subplot(grid[1, 5])
        volume = curves.twinx()
        eps_y = reduced["eps_y"]  # the measured unit of panels (a-d), so the axes agree
        for run in reduced["runs"]:
            records = run.records
            axial = records["strain"] / eps_y
            curves.plot(axial, records["sigma"], lw=0.6, color="tab:blue")
            volume.plot(axial, records["eps_v"], lw=0.6, color="tab:orange")
        curves.set_xlabel("$\\epsilon_a / \\epsilon_y$")
        curves.set_ylabel("$q/\\bar c$", color="tab:blue")
        volume.set_ylabel("$\\epsilon_v$", color="tab:orange")
        panel_label(curves, "(f)")
    return figure


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make Fig. 9 in ``out_dir``; returns ``{"files": [...], "numbers": {...}}``."""
    reduced = reduce_runs(preset, cache, workers=workers, memo=memo)
    figure = draw(reduced)
    numbers = {
        "theta_sh_theory_deg": reduced["theta_sh"],
        "theta_mc_deg": reduced["theta_mc"],
        "phi_r_deg": reduced["phi_r"],
        "roscoe_deg": reduced["roscoe"],
        "band_angles_deg": reduced["band_angles"],
        "eps_y": reduced["eps_y"],
        "window": list(reduced["window"]),
    }
    files = save_figure(
        figure,
        out_dir,
        NAME,
        {"preset": preset, "numbers": numbers, **data.run_provenance(reduced["runs"])},
    )
    return {"files": [str(f) for f in files], "numbers": numbers}


def main(argv: list[str] | None = None):
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()
