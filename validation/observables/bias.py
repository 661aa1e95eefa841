"""Known biases of the angle estimators on an ideal Eshelby lobe, for a given grid and annulus.

The theory's ``theta_max`` is the maximum of the far-field yield-function change of one
transformation, ``delta f_y ~ f(theta) / r^2`` with ``f = -(cos 4 theta + s cos 2 theta)``,
``s = sin(phi) + d`` (``d`` the dilatancy ratio ``eps_v / (2 eps*)``). A measured correlation map
is not exactly this field; two ideal shapes bracket what an activity correlation can look like:

* the **signed** lobe ``f / r^2`` (activity responding linearly to ``delta f_y``, suppressed where
  it is negative -- what a connected correlation of a linear response would show), and
* its **positive part** ``max(f, 0) / r^2`` (activity triggered only where ``delta f_y > 0``).

:func:`lobe_bias` applies an estimator to both shapes on the analysis grid and annulus and returns
``estimate - theta_max`` for each. For the harmonic ``kmax = 2`` fit with ``radial_power = 2`` the
signed lobe lies in the span of the fit (bias 0 to the optimiser's precision) and the positive part
is biased low (-3.3 deg at phi = 65 deg); a Gaussian fit of the profile is biased high on the
positive part (+1.4 deg at phi = 65 deg) and often fails on the wide signed lobe. The validation
suite uses the bracket ``[min, max]`` of the harmonic estimator's two biases as the systematic part
of the ``theta_max`` acceptance band.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mcepm.validation._checks import finite_float
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.angular import (
    angular_profile,
    harmonic_angle,
    symmetrised_profile,
)
from mcepm.validation.observables.correlation import lag_axes
from mcepm.validation.observables.peak_fit import fit_single_peak


def lobe_theta_max_deg(s: float) -> float:
    """Angle of the maximum of ``-(cos 4t + s cos 2t)`` on (0, 90): ``cos 2t = -s / 4``."""
    value = finite_float("s", s)
    if abs(value) > 4.0:
        raise ValueError(f"s must lie in [-4, 4], got {s!r}")
    return math.degrees(0.5 * math.acos(-value / 4.0))


def eshelby_lobe_map(
    shape: Sequence[int], box: Sequence[float], s: float, *, positive_part: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centred map ``f(theta) / r^2`` (or its positive part), zero at the origin.

    Returns ``(values (ny, nx), x (nx,), y (ny,))`` on the lag axes of
    :func:`mcepm.validation.observables.correlation.lag_axes`.
    """
    x, y = lag_axes(shape, box)
    gx, gy = np.meshgrid(x, y)
    r2 = gx**2 + gy**2
    t = np.arctan2(gy, gx)
    f = -np.cos(4 * t) - finite_float("s", s) * np.cos(2 * t)
    if positive_part:
        f = np.maximum(f, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.where(r2 > 0, f / np.where(r2 > 0, r2, 1.0), 0.0)
    return values, x, y


@dataclass(frozen=True)
class LobeBias:
    """``estimate - theta_max`` (degrees) of one estimator on the two ideal lobes; ``None`` where
    the estimator fails on that shape. ``low``/``high`` bracket the available values."""

    theta_max_deg: float
    signed: float | None
    positive: float | None

    @property
    def low(self) -> float:
        vals = [v for v in (self.signed, self.positive) if v is not None]
        return min(vals) if vals else 0.0

    @property
    def high(self) -> float:
        vals = [v for v in (self.signed, self.positive) if v is not None]
        return max(vals) if vals else 0.0


def lobe_bias(
    shape: Sequence[int],
    box: Sequence[float],
    s: float,
    r_min: float,
    r_max: float,
    *,
    estimator: str = "harmonic",
    kmax: int = 2,
    radial_power: float = 2.0,
    n_bins: int = 36,
) -> LobeBias:
    """Bias of an angle estimator on the ideal signed and positive-part Eshelby lobes.

    Parameters
    ----------
    shape, box
        Grid shape ``(ny, nx)`` and box ``(lx, ly)`` of the analysed correlation maps.
    s : float
        ``sin(phi) + d``.
    r_min, r_max : float
        Annulus of the estimator.
    estimator : {"harmonic", "gaussian"}
        ``"harmonic"``: :func:`~mcepm.validation.observables.angular.harmonic_angle`
        (``theta_sym_deg``).
        ``"gaussian"``: :func:`~mcepm.validation.observables.peak_fit.fit_single_peak` on (0, 90)
        deg of the symmetrised profile (``n_bins`` bins).
    kmax, radial_power, n_bins
        Estimator settings.
    """
    if estimator not in ("harmonic", "gaussian"):
        raise ValueError(f"estimator must be 'harmonic' or 'gaussian', got {estimator!r}")
    target = lobe_theta_max_deg(s)
    out = {}
    for name, positive in (("signed", False), ("positive", True)):
        values, x, y = eshelby_lobe_map(shape, box, s, positive_part=positive)
        try:
            if estimator == "harmonic":
                est = harmonic_angle(
                    values, x, y, r_min, r_max, kmax, radial_power=radial_power
                ).theta_sym_deg
            else:
                theta, prof = angular_profile(
                    values, x, y, r_min, r_max, n_bins, radial_power=radial_power
                )
                prof = symmetrised_profile(theta, prof)
                est = fit_single_peak(theta, prof, window_deg=(0.0, 90.0)).peak.center_deg
            out[name] = float(est - target)
        except FitFailedError:
            out[name] = None
    return LobeBias(theta_max_deg=target, signed=out["signed"], positive=out["positive"])


__all__ = ["LobeBias", "eshelby_lobe_map", "lobe_bias", "lobe_theta_max_deg"]
