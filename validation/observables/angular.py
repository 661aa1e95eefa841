"""Angular reduction of centred correlation maps: S(theta), C(theta) and harmonic angle fits.

Frames
------
Angles are measured counter-clockwise from a reference direction, ``frame_deg`` degrees from the
box x axis (default 0: the box frame). For a run whose loading axes are rotated by ``beta`` from
the box (``mcepm.sim`` loading angle ``beta_deg``: the extension axis points at ``beta`` from x),
``frame_deg = beta_deg`` gives angles in the *loading frame*, measured from the extension axis --
the frame of the theory (``theta_max``, ``theta_sh``) and of the paper's figures.

Correlation maps are centro-symmetric on average (``S(r) = S(-r)``), so ``theta`` is folded modulo
180 degrees.

Functions
---------
* :func:`annulus_points` -- the (folded angle, weighted value) pairs of the map points of an
  annulus; the common first step, exposed so that points of several maps in different frames can
  be pooled (loading-angle averages).
* :func:`angular_profile` / :func:`binned_profile` -- binned annulus mean.
* :func:`harmonic_angle` / :func:`harmonic_fit` -- least-squares Fourier series in ``2 theta``
  and the angles of its maxima.
* :func:`symmetrised_profile` -- the mirror average ``(P(theta) + P(180 - theta)) / 2``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from mcepm.validation._checks import (
    finite_array,
    finite_float,
    frozen_copy,
    int_at_least,
    positive_float,
)
from mcepm.validation.errors import FitFailedError


def annulus_points(
    field_map: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r_min: float,
    r_max: float,
    radial_power: float = 0.0,
    *,
    frame_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Folded angles and weighted values of the map points with ``r_min <= r < r_max``.

    Parameters
    ----------
    field_map : array_like, shape (ny, nx)
        Centred map, ``field_map[iy, ix]`` at lag ``(x[ix], y[iy])``.
    x, y : array_like, shapes (nx,), (ny,)
        Centred lag axes (uniform, increasing, ``x[nx // 2] = 0``), as from
        :func:`mcepm.validation.observables.correlation.lag_axes`.
    r_min, r_max : float
        Annulus radii, ``0 < r_min < r_max <= min(lx, ly) / 2``.
    radial_power : float, default 0
        Each value is multiplied by ``(r / r_max) ** radial_power``.
    frame_deg : float, default 0
        Reference direction of the angles, degrees from the box x axis.

    Returns
    -------
    theta : numpy.ndarray, shape (n_points,)
        Folded angle in radians, ``[0, pi)``, measured from ``frame_deg``.
    values : numpy.ndarray, shape (n_points,)
        Weighted map values.
    """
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
    frame = np.radians(finite_float("frame_deg", frame_deg))
    gx, gy = np.meshgrid(xs, ys)
    r = np.hypot(gx, gy)
    sel = (r >= rmin) & (r < rmax)
    theta = np.mod(np.arctan2(gy[sel], gx[sel]) - frame, np.pi)
    theta = np.where(theta >= np.pi, 0.0, theta)  # np.mod(-tiny, pi) rounds to pi
    return theta, values[sel] * (r[sel] / rmax) ** power


def binned_profile(
    theta: np.ndarray, values: np.ndarray, n_bins: int
) -> tuple[np.ndarray, np.ndarray]:
    """Bin folded angles (rad, ``[0, pi)``) into ``n_bins`` centred bins and average the values.

    Bin ``k`` holds ``theta`` in ``[k w - w/2, k w + w/2)`` modulo 180 deg, ``w = 180 / n_bins``
    (``n_bins`` a positive multiple of 4). Returns ``(theta_deg (n_bins,), profile (n_bins,))``;
    ``ValueError`` if a bin is empty.
    """
    n = int_at_least("n_bins", n_bins, 4)
    if n % 4:
        raise ValueError(f"n_bins must be a positive multiple of 4, got {n_bins!r}")
    t = finite_array("theta", theta, 1)
    v = finite_array("values", values, 1)
    if v.shape != t.shape:
        raise ValueError(f"values must have the shape of theta {t.shape}, got {v.shape}")
    width = np.pi / n
    k = np.floor(np.mod(t + 0.5 * width, np.pi) / width).astype(np.int64) % n
    counts = np.bincount(k, minlength=n)
    if np.any(counts == 0):
        raise ValueError(
            f"n_bins={n}: {int(np.sum(counts == 0))} angular bins hold no grid point of the "
            "annulus; widen the annulus or use fewer bins"
        )
    profile = np.bincount(k, weights=v, minlength=n) / counts
    return np.arange(n) * (180.0 / n), profile


