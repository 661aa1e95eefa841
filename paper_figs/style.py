"""Shared figure style and the one way figures are saved (PDF + PNG, atomic, with provenance)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # figures are files, never windows
import matplotlib.pyplot as plt  # noqa: E402  (backend must be chosen first)
import numpy as np  # noqa: E402

from mcepm.common import atomic_output_path, provenance  # noqa: E402

#: rcParams shared by every paper figure (single-column PRE width is 8.6 cm).
STYLE = {
    "font.size": 8,
    "axes.titlesize": 8,
    "axes.labelsize": 8,
    "legend.fontsize": 7,
    "xtick.labelsize": 7,
    "ytick.labelsize": 7,
    "figure.dpi": 150,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "image.cmap": "RdBu_r",  # the paper: red = increase, blue = decrease
}
COLUMN_WIDTH_IN = 8.6 / 2.54


def styled():
    """Context in which every artist is created with the shared style (use around drawing code:
    font sizes are fixed when a text is created, not when the figure is saved)."""
    return plt.rc_context(STYLE)


def panel_label(axis, text: str, x: float = 0.02, y: float = 0.97, **kwargs):
    """The paper's panel label: white bold text on a black box, at axes fraction ``(x, y)``."""
    options = {
        "transform": axis.transAxes,
        "ha": "left",
        "va": "top",
        "color": "white",
        "fontweight": "bold",
        "fontsize": 7,
        "bbox": {"facecolor": "black", "pad": 1.2, "lw": 0},
        "zorder": 10,
    }
    options.update(kwargs)
    return axis.text(x, y, text, **options)


def new_canvas(width_in: float = 2 * COLUMN_WIDTH_IN, height_in: float = COLUMN_WIDTH_IN):
    """An empty figure in the shared style (lay it out with ``figure.add_gridspec``)."""
    with styled():
        return plt.figure(figsize=(width_in, height_in))


def new_figure(
    ncols: int = 1, nrows: int = 1, *, width_in: float = 2 * COLUMN_WIDTH_IN, aspect: float = 1.0
):
    """A figure with ``nrows x ncols`` axes in the shared style; returns ``(figure, axes)``."""
    with plt.rc_context(STYLE):
        figure, axes = plt.subplots(
            nrows, ncols, figsize=(width_in, width_in * aspect * nrows / ncols), squeeze=False
        )
    return figure, axes


def save_figure(figure, out_dir: str | Path, name: str, parameters: dict) -> list[Path]:
    """Write ``name.pdf`` and ``name.png`` into ``out_dir`` atomically, with provenance metadata.

    The PDF carries the provenance record in its ``Subject``/``Keywords``; the PNG as text chunks.
    Returns the written paths. The figure is closed afterwards.
    """
    record = provenance(parameters)
    written = []
    for suffix in ("pdf", "png"):
        path = Path(out_dir) / f"{name}.{suffix}"
        if suffix == "pdf":
            metadata = {
                "Title": name,
                "Subject": record["parameters"],
                "Keywords": "; ".join(f"{k}={v}" for k, v in record.items() if k != "parameters"),
                "Creator": f"mcepm {record['mcepm_version']}",
            }
        else:
            metadata = {"Title": name, **record}
        with plt.rc_context(STYLE), atomic_output_path(path) as temporary:
            figure.savefig(temporary, format=suffix, metadata=metadata)
        written.append(path)
    plt.close(figure)
    return written


def lag_map(axis, values, x, y, limit: float) -> list[float]:
    """Draw a centred lag map ``values[iy, ix]`` at lags ``(x[ix], y[iy])`` (evenly spaced) on a
    diverging colour scale ``+-limit`` (red positive), each value on its own pixel; returns the
    image's extent ``[x0, x1, y0, y1]`` (pixel edges)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    step_x, step_y = x[1] - x[0], y[1] - y[0]
    extent = [x[0] - step_x / 2, x[-1] + step_x / 2, y[0] - step_y / 2, y[-1] + step_y / 2]
    axis.imshow(
        values,
        origin="lower",
        extent=extent,
        cmap="RdBu_r",
        vmin=-limit,
        vmax=limit,
        interpolation="nearest",
    )
    return extent


def frame_lag_map(axis, extent, circles=()) -> None:
    """Finish a :func:`lag_map` panel after its lines: dotted circles at the lags ``circles``
    (radii), the view cut to ``extent``, equal aspect, no ticks."""
    turn = np.linspace(0.0, 2 * np.pi, 200)
    for radius in circles:
        axis.plot(radius * np.cos(turn), radius * np.sin(turn), ":", color="0.3", lw=0.6)
    axis.set_xlim(extent[:2])
    axis.set_ylim(extent[2:])
    axis.set_aspect("equal")
    axis.set_xticks([])
    axis.set_yticks([])


def angle_lines(axis, angle_deg: float, reach: float, *, mirror: bool = True, **kwargs) -> None:
    """Lines through the origin of a loading-frame map at ``angle_deg`` from its x axis (the
    extension axis), and at ``180 - angle_deg`` with ``mirror``; ``reach`` is the half length."""
    options = {"color": "black", "lw": 0.7}
    options.update(kwargs)
    for angle in (angle_deg, 180.0 - angle_deg) if mirror else (angle_deg,):
        t = np.radians(angle)
        axis.plot(
            [-reach * np.cos(t), reach * np.cos(t)],
            [-reach * np.sin(t), reach * np.sin(t)],
            **options,
        )
        options.pop("label", None)
