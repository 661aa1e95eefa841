"""Reduction of one biaxial run to the observables, measured inside its window.

:func:`analyse_biaxial_run` is the biaxial sample's
:func:`~mcepm.validation.observables.run_analysis.analyse_run`: the same
:class:`~mcepm.validation.observables.run_analysis.RunAnalysis`, with the same settings, but every
map is taken in the :class:`~mcepm.validation.observables.window.MeasurementWindow` (the sample less
``settings.window_margin_h`` element sizes on every side) and correlated without wrap (zero-padded
FFT normalised by the window's own overlap count). Its ``geometry`` describes the window (``box`` =
window size, ``spacing`` = h, ``beta_deg`` = 0: the extension axis is the lateral x axis, the
compression axis the platens' y axis), so the periodic cell's estimators of
``theta_max`` (far-field harmonic fit of ``C(r, d_eps)``) and ``theta_sh`` (two-Gaussian fit of
``S(theta)`` on ``[3 h, window / 4)``) apply unchanged, angles from the extension axis as in the
theory.

The final band direction (``band_angle_deg``): the final plastic-strain density in the window,
less its variations on scales above a quarter of the window width (when plastic strain piles up
at one end of the window, its contrast would otherwise dominate: design notes), autocorrelated
without wrap; the two-Gaussian fit of its symmetrised angular profile on ``[3 h, window / 4)``.
Several bands of both orientations (X or V pairs) give the two mirror peaks of one fit.

``C(r, d_eps)`` is taken before the peak: the strain window of the settings, cut at the peak
strain (the avalanche that makes the peak starts there and is excluded from the lag-0 map that the
theta_max row fits; the late bins of lags m > 0, reported in its details, may reach past it).
"""

from __future__ import annotations

import numpy as np

from mcepm.validation._checks import int_at_least
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.activity import RunGeometry
from mcepm.validation.observables.angular import angular_profile, symmetrised_profile
from mcepm.validation.observables.correlation import CorrelationMap, crop_map
from mcepm.validation.observables.peak_fit import TwoPeakFit, fit_two_peaks
from mcepm.validation.observables.run_analysis import (
    AnalysisSettings,
    RunAnalysis,
    start_analysis,
    structure_windows,
    window_bins,
)
from mcepm.validation.observables.window import (
    MeasurementWindow,
    high_pass,
    padded_spectrum,
    spectrum_to_map,
    window_correlation,
)


def sample_window(
    centroids: np.ndarray, sample: tuple[float, float], n: int, settings: AnalysisSettings
) -> MeasurementWindow:
    """The window of a biaxial sample ``(W, H)`` meshed with ``n`` elements across ``W``
    (``h = W / n``; ``centroids (n_el, 2)``): ``settings.window_margin_h`` element sizes inside,
    ``settings.cells_per_h`` raster cells per ``h``."""
    h = float(sample[0]) / int_at_least("n", n, 1)
    return MeasurementWindow.build(
        np.asarray(centroids, dtype=float),
        (float(sample[0]), float(sample[1])),
        h,
        margin=settings.window_margin_h * h,
        cells_per_h=settings.cells_per_h,
    )


def measurement_window(run, settings: AnalysisSettings) -> MeasurementWindow:
    """The window of a biaxial run file (:func:`sample_window` of its mesh)."""
    mesh = run.mesh
    return sample_window(
        mesh["centroids"], (float(mesh["lx"]), float(mesh["ly"])), run.parameters.mesh.n, settings
    )


def _window_geometry(run, window: MeasurementWindow) -> RunGeometry:
    centroids = np.asarray(run.mesh["centroids"], dtype=float)[window.inside]
    x0, y0, _, _ = window.bounds
    return RunGeometry(
        centroids=centroids - (x0, y0),
        areas=np.asarray(run.mesh["areas"], dtype=float)[window.inside],
        box=window.size,
        n=int(run.parameters.mesh.n),
        beta_deg=0.0,
        spacing=window.h,
    )


def _two_time_maps(window, counts, n_window_bins, lags, areas):
    """Windowed ``C(r, d_eps)``: raw and connected (each bin's field less its window mean)."""
    lags = sorted(set(int(m) for m in lags))
    totals = np.asarray(counts.sum(axis=1)).ravel()
    nonempty = set(np.flatnonzero(totals > 0).tolist())
    raw = {m: 0.0 for m in lags}
    connected = {m: 0.0 for m in lags}
    cache = {}

    def spectra(k):
        if k not in cache:
            field = window.density(np.asarray(counts[k].todense()).ravel(), areas)
            cache[k] = (
                padded_spectrum(window, field),
                padded_spectrum(window, field - field.mean()),
            )
        return cache[k]

    for k in range(n_window_bins):
        if k not in nonempty:
            continue
        early_raw, early_connected = spectra(k)
        for m in lags:
            if k + m in nonempty:
                late_raw, late_connected = spectra(k + m)
                raw[m] = raw[m] + np.conj(early_raw) * late_raw
                connected[m] = connected[m] + np.conj(early_connected) * late_connected
        for old in [j for j in cache if j < k]:
            del cache[old]
    out = {}
    for m in lags:
        if np.isscalar(raw[m]):  # no pair at this lag: a zero map
            shape = (window.shape[0] * 2, window.shape[1] + 1)
            raw[m] = connected[m] = np.zeros(shape, dtype=complex)
        out[m] = {
            "raw": spectrum_to_map(window, raw[m], n_window_bins),
            "connected": spectrum_to_map(window, connected[m], n_window_bins),
        }
    return out


def window_structure_map(
    window: MeasurementWindow, activity: np.ndarray, areas: np.ndarray, crop: float
) -> CorrelationMap:
    """``S(r)`` of one strain window inside the window: the connected autocorrelation without
    wrap of the activity density (``activity, areas (n_el,)``), cropped to ``crop``."""
    return crop_map(window_correlation(window, window.density(activity, areas)), crop)


