"""Reduction of one run file to the maps and numbers of the paper's observables.

:func:`analyse_run` turns one :class:`mcepm.sim.run_file.RunFile` into a :class:`RunAnalysis`:
C(r, d_eps) maps per strain window and lag, the trigger -> first-generation map, S(r) maps per
window centre, the late-activity persistence, and the stress-strain summary. Definitions are in
the docstring of :mod:`mcepm.validation.observables`; settings (with the suite's defaults) in
:class:`AnalysisSettings`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mcepm.validation.observables.activity import (
    RunGeometry,
    activity_fields,
    binned_start_activity,
    measured_yield_strain,
    run_geometry,
    start_activity,
    uniform_bins,
)
from mcepm.validation.observables.band_flow import BandMode, band_direction, flow_rotation
from mcepm.validation.observables.correlation import CorrelationMap, crop_map, density_correlation
from mcepm.validation.observables.density import NearestElementMap, activity_density
from mcepm.validation.observables.stress_strain import StressStrainSummary, stress_strain_summary
from mcepm.validation.observables.two_time import first_generation_map, two_time_maps
from mcepm.validation.observables.window import BIAXIAL_MARGIN_H


@dataclass(frozen=True)
class AnalysisSettings:
    """Settings of the per-run reduction and of the estimators (defaults: the suite's)."""

    cells_per_h: int = 4
    exclude_tension: bool = False
    # C(r, d_eps)
    window_frac: tuple[float, float] = (0.25, 1.0)
    bin_width_frac: float = 5e-4
    lags: tuple[int, ...] = (0, 1, 4, 20)
    far_r_min_h: float = 4.0
    far_r_max_l: float = 0.25
    kmax: int = 2
    far_radial_power: float = 2.0
    paper_r_min_h: float = 1.0
    paper_r_max_l: float = 1.0 / 16.0
    c_bins: int = 36
    # a lag-0 or first-generation map made of fewer event pairs than this is not fitted (the
    # harmonic fit of a pair-free map returns the lattice's 45 deg with a spuriously tiny interval)
    min_pairs: int = 100
    # S(r)
    s_centres_frac: tuple[float, ...] = (1.2, 1.4, 1.6, 2.0, 2.5, 3.0, 3.5, 3.7)
    s_width_frac: float = 0.2
    late_min_frac: float = 2.0
    s_r_min_h: float = 3.0
    s_r_max_l: float = 0.25
    s_bins: int = 72
    # persistence
    persistence_window_frac: float = 0.5
    residual_fraction: float = 0.25
    extra_windows: tuple[tuple[float, float], ...] = ((0.25, 0.7),)
    # the final band and the flow rotation in it (mcepm.validation.observables.band_flow), runs that
    # reach late_min_frac eps_y
    band_grid: int = 128
    band_k_max: int = 4
    flow_top_fraction: float = 0.1
    # a biaxial sample (mcepm.validation.observables.biaxial_analysis): the boundary layer left out,
    # in h, and the outer radius of every annulus as a fraction of the window's shorter side (the
    # window of a 1 x 2 sample is narrow: a quarter of it would leave only a few h; with the
    # window's own overlap normalisation the lags up to half the window are unbiased, with >= 50 %
    # overlap)
    window_margin_h: float = BIAXIAL_MARGIN_H
    window_r_max_frac: float = 0.5

    @property
    def late_centres(self) -> list[float]:
        """The S windows of theta_sh: the centres ``s_centres_frac`` at or past
        ``late_min_frac`` (units of eps_y), in order."""
        return [c for c in self.s_centres_frac if c >= self.late_min_frac]

    def for_window(self) -> "AnalysisSettings":
        """These settings with every annulus out to ``window_r_max_frac`` of the window (what the
        estimators use on biaxial runs)."""
        import dataclasses

        return dataclasses.replace(
            self, far_r_max_l=self.window_r_max_frac, s_r_max_l=self.window_r_max_frac
        )


@dataclass(eq=False)
class RunAnalysis:
    """Reduction of one run (maps in the box frame; see the module docstring).

    Attributes
    ----------
    label : str
        Where it came from (file name).
    parameters : dict
        ``RunParameters.to_dict()``.
    geometry : RunGeometry
    summary : StressStrainSummary
    eps_y : float
        Measured yield strain.
    c_maps : dict
        ``(window, lag) -> {"raw": CorrelationMap, "connected": CorrelationMap}``; ``window`` is the
        ``(lo, hi)`` pair in units of ``eps_y``; absent when the window holds no event.
    c_counts : dict
        ``window -> (n_bins, n_nonempty_bins, n_events, n_pairs)``; ``n_pairs`` counts the ordered
        pairs of distinct events that share a bin (what the lag-0 map is made of).
    s_maps : dict
        ``eps_c -> CorrelationMap`` of the windows that lie inside the run and hold events.
    s_counts : dict
        ``eps_c -> n_events``.
    persistence : float or None
    first_generation : CorrelationMap or None
        Trigger -> first-generation map of the avalanches triggered in ``window_frac`` (see the
        module docstring); ``first_generation_counts`` = (avalanches used, events).
    band : BandMode or None
        The box-quantised band of the final plastic-strain field, and ``flow_rotation_deg`` the
        rotation ``psi`` of the flow in it (:mod:`mcepm.validation.observables.band_flow`); None for
        runs that end before ``late_min_frac`` eps_y.
    band_angle_deg : float or None
        Biaxial runs: the direction of the final bands in the window
        (:func:`mcepm.validation.observables.biaxial_analysis.band_angle`).
    """

    label: str
    parameters: dict
    geometry: RunGeometry
    summary: StressStrainSummary
    eps_y: float
    c_maps: dict = field(default_factory=dict)
    c_counts: dict = field(default_factory=dict)
    s_maps: dict = field(default_factory=dict)
    s_counts: dict = field(default_factory=dict)
    persistence: float | None = None
    first_generation: CorrelationMap | None = None
    first_generation_counts: tuple[int, int] = (0, 0)
    band: BandMode | None = None
    flow_rotation_deg: float | None = None
    band_angle_deg: float | None = None

    @property
    def beta_deg(self) -> float:
        return self.geometry.beta_deg

    @property
    def grid_key(self) -> tuple:
        """Runs with equal keys have maps on the same grid and may be averaged together."""
        return (self.geometry.n, self.geometry.box)

    @property
    def case(self) -> dict:
        """The physical case: friction angle, dilatancy, pressure, mesh size."""
        material, loading = self.parameters["material"], self.parameters["loading"]
        return {
            "phi_deg": material["phi_deg"],
            "dilatancy": material["dilatancy"],
            "pressure": loading["pressure"],
            "n": self.parameters["mesh"]["n"],
        }


def _smoothed(field_: np.ndarray, box: tuple[float, float], sigma: float) -> np.ndarray:
    ny, nx = field_.shape
    kx = 2 * np.pi * np.fft.rfftfreq(nx, d=box[0] / nx)
    ky = 2 * np.pi * np.fft.fftfreq(ny, d=box[1] / ny)
    kernel = np.exp(-0.5 * sigma**2 * (ky[:, None] ** 2 + kx[None, :] ** 2))
    return np.fft.irfft2(np.fft.rfft2(field_) * kernel, s=(ny, nx))


def map_crop(settings: AnalysisSettings, box) -> float:
    """Radius out to which an analysis keeps its maps: the largest annulus of ``settings``
    (``far_r_max_l``, ``paper_r_max_l``, ``s_r_max_l``) times the shorter side of ``box``
    ``(lx, ly)`` (the cell, or a biaxial run's window)."""
    return max(settings.far_r_max_l, settings.paper_r_max_l, settings.s_r_max_l) * min(box)


def start_analysis(run, settings: AnalysisSettings, geometry: RunGeometry, label: str):
    """``(result, crop, windows)``: the :class:`RunAnalysis` with the run's summary and measured
    ``eps_y`` (no maps yet), the radius out to which maps are kept (the largest annulus: memory,
    many runs are held at once) and the strain windows of ``C(r, d_eps)`` in order."""
    summary = stress_strain_summary(run, settings.residual_fraction)
    result = RunAnalysis(
        label=label,
        parameters=run.parameters.to_dict(),
        geometry=geometry,
        summary=summary,
        eps_y=measured_yield_strain(run),
    )
    crop = map_crop(settings, geometry.box)
    windows = [tuple(settings.window_frac)] + [tuple(w) for w in settings.extra_windows]
    return result, crop, list(dict.fromkeys(windows))


def structure_windows(run, settings: AnalysisSettings, eps_y: float, eps_end: float):
    """``(centre, activity (n_el,))`` of each S(r) strain window ``centre +- s_width_frac / 2``
    (units of ``eps_y``) that lies inside the run, in the order of ``s_centres_frac``."""
    half = 0.5 * settings.s_width_frac
    for centre in settings.s_centres_frac:
        lo, hi = (centre - half) * eps_y, (centre + half) * eps_y
        if hi > eps_end * (1.0 + 1e-12) or lo < 0.0:
            continue
        yield centre, start_activity(run, lo, hi, exclude_tension=settings.exclude_tension)


def window_bins(run, settings: AnalysisSettings, eps_y: float, lo: float, hi: float):
    """``(n_window, counts)``: the number of whole bins of width ``bin_width_frac eps_y`` in
    ``[lo, hi]`` and the sparse event-start counts ``(n_window + max(lags), n_el)`` of those bins
    and of the ``max(lags)`` bins after them (the late ends of the lagged pairs)."""
    width = settings.bin_width_frac * eps_y
    n_window = uniform_bins(lo, hi, width).size - 1
    edges = lo + width * np.arange(n_window + max(settings.lags) + 1)
    return n_window, binned_start_activity(run, edges, exclude_tension=settings.exclude_tension)


def analyse_run(
    run,
    settings: AnalysisSettings = AnalysisSettings(),
    *,
    label: str = "",
    element_map: NearestElementMap | None = None,
) -> RunAnalysis:
    """Reduce one :class:`mcepm.sim.run_file.RunFile` (see the module docstring); a biaxial run is
    reduced in its window by
    :func:`mcepm.validation.observables.biaxial_analysis.analyse_biaxial_run`."""
    if run.parameters.mesh.geometry == "biaxial":
        from mcepm.validation.observables.biaxial_analysis import analyse_biaxial_run

        return analyse_biaxial_run(run, settings, label=label)
    geometry = run_geometry(run)
    emap = element_map if element_map is not None else geometry.element_map(settings.cells_per_h)
    result, crop, windows = start_analysis(run, settings, geometry, label)
    eps_y, eps_end = result.eps_y, result.summary.strain_max
    for window in windows:
        lo, hi = window[0] * eps_y, window[1] * eps_y
        if hi > eps_end:
            continue
        n_window, counts = window_bins(run, settings, eps_y, lo, hi)
        window_counts = counts[:n_window]
        per_bin = np.asarray(window_counts.sum(axis=1)).ravel()
        n_events = int(per_bin.sum())
        n_nonempty = int(np.sum(per_bin > 0))
        n_pairs = int(np.sum(per_bin * (per_bin - 1)))
        result.c_counts[window] = (n_window, n_nonempty, n_events, n_pairs)
        if n_events == 0:
            continue
        lags = settings.lags if window == tuple(settings.window_frac) else (0,)
        maps = two_time_maps(geometry, emap, counts, n_window, lags)
        for m, pair in maps.items():
            result.c_maps[(window, m)] = {kind: crop_map(cmap, crop) for kind, cmap in pair.items()}
    lo, hi = settings.window_frac[0] * eps_y, settings.window_frac[1] * eps_y
    fg_map, n_aval, n_fg = first_generation_map(
        run, geometry, emap, lo, hi, settings.exclude_tension
    )
    result.first_generation = None if fg_map is None else crop_map(fg_map, crop)
    result.first_generation_counts = (n_aval, n_fg)
    for centre, act in structure_windows(run, settings, eps_y, eps_end):
        n_events = int(act.sum())
        result.s_counts[centre] = n_events
        if n_events == 0:
            continue
        rho = activity_density(emap, act, geometry.areas)
        result.s_maps[centre] = crop_map(density_correlation(rho, geometry.box), crop)
    d = settings.persistence_window_frac * eps_y
    if eps_end - 2 * d >= 1.5 * eps_y:
        fields = []
        for lo, hi in ((eps_end - 2 * d, eps_end - d), (eps_end - d, eps_end * (1 + 1e-12))):
            act = start_activity(run, lo, hi, exclude_tension=settings.exclude_tension)
            f, _ = activity_fields(emap, act, geometry.areas)
            fields.append(_smoothed(f[0], geometry.box, geometry.h).ravel())
        a, b = fields
        if np.std(a) > 0 and np.std(b) > 0:
            result.persistence = float(np.corrcoef(a, b)[0, 1])
    state = getattr(run, "state", None)  # synthetic test runs have event records only
    if (
        state is not None
        and eps_end >= settings.late_min_frac * eps_y
        and np.std(state.plastic_strain) > 0
    ):
        result.band = band_direction(
            state.plastic_strain,
            geometry.centroids,
            geometry.box,
            geometry.beta_deg,
            grid=settings.band_grid,
            k_max=settings.band_k_max,
        )
        result.flow_rotation_deg = flow_rotation(
            state.eigenstrain,
            state.plastic_strain,
            geometry.beta_deg,
            result.band,
            top_fraction=settings.flow_top_fraction,
        )
    return result


__all__ = ["AnalysisSettings", "RunAnalysis", "analyse_run", "map_crop"]
