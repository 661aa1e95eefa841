"""The pre-registered size readings of a suite row measured at several sizes, one
``mcepm validate --json`` table per size: the periodic cell's 1/n extrapolation
(``studies/finite_size_theta_sh/plan.md``, :func:`study_report`) and the biaxial sample's
largest-size reading (``studies/biaxial_theta_sh/plan.md``, :func:`biaxial_size_report`). The fits
are :mod:`mcepm.validation.observables.extrapolation`'s; the tables are read by
:mod:`mcepm.validation.suite.tables`.
"""

from __future__ import annotations

import math

from mcepm.validation.observables.extrapolation import (
    Z90,
    fit_constant,
    fit_inverse_n,
    interval_reading,
    verdict,
)
from mcepm.validation.suite.report import read_json
from mcepm.validation.suite.tables import preset_backend, read_suite_rows


def exact_first(paths, *, size_key: str = "n") -> tuple[list[str], list[str]]:
    """Split a study's tables into ``(reading, also_drawn)``: one table per size for the reading --
    the exact model's where a size has one, else its only table -- and the other tables of sizes
    that have an exact one (``biaxial_theta_sh/plan.md``, its second amendment: the exact N = 80
    table replaces the near_field one as the third size, which is still drawn). ValueError naming
    the size when one size has two tables of one backend or two approximate tables."""
    by_size: dict[int, list[tuple[str, str]]] = {}
    for path in paths:
        preset = read_json(path).get("preset", {})
        if size_key not in preset:
            raise ValueError(f"{path}: the table's preset has no size {size_key!r}")
        by_size.setdefault(int(preset[size_key]), []).append((preset_backend(preset), str(path)))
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
    """The pre-registered reading (``studies/finite_size_theta_sh/plan.md``) of the tables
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


def biaxial_size_report(
    paths,
    theory: float,
    row: str = "theta_sh_biaxial_phi65",
    *,
    size_key: str = "biaxial_n",
    z: float = Z90,
) -> dict:
    """The pre-registered reading of the biaxial sizes (``studies/biaxial_theta_sh/plan.md``,
    its plan for two sizes and its amendment of 0815a8b for a third): the verdict of the largest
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
        "readings": [_reading(s, theory) for s in sizes],
        "small_reading": _reading(sizes[-2], theory),
        "verdict": _reading(largest, theory),
        "basis": f"largest size (n = {largest['n']}), 90 % interval",
        "difference": nearest["difference"],
        "difference_se": nearest["difference_se"],
        "difference_resolved": nearest["resolved"],
        "differences_from_largest": differences,
    }


def _reading(size: dict, theory: float) -> str:
    """:func:`interval_reading` of one size's 90 % interval (``size["ci"]``)."""
    low, high = size["ci"]
    return interval_reading(low, high, theory)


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


def main(argv=None, *, study: str, biaxial: bool = False) -> int:
    """``TABLE.json ... [--theory DEG] [--row NAME] [--biaxial] [--json OUT]``: print the
    reading's table and verdict (:func:`studies.shared.runner.study_command`); ``study`` is the
    plan of the study that reads this way, ``biaxial`` makes the biaxial reading the default
    (``studies.biaxial_theta_sh.run``)."""
    from mcepm.theory import theta_sh
    from studies.shared.runner import study_command

    def add_options(parser):
        parser.add_argument("tables", nargs="+", help="mcepm validate --json outputs, one per size")
        parser.add_argument("--row", default="theta_sh_phi65")
        parser.add_argument(
            "--theory",
            type=float,
            default=None,
            help="value to compare with (default: eq:thetaSH at phi = 65)",
        )
        parser.add_argument(
            "--biaxial",
            "--two-sizes",
            dest="biaxial",
            action="store_true",
            help="the size reading of the biaxial study, two or more sizes (row "
            "theta_sh_biaxial_phi65 and size biaxial_n unless --row is given)",
        )

    def is_biaxial(arguments) -> bool:
        return bool(arguments.biaxial or biaxial)

    def run(arguments):
        theory = theta_sh(65.0) if arguments.theory is None else arguments.theory
        if is_biaxial(arguments):
            row = "theta_sh_biaxial_phi65" if arguments.row == "theta_sh_phi65" else arguments.row
            report = biaxial_size_report(arguments.tables, theory, row)
        else:
            report = study_report(arguments.tables, theory, arguments.row)
        return {"study": study, **report}

    def report(result, arguments):
        (_print_biaxial if is_biaxial(arguments) else _print_periodic)(result)

    return study_command(
        argv,
        description="the size reading of a suite row, one mcepm validate --json table per size",
        run=run,
        report=report,
        add_options=add_options,
        provenance_parameters=lambda result, arguments: {
            "study": study,
            "row": result["row"],
            "theory": result["theory"],
            "tables": [str(t) for t in arguments.tables],
        },
    )


def _print_biaxial(report: dict) -> None:
    for size, reading in zip(report["sizes"], report["readings"], strict=True):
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
    print(f"verdict against {report['theory']:.2f}: {report['verdict']} ({report['basis']})")


def _print_periodic(report: dict) -> None:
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
    print(f"verdict against {report['theory']:.2f}: {report['verdict']} ({report['basis']})")


__all__ = [
    "biaxial_size_report",
    "exact_first",
    "main",
    "study_report",
    "two_size_report",
]
