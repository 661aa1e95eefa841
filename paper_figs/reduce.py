"""Data reductions shared by the paper figures (pure numpy on run records; unit-tested).

Conventions (see :mod:`mcepm.sim.records`): the stress-strain table has one row per recorded
instant, with non-decreasing ``strain``; in the quasi-static protocol an avalanche relaxes at a
single strain (several rows at the same strain, the stress dropping) and the loading between two
avalanches is purely elastic, so the curve is exactly piecewise linear between consecutive rows.
``start_*`` arrays log every event start (element, strain, sub-step, whether ``p < 0``).
"""
from __future__ import annotations

import math

import numpy as np


def curve_at(strain, values, grid) -> np.ndarray:
    """Values of the recorded curve ``values(strain)`` at the strains ``grid``.

    ``strain`` is non-decreasing (repeated strains = an avalanche). At a grid strain ``x`` the
    value is interpolated linearly between the *last* row with ``strain <= x`` (the state after the
    avalanches at that strain) and the next row; exactly at the last recorded strain it is the last
    row. Grid strains outside ``[strain[0], strain[-1]]`` give NaN.
    """
    strain = np.asarray(strain, dtype=float)
    values = np.asarray(values, dtype=float)
    grid = np.atleast_1d(np.asarray(grid, dtype=float))
    if strain.ndim != 1 or strain.shape != values.shape or strain.size == 0:
        raise ValueError("strain and values must be 1-D arrays of the same non-zero length")
    if np.any(np.diff(strain) < 0):
        raise ValueError("strain must be non-decreasing")
    last = np.searchsorted(strain, grid, side="right") - 1
    inside = (last >= 0) & (grid <= strain[-1])
    i = np.clip(last, 0, strain.size - 1)
    j = np.minimum(i + 1, strain.size - 1)
    span = strain[j] - strain[i]
    weight = np.where(span > 0, (grid - strain[i]) / np.where(span > 0, span, 1.0), 0.0)
    out = values[i] + weight * (values[j] - values[i])
    return np.where(inside, out, np.nan)


def peak(strain, sigma) -> tuple[float, float]:
    """``(peak stress, strain at the peak)`` of one stress-strain curve (first maximum)."""
    sigma = np.asarray(sigma, dtype=float)
    index = int(np.argmax(sigma))
    return float(sigma[index]), float(np.asarray(strain, dtype=float)[index])


def measured_yield(peaks, mu: float = 1.0) -> tuple[float, float]:
    """The paper's ``(sigma_y, eps_y)``: ``sigma_y`` the mean peak stress of the samples shown and
    ``eps_y = sigma_y / (2 mu)``."""
    peaks = np.asarray(peaks, dtype=float)
    if peaks.size == 0:
        raise ValueError("need at least one peak stress")
    sigma_y = float(peaks.mean())
    return sigma_y, sigma_y / (2.0 * mu)


def active_elements(start_strain, start_element, strain: float, half_width: float,
                    start_tension=None, *, include_tension: bool = True) -> np.ndarray:
    """Sorted unique elements that started an event at ``|start_strain - strain| <= half_width``.

    In the quasi-static protocol every avalanche happens at one strain, so "the active sites at
    strain eps" are those of the avalanches in a narrow window around eps. ``include_tension=False``
    drops events that started with ``p < 0`` (needs ``start_tension``).
    """
    start_strain = np.asarray(start_strain, dtype=float)
    start_element = np.asarray(start_element)
    if start_strain.shape != start_element.shape:
        raise ValueError("start_strain and start_element must have the same shape")
    if half_width < 0:
        raise ValueError(f"half_width must be >= 0, got {half_width}")
    keep = np.abs(start_strain - strain) <= half_width
    if not include_tension:
        if start_tension is None:
            raise ValueError("include_tension=False needs start_tension")
        keep &= ~np.asarray(start_tension, dtype=bool)
    return np.unique(start_element[keep])


