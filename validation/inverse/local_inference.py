"""Local parameters (phi, d) from macroscopic measurements (``mcepm infer``; docs/inverse.md).

The theory gives ``s = sin(phi) + d`` from the angles theta_max, theta_sh
(:func:`mcepm.theory.infer_friction`), but not phi and d apart. The model's own calibration
(:mod:`mcepm.validation.inverse.calibration`: the residual friction angle ``phi_r(phi, d)`` of the
periodic cell on a grid of local ``(phi, d)``) adds the third measurement: a measured ``phi_r``
picks the point of the curve ``sin(phi) + d = s`` where the calibrated ``phi_r`` equals it. With
``phi_r`` alone, a known ``d`` (or ``phi``) takes the place of the angles.

``phi_r(phi, d)`` between grid points: piecewise linear in phi at each d, linear in d between
them (no extrapolation: a solution outside the calibrated box is reported as such, never
invented). Intervals by Monte Carlo: the measured ``phi_r`` and ``s`` drawn from normals of their
standard errors, each grid value of the table from a normal of its own bootstrap interval
(se = half-width / 1.645), the solution found per draw; percentile intervals, with the fraction of
draws that had no solution in the box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mcepm.theory.arguments import phi_radians, require_finite
from mcepm.validation.inverse.calibration import CalibrationTable

_Z90 = 1.6448536269514722
_SCAN = 601  # phi samples of the scan for sign changes along the curve
#: Largest standard errors :func:`infer_local` takes: of ``phi_r`` (degrees; a friction angle lies
#: in [0, 90)) and of ``s`` (in [0, 2); the theory's ``s`` from angles with standard errors up to
#: 90 deg has one below 13). Beyond, the draws say nothing, and at ~1e154 their products overflow.
PHI_R_SE_MAX = 90.0
S_SE_MAX = 100.0


def standard_error(ci) -> float | None:
    """The standard error of a normal 90 % interval ``(low, high)``: half-width / 1.645; None
    without an interval."""
    low, high = ci
    return None if low is None or high is None else (high - low) / (2.0 * _Z90)


@dataclass(frozen=True)
class PhiRMap:
    """``phi_r`` (degrees) on the grid ``phis (n_phi,)`` x ``dilatancies (n_d,)``:
    ``values (n_d, n_phi)``, ``se (n_d, n_phi)``."""

    phis: np.ndarray
    dilatancies: np.ndarray
    values: np.ndarray
    se: np.ndarray

    @classmethod
    def from_table(cls, table: CalibrationTable) -> "PhiRMap":
        """The grid of ``table``; ValueError if it is not a complete grid with phi_r everywhere."""
        phis = np.unique([p.phi_deg for p in table.points])
        dilatancies = np.unique([p.dilatancy for p in table.points])
        values = np.full((dilatancies.size, phis.size), np.nan)
        se = np.full_like(values, np.nan)
        for p in table.points:
            i, j = np.searchsorted(dilatancies, p.dilatancy), np.searchsorted(phis, p.phi_deg)
            if p.phi_r_deg is None:
                raise ValueError(
                    f"calibration point phi = {p.phi_deg:g}, d = {p.dilatancy:g} has no phi_r"
                )
            values[i, j] = p.phi_r_deg
            se[i, j] = standard_error(p.phi_r_ci) or 0.0
        if np.isnan(values).any():
            raise ValueError("the calibration table is not a complete (phi, d) grid")
        if phis.size < 2:
            raise ValueError("the calibration table needs at least two friction angles")
        return cls(phis, dilatancies, values, se)

    def __call__(self, phi_deg, dilatancy, values=None):
        """``phi_r`` at ``(phi_deg, dilatancy)`` (arrays broadcast; ``values``: another draw of
        the grid values, shape ``(n_d, n_phi)``); NaN outside the calibrated box."""
        values = self.values if values is None else values
        phi_deg, dilatancy = np.broadcast_arrays(
            np.atleast_1d(np.asarray(phi_deg, float)), np.atleast_1d(np.asarray(dilatancy, float))
        )
        shape = phi_deg.shape
        phi_deg, dilatancy = phi_deg.ravel(), dilatancy.ravel()
        rows = np.array(
            [np.interp(phi_deg, self.phis, row, left=np.nan, right=np.nan) for row in values]
        )  # (n_d, N)
        inside = (dilatancy >= self.dilatancies[0] - 1e-12) & (
            dilatancy <= self.dilatancies[-1] + 1e-12
        )
        if self.dilatancies.size == 1:
            out = rows[0]
        else:
            k = np.clip(
                np.searchsorted(self.dilatancies, dilatancy) - 1, 0, self.dilatancies.size - 2
            )
            d0, d1 = self.dilatancies[k], self.dilatancies[k + 1]
            weight = (dilatancy - d0) / (d1 - d0)
            columns = np.arange(dilatancy.size)
            out = (1.0 - weight) * rows[k, columns] + weight * rows[k + 1, columns]
        return np.where(inside, out, np.nan).reshape(shape)


def _roots(function, lo: float, hi: float) -> list[float]:
    """Sign changes of ``function`` on a scan of ``[lo, hi]`` refined by linear interpolation."""
    x = np.linspace(lo, hi, _SCAN)
    y = function(x)
    roots = []
    for a, b, ya, yb in zip(x[:-1], x[1:], y[:-1], y[1:], strict=True):
        if np.isnan(ya) or np.isnan(yb):
            continue
        if ya == 0.0:
            roots.append(float(a))
        elif ya * yb < 0.0:
            roots.append(float(a - ya * (b - a) / (yb - ya)))
    return roots


def solve(
    phi_r_map: PhiRMap,
    phi_r_deg: float,
    *,
    s: float | None = None,
    dilatancy: float | None = None,
    phi_deg: float | None = None,
    values=None,
) -> list:
    """The ``(phi_deg, dilatancy)`` pairs in the calibrated box where the map gives ``phi_r_deg``,
    on the curve ``sin(phi) + d = s``, or at the given ``dilatancy``, or at the given ``phi_deg``
    (exactly one of the three)."""
    given = [v is not None for v in (s, dilatancy, phi_deg)]
    if sum(given) != 1:
        raise ValueError("give exactly one of s (from the angles), dilatancy or phi_deg")
    lo, hi = float(phi_r_map.phis[0]), float(phi_r_map.phis[-1])
    if s is not None:

        def along(phi):
            return phi_r_map(phi, s - np.sin(np.radians(phi)), values) - phi_r_deg

        return [(p, s - math.sin(math.radians(p))) for p in _roots(along, lo, hi)]
    if dilatancy is not None:
        return [
            (p, dilatancy)
            for p in _roots(lambda phi: phi_r_map(phi, dilatancy, values) - phi_r_deg, lo, hi)
        ]
    d_lo, d_hi = float(phi_r_map.dilatancies[0]), float(phi_r_map.dilatancies[-1])
    return [
        (phi_deg, d)
        for d in _roots(lambda d: phi_r_map(phi_deg, d, values) - phi_r_deg, d_lo, d_hi)
    ]


@dataclass(frozen=True)
class LocalInference:
    """The inferred local parameters: central ``phi_deg`` and ``dilatancy`` (None without a
    solution in the calibrated box), their 90 % Monte Carlo intervals, the fraction of draws
    with no solution, how many solutions the central inputs have, and notes (inconsistencies)."""

    phi_deg: float | None
    dilatancy: float | None
    phi_ci: tuple
    dilatancy_ci: tuple
    no_solution_fraction: float
    n_solutions: int
    s: float | None
    notes: tuple = field(default_factory=tuple)

    def as_dict(self) -> dict:
        return {
            "phi_deg": self.phi_deg,
            "dilatancy": self.dilatancy,
            "phi_ci90": list(self.phi_ci),
            "dilatancy_ci90": list(self.dilatancy_ci),
            "no_solution_fraction": self.no_solution_fraction,
            "n_solutions": self.n_solutions,
            "s": self.s,
            "notes": list(self.notes),
        }


def infer_local(
    phi_r_deg: float,
    phi_r_se: float,
    table: CalibrationTable,
    rng: np.random.Generator,
    *,
    s: float | None = None,
    s_se: float = 0.0,
    dilatancy: float | None = None,
    phi_deg: float | None = None,
    n_draws: int = 2000,
) -> LocalInference:
    """``(phi, d)`` from a measured ``phi_r_deg +- phi_r_se`` and one of: ``s +- s_se`` (from the
    angles), a known ``dilatancy``, or a known ``phi_deg`` (see the module docstring). ``rng``:
    the Monte Carlo's generator."""
    for name, value, high in (("phi_r_se", phi_r_se, PHI_R_SE_MAX), ("s_se", s_se, S_SE_MAX)):
        if not (math.isfinite(value) and 0 <= value <= high):
            raise ValueError(f"{name} must lie in [0, {high:g}], got {value!r}")
    phi_radians(phi_r_deg, "phi_r_deg")  # a friction angle: [0, 90) degrees
    if phi_deg is not None:
        phi_radians(phi_deg, "phi_deg")
    if dilatancy is not None:
        require_finite("dilatancy", dilatancy)
    if s is not None:
        require_finite("s", s)
    phi_r_map = PhiRMap.from_table(table)
    notes = []
    central = solve(phi_r_map, phi_r_deg, s=s, dilatancy=dilatancy, phi_deg=phi_deg)
    lo_r, hi_r = float(np.nanmin(phi_r_map.values)), float(np.nanmax(phi_r_map.values))
    if not central:
        notes.append(
            f"no (phi, d) in the calibrated box (phi {phi_r_map.phis[0]:g}-"
            f"{phi_r_map.phis[-1]:g} deg, d {phi_r_map.dilatancies[0]:g}-"
            f"{phi_r_map.dilatancies[-1]:g}) gives phi_r = {phi_r_deg:g}"
            + (f" with s = {s:.4g}" if s is not None else "")
            + f" (calibrated phi_r {lo_r:.3g}-{hi_r:.3g} deg): the inputs are "
            "inconsistent with this calibration or outside it"
        )
    elif len(central) > 1:
        notes.append(
            f"{len(central)} solutions in the calibrated box; the one with the "
            "smallest phi is reported"
        )
    draws = []
    failed = 0
    for _ in range(int(n_draws)):
        values = rng.normal(phi_r_map.values, phi_r_map.se)
        target = rng.normal(phi_r_deg, phi_r_se) if phi_r_se > 0 else phi_r_deg
        s_draw = None if s is None else (rng.normal(s, s_se) if s_se > 0 else s)
        found = solve(
            phi_r_map, target, s=s_draw, dilatancy=dilatancy, phi_deg=phi_deg, values=values
        )
        if found:
            draws.append(found[0])
        else:
            failed += 1
    phi_ci = dilatancy_ci = (None, None)
    if draws:
        array = np.array(draws)
        phi_ci = tuple(float(v) for v in np.percentile(array[:, 0], [5.0, 95.0]))
        dilatancy_ci = tuple(float(v) for v in np.percentile(array[:, 1], [5.0, 95.0]))
    best = central[0] if central else (None, None)
    return LocalInference(
        best[0],
        best[1],
        phi_ci,
        dilatancy_ci,
        failed / max(int(n_draws), 1),
        len(central),
        s,
        tuple(notes),
    )


__all__ = ["LocalInference", "PhiRMap", "infer_local", "solve", "standard_error"]
