"""Paper Fig. 7: (a) the two-time correlation C(r, d_eps < 5e-4 eps_y) before the peak (p = 8 c_bar,
phi = 65 deg) with the theory's theta_max lines; (b, c) C(theta) with Gaussian fits.

The maps are the validation suite's (:func:`mcepm.validation.observables.analyse_run`): the strain
axis is cut into bins of ``5e-4 eps_y`` over the window ``[0.25, 1.0] eps_y`` and ``C`` at lag 0
(``d_eps < 5e-4 eps_y``) averages ``rho_k(r' + r) rho_k(r')`` over the bins ``k`` -- in the
quasi-static protocol, the pairs of events of one avalanche. The paper's window is
``[0.25, 0.7] eps_y``; this model has almost no activity below ``0.7 eps_y`` (see the summary's
``paper_window`` entry), so the suite's window is used. The runs are the suite's ``prepeak:phi65``
runs (several loading angles ``beta``, shared with ``mcepm validate``).

(a) The *connected* map (each field's mean removed; the paper's raw map differs by a constant)
of each beta's run average, resampled into the loading frame (x = extension axis;
:func:`mcepm.paper_figs.reduce.loading_frame_map`) and averaged over the betas, shown on the disk
``r <= L/4`` (the stored extent; the paper shows ``L/8``), divided by its zero lag ``C(0)`` and
clipped at the 99.8th percentile beyond ``2 h``. Dash-dotted: the theory's ``theta_max`` and its
mirror; dotted circles: the annuli of the two estimators below.
(b) The paper's estimator: raw map, annulus ``h <= r < L/16``, no radial weight, beta-averaged,
mirror-symmetrised ``C(theta)`` and its Gaussian fit on 0-90 deg (dashed).
(c) The far-field estimators of the suite (compared with the theory): connected map,
``4 h <= r < L/4``, values weighted by ``r^2``; dashed: Gaussian fit (``far_field_gauss``); solid:
the harmonic ``kmax = 2`` series fitted to the pooled annulus points (``far_field``, the suite's
pass/fail estimator). The numbers quoted are the suite's rows
(:func:`mcepm.validation.suite.theta_max_rows`), with 90 % bootstrap intervals over runs.

Run ``python -m mcepm.paper_figs.fig7_two_time --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import (
    COLUMN_WIDTH_IN,
    angle_lines,
    frame_lag_map,
    lag_map,
    new_canvas,
    panel_label,
    save_figure,
    styled,
)
from mcepm.theory import theta_max
from mcepm.validation.observables.correlation import average_maps
from mcepm.validation.observables.peak_fit import fit_single_peak

NAME = "fig7_two_time"
CASE = "phi65"
LAG = 0
COLOUR_R_MIN_H = 2.0
COLOUR_PERCENTILE = 99.8
MAP_PIXELS = 181


def _rounded(value, digits: int = 3):
    return None if value is None else round(float(value), digits)


def _row_entry(row) -> dict:
    details = row.details or {}
    bias = details.get("estimator_bias_deg")
    return {
        "estimate_deg": _rounded(row.measured),
        "ci90_deg": [_rounded(row.ci_low), _rounded(row.ci_high)],
        "theory_deg": _rounded(row.theory),
        "suite_passed": row.passed,
        "per_beta_deg": {
            f"{float(b):g}": _rounded(v) for b, v in (details.get("per_beta") or {}).items()
        },
        "n_pairs": details.get("n_pairs"),
        "n_events": details.get("n_events"),
        "bias_deg": None if bias is None else {k: _rounded(v) for k, v in bias.items()},
        "note": row.note,
    }


def _profile(analyses, key, kind: str, r_min: float, r_max: float, radial_power: float) -> dict:
    """A beta-averaged C(theta) and its Gaussian fit on 0-90 deg (errors kept as text)."""
    out = {"r_range": (r_min, r_max)}
    try:
        out["theta"], out["profile"], _ = reduce.c_profile(
            analyses,
            key,
            kind,
            r_min,
            r_max,
            radial_power=radial_power,
            bins=(data.ANALYSIS.c_bins, 24, 12),
        )
    except ValueError as error:  # an annulus that does not fit this mesh
        out["profile_error"] = str(error)
        return out
    try:
        out["fit"] = fit_single_peak(out["theta"], out["profile"], window_deg=(0.0, 90.0))
    except ValueError as error:  # FitFailedError is a ValueError
        out["fit_error"] = str(error)
    return out


def reduce_runs(analyses: list, rows: list) -> dict:
    """The loading-frame map, the two C(theta) profiles and their fits, the suite's rows."""
    settings = data.ANALYSIS
    key = (tuple(settings.window_frac), LAG)
    usable = [a for a in analyses if key in a.c_maps]
    if not usable:
        raise ValueError(f"no analysis has the C map {key}")
    first = usable[0]
    h, l_min = first.geometry.h, min(first.geometry.box)
    half = settings.far_r_max_l * l_min
    images = []
    for beta, group in reduce.by_beta(usable).items():
        m = average_maps([a.c_maps[key]["connected"] for a in group])
        u, image = reduce.loading_frame_map(m.values, m.x, m.y, beta, half, MAP_PIXELS)
        images.append(image)
    image = np.mean(images, axis=0)
    gu, gv = np.meshgrid(u, u)
    image = np.where(np.hypot(gu, gv) <= half, image, np.nan)
    zero = float(image[MAP_PIXELS // 2, MAP_PIXELS // 2])
    image = image / zero if zero > 0 else image
    limit = reduce.symmetric_limit(image, u, u, COLOUR_R_MIN_H * h, COLOUR_PERCENTILE)
    # (b) the paper's estimator, (c) the far-field ones: the profiles their Gaussian fits use
    paper = _profile(
        usable, key, "raw", settings.paper_r_min_h * h, settings.paper_r_max_l * l_min, 0.0
    )
    far = _profile(
        usable,
        key,
        "connected",
        settings.far_r_min_h * h,
        settings.far_r_max_l * l_min,
        settings.far_radial_power,
    )
    if "theta" in far:
        try:
            far["harmonic"] = reduce.pooled_harmonic_fit(
                usable,
                key,
                "connected",
                *far["r_range"],
                radial_power=settings.far_radial_power,
                kmax=settings.kmax,
            )
        except ValueError as error:
            far["harmonic_error"] = str(error)
    by_name = {row.name: row for row in rows}
    case = first.case
    return {
        "analyses": usable,
        "key": key,
        "u": u,
        "image": image,
        "limit": limit,
        "c0": zero,
        "h": h,
        "l_min": l_min,
        "paper": paper,
        "far": far,
        "rows": by_name,
        "case": case,
        "betas": sorted({a.beta_deg for a in usable}),
        "theta_max_theory": theta_max(case["phi_deg"], case["dilatancy"]),
        "counts": [a.c_counts.get(key[0]) for a in usable],
    }


def _fmt(row) -> str:
    if row is None or row.measured is None:
        return "not measured"
    ci = f" [{row.ci_low:.1f}, {row.ci_high:.1f}]" if row.ci_low is not None else ""
    return rf"{row.measured:.1f}$^\circ${ci}"


def draw(reduced: dict):
    """(a) the map, (b) the paper's C(theta), (c) the far-field C(theta)."""
    mx = reduced["theta_max_theory"]
    rows = reduced["rows"]
    name = f"theta_max_{CASE}"
    with styled():
        figure = new_canvas(2 * COLUMN_WIDTH_IN, 0.8 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(
            1,
            3,
            width_ratios=(1.0, 1.0, 1.0),
            wspace=0.34,
            left=0.02,
            right=0.98,
            bottom=0.16,
            top=0.86,
        )
        axis = figure.add_subplot(grid[0])
        u = reduced["u"]
        extent = lag_map(axis, reduced["image"], u, u, reduced["limit"])
        angle_lines(
            axis, mx, u[-1], ls="-.", lw=0.8, label=rf"theory $\theta_{{\rm max}} = {mx:.1f}^\circ$"
        )
        frame_lag_map(
            axis, extent, (*reduced["paper"]["r_range"][1:], reduced["far"]["r_range"][0])
        )
        for side in axis.spines.values():
            side.set_visible(False)
        panel_label(axis, r"(a) $C(\vec r, \Delta\epsilon < 5{\times}10^{-4}\epsilon_y)$")
        axis.text(
            0.5,
            -0.01,
            rf"dash-dot: theory $\theta_{{\rm max}} = {mx:.1f}^\circ$; "
            rf"circles: $r = L/16$, $4h$"
            + "\n"
            + rf"$r \leq L/4$; colour $\pm{reduced['limit']:.2g}\,C(0)$ (clipped)",
            transform=axis.transAxes,
            ha="center",
            va="top",
            fontsize=5.5,
        )

        for letter, cell, profile, title, fit_rows in (
            (
                "b",
                grid[1],
                reduced["paper"],
                r"paper: raw $C$, $h \leq r < L/16$",
                [(f"{name}_paper_estimator", "Gaussian fit")],
            ),
            (
                "c",
                grid[2],
                reduced["far"],
                r"far field: connected, $r^2 C$, $4h \leq r < L/4$",
                [(f"{name}_far_gauss", "Gaussian fit"), (name, "harmonic fit")],
            ),
        ):
            ax = figure.add_subplot(cell)
            panel_label(ax, f"({letter})")
            ax.set_title(title, fontsize=6.5)
            if "theta" not in profile:
                ax.text(
                    0.5,
                    0.5,
                    "annulus empty\nat this mesh size",
                    transform=ax.transAxes,
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="0.4",
                )
                ax.set_xticks([])
                ax.set_yticks([])
                continue
            theta = profile["theta"]
            scale = float(np.max(profile["profile"]))
            scale = scale if scale > 0 else 1.0
            ax.plot(
                theta,
                profile["profile"] / scale,
                "o",
                ms=1.8,
                color="black",
                label=r"$C(\theta)$, $\beta$-averaged",
            )
            fine = np.linspace(0.0, 180.0, 361)
            if "fit" in profile:
                fit = profile["fit"]
                window = np.linspace(*fit.window_deg, 200)
                ax.plot(
                    window,
                    fit.curve(window) / scale,
                    "--",
                    color="red",
                    lw=0.8,
                    label="Gaussian fit",
                )
            if "harmonic" in profile:
                ax.plot(
                    fine,
                    profile["harmonic"].curve(fine) / scale,
                    "-",
                    color="C0",
                    lw=0.8,
                    label=r"harmonic $k_{\max} = 2$",
                )
            for angle_deg, label in ((mx, r"theory $\theta_{\rm max}$"), (180.0 - mx, None)):
                ax.axvline(angle_deg, color="0.4", ls="-.", lw=0.6, label=label)
            text = "\n".join(f"{label}: {_fmt(rows.get(row_name))}" for row_name, label in fit_rows)
            if "fit_error" in profile:
                reason = profile["fit_error"].replace("fit failed: ", "")
                text += "\n(fails: " + textwrap.fill(reason, 34) + ")"
            ax.text(
                0.5,
                0.83,
                text,
                transform=ax.transAxes,
                ha="center",
                va="top",
                fontsize=5.2,
                bbox={"facecolor": "white", "alpha": 0.85, "lw": 0, "pad": 0.8},
            )
            ax.set_xlim(0.0, 180.0)
            ax.set_xticks([0, 45, 90, 135, 180])
            ax.set_xlabel(r"$\theta$ (deg, from the extension axis)")
            ax.set_ylabel(r"$C(\theta)$ / max $C(\theta)$")
            low, high = ax.get_ylim()
            ax.set_ylim(low, high + 0.6 * (high - low))  # room for the legend and the numbers
            ax.legend(
                loc="upper center",
                fontsize=5.0,
                frameon=False,
                ncol=2,
                handlelength=1.6,
                columnspacing=0.8,
            )
        case = reduced["case"]
        figure.suptitle(
            rf"$p = {case['pressure']:g}\,\bar c$, $\phi = {case['phi_deg']:g}^\circ$, "
            f"n = {case['n']}, {len(reduced['analyses'])} run(s) at "
            rf"$\beta$ = {', '.join(f'{b:g}' for b in reduced['betas'])}$^\circ$, "
            rf"window $[{reduced['key'][0][0]:g}, {reduced['key'][0][1]:g}]\,\epsilon_y$",
            fontsize=7,
            y=0.98,
        )
    return figure


def numbers(reduced: dict) -> dict:
    """The suite's theta_max rows of the case (degrees, loading frame) and the shown profiles'
    fits."""
    rows = reduced["rows"]
    counts = [c for c in reduced["counts"] if c is not None]
    out = {
        "case": CASE,
        "mesh_n": reduced["case"]["n"],
        "n_runs": len(reduced["analyses"]),
        "betas_deg": reduced["betas"],
        "window_over_eps_y": list(reduced["key"][0]),
        "bin_width_over_eps_y": data.ANALYSIS.bin_width_frac,
        "n_events": int(sum(c[2] for c in counts)),
        "n_pairs": int(sum(c[3] for c in counts)),
        "theta_max_theory_deg": round(reduced["theta_max_theory"], 3),
        "theta_max_paper_deg": data.PAPER_VALUES["theta_max_measured_deg"],
        "estimators": {name: _row_entry(row) for name, row in rows.items()},
    }
    for key in ("paper", "far"):
        profile = reduced[key]
        out[f"{key}_profile_gaussian_deg"] = (
            round(profile["fit"].peak.center_deg, 3) if "fit" in profile else None
        )
        for error in ("fit_error", "profile_error"):
            if error in profile:
                out[f"{key}_profile_gaussian_error"] = profile[error]
    if "harmonic" in reduced["far"]:
        out["far_harmonic_deg"] = round(reduced["far"]["harmonic"].theta_sym_deg, 3)
    return out


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    analyses = data.suite_analyses(preset, cache, workers=workers, memo=memo).get(
        f"prepeak:{CASE}", []
    )
    rows = data.suite_angle_rows(preset, cache, workers=workers, memo=memo)[CASE]["theta_max"]
    reduced = reduce_runs(analyses, rows)
    files = save_figure(
        draw(reduced),
        out_dir,
        NAME,
        {
            "preset": preset,
            "suite_preset": data.suite_preset(preset).name,
            "case": CASE,
            "window_frac": list(reduced["key"][0]),
            "lag": LAG,
            "run_labels": [a.label for a in reduced["analyses"]],
        },
    )
    return {"files": [str(f) for f in files], "numbers": numbers(reduced)}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig7_two_time.{pdf,png}`` in ``--out``; returns the written paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
