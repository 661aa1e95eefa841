"""Gaussian peak fits of angular profiles S(theta) and C(theta).

* :func:`fit_two_peaks` -- the paper's S(theta) analysis (Sec. 4.1): two Gaussians plus a constant
  background on 45..135 degrees, one peak on each side of 90 degrees (the symmetric pair
  ``theta_sh`` and ``180 - theta_sh``), combined into ``theta_sh = (theta_1 + 180 - theta_2) / 2``.
* :func:`fit_single_peak` -- the paper's C(theta) analysis (Sec. 4.3): one Gaussian plus a constant
  background on a window (default 0..90 degrees), giving ``theta_max``.

Conventions: profiles are functions of the folded angle ``theta`` (degrees, from the x axis,
counter-clockwise) with period 180 degrees, so every Gaussian is wrapped,
``g(theta) = sum_n exp(-(theta - mu - 180 n)^2 / (2 w^2))``. Inputs and results are in degrees;
the fit runs in radians. Standard errors come from the least-squares covariance: from the given
``sigma`` (``absolute_sigma``) when the noise is known, otherwise scaled by the residual variance.
Neighbouring bins of a real correlation profile are correlated, so for measured data prefer a
bootstrap over realisations (:mod:`mcepm.validation.observables.bootstrap`) to these errors.

A fit that does not converge, has an undefined covariance, puts a centre or width on its bound
(no interior peak; a Gaussian width at half the bin spacing, i.e. an unresolved spike, or at a
quarter of the window, i.e. no localised peak), or finds an amplitude below ``min_amplitude_z``
standard errors raises
:class:`~mcepm.validation.errors.FitFailedError`: no NaN is ever returned.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit

from mcepm.validation._checks import finite_array, finite_float, non_negative_float
from mcepm.validation.errors import FitFailedError

_IMAGES = np.arange(-2, 3)  # periodic images; enough for widths up to 45 degrees


@dataclass(frozen=True)
class GaussianPeak:
    """One fitted (wrapped) Gaussian peak.

    Parameters
    ----------
    center_deg : float
        Peak centre in [0, 180) degrees.
    center_err_deg : float
        Standard error of the centre (>= 0), degrees.
    width_deg : float
        Gaussian standard deviation (> 0), degrees.
    amplitude : float
        Peak height above the background (>= 0), in the units of the profile.
    amplitude_err : float
        Standard error of the amplitude (>= 0).
    """

    center_deg: float
    center_err_deg: float
    width_deg: float
    amplitude: float
    amplitude_err: float

    def __post_init__(self) -> None:
        center = finite_float("center_deg", self.center_deg)
        if not 0.0 <= center < 180.0:
            raise ValueError(f"center_deg must lie in [0, 180), got {center}")
        for name in ("center_err_deg", "amplitude", "amplitude_err"):
            if finite_float(name, getattr(self, name)) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if finite_float("width_deg", self.width_deg) <= 0.0:
            raise ValueError(f"width_deg must be > 0, got {self.width_deg}")

    def curve(self, theta_deg) -> np.ndarray:
        """The fitted peak (no background) at ``theta_deg`` (any shape, degrees): the model the
        fit used, wrapped over the periodic images ``theta + 180 n``; same shape."""
        theta = np.radians(np.asarray(theta_deg, dtype=float))
        flat = _wrapped_gaussian(
            theta.reshape(-1), math.radians(self.center_deg), math.radians(self.width_deg)
        )
        return self.amplitude * flat.reshape(theta.shape)


@dataclass(frozen=True)
class SinglePeakFit:
    """Result of :func:`fit_single_peak`: ``peak.center_deg`` is ``theta_max``.

    Parameters
    ----------
    peak : GaussianPeak
    background : float
        Constant background, in the units of the profile.
    window_deg : tuple of float
        Fitted window ``(lo, hi)`` in degrees.
    """

    peak: GaussianPeak
    background: float
    window_deg: tuple[float, float]

    def __post_init__(self) -> None:
        finite_float("background", self.background)
        object.__setattr__(self, "window_deg", _window_bounds(self.window_deg, need_90=False))

    def curve(self, theta_deg) -> np.ndarray:
        """The fitted profile ``background + peak`` at ``theta_deg`` (degrees), for drawing."""
        return self.background + self.peak.curve(theta_deg)


@dataclass(frozen=True)
class TwoPeakFit:
    """Result of :func:`fit_two_peaks`.

    Parameters
    ----------
    lower : GaussianPeak
        Peak with centre ``theta_1`` in (lo, 90) degrees.
    upper : GaussianPeak
        Peak with centre ``theta_2`` in (90, hi) degrees.
    background : float
        Constant background, in the units of the profile.
    theta_sh_deg : float
        Combined estimate ``(theta_1 + 180 - theta_2) / 2`` (mirror pair about 90 degrees).
    theta_sh_err_deg : float
        Its standard error (>= 0), including the covariance of the two centres.
    window_deg : tuple of float
        Fitted window ``(lo, hi)`` in degrees.
    """

    lower: GaussianPeak
    upper: GaussianPeak
    background: float
    theta_sh_deg: float
    theta_sh_err_deg: float
    window_deg: tuple[float, float]

    def __post_init__(self) -> None:
        finite_float("background", self.background)
        window = _window_bounds(self.window_deg, need_90=True)
        object.__setattr__(self, "window_deg", window)
        if not window[0] <= self.lower.center_deg < 90.0 < self.upper.center_deg <= window[1]:
            raise ValueError(
                "lower.center_deg must lie in [lo, 90) and upper.center_deg in (90, hi]"
            )
        if not 0.0 < finite_float("theta_sh_deg", self.theta_sh_deg) < 90.0:
            raise ValueError(f"theta_sh_deg must lie in (0, 90), got {self.theta_sh_deg}")
        if finite_float("theta_sh_err_deg", self.theta_sh_err_deg) < 0.0:
            raise ValueError(f"theta_sh_err_deg must be >= 0, got {self.theta_sh_err_deg}")

    def curve(self, theta_deg) -> np.ndarray:
        """The fitted profile ``background + lower + upper`` at ``theta_deg`` (degrees)."""
        return self.background + self.lower.curve(theta_deg) + self.upper.curve(theta_deg)


def _window_bounds(window_deg: Sequence[float], need_90: bool) -> tuple[float, float]:
    """Validated window (lo, hi) in degrees; ``need_90``: a mirror-pair window around 90."""
    try:
        lo, hi = window_deg
    except (TypeError, ValueError):
        raise ValueError(
            f"window_deg must be a pair (lo, hi) in degrees, got {window_deg!r}"
        ) from None
    lo = finite_float("window_deg[0]", lo)
    hi = finite_float("window_deg[1]", hi)
    if not lo < hi <= lo + 180.0:
        raise ValueError(f"window_deg must satisfy lo < hi <= lo + 180, got ({lo}, {hi})")
    if need_90 and not 0.0 <= lo < 90.0 < hi <= 180.0:
        raise ValueError(
            f"window_deg must satisfy 0 <= lo < 90 < hi <= 180 for a mirror pair, got ({lo}, {hi})"
        )
    return lo, hi


def _wrapped_gaussian(t: np.ndarray, mu: float, width: float) -> np.ndarray:
    """Sum of Gaussians exp(-(t - mu - n pi)^2 / (2 width^2)) over images n, shape of t."""
    d = t[:, None] - mu - np.pi * _IMAGES[None, :]
    return np.exp(-0.5 * (d / width) ** 2).sum(axis=1)


def _model(t: np.ndarray, background: float, *peaks: float) -> np.ndarray:
    """background + sum of wrapped Gaussians; ``peaks`` = (amplitude, centre, width) triples."""
    out = np.full_like(t, background)
    for a, mu, width in zip(peaks[0::3], peaks[1::3], peaks[2::3], strict=True):
        out = out + a * _wrapped_gaussian(t, mu, width)
    return out


def _prepare(
    theta_deg: np.ndarray,
    values: np.ndarray,
    sigma: np.ndarray | float | None,
    window: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Window the data: angles in rad mapped into [lo, lo + pi), sorted; values; sigma or None."""
    theta = finite_array("theta_deg", theta_deg, 1)
    vals = finite_array("values", values, 1)
    if vals.shape != theta.shape:
        raise ValueError(f"values must have the shape of theta_deg {theta.shape}, got {vals.shape}")
    sig = None
    if sigma is not None:
        sig = np.asarray(sigma, dtype=float)
        if sig.ndim == 0:
            sig = np.full(theta.shape, float(sig))
        if sig.shape != theta.shape:
            raise ValueError(f"sigma must be a scalar or of shape {theta.shape}, got {sig.shape}")
        if not np.all(np.isfinite(sig) & (sig > 0.0)):
            raise ValueError("sigma must be finite and > 0")
    lo, hi = window
    t = lo + np.mod(theta - lo, 180.0)
    keep = t <= hi
    order = np.argsort(t[keep])
    t = np.radians(t[keep][order])
    vals = vals[keep][order]
    sig = None if sig is None else sig[keep][order]
    return t, vals, sig


