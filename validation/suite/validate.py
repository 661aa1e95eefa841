"""The acceptance suite as one call: :func:`validate` -> :class:`Report` (``mcepm.validate``).

:func:`suite_preset` turns the user-facing knobs (samples, loading angles, sizes, seed, model
overrides) into a :class:`~mcepm.validation.suite.plan.SuitePreset`, with the CLI's checks and
messages; :func:`validate` runs the suite (cached runs, :func:`mcepm.validation.suite.run_suite`)
and assesses it against the register of known deviations (:mod:`mcepm.validation.suite.expected`).
``mcepm validate`` is these two functions plus printing.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotations only (the suite's modules load when a suite runs: lazy exports)
    from mcepm.validation.observables.run_analysis import AnalysisSettings
    from mcepm.validation.suite.expected import Assessment
    from mcepm.validation.suite.plan import SuitePreset


def suite_preset(
    name: str = "quick",
    *,
    samples: int | None = None,
    betas: Sequence[float] | None = None,
    n: int | None = None,
    biaxial_n: int | None = None,
    seed: int | None = None,
    overrides: Sequence[tuple[str, object]] = (),
) -> SuitePreset:
    """The suite plan ``name`` with changes: the one lookup of a suite plan by name
    (``mcepm validate``, :func:`validate` and the figures, Figs. 5 and 7-9, use it).

    Parameters
    ----------
    name : str, optional
        ``"quick"``, ``"paper"`` or the test-size ``"tiny"``: the ``suite`` parts of the preset
        registry :mod:`mcepm.sim.presets`. Default ``"quick"``.
    samples : int, optional
        Samples per loading angle and per envelope pressure (>= 1; the envelope at least 2, the
        biaxial samples as many, the biaxial envelope samples half of it, at least 2).
    betas : sequence of float, optional
        Loading angles of both periodic plans (degrees).
    n, biaxial_n : int, optional
        Mesh resolution of the periodic cell and elements across the biaxial sample's width.
    seed : int, optional
        The first seed of the plan (>= 0).
    overrides : sequence of (str, object), optional
        Model overrides ``(("section.name", value), ...)`` applied to every run.

    Returns
    -------
    SuitePreset
        The registered plan itself when nothing changes
        (:data:`mcepm.validation.suite.plan.PRESETS`), else a changed copy.

    Raises
    ------
    ValueError
        An unknown name (naming the allowed ones) or a knob out of its range.
    """
    from mcepm.sim.presets import get_preset
    from mcepm.validation.suite.plan import PRESETS

    get_preset(name, "suite")  # an unknown name: the registry's one message
    changes: dict = {}
    if samples is not None:
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        changes.update(
            prepeak_samples=samples,
            postpeak_samples=samples,
            envelope_samples=max(samples, 2),
            biaxial_samples=samples,
            biaxial_envelope_samples=max(samples // 2, 2),
        )
    if betas is not None:
        betas = tuple(float(b) for b in betas)
        changes.update(prepeak_betas=betas, postpeak_betas=betas)
    if n is not None:
        changes.update(n=n)
    if biaxial_n is not None:
        changes.update(biaxial_n=biaxial_n)
    if seed is not None:
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        changes.update(seed=seed)
    if overrides:
        changes.update(overrides=tuple(overrides))
    return PRESETS[name].replace(**changes) if changes else PRESETS[name]


@dataclass(frozen=True)
class Report:
    """A suite run and its assessment.

    Attributes
    ----------
    rows : tuple of Row
        Every measured row (estimate, 90 % interval, tolerance, verdict, details).
    assessment : Assessment
        Each row's verdict against the register: ``.outcomes``, ``.unexpected``, ``.known``.
    preset : SuitePreset
        The plan that was run (with its changes).
    only : tuple of str or None
        The row families selected (None: the default families).
    settings : AnalysisSettings
    runtime_s : float
    n_runs : int
    errors : tuple of str
        Runs that failed (the table is then incomplete: exit status 2).
    workdir : Path
        Folder of the cached run files.
    ledger : Path or None
        The run ledger the rows were made from (:mod:`mcepm.validation.suite.ledger`), if any.
    """

    rows: tuple
    assessment: Assessment
    preset: SuitePreset
    only: tuple | None
    settings: AnalysisSettings
    runtime_s: float
    n_runs: int
    errors: tuple
    workdir: Path
    ledger: Path | None = None

    @property
    def exit_status(self) -> int:
        """0: every row has its registered verdict; 1: one differs; 2: runs failed."""
        return self.assessment.exit_status

    @property
    def verdicts(self) -> dict:
        """``row name -> {"verdict", "expected"}`` (expected: the registered verdict or None)."""
        return {
            o.name: {"verdict": o.verdict, "expected": o.expected} for o in self.assessment.outcomes
        }

    def table(self) -> str:
        """The text table ``mcepm validate`` prints (known deviations marked)."""
        from mcepm.validation.suite.report import format_table

        return format_table(list(self.rows), self.assessment)

    def to_frame(self):
        """The rows as a pandas DataFrame with ``verdict`` and ``expected`` columns (pandas must
        be installed)."""
        from mcepm.validation.suite.report import rows_frame

        verdicts = self.verdicts
        return rows_frame(
            [
                {
                    **r.as_dict(),
                    "verdict": verdicts.get(r.name, {}).get("verdict", r.verdict),
                    "expected": verdicts.get(r.name, {}).get("expected"),
                }
                for r in self.rows
            ],
            "Report.to_frame",
        )

    def json_extra(self) -> dict:
        """What ``mcepm validate --json`` records next to the rows."""
        return {
            "preset": dataclasses.asdict(self.preset),
            "runtime_s": self.runtime_s,
            "n_runs": self.n_runs,
            "run_errors": list(self.errors),
            "only": None if self.only is None else list(self.only),
            "analysis": dataclasses.asdict(self.settings),
            "exit_status": self.exit_status,
            "verdicts": self.verdicts,
            "ledger": None if self.ledger is None else str(self.ledger),
        }


def validate(
    preset="quick",
    *,
    only: Sequence[str] | None = None,
    workdir=None,
    workers: int = 2,
    register=None,
    exclude_tension: bool = False,
    log=None,
    ledger=None,
    **changes,
) -> Report:
    """Run the acceptance suite and assess it against the register of known deviations.

    The suite's runs go to the run cache (runs found there are not run again), its rows are
    measured with the suite's analysis settings, and each row's verdict is compared with the
    register's. Everything that can be checked before a run is checked first (the preset and its
    changes, the register, the row families, ``workers``, the cache folder).

    Parameters
    ----------
    preset : str or SuitePreset, optional
        A suite plan name of the preset registry (``"quick"``, ``"paper"``, ``"tiny"``, and the
        biaxial sample's ``"biaxial_quick"``, ``"biaxial_paper"``; :mod:`mcepm.sim.presets`),
        changed by ``changes``, or a
        :class:`~mcepm.validation.suite.plan.SuitePreset`. Default ``"quick"``.
    only : sequence of str, optional
        Row families to run (``"biaxial"`` for the biaxial ones); default the preset's families
        (every family; the biaxial ones for the ``biaxial_*`` presets:
        :func:`mcepm.validation.suite.plan.selected_families`).
    workdir : path, optional
        Folder of the cached run files; default the shared run cache
        (:func:`mcepm.common.cache.run_cache_dir`: ``$MCEPM_CACHE`` or ``~/.cache/mcepm/runs``).
    workers : int, optional
        Runs simulated side by side (>= 1; 1: no Dask cluster). Default 2.
    register : path or Register, optional
        The register of known deviations; default the packaged ``validation/expected.toml``.
    exclude_tension : bool, optional
        Leave the events of elements in tension out of the activity maps. Default False.
    log : callable, optional
        ``log(message)`` for progress lines (default: none).
    ledger : path, optional
        A folder of reduced runs (:mod:`mcepm.validation.suite.ledger`) to take runs from and add
        runs to; the rows are then made from its entries.
    **changes
        With a preset name, the knobs of :func:`suite_preset`: ``samples``, ``betas`` (degrees),
        ``n``, ``biaxial_n``, ``seed``, ``overrides``.

    Returns
    -------
    Report
        The rows (angles in degrees, stresses in units of the mean cohesion, pressure positive in
        compression), their assessment and the plan that was run; ``.exit_status`` is 0 when
        every row has its registered verdict, 1 when one differs, 2 when runs failed.

    Raises
    ------
    ValueError
        An unknown preset name or family, a knob out of its range, ``changes`` given with a
        SuitePreset, ``workers`` not an integer >= 1, an unreadable register or an unusable
        cache folder, each naming the parameter, before any run.
    """
    from mcepm.common import check_folder
    from mcepm.common.cache import run_cache_dir
    from mcepm.validation.observables.run_analysis import AnalysisSettings
    from mcepm.validation.suite.acceptance import run_suite
    from mcepm.validation.suite.expected import Register, load_register
    from mcepm.validation.suite.plan import selected_families

    if isinstance(preset, str):
        preset = suite_preset(preset, **changes)
    elif changes:
        raise ValueError("changes apply to a preset name; use SuitePreset.replace() on a plan")
    if not isinstance(register, Register):
        register = load_register(register)  # a bad register fails before any run
    only = None if only is None else tuple(only)
    selected_families(only)  # unknown or no family names: before any run
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    workdir = check_folder(run_cache_dir(workdir), name="workdir")  # before any run
    settings = AnalysisSettings(exclude_tension=exclude_tension)
    result = run_suite(
        preset, workdir, workers=workers, only=only, settings=settings, log=log, ledger=ledger
    )
    return Report(
        tuple(result.rows),
        result.assessment(register),
        result.preset,
        only,
        settings,
        result.runtime_s,
        result.n_runs,
        tuple(result.errors),
        workdir,
        None if ledger is None else Path(ledger),
    )


__all__ = ["Report", "suite_preset", "validate"]
