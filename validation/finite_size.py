"""Finite-size extrapolation of an observable measured at several mesh resolutions ``n``.

The estimator of the pre-registered study ``validation/studies/finite_size_theta_sh.md``:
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


def _checked(sizes, values, errors):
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
    sizes, values, errors = _checked(sizes, values, errors)
    if np.unique(sizes).size < 2:
        raise ValueError(f"sizes: the 1/n fit needs >= 2 distinct sizes, got {sizes.tolist()}")
    design = np.column_stack([np.ones_like(sizes), 1.0 / sizes])
    (theta_inf, slope), covariance, chi2 = _weighted_fit(design, values, errors)
    dof = sizes.size - 2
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
    sizes, values, errors = _checked(sizes, values, errors)
    (theta_inf,), covariance, chi2 = _weighted_fit(np.ones((sizes.size, 1)), values, errors)
    dof = sizes.size - 1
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
    low, high = fit.interval(z)
    if low <= theory <= high:
        return "consistent"
    return "above" if low > theory else "below"


def read_suite_rows(paths, row: str = "theta_sh_phi65", *, size_key: str = "n") -> list[dict]:
    """``[{"n", "estimate", "ci", "se", "per_beta", "path"}]`` of ``row`` in the JSON tables written
    by ``mcepm validate --json`` (one per size), sorted by ``n``, the size being the suite preset's
    ``size_key`` (``"n"``, or ``"biaxial_n"`` for the biaxial rows); a file without the row,
    without an estimate or without an interval raises ValueError naming it."""
    from mcepm.validation.suite.report import read_json

    out = []
    for path in paths:
        document = read_json(path)
        rows = {r["name"]: r for r in document.get("rows", [])}
        if row not in rows:
            raise ValueError(f"{path}: no row {row!r}")
        entry = rows[row]
        if entry["measured"] is None or entry["ci_low"] is None or entry["ci_high"] is None:
            raise ValueError(f"{path}: row {row!r} has no estimate with an interval")
        if size_key not in document.get("preset", {}):
            raise ValueError(f"{path}: the table's preset has no size {size_key!r}")
        out.append(
            {
                "n": int(document["preset"][size_key]),
                "estimate": float(entry["measured"]),
                "ci": (float(entry["ci_low"]), float(entry["ci_high"])),
                "se": standard_error_from_interval(entry["ci_low"], entry["ci_high"]),
                "per_beta": entry["details"].get("per_beta"),
                "path": str(path),
            }
        )
    return sorted(out, key=lambda item: item["n"])


def table_backend(path) -> str:
    """The response backend of a suite table's runs: ``"exact"`` unless its preset overrides
    ``dynamics.response_backend``."""
    from mcepm.validation.suite.report import read_json

    return _preset_backend(read_json(path).get("preset", {}))


def _preset_backend(preset: dict) -> str:
    overrides = dict((name, value) for name, value in preset.get("overrides", []))
    return str(overrides.get("dynamics.response_backend", "exact"))


def exact_first(paths, *, size_key: str = "n") -> tuple[list[str], list[str]]:
    """Split a study's tables into ``(reading, also_drawn)``: one table per size for the reading --
    the exact model's where a size has one, else its only table -- and the other tables of sizes
    that have an exact one (``biaxial_theta_sh.md``, session-10 amendment: the exact N = 80 table
    replaces the near_field one as the third size, which is still drawn). ValueError naming the
    size when one size has two tables of one backend or two approximate tables."""
    from mcepm.validation.suite.report import read_json

    by_size: dict[int, list[tuple[str, str]]] = {}
    for path in paths:
        preset = read_json(path).get("preset", {})
        if size_key not in preset:
            raise ValueError(f"{path}: the table's preset has no size {size_key!r}")
        by_size.setdefault(int(preset[size_key]), []).append((_preset_backend(preset), str(path)))
    reading, drawn = [], []
    for n, tables in sorted(by_size.items()):
        exact = [path for backend, path in tables if backend == "exact"]
        others = [path for backend, path in tables if backend != "exact"]
        if len(exact) > 1 or (not exact and len(others) > 1):
            raise ValueError(f"size {n}: more than one table to read ({[p for _, p in tables]})")
        reading.append(exact[0] if exact else others[0])
        drawn += others if exact else []
    return reading, drawn


def study_report(paths, theory: float, row: str = "theta_sh_phi65") -> dict:
    """The pre-registered reading (``validation/studies/finite_size_theta_sh.md``) of the tables
    ``paths``: per size, both fits, the adequacy of the 1/n fit and the verdict."""
    sizes = read_suite_rows(paths, row)
    n = [s["n"] for s in sizes]
    values = [s["estimate"] for s in sizes]
    errors = [s["se"] for s in sizes]
    inverse = fit_inverse_n(n, values, errors)
    constant = fit_constant(n, values, errors)
    adequate = inverse.p_value >= 0.05
    if adequate:
        reading, basis = verdict(inverse, theory), "1/n extrapolation"
    else:
        largest = sizes[-1]
        low, high = largest["ci"]
        reading = interval_reading(low, high, theory)
        basis = f"largest size (n = {largest['n']}), not extrapolated"
    return {
        "row": row,
        "theory": theory,
        "sizes": sizes,
        "inverse_n": inverse.as_dict(),
        "constant": constant.as_dict(),
        "slope_resolved": inverse.slope_resolved(),
        "adequate": adequate,
        "verdict": reading,
        "basis": basis,
    }


def interval_reading(low: float, high: float, theory: float) -> str:
    """``"consistent"`` if ``[low, high]`` contains ``theory``, else ``"above"`` / ``"below"``."""
    if low <= theory <= high:
        return "consistent"
    return "above" if low > theory else "below"


def biaxial_size_report(
    paths,
    theory: float,
    row: str = "theta_sh_biaxial_phi65",
    *,
    size_key: str = "biaxial_n",
    z: float = Z90,
) -> dict:
    """The pre-registered reading of the biaxial sizes (``validation/studies/biaxial_theta_sh.md``,
    its plan for two sizes and its session-7 amendment for a third): the verdict of the largest
    size's 90 % interval against ``theory`` (:func:`interval_reading`), the same reading at every
    smaller size, and the size difference ``d = theta_largest - theta_next`` (the next-largest
    size) with ``se_d = sqrt(se_next^2 + se_largest^2)``, *resolved* when ``|d| > z se_d``; the
    differences of the largest size from every smaller one are reported alike. No extrapolation
    law is fitted (the plan fixes none): a resolved difference means the verdict is
    size-dependent.

    Keys: ``row, theory, sizes`` (:func:`read_suite_rows`, by size), ``readings`` (one per size),
    ``small_reading`` (the next-largest size's), ``verdict``, ``basis``, ``difference``,
    ``difference_se``, ``difference_resolved``, ``differences_from_largest`` (``[{"n", "difference",
    "difference_se", "resolved"}]`` per smaller size)."""
    return _size_reading(read_suite_rows(paths, row, size_key=size_key), theory, row, z)


def _size_reading(sizes: list[dict], theory: float, row: str, z: float) -> dict:
    """:func:`biaxial_size_report` of rows already read (:func:`read_suite_rows`)."""
    distinct = [s["n"] for s in sizes]
    if len(sizes) < 2 or len(set(distinct)) != len(distinct):
        raise ValueError(
            f"the biaxial size reading needs tables of at least two different sizes, got {distinct}"
        )
    largest = sizes[-1]

    def compared(other):
        difference = largest["estimate"] - other["estimate"]
        difference_se = math.hypot(other["se"], largest["se"])
        return {
            "n": other["n"],
            "difference": difference,
            "difference_se": difference_se,
            "resolved": bool(abs(difference) > z * difference_se),
        }

    differences = [compared(other) for other in sizes[:-1]]
    nearest = differences[-1]
    return {
        "row": row,
        "theory": theory,
        "sizes": sizes,
        "readings": [interval_reading(*s["ci"], theory) for s in sizes],
        "small_reading": interval_reading(*sizes[-2]["ci"], theory),
        "verdict": interval_reading(*largest["ci"], theory),
        "basis": f"largest size (n = {largest['n']}), 90 % interval",
        "difference": nearest["difference"],
        "difference_se": nearest["difference_se"],
        "difference_resolved": nearest["resolved"],
        "differences_from_largest": differences,
    }


def two_size_report(
    paths,
    theory: float,
    row: str = "theta_sh_biaxial_phi65",
    *,
    size_key: str = "biaxial_n",
    z: float = Z90,
) -> dict:
    """:func:`biaxial_size_report` of exactly two sizes (the plan before its amendment): the
    larger size's verdict and ``d = theta_large - theta_small``; ValueError otherwise."""
    sizes = read_suite_rows(paths, row, size_key=size_key)
    if len(sizes) != 2 or sizes[0]["n"] == sizes[1]["n"]:
        raise ValueError(
            f"two_size_report needs tables of exactly two different sizes, got "
            f"{[s['n'] for s in sizes]}"
        )
    return _size_reading(sizes, theory, row, z)


def main(argv=None) -> int:
    """``python -m mcepm.validation.finite_size TABLE.json ... [--theory DEG] [--row NAME]``:
    print the study's table and verdict."""
    import argparse

    from mcepm.theory import theta_sh

    parser = argparse.ArgumentParser(description="finite-size extrapolation of a suite row")
    parser.add_argument("tables", nargs="+", help="mcepm validate --json outputs, one per size")
    parser.add_argument("--row", default="theta_sh_phi65")
    parser.add_argument(
        "--theory",
        type=float,
        default=None,
        help="value to compare with (default: eq:thetaSH at phi = 65)",
    )
    parser.add_argument("--json", default=None, help="also write the report as JSON")
    parser.add_argument(
        "--biaxial",
        "--two-sizes",
        dest="biaxial",
        action="store_true",
        help="the size reading of the biaxial study, two or more sizes (row "
        "theta_sh_biaxial_phi65 and size biaxial_n unless --row is given)",
    )
    arguments = parser.parse_args(argv)
    theory = theta_sh(65.0) if arguments.theory is None else arguments.theory
    if arguments.biaxial:
        row = "theta_sh_biaxial_phi65" if arguments.row == "theta_sh_phi65" else arguments.row
        report = biaxial_size_report(arguments.tables, theory, row)
        for size, reading in zip(report["sizes"], report["readings"]):
            print(
                f"{size['n']:4d}  {size['estimate']:8.3f}  [{size['ci'][0]:.3f}, "
                f"{size['ci'][1]:.3f}]  {size['se']:.3f}  {reading}"
            )
        for other in report["differences_from_largest"]:
            print(
                f"theta({report['sizes'][-1]['n']}) - theta({other['n']}) = "
                f"{other['difference']:.3f} +- {other['difference_se']:.3f} "
                f"(resolved: {other['resolved']})"
            )
        print(f"verdict against {theory:.2f}: {report['verdict']} ({report['basis']})")
        _write_report(report, arguments.json)
        return 0
    report = study_report(arguments.tables, theory, arguments.row)
    print("   n  estimate  90% CI            se")
    for size in report["sizes"]:
        print(
            f"{size['n']:4d}  {size['estimate']:8.3f}  [{size['ci'][0]:.3f}, {size['ci'][1]:.3f}]"
            f"  {size['se']:.3f}"
        )
    for key in ("inverse_n", "constant"):
        fit = report[key]
        print(
            f"{key:9s}: theta_inf = {fit['theta_inf']:.3f} +- {fit['theta_inf_se']:.3f} "
            f"(90% [{fit['theta_inf_ci90'][0]:.3f}, {fit['theta_inf_ci90'][1]:.3f}]), "
            f"slope {fit['slope']:.2f} +- {fit['slope_se']:.2f}, chi2 {fit['chi2']:.2f} / "
            f"{fit['dof']} dof, p = {fit['p_value']:.3f}"
        )
    print(f"slope resolved: {report['slope_resolved']}; 1/n fit adequate: {report['adequate']}")
    print(f"verdict against {theory:.2f}: {report['verdict']} ({report['basis']})")
    _write_report(report, arguments.json)
    return 0


def _write_report(report: dict, path) -> None:
    if not path:
        return
    from mcepm.common import write_json

    write_json(path, report)


__all__ = [
    "Z90",
    "biaxial_size_report",
    "ExtrapolationFit",
    "fit_constant",
    "fit_inverse_n",
    "interval_reading",
    "main",
    "read_suite_rows",
    "standard_error_from_interval",
    "study_report",
    "two_size_report",
    "verdict",
]


if __name__ == "__main__":
    raise SystemExit(main())
