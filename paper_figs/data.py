"""The one paths/data module of the paper figures: cache folder, sample definitions, run loading.

Every simulation a figure needs is defined here, per *sample set* (``quick``, ``paper``, and
``tiny`` for tests: the ``figures`` parts of the preset registry :mod:`mcepm.sim.presets`, where
their sizes are given), and obtained through :func:`mcepm.sim.simulation.cached_run`: run files are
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

Correlation figures (all ``p = 8``):

* **Fig. 4** (``S(r)`` maps, box frame = loading frame): the ``p = 8`` samples of Fig. 6
  (``beta = 0``; quick 3, paper 16 -- the paper's count).
* **Fig. 5** (``theta_sh``, beta-averaged): ``phi = 65``, to 4 nominal ``eps_y`` (the post-peak
  runs of the validation suite stop at 3, short of the paper's ``3.7 eps_y``), loading angles
  ``fig5_betas`` x ``fig5_samples`` with seeds numbered beta-major from 0 as in the suite; the
  ``beta = 0`` runs are the first Fig. 3 / Fig. 6 samples (shared). quick: ``beta = 0, 15, 30``
  x 2 (4 new runs); paper: ``0, 10, 20, 30`` x 4 at n = 80; tiny: ``0, 30`` x 1.
* **Fig. 7 and Fig. 8** use the validation suite's own runs
  (:func:`mcepm.validation.suite.plan_runs` of the suite plan of the same name,
  :func:`mcepm.validation.suite.validate.suite_preset`, families ``theta_max_*`` and
  ``theta_sh_*``): the same parameters, hence the same cache files, as
  ``mcepm validate --preset <name> --workdir <this cache>``. ``tiny``'s plan is a cut-down suite
  (n = 10, one loading angle, one sample) for the tests.

Samples are seeds ``0 .. k-1``; the same seeds are used at every pressure (the same mesh and
disorder under different confinement). The Fig. 2 run is a quick-size run in every set (the paper's
Fig. 2 is a sketch of one element's history). Nothing runs at import.

Correlation analyses (:func:`mcepm.validation.observables.analyse_run`) are made on the sweep
runner's workers (:func:`mcepm.validation.suite.execution.analyse_parameters`) and kept in the
:class:`AnalysisMemo` of one ``make`` per run and settings, so figures sharing runs reduce them
once per ``make``.
"""

from __future__ import annotations

import argparse
import dataclasses
import numbers
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from mcepm.common.cache import run_cache_dir
from mcepm.sim.parameters import RunParameters, yield_strain_multiple
from mcepm.sim.presets import get_preset, preset_names
from mcepm.sim.run_file import RunFile, read_run
from mcepm.sim.simulation import parameters_hash
from mcepm.validation.observables.run_analysis import AnalysisSettings
from mcepm.validation.suite.execution import analyse_parameters
from mcepm.validation.suite.plan import (
    POSTPEAK_CASES,
    PREPEAK_CASES,
    RunSpec,
    family_rng,
    plan_runs,
)
from mcepm.validation.suite.rows_angles import theta_max_rows, theta_sh_rows
from mcepm.validation.suite.rows_consistency import CONSISTENCY_CASES, angle_consistency_rows
from mcepm.validation.suite.validate import suite_preset

#: The paper's numbers quoted next to ours (Sec. 4 and the captions).
PAPER_VALUES = {
    "sigma_y_over_c": 8.0,
    "peak_strain_over_eps_y": 1.0,
    "phi_r_deg": 40.0,
    "c_r_over_c": 0.5,
    "theta_mc_deg": 65.0,
    "theta_sh_measured_deg": 59.0,
    "theta_max_measured_deg": 52.0,
}

