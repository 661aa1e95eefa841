"""Per-run correlation maps of activity across strain: C(r, d_eps) and the first generation.

Both maps are spectra accumulated window by window (one inverse FFT per map); the conventions
(bins of width ``bin_width_frac * eps_y``, lag ``r`` from the early event to the late one, raw and
connected maps) are those of :mod:`mcepm.validation.observables`. Maps are returned centred
(``fftshift``), in the box frame, on the grid of the :class:`NearestElementMap`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcepm.validation.observables.activity import RunGeometry
from mcepm.validation.observables.correlation import CorrelationMap, lag_axes
from mcepm.validation.observables.density import NearestElementMap, activity_density


def two_time_maps(
    geometry: RunGeometry,
    element_map: NearestElementMap,
    counts,
    n_window_bins: int,
    lags: Sequence[int],
) -> dict[int, dict[str, CorrelationMap]]:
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
            "connected": CorrelationMap(
                values=np.fft.fftshift(conn), x=x, y=y, n_samples=n_window_bins
            ),
        }
    return out


def first_generation_map(
    run,
    geometry: RunGeometry,
    element_map: NearestElementMap,
    lo: float,
    hi: float,
    exclude_tension: bool,
):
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
    return (
        CorrelationMap(values=np.fft.fftshift(values), x=x, y=y, n_samples=int(sel.size)),
        int(sel.size),
        n_events,
    )


__all__ = ["first_generation_map", "two_time_maps"]
