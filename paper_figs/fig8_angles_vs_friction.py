"""Extra figure (not in the paper): measured theta_max and theta_sh against (a) the local friction
angle phi and (b) the dilatancy d = eps_v*/(2 eps*) at phi = 65 deg, over the theory's curves.

Theory (:func:`mcepm.theory.theta_max`, :func:`mcepm.theory.theta_sh`): ``cos 2 theta_max =
-(sin phi + d)/4`` and ``cos 2 theta_sh = -(sin phi + d)/2``. The measurements are the validation
suite's rows on the suite's own runs (:func:`mcepm.paper_figs.data.suite_angle_rows`; the same
cache files as ``mcepm validate``): ``theta_max`` is the far-field harmonic estimator of the
pre-peak ``C(r, d_eps < 5e-4 eps_y)`` (the suite's pass/fail estimator; cases phi = 0, 30, 65 and
phi = 65 with d = 0.2), ``theta_sh`` the two-Gaussian fit of the late ``S(theta)`` (windows
``>= 2 eps_y``; cases phi = 65 with d = 0 and 0.2). Angles are in the loading frame (from the
extension axis), averaged over the loading angles ``beta`` of each case.

Filled symbols with bars: the beta-averaged estimate and its 90 % bootstrap interval over runs
(stratified by beta); open symbols: the estimate from each beta's runs alone (spread by up to a
few degrees in x for legibility; the periodic box quantises band directions at one beta, which
is why theta_sh needs the beta average); grey bars: theory plus the harmonic estimator's bias
bracket on ideal Eshelby lobes (:func:`mcepm.validation.observables.bias.lobe_bias`, the suite's
systematic allowance); stars: the paper's measured 52 and 59 deg at phi = 65; open diamonds: the
slip line of transformations rotated by the flow rotation psi measured in the same runs' bands
(:func:`mcepm.theory.misaligned_band.theta_sh_misaligned`, beyond the paper; rows
``theta_sh_*_vs_misaligned_theory``). A case whose beta-averaged estimator failed is drawn with
its per-beta values only and marked "failed".

Panel (c), theta_sh at phi = 65 against the inverse resolution 1/n: the pre-registered studies'
result tables as shipped with the package (``studies/finite_size_theta_sh/`` and
``biaxial_theta_sh/``, read as data by :func:`finite_size_points`): the periodic cell's
beta-averaged theta_sh at each size with its 90 % interval, its weighted 1/n extrapolation with
the interval of theta_inf at 1/n = 0 (the study's reading, ``studies/shared/size_readings.py``;
where the study's rule 1 rejects the 1/n fit, chi^2 p < 0.05, the fit is drawn faint and dotted,
labelled rejected, and no theta_inf is drawn or reported), and the biaxial sample's
theta_sh at its sizes (``n`` = elements across the sample width; drawn :data:`BIAXIAL_OFFSET` to the
right so that N = 80 does not hide the periodic n = 80), against eq:thetaSH. Sizes run with the
named ``near_field`` backend (their tables' preset overrides say so) are drawn open.

Panel (d), the theory's parameter-free relation ``cos 2theta_sh = 2 cos 2theta_max`` (a line of
slope 2, whatever phi and d; :mod:`mcepm.validation.observables.consistency`): every case with both
angles (each angle from its own rows' runs, 90 % intervals mapped through cos 2theta; crosses: the
case's theory point) and, as open diamonds, the paired estimates of the ``angle_consistency_*`` rows
(both angles from the same post-peak runs).

Run ``python -m mcepm.paper_figs.fig8_angles_vs_friction --out DIR [--preset quick|paper]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from mcepm.paper_figs import data
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, panel_label, save_figure, styled
from mcepm.sim.simulation import parameters_hash
from mcepm.theory import theta_max, theta_sh

NAME = "fig8_angles_vs_friction"
COLORS = {"theta_max": "C0", "theta_sh": "C3"}
MARKERS = {"theta_max": "o", "theta_sh": "s"}
DILATANCY_MAX = 0.5
JITTER = {"phi": 1.6, "dilatancy": 0.012}  # x offset between per-beta symbols


def _point(row, case, kind: str) -> dict:
    details = row.details or {}
    bias = details.get("estimator_bias_deg") or {}
    values = [v for v in bias.values() if v is not None]
    return {
        "kind": kind,
        "row": row.name,
        "phi_deg": case.phi_deg,
        "dilatancy": case.dilatancy,
        "theory": row.theory,
        "estimate": row.measured,
        "ci": (row.ci_low, row.ci_high),
        "passed": row.passed,
        "tolerance": row.tolerance,
        "per_beta": {float(b): v for b, v in (details.get("per_beta") or {}).items()},
        "n_runs": details.get("n_runs"),
        "bias": (min(values), max(values)) if values else None,
    }


def reduce_rows(rows_by_case: dict) -> dict:
    """The measured points (primary estimator rows) and the other estimators' values."""
    points, others, bands = [], {}, {}
    for entry in rows_by_case.values():
        case = entry["case"]
        for kind in ("theta_max", "theta_sh"):
            for row in entry.get(kind, []):
                if row.estimator == "primary":
                    points.append(_point(row, case, kind))
                elif row.estimator == "permanent_band":
                    bands[row.name] = {
                        "persistence": row.measured,
                        "ci90": [row.ci_low, row.ci_high],
                        "band_formed": (row.details or {}).get("band_formed"),
                    }
                else:  # the family's secondary estimators and diagnostics
                    others[row.name] = {
                        "estimate": row.measured,
                        "ci90": [row.ci_low, row.ci_high],
                        "theory": row.theory,
                    }
    consistency = []
    for key, entry in rows_by_case.items():
        for row in entry.get("consistency", []):
            details = row.details or {}
            consistency.append(
                {
                    "row": row.name,
                    "case": key,
                    "ratio": row.measured,
                    "ci": (row.ci_low, row.ci_high),
                    "passed": row.passed,
                    "theta_max_deg": details.get("theta_max_deg"),
                    "theta_sh_deg": details.get("theta_sh_deg"),
                }
            )
    return {"points": points, "others": others, "bands": bands, "consistency": consistency}


