"""Rows of the acceptance tables that ``mcepm validate --json`` writes, read back: one row's
estimate and 90 % interval per table (one table per size of a size study), and the response
backend a table's runs used. Angles in degrees.
"""

from __future__ import annotations

from mcepm.validation.observables.extrapolation import standard_error_from_interval
from mcepm.validation.suite.report import read_json


def read_suite_rows(paths, row: str = "theta_sh_phi65", *, size_key: str = "n") -> list[dict]:
    """``[{"n", "estimate", "ci", "se", "per_beta", "path"}]`` of ``row`` in the JSON tables written
    by ``mcepm validate --json`` (one per size), sorted by ``n``, the size being the suite preset's
    ``size_key`` (``"n"``, or ``"biaxial_n"`` for the biaxial rows); a file without the row,
    without an estimate or without an interval raises ValueError naming it."""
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
    return preset_backend(read_json(path).get("preset", {}))


def preset_backend(preset: dict) -> str:
    """The response backend named by a suite table's ``preset`` block (``"exact"`` unless its
    ``overrides`` set ``dynamics.response_backend``)."""
    overrides = dict((name, value) for name, value in preset.get("overrides", []))
    return str(overrides.get("dynamics.response_backend", "exact"))


__all__ = ["preset_backend", "read_suite_rows", "table_backend"]
