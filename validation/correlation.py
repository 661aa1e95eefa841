"""Spatial correlations of activity-density fields and their angular reduction.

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

Angular reduction
-----------------
Angles are measured from the x axis (the extension axis of the loading frame), counter-clockwise.
Correlation maps are centro-symmetric on average (``S(r) = S(-r)``), so ``theta`` is folded modulo
180 degrees. :func:`angular_profile` bins an annulus; :func:`harmonic_angle` fits a low-order
Fourier series in ``2 theta`` on an annulus and returns the angles of its maxima.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from mcepm.validation._checks import (
    box_lengths,
    finite_array,
    finite_float,
    frozen_copy,
    int_at_least,
    non_negative_float,
    positive_float,
)
from mcepm.validation.density import density_fluctuation
from mcepm.validation.errors import FitFailedError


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
        Density fields (e.g. from :func:`mcepm.validation.density.activity_density`).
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


def _annulus(
    field_map: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r_min: float,
    r_max: float,
    radial_power: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Folded angles (rad, in [0, pi)) and values times (r / r_max)^radial_power of the map
    points with r_min <= r < r_max."""
    values = finite_array("field_map", field_map, 2)
    xs = finite_array("x", x, 1)
    ys = finite_array("y", y, 1)
    if values.shape != (ys.size, xs.size):
        raise ValueError(
            f"field_map must have shape (ny, nx) = ({ys.size}, {xs.size}), got {values.shape}"
        )
    extent = []
    for name, axis in (("x", xs), ("y", ys)):
        step = np.diff(axis)
        uniform = axis.size >= 2 and step[0] > 0.0 and np.allclose(step, step[0])
        if not uniform or abs(axis[axis.size // 2]) > 1e-9 * step[0]:
            raise ValueError(
                f"{name} must be a centred lag axis: uniform, increasing, {name}[n // 2] = 0"
            )
        extent.append(axis.size * step[0])
    rmin = positive_float("r_min", r_min)
    rmax = positive_float("r_max", r_max)
    half = 0.5 * min(extent)
    if not rmin < rmax <= half * (1.0 + 1e-12):
        raise ValueError(
            f"r_max must satisfy r_min={rmin} < r_max <= min(lx, ly)/2={half}, got {rmax}"
        )
    power = finite_float("radial_power", radial_power)
    gx, gy = np.meshgrid(xs, ys)
    r = np.hypot(gx, gy)
    sel = (r >= rmin) & (r < rmax)
    theta = np.mod(np.arctan2(gy[sel], gx[sel]), np.pi)
    return theta, values[sel] * (r[sel] / rmax) ** power


def angular_profile(
    field_map: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r_min: float,
    r_max: float,
    n_bins: int,
    *,
    radial_power: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Angular profile of a centred map on the annulus ``r_min <= r < r_max``.

    Parameters
    ----------
    field_map : array_like, shape (ny, nx)
        Centred map, ``field_map[iy, ix]`` at lag ``(x[ix], y[iy])`` (e.g. ``CorrelationMap``).
    x : array_like, shape (nx,)
        Centred lag axis (uniform, increasing, ``x[nx // 2] = 0``), as from :func:`lag_axes`.
    y : array_like, shape (ny,)
        Centred lag axis (uniform, increasing, ``y[ny // 2] = 0``).
    r_min, r_max : float
        Annulus radii, ``0 < r_min < r_max <= min(lx, ly) / 2`` where ``lx = nx dx``; the zero
        lag (undefined angle, the variance spike) is always excluded. Up to ``L/2`` every point's
        centro-symmetric partner lies in the map.
    n_bins : int
        Number of angular bins on [0 deg, 180 deg); a positive multiple of 4.
    radial_power : float, default 0
        Each value is multiplied by ``(r / r_max) ** radial_power`` before averaging. With 0 the
        profile is a plain annulus mean, dominated by the inner radii when the map decays. For a
        far field decaying as ``r^-p`` use ``p``: every radius then weighs alike, which also
        removes the lattice artefact of the plain mean (bins along the lattice axes and diagonals
        hold more points at small ``r``, so a decaying map shows spikes there).

    Returns
    -------
    theta_deg : numpy.ndarray, shape (n_bins,)
        Bin centres ``k * 180 / n_bins`` in degrees, ``k = 0 .. n_bins - 1``.
    profile : numpy.ndarray, shape (n_bins,)
        Mean of the (weighted) map over the annulus points in each bin.

    Notes
    -----
    Folding merges the lags ``r`` and ``-r``: for a map that is not centro-symmetric (e.g. a
    two-time correlation of a few pairs) the profile is the mean of the two.

    Bin convention: the angle of each point is folded, ``theta mod 180 deg``, and bin ``k`` holds
    ``theta`` in ``[k w - w/2, k w + w/2)`` modulo 180 deg, ``w = 180 / n_bins``: bins are centred
    on their labels and bin 0 straddles 0/180 deg. With ``n_bins`` a multiple of 4 the lattice
    axes (0, 90 deg) and diagonals (45, 135 deg) -- the only lattice directions at a rational
    number of degrees -- fall on bin centres, so no grid point sits on a bin edge and rotating the
    map by 90 degrees rolls the profile by exactly ``n_bins / 2`` bins.

    Raises
    ------
    ValueError
        If an argument is out of range or the annulus leaves a bin empty.
    """
    n = int_at_least("n_bins", n_bins, 4)
    if n % 4:
        raise ValueError(f"n_bins must be a positive multiple of 4, got {n_bins!r}")
    theta, values = _annulus(field_map, x, y, r_min, r_max, radial_power)
    width = np.pi / n
    k = np.floor(np.mod(theta + 0.5 * width, np.pi) / width).astype(np.int64) % n
    counts = np.bincount(k, minlength=n)
    if np.any(counts == 0):
        raise ValueError(
            f"n_bins={n}: {int(np.sum(counts == 0))} angular bins hold no grid point of the "
            f"annulus [{r_min}, {r_max}); widen the annulus or use fewer bins"
        )
    profile = np.bincount(k, weights=values, minlength=n) / counts
    return np.arange(n) * (180.0 / n), profile


@dataclass(frozen=True, eq=False)
class HarmonicAngle:
    """Maxima of a fitted Fourier series ``a0 + sum_k [a_k cos 2k theta + b_k sin 2k theta]``.

    Parameters
    ----------
    theta_deg : float
        Angle of the maximum of the series on the open interval (0, 90) degrees.
    theta_mirror_deg : float
        Angle of the maximum on (90, 180) degrees (``180 - theta_deg`` for a pattern symmetric
        about the loading axes).
    theta_sym_deg : float
        Symmetric estimate ``(theta_deg + 180 - theta_mirror_deg) / 2``, in (0, 90).
    coefficients : numpy.ndarray, shape (2 kmax + 1,)
        ``[a0, a_1, b_1, ..., a_kmax, b_kmax]``.
    """

    theta_deg: float
    theta_mirror_deg: float
    theta_sym_deg: float
    coefficients: np.ndarray

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("theta_deg", 0.0, 90.0),
            ("theta_mirror_deg", 90.0, 180.0),
            ("theta_sym_deg", 0.0, 90.0),
        ):
            value = finite_float(name, getattr(self, name))
            if not lo < value < hi:
                raise ValueError(f"{name} must lie in ({lo}, {hi}) degrees, got {value}")
        coeffs = finite_array("coefficients", self.coefficients, 1)
        if coeffs.size < 3 or coeffs.size % 2 == 0:
            raise ValueError(
                f"coefficients must have shape (2 kmax + 1,), kmax >= 1, got {coeffs.shape}"
            )
        object.__setattr__(self, "coefficients", frozen_copy(coeffs))


def _harmonics(theta: np.ndarray, kmax: int) -> np.ndarray:
    """Design matrix [1, cos 2t, sin 2t, ..., cos 2kmax t, sin 2kmax t], shape (n, 2 kmax + 1)."""
    cols = [np.ones_like(theta)]
    for k in range(1, kmax + 1):
        cols += [np.cos(2 * k * theta), np.sin(2 * k * theta)]
    return np.column_stack(cols)


def _series_max(coeffs: np.ndarray, kmax: int, lo: float, hi: float) -> float:
    """Angle (rad) of the maximum of the series on the open interval (lo, hi)."""
    grid = np.linspace(lo, hi, 9001)
    vals = _harmonics(grid, kmax) @ coeffs
    i = int(np.argmax(vals))
    if i == 0 or i == grid.size - 1:
        raise FitFailedError(
            "harmonic series has no interior maximum in "
            f"({np.degrees(lo):.0f}, {np.degrees(hi):.0f}) deg"
        )
    step = grid[1] - grid[0]
    res = minimize_scalar(
        lambda t: -(_harmonics(np.array([t]), kmax) @ coeffs)[0],
        bounds=(grid[i] - step, grid[i] + step),
        method="bounded",
        options={"xatol": 1e-10},
    )
    return float(res.x)


def harmonic_angle(
    field_map: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r_min: float,
    r_max: float,
    kmax: int = 2,
    *,
    radial_power: float = 0.0,
) -> HarmonicAngle:
    """Far-field angle estimator: least-squares Fourier fit in ``2 theta`` on an annulus.

    Fits ``a0 + sum_{k=1..kmax} [a_k cos 2k theta + b_k sin 2k theta]`` to the values of all map
    points with ``r_min <= r < r_max`` (folded angles, one equation per grid point) and returns
    the maxima of the fitted series on (0, 90) and (90, 180) degrees. An alternative to Gaussian
    fits with no window or initial guess. It measures the maxima of the *truncated* series,
    exact when the field's angular dependence lies in the span of the fit (e.g. the signed
    Eshelby yield-function change ``-(cos 4 theta + s cos 2 theta) / r^2`` with kmax = 2 and
    radial_power = 2), but not for a lobe of another shape: for the positive part of that lobe
    (an activity map) the kmax = 2 maximum sits 1.35 deg (s = 0.3) and 3.35 deg
    (s = sin 65 deg) below the lobe's own, where a Gaussian fit over 0..90 deg of the profile
    sits 0.34 and 1.38 deg above it (96 x 96 grid, annulus 6 cells to 0.45 L).

    Parameters
    ----------
    field_map, x, y, r_min, r_max, radial_power
        As in :func:`angular_profile` (``radial_power = 2`` for an ``r^-2`` far field).
    kmax : int, default 2
        Highest harmonic (>= 1); the Eshelby far field ``cos 4 theta + s cos 2 theta`` needs 2.

    Returns
    -------
    HarmonicAngle

    Raises
    ------
    FitFailedError
        If the fitted series has no interior maximum on (0, 90) or (90, 180) degrees.
    ValueError
        If an argument is out of range or the annulus has too few points for the fit.
    """
    k = int_at_least("kmax", kmax, 1)
    theta, values = _annulus(field_map, x, y, r_min, r_max, radial_power)
    design = _harmonics(theta, k)
    coeffs, _, rank, _ = np.linalg.lstsq(design, values, rcond=None)
    if rank < design.shape[1]:
        raise ValueError(
            f"r_min, r_max: the annulus has too few distinct angles ({theta.size} points) to fit "
            f"kmax={k} harmonics"
        )
    t1 = _series_max(coeffs, k, 0.0, 0.5 * np.pi)
    t2 = _series_max(coeffs, k, 0.5 * np.pi, np.pi)
    return HarmonicAngle(
        theta_deg=float(np.degrees(t1)),
        theta_mirror_deg=float(np.degrees(t2)),
        theta_sym_deg=float(np.degrees(0.5 * (t1 + np.pi - t2))),
        coefficients=coeffs,
    )
