"""Measuring inside a sample with edges: the window, its raster, and correlations without wrap.

A biaxial sample (``mesh.geometry = "biaxial"``) is not periodic, so its maps are taken inside a
**window**: the sample less a boundary layer of ``margin`` on every side (default
:data:`BIAXIAL_MARGIN_H` element sizes; why that width is said there).

* :class:`MeasurementWindow` -- the window ``[x0, x1) x [y0, y1)``, the elements whose centroids
  lie in it, and a regular raster of it (cells of about ``h / cells_per_h``); every cell takes the
  element whose centroid is nearest (no periodic image), like the periodic
  :class:`~mcepm.validation.observables.density.NearestElementMap`; events are counted for the
  elements inside.
* :func:`window_correlation` -- ``C(r) = sum_r' a(r') b(r' + r) / N(r)`` with both fields
  zero-padded to twice the window (no wrap) and ``N(r)`` the number of cell pairs at lag ``r``
  that both lie in the window (the window's own overlap count); ``connected`` subtracts each
  field's window mean first. Maps are centred like the periodic ones (zero lag at
  ``[ny_pad // 2, nx_pad // 2]``, lags up to the window size) and feed the same angular
  estimators.

Arrays: fields ``(ny, nx)`` indexed ``[iy, ix]``; cell ``(iy, ix)`` centred at
``(x0 + (ix + 1/2) dx, y0 + (iy + 1/2) dy)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from mcepm.validation._checks import finite_array, int_at_least, positive_float
from mcepm.validation.observables.correlation import CorrelationMap

#: Width, in element sizes h, of the boundary layer left out of every biaxial measurement. Why
#: 4 h: elements within about 2 h of a side are the mesh's boundary layer (their self-response and
#: stress are set by the platen or membrane condition, not the bulk), and the estimators' annuli
#: start at 3-4 h, so with a 4 h margin every counted event sits at least 4 h inside. Changeable
#: (``AnalysisSettings.window_margin_h``) to show whether a row depends on it.
BIAXIAL_MARGIN_H = 4.0

#: Lags whose overlap is below this fraction of the window's cells are set to 0 (too few pairs;
#: the estimators' annuli stop at a quarter of the window, where the overlap is >= 56 %).
MIN_OVERLAP_FRACTION = 0.05


@dataclass(frozen=True, eq=False)
class MeasurementWindow:
    """A rectangle inside the sample and its raster.

    Attributes
    ----------
    bounds : tuple ``(x0, y0, x1, y1)``
    index : ndarray of int64 ``(ny, nx)``
        Nearest element (global id) of each cell centre.
    inside : bool ndarray ``(n_el,)``
        Elements whose centroid lies in the window.
    h : float
        Element size of the mesh.
    """

    bounds: tuple[float, float, float, float]
    index: np.ndarray
    inside: np.ndarray
    h: float

    @classmethod
    def build(
        cls,
        centroids: np.ndarray,
        sample: tuple[float, float],
        h: float,
        *,
        margin: float,
        cells_per_h: int = 4,
    ) -> "MeasurementWindow":
        """The window of a ``sample = (W, H)`` less ``margin`` on every side.

        ``centroids (n_el, 2)`` of the mesh; ``h`` its element size; cells of side about
        ``h / cells_per_h``.
        """
        points = finite_array("centroids", centroids, 2)
        if len(sample) != 2:
            raise ValueError(f"sample must be (width, height), got {sample!r}")
        width, height = (
            positive_float("sample width", sample[0]),
            positive_float("sample height", sample[1]),
        )
        h = positive_float("h", h)
        if (
            isinstance(margin, bool)
            or not isinstance(margin, (int, float))
            or not margin >= 0.0
            or 2 * margin >= min(width, height)
        ):
            raise ValueError(
                f"margin must lie in [0, {min(width, height) / 2:g}) for a "
                f"{width:g} x {height:g} sample, got {margin!r}"
            )
        k = int_at_least("cells_per_h", cells_per_h, 1)
        x0, y0, x1, y1 = margin, margin, width - margin, height - margin
        nx, ny = max(round(k * (x1 - x0) / h), 2), max(round(k * (y1 - y0) / h), 2)
        xc = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        yc = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        gx, gy = np.meshgrid(xc, yc)
        _, nearest = cKDTree(points).query(np.column_stack([gx.ravel(), gy.ravel()]), k=1)
        inside = (
            (points[:, 0] >= x0) & (points[:, 0] < x1) & (points[:, 1] >= y0) & (points[:, 1] < y1)
        )
        index = nearest.reshape(ny, nx).astype(np.int64)
        index.setflags(write=False)
        inside.setflags(write=False)
        return cls((x0, y0, x1, y1), index, inside, h)

    @property
    def shape(self) -> tuple[int, int]:
        return self.index.shape

    @property
    def size(self) -> tuple[float, float]:
        """``(width, height)`` of the window."""
        x0, y0, x1, y1 = self.bounds
        return (x1 - x0, y1 - y0)

    @property
    def cell(self) -> tuple[float, float]:
        """``(dx, dy)`` of a raster cell."""
        ny, nx = self.shape
        return (self.size[0] / nx, self.size[1] / ny)

    def density(self, activity: np.ndarray, areas: np.ndarray) -> np.ndarray:
        """``activity[e] / areas[e]`` of each cell's nearest element; ``activity, areas (n_el,)``
        -> ``(ny, nx)``. Every cell lies in the window; near its edge the nearest element may have
        its centroid just outside (less than a cell away), and then gives the cell its value: the
        field is sampled on the window, not masked (a mask would put false zero stripes along the
        window's edges). Event counts use :attr:`inside`."""
        per_area = np.asarray(activity, dtype=float) / areas
        return per_area[self.index]

    def lag_axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Centred lag axes ``(x (2 nx,), y (2 ny,))`` of the zero-padded maps."""
        ny, nx = self.shape
        dx, dy = self.cell
        return (np.arange(2 * nx) - nx) * dx, (np.arange(2 * ny) - ny) * dy

    def overlap(self) -> np.ndarray:
        """Number of cell pairs at each centred lag, ``(2 ny, 2 nx)``."""
        ny, nx = self.shape
        count_x = nx - np.abs(np.arange(2 * nx) - nx)
        count_y = ny - np.abs(np.arange(2 * ny) - ny)
        return np.clip(count_y, 0, None)[:, None] * np.clip(count_x, 0, None)[None, :]


def padded_spectrum(window: MeasurementWindow, field: np.ndarray) -> np.ndarray:
    """``rfft2`` of ``field (ny, nx)`` zero-padded to ``(2 ny, 2 nx)``."""
    ny, nx = window.shape
    return np.fft.rfft2(field, s=(2 * ny, 2 * nx))


def spectrum_to_map(
    window: MeasurementWindow, spectrum: np.ndarray, n_samples: int, offset: float = 0.0
) -> CorrelationMap:
    """The centred map of an accumulated cross spectrum ``conj(A) B`` (sum over ``n_samples``
    pairs), divided by the overlap count and ``n_samples``, less ``offset`` (the mean product of
    the window means, for connected maps); lags with too little overlap are 0."""
    ny, nx = window.shape
    total = np.fft.fftshift(np.fft.irfft2(spectrum, s=(2 * ny, 2 * nx)))
    overlap = window.overlap()
    enough = overlap >= MIN_OVERLAP_FRACTION * nx * ny
    values = np.where(enough, total / np.maximum(overlap, 1) / n_samples - offset, 0.0)
    x, y = window.lag_axes()
    return CorrelationMap(values=values, x=x, y=y, n_samples=int(n_samples))


def window_correlation(
    window: MeasurementWindow,
    early: np.ndarray,
    late: np.ndarray | None = None,
    *,
    connected: bool = True,
) -> CorrelationMap:
    """``<a(r') b(r' + r)>`` over the window's cell pairs (``b = a`` when ``late`` is None), of
    fields ``(ny, nx)`` or stacks ``(n, ny, nx)`` (averaged); ``connected`` subtracts each
    field's window mean first."""
    a = np.asarray(early, dtype=float).reshape((-1,) + window.shape)
    b = a if late is None else np.asarray(late, dtype=float).reshape((-1,) + window.shape)
    if a.shape != b.shape:
        raise ValueError(f"early and late must have the same shape, got {a.shape} and {b.shape}")
    if connected:
        a = a - a.mean(axis=(1, 2), keepdims=True)
        b = b - b.mean(axis=(1, 2), keepdims=True)
    spectrum = sum(
        np.conj(padded_spectrum(window, fa)) * padded_spectrum(window, fb)
        for fa, fb in zip(a, b, strict=True)
    )
    return spectrum_to_map(window, spectrum, a.shape[0])


def high_pass(window: MeasurementWindow, field: np.ndarray, scale: float) -> np.ndarray:
    """``field`` less its Gaussian smoothing of standard deviation ``scale`` (mirror-padded, so
    the edges do not wrap): removes variations on scales above ``scale``."""
    from scipy.ndimage import gaussian_filter

    dx, dy = window.cell
    return field - gaussian_filter(field, sigma=(scale / dy, scale / dx), mode="reflect")


__all__ = [
    "BIAXIAL_MARGIN_H",
    "MIN_OVERLAP_FRACTION",
    "MeasurementWindow",
    "high_pass",
    "padded_spectrum",
    "spectrum_to_map",
    "window_correlation",
]
