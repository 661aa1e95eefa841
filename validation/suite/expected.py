"""The register of known deviations (``validation/expected.toml``) and the suite's exit status.

A row's *verdict* (:attr:`mcepm.validation.suite.report.Row.verdict`) is ``PASS``, ``FAIL`` or
``INCONCLUSIVE`` for a check row and ``REPORTED`` for a row without a criterion. The register lists
the check rows whose verdict is known not to be ``PASS`` for a preset, each with one line of reason
and the study that established it; every other check row is expected to ``PASS``.

:func:`assess` holds the rows of a suite run against the register, strictly (as pytest's strict
xfail): a row *matches* when its verdict is the expected one; an unexpected ``FAIL`` or
``INCONCLUSIVE``, and an unexpected ``PASS`` of a listed row, do not. The exit status of
``mcepm validate`` is :attr:`Assessment.exit_status`: 0 when every row matches, 1 when one does
not, 2 when a run failed (rows are then missing). Registering never changes a tolerance, an
estimate or a row's verdict.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from mcepm.common.input_files import read_toml

VERDICTS = ("PASS", "FAIL", "INCONCLUSIVE", "REPORTED")
#: Verdicts a register entry may name (a PASS needs no entry, a REPORTED row is no check).
KNOWN_VERDICTS = ("FAIL", "INCONCLUSIVE")


@dataclass(frozen=True)
class KnownDeviation:
    """One entry of the register: ``row`` is known to have ``verdict`` for ``presets``."""

    row: str
    verdict: str
    reason: str
    study: str
    presets: tuple[str, ...]

    def __post_init__(self):
        label = f"expected.toml [{self.row}]"
        if self.verdict not in KNOWN_VERDICTS:
            raise ValueError(
                f"{label}: verdict must be one of {KNOWN_VERDICTS}, got {self.verdict!r}"
            )
        for name in ("reason", "study"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"{label}: {name} must be a non-empty string, got {value!r}")
        if "\n" in self.reason:
            raise ValueError(f"{label}: reason must be one line")
        presets = tuple(self.presets)
        if not presets or not all(isinstance(p, str) and p for p in presets):
            raise ValueError(
                f"{label}: presets must be a non-empty list of preset names, got {self.presets!r}"
            )
        object.__setattr__(self, "presets", presets)


@dataclass(frozen=True)
class Register:
    """Known deviations by row name (see the module docstring)."""

    entries: tuple[KnownDeviation, ...]

    def deviation(self, row: str, preset: str) -> KnownDeviation | None:
        """The entry of ``row`` for ``preset``, or None."""
        return next((e for e in self.entries if e.row == row and preset in e.presets), None)

    def expected(self, row, preset: str) -> str:
        """Expected verdict of a :class:`~mcepm.validation.suite.report.Row` for ``preset``."""
        if not row.check:
            return "REPORTED"
        entry = self.deviation(row.name, preset)
        return entry.verdict if entry is not None else "PASS"


def _default_path():
    return resources.files("mcepm.validation").joinpath("expected.toml")


def load_register(path: str | Path | None = None) -> Register:
    """Read the register (default: the packaged ``validation/expected.toml``); a malformed file
    raises ValueError naming the file and the entry."""
    source = _default_path() if path is None else Path(path)
    data = read_toml(source, what="register")
    entries = []
    for row, fields in data.items():
        if not isinstance(fields, dict):
            raise ValueError(f"register: {source}: [{row}] must be a table")
        allowed = {"verdict", "reason", "study", "presets"}
        if set(fields) != allowed:
            raise ValueError(
                f"register: {source}: [{row}] must have exactly the keys "
                f"{sorted(allowed)}, got {sorted(fields)}"
            )
        presets = fields["presets"]
        if not isinstance(presets, list) or not all(isinstance(p, str) for p in presets):
            raise ValueError(
                f"register: {source}: [{row}] presets must be a list of preset "
                f"names, got {presets!r}"
            )
        entries.append(
            KnownDeviation(
                row, fields["verdict"], fields["reason"], fields["study"], tuple(presets)
            )
        )
    return Register(tuple(entries))


@dataclass(frozen=True)
class RowOutcome:
    """A row's verdict against the register: ``matches`` iff ``verdict == expected``;
    ``known`` is the register entry when the row is listed for the preset."""

    name: str
    verdict: str
    expected: str
    known: KnownDeviation | None

    @property
    def matches(self) -> bool:
        return self.verdict == self.expected

    def label(self) -> str:
        """``PASS``, ``FAIL (known: reason)``, ``PASS (unexpected: FAIL registered)``, ..."""
        if self.matches and self.known is not None:
            return f"{self.verdict} (known: {self.known.reason}; {self.known.study})"
        if not self.matches:
            return f"{self.verdict} (unexpected: {self.expected} expected)"
        return self.verdict


@dataclass(frozen=True)
class Assessment:
    """Outcomes of every row of a suite run, and whether runs failed."""

    outcomes: tuple[RowOutcome, ...]
    run_errors: int = 0

    @property
    def unexpected(self) -> tuple[RowOutcome, ...]:
        return tuple(o for o in self.outcomes if not o.matches)

    @property
    def known(self) -> tuple[RowOutcome, ...]:
        return tuple(o for o in self.outcomes if o.matches and o.known is not None)

    @property
    def exit_status(self) -> int:
        """0 every row as registered, 1 an unexpected verdict, 2 a run failed."""
        if self.run_errors:
            return 2
        return 1 if self.unexpected else 0

    def summary(self) -> str:
        """Lines naming every known deviation and every unexpected verdict."""
        lines = [f"known: {o.name}: {o.label()}" for o in self.known]
        lines += [f"UNEXPECTED: {o.name}: {o.label()}" for o in self.unexpected]
        if self.run_errors:
            lines.append(f"ERROR: {self.run_errors} run(s) failed; their rows are missing")
        return "\n".join(lines)


def assess(
    rows: Sequence, preset: str, register: Register | None = None, *, run_errors: int = 0
) -> Assessment:
    """Hold ``rows`` (:class:`~mcepm.validation.suite.report.Row`) of a run of ``preset`` against
    the register (default: :func:`load_register`)."""
    register = load_register() if register is None else register
    outcomes = tuple(
        RowOutcome(
            row.name,
            row.verdict,
            register.expected(row, preset),
            register.deviation(row.name, preset) if row.check else None,
        )
        for row in rows
    )
    return Assessment(outcomes, run_errors)


__all__ = [
    "Assessment",
    "KNOWN_VERDICTS",
    "KnownDeviation",
    "Register",
    "RowOutcome",
    "VERDICTS",
    "assess",
    "load_register",
]