def _draw_points(axis, points, x_of, jitter: float) -> None:
    for point in points:
        kind, x = point["kind"], x_of(point)
        color = COLORS[kind]
        betas = sorted(point["per_beta"])
        offsets = (np.arange(len(betas)) - 0.5 * (len(betas) - 1)) * jitter
        for offset, beta in zip(offsets, betas, strict=True):
            value = point["per_beta"][beta]
            if value is not None:
                axis.plot(
                    x + offset,
                    value,
                    MARKERS[kind],
                    ms=2.6,
                    mfc="none",
                    mew=0.6,
                    color=color,
                    alpha=0.8,
                )
        if point["bias"] is not None:
            low, high = point["theory"] + point["bias"][0], point["theory"] + point["bias"][1]
            axis.plot(
                [x, x],
                [low, high],
                "-",
                color="0.6",
                lw=3.0,
                alpha=0.6,
                solid_capstyle="butt",
                zorder=1,
            )
        if point["estimate"] is None:
            axis.annotate(
                "failed",
                (x, point["theory"]),
                xytext=(3, -8),
                textcoords="offset points",
                fontsize=5.5,
                color=color,
            )
            continue
        lo, hi = point["ci"]
        yerr = None if lo is None else [[point["estimate"] - lo], [hi - point["estimate"]]]
        axis.errorbar(
            x,
            point["estimate"],
            yerr=yerr,
            fmt=MARKERS[kind],
            color=color,
            ms=3.8,
            capsize=2,
            lw=0.9,
            mec="black",
            mew=0.4,
            zorder=5,
        )


def _draw_misaligned(axis, points, others, x_of, offset: float) -> None:
    """Open diamonds at theta_sh of the slip line rotated by each case's measured psi, ``offset``
    to the right of the estimate's error bar."""
    for point in points:
        row = others.get(f"{point['row']}_vs_misaligned_theory")
        if point["kind"] == "theta_sh" and row is not None and row["theory"] is not None:
            axis.plot(
                x_of(point) + offset,
                row["theory"],
                "D",
                ms=3.4,
                mfc="none",
                mew=0.7,
                color=COLORS["theta_sh"],
                zorder=6,
            )


