"""The acceptance suite: simulate (cached), analyse, and hold the observables against the theory.

``run_suite("quick")`` (CLI: ``mcepm validate --preset quick``) plans the runs of a preset
(:mod:`mcepm.validation.suite.plan`), runs the missing ones and reduces every run
(:mod:`mcepm.validation.suite.execution`), and builds the table of
:class:`mcepm.validation.suite.report.Row` (:mod:`mcepm.validation.suite.rows_angles`,
:mod:`mcepm.validation.suite.rows_material`) with the tolerances of
:mod:`mcepm.validation.suite.tolerances`. Both presets use the same code; they differ only in sizes.

Rows whose verdict is known not to be PASS are listed in ``validation/expected.toml``
(:mod:`mcepm.validation.suite.expected`); :meth:`SuiteResult.assessment` holds the rows against that
register and gives the exit status of ``mcepm validate``.

A check passes iff the estimate lies in ``[theory + bias_low - tol, theory + bias_high + tol]``;
it is *inconclusive* (``passed = None``) when the 90% bootstrap interval is wider than ``+- tol``
or the estimator failed. Its public names are exported by the
package :mod:`mcepm.validation.suite`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from mcepm.sim.presets import get_preset
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.suite.execution import execute
from mcepm.validation.suite.expected import Assessment, Register, assess
from mcepm.validation.suite.plan import (
    BIAXIAL_CASES,
    FAMILIES,
    POSTPEAK_CASES,
    PREPEAK_CASES,
    PRESETS,
    ROUNDTRIP_CASES,
    Case,
    RunSpec,
    SuitePreset,
    family_rng,
    plan_runs,
    selected_families,
)
from mcepm.validation.suite.report import Row
from mcepm.validation.suite.rows_angles import theta_max_rows, theta_sh_rows
from mcepm.validation.suite.rows_biaxial import (
    envelope_biaxial_rows,
    theta_max_biaxial_rows,
    theta_sh_biaxial_rows,
)
from mcepm.validation.suite.rows_consistency import CONSISTENCY_CASES, angle_consistency_rows
from mcepm.validation.suite.rows_inverse import inverse_roundtrip_rows
from mcepm.validation.suite.rows_material import envelope_rows, far_field_rows, stress_strain_rows
from mcepm.validation.suite.tolerances import (
    FAR_FIELD_TOLERANCE,
    PAPER,
    PERSISTENCE_THRESHOLD,
    THETA_MAX_TOLERANCE_DEG,
    THETA_SH_TOLERANCE_DEG,
)


@dataclass
class SuiteResult:
    """Rows of a suite run plus what produced them."""

    rows: list
    preset: SuitePreset
    runtime_s: float
    n_runs: int
    errors: list

    def assessment(self, register: Register | None = None) -> Assessment:
        """The rows against the register of known deviations (default: the packaged one)."""
        return assess(self.rows, self.preset.name, register, run_errors=len(self.errors))


def run_suite(
    preset: str | SuitePreset = "quick",
    workdir: str | Path | None = None,
    *,
    workers: int = 2,
    only: Sequence[str] | None = None,
    settings: AnalysisSettings = AnalysisSettings(),
    log: Callable[[str], None] | None = None,
    ledger: str | Path | None = None,
) -> SuiteResult:
    """Plan, run (cached), analyse and tabulate; see the module docstring.

    ``workdir``: folder of the run files (default: the shared run cache,
    :func:`mcepm.common.cache.run_cache_dir`). ``ledger``: a folder of reduced runs
    (:mod:`mcepm.validation.suite.ledger`): planned runs found there are not run again, the others'
    entries are added, and every row is made from the entries (only the families of
    :data:`~mcepm.validation.suite.ledger.LEDGER_FAMILIES`)."""
    from mcepm.common.cache import run_cache_dir

    start = time.monotonic()
    workdir = run_cache_dir(workdir)
    if isinstance(preset, str):
        get_preset(preset, "suite")  # one message for an unknown name (mcepm.sim.presets)
        preset = PRESETS[preset]
    families = selected_families(only, preset)
    specs = plan_runs(preset, families)
    log = log or (lambda message: print(message, file=sys.stderr, flush=True))
    log(
        f"mcepm validate: preset {preset.name}, {len(specs)} runs (n = {preset.n}; biaxial "
        f"n = {preset.biaxial_n}), "
        f"work folder {workdir}, {workers} worker(s)"
    )
    if ledger is None:
        groups, errors = execute(specs, workdir, workers=workers, settings=settings, log=log)
    else:
        groups, errors = _ledgered(specs, families, workdir, ledger, workers, settings, log)
    rows: list[Row] = []
    if "far_field" in families:
        rows += far_field_rows(preset, family_rng(preset, "far_field"))
    for case in PREPEAK_CASES:
        family = f"theta_max_{case.key}"
        if family in families:
            runs = groups.get(f"prepeak:{case.key}", [])
            rows += theta_max_rows(case, runs, preset, settings, family_rng(preset, family))
    for case in POSTPEAK_CASES:
        family = f"theta_sh_{case.key}"
        if family in families:
            runs = groups.get(f"postpeak:{case.key}", [])
            rows += theta_sh_rows(case, runs, preset, settings, family_rng(preset, family))
    for case in POSTPEAK_CASES:
        family = f"angle_consistency_{case.key}"
        if case.key in CONSISTENCY_CASES and family in families:
            runs = groups.get(f"postpeak:{case.key}", [])
            rows += angle_consistency_rows(case, runs, preset, settings, family_rng(preset, family))
    if "inverse_roundtrip" in families:
        for case in ROUNDTRIP_CASES:
            rows += inverse_roundtrip_rows(
                case,
                groups.get(f"roundtrip:{case.key}", []),
                groups.get(f"roundtrip_envelope:{case.key}", []),
                preset,
                settings,
                family_rng(preset, "inverse_roundtrip"),
            )
    if "stress_strain" in families:
        rows += stress_strain_rows(
            groups.get("postpeak:phi65", []), family_rng(preset, "stress_strain"), preset.pressure
        )
    rows += _biaxial_rows(families, groups, preset, settings)
    if "envelope" in families:
        env = list(groups.get("postpeak:phi65", []))
        for pressure in preset.envelope_pressures:
            env += groups.get(f"envelope:p{pressure:g}", [])
        rows += envelope_rows(env, family_rng(preset, "envelope"), preset.n_boot)
    return SuiteResult(
        rows=rows,
        preset=preset,
        runtime_s=time.monotonic() - start,
        n_runs=len(specs),
        errors=errors,
    )


def _ledgered(specs, families, workdir, folder, workers, settings, log):
    """``execute`` through a :class:`~mcepm.validation.suite.ledger.RunLedger`: runs the specs
    without an entry (each entry added as its run is reduced), and returns every group as entries
    -- read back from the ledger, so that fresh and stored runs give the same numbers -- in the
    order of ``specs``."""
    from mcepm.sweep.runner import run_file_name
    from mcepm.validation.suite.ledger import LEDGER_FAMILIES, RunLedger

    unsupported = sorted(set(families) - LEDGER_FAMILIES)
    if unsupported:
        raise ValueError(
            f"ledger: the row families {unsupported} need the runs' maps, which a ledger does "
            f"not keep; with a ledger select from {sorted(LEDGER_FAMILIES)}"
        )
    book = RunLedger(folder, settings)
    kept = [book.get(spec.parameters) for spec in specs]
    if any(entry is None for entry in kept):  # entries will be written: the folder must take them
        from mcepm.common import check_folder

        check_folder(book.folder, name="ledger")
    missing = [spec for spec, entry in zip(specs, kept, strict=True) if entry is None]
    book.check_runs([spec.parameters for spec in missing])  # what the rows need: before any run
    log(f"ledger {book.folder}: {len(specs) - len(missing)} of {len(specs)} runs found")
    # each run's entry is written on its worker as soon as the run is reduced, so that a study cut
    # off mid-way (its machine lost) keeps every run it finished
    fresh, errors = execute(
        missing, workdir, workers=workers, settings=settings, log=log, ledger=book.folder
    )
    made = {
        analysis.label: book.get_file(analysis.label)
        for analyses in fresh.values()
        for analysis in analyses
    }
    groups: dict[str, list] = {}
    for spec, entry in zip(specs, kept, strict=True):
        entry = entry if entry is not None else made.get(run_file_name(spec.parameters))
        if entry is not None:
            groups.setdefault(spec.group, []).append(entry)
    return groups, errors


def _biaxial_rows(families, groups, preset, settings) -> list[Row]:
    """The biaxial rows (:data:`mcepm.validation.suite.plan.BIAXIAL_FAMILIES`): the envelope first,
    so that the phi = 65 theta_sh row shows its Coulomb angle; then theta_sh, theta_max and their
    consistency ``cos 2theta_sh / cos 2theta_max`` of each case's runs (the window's maps)."""
    rows: list[Row] = []
    phi_r = None
    if "phi_r_biaxial" in families:
        runs = list(groups.get("biaxial:phi65", []))
        for pressure in preset.envelope_pressures:
            runs += groups.get(f"biaxial_envelope:p{pressure:g}", [])
        envelope = envelope_biaxial_rows(runs, family_rng(preset, "phi_r_biaxial"), preset.n_boot)
        rows += envelope
        phi_r = envelope[0].measured
    for case in BIAXIAL_CASES:
        family = f"theta_sh_biaxial_{case.key}"
        if family in families:
            rows += theta_sh_biaxial_rows(
                case,
                groups.get(f"biaxial:{case.key}", []),
                preset,
                settings,
                family_rng(preset, family),
                phi_r_deg=phi_r if case.key == "phi65" else None,
            )
    for case in BIAXIAL_CASES:
        family = f"theta_max_biaxial_{case.key}"
        if family in families:
            rows += theta_max_biaxial_rows(
                case,
                groups.get(f"biaxial:{case.key}", []),
                preset,
                settings,
                family_rng(preset, family),
            )
    for case in BIAXIAL_CASES:
        family = f"angle_consistency_biaxial_{case.key}"
        if family in families:
            rows += angle_consistency_rows(
                case,
                groups.get(f"biaxial:{case.key}", []),
                preset,
                settings.for_window(),
                family_rng(preset, family),
                name=family,
            )
    if "inverse_roundtrip_biaxial" in families:
        for case in ROUNDTRIP_CASES:
            rows += inverse_roundtrip_rows(
                case,
                groups.get(f"roundtrip_biaxial:{case.key}", []),
                groups.get(f"roundtrip_biaxial_envelope:{case.key}", []),
                preset,
                settings,
                family_rng(preset, "inverse_roundtrip_biaxial"),
                geometry="biaxial",
            )
    return rows


__all__ = [
    "AnalysisSettings",
    "Assessment",
    "Case",
    "FAMILIES",
    "FAR_FIELD_TOLERANCE",
    "PAPER",
    "PERSISTENCE_THRESHOLD",
    "POSTPEAK_CASES",
    "PREPEAK_CASES",
    "PRESETS",
    "RunSpec",
    "SuitePreset",
    "SuiteResult",
    "THETA_MAX_TOLERANCE_DEG",
    "THETA_SH_TOLERANCE_DEG",
    "envelope_rows",
    "execute",
    "family_rng",
    "far_field_rows",
    "plan_runs",
    "run_suite",
    "selected_families",
    "stress_strain_rows",
    "theta_max_rows",
    "theta_sh_rows",
]
