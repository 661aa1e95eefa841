"""Run (cached) and reduce the planned runs of the suite on the Dask sweep runner.

Each run is one task of :func:`mcepm.sweep.run_sweep` (a local Dask cluster of single-threaded
worker processes, or this process with ``workers <= 1``): :func:`mcepm.sim.simulation.cached_run`
with the work folder as its cache (file ``run-<parameters hash>.h5``, so a re-run does not
re-simulate and an interrupted run resumes from its checkpoint), followed on the same worker by
:func:`mcepm.validation.observables.run_analysis.analyse_run`; only the reduced :class:`RunAnalysis`
travels back. The work folder also holds the sweep's ``index.json`` (parameters -> file, status,
error). A run that fails is reported in ``errors`` and the others go on.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from pathlib import Path

from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis, analyse_run
from mcepm.validation.suite.plan import RunSpec


def analyse_file(path: Path, settings: AnalysisSettings) -> RunAnalysis:
    """The worker-side reduction of one complete run file."""
    from mcepm.sim.run_file import read_run

    return analyse_run(read_run(path), settings, label=Path(path).name)


def analyse_into_ledger(path: Path, settings: AnalysisSettings, ledger: Path) -> RunAnalysis:
    """:func:`analyse_file`, and the run's entry added to the ledger folder ``ledger``
    (:mod:`mcepm.validation.suite.ledger`) on the worker, as soon as the run is reduced: a study cut
    short keeps every run it finished."""
    from mcepm.validation.suite.ledger import LedgerEntry, RunLedger, run_file_provenance

    analysis = analyse_file(path, settings)
    entry = LedgerEntry.from_analysis(analysis, settings, run_file_provenance(path))
    RunLedger(ledger, settings).add(entry)
    return analysis


def execute(
    specs: Sequence[RunSpec],
    workdir: str | Path,
    *,
    workers: int = 2,
    settings: AnalysisSettings = AnalysisSettings(),
    log: Callable[[str], None] | None = None,
    ledger: str | Path | None = None,
) -> tuple[dict, list[str]]:
    """Run (or load) and analyse every spec; returns ``({group: [RunAnalysis]}, errors)``.

    ``workers``: size of the local Dask cluster (``1``: no cluster, runs one after the other in
    this process). ``log(line)`` gets one line per finished run. Analyses of a group keep the order
    of ``specs``. ``ledger``: a ledger folder that gets each run's entry as it is reduced
    (:func:`analyse_into_ledger`).
    """
    from mcepm.sweep import run_sweep

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    specs = list(specs)
    results: dict[str, list[RunAnalysis]] = {}
    errors: list[str] = []
    if not specs:
        return results, errors
    labels = [
        {"group": s.group, "beta": s.parameters.loading.beta_deg, "seed": s.parameters.seed}
        for s in specs
    ]
    inline = workers <= 1 or len(specs) <= 1
    sweep = run_sweep(
        [s.parameters for s in specs],
        workdir,
        scheduler="inline" if inline else None,
        workers=None if inline else workers,
        progress=False,
        labels=labels,
        log=log or (lambda line: None),
        analyse=functools.partial(analyse_file, settings=settings)
        if ledger is None
        else functools.partial(analyse_into_ledger, settings=settings, ledger=Path(ledger)),
        description={"validation_runs": len(specs)},
    )
    for spec, outcome in zip(specs, sweep.outcomes, strict=True):
        if outcome.ok:
            results.setdefault(spec.group, []).append(outcome.value)
        else:
            errors.append(
                f"{spec.group} seed={spec.parameters.seed} "
                f"beta={spec.parameters.loading.beta_deg:g}: {outcome.error}"
            )
    return results, errors


def analyse_parameters(
    parameters: Sequence,
    workdir: str | Path,
    *,
    workers: int = 2,
    settings: AnalysisSettings = AnalysisSettings(),
) -> list[RunAnalysis]:
    """:class:`RunAnalysis` of each of ``parameters`` (:class:`~mcepm.sim.parameters.RunParameters`,
    run or loaded from ``workdir`` as :func:`execute` does), in their order; RuntimeError naming
    every run that failed."""
    parameters = list(parameters)
    specs = [RunSpec("runs", p) for p in parameters]
    groups, errors = execute(specs, workdir, workers=workers, settings=settings)
    if errors:
        raise RuntimeError("analysis failed: " + "; ".join(errors))
    return groups.get("runs", [])


__all__ = ["analyse_file", "analyse_into_ledger", "analyse_parameters", "execute"]
