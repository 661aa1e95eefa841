"""Rows of the validation table, their pass/fail rules, text table and JSON output.

A row compares one measured observable with the theory and/or the paper:

``name, theory, measured, ci_low, ci_high, paper, tolerance, passed`` (+ ``note``, ``details``)

* ``theory`` -- the value predicted by :mod:`mcepm.theory` (``None`` where the theory predicts
  nothing, e.g. the macroscopic friction angle ``phi_r``).
* ``measured``, ``ci_low``, ``ci_high`` -- estimate and 90% bootstrap interval over realisations
  (``None`` where the estimator failed or too few realisations exist).
* ``paper`` -- the value the paper reports (``None`` where it reports none).
* ``tolerance`` -- the allowed deviation, fixed in code (see :mod:`mcepm.validation.suite`).
* ``check`` -- whether the row is a pass/fail check (its verdict is ``PASS``, ``FAIL`` or
  ``INCONCLUSIVE``; set for every row with ``passed`` not None); rows without a criterion are
  ``REPORTED`` (:attr:`Row.verdict`, and the
  register of known deviations in :mod:`mcepm.validation.suite.expected`).
* ``passed`` -- ``True``/``False`` for a check against the theory; ``None`` when there is no
  pass/fail criterion (rows compared only with the paper, whose model details -- preparation,
  stress drops, time integration -- differ from ours, so agreement is reported, not asserted) or
  when the check is *inconclusive*: the estimator failed, or the 90% interval is wider than the
  tolerance (the sample cannot resolve it; the note says which).
* ``estimator`` -- which of its family's quantities the row reports: ``"primary"`` (the family's
  own row, e.g. ``theta_sh_phi65``) or the secondary estimator or diagnostic beside it
  (``"first_generation"``, ``"far_gauss"``, ``"paper_estimator"``, ``"paper_window"``,
  ``"plastic_field"``, ``"band_flow_rotation"``, ``"permanent_band"``,
  ``"vs_misaligned_theory"``); consumers (the figures) select rows by it, never by name.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

ROW_KEYS = (
    "name",
    "theory",
    "measured",
    "ci_low",
    "ci_high",
    "paper",
    "tolerance",
    "passed",
    "check",
)


@dataclass
class Row:
    """One line of the validation table (see the module docstring)."""

    name: str
    theory: float | None
    measured: float | None
    ci_low: float | None = None
    ci_high: float | None = None
    paper: float | None = None
    tolerance: float | None = None
    passed: bool | None = None
    note: str = ""
    details: dict = field(default_factory=dict)
    check: bool = False
    estimator: str = "primary"

    def __post_init__(self):
        if self.passed is not None:  # a row with a pass/fail answer is a check
            self.check = True

    @property
    def verdict(self) -> str:
        """``PASS``/``FAIL``/``INCONCLUSIVE`` of a check row, ``REPORTED`` of any other row."""
        if not self.check:
            return "REPORTED"
        return {True: "PASS", False: "FAIL", None: "INCONCLUSIVE"}[self.passed]

    def as_dict(self) -> dict:
        return _jsonable(asdict(self))


def _jsonable(value):
    """Plain JSON types: numpy scalars/arrays converted, NaN/inf to None, tuple keys to strings."""
    if isinstance(value, dict):
        return {str(k) if not isinstance(k, str) else k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def rows_frame(records: Sequence[dict], owner: str):
    """A pandas DataFrame of row dicts (``Analysis.to_frame``, ``Report.to_frame``); ImportError
    naming ``owner`` and the optional dependency when pandas is not installed."""
    try:
        import pandas
    except ImportError:
        raise ImportError(
            f"{owner}() needs pandas (pip install pandas); its rows have the same data"
        ) from None
    return pandas.DataFrame(list(records))


def check_within(
    theory: float,
    measured: float | None,
    ci: tuple,
    tolerance: float,
    *,
    bias_low: float = 0.0,
    bias_high: float = 0.0,
) -> tuple[bool | None, str]:
    """Pass/fail of ``measured`` against ``theory``: pass iff
    ``theory + bias_low - tolerance <= measured <= theory + bias_high + tolerance``.

    ``bias_low <= bias_high`` bracket a known estimator bias (systematic); ``tolerance`` is the
    statistical allowance. Inconclusive (``None``) if there is no estimate or its interval is
    missing or has a half-width above ``tolerance``. Returns ``(passed, note)``.
    """
    lo = theory + bias_low - tolerance
    hi = theory + bias_high + tolerance
    band = f"acceptance band [{lo:.3g}, {hi:.3g}]"
    if measured is None:
        return None, f"inconclusive: estimator failed; {band}"
    ci_low, ci_high = ci
    if ci_low is None or ci_high is None:
        return None, f"inconclusive: no bootstrap interval (too few realisations); {band}"
    half = 0.5 * (ci_high - ci_low)
    if half > tolerance:
        verdict = "inside" if lo <= measured <= hi else "outside"
        return None, (
            f"inconclusive: 90% CI half-width {half:.3g} exceeds the tolerance "
            f"{tolerance:g} (estimate {verdict} the {band})"
        )
    return bool(lo <= measured <= hi), band


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    return f"{value:.{digits}g}"


def format_table(rows: Sequence[Row], assessment=None) -> str:
    """Fixed-width text table of the rows (notes below the table, numbered).

    With an :class:`~mcepm.validation.suite.expected.Assessment`, a verdict registered as known is
    marked ``FAIL (known)`` and an unexpected one ``PASS (unexpected)``; the verdict itself is
    unchanged."""
    marks = (
        {}
        if assessment is None
        else {
            o.name: " (known)" if o.matches else " (unexpected)"
            for o in assessment.outcomes
            if o.known is not None or not o.matches
        }
    )
    header = ("name", "theory", "measured", "90% CI", "paper", "tol", "passed")
    lines = []
    body = []
    notes = []
    for row in rows:
        ci = "-" if row.ci_low is None else f"[{_fmt(row.ci_low)}, {_fmt(row.ci_high)}]"
        passed = {"PASS": "PASS", "FAIL": "FAIL", "INCONCLUSIVE": "INCONCLUSIVE", "REPORTED": "-"}[
            row.verdict
        ] + marks.get(row.name, "")
        mark = ""
        if row.note:
            notes.append(row.note)
            mark = f" ({len(notes)})"
        body.append(
            (
                row.name,
                _fmt(row.theory),
                _fmt(row.measured),
                ci,
                _fmt(row.paper),
                _fmt(row.tolerance, 3),
                passed + mark,
            )
        )
    widths = [max(len(str(r[i])) for r in [header] + body) for i in range(len(header))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines.append(fmt.format(*header))
    lines.append("  ".join("-" * w for w in widths))
    lines.extend(fmt.format(*r) for r in body)
    if notes:
        lines.append("")
        lines.extend(f"({i}) {n}" for i, n in enumerate(notes, 1))
    return "\n".join(lines)


def write_table_json(
    path: str | Path,
    rows: Sequence[Row],
    *,
    parameters: dict | None = None,
    seed: int | None = None,
    extra: dict | None = None,
) -> Path:
    """Write the table document ``{"provenance": ..., "rows": [...], ...extra}`` atomically
    (:func:`mcepm.common.write_json`); returns the path."""
    from mcepm.common import provenance, write_json

    document = {"provenance": provenance(parameters, seed), "rows": [r.as_dict() for r in rows]}
    if extra:
        document.update(_jsonable(extra))
    return write_json(path, document)


def read_json(path: str | Path) -> dict:
    """The document written by :func:`write_table_json` (``mcepm validate --json``); ValueError
    naming the file when it cannot be read or is not one."""
    try:
        document = json.loads(Path(path).read_text())
    except (OSError, ValueError) as error:
        raise ValueError(f"{path}: not a readable mcepm validate JSON table ({error})") from None
    if not isinstance(document, dict):
        raise ValueError(f"{path}: not a readable mcepm validate JSON table (not an object)")
    return document


__all__ = ["ROW_KEYS", "Row", "check_within", "format_table", "read_json", "write_table_json"]