def _guess(
    t: np.ndarray, y: np.ndarray, base: float, lo: float, hi: float, wmin: float, wmax: float
) -> tuple[float, float, float]:
    """Initial (amplitude, centre, width) of the highest local maximum of the 3-point-smoothed
    data inside [lo, hi]; width from its contiguous half-maximum extent within [lo, hi]."""
    smooth = np.convolve(np.pad(y, 1, mode="edge"), np.ones(3) / 3.0, mode="valid")
    inside = np.flatnonzero((t >= lo) & (t <= hi))
    if inside.size < 3:
        raise ValueError(
            f"theta_deg: fewer than 3 points between {np.degrees(lo):.1f} and "
            f"{np.degrees(hi):.1f} deg"
        )
    # the highest interior local maximum (a peak of the other range can spill over the edge)
    mid = inside[1:-1]
    local = mid[(smooth[mid] >= smooth[mid - 1]) & (smooth[mid] >= smooth[mid + 1])]
    pool = local if local.size else inside
    i = pool[np.argmax(smooth[pool])]
    amp = max(smooth[i] - base, 1e-3)
    above = smooth >= base + 0.5 * amp
    j, k = i, i
    while j > inside[0] and above[j - 1]:
        j -= 1
    while k < inside[-1] and above[k + 1]:
        k += 1
    width = np.clip((t[k] - t[j] + 2.0 * wmin) / 2.355, 1.01 * wmin, 0.99 * wmax)
    margin = 1e-3 * (hi - lo)
    return amp, float(np.clip(t[i], lo + margin, hi - margin)), float(width)


