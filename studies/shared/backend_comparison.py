"""The pre-registered reading of a backend comparison (``studies/near_field_backend/plan.md``
and ``continuum_far_field_backend/plan.md``): does a named approximate backend move a suite row?

For each row, ``D = candidate - reference`` of the two tables' estimates and ``se = sqrt(se_ref^2 +
se_cand^2)`` from their 90 % intervals
(:func:`mcepm.validation.observables.extrapolation.standard_error_from_interval`; treating the two
as independent ignores shared seeds: conservative for "indistinguishable", not for "within
tolerance"). A row is
**indistinguishable** when ``D -+ z se`` contains 0 and **within tolerance** when ``|D| + z se`` is
below its limit (:data:`LIMITS`: half the suite's tolerance for the angle rows, 2 % / 10 % of the
reference estimate for the stress rows). The backend is **accepted for physics** at the table's size
when every row is indistinguishable. :data:`BIAXIAL_LIMITS` are the rows of the biaxial comparison
(``studies/biaxial_backend_n48/plan.md``), :func:`pooled_difference` the inverse-variance
pooling of one row's ``D`` over independent comparisons.
"""

from __future__ import annotations

import math

from mcepm.validation.observables.extrapolation import Z90, standard_error_from_interval
from mcepm.validation.suite.report import read_json

#: ``row -> (kind, value)``: ``("absolute", deg)`` or ``("relative", fraction of the reference)``.
LIMITS = {
    "theta_max_phi65": ("absolute", 1.0),
    "theta_sh_phi65": ("absolute", 1.5),
    "sigma_y_p8": ("relative", 0.02),
    "peak_strain_p8": ("relative", 0.10),
}

#: The biaxial sample's rows (``biaxial_backend_n48/plan.md``): theta_sh (half its +-3 deg
#: tolerance) and, reported with the same limit but no criterion, the final band direction.
BIAXIAL_LIMITS = {
    "theta_sh_biaxial_phi65": ("absolute", 1.5),
    "theta_sh_biaxial_phi65_plastic_field": ("absolute", 1.5),
}

#: ``--rows`` of :func:`main` -> (limits, the rows whose indistinguishability is the criterion).
ROW_SETS = {
    "periodic": (LIMITS, tuple(LIMITS)),
    "biaxial": (BIAXIAL_LIMITS, ("theta_sh_biaxial_phi65",)),
}


def _rows(path) -> dict:
    return {row["name"]: row for row in read_json(path).get("rows", [])}


def compare_backends(
    reference_path, candidate_path, *, limits: dict | None = None, z: float = Z90
) -> list[dict]:
    """Per row of ``limits`` (default :data:`LIMITS`): ``{"row", "reference", "candidate", "D",
    "low", "high", "indistinguishable", "limit", "within_tolerance"}``; a row missing from a
    table or without an interval raises ValueError naming the file."""
    limits = LIMITS if limits is None else limits
    tables = {"reference": _rows(reference_path), "candidate": _rows(candidate_path)}
    paths = {"reference": reference_path, "candidate": candidate_path}
    out = []
    for name, (kind, value) in limits.items():
        estimates = {}
        for side, rows in tables.items():
            row = rows.get(name)
            if row is None or None in (row["measured"], row["ci_low"], row["ci_high"]):
                raise ValueError(f"{paths[side]}: row {name!r} has no estimate with an interval")
            estimates[side] = (
                float(row["measured"]),
                standard_error_from_interval(row["ci_low"], row["ci_high"]),
            )
        (reference, se_reference), (candidate, se_candidate) = (
            estimates["reference"],
            estimates["candidate"],
        )
        difference = candidate - reference
        se = math.hypot(se_reference, se_candidate)
        limit = value if kind == "absolute" else value * abs(reference)
        out.append(
            {
                "row": name,
                "reference": reference,
                "candidate": candidate,
                "D": difference,
                "low": difference - z * se,
                "high": difference + z * se,
                "indistinguishable": bool(difference - z * se <= 0.0 <= difference + z * se),
                "limit": limit,
                "within_tolerance": bool(abs(difference) + z * se < limit),
            }
        )
    return out