#: Panel (c)'s data: the result tables of the two size studies, shipped as package data
#: (``mcepm.study_tables``, the ``studies/`` folder of the checkout): the periodic cell's final
#: reading (``studies/finite_size_theta_sh/plan.md``), the biaxial sample's three-size reading with
#: the exact model's N = 80 table, and the N = 80 table of the ``near_field`` backend that this
#: reading replaced (``studies/biaxial_theta_sh/plan.md``, its amendment: drawn, not read).
STUDY_TABLES = {
    "periodic": ("finite_size_theta_sh", "final_report.json"),
    "biaxial": ("biaxial_theta_sh", "three_size_report_exact.json"),
    "biaxial_also": ("biaxial_theta_sh", "biaxial_theta_sh_n80_near_field.json"),
}


def finite_size_points() -> dict | None:
    """Panel (c)'s data, read from the size studies' result tables (:data:`STUDY_TABLES`):
    ``{"periodic": the finite-size study's report, "biaxial": the biaxial size reading,
    "biaxial_also": [the near_field N = 80 size]}``, each size's ``path`` the shipped suite table
    it was read from; None when the tables are not installed (panels (a) and (b) only)."""
    from importlib import resources

    from mcepm.validation.suite.report import read_json
    from mcepm.validation.suite.tables import read_suite_rows

    try:
        shipped = resources.files("mcepm.study_tables")
    except ModuleNotFoundError:
        return None
    paths = {key: shipped.joinpath(study, name) for key, (study, name) in STUDY_TABLES.items()}
    if not all(path.is_file() for path in paths.values()):
        return None
    finite = {key: read_json(paths[key]) for key in ("periodic", "biaxial")}
    for key, report in finite.items():
        folder = shipped.joinpath(STUDY_TABLES[key][0])
        for size in report["sizes"]:
            # the report names its tables by their checkout paths when read: the shipped copy
            size["path"] = str(folder.joinpath(Path(size["path"]).name))
    finite["biaxial_also"] = read_suite_rows(
        [str(paths["biaxial_also"])], "theta_sh_biaxial_phi65", size_key="biaxial_n"
    )
    return finite


#: Horizontal shift of the biaxial points of panel (c), in 1/n (legibility only).
BIAXIAL_OFFSET = 0.0008


def _draw_finite_size(axis, finite) -> None:
    """Panel (c): theta_sh(1/n), periodic and biaxial, with the 1/n extrapolation."""
    from mcepm.validation.suite.tables import table_backend

    theory = theta_sh(65.0)
    x_max = 1.0 / 20.0
    axis.axhline(theory, color=COLORS["theta_sh"], lw=0.9, label=r"eq:thetaSH, $\phi = 65^\circ$")
    if finite is None:
        axis.text(
            0.5,
            0.5,
            "study tables not installed",
            transform=axis.transAxes,
            ha="center",
            fontsize=6,
        )
        return
    periodic, biaxial = finite["periodic"], finite["biaxial"]
    fit = periodic["inverse_n"]
    x = np.linspace(0.0, x_max, 50)
    if periodic["adequate"]:
        style = {
            "color": "0.35",
            "ls": "--",
            "label": r"periodic, $\theta_\infty + a/n$ (weighted)",
        }
    else:  # the study's rule 1: no extrapolated value; the fit is drawn, faint, as rejected
        p_value = fit["p_value"]
        style = {
            "color": "0.65",
            "ls": ":",
            "label": rf"periodic $a/n$ fit, rejected ($p = {p_value:.3f}$)",
        }
    axis.plot(x, fit["theta_inf"] + fit["slope"] * x, lw=0.7, **style)
    if periodic["adequate"]:
        low, high = fit["theta_inf_ci90"]
        axis.errorbar(
            [0.0],
            [fit["theta_inf"]],
            yerr=[[fit["theta_inf"] - low], [high - fit["theta_inf"]]],
            fmt="s",
            ms=3.4,
            mfc="white",
            mec="0.2",
            ecolor="0.2",
            elinewidth=0.8,
            capsize=1.5,
            zorder=5,
            label=r"periodic $\theta_\infty$, 90% CI",
        )
    # biaxial points drawn BIAXIAL_OFFSET to the right of their 1/n, so that a biaxial size equal
    # to a periodic one (N = n = 80) stays visible; sizes run with a named backend open
    for entry, marker, color, label, offset in (
        (periodic["sizes"], "s", COLORS["theta_sh"], r"periodic cell, $\beta$-avg.", 0.0),
        (
            biaxial["sizes"] + finite.get("biaxial_also", []),
            "^",
            "C2",
            "biaxial (free band)",
            BIAXIAL_OFFSET,
        ),
    ):
        for approximate in (False, True):
            sizes = [s for s in entry if (table_backend(s["path"]) != "exact") == approximate]
            if not sizes:
                continue
            axis.errorbar(
                [1.0 / s["n"] + offset for s in sizes],
                [s["estimate"] for s in sizes],
                yerr=[
                    [s["estimate"] - s["ci"][0] for s in sizes],
                    [s["ci"][1] - s["estimate"] for s in sizes],
                ],
                fmt=marker,
                ms=3.6,
                color=color,
                mfc="white" if approximate else color,
                mec="black",
                mew=0.4,
                elinewidth=0.8,
                capsize=1.5,
                zorder=6,
                label=f"{label}, near_field" if approximate else label,
            )
    axis.set_xlim(-0.003, x_max)
    axis.set_ylim(48.0, 66.0)  # the legend below the lowest interval (n = 160: 56.07)
    axis.set_xlabel(r"inverse resolution $1/n = h/W$")
    axis.set_ylabel(r"$\theta_{\rm sh}$ (deg)")
    axis.legend(loc="lower center", fontsize=5.0, frameon=False)


