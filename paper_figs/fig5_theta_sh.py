"""Paper Fig. 5: (a) the band angle theta_sh vs eps/eps_y with the theory line; (b-e) S(theta) at
eps/eps_y = 1.4, 1.6, 2.5, 3.7 with their two-Gaussian fits (p = 8 c_bar, phi = 65 deg).

``S(theta)`` is the validation suite's: the loading-frame annulus mean (``3 h <= r < L/4``, 72
bins) of the realisation-average ``S(r)`` of each loading angle ``beta``, averaged over the betas
and mirror-symmetrised (:func:`mcepm.validation.observables.structure_profile`), of the event
starts in ``[eps_c - 0.1, eps_c + 0.1) eps_y`` (``eps_y`` each run's own measured
``sigma_peak / 2 mu``). It is drawn divided by the zero lag ``S(0)`` (the density variance, beta
averaged the same way). ``theta_sh`` is the mirror-pair angle of the two-Gaussian fit on 45-135 deg
(:func:`mcepm.validation.observables.peak_fit.fit_two_peaks`); the dashed red curves are those fits
(drawn on their 45-135 deg window), the grey lines the theory's ``theta_sh`` and ``180 - theta_sh``.

(a) Filled symbols: ``theta_sh`` of the beta average per window with its 90 % bootstrap interval
over runs, stratified by beta (:func:`mcepm.validation.observables.theta_sh_measurement`, one
window at a time); open symbols: the same fit on each loading angle's runs alone (the periodic box
quantises band directions at a given beta, so these scatter by several degrees). Lines: the
theory's ``theta_sh`` (dashed) and, for reference, ``theta_max`` (dash-dotted). The dotted vertical
line is the mean strain of the stress peak. The runs: loading angles ``fig5_betas`` of
:mod:`mcepm.paper_figs.data` (the paper does not average over loading angles).

Run ``python -m mcepm.paper_figs.fig5_theta_sh --out DIR [--preset quick|paper] [--cache DIR]``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mcepm.paper_figs import data, reduce
from mcepm.paper_figs.style import COLUMN_WIDTH_IN, new_canvas, panel_label, save_figure, styled
from mcepm.theory import theta_max, theta_sh
from mcepm.validation.observables.peak_fit import fit_two_peaks
from mcepm.validation.observables.theta_sh import structure_profile, theta_sh_measurement

NAME = "fig5_theta_sh"
PROFILE_STRAINS = (1.4, 1.6, 2.5, 3.7)  # eps/eps_y of panels (b-e)
BETA_MARKERS = ("s", "^", "D", "v", "<", ">")
N_BOOT_WINDOW = 100  # per-window intervals (coarse: each resample is a curve fit; the pooled
# late value uses the suite preset's n_boot)


def _measurement(m) -> dict:
    low, high = m.ci
    return {
        "estimate": m.estimate,
        "ci": [low, high],
        "per_beta": dict(m.per_beta),
        "n_runs": m.n_runs,
    }


def reduce_runs(
    analyses: list, rng: np.random.Generator, *, n_boot: int = N_BOOT_WINDOW, n_boot_late: int = 400
) -> dict:
    """theta_sh per window (beta average with interval, per beta), the pooled late theta_sh,
    the S(theta) profiles and fits of panels (b-e)."""
    settings = data.ANALYSIS
    missing = [c for c in PROFILE_STRAINS if c not in settings.s_centres_frac]
    if missing:
        raise ValueError(f"the analysis has no S window at {missing} eps_y")
    windows = {}
    for centre in settings.s_centres_frac:
        if not any(centre in a.s_maps for a in analyses):
            continue
        windows[centre] = _measurement(
            theta_sh_measurement(analyses, rng, settings=settings, centres=[centre], n_boot=n_boot)
        )
    late = theta_sh_measurement(analyses, rng, settings=settings, n_boot=n_boot_late)
    profiles = []
    for centre in PROFILE_STRAINS:
        entry = {"strain_over_eps_y": centre}
        if any(centre in a.s_maps for a in analyses):
            try:
                theta, profile, per_beta = structure_profile(analyses, [centre], settings=settings)
            except ValueError as error:  # the annulus does not fit a tiny mesh
                entry["profile_error"] = str(error)
                profiles.append(entry)
                continue
            s0 = reduce.zero_lag(analyses, centre)
            entry.update(
                theta=theta,
                profile=profile / s0,
                per_beta={b: p / s0 for b, p in per_beta.items()},
                s0=s0,
            )
            try:
                entry["fit"] = fit_two_peaks(theta, profile / s0)
            except ValueError as error:  # FitFailedError is a ValueError
                entry["fit_error"] = str(error)
        profiles.append(entry)
    first = analyses[0]
    phi, dilatancy = first.case["phi_deg"], first.case["dilatancy"]
    peak = [a.summary.peak_strain_over_eps_y for a in analyses]
    return {
        "analyses": analyses,
        "windows": windows,
        "late": _measurement(late),
        "late_windows": late.details.get("windows_frac"),
        "profiles": profiles,
        "betas": sorted({a.beta_deg for a in analyses}),
        "case": first.case,
        "phi_deg": phi,
        "dilatancy": dilatancy,
        "peak_strain_over_eps_y": float(np.mean(peak)),
        "theta_sh_theory": theta_sh(phi, dilatancy),
        "theta_max_theory": theta_max(phi, dilatancy),
        "n_boot": n_boot,
        "n_boot_late": n_boot_late,
    }


def draw(reduced: dict):
    """(a) on the left, the four profiles in a 2x2 block on the right."""
    betas = reduced["betas"]
    sh, mx = reduced["theta_sh_theory"], reduced["theta_max_theory"]
    with styled():
        figure = new_canvas(2 * COLUMN_WIDTH_IN, 0.95 * COLUMN_WIDTH_IN)
        grid = figure.add_gridspec(
            2,
            4,
            width_ratios=(1.0, 1.0, 0.9, 0.9),
            wspace=0.32,
            hspace=0.38,
            left=0.07,
            right=0.99,
            bottom=0.13,
            top=0.93,
        )
        angle = figure.add_subplot(grid[:, :2])
        angle.axhline(
            sh,
            color="black",
            ls="--",
            lw=0.8,
            label=rf"theory $\theta_{{\rm sh}} = {sh:.1f}^\circ$",
        )
        angle.axhline(
            mx, color="0.5", ls="-.", lw=0.8, label=rf"theory $\theta_{{\rm max}} = {mx:.1f}^\circ$"
        )
        angle.axhline(45.0, color="0.8", ls=":", lw=0.6)
        angle.axvline(reduced["peak_strain_over_eps_y"], color="0.6", ls=":", lw=0.7)
        angle.text(
            reduced["peak_strain_over_eps_y"],
            0.02,
            " stress peak",
            fontsize=5.5,
            color="0.4",
            transform=angle.get_xaxis_transform(),
            ha="left",
            va="bottom",
        )
        centres = sorted(reduced["windows"])
        spread = 0.025 * (len(betas) - 1)
        for index, beta in enumerate(betas):
            offset = -spread + 0.05 * index
            xs = [
                c + offset
                for c in centres
                if reduced["windows"][c]["per_beta"].get(beta) is not None
            ]
            ys = [
                reduced["windows"][c]["per_beta"][beta]
                for c in centres
                if reduced["windows"][c]["per_beta"].get(beta) is not None
            ]
            angle.plot(
                xs,
                ys,
                BETA_MARKERS[index % len(BETA_MARKERS)],
                ms=2.8,
                mfc="none",
                mew=0.6,
                color=f"C{index + 1}",
                label=rf"$\beta = {beta:g}^\circ$ alone",
            )
        xs, ys, low, high = [], [], [], []
        for c in centres:
            w = reduced["windows"][c]
            if w["estimate"] is None:
                continue
            xs.append(c)
            ys.append(w["estimate"])
            lo, hi = w["ci"]
            low.append(w["estimate"] - lo if lo is not None else 0.0)
            high.append(hi - w["estimate"] if hi is not None else 0.0)
        angle.errorbar(
            xs,
            ys,
            yerr=[low, high],
            fmt="o",
            color="black",
            ms=3.5,
            capsize=2,
            lw=0.8,
            label=rf"$\beta$ average, 90% CI ({len(reduced['analyses'])} runs)",
            zorder=5,
        )
        angle.set_xlabel(r"$\epsilon/\epsilon_y$ (window centre, width $0.2\,\epsilon_y$)")
        angle.set_ylabel(r"$\theta_{\rm sh}$ (deg, from the extension axis)")
        angle.set_ylim(40.0, 75.0)
        angle.set_xlim(1.0, max(centres + [3.7]) + 0.2)
        angle.legend(loc="upper left", fontsize=5.5, frameon=False, ncol=2)
        case = reduced["case"]
        angle.set_title(
            rf"$p = {case['pressure']:g}\,\bar c$, $\phi = {reduced['phi_deg']:g}^\circ$, "
            f"n = {case['n']}",
            fontsize=7,
            loc="right",
        )
        panel_label(angle, "(a)", y=0.03, va="bottom")
        for letter, entry, cell in zip(
            "bcde", reduced["profiles"], ((0, 2), (0, 3), (1, 2), (1, 3)), strict=True
        ):
            axis = figure.add_subplot(grid[cell])
            axis.set_xlim(0.0, 180.0)
            axis.set_xticks([0, 45, 90, 135, 180])
            axis.tick_params(labelsize=5.5)
            panel_label(
                axis,
                rf"({letter}) $\epsilon/\epsilon_y = {entry['strain_over_eps_y']:g}$",
                fontsize=5.5,
            )
            if "theta" not in entry:
                axis.text(
                    0.5,
                    0.5,
                    "annulus empty" if "profile_error" in entry else "not reached",
                    transform=axis.transAxes,
                    ha="center",
                    va="center",
                    fontsize=6,
                    color="0.4",
                )
                continue
            theta = entry["theta"]
            for angle_deg in (sh, 180.0 - sh):
                axis.axvline(angle_deg, color="0.7", lw=0.5)
            axis.plot(theta, entry["profile"], "o", ms=1.3, color="black")
            if "fit" in entry:
                fit = entry["fit"]
                fine = np.linspace(fit.window_deg[0], fit.window_deg[1], 300)
                axis.plot(
                    fine,
                    fit.curve(fine),
                    "--",
                    color="red",
                    lw=0.8,
                )
                axis.text(
                    0.97,
                    0.96,
                    rf"${fit.theta_sh_deg:.1f}^\circ$",
                    transform=axis.transAxes,
                    ha="right",
                    va="top",
                    fontsize=6,
                    color="red",
                )
            else:
                axis.text(
                    0.97,
                    0.96,
                    "fit fails",
                    transform=axis.transAxes,
                    ha="right",
                    va="top",
                    fontsize=6,
                    color="red",
                )
            low, high = axis.get_ylim()
            axis.set_ylim(low, high + 0.25 * (high - low))  # room for the label and the angle
            if cell[0] == 1:
                axis.set_xlabel(r"$\theta$ (deg)", fontsize=6)
            if cell[1] == 3:
                axis.set_ylabel(r"$S(\theta)/S(0)$", fontsize=6)
                axis.yaxis.set_label_position("right")
                axis.yaxis.tick_right()
    return figure


def _rounded(value, digits: int = 3):
    return None if value is None else round(float(value), digits)


def numbers(reduced: dict) -> dict:
    """The key numbers shown (degrees, loading frame)."""

    def entry(m):
        return {
            "estimate_deg": _rounded(m["estimate"]),
            "ci90_deg": [_rounded(v) for v in m["ci"]],
            "per_beta_deg": {f"{b:g}": _rounded(v) for b, v in m["per_beta"].items()},
            "n_runs": m["n_runs"],
        }

    return {
        "mesh_n": reduced["case"]["n"],
        "phi_deg": reduced["phi_deg"],
        "betas_deg": reduced["betas"],
        "n_runs": len(reduced["analyses"]),
        "theta_sh_by_window": {f"{c:g}": entry(m) for c, m in sorted(reduced["windows"].items())},
        "theta_sh_late": dict(entry(reduced["late"]), windows_over_eps_y=reduced["late_windows"]),
        "profile_fits": {
            f"{p['strain_over_eps_y']:g}": (
                {
                    "theta_sh_deg": _rounded(p["fit"].theta_sh_deg),
                    "theta_1_deg": _rounded(p["fit"].lower.center_deg),
                    "theta_2_deg": _rounded(p["fit"].upper.center_deg),
                    "width_deg": [
                        _rounded(p["fit"].lower.width_deg),
                        _rounded(p["fit"].upper.width_deg),
                    ],
                }
                if "fit" in p
                else {"error": p.get("fit_error", p.get("profile_error", "window not reached"))}
            )
            for p in reduced["profiles"]
        },
        "peak_strain_over_eps_y": _rounded(reduced["peak_strain_over_eps_y"], 4),
        "theta_sh_theory_deg": _rounded(reduced["theta_sh_theory"]),
        "theta_max_theory_deg": _rounded(reduced["theta_max_theory"]),
        "theta_sh_paper_deg": data.PAPER_VALUES["theta_sh_measured_deg"],
        "bootstrap": {
            "n_boot_window": reduced["n_boot"],
            "n_boot_late": reduced["n_boot_late"],
            "level": 0.9,
            "stratified_by": "beta",
        },
    }


def produce(out_dir, *, preset: str = "quick", cache=None, workers: int = 2, memo=None) -> dict:
    """Make the figure; returns ``{"files": [...], "numbers": {...}}`` for the summary."""
    analyses = data.fig5_analyses(preset, cache, workers=workers, memo=memo)
    suite = data.suite_preset(preset)
    rng = np.random.default_rng([suite.seed, 5])
    reduced = reduce_runs(
        analyses, rng, n_boot=min(N_BOOT_WINDOW, suite.n_boot), n_boot_late=suite.n_boot
    )
    files = save_figure(
        draw(reduced),
        out_dir,
        NAME,
        {
            "preset": preset,
            "profile_strains_over_eps_y": PROFILE_STRAINS,
            "betas": reduced["betas"],
            "run_labels": [a.label for a in analyses],
        },
    )
    return {"files": [str(f) for f in files], "numbers": numbers(reduced)}


def main(argv: list[str] | None = None) -> list[Path]:
    """Command line: make ``fig5_theta_sh.{pdf,png}`` in ``--out``; returns the written paths."""
    return data.script_main(produce, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    for written in main():
        print(written)