def angular_profile(
    field_map: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r_min: float,
    r_max: float,
    n_bins: int,
    *,
    radial_power: float = 0.0,
    frame_deg: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Angular profile of a centred map on the annulus ``r_min <= r < r_max``.

    Parameters
    ----------
    field_map : array_like, shape (ny, nx)
        Centred map, ``field_map[iy, ix]`` at lag ``(x[ix], y[iy])`` (e.g. ``CorrelationMap``).
    x : array_like, shape (nx,)
        Centred lag axis (uniform, increasing, ``x[nx // 2] = 0``), as from
        :func:`mcepm.validation.observables.correlation.lag_axes`.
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
    frame_deg : float, default 0
        Reference direction of the angles, degrees from the box x axis (the loading angle
        ``beta_deg`` gives the loading frame).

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
    on their labels and bin 0 straddles 0/180 deg. With ``n_bins`` a multiple of 4 and
    ``frame_deg = 0`` the lattice axes (0, 90 deg) and diagonals (45, 135 deg) -- the only lattice
    directions at a rational number of degrees -- fall on bin centres, so no grid point sits on a
    bin edge and rotating the map by 90 degrees rolls the profile by exactly ``n_bins / 2`` bins.

    Raises
    ------
    ValueError
        If an argument is out of range or the annulus leaves a bin empty.
    """
    n = int_at_least("n_bins", n_bins, 4)
    if n % 4:
        raise ValueError(f"n_bins must be a positive multiple of 4, got {n_bins!r}")
    theta, values = annulus_points(field_map, x, y, r_min, r_max, radial_power, frame_deg=frame_deg)
    try:
        return binned_profile(theta, values, n)
    except ValueError as exc:
        raise ValueError(f"{exc} [{r_min}, {r_max})") from None


def symmetrised_profile(theta_deg: np.ndarray, profile: np.ndarray) -> np.ndarray:
    """Mirror average ``(P(theta) + P(180 - theta)) / 2`` of a profile on centred bins.

    The loading is symmetric under the reflection ``y -> -y`` of its own frame, so the ensemble
    average of ``S(theta)`` in the loading frame is mirror symmetric; a finite sample in a periodic
    box (where one band family may win) is not. ``theta_deg`` must be the bin centres
    ``k * 180 / n`` of :func:`binned_profile` (then ``180 - theta`` is again a bin centre).
    """
    t = finite_array("theta_deg", theta_deg, 1)
    p = finite_array("profile", profile, 1)
    n = t.size
    if p.shape != t.shape or not np.allclose(t, np.arange(n) * 180.0 / n):
        raise ValueError("theta_deg must be the bin centres k * 180 / n of the profile")
    mirror = (-np.arange(n)) % n
    return 0.5 * (p + p[mirror])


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

    def curve(self, theta_deg) -> np.ndarray:
        """The fitted series at ``theta_deg`` (any shape, degrees; same shape), for drawing."""
        theta = np.radians(np.asarray(theta_deg, dtype=float))
        kmax = (self.coefficients.size - 1) // 2
        return (_harmonics(theta.reshape(-1), kmax) @ self.coefficients).reshape(theta.shape)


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


def harmonic_fit(theta: np.ndarray, values: np.ndarray, kmax: int = 2) -> HarmonicAngle:
    """Least-squares Fourier series in ``2 theta`` through points and the angles of its maxima.

    Parameters
    ----------
    theta : array_like, shape (n,)
        Angles in radians (any real values; the series has period pi).
    values : array_like, shape (n,)
        Values at those angles (e.g. from :func:`annulus_points`, possibly pooled over maps).
    kmax : int, default 2
        Highest harmonic (>= 1).

    Returns
    -------
    HarmonicAngle

    Raises
    ------
    FitFailedError
        If the fitted series has no interior maximum on (0, 90) or (90, 180) degrees.
    ValueError
        If the points hold too few distinct angles for ``2 kmax + 1`` coefficients.
    """
    k = int_at_least("kmax", kmax, 1)
    t = finite_array("theta", theta, 1)
    v = finite_array("values", values, 1)
    if v.shape != t.shape:
        raise ValueError(f"values must have the shape of theta {t.shape}, got {v.shape}")
    design = _harmonics(t, k)
    coeffs, _, rank, _ = np.linalg.lstsq(design, v, rcond=None)
    if rank < design.shape[1]:
        raise ValueError(
            f"r_min, r_max: the annulus has too few distinct angles ({t.size} points) to fit "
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


def harmonic_angle(
    field_map: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    r_min: float,
    r_max: float,
    kmax: int = 2,
    *,
    radial_power: float = 0.0,
    frame_deg: float = 0.0,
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
    sits 0.34 and 1.38 deg above it (96 x 96 grid, annulus 6 cells to 0.45 L). See
    :func:`mcepm.validation.observables.bias.lobe_bias` for the bias on a given grid and
    annulus.

    Parameters
    ----------
    field_map, x, y, r_min, r_max, radial_power, frame_deg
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
    theta, values = annulus_points(field_map, x, y, r_min, r_max, radial_power, frame_deg=frame_deg)
    return harmonic_fit(theta, values, k)


__all__ = [
    "HarmonicAngle",
    "angular_profile",
    "annulus_points",
    "binned_profile",
    "harmonic_angle",
    "harmonic_fit",
    "symmetrised_profile",
]