def _extrapolation_numbers(periodic: dict) -> dict:
    """The periodic study's theta_inf and its 90 % interval (None, None where its rule 1 rejects
    the 1/n fit) and the fit's chi^2 p-value, rounded for the figure's numbers."""
    fit = periodic["inverse_n"]
    adequate = periodic["adequate"]
    return {
        "theta_inf_deg": _rounded(fit["theta_inf"]) if adequate else None,
        "theta_inf_ci90": [_rounded(v) for v in fit["theta_inf_ci90"]] if adequate else None,
        "fit_p_value": _rounded(fit["p_value"]),
    }


def _cos2(theta_deg):
    return None if theta_deg is None else float(np.cos(2.0 * np.radians(theta_deg)))


def _cosine_error(value, ci):
    """Error-bar extents ``[[below], [above]]`` of ``value = cos 2theta`` for the interval ``ci``
    of theta (degrees), or None without one."""
    if None in ci:
        return None
    low, high = sorted(_cos2(theta) for theta in ci)
    return [[max(value - low, 0.0)], [max(high - value, 0.0)]]


def _draw_cosines(axis, points, consistency) -> None:
    """Panel (d): cos 2theta_sh against cos 2theta_max, every case with both angles (each from
    its own rows' runs, 90 % intervals mapped through cos 2theta), the paired estimates of the
    angle_consistency rows (both angles from the same runs), and the theory's line of slope 2."""
    x = np.linspace(-0.42, 0.02, 2)
    axis.plot(
        x,
        2.0 * x,
        color="0.2",
        lw=0.9,
        label=r"theory: $\cos 2\theta_{\rm sh} = "
        r"2\cos 2\theta_{\rm max}$",
    )
    by_case: dict = {}
    for point in points:
        by_case.setdefault((point["phi_deg"], point["dilatancy"]), {})[point["kind"]] = point
    for (phi, d), pair in sorted(by_case.items()):
        if "theta_max" not in pair or "theta_sh" not in pair:
            continue
        s = np.sin(np.radians(phi)) + d
        axis.plot(-s / 4.0, -s / 2.0, "x", color="0.35", ms=3.5, mew=0.7, zorder=4)
        tm, ts = pair["theta_max"], pair["theta_sh"]
        if tm["estimate"] is None or ts["estimate"] is None:
            continue
        cx, cy = _cos2(tm["estimate"]), _cos2(ts["estimate"])
        xerr, yerr = _cosine_error(cx, tm["ci"]), _cosine_error(cy, ts["ci"])
        axis.errorbar(
            cx,
            cy,
            xerr=xerr,
            yerr=yerr,
            fmt="o",
            ms=3.2,
            color="C4",
            mec="black",
            mew=0.4,
            elinewidth=0.7,
            capsize=1.2,
            zorder=5,
        )
        axis.annotate(
            rf"$\phi={phi:g}$" + (f", d={d:g}" if d else ""),
            (cx, cy),
            xytext=(3, 3),
            textcoords="offset points",
            fontsize=5.0,
        )
    for entry in consistency:
        cx, cy = _cos2(entry["theta_max_deg"]), _cos2(entry["theta_sh_deg"])
        if cx is not None and cy is not None:
            axis.plot(cx, cy, "D", ms=3.2, mfc="none", mew=0.7, color="C1", zorder=6)
    axis.set_xlim(-0.42, 0.02)
    axis.set_ylim(-0.85, 0.04)
    axis.set_xlabel(r"$\cos 2\theta_{\rm max}$")
    axis.set_ylabel(r"$\cos 2\theta_{\rm sh}$")
    handles = [
        Line2D([], [], color="0.2", lw=0.9, label=r"theory, slope 2"),
        Line2D([], [], marker="x", ls="none", color="0.35", ms=3.5, label="theory point"),
        Line2D(
            [],
            [],
            marker="o",
            ls="none",
            color="C4",
            mec="black",
            mew=0.4,
            ms=3.2,
            label="rows' estimates, 90% CI",
        ),
        Line2D(
            [],
            [],
            marker="D",
            ls="none",
            mfc="none",
            color="C1",
            ms=3.2,
            mew=0.7,
            label="same runs (paired)",
        ),
    ]
    axis.legend(
        handles=handles, loc="upper left", fontsize=5.0, frameon=False, bbox_to_anchor=(0.0, 0.9)
    )


