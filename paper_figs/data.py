"""The one paths/data module of the paper figures: cache folder, sample definitions, run loading.

Every simulation a figure needs is defined here, per *sample set* (``quick``, ``paper``, and
``tiny`` for tests), and obtained through :func:`mcepm.sim.runner.cached_run`: run files are
content-hashed by their parameters, so re-plotting never re-simulates, and figures that need the
same run (Fig. 3 and the ``p = 8`` set of Fig. 6 share theirs) simulate it once.

Sample sets (strains are in units of the *nominal* yield strain
:func:`mcepm.sim.parameters.nominal_yield_strain` of the run's pressure, ~3.84 at ``p = 8``; the
figures themselves scale strains with the *measured* ``eps_y = sigma_y / (2 mu)``):

========  ==========================  ===============================  =====================
set       Fig. 3 (p = 8, phi = 65)    Fig. 6 (p = 4, 8, 12, 16)        Fig. 2 (probe)
========  ==========================  ===============================  =====================
quick     n = 32, 3 samples, to 4     n = 32, 3 samples each, to 4     n = 32, seed 0, to 4
paper     n = 80, 3 samples, to 4     n = 80, 16 samples each, to 4    n = 32, seed 0, to 4
tiny      n = 10, 1 sample, to 1.5    n = 10, 1 sample, p = 4, 8, to 2 n = 10, seed 0, to 1.5
========  ==========================  ===============================  =====================

Samples are seeds ``0 .. k-1``; the same seeds are used at every pressure (the same mesh and
disorder under different confinement). The Fig. 2 run is a quick-size run in every set (the paper's
Fig. 2 is a sketch of one element's history). Nothing runs at import.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from mcepm.sim.output import RunFile, read_run
from mcepm.sim.parameters import RunParameters, nominal_yield_strain
from mcepm.sim.runner import cached_run, parameters_hash

#: Default run cache; ``--cache DIR`` (or the ``MCEPM_CACHE`` environment variable) overrides it.
DEFAULT_CACHE = Path("~/.cache/mcepm/runs")

#: The paper's numbers quoted next to ours (Sec. 4 and the captions).
PAPER_VALUES = {"sigma_y_over_c": 8.0, "peak_strain_over_eps_y": 1.0, "phi_r_deg": 40.0,
                "c_r_over_c": 0.5, "theta_mc_deg": 65.0, "theta_sh_measured_deg": 59.0,
                "theta_max_measured_deg": 52.0}


@dataclass(frozen=True)
class SampleSet:
    """Sizes and sample counts of one set of figure runs (see the module docstring)."""

    name: str
    fig3_n: int
    fig3_samples: int
    fig3_strain: float  # strain_max in nominal yield strains
    fig6_n: int
    fig6_samples: int
    fig6_pressures: tuple[float, ...]
    fig6_strain: float
    fig2_n: int
    fig2_strain: float
    phi_deg: float = 65.0
    fig3_pressure: float = 8.0


SAMPLE_SETS = {
    "quick": SampleSet("quick", fig3_n=32, fig3_samples=3, fig3_strain=4.0,
                       fig6_n=32, fig6_samples=3, fig6_pressures=(4.0, 8.0, 12.0, 16.0), fig6_strain=4.0,
                       fig2_n=32, fig2_strain=4.0),
    "paper": SampleSet("paper", fig3_n=80, fig3_samples=3, fig3_strain=4.0,
                       fig6_n=80, fig6_samples=16, fig6_pressures=(4.0, 8.0, 12.0, 16.0),
                       fig6_strain=4.0, fig2_n=32, fig2_strain=4.0),
    "tiny": SampleSet("tiny", fig3_n=10, fig3_samples=1, fig3_strain=1.5,
                      fig6_n=10, fig6_samples=1, fig6_pressures=(4.0, 8.0), fig6_strain=2.0,
                      fig2_n=10, fig2_strain=1.5),
}
PRESETS = tuple(SAMPLE_SETS)


def sample_set(preset: str) -> SampleSet:
    """The :class:`SampleSet` called ``preset``; ValueError naming the allowed ones otherwise."""
    try:
        return SAMPLE_SETS[preset]
    except KeyError:
        raise ValueError(f"preset must be one of {PRESETS}, got {preset!r}") from None


def cache_dir(path: str | os.PathLike | None = None) -> Path:
    """The run cache: ``path`` if given, else ``$MCEPM_CACHE``, else ``~/.cache/mcepm/runs``."""
    chosen = path if path is not None else os.environ.get("MCEPM_CACHE", DEFAULT_CACHE)
    return Path(chosen).expanduser()


def run_parameters(n: int, pressure: float, seed: int, strain_nominal: float,
                   phi_deg: float = 65.0) -> RunParameters:
    """Default model parameters with mesh ``n``, ``pressure``, ``seed`` and ``strain_max`` equal to
    ``strain_nominal`` nominal yield strains of that pressure."""
    base = RunParameters().replace(mesh__n=int(n), loading__pressure=float(pressure),
                                   material__phi_deg=float(phi_deg), seed=int(seed))
    eps_nominal = nominal_yield_strain(base.material, base.loading)
    return base.replace(loading__strain_max=strain_nominal * eps_nominal)


def fig3_parameters(preset: str) -> list[RunParameters]:
    """The Fig. 3 samples (``p = 8``, ``phi = 65``), seeds ``0 .. k-1``."""
    s = sample_set(preset)
    return [run_parameters(s.fig3_n, s.fig3_pressure, seed, s.fig3_strain, s.phi_deg)
            for seed in range(s.fig3_samples)]


def fig6_parameters(preset: str) -> dict[float, list[RunParameters]]:
    """The Fig. 6 samples: pressure -> list over seeds ``0 .. k-1``."""
    s = sample_set(preset)
    return {p: [run_parameters(s.fig6_n, p, seed, s.fig6_strain, s.phi_deg)
                for seed in range(s.fig6_samples)] for p in s.fig6_pressures}


def fig2_selection_parameters(preset: str) -> RunParameters:
    """The run (no probes) in which the Fig. 2 element is chosen."""
    s = sample_set(preset)
    return run_parameters(s.fig2_n, s.fig3_pressure, 0, s.fig2_strain, s.phi_deg)


def fig2_probe_parameters(preset: str, elements: tuple[int, ...]) -> RunParameters:
    """The same run recording the stress of ``elements`` (identical dynamics: probes only record)."""
    return fig2_selection_parameters(preset).replace(output__probe_elements=tuple(int(e) for e in elements))


def required_runs(preset: str, figures=("fig2", "fig3", "fig6")) -> list[RunParameters]:
    """Every run the given figures of ``preset`` need up front, without duplicates (the Fig. 2
    probe run is made later, once its element is chosen)."""
    runs = []
    if "fig2" in figures:
        runs.append(fig2_selection_parameters(preset))
    if "fig3" in figures:
        runs += fig3_parameters(preset)
    if "fig6" in figures:
        runs += [p for group in fig6_parameters(preset).values() for p in group]
    unique: dict[str, RunParameters] = {}
    for parameters in runs:
        unique.setdefault(parameters_hash(parameters), parameters)
    return list(unique.values())


def _describe(parameters: RunParameters) -> str:
    return (f"n={parameters.mesh.n} p={parameters.loading.pressure:g} seed={parameters.seed} "
            f"strain_max={parameters.loading.strain_max:.3g}")


def _simulate(parameters: RunParameters, cache: Path) -> str:
    return str(cached_run(parameters, cache))


def ensure_runs(parameters: list[RunParameters], cache: str | os.PathLike | None = None, *,
                workers: int = 2, log=sys.stderr) -> list[Path]:
    """Paths of the run files of ``parameters`` (in order), simulating the missing ones with up to
    ``workers`` processes (``workers <= 1``: in this process). Duplicates are simulated once."""
    folder = cache_dir(cache)
    folder.mkdir(parents=True, exist_ok=True)
    keys = [parameters_hash(p) for p in parameters]
    missing = {}
    for key, p in zip(keys, parameters):
        if not (folder / f"run-{key}.h5").exists():
            missing.setdefault(key, p)
    if missing and log is not None:
        print(f"[mcepm figures] simulating {len(missing)} run(s) into {folder} "
              f"({max(1, min(workers, len(missing)))} worker(s))", file=log, flush=True)
    start = time.perf_counter()
    if len(missing) > 1 and workers > 1:
        with ProcessPoolExecutor(max_workers=min(workers, len(missing))) as pool:
            futures = {key: pool.submit(_simulate, p, folder) for key, p in missing.items()}
            for key, future in futures.items():
                future.result()
                if log is not None:
                    print(f"  done {_describe(missing[key])} ({time.perf_counter() - start:.0f} s)",
                          file=log, flush=True)
    else:
        for p in missing.values():
            _simulate(p, folder)
            if log is not None:
                print(f"  done {_describe(p)} ({time.perf_counter() - start:.0f} s)", file=log,
                      flush=True)
    return [cached_run(p, folder) for p in parameters]


def load_runs(parameters: list[RunParameters], cache: str | os.PathLike | None = None, *,
              workers: int = 2) -> list[RunFile]:
    """:class:`RunFile` of each of ``parameters`` (simulated if missing, see :func:`ensure_runs`)."""
    return [read_run(path) for path in ensure_runs(parameters, cache, workers=workers)]


def fig3_runs(preset: str, cache=None, *, workers: int = 2) -> list[RunFile]:
    """The Fig. 3 samples as RunFiles."""
    return load_runs(fig3_parameters(preset), cache, workers=workers)


def fig6_runs(preset: str, cache=None, *, workers: int = 2) -> dict[float, list[RunFile]]:
    """The Fig. 6 samples as RunFiles: pressure -> list over seeds."""
    groups = fig6_parameters(preset)
    flat = load_runs([p for group in groups.values() for p in group], cache, workers=workers)
    out, start = {}, 0
    for pressure, group in groups.items():
        out[pressure] = flat[start:start + len(group)]
        start += len(group)
    return out


def run_provenance(runs: list[RunFile]) -> dict:
    """Compact provenance of the runs behind a figure: the first run's parameters, every run's
    cache hash and seed (the full parameters of each run are in its own HDF5 file)."""
    return {"run": runs[0].parameters.to_dict(),
            "run_hashes": [parameters_hash(r.parameters) for r in runs],
            "seeds": [r.parameters.seed for r in runs]}


def script_main(produce, description: str, argv: list[str] | None = None) -> list[Path]:
    """The command line shared by the simulation-based figure scripts: ``--out``, ``--preset``,
    ``--cache``, ``--workers``; calls ``produce`` and returns the written paths."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output folder")
    parser.add_argument("--preset", choices=PRESETS, default="quick")
    parser.add_argument("--cache", type=Path, default=None, help="run cache folder")
    parser.add_argument("--workers", type=int, default=2, help="simulation processes")
    arguments = parser.parse_args(argv)
    result = produce(arguments.out, preset=arguments.preset, cache=arguments.cache,
                     workers=arguments.workers)
    return [Path(f) for f in result["files"]]
