"""Paper Fig. 1: far-field changes of (a) sigma, (b) p, (c) f_y around a shear transformation.

Theory only (``mcepm.theory``): ``mu/K = 1/2``, ``phi = 65 deg``, unit transformation at the origin
(extension along x). Red = increase, blue = decrease, as in the paper; panel (c) marks theta_max.
The fields decay as 1/r^2, so colours use a symmetric-log scale. Run ``python -m
mcepm.paper_figs.fig1_far_fields --out DIR``; nothing runs at import.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from matplotlib.colors import SymLogNorm

from mcepm.paper_figs.style import new_figure, save_figure, styled
from mcepm.theory import eshelby_far_field, theta_max, yield_perturbation

NAME = "fig1_far_fields"
PARAMETERS = {
    "mu": 1.0,
    "K": 2.0,
    "phi_deg": 65.0,
    "eps_star": 1.0,
    "area": 1.0,
    "half_width": 1.0,
    "pixels": 401,
}


def far_field_maps(parameters: dict = PARAMETERS) -> dict[str, np.ndarray]:
    """Maps ``(pixels, pixels)`` of ``dsigma``, ``dp``, ``dfy`` on the square ``[-w, w]^2``.

    The pixel at the origin (singular) is set to 0. Also returns the axis coordinates ``x``.
    """
    half_width, pixels = parameters["half_width"], parameters["pixels"]
    axis = np.linspace(-half_width, half_width, pixels)
    x, y = np.meshgrid(axis, axis, indexing="xy")
    origin = (x == 0) & (y == 0)
    x_safe = np.where(origin, 1.0, x)
    moduli = {
        "mu": parameters["mu"],
        "K": parameters["K"],
        "eps_star": parameters["eps_star"],
        "area": parameters["area"],
    }
    dp, dsigma, _ = eshelby_far_field(x_safe, y, **moduli)
    dfy = yield_perturbation(x_safe, y, phi_deg=parameters["phi_deg"], **moduli)
    return {
        "x": axis,
        **{
            k: np.where(origin, 0.0, v) for k, v in {"dsigma": dsigma, "dp": dp, "dfy": dfy}.items()
        },
    }


def draw(maps: dict[str, np.ndarray], parameters: dict = PARAMETERS):
    """The three-panel figure; returns the matplotlib figure."""
    with styled():
        figure, axes = new_figure(3, 1, aspect=1.0)
        extent = [maps["x"][0], maps["x"][-1], maps["x"][0], maps["x"][-1]]
        scale = (
            2 * parameters["mu"] * parameters["eps_star"] / (1 + parameters["mu"] / parameters["K"])
        )
        norm = SymLogNorm(
            linthresh=scale * parameters["area"] / (np.pi * 0.5**2),
            vmin=-scale * 10,
            vmax=scale * 10,
        )
        panels = [
            ("dsigma", r"(a) $\delta\sigma$"),
            ("dp", r"(b) $\delta p$"),
            ("dfy", r"(c) $\delta f_y$, lines at $\theta_{\rm max}$"),
        ]
        for axis, (key, label) in zip(axes[0], panels, strict=True):
            image = axis.imshow(maps[key], origin="lower", extent=extent, norm=norm, cmap="RdBu_r")
            axis.set_title(label, loc="left")
            axis.set_xticks([])
            axis.set_yticks([])
        angle = theta_max(parameters["phi_deg"])
        reach = maps["x"][-1]
        panel_c = axes[0][2]
        for direction in (angle, 180.0 - angle, 180.0 + angle, 360.0 - angle):
            radians = np.radians(direction)
            panel_c.plot([0, reach * np.cos(radians)], [0, reach * np.sin(radians)], "k-", lw=0.8)
        panel_c.plot([0, 0.5 * reach], [0, 0], "k-", lw=0.8)
        arc = np.radians(np.linspace(0.0, angle, 50))
        panel_c.plot(0.2 * reach * np.cos(arc), 0.2 * reach * np.sin(arc), "k-", lw=0.8)
        panel_c.text(
            0.3 * reach,
            0.08 * reach,
            rf"${angle:.1f}^\circ$",
            fontsize=7,
            color="white",
            bbox={"facecolor": "black", "pad": 1.5, "lw": 0},
        )
        panel_c.set_xlim(extent[:2])
        panel_c.set_ylim(extent[2:])
        figure.colorbar(image, ax=list(axes[0]), shrink=0.8, label="change (symlog scale)")
        return figure


def produce(out_dir, **_ignored) -> dict:
    """Make the figure (theory only: presets and caches do not apply); returns ``{"files": [...],
    "numbers": {...}}`` for the summary."""
    files = save_figure(draw(far_field_maps(PARAMETERS), PARAMETERS), out_dir, NAME, PARAMETERS)
    return {
        "files": [str(f) for f in files],
        "numbers": {
            "phi_deg": PARAMETERS["phi_deg"],
            "mu_over_K": PARAMETERS["mu"] / PARAMETERS["K"],
            "theta_max_deg": round(theta_max(PARAMETERS["phi_deg"]), 3),
        },
    }


def main(argv: list[str] | None = None) -> list[Path]:
    """Compute, draw and save ``fig1_far_fields.{pdf,png}`` into ``--out`` (default ``figures``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output folder")
    arguments = parser.parse_args(argv)
    return [Path(f) for f in produce(arguments.out)["files"]]


if __name__ == "__main__":
    for written in main():
        print(written)