#: The analysis settings of every correlation figure: the validation suite's defaults.
ANALYSIS = AnalysisSettings()
#: The same, but keeping the ``S(r)`` maps uncropped (the full ``L x L`` lag range of Fig. 4) and
#: only the lag-0 C map (the figures using these settings show ``S`` only). The ``S(theta)``
#: reductions still use :data:`ANALYSIS` (annulus ``3 h <= r < L/4``): on an uncropped map they
#: give exactly what they give on the suite's cropped one.
FULL_MAPS = dataclasses.replace(ANALYSIS, s_r_max_l=0.5, lags=(0,), extra_windows=())
#: The suite's row families the figures use (theta_max per pre-peak case, theta_sh per post-peak).
ANGLE_FAMILIES = tuple(
    [f"theta_max_{c.key}" for c in PREPEAK_CASES] + [f"theta_sh_{c.key}" for c in POSTPEAK_CASES]
)


@dataclass(frozen=True)
class SampleSet:
    """Sizes and sample counts of one set of figure runs (see the module docstring; the named
    ones: :data:`SAMPLE_SETS`, the ``figures`` parts of the preset registry
    :mod:`mcepm.sim.presets`)."""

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
    fig5_betas: tuple[float, ...] = (0.0, 15.0, 30.0)
    fig5_samples: int = 2
    phi_deg: float = 65.0
    fig3_pressure: float = 8.0

    def __post_init__(self):
        for name in ("fig3_n", "fig6_n", "fig2_n", "fig3_samples", "fig6_samples", "fig5_samples"):
            value, low = getattr(self, name), 2 if name.endswith("_n") else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{self.name}: {name} must be an integer >= {low}, got {value!r}")
        for name in ("fig3_strain", "fig6_strain", "fig2_strain"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
                raise ValueError(f"{self.name}: {name} must be a number > 0, got {value!r}")
        for name in ("fig6_pressures", "fig5_betas"):
            values = getattr(self, name)
            if not isinstance(values, (list, tuple)) or not values:
                raise ValueError(f"{self.name}: {name} must be a non-empty tuple, got {values!r}")
            object.__setattr__(self, name, tuple(values))


#: The sample set of each preset name that has one (quick, paper, tiny), built from the registry
#: :data:`mcepm.sim.presets.PRESETS` (the ``figures`` parts).
SAMPLE_SETS = {
    name: SampleSet(name, **get_preset(name, "figures").figures) for name in preset_names("figures")
}
PRESETS = tuple(SAMPLE_SETS)


def sample_set(preset: str) -> SampleSet:
    """The :class:`SampleSet` called ``preset``; ValueError naming the allowed ones otherwise."""
    return SAMPLE_SETS[get_preset(preset, "figures").name]


def cache_dir(path: str | os.PathLike | None = None) -> Path:
    """The run cache: ``path`` if given, else ``$MCEPM_CACHE``, else ``~/.cache/mcepm/runs``
    (:func:`mcepm.common.cache.run_cache_dir`, shared with ``mcepm validate``)."""
    return run_cache_dir(path)


def run_parameters(
    n: int, pressure: float, seed: int, strain_nominal: float, phi_deg: float = 65.0
) -> RunParameters:
    """Default model parameters with mesh ``n``, ``pressure``, ``seed`` and ``strain_max`` equal to
    ``strain_nominal`` nominal yield strains of that pressure."""
    base = RunParameters().replace(
        mesh__n=int(n),
        loading__pressure=float(pressure),
        material__phi_deg=float(phi_deg),
        seed=int(seed),
    )
    return base.replace(loading__strain_max=yield_strain_multiple(base, strain_nominal))


def fig3_parameters(preset: str) -> list[RunParameters]:
    """The Fig. 3 samples (``p = 8``, ``phi = 65``), seeds ``0 .. k-1``."""
    s = sample_set(preset)
    return [
        run_parameters(s.fig3_n, s.fig3_pressure, seed, s.fig3_strain, s.phi_deg)
        for seed in range(s.fig3_samples)
    ]


def fig6_parameters(preset: str) -> dict[float, list[RunParameters]]:
    """The Fig. 6 samples: pressure -> list over seeds ``0 .. k-1``."""
    s = sample_set(preset)
    return {
        p: [
            run_parameters(s.fig6_n, p, seed, s.fig6_strain, s.phi_deg)
            for seed in range(s.fig6_samples)
        ]
        for p in s.fig6_pressures
    }


def fig2_selection_parameters(preset: str) -> RunParameters:
    """The run (no probes) in which the Fig. 2 element is chosen."""
    s = sample_set(preset)
    return run_parameters(s.fig2_n, s.fig3_pressure, 0, s.fig2_strain, s.phi_deg)


def fig2_probe_parameters(preset: str, elements: tuple[int, ...]) -> RunParameters:
    """The same run recording the stress of ``elements`` (identical dynamics: probes only
    record)."""
    return fig2_selection_parameters(preset).replace(
        output__probe_elements=tuple(int(e) for e in elements)
    )


def fig4_parameters(preset: str) -> list[RunParameters]:
    """The Fig. 4 samples: the ``p = 8`` samples of Fig. 6 (``beta = 0``, ``phi = 65``)."""
    s = sample_set(preset)
    return fig6_parameters(preset)[s.fig3_pressure]


def fig5_parameters(preset: str) -> list[RunParameters]:
    """The Fig. 5 samples: ``fig5_samples`` per loading angle of ``fig5_betas`` (``p = 8``,
    ``phi = 65``, to ``fig3_strain`` nominal eps_y), seeds numbered beta-major from 0 (the suite's
    layout); the ``beta = 0`` ones are the first Fig. 3 samples."""
    s = sample_set(preset)
    seeds = iter(range(len(s.fig5_betas) * s.fig5_samples))
    return [
        run_parameters(s.fig3_n, s.fig3_pressure, next(seeds), s.fig3_strain, s.phi_deg).replace(
            loading__beta_deg=float(beta)
        )
        for beta in s.fig5_betas
        for _ in range(s.fig5_samples)
    ]


def suite_specs(preset: str, groups: tuple[str, ...] | None = None) -> list[RunSpec]:
    """The suite's planned runs of the angle families (:data:`ANGLE_FAMILIES`); only those of the
    run ``groups`` (e.g. ``("prepeak:phi65",)``) if given."""
    specs = plan_runs(suite_preset(preset), list(ANGLE_FAMILIES))
    return [spec for spec in specs if groups is None or spec.group in groups]


#: Figure keys of the simulation-based figures, in order.
SIMULATED_FIGURES = ("fig2", "fig3", "fig4", "fig5", "fig6", "fig7", "fig8")


def required_runs(preset: str, figures=SIMULATED_FIGURES) -> list[RunParameters]:
    """Every run the given figures of ``preset`` need up front, without duplicates (the Fig. 2
    probe run is made later, once its element is chosen)."""
    runs = []
    if "fig2" in figures:
        runs.append(fig2_selection_parameters(preset))
    if "fig3" in figures:
        runs += fig3_parameters(preset)
    if "fig4" in figures:
        runs += fig4_parameters(preset)
    if "fig5" in figures:
        runs += fig5_parameters(preset)
    if "fig6" in figures:
        runs += [p for group in fig6_parameters(preset).values() for p in group]
    if "fig7" in figures:
        runs += [spec.parameters for spec in suite_specs(preset, ("prepeak:phi65",))]
    if "fig8" in figures:
        runs += [spec.parameters for spec in suite_specs(preset)]
    if "fig9" in figures:
        from mcepm.paper_figs import fig9_biaxial

        runs += fig9_biaxial.required_runs(preset)
    unique: dict[str, RunParameters] = {}
    for parameters in runs:
        unique.setdefault(parameters_hash(parameters), parameters)
    return list(unique.values())


def ensure_runs(
    parameters: list[RunParameters],
    cache: str | os.PathLike | None = None,
    *,
    workers: int = 2,
    log=sys.stderr,
) -> list[Path]:
    """Paths of the run files of ``parameters`` (in order), simulating the missing ones on the Dask
    sweep runner (:func:`mcepm.sweep.run_sweep`: a local cluster of ``workers`` processes;
    ``workers <= 1``: in this process). Duplicates are simulated once; a failed run raises
    :class:`mcepm.sweep.SweepError` naming it, after the others have finished."""
    from mcepm.sweep import run_sweep

    folder = cache_dir(cache)
    inline = workers <= 1
    emit = (
        None
        if log is None
        else (lambda line: print(f"[mcepm figures] {line}", file=log, flush=True))
    )
    result = run_sweep(
        parameters,
        folder,
        scheduler="inline" if inline else None,
        workers=None if inline else workers,
        progress=False,
        log=emit or (lambda line: None),
        description={"paper_figs_runs": len(parameters)},
    )
    return result.raise_for_failures().paths


def load_runs(
    parameters: list[RunParameters], cache: str | os.PathLike | None = None, *, workers: int = 2
) -> list[RunFile]:
    """:class:`RunFile` of each of ``parameters`` (simulated if missing, see
    :func:`ensure_runs`)."""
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
        out[pressure] = flat[start : start + len(group)]
        start += len(group)
    return out


class AnalysisMemo:
    """Analyses and suite rows computed during one figures invocation, so that the figures that
    need the same runs analysed the same way (Figs. 7 and 8 both read the suite's angle rows)
    compute them once. :func:`mcepm.paper_figs.make.main` makes one per invocation and hands it to
    every figure; a figure made on its own gets a fresh one. Nothing is kept between invocations
    (the run files themselves are cached on disk).

    Attributes
    ----------
    analyses : dict
        ``(cache folder, run hash, settings) -> RunAnalysis``.
    rows : dict
        ``(preset, cache folder) -> suite_angle_rows(...)``'s result.
    """

    def __init__(self):
        self.analyses: dict = {}
        self.rows: dict = {}


def analyse(
    parameters: list[RunParameters],
    cache=None,
    *,
    settings: AnalysisSettings = ANALYSIS,
    workers: int = 2,
    memo: AnalysisMemo | None = None,
) -> list:
    """:class:`mcepm.validation.observables.RunAnalysis` of each run (simulated first if missing),
    by :func:`mcepm.validation.suite.execution.analyse_parameters` (on ``workers`` processes), taken
    from and added to ``memo`` (an :class:`AnalysisMemo`; None: a fresh one)."""
    memo = AnalysisMemo() if memo is None else memo
    folder = cache_dir(cache)
    keys = [(str(folder.resolve()), parameters_hash(p), settings) for p in parameters]
    missing = {key: p for key, p in zip(keys, parameters, strict=True) if key not in memo.analyses}
    if missing:
        analyses = analyse_parameters(
            list(missing.values()), folder, workers=workers, settings=settings
        )
        memo.analyses.update(zip(missing, analyses, strict=True))
    return [memo.analyses[key] for key in keys]


def fig4_analyses(preset: str, cache=None, *, workers: int = 2, memo=None) -> list:
    """The Fig. 4 samples, analysed with :data:`FULL_MAPS` (uncropped ``S(r)`` maps)."""
    return analyse(fig4_parameters(preset), cache, settings=FULL_MAPS, workers=workers, memo=memo)


def fig5_analyses(preset: str, cache=None, *, workers: int = 2, memo=None) -> list:
    """The Fig. 5 samples (all loading angles), analysed with the suite's :data:`ANALYSIS` (maps
    cropped to ``L/4``: the bootstrap of ``S(theta)`` is faster on them)."""
    return analyse(fig5_parameters(preset), cache, settings=ANALYSIS, workers=workers, memo=memo)


def suite_analyses(preset: str, cache=None, *, workers: int = 2, memo=None) -> dict[str, list]:
    """The suite runs of the angle families, analysed with the suite's settings: run group
    (``"prepeak:phi65"``, ``"postpeak:phi65"``, ...) -> list of RunAnalysis."""
    specs = suite_specs(preset)
    analyses = analyse(
        [spec.parameters for spec in specs], cache, settings=ANALYSIS, workers=workers, memo=memo
    )
    out: dict[str, list] = {}
    for spec, analysis in zip(specs, analyses, strict=True):
        out.setdefault(spec.group, []).append(analysis)
    return out


def suite_angle_rows(preset: str, cache=None, *, workers: int = 2, memo=None) -> dict:
    """The validation suite's angle rows (:func:`mcepm.validation.suite.theta_max_rows`,
    :func:`~mcepm.validation.suite.theta_sh_rows`) on :func:`suite_analyses`: case key ->
    ``{"case", "theta_max": [Row, ...]}`` for the pre-peak cases, ``{"theta_sh": [Row, ...]}``
    for the post-peak ones and ``{"consistency": [Row]}`` (``angle_consistency_<case>``) where the
    suite has that row (merged per case key). The estimates are those of ``mcepm validate``
    (same runs, settings, code and bootstrap streams, :func:`mcepm.validation.suite.family_rng`).
    Taken from and added to ``memo`` (:class:`AnalysisMemo`; None: a fresh one)."""
    memo = AnalysisMemo() if memo is None else memo
    key = (preset, str(cache_dir(cache).resolve()))
    if key in memo.rows:
        return memo.rows[key]
    suite = suite_preset(preset)
    groups = suite_analyses(preset, cache, workers=workers, memo=memo)
    out: dict = {}
    for stage, cases, rows_of, prefix in (
        ("prepeak", PREPEAK_CASES, theta_max_rows, "theta_max"),
        ("postpeak", POSTPEAK_CASES, theta_sh_rows, "theta_sh"),
    ):
        for case in cases:
            rng = family_rng(suite, f"{prefix}_{case.key}")
            rows = rows_of(case, groups.get(f"{stage}:{case.key}", []), suite, ANALYSIS, rng)
            entry = out.setdefault(case.key, {"case": case})
            entry["theta_max" if stage == "prepeak" else "theta_sh"] = rows
    for case in POSTPEAK_CASES:  # cos 2theta_sh / cos 2theta_max of the same post-peak runs
        if case.key in CONSISTENCY_CASES:
            rng = family_rng(suite, f"angle_consistency_{case.key}")
            out[case.key]["consistency"] = angle_consistency_rows(
                case, groups.get(f"postpeak:{case.key}", []), suite, ANALYSIS, rng
            )
    memo.rows[key] = out
    return out


def run_provenance(runs: list[RunFile]) -> dict:
    """Compact provenance of the runs behind a figure: the first run's parameters, every run's
    cache hash and seed (the full parameters of each run are in its own HDF5 file)."""
    return {
        "run": runs[0].parameters.to_dict(),
        "run_hashes": [parameters_hash(r.parameters) for r in runs],
        "seeds": [r.parameters.seed for r in runs],
    }


def script_main(produce, description: str, argv: list[str] | None = None) -> list[Path]:
    """The command line shared by the simulation-based figure scripts: ``--out``, ``--preset``,
    ``--cache``, ``--workers``; calls ``produce`` and returns the written paths."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output folder")
    parser.add_argument("--preset", choices=PRESETS, default="quick")
    parser.add_argument("--cache", type=Path, default=None, help="run cache folder")
    parser.add_argument("--workers", type=int, default=2, help="simulation processes")
    arguments = parser.parse_args(argv)
    result = produce(
        arguments.out, preset=arguments.preset, cache=arguments.cache, workers=arguments.workers
    )
    return [Path(f) for f in result["files"]]
