"""Macroscopic Mohr-Coulomb failure envelope from residual strengths at several pressures.

The paper (Sec. 4.2) fits ``sigma_r = p sin(phi_r) + c_r cos(phi_r)`` to the residual strengths
``sigma_r`` of samples sheared at confining pressures ``p``. Here it is an ordinary least-squares
line ``sigma_r = a p + b`` through all samples (each sample one point), so

    phi_r = asin(a),   c_r = b / cos(phi_r),   theta_MC = 45 deg + phi_r / 2.

The slope must satisfy ``0 <= a < 1`` for ``phi_r`` to exist (else ``FitFailedError``).
Uncertainties come from a bootstrap over samples stratified by pressure
(:func:`mcepm.validation.observables.bootstrap.bootstrap_ci` with ``groups = pressures``): every
resample has the same number of samples at each pressure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mcepm.validation._checks import finite_array
from mcepm.validation.errors import FitFailedError
from mcepm.validation.observables.bootstrap import BootstrapResult, bootstrap_ci


@dataclass(frozen=True)
class EnvelopeFit:
    """Result of :func:`fit_envelope`: ``phi_r_deg`` (degrees), ``c_r`` (units of the mean
    cohesion), slope ``a = sin(phi_r)`` and intercept ``b = c_r cos(phi_r)``."""

    phi_r_deg: float
    c_r: float
    slope: float
    intercept: float

    def curve(self, pressure) -> np.ndarray:
        """The fitted envelope ``sigma_r = p sin(phi_r) + c_r cos(phi_r)`` at ``pressure`` (any
        shape, units of the mean cohesion; same shape)."""
        return self.slope * np.asarray(pressure, dtype=float) + self.intercept


def fit_envelope(pressures: Sequence[float], sigma_r: Sequence[float]) -> EnvelopeFit:
    """Least-squares Mohr-Coulomb envelope through ``(p, sigma_r)`` points.

    Parameters
    ----------
    pressures, sigma_r : array_like, shape (n,)
        Pressure and residual shear strength of each sample (at least two distinct pressures).

    Raises
    ------
    FitFailedError
        If the slope is outside ``[0, 1)`` (no friction angle).
    """
    p = finite_array("pressures", pressures, 1)
    s = finite_array("sigma_r", sigma_r, 1)
    if s.shape != p.shape:
        raise ValueError(f"sigma_r must have the shape of pressures {p.shape}, got {s.shape}")
    if np.unique(p).size < 2:
        raise ValueError("pressures must hold at least two distinct values")
    slope, intercept = np.polyfit(p, s, 1)
    if not 0.0 <= slope < 1.0:
        raise FitFailedError(f"envelope slope {slope:.4g} outside [0, 1): no friction angle")
    phi_r = math.asin(slope)
    return EnvelopeFit(
        phi_r_deg=math.degrees(phi_r),
        c_r=float(intercept / math.cos(phi_r)),
        slope=float(slope),
        intercept=float(intercept),
    )


@dataclass(frozen=True)
class EnvelopeResult:
    """Envelope fit of all samples with bootstrap intervals of ``phi_r``, ``c_r``, ``theta_MC``."""

    fit: EnvelopeFit
    phi_r: BootstrapResult
    c_r: BootstrapResult
    theta_mc: BootstrapResult


def envelope_with_ci(
    pressures: Sequence[float],
    sigma_r: Sequence[float],
    rng: np.random.Generator,
    *,
    groups: Sequence | None = None,
    n_boot: int = 1000,
    level: float = 0.9,
) -> EnvelopeResult:
    """:func:`fit_envelope` plus stratified bootstrap intervals.

    ``groups`` (default: the pressures themselves) are the bootstrap strata, >= 2 samples each;
    pass the nominal confining pressures when ``pressures`` are measured values that differ
    slightly from run to run.
    """
    from mcepm.theory import theta_mc

    p = finite_array("pressures", pressures, 1)
    s = finite_array("sigma_r", sigma_r, 1)
    fit = fit_envelope(p, s)
    items = list(zip(p.tolist(), s.tolist(), strict=True))
    strata = p.tolist() if groups is None else list(groups)

    def make(stat):
        return bootstrap_ci(
            items,
            stat,
            np.random.default_rng(rng.integers(2**63)),
            n_boot=n_boot,
            level=level,
            groups=strata,
        )

    def phi_of(sample):
        return fit_envelope([a for a, _ in sample], [b for _, b in sample]).phi_r_deg

    def c_of(sample):
        return fit_envelope([a for a, _ in sample], [b for _, b in sample]).c_r

    def mc_of(sample):
        return theta_mc(phi_of(sample))

    return EnvelopeResult(fit=fit, phi_r=make(phi_of), c_r=make(c_of), theta_mc=make(mc_of))


__all__ = ["EnvelopeFit", "EnvelopeResult", "envelope_with_ci", "fit_envelope"]
