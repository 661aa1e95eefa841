"""Finite-size extrapolation of an observable measured at several mesh resolutions ``n``.

The estimator of the pre-registered study ``studies/finite_size_theta_sh/plan.md``:
``theta(n) = theta_inf + a / n`` fitted by weighted least squares to estimates ``theta_k`` at sizes
``n_k`` with standard errors ``se_k`` (from 90 % bootstrap intervals: ``se = (hi - lo) / (2 z)``,
``z = 1.645``, :func:`standard_error_from_interval`). ``1/n = h/L`` is the mesh spacing in units of
the box, the scale of both the band width (4-8 h) and the spacing of the box-admitted directions
that a band of that width can resolve. Also fitted: the constant model ``theta(n) = theta_inf``
(the weighted mean), so a user sees whether a size dependence is resolved at all.

Everything here is plain numpy: no scipy.optimize, the fits are linear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

#: Two-sided 90 % normal quantile: the bootstrap intervals of the suite are 90 % intervals.
Z90 = 1.6448536269514722


def standard_error_from_interval(low: float, high: float, *, z: float = Z90) -> float:
    """Standard error ``(high - low) / (2 z)`` of a symmetric-normal reading of an interval."""
    if not (math.isfinite(low) and math.isfinite(high)) or high < low:
        raise ValueError(f"interval must be finite with low <= high, got [{low!r}, {high!r}]")
    return (high - low) / (2.0 * z)


@dataclass(frozen=True)
class ExtrapolationFit:
    """A weighted least-squares fit of ``theta(n)``.

    Attributes
    ----------
    model : str
        ``"inverse_n"`` (``theta_inf + a/n``) or ``"constant"`` (``theta_inf``).
    theta_inf, theta_inf_se : float
        Intercept and its standard error (from the weights; *not* rescaled by chi^2).
    slope, slope_se : float
        ``a`` and its standard error (0 and 0 for the constant model).
    chi2 : float
        Weighted sum of squared residuals; ``dof`` its degrees of freedom.
    p_value : float
        ``P(chi2_dof >= chi2)`` (1 when ``dof = 0``).
    """

    model: str
    theta_inf: float
    theta_inf_se: float
    slope: float
    slope_se: float
    chi2: float
    dof: int
    p_value: float

    def interval(self, z: float = Z90) -> tuple[float, float]:
        """``theta_inf -+ z se`` (90 % by default)."""
        return (self.theta_inf - z * self.theta_inf_se, self.theta_inf + z * self.theta_inf_se)

    def curve(self, n) -> np.ndarray:
        """The fitted ``theta(n)`` at sizes ``n`` (any shape)."""
        return self.theta_inf + self.slope / np.asarray(n, dtype=float)

    def slope_resolved(self, z: float = Z90) -> bool:
        """Whether ``|a| > z se_a`` (a size dependence resolved at 90 %)."""
        return self.model == "inverse_n" and abs(self.slope) > z * self.slope_se

    def as_dict(self) -> dict:
        low, high = self.interval()
        return {
            "model": self.model,
            "theta_inf": self.theta_inf,
            "theta_inf_se": self.theta_inf_se,
            "theta_inf_ci90": [low, high],
            "slope": self.slope,
            "slope_se": self.slope_se,
            "chi2": self.chi2,
            "dof": self.dof,
            "p_value": self.p_value,
        }


def _checked(sizes, values, errors) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sizes = np.asarray(sizes, dtype=float)
    values = np.asarray(values, dtype=float)
    errors = np.asarray(errors, dtype=float)
    if sizes.ndim != 1 or sizes.shape != values.shape or sizes.shape != errors.shape:
        raise ValueError(
            f"sizes, values and errors must be 1-D of one length, got shapes "
            f"{sizes.shape}, {values.shape}, {errors.shape}"
        )
    if not (np.all(np.isfinite(sizes)) and np.all(sizes > 0)):
        raise ValueError(f"sizes must be finite and > 0, got {sizes.tolist()}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"values must be finite, got {values.tolist()}")
    if not (np.all(np.isfinite(errors)) and np.all(errors > 0)):
        raise ValueError(f"errors must be finite and > 0, got {errors.tolist()}")
    return sizes, values, errors


def _weighted_fit(design: np.ndarray, values: np.ndarray, errors: np.ndarray):
    weights = 1.0 / errors
    a = design * weights[:, None]
    b = values * weights
    coefficients, *_ = np.linalg.lstsq(a, b, rcond=None)
    covariance = np.linalg.inv(a.T @ a)
    chi2 = float(np.sum((a @ coefficients - b) ** 2))
    return coefficients, covariance, chi2


def fit_inverse_n(
    sizes: Sequence[float], values: Sequence[float], errors: Sequence[float]
) -> ExtrapolationFit:
    """Weighted fit of ``theta(n) = theta_inf + a/n`` (needs >= 2 distinct sizes).

    Parameters
    ----------
    sizes : (k,) mesh resolutions ``n`` (elements across the box side).
    values : (k,) estimates at those sizes.
    errors : (k,) their standard errors (> 0).
    """
    n, theta, se = _checked(sizes, values, errors)
    if np.unique(n).size < 2:
        raise ValueError(f"sizes: the 1/n fit needs >= 2 distinct sizes, got {n.tolist()}")
    design = np.column_stack([np.ones_like(n), 1.0 / n])
    (theta_inf, slope), covariance, chi2 = _weighted_fit(design, theta, se)
    dof = n.size - 2
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else 1.0
    return ExtrapolationFit(
        "inverse_n",
        float(theta_inf),
        float(math.sqrt(covariance[0, 0])),
        float(slope),
        float(math.sqrt(covariance[1, 1])),
        chi2,
        dof,
        p_value,
    )


def fit_constant(
    sizes: Sequence[float], values: Sequence[float], errors: Sequence[float]
) -> ExtrapolationFit:
    """The weighted mean as the constant model ``theta(n) = theta_inf``."""
    n, theta, se = _checked(sizes, values, errors)
    (theta_inf,), covariance, chi2 = _weighted_fit(np.ones((n.size, 1)), theta, se)
    dof = n.size - 1
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else 1.0
    return ExtrapolationFit(
        "constant",
        float(theta_inf),
        float(math.sqrt(covariance[0, 0])),
        0.0,
        0.0,
        chi2,
        dof,
        p_value,
    )


def verdict(fit: ExtrapolationFit, theory: float, *, z: float = Z90) -> str:
    """The pre-registered reading of ``fit`` against ``theory``: ``"consistent"`` if the 90 %
    interval of ``theta_inf`` contains ``theory``, ``"above"`` / ``"below"`` if it lies entirely
    above / below it."""
    return interval_reading(*fit.interval(z), theory)


def interval_reading(low: float, high: float, theory: float) -> str:
    """``"consistent"`` if ``[low, high]`` contains ``theory``, else ``"above"`` / ``"below"``."""
    if low <= theory <= high:
        return "consistent"
    return "above" if low > theory else "below"


__all__ = [
    "Z90",
    "ExtrapolationFit",
    "fit_constant",
    "fit_inverse_n",
    "interval_reading",
    "standard_error_from_interval",
    "verdict",
]
