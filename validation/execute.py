"""Run (cached) and reduce the planned runs of the suite, in parallel processes.

Each run is :func:`mcepm.sim.runner.cached_run` (file ``run-<parameters hash>.h5`` in the work
folder, so a re-run does not re-simulate) followed by :func:`mcepm.validation.run_analysis.
analyse_run` in the same worker; only the reduced :class:`RunAnalysis` travels back.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from mcepm.validation.plan import RunSpec
from mcepm.validation.run_analysis import AnalysisSettings, RunAnalysis, analyse_run


def _simulate_and_analyse(parameters_dict: dict, workdir: str, settings: AnalysisSettings):
    """Worker: cached run + reduction. Returns ``(RunAnalysis | None, seconds, cached, error)``."""
    from mcepm.sim.output import read_run
    from mcepm.sim.parameters import RunParameters
    from mcepm.sim.runner import cached_run, parameters_hash

    parameters = RunParameters.from_dict(parameters_dict)
    start = time.monotonic()
    cached = (Path(workdir) / f"run-{parameters_hash(parameters)}.h5").exists()
    try:
        path = cached_run(parameters, workdir)
        analysis = analyse_run(read_run(path), settings, label=path.name)
    except (RuntimeError, ValueError) as error:
        return None, time.monotonic() - start, cached, f"{type(error).__name__}: {error}"
    return analysis, time.monotonic() - start, cached, None


_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def execute(specs: Sequence[RunSpec], workdir: str | Path, *, workers: int = 2,
            settings: AnalysisSettings = AnalysisSettings(),
            log: Callable[[str], None] | None = None) -> tuple[dict, list[str]]:
    """Run (or load) and analyse every spec; returns ``({group: [RunAnalysis]}, errors)``.

    With ``workers > 1`` the runs go to a spawned process pool whose workers use one BLAS thread
    each (the machine's cores are the pool's).
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    log = log or (lambda message: None)
    results: dict[str, list[RunAnalysis]] = {}
    errors: list[str] = []
    total = len(specs)

    def collect(index, spec, outcome):
        analysis, seconds, cached, error = outcome
        p = spec.parameters
        label = (f"[{index + 1}/{total}] {spec.group} beta={p.loading.beta_deg:g} seed={p.seed}: "
                 f"{seconds:.1f} s{' (cached)' if cached else ''}")
        if error is not None:
            errors.append(f"{spec.group} seed={p.seed} beta={p.loading.beta_deg:g}: {error}")
            log(label + f" FAILED {error}")
            return
        results.setdefault(spec.group, []).append(analysis)
        log(label)

    if workers <= 1 or total <= 1:
        for i, spec in enumerate(specs):
            outcome = _simulate_and_analyse(spec.parameters.to_dict(), str(workdir), settings)
            collect(i, spec, outcome)
        return results, errors
    saved = {name: os.environ.get(name) for name in _THREAD_VARIABLES}
    os.environ.update({name: "1" for name in _THREAD_VARIABLES})
    try:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(_simulate_and_analyse, spec.parameters.to_dict(), str(workdir),
                                   settings) for spec in specs]
            for i, (spec, future) in enumerate(zip(specs, futures)):
                collect(i, spec, future.result())
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
    return results, errors


__all__ = ["execute"]