def band_fit_settings(settings: AnalysisSettings) -> dict:
    """The annulus and bins of the final-band fit as :func:`analyse_biaxial_run` sets them:
    ``{"r_min_h", "r_max_frac", "bins"}`` of ``settings.for_window()``, keywords of
    :func:`band_fit` and :func:`band_angle`."""
    window_settings = settings.for_window()
    return {
        "r_min_h": window_settings.s_r_min_h,
        "r_max_frac": window_settings.s_r_max_l,
        "bins": window_settings.s_bins,
    }


def band_correlation(
    window: MeasurementWindow, plastic_strain: np.ndarray, areas: np.ndarray
) -> CorrelationMap:
    """The autocorrelation without wrap of the final plastic strain in the window, high-passed at a
    quarter of the window width (module docstring); ``plastic_strain, areas (n_el,)`` (strain per
    element, element areas)."""
    field = window.density(plastic_strain * areas, areas)  # plastic strain per element
    field = high_pass(window, field, 0.25 * window.size[0])
    return window_correlation(window, field)


def _fit_band_map(
    window: MeasurementWindow, cmap: CorrelationMap, r_min_h: float, r_max_frac: float, bins: int
) -> TwoPeakFit:
    theta, profile = angular_profile(
        cmap.values, cmap.x, cmap.y, r_min_h * window.h, r_max_frac * min(window.size), bins
    )
    return fit_two_peaks(theta, symmetrised_profile(theta, profile))


def band_fit(
    window: MeasurementWindow,
    plastic_strain: np.ndarray,
    areas: np.ndarray,
    *,
    r_min_h: float,
    r_max_frac: float,
    bins: int,
) -> TwoPeakFit:
    """The two-Gaussian fit of the symmetrised profile of :func:`band_correlation` on the annulus
    ``[r_min_h h, r_max_frac x window)`` with ``bins`` angular bins; its ``theta_sh_deg`` is the
    band direction. FitFailedError where no two peaks fit, ValueError where the annulus does not
    fit the window."""
    cmap = band_correlation(window, plastic_strain, areas)
    return _fit_band_map(window, cmap, r_min_h, r_max_frac, bins)


def band_angle(
    window: MeasurementWindow,
    plastic_strain: np.ndarray,
    areas: np.ndarray,
    *,
    r_min_h: float,
    r_max_frac: float,
    bins: int,
) -> float | None:
    """Direction (degrees from the extension axis, in (45, 90]) of the final plastic-strain bands
    in the window (:func:`band_fit`); None where the annulus does not fit or no two peaks fit
    (bad fields raise)."""
    cmap = band_correlation(window, plastic_strain, areas)
    try:
        fit = _fit_band_map(window, cmap, r_min_h, r_max_frac, bins)
    except (FitFailedError, ValueError):  # the annulus does not fit a small window, or no peaks
        return None
    return float(fit.theta_sh_deg)


def analyse_biaxial_run(
    run, settings: AnalysisSettings = AnalysisSettings(), *, label: str = ""
) -> RunAnalysis:
    """Reduce one biaxial :class:`mcepm.sim.run_file.RunFile` (see the module docstring); maps are
    kept out to the annuli of :meth:`AnalysisSettings.for_window`."""
    settings = settings.for_window()
    window = measurement_window(run, settings)
    geometry = _window_geometry(run, window)
    areas = np.asarray(run.mesh["areas"], dtype=float)
    result, crop, windows = start_analysis(run, settings, geometry, label)
    eps_y, summary = result.eps_y, result.summary
    eps_end = summary.strain_max
    for strain_window in windows:
        lo, hi = strain_window[0] * eps_y, strain_window[1] * eps_y
        if hi > eps_end:
            continue
        # before the peak means before the avalanche that makes it: in a brittle sample that is
        # the first, system-spanning one, which starts exactly at the peak strain
        hi = min(hi, summary.strain_peak * (1.0 - 1e-9))
        if hi - lo < settings.bin_width_frac * eps_y:
            result.c_counts[strain_window] = (0, 0, 0, 0)
            continue
        n_window, counts = window_bins(run, settings, eps_y, lo, hi)
        per_bin = np.asarray(counts[:n_window][:, window.inside].sum(axis=1)).ravel()
        n_events = int(per_bin.sum())
        result.c_counts[strain_window] = (
            n_window,
            int(np.sum(per_bin > 0)),
            n_events,
            int(np.sum(per_bin * (per_bin - 1))),
        )
        if n_events == 0:
            continue
        lags = settings.lags if strain_window == tuple(settings.window_frac) else (0,)
        for m, pair in _two_time_maps(window, counts, n_window, lags, areas).items():
            result.c_maps[(strain_window, m)] = {
                kind: crop_map(cmap, crop) for kind, cmap in pair.items()
            }
    for centre, activity in structure_windows(run, settings, eps_y, eps_end):
        n_events = int(activity[window.inside].sum())
        result.s_counts[centre] = n_events
        if n_events == 0:
            continue
        result.s_maps[centre] = window_structure_map(window, activity, areas, crop)
    state = getattr(run, "state", None)
    if (
        state is not None
        and eps_end >= settings.late_min_frac * eps_y
        and np.std(state.plastic_strain[window.inside]) > 0
    ):
        result.band_angle_deg = band_angle(
            window, state.plastic_strain, areas, **band_fit_settings(settings)
        )
    return result


__all__ = [
    "analyse_biaxial_run",
    "band_angle",
    "band_correlation",
    "band_fit",
    "band_fit_settings",
    "measurement_window",
    "sample_window",
    "window_structure_map",
]
