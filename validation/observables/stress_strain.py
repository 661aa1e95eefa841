"""Stress-strain observables of a run: peak, yield strain, residual strength.

The macroscopic record (``mcepm.sim.records``) has one row after every relaxation sub-step and one
at every avalanche trigger, in the loading frame. With the quasistatic protocol the curve
``sigma(eps)`` is piecewise linear: it rises elastically between avalanches (from the last row of
one avalanche to the trigger row of the next) and drops at fixed strain during an avalanche. The
trapezoid rule over the rows in record order is therefore the *exact* strain average of that
curve: rows at equal strain contribute zero width.

Definitions
-----------
* ``sigma_peak`` -- the largest ``sigma`` of the record (a trigger row: the stress just before an
  avalanche); ``strain_peak`` its strain.
* ``eps_y = sigma_peak / (2 mu)`` -- the paper's yield strain.
* ``sigma_r`` (residual strength) -- the strain average of ``sigma`` over the last
  ``residual_fraction`` of the loaded strain range, ``[(1 - f) eps_max, eps_max]`` (default
  ``f = 1/4``: ``[2.25, 3]`` nominal ``eps_y`` for a run to ``3 eps_y``, ``[3, 4]`` for the paper's
  ``4 eps_y``); ``p_r`` the strain average of the pressure over the same range. Whether the curve
  has reached a plateau there is not checked (at low pressure it may still harden).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mcepm.validation._checks import finite_array, finite_float
from mcepm.validation.observables.activity import strain_of_stress


def strain_average(strain: np.ndarray, values: np.ndarray, lo: float, hi: float) -> float:
    """Strain average of a piecewise-linear record over ``[lo, hi]``.

    Parameters
    ----------
    strain : array_like, shape (n,)
        Non-decreasing strains of the rows, in record order.
    values : array_like, shape (n,)
        Values at the rows (a row pair at equal strain is a jump).
    lo, hi : float
        Range, ``strain[0] <= lo < hi <= strain[-1]``.
    """
    e = finite_array("strain", strain, 1)
    v = finite_array("values", values, 1)
    if v.shape != e.shape:
        raise ValueError(f"values must have the shape of strain {e.shape}, got {v.shape}")
    if np.any(np.diff(e) < 0.0):
        raise ValueError("strain must be non-decreasing")
    a, b = finite_float("lo", lo), finite_float("hi", hi)
    if not e[0] <= a < b <= e[-1]:
        raise ValueError(f"lo, hi must satisfy {e[0]} <= lo < hi <= {e[-1]}, got ({a}, {b})")
    seg_lo, seg_hi = e[:-1], e[1:]
    width = seg_hi - seg_lo
    left = np.clip(seg_lo, a, b)
    right = np.clip(seg_hi, a, b)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(width > 0, (v[1:] - v[:-1]) / np.where(width > 0, width, 1.0), 0.0)
    v_left = v[:-1] + slope * (left - seg_lo)
    v_right = v[:-1] + slope * (right - seg_lo)
    return float(np.sum(0.5 * (v_left + v_right) * (right - left)) / (b - a))


@dataclass(frozen=True)
class StressStrainSummary:
    """Observables of one stress-strain curve (see the module docstring); stresses in units of the
    mean cohesion, strains absolute."""

    sigma_peak: float
    p_peak: float
    strain_peak: float
    eps_y: float
    peak_strain_over_eps_y: float
    sigma_r: float
    p_r: float
    residual_range: tuple[float, float]
    strain_max: float
    pressure: float

    def as_dict(self) -> dict:
        return asdict(self)


def stress_strain_summary(run, residual_fraction: float = 0.25) -> StressStrainSummary:
    """:class:`StressStrainSummary` of a :class:`mcepm.sim.run_file.RunFile`."""
    f = finite_float("residual_fraction", residual_fraction)
    if not 0.0 < f <= 1.0:
        raise ValueError(f"residual_fraction must lie in (0, 1], got {residual_fraction!r}")
    records = run.records
    strain = np.asarray(records["strain"], dtype=float)
    sigma = np.asarray(records["sigma"], dtype=float)
    pressure = np.asarray(records["p"], dtype=float)
    i = int(np.argmax(sigma))
    eps_max = float(strain[-1])
    lo = (1.0 - f) * eps_max
    sigma_peak = float(sigma[i])
    eps_y = strain_of_stress(run.parameters, sigma_peak)
    return StressStrainSummary(
        sigma_peak=sigma_peak,
        p_peak=float(pressure[i]),
        strain_peak=float(strain[i]),
        eps_y=eps_y,
        peak_strain_over_eps_y=float(strain[i]) / eps_y,
        sigma_r=strain_average(strain, sigma, lo, eps_max),
        p_r=strain_average(strain, pressure, lo, eps_max),
        residual_range=(lo, eps_max),
        strain_max=eps_max,
        pressure=float(run.parameters.loading.pressure),
    )


def mean_curve(runs, strain_grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation over runs of ``sigma`` on a strain grid.

    Each run's curve is sampled at the grid strains (the value after any jump at that strain: the
    last row with ``strain <= eps``). Returns ``(mean (n_grid,), std (n_grid,))``.
    """
    grid = finite_array("strain_grid", strain_grid, 1)
    curves = []
    for run in runs:
        strain = np.asarray(run.records["strain"], dtype=float)
        sigma = np.asarray(run.records["sigma"], dtype=float)
        idx = np.searchsorted(strain, grid, side="right") - 1
        idx = np.clip(idx, 0, strain.size - 1)
        # linear elastic loading between rows: interpolate from the last row at or below
        nxt = np.minimum(idx + 1, strain.size - 1)
        width = strain[nxt] - strain[idx]
        frac = np.where(width > 0, (grid - strain[idx]) / np.where(width > 0, width, 1.0), 0.0)
        frac = np.clip(frac, 0.0, 1.0)
        curves.append(sigma[idx] + frac * (sigma[nxt] - sigma[idx]))
    if not curves:
        raise ValueError("runs must hold at least one run")
    stack = np.stack(curves)
    return stack.mean(axis=0), stack.std(axis=0)


__all__ = ["StressStrainSummary", "mean_curve", "strain_average", "stress_strain_summary"]