def window_average(strain, values, window, points: int = 401) -> float:
    """Strain-weighted mean of the curve over ``window = (lo, hi)`` (``curve_at`` on ``points``
    equally spaced strains; rows cluster at avalanches, so a plain row mean would weight them).
    NaN if the window lies outside the recorded strains."""
    lo, hi = float(window[0]), float(window[1])
    if not hi >= lo:
        raise ValueError(f"window must satisfy lo <= hi, got {window}")
    sampled = curve_at(strain, values, np.linspace(lo, hi, points))
    return float(np.mean(sampled)) if np.all(np.isfinite(sampled)) else math.nan


def residual_window(strain_max: float, fraction: float = 0.25) -> tuple[float, float]:
    """The strain window of the residual strength: the last ``fraction`` of the loading."""
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    return (1.0 - fraction) * strain_max, strain_max


def residual_strength(strain, sigma, pressure, window) -> tuple[float, float]:
    """``(sigma_r, p_r)``: strain-weighted means of ``sigma`` and ``pressure`` over ``window``."""
    return window_average(strain, sigma, window), window_average(strain, pressure, window)


def mohr_coulomb_fit(pressure, strength) -> dict[str, float]:
    """Least-squares line ``strength = p sin(phi_r) + c_r cos(phi_r)`` (``numpy.polyfit``).

    Returns ``slope``, ``intercept``, ``phi_r_deg`` and ``c_r``. Fallback until
    ``mcepm.validation`` offers an envelope fit (see :mod:`mcepm.paper_figs.fig6_envelope`).
    """
    pressure = np.asarray(pressure, dtype=float)
    strength = np.asarray(strength, dtype=float)
    if pressure.shape != strength.shape or np.unique(pressure).size < 2:
        raise ValueError("need matching arrays with at least two distinct pressures")
    slope, intercept = np.polyfit(pressure, strength, 1)
    if not -1.0 < slope < 1.0:
        raise ValueError(f"fitted slope {slope:.3g} is not a sine of a friction angle")
    phi_r = math.asin(slope)
    return {"slope": float(slope), "intercept": float(intercept),
            "phi_r_deg": math.degrees(phi_r), "c_r": float(intercept / math.cos(phi_r))}


def event_counts(start_element, start_tension, n_elements: int) -> tuple[np.ndarray, np.ndarray]:
    """Per element: number of event starts, and of those started in tension (``p < 0``)."""
    start_element = np.asarray(start_element, dtype=np.int64)
    tension = np.asarray(start_tension, dtype=bool)
    return (np.bincount(start_element, minlength=n_elements),
            np.bincount(start_element[tension], minlength=n_elements))


def most_active_element(start_element, start_tension, n_elements: int) -> int:
    """The element with the most event starts among those that never yielded in tension (all
    elements if every one did); ties go to the lowest id. Deterministic."""
    counts, tension = event_counts(start_element, start_tension, n_elements)
    candidates = np.flatnonzero(tension == 0)
    if candidates.size == 0 or counts[candidates].max() == 0:
        candidates = np.arange(n_elements)
    return int(candidates[np.argmax(counts[candidates])])  # argmax: first (lowest id) of ties


def yield_rows(substep, start_substep, start_element, element: int) -> np.ndarray:
    """Rows of the stress-strain table at which ``element`` started its events.

    An event that starts at sub-step count ``s`` is at yield in the last row recorded with
    ``substep == s`` (the trigger row of an avalanche, or the row after the sub-step in which the
    element crossed its threshold). ``substep`` must be non-decreasing.
    """
    substep = np.asarray(substep)
    starts = np.asarray(start_substep)[np.asarray(start_element) == element]
    rows = np.searchsorted(substep, starts, side="right") - 1
    if np.any(rows < 0) or np.any(substep[rows] != starts):
        raise ValueError("some event starts have no stress-strain row with their sub-step")
    return rows
