"""Input checks shared by the numeric API: clear errors naming the parameter and its allowed
range."""

from __future__ import annotations

import math

import numpy as np


def require_finite(name: str, value) -> float:
    """Return ``value`` as float, or raise ValueError naming ``name`` if it is not a finite real."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return number


def require_positive(name: str, value) -> float:
    """Return ``value`` as float, or raise ValueError unless it is finite and > 0."""
    number = require_finite(name, value)
    if number <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return number


def phi_radians(phi_deg, name: str = "phi_deg", *, include_90: bool = False) -> float:
    """Friction angle in degrees, ``0 <= phi < 90`` (``<= 90`` with ``include_90``), in radians."""
    value = require_finite(name, phi_deg)
    inside = 0.0 <= value <= 90.0 if include_90 else 0.0 <= value < 90.0
    if not inside:
        bracket = "]" if include_90 else ")"
        raise ValueError(f"{name} must lie in [0, 90{bracket} degrees, got {phi_deg!r}")
    return math.radians(value)


def as_float_array(name: str, value) -> np.ndarray:
    """``value`` as a float ndarray, or ValueError naming ``name`` if it is not numeric/finite."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numeric, got {value!r}") from None
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite")
    return array
