"""The inverse problem the paper ends on: from measured angles to the local friction.

eq:thetaMaxDilt and eq:thetaSHDilt depend on the friction angle ``phi`` and the dilatancy
``d = eps_v*/(2 eps*)`` only through ``s = sin(phi) + d``:

    cos 2theta_max = -s/4,        cos 2theta_sh = -s/2.

So each angle gives ``s`` (``s = -4 cos 2theta_max``, ``s = -2 cos 2theta_sh``), and together they
give a parameter-free consistency test, ``cos 2theta_sh - 2 cos 2theta_max = 0`` for every ``phi``
and ``d``. Separating ``phi`` from ``d`` needs a third number: ``d`` (then
``phi = asin(s - d)``) or ``phi`` (then ``d = s - sin(phi)``).

Symbolic side: :func:`derive_inverse` inverts the closed forms *derived* in
:mod:`mcepm.theory.angles` (not typed in) and :func:`check_inverse` verifies the round trip, the
consistency identity and the error-propagation derivatives (a step of ``mcepm theory derive``).

Numeric side: :func:`infer_friction` (degrees at this boundary). Each angle is a value with a
standard error (or a 90 % interval, read as ``se = width / (2 x 1.645)``); ``s`` from each angle
carries the delta-method error ``se_s = |ds/dtheta| se_theta``
(``ds/dtheta_max = 8 sin 2theta_max``,
``ds/dtheta_sh = 4 sin 2theta_sh``, theta in radians), the two are combined by inverse-variance
weights, and the consistency statistic ``D = cos 2theta_sh - 2 cos 2theta_max = (s_max - s_sh)/2``
has ``se_D = sqrt(se_max^2 + se_sh^2)/2``. Intervals are normal at ``level``; those of ``phi`` and
``d`` map the interval of ``s`` through the (monotone) relations. :func:`monte_carlo_inference`
samples the angles to check the analytic intervals.

Domain: ``s`` in ``[0, 2)`` (``phi`` in ``[0, 90)``, ``d >= 0``, ``s < 2`` for a slip line):
``theta_max`` in ``[45, 60)`` and ``theta_sh`` in ``[45, 90)`` degrees, their standard errors in
:data:`SE_RANGE_DEG`, ``d`` in :data:`DILATANCY_RANGE`; other inputs are refused with the allowed
range in the error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import sympy as sp

from mcepm.theory import angles
from mcepm.theory.memo import derived_once

_s = sp.Symbol("s", real=True)
_cos_max, _cos_sh = sp.symbols("c_max c_sh", real=True)
_theta = sp.Symbol("theta", real=True)

#: Ranges of the angles (degrees) that some ``s`` in ``[0, 2)`` gives.
THETA_MAX_RANGE = (45.0, 60.0)
THETA_SH_RANGE = (45.0, 90.0)
Z90 = 1.6448536269514722
#: The standard errors of a measured angle that :func:`infer_friction` takes (degrees, closed):
#: finer than 1e-9 deg is no measurement, and above 90 deg an error says nothing of an angle in
#: [45, 90). Inside, the inverse-variance weights ``1 / se_s^2`` neither overflow nor underflow
#: (outside they do: ``se = 1e300`` overflowed and ``1e-300`` divided by zero).
SE_RANGE_DEG = (1e-9, 90.0)
#: The dilatancy :func:`infer_friction` takes, ``[0, 2)``: ``s = sin(phi) + d < 2`` for a slip line.
DILATANCY_RANGE = (0.0, 2.0)


@lru_cache(maxsize=None)
def derive_inverse() -> dict[str, sp.Expr]:
    """``s`` from each angle, the consistency statistic and the error-propagation derivatives,
    from the closed forms derived in :mod:`mcepm.theory.angles`."""
    forward_max = angles.derive_theta_max()["cos_2theta"]
    forward_sh = angles.derive_theta_sh()["cos_2theta"]
    (s_from_max,) = sp.solve(sp.Eq(_cos_max, forward_max), _s)
    (s_from_sh,) = sp.solve(sp.Eq(_cos_sh, forward_sh), _s)
    return {
        "s_from_theta_max": s_from_max,
        "s_from_theta_sh": s_from_sh,
        "consistency_cos2sh_minus_2cos2max": sp.simplify(forward_sh - 2 * forward_max),
        "ds_dtheta_max": sp.simplify(
            sp.diff(s_from_max.subs(_cos_max, sp.cos(2 * _theta)), _theta)
        ),
        "ds_dtheta_sh": sp.simplify(sp.diff(s_from_sh.subs(_cos_sh, sp.cos(2 * _theta)), _theta)),
    }


@derived_once
def check_inverse() -> dict[str, bool]:
    """The inversion is exact (round trip), the consistency identity holds for every ``s`` (so for
    every ``phi`` and ``d``), and the derivatives are the ones the numeric twin uses."""
    inverse = derive_inverse()
    forward_max = angles.derive_theta_max()["cos_2theta"]
    forward_sh = angles.derive_theta_sh()["cos_2theta"]
    return {
        "s_from_theta_max_round_trip": sp.simplify(
            inverse["s_from_theta_max"].subs(_cos_max, forward_max) - _s
        )
        == 0,
        "s_from_theta_sh_round_trip": sp.simplify(
            inverse["s_from_theta_sh"].subs(_cos_sh, forward_sh) - _s
        )
        == 0,
        "cos2theta_sh_equals_2cos2theta_max_for_every_phi_and_d": inverse[
            "consistency_cos2sh_minus_2cos2max"
        ]
        == 0,
        "ds_dtheta_max_is_8_sin2theta": sp.simplify(
            inverse["ds_dtheta_max"] - 8 * sp.sin(2 * _theta)
        )
        == 0,
        "ds_dtheta_sh_is_4_sin2theta": sp.simplify(inverse["ds_dtheta_sh"] - 4 * sp.sin(2 * _theta))
        == 0,
    }


# ---------------------------------------------------------------------------------------------
# Numeric twin (degrees at this boundary).


@dataclass(frozen=True)
class Estimate:
    """A value, its standard error and its interval at ``level``."""

    value: float
    se: float
    interval: tuple[float, float]

    def as_dict(self) -> dict:
        return {"value": self.value, "se": self.se, "interval": list(self.interval)}


@dataclass(frozen=True)
class FrictionInference:
    """What the measured angles say (see the module docstring).

    ``s``: the combined estimate of ``sin(phi) + d``; ``s_from_theta_max`` / ``s_from_theta_sh``:
    each angle's own; ``consistency``: ``cos 2theta_sh - 2 cos 2theta_max`` (0 in the theory),
    ``consistent``: whether its interval contains 0; ``phi_deg`` (given ``dilatancy``) or
    ``dilatancy`` (given ``phi``). ``None`` where the inputs do not determine it.
    """

    level: float
    s: Estimate
    s_from_theta_max: Estimate | None = None
    s_from_theta_sh: Estimate | None = None
    consistency: Estimate | None = None
    consistent: bool | None = None
    phi_deg: Estimate | None = None
    dilatancy: Estimate | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    def as_dict(self) -> dict:
        out = {"level": self.level, "consistent": self.consistent, "notes": list(self.notes)}
        for name in (
            "s",
            "s_from_theta_max",
            "s_from_theta_sh",
            "consistency",
            "phi_deg",
            "dilatancy",
        ):
            value = getattr(self, name)
            out[name] = None if value is None else value.as_dict()
        return out


def _z(level: float) -> float:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")
    from scipy.stats import norm

    return float(norm.ppf(0.5 + 0.5 * level))


def _measurement(name, value, se, interval, allowed):
    """``(theta radians, se radians)`` of one angle, or None when not given."""
    if value is None:
        if se is not None or interval is not None:
            raise ValueError(f"{name}_se / {name}_interval given without {name}")
        return None
    value = float(value)
    low, high = allowed
    if not (math.isfinite(value) and low <= value < high):
        raise ValueError(
            f"{name} must lie in [{low:g}, {high:g}) deg (the angles that s = "
            f"sin(phi) + d in [0, 2) gives), got {value!r}"
        )
    if (se is None) == (interval is None):
        raise ValueError(f"give exactly one of {name}_se and {name}_interval")
    se_low, se_high = SE_RANGE_DEG
    if interval is not None:
        lo, hi = (float(v) for v in interval)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"{name}_interval must be (low, high) with low < high, got {interval!r}"
            )
        se = (hi - lo) / (2.0 * Z90)
        if not se_low <= se <= se_high:  # hi - lo may even overflow to inf
            raise ValueError(
                f"{name}_interval must be {2 * Z90 * se_low:.3g} to {2 * Z90 * se_high:.3g} "
                f"degrees wide (a standard error in [{se_low:g}, {se_high:g}] degrees), got "
                f"{interval!r}"
            )
    se = float(se)
    if not (math.isfinite(se) and se_low <= se <= se_high):
        raise ValueError(
            f"{name}_se must lie in [{se_low:g}, {se_high:g}] degrees (finer is no measurement, "
            f"coarser says nothing of the angle), got {se!r}"
        )
    return math.radians(value), math.radians(se)


def _estimate(value: float, se: float, z: float) -> Estimate:
    return Estimate(float(value), float(se), (float(value - z * se), float(value + z * se)))


def infer_friction(
    theta_max=None,
    theta_sh=None,
    *,
    theta_max_se=None,
    theta_sh_se=None,
    theta_max_interval=None,
    theta_sh_interval=None,
    dilatancy=None,
    phi=None,
    level: float = 0.9,
) -> FrictionInference:
    """``s = sin(phi) + d`` (and ``phi`` or ``d``) from measured angles in degrees; see the module
    docstring. At least one angle is needed; ``dilatancy`` and ``phi`` exclude each other."""
    z = _z(level)
    measured_max = _measurement(
        "theta_max", theta_max, theta_max_se, theta_max_interval, THETA_MAX_RANGE
    )
    measured_sh = _measurement("theta_sh", theta_sh, theta_sh_se, theta_sh_interval, THETA_SH_RANGE)
    if measured_max is None and measured_sh is None:
        raise ValueError("give theta_max and/or theta_sh (degrees)")
    if dilatancy is not None and phi is not None:
        raise ValueError(
            "give dilatancy or phi, not both (s = sin(phi) + d fixes one by the other)"
        )
    parts = {}
    if measured_max is not None:
        theta, se = measured_max
        parts["max"] = _estimate(-4.0 * math.cos(2 * theta), abs(8.0 * math.sin(2 * theta)) * se, z)
    if measured_sh is not None:
        theta, se = measured_sh
        parts["sh"] = _estimate(-2.0 * math.cos(2 * theta), abs(4.0 * math.sin(2 * theta)) * se, z)
    weights = {key: 1.0 / part.se**2 for key, part in parts.items()}
    total = sum(weights.values())
    s = sum(weights[key] * parts[key].value for key in parts) / total
    combined = _estimate(s, total**-0.5, z)
    consistency = consistent = None
    notes = []
    if len(parts) == 2:
        value = 0.5 * (parts["max"].value - parts["sh"].value)
        se = 0.5 * math.hypot(parts["max"].se, parts["sh"].se)
        consistency = _estimate(value, se, z)
        consistent = consistency.interval[0] <= 0.0 <= consistency.interval[1]
        if not consistent:
            notes.append(
                f"the angles are inconsistent with the theory at {level:.0%}: "
                f"cos 2theta_sh - 2 cos 2theta_max = {value:.3f} +- {se:.3f}"
            )
    phi_estimate = dilatancy_estimate = None
    if dilatancy is not None:
        d = float(dilatancy)
        low, high = DILATANCY_RANGE
        if not (math.isfinite(d) and low <= d < high):
            raise ValueError(
                f"dilatancy must lie in [{low:g}, {high:g}) (s = sin(phi) + d < 2 for a slip "
                f"line), got {dilatancy!r}"
            )
        phi_estimate = _phi_from_s(combined, d, notes)
    if phi is not None:
        phi_value = float(phi)
        if not (math.isfinite(phi_value) and 0.0 <= phi_value < 90.0):
            raise ValueError(f"phi must lie in [0, 90) deg, got {phi!r}")
        shift = math.sin(math.radians(phi_value))
        d = combined.value - shift
        dilatancy_estimate = Estimate(d, combined.se, tuple(v - shift for v in combined.interval))
        if d < 0.0:
            notes.append(f"d = {d:.3f} < 0: these angles need less than sin(phi) = {shift:.3f}")
    return FrictionInference(
        level,
        combined,
        parts.get("max"),
        parts.get("sh"),
        consistency,
        consistent,
        phi_estimate,
        dilatancy_estimate,
        tuple(notes),
    )


def _phi_from_s(s: Estimate, d: float, notes: list) -> Estimate | None:
    """``phi = asin(s - d)`` with the interval of ``s`` mapped through it (clipped to [0, 90])."""
    x = s.value - d
    low, high = s.interval[0] - d, s.interval[1] - d
    if high < 0.0 or low >= 1.0:
        notes.append(
            f"no friction angle: s - d = {x:.3f} and its whole interval "
            f"[{low:.3f}, {high:.3f}] lie outside [0, 1)"
        )
        return None
    to_phi = lambda v: math.degrees(math.asin(min(max(v, 0.0), 1.0)))  # noqa: E731
    if not 0.0 <= x < 1.0:
        notes.append(
            f"s - d = {x:.3f} is outside [0, 1): phi is at the bound of its range, "
            "its interval is what the interval of s allows"
        )
    value = to_phi(x)
    se = math.degrees(s.se / math.sqrt(1.0 - x * x)) if 0.0 <= x < 1.0 else math.inf
    return Estimate(value, se, (to_phi(low), to_phi(high)))


def monte_carlo_inference(
    theta_max, theta_max_se, theta_sh, theta_sh_se, rng, *, samples: int = 20000, level: float = 0.9
) -> dict:
    """Sample both angles from normals and return the central ``level`` intervals and standard
    deviations of ``s`` (combined as in :func:`infer_friction`) and of the consistency
    statistic: the check of the analytic intervals. ``rng``: a numpy Generator."""
    t_max = np.radians(rng.normal(theta_max, theta_max_se, samples))
    t_sh = np.radians(rng.normal(theta_sh, theta_sh_se, samples))
    s_max, s_sh = -4.0 * np.cos(2 * t_max), -2.0 * np.cos(2 * t_sh)
    w_max = 1.0 / (8.0 * math.sin(2 * math.radians(theta_max)) * math.radians(theta_max_se)) ** 2
    w_sh = 1.0 / (4.0 * math.sin(2 * math.radians(theta_sh)) * math.radians(theta_sh_se)) ** 2
    s = (w_max * s_max + w_sh * s_sh) / (w_max + w_sh)
    consistency = 0.5 * (s_max - s_sh)
    tail = 50.0 * (1.0 - level)
    return {
        name: {
            "std": float(np.std(values)),
            "interval": [
                float(np.percentile(values, tail)),
                float(np.percentile(values, 100.0 - tail)),
            ],
        }
        for name, values in (("s", s), ("consistency", consistency))
    }


__all__ = [
    "DILATANCY_RANGE",
    "Estimate",
    "FrictionInference",
    "SE_RANGE_DEG",
    "THETA_MAX_RANGE",
    "THETA_SH_RANGE",
    "check_inverse",
    "derive_inverse",
    "infer_friction",
    "monte_carlo_inference",
]