def _fit(
    t: np.ndarray,
    vals: np.ndarray,
    sig: np.ndarray | None,
    window: tuple[float, float],
    centre_ranges: Sequence[tuple[float, float]],
    min_amplitude_z: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Fit background + one Gaussian per centre range (rad) to the windowed data; return
    (params, cov) in data units, params = [background, (amplitude, centre, width) per peak]."""
    n_par = 1 + 3 * len(centre_ranges)
    if t.size < n_par + 2:
        raise ValueError(f"theta_deg: the window holds {t.size} points, need >= {n_par + 2}")
    offset = float(np.median(vals))
    scale = float(np.ptp(vals))
    if scale == 0.0:
        raise FitFailedError("fit failed: the profile is flat in the window")
    y = (vals - offset) / scale
    spacing = float(np.median(np.diff(t)))
    wmin, wmax = 0.5 * spacing, 0.25 * np.radians(window[1] - window[0])
    base = float(np.percentile(y, 10))
    p0, lower, upper = [base], [-np.inf], [np.inf]
    for lo, hi in centre_ranges:
        amp, mu, width = _guess(t, y, base, lo, hi, wmin, wmax)
        p0 += [amp, mu, width]
        lower += [0.0, lo, wmin]
        upper += [np.inf, hi, wmax]
    with warnings.catch_warnings():
        warnings.simplefilter("error", OptimizeWarning)
        try:
            popt, pcov = curve_fit(
                _model,
                t,
                y,
                p0=p0,
                sigma=None if sig is None else sig / scale,
                absolute_sigma=sig is not None,
                bounds=(lower, upper),
                method="trf",
                maxfev=20000,
            )
        except (RuntimeError, OptimizeWarning) as exc:
            raise FitFailedError(f"fit failed: {exc}") from None
    if not np.all(np.isfinite(pcov)) or np.any(np.diag(pcov) < 0.0):
        raise FitFailedError("fit failed: undefined parameter covariance")
    err = np.sqrt(np.diag(pcov))
    for m, (lo, hi) in enumerate(centre_ranges):
        a, mu, width = popt[1 + 3 * m : 4 + 3 * m]
        tol = 1e-6 * (hi - lo)
        if mu - lo < tol or hi - mu < tol:
            raise FitFailedError(
                f"fit failed: peak centre at the window edge {np.degrees(mu):.2f} deg "
                "(no interior peak)"
            )
        if width - wmin < 1e-6 * wmin or wmax - width < 1e-6 * wmax:
            raise FitFailedError(
                f"fit failed: peak width {np.degrees(width):.2f} deg at its bound "
                f"[{np.degrees(wmin):.2f}, {np.degrees(wmax):.2f}] deg"
            )
        if a < min_amplitude_z * err[1 + 3 * m]:
            raise FitFailedError(
                f"fit failed: peak amplitude {a:.3g} below {min_amplitude_z} standard errors "
                f"({err[1 + 3 * m]:.3g}); no significant peak"
            )
    units = np.ones(n_par)
    units[0] = units[1::3] = scale
    params = popt * units
    params[0] += offset
    return params, pcov * np.outer(units, units)


def _peak(params: np.ndarray, cov: np.ndarray, m: int) -> GaussianPeak:
    """Peak ``m`` of the parameter vector from :func:`_fit`."""
    i = 1 + 3 * m
    center = float(np.mod(np.degrees(params[i + 1]), 180.0))
    return GaussianPeak(
        center_deg=0.0 if center >= 180.0 else center,  # np.mod(-tiny, 180) rounds to 180
        center_err_deg=float(np.degrees(np.sqrt(cov[i + 1, i + 1]))),
        width_deg=float(np.degrees(params[i + 2])),
        amplitude=float(params[i]),
        amplitude_err=float(np.sqrt(cov[i, i])),
    )


def fit_single_peak(
    theta_deg: np.ndarray,
    values: np.ndarray,
    *,
    window_deg: Sequence[float] = (0.0, 90.0),
    sigma: np.ndarray | float | None = None,
    min_amplitude_z: float = 3.0,
) -> SinglePeakFit:
    """Fit one wrapped Gaussian plus a constant background to a profile window.

    Parameters
    ----------
    theta_deg : array_like, shape (n,)
        Angles of the profile points in degrees (any real values; folded modulo 180 into
        ``[lo, lo + 180)``).
    values : array_like, shape (n,)
        Profile values, e.g. C(theta).
    window_deg : pair of float, default (0, 90)
        Fitted window ``(lo, hi)``, ``lo < hi <= lo + 180``; the centre is bounded to it.
    sigma : array_like of shape (n,) or float, optional
        Known noise standard deviation of ``values``; errors then use ``absolute_sigma``.
    min_amplitude_z : float, default 3
        Smallest accepted amplitude in units of its standard error (>= 0).

    Returns
    -------
    SinglePeakFit
        ``peak.center_deg`` (folded into [0, 180)) is ``theta_max``.

    Raises
    ------
    FitFailedError
        If the data show no acceptable peak in the window (see module docstring).
    """
    window = _window_bounds(window_deg, need_90=False)
    z = non_negative_float("min_amplitude_z", min_amplitude_z)
    t, vals, sig = _prepare(theta_deg, values, sigma, window)
    params, cov = _fit(t, vals, sig, window, [tuple(np.radians(window))], z)
    return SinglePeakFit(peak=_peak(params, cov, 0), background=float(params[0]), window_deg=window)


def fit_two_peaks(
    theta_deg: np.ndarray,
    values: np.ndarray,
    *,
    window_deg: Sequence[float] = (45.0, 135.0),
    sigma: np.ndarray | float | None = None,
    min_amplitude_z: float = 3.0,
) -> TwoPeakFit:
    """Fit two wrapped Gaussians plus a constant background: the mirror pair of S(theta).

    Parameters
    ----------
    theta_deg : array_like, shape (n,)
        Angles of the profile points in degrees (folded modulo 180 into ``[lo, lo + 180)``).
    values : array_like, shape (n,)
        Profile values, e.g. S(theta).
    window_deg : pair of float, default (45, 135)
        Fitted window ``(lo, hi)`` with ``0 <= lo < 90 < hi <= 180``. The lower peak's centre is
        bounded to ``[lo, 90]``, the upper one's to ``[90, hi]``.
    sigma : array_like of shape (n,) or float, optional
        Known noise standard deviation of ``values``; errors then use ``absolute_sigma``.
    min_amplitude_z : float, default 3
        Smallest accepted amplitude of each peak in units of its standard error (>= 0).

    Returns
    -------
    TwoPeakFit
        With ``theta_sh_deg = (theta_1 + 180 - theta_2) / 2`` and its standard error
        ``sqrt(var_1 + var_2 - 2 cov_12) / 2``.

    Raises
    ------
    FitFailedError
        If either side of 90 degrees shows no acceptable peak (see module docstring).
    """
    window = _window_bounds(window_deg, need_90=True)
    z = non_negative_float("min_amplitude_z", min_amplitude_z)
    t, vals, sig = _prepare(theta_deg, values, sigma, window)
    lo, hi = np.radians(window)
    params, cov = _fit(t, vals, sig, window, [(lo, 0.5 * np.pi), (0.5 * np.pi, hi)], z)
    mu1, mu2 = params[2], params[5]
    var = cov[2, 2] + cov[5, 5] - 2.0 * cov[2, 5]
    return TwoPeakFit(
        lower=_peak(params, cov, 0),
        upper=_peak(params, cov, 1),
        background=float(params[0]),
        theta_sh_deg=float(np.degrees(0.5 * (mu1 + np.pi - mu2))),
        theta_sh_err_deg=float(np.degrees(0.5 * np.sqrt(max(var, 0.0)))),
        window_deg=window,
    )
