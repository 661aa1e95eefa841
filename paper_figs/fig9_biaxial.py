"""Fig. 9 (beyond the paper): the biaxial test, where the band direction is free of any box.

(a-d) Active sites (elements that started an event within ``eps_a = eps_map +- WINDOW_HALF_WIDTH
eps_y``) of the first sample at four strains ``eps_a / eps_y`` (``eps_y = 2 q_peak / E'``, the
measured yield strain of the biaxial sample), the whole ``W x H`` sample with the measurement
window dashed; lines through the window centre at eq:thetaSH (solid) and at the Coulomb angle
``theta_MC = 45 + phi_r/2`` of the biaxial envelope (dotted), angles from the lateral (extension)
axis. (e) The final band direction of every sample (the window estimator of
:mod:`mcepm.validation.observables.biaxial_analysis`) with eq:thetaSH, the Coulomb angle and the
Roscoe angle ``45 + psi/2`` (``psi = 0``: isochoric flow) marked. (f) ``q`` and ``eps_v`` against
``eps_a / eps_y``. (g, h) Before the peak, at phi = 65 and phi = 30: the connected map
``C(r, d_eps < 0.0005 eps_y)`` of the event starts in the theta_max window ([0.25, 1.0] measured
eps_y) pooled over the samples (the ``theta_max_biaxial_<case>`` row's map, on the measurement
window, lags out to half its shorter side), normalised by ``C(0)``, the colour scale clipped at
the 99.5th percentile beyond ``3 h``; lines at eq:thetaMax (dash-dot) and at the row's far-field
estimate (solid, where the fit succeeds), with the number of pre-peak event pairs.

The runs are the suite's ``biaxial:phi65``, ``biaxial_envelope`` and ``biaxial:phi30`` groups
(:mod:`mcepm.validation.suite.plan`), so they are shared with the biaxial rows of
``mcepm validate`` (the samples are prepared with the stress spread
:data:`mcepm.sim.presets.BIAXIAL_STRESS_SPREAD`, which gives them pre-peak activity). In the
default set of ``mcepm figures``.

Run ``python -m mcepm.paper_figs.fig9_biaxial --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, panel_label, save_figure, styled

NAME = "fig9_biaxial"
MAP_STRAINS = (1.05, 1.5, 2.0, 2.8)  # eps_a / eps_y of panels (a-d)
WINDOW_HALF_WIDTH = 0.05  # in units of eps_y
PREPEAK_PIXELS = 81  # panel (g): the loading-frame grid of the pre-peak map
COLOUR_R_MIN_H = 3.0  # panel (g): the colour scale is set by the lags beyond 3 h
COLOUR_PERCENTILE = 99.5


def _groups(preset: str):
    from mcepm.validation.suite.plan import plan_runs

    specs = plan_runs(data.suite_preset(preset), ["phi_r_biaxial", "theta_max_biaxial_phi30"])
    main = [s.parameters for s in specs if s.group == "biaxial:phi65"]
    envelope = [s.parameters for s in specs if s.group.split(":")[0] == "biaxial_envelope"]
    phi30 = [s.parameters for s in specs if s.group == "biaxial:phi30"]
    return main, envelope, phi30


def required_runs(preset: str) -> list:
    """The runs Fig. 9 needs."""
    main, envelope, phi30 = _groups(preset)
    return main + envelope + phi30


def prepeak_map(analyses, settings) -> dict:
    """Panel (g): the pooled connected pre-peak C map of ``analyses`` (biaxial runs at one
    friction) in the theta_max window of ``settings`` (window settings), on the square grid
    ``|u|, |v| <= r_max`` (``r_max`` the estimator's outer radius), normalised by ``C(0)``, with the
    far-field theta_max estimate of the same maps (None with the reason where it fails) and the
    pre-peak counts."""
    from mcepm.validation.errors import FitFailedError
    from mcepm.validation.observables.correlation import average_maps
    from mcepm.validation.observables.theta_max import far_field_theta_max

    key = (tuple(settings.window_frac), 0)
    usable = [a for a in analyses if key in a.c_maps]
    if not usable:
        raise ValueError(f"no analysis has the pre-peak C map {key}")
    geometry = usable[0].geometry
    half = settings.far_r_max_l * min(geometry.box)
    pooled = average_maps([a.c_maps[key]["connected"] for a in usable])
    u, image = reduce.loading_frame_map(
        pooled.values, pooled.x, pooled.y, 0.0, half, PREPEAK_PIXELS
    )
    gu, gv = np.meshgrid(u, u)
    image = np.where(np.hypot(gu, gv) <= half, image, np.nan)
    zero = float(image[PREPEAK_PIXELS // 2, PREPEAK_PIXELS // 2])
    image = image / zero if zero > 0 else image
    # the colour scale from the lags beyond 3 h (beyond half the map on a window narrower than 6 h)
    r_colour = min(COLOUR_R_MIN_H * geometry.h, 0.5 * half)
    limit = reduce.symmetric_limit(image, u, u, r_colour, COLOUR_PERCENTILE)
    counts = [a.c_counts.get(key[0], (0, 0, 0, 0)) for a in usable]
    out = {
        "u": u,
        "image": image,
        "limit": limit,
        "r_range": (settings.far_r_min_h * geometry.h, half),
        "n_runs": len(usable),
        "n_events": int(sum(c[2] for c in counts)),
        "n_pairs": int(sum(c[3] for c in counts)),
        "theta_max_measured": None,
        "theta_max_error": None,
    }
    if out["n_pairs"] < settings.min_pairs:
        out["theta_max_error"] = f"{out['n_pairs']} pairs < min_pairs = {settings.min_pairs}"
        return out
    try:
        out["theta_max_measured"] = far_field_theta_max(usable, settings)
    except (FitFailedError, ValueError) as error:
        out["theta_max_error"] = str(error)
    return out


def reduce_runs(preset: str, cache=None, *, workers: int = 2, memo=None) -> dict:
    """Maps, band angles, curves and the three predicted angles (analyses through ``memo``, a
    :class:`~mcepm.paper_figs.data.AnalysisMemo`, or a fresh one)."""
    from mcepm.theory import theta_max, theta_mc, theta_sh
    from mcepm.validation.observables.biaxial_analysis import measurement_window
    from mcepm.validation.suite.plan import family_rng
    from mcepm.validation.suite.rows_biaxial import envelope_biaxial_rows

    main, envelope, phi30 = _groups(preset)
    runs = data.load_runs(main, cache, workers=workers)
    every = data.analyse(
        main + envelope + phi30, cache, settings=data.ANALYSIS, workers=workers, memo=memo
    )
    analyses, phi30_analyses = (
        every[: len(main) + len(envelope)],
        every[len(main) + len(envelope) :],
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
    prepeak = []
    for group in (analyses[: len(main)], phi30_analyses):
        entry = prepeak_map(group, data.ANALYSIS.for_window())
        entry["phi_deg"] = group[0].parameters["material"]["phi_deg"]
        entry["theta_max_theory"] = theta_max(entry["phi_deg"])
        prepeak.append(entry)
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
        "prepeak": prepeak,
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
            8,
            width_ratios=(1, 1, 1, 1, 0.15, 2.2, 0.45, 2.2),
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
        bands.legend(fontsize=5, loc="lower left")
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
        for row, (entry, label) in enumerate(zip(reduced["prepeak"], "gh", strict=True)):
            _draw_prepeak(figure.add_subplot(grid[row, 7]), entry, f"({label})")
    return figure


def _draw_prepeak(axis, prepeak: dict, label: str) -> None:
    """Panels (g, h): the pooled pre-peak C map with the eq:thetaMax and measured theta_max
    lines."""
    from mcepm.paper_figs.style import angle_lines, frame_lag_map, lag_map

    u = prepeak["u"]
    extent = lag_map(axis, prepeak["image"], u, u, prepeak["limit"])
    theory = prepeak["theta_max_theory"]
    angle_lines(axis, theory, u[-1], ls="-.", lw=0.8, color="black")
    measured = prepeak["theta_max_measured"]
    if measured is not None:
        angle_lines(axis, measured, u[-1], ls="-", lw=0.8, color="tab:green")
    frame_lag_map(axis, extent, (prepeak["r_range"][0],))
    estimate = f"fit {measured:.1f}$^\\circ$ (solid)" if measured is not None else "no fit"
    axis.set_title(
        f"$\\phi = {prepeak['phi_deg']:g}^\\circ$ before the peak: "
        f"{prepeak['n_pairs']} pairs, {prepeak['n_runs']} runs",
        fontsize=5.5,
    )
    axis.text(
        0.5,
        -0.03,
        f"eq:thetaMax {theory:.1f}$^\\circ$ (dash-dot); {estimate}\n"
        f"colour $\\pm{prepeak['limit']:.2g}\\,C(0)$; circle $r = 4h$",
        transform=axis.transAxes,
        ha="center",
        va="top",
        fontsize=5,
    )
    panel_label(axis, label)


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
        "prepeak": [
            {
                "phi_deg": entry["phi_deg"],
                "theta_max_theory_deg": entry["theta_max_theory"],
                "theta_max_measured_deg": entry["theta_max_measured"],
                "theta_max_error": entry["theta_max_error"],
                "event_pairs": entry["n_pairs"],
                "event_starts": entry["n_events"],
                "runs": entry["n_runs"],
            }
            for entry in reduced["prepeak"]
        ],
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
