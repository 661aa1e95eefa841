"""Exceptions of the validation analysis layer."""

from __future__ import annotations


class FitFailedError(ValueError):
    """A peak estimator found no acceptable peak in the data it was given.

    Raised instead of returning NaN: by a Gaussian fit that does not converge, has an undefined
    covariance, puts a centre or a width on its bound, or finds an amplitude below the requested
    significance; and by :func:`mcepm.validation.observables.angular.harmonic_angle` when the fitted
    series has no interior maximum. :func:`mcepm.validation.observables.bootstrap.bootstrap_ci`
    counts these per resample (``n_failed_fits``); every other exception propagates. It subclasses
    ``ValueError`` because the data, not the code, are at fault.
    """
