"""Spatial correlations of activity-density fields.

Maps
----
* :func:`density_correlation` -- the paper's one-time density correlation
  ``S(r) = < [rho(r') - rho_bar] [rho(r' + r) - rho_bar] >`` (Sec. 4.1), always *connected*: each
  field's own grid mean ``rho_bar`` is subtracted.
* :func:`two_time_correlation` -- the paper's two-time correlation (Sec. 4.3)
  ``C(r, d_eps) = < rho(r' + r, eps + d_eps) rho(r', eps) >``, averaged over snapshot pairs
  (``connected=False``, the paper's definition, means *not* subtracted) or its connected version
  ``< drho(r' + r, eps + d_eps) drho(r', eps) >`` with each field's mean subtracted
  (``connected=True``). The two differ by the constant ``mean(rho_late) * mean(rho_early)``
  averaged over the pairs.
* :func:`strain_window_pairs` picks the pairs ``(eps, eps + d_eps)`` with ``eps`` in the paper's
  averaging window ``[eps_1, eps_2]``; :func:`average_maps` averages maps over realisations.

All maps are periodic (2D FFT) and returned *centred* (``numpy.fft.fftshift``): ``values[iy, ix]``
is the correlation at lag ``(x[ix], y[iy])`` with ``x = (ix - nx // 2) * lx / nx`` and likewise for
``y``; the zero lag sits at ``[ny // 2, nx // 2]``. The spatial average ``<...>_r'`` is the mean
over the ``nx * ny`` grid cells.

The angular reduction of these maps (``S(theta)``, ``C(theta)``, harmonic fits) lives in
:mod:`mcepm.validation.observables.angular`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mcepm.validation._checks import (
    box_lengths,
    finite_array,
    finite_float,
    frozen_copy,
    int_at_least,
    non_negative_float,
    positive_float,
)
from mcepm.validation.observables.density import density_fluctuation


@dataclass(frozen=True, eq=False)
class CorrelationMap:
    """A centred correlation map with its lag axes.

    Parameters
    ----------
    values : numpy.ndarray, shape (ny, nx)
        Correlation at lag ``(x[ix], y[iy])``; zero lag at ``[ny // 2, nx // 2]``.
    x : numpy.ndarray, shape (nx,)
        Lag coordinates along x, ``(ix - nx // 2) * lx / nx``.
    y : numpy.ndarray, shape (ny,)
        Lag coordinates along y, ``(iy - ny // 2) * ly / ny``.
    n_samples : int
        Number of fields (or snapshot pairs) averaged into ``values`` (>= 1); the weight of this
        map in :func:`average_maps`.
    """

    values: np.ndarray
    x: np.ndarray
    y: np.ndarray
    n_samples: int

    def __post_init__(self) -> None:
        values = finite_array("values", self.values, 2)
        x = finite_array("x", self.x, 1)
        y = finite_array("y", self.y, 1)
        if values.shape != (y.size, x.size):
            raise ValueError(
                f"values must have shape (ny, nx) = ({y.size}, {x.size}), got {values.shape}"
            )
        int_at_least("n_samples", self.n_samples, 1)
        for name, arr in (("values", values), ("x", x), ("y", y)):
            object.__setattr__(self, name, frozen_copy(arr))


def lag_axes(shape: Sequence[int], box: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Centred lag axes of a periodic grid.

    Parameters
    ----------
    shape : pair of int
        Grid shape ``(ny, nx)``, both >= 2.
    box : pair of float
        Box lengths ``(lx, ly)``.

    Returns
    -------
    x : numpy.ndarray, shape (nx,)
        ``(ix - nx // 2) * lx / nx``.
    y : numpy.ndarray, shape (ny,)
        ``(iy - ny // 2) * ly / ny``.
    """
    lx, ly = box_lengths("box", box)
    try:
        ny, nx = shape
    except (TypeError, ValueError):
        raise ValueError(f"shape must be a pair (ny, nx), got {shape!r}") from None
    ny = int_at_least("shape[0] (ny)", ny, 2)
    nx = int_at_least("shape[1] (nx)", nx, 2)
    return (np.arange(nx) - nx // 2) * (lx / nx), (np.arange(ny) - ny // 2) * (ly / ny)


def _stack(name: str, fields: np.ndarray) -> np.ndarray:
    """Fields as an array of shape (n, ny, nx), n >= 1, ny, nx >= 2."""
    arr = finite_array(name, fields, (2, 3))
    arr = arr.reshape((-1,) + arr.shape[-2:])
    if min(arr.shape[-2:]) < 2:
        raise ValueError(f"{name} must have ny, nx >= 2, got shape {arr.shape}")
    return arr


def _cross(early: np.ndarray, late: np.ndarray, box: Sequence[float]) -> CorrelationMap:
    """Mean over the stack of (1/N) sum_r' early(r') late(r' + r), centred."""
    ny, nx = early.shape[-2:]
    spec = np.conj(np.fft.rfft2(early)) * np.fft.rfft2(late)
    corr = np.fft.irfft2(spec, s=(ny, nx)).mean(axis=0) / (nx * ny)
    x, y = lag_axes((ny, nx), box)
    return CorrelationMap(values=np.fft.fftshift(corr), x=x, y=y, n_samples=early.shape[0])


def density_correlation(fields: np.ndarray, box: Sequence[float]) -> CorrelationMap:
    """One-time density correlation ``S(r)``, averaged over fields.

    Parameters
    ----------
    fields : array_like, shape (ny, nx) or (n_fields, ny, nx)
        Density fields (e.g. from :func:`mcepm.validation.observables.density.activity_density`).
    box : pair of float
        Box lengths ``(lx, ly)``.

    Returns
    -------
    CorrelationMap
        ``S(r) = mean_fields (1/N) sum_r' drho(r') drho(r' + r)`` with ``drho = rho - mean(rho)``
        per field and ``N = nx ny``; ``n_samples = n_fields``. ``S(0)`` is the mean variance.
    """
    delta = density_fluctuation(_stack("fields", fields))
    return _cross(delta, delta, box)


def two_time_correlation(
    early: np.ndarray, late: np.ndarray, box: Sequence[float], *, connected: bool = False
) -> CorrelationMap:
    """Two-time correlation ``C(r, d_eps)`` averaged over snapshot pairs.

    Parameters
    ----------
    early : array_like, shape (ny, nx) or (n_pairs, ny, nx)
        Density fields at strains ``eps`` (pair ``k`` is ``(early[k], late[k])``).
    late : array_like, same shape as ``early``
        Density fields at strains ``eps + d_eps``.
    box : pair of float
        Box lengths ``(lx, ly)``.
    connected : bool, default False
        False: the paper's ``C(r) = < rho_late(r' + r) rho_early(r') >`` (raw product, no mean
        subtracted; the mean over pairs is the strain-window average when the pairs sample the
        window uniformly). True: the connected version
        ``< drho_late(r' + r) drho_early(r') >`` with each field's grid mean subtracted first.

    Returns
    -------
    CorrelationMap
        Centred map, ``n_samples = n_pairs``. Lag ``r`` points from the early event to the late
        one: a late field equal to the early one shifted by ``+s`` peaks at ``r = s``.
    """
    a = _stack("early", early)
    b = _stack("late", late)
    if a.shape != b.shape:
        raise ValueError(f"late must have the shape of early {a.shape}, got {b.shape}")
    if connected:
        a, b = density_fluctuation(a), density_fluctuation(b)
    return _cross(a, b, box)


def strain_window_pairs(
    strains: np.ndarray,
    delta_strain: float,
    strain_min: float,
    strain_max: float,
    tolerance: float,
) -> np.ndarray:
    """Snapshot pairs ``(eps, eps + d_eps)`` with ``eps`` in ``[strain_min, strain_max]``.

    Parameters
    ----------
    strains : array_like, shape (n_snap,)
        Strictly increasing strains of the snapshots of one run.
    delta_strain : float
        Strain separation ``d_eps`` of a pair (> 0).
    strain_min, strain_max : float
        Averaging window of the early snapshot, ``strain_min <= strain_max`` (paper:
        ``0.25 eps_y`` and ``0.7 eps_y``).
    tolerance : float
        Largest accepted ``|eps_j - eps_i - d_eps|`` (>= 0); the nearest ``j`` is taken.

    Returns
    -------
    numpy.ndarray of int, shape (n_pairs, 2)
        Rows ``(i, j)``: indices of the early and late snapshots, in increasing ``i``.

    Raises
    ------
    ValueError
        If no early snapshot in the window has a partner within ``tolerance``.
    """
    eps = finite_array("strains", strains, 1)
    if eps.size > 1 and np.any(np.diff(eps) <= 0.0):
        raise ValueError("strains must be strictly increasing")
    d_eps = positive_float("delta_strain", delta_strain)
    lo = finite_float("strain_min", strain_min)
    hi = finite_float("strain_max", strain_max)
    if hi < lo:
        raise ValueError(f"strain_max must be >= strain_min={lo}, got {hi}")
    tol = non_negative_float("tolerance", tolerance)
    early = np.flatnonzero((eps >= lo) & (eps <= hi))
    target = eps[early] + d_eps
    right = np.minimum(np.searchsorted(eps, target), eps.size - 1)
    left = np.maximum(right - 1, 0)
    late = np.where(np.abs(eps[left] - target) <= np.abs(eps[right] - target), left, right)
    keep = (np.abs(eps[late] - target) <= tol) & (late > early)
    if not np.any(keep):
        raise ValueError(
            f"strain_min, strain_max: no snapshot in [{lo}, {hi}] has a partner at +{d_eps} "
            f"within tolerance {tol}"
        )
    return np.column_stack([early[keep], late[keep]])


def average_maps(maps: Sequence[CorrelationMap]) -> CorrelationMap:
    """Average correlation maps over realisations, weighted by ``n_samples``.

    Parameters
    ----------
    maps : sequence of CorrelationMap
        Maps on identical lag axes (one per realisation, repeats allowed, as in a bootstrap
        resample).

    Returns
    -------
    CorrelationMap
        ``sum_m n_m values_m / sum_m n_m`` -- the same as correlating all fields at once;
        ``n_samples = sum_m n_m``.
    """
    maps = list(maps)
    if not maps:
        raise ValueError("maps must contain at least one CorrelationMap")
    first = maps[0]
    for m in maps[1:]:
        if m.values.shape != first.values.shape or not (
            np.allclose(m.x, first.x) and np.allclose(m.y, first.y)
        ):
            raise ValueError("maps must all share the lag axes of maps[0]")
    weights = np.array([m.n_samples for m in maps], dtype=float)
    values = np.tensordot(weights, np.stack([m.values for m in maps]), axes=1) / weights.sum()
    return CorrelationMap(values=values, x=first.x, y=first.y, n_samples=int(weights.sum()))


def crop_map(corr: CorrelationMap, r_max: float) -> CorrelationMap:
    """The central part of a centred map that still holds every lag with ``|x|, |y| <= r_max``.

    The cropped axes stay centred lag axes (``x[m // 2] = 0``, half extent ``>= r_max``), so
    annulus reductions with ``r < r_max`` give the same result on the cropped map. A map already
    smaller than that is returned unchanged.
    """
    limit = positive_float("r_max", r_max)
    keep = []
    for axis in (corr.x, corr.y):
        n = axis.size
        step = float(axis[1] - axis[0])
        k = int(np.ceil(limit / step)) + 1
        if 2 * k >= n:
            keep.append(slice(0, n))
        else:
            keep.append(slice(n // 2 - k, n // 2 + k))
    sx, sy = keep
    return CorrelationMap(
        values=corr.values[sy, sx], x=corr.x[sx], y=corr.y[sy], n_samples=corr.n_samples
    )