def accepted(comparison: list[dict], rows: tuple[str, ...] | None = None) -> bool:
    """The criterion: every row of ``rows`` (default: all of ``comparison``) indistinguishable."""
    return all(row["indistinguishable"] for row in comparison if rows is None or row["row"] in rows)


def pooled_difference(comparisons: list[dict], *, z: float = Z90) -> dict:
    """Inverse-variance pooling of one row's ``D`` over independent comparisons (disjoint samples).

    ``comparisons``: rows of :func:`compare_backends` for the same row name (their se is recovered
    as ``(high - low) / (2 z)``). Returns ``{"row", "D", "se", "low", "high",
    "indistinguishable", "n"}`` with ``D = sum(D_i / se_i^2) / sum(1 / se_i^2)`` and
    ``se = sum(1 / se_i^2) ** -0.5``."""
    if not comparisons:
        raise ValueError("comparisons must hold at least one row of compare_backends")
    names = {c["row"] for c in comparisons}
    if len(names) != 1:
        raise ValueError(f"comparisons must all be of one row, got {sorted(names)}")
    weights, weighted = 0.0, 0.0
    for c in comparisons:
        se = (c["high"] - c["low"]) / (2.0 * z)
        if not se > 0.0:
            raise ValueError(f"row {c['row']!r}: a comparison without a positive interval width")
        weights += 1.0 / se**2
        weighted += c["D"] / se**2
    difference, se = weighted / weights, weights**-0.5
    return {
        "row": names.pop(),
        "D": difference,
        "se": se,
        "low": difference - z * se,
        "high": difference + z * se,
        "indistinguishable": bool(difference - z * se <= 0.0 <= difference + z * se),
        "n": len(comparisons),
    }


def main(argv=None, *, study: str, rows: str = "periodic") -> int:
    """``REFERENCE.json CANDIDATE.json [--rows periodic|biaxial] [--json OUT]``: print the
    criterion's table (markdown) and verdict (:func:`studies.shared.runner.study_command`);
    ``study`` is the plan of the study that reads this way, ``rows`` the default of ``--rows``
    (the study's own row set)."""
    from studies.shared.runner import study_command

    def add_options(parser):
        parser.add_argument("reference", help="mcepm validate --json table of the exact model")
        parser.add_argument("candidate", help="the same command's table with the backend")
        parser.add_argument(
            "--rows",
            choices=sorted(ROW_SETS),
            default=rows,
            help=f"which rows are compared (periodic: LIMITS; biaxial: BIAXIAL_LIMITS; "
            f"default {rows})",
        )

    def run(arguments):
        limits, criterion_rows = ROW_SETS[arguments.rows]
        comparison = compare_backends(arguments.reference, arguments.candidate, limits=limits)
        return {
            "study": study,
            "reference": str(arguments.reference),
            "candidate": str(arguments.candidate),
            "rows": arguments.rows,
            "comparison": comparison,
            "criterion_rows": list(criterion_rows),
            "accepted": accepted(comparison, criterion_rows),
        }

    return study_command(
        argv,
        description=__doc__.splitlines()[0],
        run=run,
        report=_report,
        add_options=add_options,
        provenance_parameters=lambda result, arguments: {
            "study": study,
            "rows": arguments.rows,
        },
    )


def _report(result: dict, arguments) -> None:
    print(
        "| row | reference | candidate | D | 90 % interval of D | indistinguishable "
        "| within tolerance (limit) |"
    )
    print("|---|---|---|---|---|---|---|")
    for row in result["comparison"]:
        print(
            f"| {row['row']} | {row['reference']:.3f} | {row['candidate']:.3f} | "
            f"{row['D']:+.3f} | [{row['low']:+.3f}, {row['high']:+.3f}] | "
            f"{'yes' if row['indistinguishable'] else 'no'} | "
            f"{'yes' if row['within_tolerance'] else 'no'} ({row['limit']:.3f}) |"
        )
    print(f"criterion: {', '.join(result['criterion_rows'])} indistinguishable")
    print(
        "accepted for physics at this size"
        if result["accepted"]
        else "not accepted: the backend moves a row (reported as measured)"
    )


__all__ = [
    "BIAXIAL_LIMITS",
    "LIMITS",
    "ROW_SETS",
    "accepted",
    "compare_backends",
    "main",
    "pooled_difference",
]
