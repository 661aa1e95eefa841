"""Input checks shared by the validation modules.

Every helper raises ``ValueError`` whose message starts with the parameter name and states the
allowed range, so a caller can tell at once which argument was wrong. ``finite_float`` and
``positive_float`` are :mod:`mcepm.theory.arguments`' checks (one definition; importing it loads
neither sympy nor the rest of ``mcepm.theory``, whose package imports lazily).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcepm.theory.arguments import require_finite as finite_float
from mcepm.theory.arguments import require_positive as positive_float


def non_negative_float(name: str, value: float) -> float:
    """Return ``value`` as a float; raise unless it is finite and >= 0."""
    out = finite_float(name, value)
    if out < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return out


def int_at_least(name: str, value: int, minimum: int) -> int:
    """Return ``value`` as an int; raise unless it is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def box_lengths(name: str, box: Sequence[float]) -> tuple[float, float]:
    """Return the periodic box ``(lx, ly)`` as two positive floats."""
    try:
        lx, ly = box
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a pair (lx, ly) of positive lengths, got {box!r}"
        ) from None
    return positive_float(f"{name}[0] (lx)", lx), positive_float(f"{name}[1] (ly)", ly)


def finite_array(name: str, array: object, ndim: int | tuple[int, ...]) -> np.ndarray:
    """Return ``array`` as a float64 ndarray; raise unless it has ``ndim`` dimensions, is
    non-empty and holds only finite values."""
    out = np.asarray(array, dtype=float)
    allowed = (ndim,) if isinstance(ndim, int) else ndim
    if out.ndim not in allowed:
        raise ValueError(f"{name} must have ndim in {allowed}, got shape {out.shape}")
    if out.size == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{name} must contain only finite values")
    return out


def frozen_copy(array: np.ndarray) -> np.ndarray:
    """Return a read-only copy of ``array`` (for arrays held by frozen dataclasses)."""
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out
