"""Data reductions of the paper figures that :mod:`mcepm.validation` does not provide (pure numpy
on run records; unit-tested). Stress-strain observables (peak, residual strength, mean curves),
activity windows and the envelope fit come from ``mcepm.validation.stress_strain``,
``mcepm.validation.activity`` and ``mcepm.validation.envelope``, so the figures show the numbers
``mcepm validate`` checks.

Conventions (see :mod:`mcepm.sim.records`): the stress-strain table has one row per recorded
instant with non-decreasing ``substep``; ``start_*`` arrays log every event start (element,
strain, sub-step, whether ``p < 0``).
"""
from __future__ import annotations

import numpy as np


def measured_yield(peaks, mu: float = 1.0) -> tuple[float, float]:
    """The paper's ``(sigma_y, eps_y)``: ``sigma_y`` the mean peak stress of the samples shown and
    ``eps_y = sigma_y / (2 mu)``."""
    peaks = np.asarray(peaks, dtype=float)
    if peaks.size == 0:
        raise ValueError("need at least one peak stress")
    sigma_y = float(peaks.mean())
    return sigma_y, sigma_y / (2.0 * mu)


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


def active_sites(run, strain: float, half_width: float) -> np.ndarray:
    """Sorted ids of the elements of ``run`` that started an event with
    ``strain - half_width <= eps < strain + half_width`` (absolute strains).

    The quasi-static protocol relaxes every avalanche at one strain, so "the active sites at strain
    eps" are the elements of the avalanches in a narrow window around eps (event starts of
    :func:`mcepm.validation.activity.start_activity`, tension events included).
    """
    from mcepm.validation.activity import start_activity

    if not half_width > 0:
        raise ValueError(f"half_width must be > 0, got {half_width}")
    return np.flatnonzero(start_activity(run, strain - half_width, strain + half_width) > 0)
