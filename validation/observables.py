"""The paper's observables from run files: C(r, d_eps) -> theta_max, S(r) -> theta_sh, persistence.

Per-run reduction (:func:`analyse_run`) turns one :class:`mcepm.sim.output.RunFile` into a
:class:`RunAnalysis`: correlation maps on a regular grid (box frame) plus the stress-strain summary.
Estimators over many runs (:func:`theta_max_measurement`, :func:`theta_sh_measurement`) average
those maps per loading angle ``beta``, reduce them in the *loading frame* and bootstrap over runs
(stratified by ``beta`` when every ``beta`` has at least two runs).

Activity and strains
--------------------
Activity is the event starts of :mod:`mcepm.validation.activity` (each plastic event once, at the
strain of its avalanche; tension events included unless ``exclude_tension``). ``eps_y`` is the
measured ``sigma_peak / (2 mu)`` of each run; windows are given in units of it (``*_frac``).

Two-time correlation C(r, d_eps) (paper Sec. 4.3)
-------------------------------------------------
The strain axis of a run is cut into bins of width ``w = bin_width_frac * eps_y`` (default
``5e-4``, the paper's smallest ``d_eps``) covering the window ``[window_frac] * eps_y``;
``rho_k`` is the activity density of bin ``k``. For a lag of ``m`` bins,

    C(r, m w) = (1 / N) sum_k rho_{k+m}(r' + r) rho_k(r')      (mean over r' and the N bins k)

with ``k`` over the bins of the window (empty bins included: the paper's strain average). The
quasistatic protocol puts all events of an avalanche at one strain, so lag 0 ("d_eps < w") holds
the pairs of events of the same avalanche -- the correlation of an event with those it triggers --
while lags >= 1 correlate different avalanches. ``connected`` maps subtract each field's mean
first. Lag ``r`` points from the early event to the late one.

theta_max estimators (all on the beta-averaged, loading-frame reduction):

* ``far_field`` (compared with the theory): harmonic ``kmax = 2`` fit of the connected map with
  ``radial_power = 2`` on ``4 h <= r < L/4`` (every radius weighs alike for an ``r^-2`` field);
  points of the per-beta average maps are pooled in the loading frame.
* ``far_field_gauss``: Gaussian fit on (0, 90) deg of the symmetrised, ``r^2``-weighted profile on
  the same annulus.
* ``paper``: the paper's estimator, Gaussian fit of the raw (not connected) map's profile on
  ``h <= r < L/16``, no radial weight.
* ``first_generation`` (diagnostic): the same harmonic fit of the *trigger -> first generation*
  map, ``(1 / N_aval) sum_a rho_trigger(a) * rho_first(a)`` over the avalanches triggered in the
  window, where ``rho_first`` holds the events that start in the avalanche's first sub-step (set
  off by the trigger alone, before any other element relaxed). It isolates the response to one
  transformation -- what the theory describes -- from the later, collective part of an avalanche
  that the pair correlation of all its events also contains.

One-time correlation S(r) and theta_sh (paper Sec. 4.1)
-------------------------------------------------------
For each window centre ``eps_c`` (units of ``eps_y``) the activity of ``[eps_c - width/2,
eps_c + width/2)`` is rasterised and ``S(r)`` computed (connected). ``S(theta)`` is the
loading-frame annulus mean on ``3 h <= r < L/4`` (72 bins of 2.5 deg, no radial weight: a band's
ridge does not decay), averaged over beta, **mirror-symmetrised**
(``(S(theta) + S(180 - theta)) / 2``: the loading is symmetric under ``y -> -y`` in its frame,
while one run in a periodic box usually grows one band family only) and fitted with two Gaussians
on 45-135 deg; ``theta_sh`` is the mirror-pair angle. The reported ``theta_sh`` pools the windows with ``eps_c >= late_min_frac``; the per-window
values give ``theta_sh(eps)``.

Persistence (is the band permanent?)
------------------------------------
Pearson correlation of the activity densities of two consecutive late windows
``[eps_end - 2 D, eps_end - D)`` and ``[eps_end - D, eps_end)`` (``D = 0.5 eps_y``), each smoothed
by a periodic Gaussian of standard deviation ``h``. Uncorrelated activity gives ~0; activity that
stays in the same band for ``D`` gives a large positive value.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from mcepm.validation.activity import (
    RunGeometry,
    activity_fields,
    binned_start_activity,
    measured_yield_strain,
    run_geometry,
    start_activity,
    uniform_bins,
)
from mcepm.validation.angular import (
    annulus_points,
    angular_profile,
    harmonic_fit,
    symmetrised_profile,
)
from mcepm.validation.bootstrap import BootstrapResult, bootstrap_ci
from mcepm.validation.correlation import (
    CorrelationMap,
    average_maps,
    crop_map,
    density_correlation,
    lag_axes,
)
from mcepm.validation.density import NearestElementMap, activity_density
from mcepm.validation.errors import FitFailedError
from mcepm.validation.peak_fit import fit_single_peak, fit_two_peaks
from mcepm.validation.stress_strain import StressStrainSummary, stress_strain_summary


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
        return {"phi_deg": material["phi_deg"], "dilatancy": material["dilatancy"],
                "pressure": loading["pressure"], "n": self.parameters["mesh"]["n"]}


def _two_time_maps(geometry: RunGeometry, element_map: NearestElementMap, counts,
                   n_window_bins: int, lags: Sequence[int]) -> dict[int, dict[str, CorrelationMap]]:
    """Strain-window average of rho_{k+m} * rho_k over the first ``n_window_bins`` bins, for each
    lag ``m`` (spectra accumulated, one inverse FFT per lag). ``counts``: sparse (n_bins, n_el)."""
    ny, nx = element_map.shape
    lags = sorted(set(int(m) for m in lags))
    totals = np.asarray(counts.sum(axis=1)).ravel()
    nonempty = set(np.flatnonzero(totals > 0).tolist())
    spectra = {m: np.zeros((ny, nx // 2 + 1), dtype=complex) for m in lags}
    dc = {m: 0.0 for m in lags}
    cache: dict[int, np.ndarray] = {}

    def spectrum(k: int) -> np.ndarray:
        if k not in cache:
            row = np.asarray(counts[k].todense()).ravel()
            cache[k] = np.fft.rfft2(activity_density(element_map, row, geometry.areas))
        return cache[k]

    for k in range(n_window_bins):
        if k not in nonempty:
            continue
        early = spectrum(k)
        for m in lags:
            if k + m in nonempty:
                late = spectrum(k + m)
                spectra[m] += np.conj(early) * late
                dc[m] += (early[0, 0] * late[0, 0]).real
        for old in [j for j in cache if j < k]:
            del cache[old]
    x, y = lag_axes((ny, nx), geometry.box)
    out = {}
    for m in lags:
        raw = np.fft.irfft2(spectra[m], s=(ny, nx)) / (nx * ny) / n_window_bins
        conn_spec = spectra[m].copy()
        conn_spec[0, 0] = 0.0
        conn = np.fft.irfft2(conn_spec, s=(ny, nx)) / (nx * ny) / n_window_bins
        out[m] = {
            "raw": CorrelationMap(values=np.fft.fftshift(raw), x=x, y=y, n_samples=n_window_bins),
            "connected": CorrelationMap(values=np.fft.fftshift(conn), x=x, y=y,
                                        n_samples=n_window_bins),
        }
    return out


def _first_generation_map(run, geometry: RunGeometry, element_map: NearestElementMap,
                          lo: float, hi: float, exclude_tension: bool):
    """Average over the avalanches triggered in ``[lo, hi)`` of ``rho_trigger * rho_first``:
    the correlation of the trigger with the events that start in the avalanche's first sub-step
    (set off by the trigger alone). Returns ``(CorrelationMap | None, n_avalanches, n_events)``."""
    records = run.records
    needed = ("avalanche_substep", "avalanche_strain", "avalanche_element", "start_substep")
    if any(k not in records for k in needed):
        return None, 0, 0
    a_step = np.asarray(records["avalanche_substep"], dtype=np.int64)
    a_strain = np.asarray(records["avalanche_strain"], dtype=float)
    a_elem = np.asarray(records["avalanche_element"], dtype=np.int64)
    s_step = np.asarray(records["start_substep"], dtype=np.int64)
    s_elem = np.asarray(records["start_element"], dtype=np.int64)
    keep = np.ones(s_step.size, dtype=bool)
    if exclude_tension:
        keep = ~np.asarray(records["start_tension"], dtype=bool)
    order = np.argsort(s_step, kind="stable")
    s_step, s_elem, keep = s_step[order], s_elem[order], keep[order]
    sel = np.flatnonzero((a_strain >= lo) & (a_strain < hi))
    ny, nx = element_map.shape
    spectrum = np.zeros((ny, nx // 2 + 1), dtype=complex)
    n_events = 0
    n_el = geometry.n_el
    for a in sel:
        i0, i1 = np.searchsorted(s_step, [a_step[a] + 1, a_step[a] + 2])
        elems = s_elem[i0:i1][keep[i0:i1]]
        if elems.size == 0:
            continue
        trigger = np.zeros(n_el)
        trigger[a_elem[a]] = 1.0
        first = np.bincount(elems, minlength=n_el).astype(float)
        f_t = np.fft.rfft2(activity_density(element_map, trigger, geometry.areas))
        f_e = np.fft.rfft2(activity_density(element_map, first, geometry.areas))
        spectrum += np.conj(f_t) * f_e
        n_events += int(elems.size)
    if sel.size == 0 or n_events == 0:
        return None, int(sel.size), 0
    values = np.fft.irfft2(spectrum, s=(ny, nx)) / (nx * ny) / sel.size
    x, y = lag_axes((ny, nx), geometry.box)
    return (CorrelationMap(values=np.fft.fftshift(values), x=x, y=y, n_samples=int(sel.size)),
            int(sel.size), n_events)


def _smoothed(field_: np.ndarray, box: tuple[float, float], sigma: float) -> np.ndarray:
    ny, nx = field_.shape
    kx = 2 * np.pi * np.fft.rfftfreq(nx, d=box[0] / nx)
    ky = 2 * np.pi * np.fft.fftfreq(ny, d=box[1] / ny)
    kernel = np.exp(-0.5 * sigma**2 * (ky[:, None] ** 2 + kx[None, :] ** 2))
    return np.fft.irfft2(np.fft.rfft2(field_) * kernel, s=(ny, nx))


def analyse_run(run, settings: AnalysisSettings = AnalysisSettings(), *, label: str = "",
                element_map: NearestElementMap | None = None) -> RunAnalysis:
    """Reduce one :class:`mcepm.sim.output.RunFile` (see the module docstring)."""
    geometry = run_geometry(run)
    emap = element_map if element_map is not None else geometry.element_map(settings.cells_per_h)
    eps_y = measured_yield_strain(run)
    summary = stress_strain_summary(run, settings.residual_fraction)
    result = RunAnalysis(label=label, parameters=run.parameters.to_dict(), geometry=geometry,
                         summary=summary, eps_y=eps_y)
    eps_end = summary.strain_max
    # maps are kept only out to the largest annulus radius (memory: many runs are held at once)
    crop = max(settings.far_r_max_l, settings.paper_r_max_l, settings.s_r_max_l) * min(geometry.box)
    windows = [tuple(settings.window_frac)] + [tuple(w) for w in settings.extra_windows]
    for window in dict.fromkeys(windows):
        lo, hi = window[0] * eps_y, window[1] * eps_y
        width = settings.bin_width_frac * eps_y
        if hi > eps_end:
            continue
        edges_window = uniform_bins(lo, hi, width)
        n_window = edges_window.size - 1
        edges = lo + width * np.arange(n_window + max(settings.lags) + 1)
        counts = binned_start_activity(run, edges, exclude_tension=settings.exclude_tension)
        window_counts = counts[:n_window]
        per_bin = np.asarray(window_counts.sum(axis=1)).ravel()
        n_events = int(per_bin.sum())
        n_nonempty = int(np.sum(per_bin > 0))
        n_pairs = int(np.sum(per_bin * (per_bin - 1)))
        result.c_counts[window] = (n_window, n_nonempty, n_events, n_pairs)
        if n_events == 0:
            continue
        lags = settings.lags if window == tuple(settings.window_frac) else (0,)
        maps = _two_time_maps(geometry, emap, counts, n_window, lags)
        for m, pair in maps.items():
            result.c_maps[(window, m)] = {kind: crop_map(cmap, crop) for kind, cmap in pair.items()}
    lo, hi = settings.window_frac[0] * eps_y, settings.window_frac[1] * eps_y
    fg_map, n_aval, n_fg = _first_generation_map(run, geometry, emap, lo, hi,
                                                 settings.exclude_tension)
    result.first_generation = None if fg_map is None else crop_map(fg_map, crop)
    result.first_generation_counts = (n_aval, n_fg)
    half = 0.5 * settings.s_width_frac
    for centre in settings.s_centres_frac:
        lo, hi = (centre - half) * eps_y, (centre + half) * eps_y
        if hi > eps_end * (1.0 + 1e-12) or lo < 0.0:
            continue
        act = start_activity(run, lo, hi, exclude_tension=settings.exclude_tension)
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
    return result


# ------------------------------------------------------------------------------------------------
# Estimators over runs


def _by_beta(items: Sequence, beta_of) -> dict[float, list]:
    groups: dict[float, list] = {}
    for item in items:
        groups.setdefault(round(float(beta_of(item)), 9), []).append(item)
    return dict(sorted(groups.items()))


def _stratified_bootstrap(items: list, betas: list, statistic, rng, n_boot: int,
                          level: float) -> BootstrapResult | None:
    """Bootstrap stratified by beta when every beta has >= 2 items; unstratified otherwise;
    None with fewer than 2 items."""
    if len(items) < 2 or n_boot <= 0:
        return None
    counts: dict = {}
    for b in betas:
        counts[b] = counts.get(b, 0) + 1
    groups = betas if min(counts.values()) >= 2 else None
    try:
        return bootstrap_ci(items, statistic, rng, n_boot=n_boot, level=level, groups=groups,
                            max_failed_fraction=0.2)
    except FitFailedError:
        return None


@dataclass(frozen=True)
class AngleMeasurement:
    """An angle estimate (degrees, loading frame) with its bootstrap interval and per-beta values.

    ``estimate`` is ``None`` if the estimator failed on the full sample; ``bootstrap`` is ``None``
    without enough runs (or too many failed resamples). ``per_beta`` maps beta to the estimate of
    that beta's runs alone (``None`` where it failed). ``details`` holds estimator-specific extras.
    """

    estimate: float | None
    bootstrap: BootstrapResult | None
    per_beta: dict
    n_runs: int
    details: dict = field(default_factory=dict)

    @property
    def ci(self) -> tuple[float | None, float | None]:
        if self.bootstrap is None:
            return None, None
        return self.bootstrap.ci_low, self.bootstrap.ci_high


def _safe(fn, *args):
    try:
        return fn(*args)
    except (FitFailedError, ValueError):
        return None


def _c_key(settings: AnalysisSettings, window, lag):
    return (tuple(window if window is not None else settings.window_frac), int(lag))


def theta_max_measurement(analyses: Sequence[RunAnalysis], rng: np.random.Generator, *,
                          settings: AnalysisSettings = AnalysisSettings(),
                          estimator: str = "far_field", lag: int = 0, window=None,
                          n_boot: int = 400, level: float = 0.9) -> AngleMeasurement:
    """``theta_max`` from the C maps of runs of one case (see the module docstring).

    ``estimator``: ``"far_field"`` (harmonic, compared with the theory), ``"far_field_gauss"`` or
    ``"paper"``. Runs lacking the requested map are skipped.
    """
    if estimator not in ("far_field", "far_field_gauss", "paper", "first_generation"):
        raise ValueError("estimator must be far_field, far_field_gauss, paper or "
                         f"first_generation, got {estimator!r}")
    key = _c_key(settings, window, lag)
    if estimator == "first_generation":
        usable = [a for a in analyses if a.first_generation is not None]
    else:
        usable = [a for a in analyses if key in a.c_maps]
    if not usable:
        return AngleMeasurement(None, None, {}, 0, {"reason": "no run has this C map"})
    if estimator == "first_generation":
        n_pairs = sum(a.first_generation_counts[1] for a in usable)
    elif key[1] == 0:
        n_pairs = sum(a.c_counts.get(key[0], (0, 0, 0, 0))[3] for a in usable)
    else:
        n_pairs = None  # pairs across bins: not counted
    if n_pairs is not None and n_pairs < settings.min_pairs:
        return AngleMeasurement(None, None, {}, len(usable), {
            "reason": f"{n_pairs} event pairs < min_pairs = {settings.min_pairs}",
            "window_frac": list(key[0]), "n_pairs": int(n_pairs)})
    kind = "raw" if estimator == "paper" else "connected"
    if estimator == "first_generation":
        kind = "trigger-first generation"
        items = [(a.beta_deg, a.first_generation, a.geometry.h) for a in usable]
    else:
        items = [(a.beta_deg, a.c_maps[key][kind], a.geometry.h) for a in usable]
    h = usable[0].geometry.h
    box = usable[0].geometry.box
    l_min = min(box)

    def per_beta_maps(sample):
        groups = _by_beta(sample, lambda it: it[0])
        return {beta: average_maps([it[1] for it in group]) for beta, group in groups.items()}

    def profile(maps):
        if estimator == "far_field_gauss":
            r_min, r_max, power = settings.far_r_min_h * h, settings.far_r_max_l * l_min, \
                settings.far_radial_power
        else:
            r_min, r_max, power = settings.paper_r_min_h * h, settings.paper_r_max_l * l_min, 0.0
        profiles = []
        for n_bins in (settings.c_bins, 24, 12):
            try:
                profiles = [angular_profile(m.values, m.x, m.y, r_min, r_max, n_bins,
                                            radial_power=power, frame_deg=beta)
                            for beta, m in maps.items()]
                break
            except ValueError:
                continue
        if not profiles:
            raise FitFailedError("annulus too small for any profile binning")
        theta = profiles[0][0]
        mean = np.mean([p for _, p in profiles], axis=0)
        return theta, symmetrised_profile(theta, mean)

    def statistic(sample):
        maps = per_beta_maps(sample)
        if estimator in ("far_field", "first_generation"):
            thetas, values = [], []
            for beta, m in maps.items():
                t, v = annulus_points(m.values, m.x, m.y, settings.far_r_min_h * h,
                                      settings.far_r_max_l * l_min, settings.far_radial_power,
                                      frame_deg=beta)
                thetas.append(t)
                values.append(v)
            return harmonic_fit(np.concatenate(thetas), np.concatenate(values),
                                settings.kmax).theta_sym_deg
        theta, prof = profile(maps)
        return fit_single_peak(theta, prof, window_deg=(0.0, 90.0)).peak.center_deg

    estimate = _safe(statistic, items)
    betas = [round(it[0], 9) for it in items]
    boot = _stratified_bootstrap(items, betas, statistic, rng, n_boot, level) \
        if estimate is not None else None
    per_beta = {beta: _safe(statistic, group)
                for beta, group in _by_beta(items, lambda it: it[0]).items()}
    details = {
        "window_frac": list(key[0]), "lag_bins": key[1],
        "bin_width_frac": settings.bin_width_frac, "map": kind,
        "n_events": int(sum(a.c_counts.get(key[0], (0, 0, 0, 0))[2] for a in usable)),
        "n_nonempty_bins": int(sum(a.c_counts.get(key[0], (0, 0, 0, 0))[1] for a in usable)),
        "n_pairs": None if n_pairs is None else int(n_pairs),
    }
    if estimator == "first_generation":
        details.update(n_events=int(sum(a.first_generation_counts[1] for a in usable)),
                       n_avalanches=int(sum(a.first_generation_counts[0] for a in usable)))
        details.pop("n_nonempty_bins")
        details.pop("lag_bins")
    if estimator in ("far_field", "first_generation"):
        details.update(r_range_h=[settings.far_r_min_h, settings.far_r_max_l * l_min / h],
                       kmax=settings.kmax, radial_power=settings.far_radial_power)
    elif estimator == "far_field_gauss":
        details.update(r_range_h=[settings.far_r_min_h, settings.far_r_max_l * l_min / h],
                       radial_power=settings.far_radial_power)
    else:
        details.update(r_range_h=[settings.paper_r_min_h, settings.paper_r_max_l * l_min / h],
                       radial_power=0.0)
    return AngleMeasurement(estimate, boot, per_beta, len(usable), details)


def average_structure_map(analyses: Sequence[RunAnalysis], centre: float) -> CorrelationMap:
    """Realisation average of the ``S(r)`` maps of the window ``centre`` (paper Figs. 4-5).

    Maps are in the box frame, so all runs must share one loading angle ``beta``; runs without that
    window are skipped. The map is cropped to ``|x|, |y| <= L/4`` (see :func:`analyse_run`)."""
    maps = [a.s_maps[centre] for a in analyses if centre in a.s_maps]
    if not maps:
        raise ValueError(f"centre: no run has an S map at {centre} eps_y")
    betas = {round(a.beta_deg, 9) for a in analyses if centre in a.s_maps}
    if len(betas) > 1:
        raise ValueError(f"analyses: box-frame maps of different beta {sorted(betas)} cannot be "
                         "averaged; select one beta")
    return average_maps(maps)


def structure_profile(analyses: Sequence[RunAnalysis], centres: Sequence[float], *,
                      settings: AnalysisSettings = AnalysisSettings()
                      ) -> tuple[np.ndarray, np.ndarray, dict]:
    """Beta-averaged, loading-frame, symmetrised ``S(theta)`` of the windows ``centres``.

    Returns ``(theta_deg, profile, per_beta_profiles)`` (per-beta profiles symmetrised too).
    """
    items = [(a.beta_deg, a.s_maps[c], a.geometry.h, min(a.geometry.box))
             for a in analyses for c in centres if c in a.s_maps]
    if not items:
        raise FitFailedError("no S map in the requested windows")
    return _structure_profile(items, settings)


def _structure_profile(items, settings):
    h, l_min = items[0][2], items[0][3]
    per_beta = {}
    for beta, group in _by_beta(items, lambda it: it[0]).items():
        m = average_maps([it[1] for it in group])
        theta, prof = angular_profile(m.values, m.x, m.y, settings.s_r_min_h * h,
                                      settings.s_r_max_l * l_min, settings.s_bins, frame_deg=beta)
        per_beta[beta] = symmetrised_profile(theta, prof)
    mean = np.mean(list(per_beta.values()), axis=0)
    return theta, mean, per_beta


def theta_sh_measurement(analyses: Sequence[RunAnalysis], rng: np.random.Generator, *,
                         settings: AnalysisSettings = AnalysisSettings(),
                         centres: Sequence[float] | None = None, n_boot: int = 400,
                         level: float = 0.9) -> AngleMeasurement:
    """``theta_sh`` from the S maps of the windows ``centres`` (default: those ``>=
    late_min_frac``), bootstrapped over runs (each run's windows stay together)."""
    if centres is None:
        centres = [c for c in settings.s_centres_frac if c >= settings.late_min_frac]
    centres = list(centres)
    usable = [a for a in analyses if any(c in a.s_maps for c in centres)]
    if not usable:
        return AngleMeasurement(None, None, {}, 0, {"reason": "no run reaches these windows"})
    items = list(usable)

    def statistic(sample):
        theta, prof, _ = structure_profile(sample, centres, settings=settings)
        return fit_two_peaks(theta, prof).theta_sh_deg

    estimate = _safe(statistic, items)
    betas = [round(a.beta_deg, 9) for a in items]
    boot = _stratified_bootstrap(items, betas, statistic, rng, n_boot, level) \
        if estimate is not None else None
    per_beta = {beta: _safe(statistic, group)
                for beta, group in _by_beta(items, lambda a: a.beta_deg).items()}
    h = usable[0].geometry.h
    details = {"windows_frac": centres, "width_frac": settings.s_width_frac,
               "r_range_h": [settings.s_r_min_h,
                             settings.s_r_max_l * min(usable[0].geometry.box) / h],
               "n_bins": settings.s_bins, "symmetrised": True,
               "n_events": int(sum(a.s_counts.get(c, 0) for a in usable for c in centres))}
    return AngleMeasurement(estimate, boot, per_beta, len(usable), details)


def theta_sh_versus_strain(analyses: Sequence[RunAnalysis], *,
                           settings: AnalysisSettings = AnalysisSettings()) -> dict:
    """``eps_c -> theta_sh`` (None where the two-peak fit fails), beta-averaged, per window."""
    out = {}
    for centre in settings.s_centres_frac:
        try:
            theta, prof, _ = structure_profile(analyses, [centre], settings=settings)
            out[centre] = fit_two_peaks(theta, prof).theta_sh_deg
        except (FitFailedError, ValueError):
            out[centre] = None
    return out


def mean_with_ci(values: Sequence[float], rng: np.random.Generator, *, n_boot: int = 1000,
                 level: float = 0.9) -> tuple[float, BootstrapResult | None]:
    """Mean of per-run values and its bootstrap interval (None with fewer than 2 values)."""
    vals = [float(v) for v in values]
    if not vals:
        raise ValueError("values must not be empty")
    mean = float(np.mean(vals))
    if len(vals) < 2:
        return mean, None
    return mean, bootstrap_ci(vals, lambda s: float(np.mean(s)), rng, n_boot=n_boot, level=level)


__all__ = [
    "AnalysisSettings",
    "AngleMeasurement",
    "RunAnalysis",
    "analyse_run",
    "average_structure_map",
    "mean_with_ci",
    "structure_profile",
    "theta_max_measurement",
    "theta_sh_measurement",
    "theta_sh_versus_strain",
]