def draw(reduced: dict):
    """(a) versus phi at d = 0, (b) versus d at phi = 65, (c) theta_sh against
    1/n, (d) cos 2theta_sh against cos 2theta_max."""
    points = reduced["points"]
    others = reduced.get("others", {})
    with styled():
        figure = new_canvas(2.4 * COLUMN_WIDTH_IN, 0.85 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(
            1,
            4,
            wspace=0.34,
            left=0.05,
            right=0.99,
            bottom=0.15,
            top=0.9,
            width_ratios=(1.0, 1.0, 0.8, 0.8),
        )
        friction, dilatancy = figure.add_subplot(grid[0]), figure.add_subplot(grid[1])
        finite = figure.add_subplot(grid[2])
        _draw_finite_size(finite, reduced.get("finite_size"))
        panel_label(finite, "(c)")
        cosines = figure.add_subplot(grid[3])
        _draw_cosines(cosines, reduced["points"], reduced.get("consistency", []))
        panel_label(cosines, "(d)")
        phi = np.linspace(0.0, 90.0, 181)
        friction.plot(
            phi,
            [theta_max(p) for p in phi],
            color=COLORS["theta_max"],
            lw=0.9,
            label=r"theory $\theta_{\rm max}$: $\cos 2\theta = -\sin\phi/4$",
        )
        friction.plot(
            phi,
            [theta_sh(p) for p in phi],
            color=COLORS["theta_sh"],
            lw=0.9,
            label=r"theory $\theta_{\rm sh}$: $\cos 2\theta = -\sin\phi/2$",
        )
        _draw_points(
            friction,
            [p for p in points if p["dilatancy"] == 0.0],
            lambda p: p["phi_deg"],
            JITTER["phi"],
        )
        _draw_misaligned(
            friction,
            [p for p in points if p["dilatancy"] == 0.0],
            others,
            lambda p: p["phi_deg"],
            2.5 * JITTER["phi"],
        )
        friction.set_xlim(-3.0, 92.0)
        friction.set_ylim(40.0, 75.0)
        friction.set_xlabel(r"local friction angle $\phi$ (deg), $d = 0$")
        friction.set_ylabel(r"angle from the extension axis (deg)")
        panel_label(friction, "(a)")

        d = np.linspace(0.0, DILATANCY_MAX, 101)
        dilatancy.plot(d, [theta_max(65.0, v) for v in d], color=COLORS["theta_max"], lw=0.9)
        dilatancy.plot(d, [theta_sh(65.0, v) for v in d], color=COLORS["theta_sh"], lw=0.9)
        _draw_points(
            dilatancy,
            [p for p in points if p["phi_deg"] == 65.0],
            lambda p: p["dilatancy"],
            JITTER["dilatancy"],
        )
        _draw_misaligned(
            dilatancy,
            [p for p in points if p["phi_deg"] == 65.0],
            others,
            lambda p: p["dilatancy"],
            2.5 * JITTER["dilatancy"],
        )
        dilatancy.set_xlim(-0.03, DILATANCY_MAX + 0.02)
        dilatancy.set_ylim(40.0, 75.0)
        dilatancy.set_xlabel(r"dilatancy $d = \epsilon_v^*/2\epsilon^*$, $\phi = 65^\circ$")
        panel_label(dilatancy, "(b)")
        for axis, x in ((friction, 65.0), (dilatancy, 0.0)):
            axis.plot(
                [x, x],
                [
                    data.PAPER_VALUES["theta_max_measured_deg"],
                    data.PAPER_VALUES["theta_sh_measured_deg"],
                ],
                "*",
                color="black",
                ms=5,
                mfc="gold",
                mew=0.4,
                zorder=6,
            )
        theory_handles, theory_labels = friction.get_legend_handles_labels()
        symbols = [
            Line2D(
                [],
                [],
                marker=MARKERS["theta_max"],
                color=COLORS["theta_max"],
                mec="black",
                mew=0.4,
                ms=3.8,
                lw=0.9,
                label=r"$\theta_{\rm max}$ measured, 90% CI",
            ),
            Line2D(
                [],
                [],
                marker=MARKERS["theta_sh"],
                color=COLORS["theta_sh"],
                mec="black",
                mew=0.4,
                ms=3.8,
                lw=0.9,
                label=r"$\theta_{\rm sh}$ measured, 90% CI",
            ),
            Line2D(
                [],
                [],
                marker="o",
                ls="none",
                mfc="none",
                color="0.3",
                ms=2.6,
                mew=0.6,
                label=r"one loading angle $\beta$ alone",
            ),
            Line2D([], [], color="0.6", lw=3.0, alpha=0.6, label="theory + estimator bias bracket"),
            Line2D(
                [],
                [],
                marker="*",
                ls="none",
                color="black",
                mfc="gold",
                ms=5,
                mew=0.4,
                label="paper (measured)",
            ),
            Line2D(
                [],
                [],
                marker="D",
                ls="none",
                mfc="none",
                color=COLORS["theta_sh"],
                ms=3.4,
                mew=0.7,
                label=r"slip line rotated by measured $\psi$",
            ),
        ]
        friction.legend(
            theory_handles,
            theory_labels,
            loc="upper left",
            fontsize=5.3,
            frameon=False,
            bbox_to_anchor=(0.08, 1.0),
        )
        dilatancy.legend(handles=symbols, loc="lower right", fontsize=5.0, frameon=False)
        n = reduced.get("mesh_n")
        figure.suptitle(
            rf"validation-suite runs ({reduced['suite_preset']} preset, n = {n}, "
            rf"$p = 8\,\bar c$), angles $\beta$-averaged in the loading frame",
            fontsize=7,
            y=0.985,
        )
    return figure


def _rounded(value, digits: int = 3):
    return None if value is None else round(float(value), digits)


def numbers(reduced: dict) -> dict:
    """The angle-vs-phi points (degrees) next to the theory and the paper."""
    points = {}
    for p in reduced["points"]:
        points[p["row"]] = {
            "phi_deg": p["phi_deg"],
            "dilatancy": p["dilatancy"],
            "theory_deg": _rounded(p["theory"]),
            "measured_deg": _rounded(p["estimate"]),
            "ci90_deg": [_rounded(v) for v in p["ci"]],
            "measured_minus_theory_deg": (
                None if p["estimate"] is None else _rounded(p["estimate"] - p["theory"])
            ),
            "per_beta_deg": {f"{b:g}": _rounded(v) for b, v in sorted(p["per_beta"].items())},
            "estimator_bias_bracket_deg": None
            if p["bias"] is None
            else [_rounded(v) for v in p["bias"]],
            "suite_passed": p["passed"],
            "suite_tolerance_deg": p["tolerance"],
        }
    finite = reduced.get("finite_size")
    finite_numbers = (
        None
        if finite is None
        else {
            "periodic": {
                "sizes": {
                    s["n"]: [_rounded(s["estimate"])] + [_rounded(v) for v in s["ci"]]
                    for s in finite["periodic"]["sizes"]
                },
                # the study's extrapolation, None when its rule 1 rejects the 1/n fit
                **_extrapolation_numbers(finite["periodic"]),
                "verdict": finite["periodic"]["verdict"],
                "basis": finite["periodic"]["basis"],
            },
            "biaxial": {
                "sizes": {
                    s["n"]: [_rounded(s["estimate"])] + [_rounded(v) for v in s["ci"]]
                    for s in finite["biaxial"]["sizes"]
                },
                "verdict": finite["biaxial"]["verdict"],
                "difference_deg": _rounded(finite["biaxial"]["difference"]),
                # near_field tables of sizes read with the exact model (drawn open, not read)
                "near_field_also": {
                    s["n"]: [_rounded(s["estimate"])] + [_rounded(v) for v in s["ci"]]
                    for s in finite.get("biaxial_also", [])
                },
            },
        }
    )
    return {
        "suite_preset": reduced["suite_preset"],
        "mesh_n": reduced.get("mesh_n"),
        "finite_size_theta_sh": finite_numbers,
        "points": points,
        "angle_consistency": {
            c["row"]: {
                "ratio": _rounded(c["ratio"]),
                "ci90": [_rounded(v) for v in c["ci"]],
                "suite_passed": c["passed"],
                "theta_max_deg": _rounded(c["theta_max_deg"]),
                "theta_sh_deg": _rounded(c["theta_sh_deg"]),
            }
            for c in reduced.get("consistency", [])
        },
        "other_estimators": {
            k: {
                "estimate_deg": _rounded(v["estimate"]),
                "ci90": [_rounded(c) for c in v["ci90"]],
                "theory_deg": _rounded(v["theory"]),
            }
            for k, v in sorted(reduced["others"].items())
        },
        "permanent_band": {
            k: {
                "persistence": _rounded(v["persistence"]),
                "ci90": [_rounded(c) for c in v["ci90"]],
                "band_formed": v["band_formed"],
            }
            for k, v in sorted(reduced["bands"].items())
        },
        "paper_deg": {
            "theta_max_phi65": data.PAPER_VALUES["theta_max_measured_deg"],
            "theta_sh_phi65": data.PAPER_VALUES["theta_sh_measured_deg"],
        },
        "estimators": {
            "theta_max": "far-field harmonic kmax = 2 fit of connected lag-0 C, "
            "r^2-weighted, 4h <= r < L/4, window [0.25, 1] eps_y",
            "theta_sh": "two-Gaussian fit (45-135 deg) of mirror-symmetrised "
            "S(theta), 3h <= r < L/4, windows >= 2 eps_y",
        },
    }


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    rows = data.suite_angle_rows(preset, cache, workers=workers, memo=memo)
    reduced = reduce_rows(rows)
    suite = data.suite_preset(preset)
    reduced.update(suite_preset=suite.name, mesh_n=suite.n, finite_size=finite_size_points())
    files = save_figure(
        draw(reduced),
        out_dir,
        NAME,
        {
            "preset": preset,
            "suite_preset": suite.name,
            "suite_n": suite.n,
            "families": list(data.ANGLE_FAMILIES),
            "run_hashes": [parameters_hash(spec.parameters) for spec in data.suite_specs(preset)],
        },
    )
    return {"files": [str(f) for f in files], "numbers": numbers(reduced)}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig8_angles_vs_friction.{pdf,png}`` in ``--out``; returns the paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
