"""The acceptance suite: simulate (cached), analyse, and hold the observables against the theory.

``run_suite("quick")`` (CLI: ``mcepm validate --preset quick``) plans the runs of a preset, runs the
missing ones (``mcepm.sim.runner.cached_run``: files ``run-<parameters hash>.h5`` in the work
folder, so a re-run does not re-simulate), reduces every run (:func:`mcepm.validation.observables.
analyse_run`) and builds the table of :class:`mcepm.validation.report.Row`. Both presets use the
same code; they differ only in sizes.

Run groups (all at ``p = 8`` unless stated, local friction ``phi``, dilatancy ``d``)
-----------------------------------------------------------------------------------
* ``prepeak:<case>`` -- runs to ``prepeak_strain_frac`` nominal ``eps_y`` (past the measured yield
  strain), for ``C(r, d_eps)`` and ``theta_max``. Cases ``phi65``, ``phi30``, ``phi0``,
  ``phi65_dilatancy0.2``. ``phi0`` uses ``preparation.stress_spread = 0``: with ``phi = 0`` the
  strength is the exponential cohesion itself, and the sim's preparation cannot bring the elements
  with ``c`` below the stresses of their neighbours under yield (it fails for any spread > 0).
* ``postpeak:<case>`` -- runs to ``postpeak_strain_frac`` nominal ``eps_y``, for ``S(r)``,
  ``theta_sh``, the band persistence and the stress-strain rows; cases ``phi65`` and
  ``phi65_dilatancy0.2``.
* ``envelope:p<P>`` -- ``phi = 65``, ``beta = 0``, pressures ``envelope_pressures``, runs as long as
  the post-peak ones; with the ``postpeak:phi65`` runs (``p = 8``) they give the failure envelope.

Every group with an angle observable spreads its runs over several loading angles ``beta``
(the periodic box only admits band directions ``atan(k ly / (m lx))``) and angles are reduced in
the loading frame.

Tolerances (fixed before any result was looked at; the reason is next to each constant)
--------------------------------------------------------------------------------------
See the constants below. A check passes iff the estimate lies in
``[theory + bias_low - tol, theory + bias_high + tol]``; it is *inconclusive* (``passed = None``)
when the 90% bootstrap interval is wider than ``+- tol`` or the estimator failed.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from mcepm.validation.observables import (
    AnalysisSettings,
    RunAnalysis,
    analyse_run,
    mean_with_ci,
    theta_max_measurement,
    theta_sh_measurement,
    theta_sh_versus_strain,
)
from mcepm.validation.report import Row, check_within

# --- tolerances ------------------------------------------------------------------------------
#: Ring amplitude of the FEM single-inclusion field vs the exact far field (ratio, theory 1).
#: The P1 solution's errors at r >= 8h are the source element's finite size and shape (higher
#: multipoles, relative size ~(h/r)^2 <= 1.6% at 8h) and the piecewise-constant sampling of a field
#: varying on the scale r, averaged over hundreds of elements per ring; 3% is twice that bound (the
#: same criterion as tests/test_sim_elasticity.py).
FAR_FIELD_TOLERANCE = 0.03

#: theta_max (degrees): the issue's +-2 deg is the statistical allowance. The systematic part is the
#: known bias of the harmonic kmax = 2 estimator on an Eshelby lobe, bracketed by the two ideal
#: shapes (signed lobe: 0; positive part: -3.3 deg at phi = 65, -2.2 deg at phi = 30, 0 at
#: phi = 0), computed for each row on its own grid and annulus by
#: :func:`mcepm.validation.bias.lobe_bias` and added as [bias_low, bias_high].
THETA_MAX_TOLERANCE_DEG = 2.0

#: theta_sh (degrees): the issue's +-3 deg (statistics and the beta-average of box-quantised band
#: directions). The two-Gaussian fit itself is unbiased on synthetic bands to < 0.3 deg
#: (tests/test_validation_bands.py), so no bias bracket is added.
THETA_SH_TOLERANCE_DEG = 3.0

#: A late-activity persistence (Pearson correlation of two consecutive 0.5 eps_y windows) whose
#: 90% interval lies above this value is called a permanent band: a third of the variance of the
#: late activity map is then shared across windows, where uncorrelated activity gives ~0. It is a
#: description, not a check (the paper reports permanent bands without a number).
PERSISTENCE_THRESHOLD = 0.3

#: The paper's values (Karimi & Barrat): theta_max fit "centred around 52 deg" (Fig. 5b);
#: theta_sh lines at 59 deg in Fig. 3c and "theta_MC = 65 deg off from theta_sh by about 6 deg";
#: phi_r = 40 deg, c_r = 0.5 c, theta_MC = 65 deg (Sec. 4.2); sigma_y ~ 8 c at p = 8 and a peak
#: "around eps ~ eps_y" (Sec. 4).
PAPER = {"theta_max_phi65": 52.0, "theta_sh_phi65": 59.0, "phi_r": 40.0, "c_r": 0.5,
         "theta_mc": 65.0, "sigma_y_p8": 8.0, "peak_strain_p8": 1.0}


@dataclass(frozen=True)
class Case:
    """A physical case of the suite: local friction, dilatancy, preparation override."""

    key: str
    phi_deg: float
    dilatancy: float = 0.0
    stress_spread: float | None = None

    def changes(self) -> dict:
        out = {"material__phi_deg": self.phi_deg, "material__dilatancy": self.dilatancy}
        if self.stress_spread is not None:
            out["preparation__stress_spread"] = self.stress_spread
        return out


PREPEAK_CASES = (
    Case("phi65", 65.0),
    Case("phi30", 30.0),
    Case("phi0", 0.0, stress_spread=0.0),
    Case("phi65_dilatancy0.2", 65.0, 0.2),
)
POSTPEAK_CASES = (Case("phi65", 65.0), Case("phi65_dilatancy0.2", 65.0, 0.2))


@dataclass(frozen=True)
class SuitePreset:
    """Sizes of a validation run (see :data:`PRESETS` for the reasons behind each choice)."""

    name: str
    n: int
    prepeak_betas: tuple[float, ...]
    prepeak_samples: int
    prepeak_strain_frac: float
    postpeak_betas: tuple[float, ...]
    postpeak_samples: int
    postpeak_strain_frac: float
    envelope_pressures: tuple[float, ...] = (4.0, 12.0, 16.0)
    envelope_samples: int = 3
    pressure: float = 8.0
    far_field_n: int = 80
    far_field_sources: int = 8
    n_boot: int = 400
    seed: int = 0

    def replace(self, **changes) -> "SuitePreset":
        return dataclasses.replace(self, **changes)


PRESETS = {
    # quick: about 50 runs at n = 32, ~4 min of CPU (2-3 s per pre-peak run, ~7 s per post-peak run
    # on one core), i.e. 2-3 min on 2 cores. n = 32 is the smallest mesh whose far-field annulus
    # [4h, L/4] still spans a factor 2 in r; four beta values x 2 samples give 8 runs (~3000 events
    # in the pre-peak window) per theta_max case, enough for a ~+-2 deg interval at phi = 65; three
    # beta values x 2 samples after the peak (beta = 0, 15, 30 deg favour different box directions
    # near 58-63 deg); 3 samples per extra pressure for the envelope (the bootstrap needs >= 2).
    # 3 nominal eps_y (about 3.5 measured) reaches the band regime the paper shows at 2.5-3.7.
    "quick": SuitePreset(name="quick", n=32, prepeak_betas=(0.0, 15.0, 30.0, 45.0),
                         prepeak_samples=2, prepeak_strain_frac=1.5,
                         postpeak_betas=(0.0, 15.0, 30.0), postpeak_samples=2,
                         postpeak_strain_frac=3.0, envelope_samples=3, n_boot=400),
    # paper: the paper's n = 80 and 16 samples per pressure, to 4 eps_y; hours of CPU.
    "paper": SuitePreset(name="paper", n=80, prepeak_betas=(0.0, 15.0, 30.0, 45.0),
                         prepeak_samples=4, prepeak_strain_frac=1.5,
                         postpeak_betas=(0.0, 10.0, 20.0, 30.0), postpeak_samples=4,
                         postpeak_strain_frac=4.0, envelope_samples=16, n_boot=1000),
}

#: Row families selectable with ``only`` and the run groups each needs.
FAMILIES = {
    "far_field": (),
    **{f"theta_max_{c.key}": (f"prepeak:{c.key}",) for c in PREPEAK_CASES},
    **{f"theta_sh_{c.key}": (f"postpeak:{c.key}",) for c in POSTPEAK_CASES},
    "stress_strain": ("postpeak:phi65",),
    "envelope": ("postpeak:phi65", "envelope"),
}


@dataclass(frozen=True)
class RunSpec:
    """One planned run: its group and parameters."""

    group: str
    parameters: object  # RunParameters


def _base_parameters(preset: SuitePreset):
    from mcepm.sim.parameters import RunParameters

    return RunParameters().replace(mesh__n=preset.n, loading__pressure=preset.pressure)


def _with_strain(parameters, frac: float):
    from mcepm.sim.parameters import nominal_yield_strain

    eps_y = nominal_yield_strain(parameters.material, parameters.loading)
    return parameters.replace(loading__strain_max=frac * eps_y)


def selected_families(only: Sequence[str] | None) -> list[str]:
    """Validated family names (all if ``only`` is None)."""
    if only is None:
        return list(FAMILIES)
    names = [name.strip() for name in only if name.strip()]
    unknown = [name for name in names if name not in FAMILIES]
    if unknown:
        raise ValueError(f"only: unknown row families {unknown}; choose from {sorted(FAMILIES)}")
    return names


def plan_runs(preset: SuitePreset, only: Sequence[str] | None = None) -> list[RunSpec]:
    """The runs the selected families need (each parameter set once)."""
    groups = {g for fam in selected_families(only) for g in FAMILIES[fam]}
    base = _base_parameters(preset)
    specs: list[RunSpec] = []
    for stage, cases, strain_frac, betas, samples in (
            ("prepeak", PREPEAK_CASES, preset.prepeak_strain_frac, preset.prepeak_betas,
             preset.prepeak_samples),
            ("postpeak", POSTPEAK_CASES, preset.postpeak_strain_frac, preset.postpeak_betas,
             preset.postpeak_samples)):
        for case in cases:
            group = f"{stage}:{case.key}"
            if group not in groups:
                continue
            params = _with_strain(base.replace(**case.changes()), strain_frac)
            seeds = iter(range(preset.seed, preset.seed + len(betas) * samples))
            specs.extend(RunSpec(group, params.replace(loading__beta_deg=beta, seed=next(seeds)))
                         for beta in betas for _ in range(samples))
    if "envelope" in groups:
        for pressure in preset.envelope_pressures:
            params = _with_strain(base.replace(loading__pressure=pressure, material__phi_deg=65.0),
                                  preset.postpeak_strain_frac)
            for k in range(preset.envelope_samples):
                specs.append(RunSpec(f"envelope:p{pressure:g}",
                                     params.replace(seed=preset.seed + k)))
    return specs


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


# --- rows ----------------------------------------------------------------------------------------


def far_field_rows(preset: SuitePreset, rng: np.random.Generator) -> list[Row]:
    """``far_field_{pressure,shear}_{8,12,16}h`` (shear source) and ``far_field_dilation_shear_*``
    (dilation source): mean ring amplitude over source elements, bootstrap over sources."""
    from mcepm.sim.constitutive import ElasticModuli
    from mcepm.sim.elasticity import ElasticProblem
    from mcepm.sim.mesh import build_periodic_mesh
    from mcepm.validation.bootstrap import bootstrap_ci
    from mcepm.validation.far_field import single_inclusion_check

    mesh = build_periodic_mesh(preset.far_field_n, rng=np.random.default_rng([preset.seed, 0]))
    problem = ElasticProblem(mesh, ElasticModuli(mu=1.0, K=2.0))
    rows = []
    for kind, components in (("shear", ("pressure", "shear")), ("dilation", ("shear",))):
        check = single_inclusion_check(preset.far_field_n, seed=preset.seed,
                                       n_sources=preset.far_field_sources, kind=kind,
                                       problem=problem)
        for component in components:
            amps = getattr(check, component)
            for j, r0 in enumerate(check.ring_starts_h):
                values = amps[:, j]
                boot = bootstrap_ci(list(values), lambda s: float(np.mean(s)), rng, n_boot=1000)
                measured = float(np.mean(values))
                prefix = "far_field" if kind == "shear" else "far_field_dilation"
                name = f"{prefix}_{component}_{r0:g}h"
                rows.append(Row(
                    name=name, theory=1.0, measured=measured, ci_low=boot.ci_low,
                    ci_high=boot.ci_high, paper=None, tolerance=FAR_FIELD_TOLERANCE,
                    passed=bool(abs(measured - 1.0) <= FAR_FIELD_TOLERANCE),
                    note=(f"FEM/exact amplitude of {component} on ring "
                          f"[{r0:g}, {r0 + check.width_h:g})h, {kind} source, n = {check.n}, "
                          f"{values.size} source elements, periodic-image sum"),
                    details={"per_source": values.tolist(), "sources": check.sources.tolist(),
                             "psi_deg": check.psi_deg.tolist(), "spread": [float(values.min()),
                                                                            float(values.max())]}))
    return rows


def _deg(value) -> str:
    return "fit fails" if value is None else f"{value:+.2f} deg"


def _reason(measurement) -> str:
    reason = measurement.details.get("reason") if measurement.estimate is None else None
    return f" [not measured: {reason}]" if reason else ""


def _ci(measurement):
    return measurement.ci if measurement.bootstrap is not None else (None, None)


def theta_max_rows(case: Case, analyses: Sequence[RunAnalysis], preset: SuitePreset,
                   settings: AnalysisSettings, rng: np.random.Generator,
                   name: str | None = None) -> list[Row]:
    """``theta_max_<case>`` (far-field harmonic estimator vs theory) and its companions
    ``..._far_gauss``, ``..._paper_estimator``, ``..._paper_window`` (reported, no pass/fail)."""
    from mcepm.theory import theta_max
    from mcepm.validation.bias import LobeBias, lobe_bias

    name = name or f"theta_max_{case.key}"
    theory = theta_max(case.phi_deg, case.dilatancy)
    s = math.sin(math.radians(case.phi_deg)) + case.dilatancy
    if not analyses:
        return [Row(name, theory, None, note="no run available", passed=None,
                    tolerance=THETA_MAX_TOLERANCE_DEG)]
    geom = analyses[0].geometry
    shape = geom.element_map(settings.cells_per_h).shape
    h, l_min = geom.h, min(geom.box)
    far = theta_max_measurement(analyses, rng, settings=settings, estimator="far_field",
                                n_boot=preset.n_boot)
    try:
        bias = lobe_bias(shape, geom.box, s, settings.far_r_min_h * h, settings.far_r_max_l * l_min,
                         estimator="harmonic", kmax=settings.kmax,
                         radial_power=settings.far_radial_power)
    except ValueError:  # annulus empty on this mesh (n too small)
        bias = LobeBias(theory, None, None)
    passed, band = check_within(theory, far.estimate, _ci(far), THETA_MAX_TOLERANCE_DEG,
                                bias_low=bias.low, bias_high=bias.high)
    by_lag = {}
    for lag in settings.lags:
        m = theta_max_measurement(analyses, rng, settings=settings, estimator="far_field", lag=lag,
                                  n_boot=0) if lag else far
        by_lag[lag * settings.bin_width_frac] = m.estimate
    details = dict(far.details, per_beta=far.per_beta, n_runs=far.n_runs,
                   estimator_bias_deg={"signed_lobe": bias.signed, "positive_lobe": bias.positive},
                   theta_by_delta_eps_frac=by_lag, case=dataclasses.asdict(case))
    rows = [Row(name, theory, far.estimate, *_ci(far), paper=PAPER.get(name),
                tolerance=THETA_MAX_TOLERANCE_DEG, passed=passed,
                note=("far-field harmonic kmax=2 fit of connected C(r, d_eps < "
                      f"{settings.bin_width_frac:g} eps_y) on [{settings.far_r_min_h:g}h, "
                      f"L/{1 / settings.far_r_max_l:g}), "
                      f"r^2-weighted, window {list(settings.window_frac)} eps_y, "
                      "beta-pooled loading frame; bias bracket "
                      f"[{bias.low:.2f}, {bias.high:.2f}] deg; "
                      f"{band}{_reason(far)}"),
                details=details)]
    first = theta_max_measurement(analyses, rng, settings=settings, estimator="first_generation",
                                  n_boot=preset.n_boot)
    would, band_first = check_within(theory, first.estimate, _ci(first), THETA_MAX_TOLERANCE_DEG,
                                     bias_low=bias.low, bias_high=bias.high)
    verdict = {True: "would pass", False: "would fail", None: "inconclusive"}[would]
    rows.append(Row(f"{name}_first_generation", theory, first.estimate, *_ci(first), paper=None,
                    tolerance=THETA_MAX_TOLERANCE_DEG, passed=None,
                    note=("diagnostic (added after the first quick run, so not a pass/fail row): "
                          "the same harmonic far-field fit of the trigger -> first-generation map "
                          f"({first.details.get('n_events', 0)} events of "
                          f"{first.details.get('n_avalanches', 0)} avalanches), the response to "
                          "one transformation; expected near theory + positive-lobe bias "
                          f"{_deg(bias.positive)}; "
                          f"{verdict} the same criterion ({band_first}){_reason(first)}"),
                    details=dict(first.details, per_beta=first.per_beta)))
    gauss = theta_max_measurement(analyses, rng, settings=settings, estimator="far_field_gauss",
                                  n_boot=preset.n_boot)
    try:
        gbias = lobe_bias(shape, geom.box, s, settings.far_r_min_h * h,
                          settings.far_r_max_l * l_min, estimator="gaussian",
                          radial_power=settings.far_radial_power, n_bins=settings.c_bins)
    except ValueError:
        gbias = LobeBias(theory, None, None)
    rows.append(Row(f"{name}_far_gauss", theory, gauss.estimate, *_ci(gauss), paper=None,
                    tolerance=None, passed=None,
                    note=("secondary far-field estimator (Gaussian fit of the symmetrised "
                          f"r^2-weighted C(theta)); ideal-lobe bias: signed {_deg(gbias.signed)}, "
                          f"positive part {_deg(gbias.positive)}; not a pass/fail check"
                          f"{_reason(gauss)}"),
                    details=dict(gauss.details, per_beta=gauss.per_beta)))
    paper = theta_max_measurement(analyses, rng, settings=settings, estimator="paper",
                                  n_boot=preset.n_boot)
    rows.append(Row(f"{name}_paper_estimator", theory, paper.estimate, *_ci(paper),
                    paper=PAPER.get(name), tolerance=None, passed=None,
                    note=("the paper's estimator: Gaussian fit of raw C(theta) on r < L/16 "
                          f"(= {settings.paper_r_max_l * l_min / h:.3g} h here); near field, "
                          "reported next to the paper, not compared with the far-field theory"
                          f"{_reason(paper)}"),
                    details=dict(paper.details, per_beta=paper.per_beta)))
    for window in settings.extra_windows:
        extra = theta_max_measurement(analyses, rng, settings=settings, estimator="far_field",
                                      window=window, n_boot=preset.n_boot)
        label = ("paper_window" if tuple(window) == (0.25, 0.7)
                 else f"window{window[0]:g}_{window[1]:g}")
        rows.append(Row(f"{name}_{label}", theory, extra.estimate, *_ci(extra),
                        paper=PAPER.get(name), tolerance=None, passed=None,
                        note=(f"far-field estimator in the paper's window {list(window)} eps_y "
                              f"({extra.details.get('n_pairs', 0)} event pairs): the suite's "
                              f"window is {list(settings.window_frac)} because this model's "
                              f"activity before 0.7 eps_y is sparse{_reason(extra)}"),
                        details=dict(extra.details, per_beta=extra.per_beta)))
    return rows


def theta_sh_rows(case: Case, analyses: Sequence[RunAnalysis], preset: SuitePreset,
                  settings: AnalysisSettings, rng: np.random.Generator,
                  name: str | None = None) -> list[Row]:
    """``theta_sh_<case>`` (vs theory, tolerance 3 deg) and ``permanent_band_<case>``."""
    from mcepm.theory import theta_sh

    name = name or f"theta_sh_{case.key}"
    band_name = name.replace("theta_sh", "permanent_band", 1)
    theory = theta_sh(case.phi_deg, case.dilatancy)
    if not analyses:
        return [Row(name, theory, None, note="no run available", tolerance=THETA_SH_TOLERANCE_DEG)]
    m = theta_sh_measurement(analyses, rng, settings=settings, n_boot=preset.n_boot)
    passed, band = check_within(theory, m.estimate, _ci(m), THETA_SH_TOLERANCE_DEG)
    versus = theta_sh_versus_strain(analyses, settings=settings)
    rows = [Row(name, theory, m.estimate, *_ci(m), paper=PAPER.get(name),
                tolerance=THETA_SH_TOLERANCE_DEG, passed=passed,
                note=("two-Gaussian fit (45-135 deg) of mirror-symmetrised, beta-averaged "
                      f"S(theta) on [{settings.s_r_min_h:g}h, L/{1 / settings.s_r_max_l:g}), "
                      "windows "
                      f"{m.details.get('windows_frac')} eps_y (width {settings.s_width_frac:g}); "
                      f"{band}{_reason(m)}"),
                details=dict(m.details, per_beta=m.per_beta, n_runs=m.n_runs,
                             theta_sh_versus_strain=versus, case=dataclasses.asdict(case)))]
    values = [a.persistence for a in analyses if a.persistence is not None]
    if values:
        mean, boot = mean_with_ci(values, rng)
        ci = (boot.ci_low, boot.ci_high) if boot is not None else (None, None)
        formed = None if ci[0] is None else bool(ci[0] > PERSISTENCE_THRESHOLD)
        verdict = {True: "yes", False: "no", None: "undetermined (no interval)"}[formed]
        rows.append(Row(band_name, None, mean, *ci, paper=None, tolerance=None, passed=None,
                        note=(f"late-activity persistence (corr. of windows 0.5 eps_y apart); "
                              f"permanent band formed: {verdict} (criterion: 90% CI above "
                              f"{PERSISTENCE_THRESHOLD:g}); the paper reports permanent "
                              "bands at phi = 65"),
                        details={"per_run": values, "band_formed": formed}))
    return rows


def stress_strain_rows(analyses: Sequence[RunAnalysis], rng: np.random.Generator,
                       pressure: float = 8.0) -> list[Row]:
    """``sigma_y_p8`` and ``peak_strain_p8`` (peak strain in units of the measured eps_y)."""
    tag = f"p{pressure:g}"
    if not analyses:
        return []
    rows = []
    for key, name, note in (
        ("sigma_peak", f"sigma_y_{tag}", "mean peak shear stress sigma_y / c (no theory value: "
                                         "compared with the paper's ~8)"),
        ("peak_strain_over_eps_y", f"peak_strain_{tag}",
         "strain at the peak in units of eps_y = sigma_y / (2 mu) (paper: peak 'around eps_y')"),
    ):
        values = [getattr(a.summary, key) for a in analyses]
        mean, boot = mean_with_ci(values, rng)
        ci = (boot.ci_low, boot.ci_high) if boot is not None else (None, None)
        rows.append(Row(name, None, mean, *ci, paper=PAPER.get(name), passed=None, note=note,
                        details={"per_run": values, "n_runs": len(values)}))
    return rows


def envelope_rows(analyses: Sequence[RunAnalysis], rng: np.random.Generator,
                  n_boot: int) -> list[Row]:
    """``phi_r``, ``c_r``, ``theta_mc`` from a linear Mohr-Coulomb fit of (p_r, sigma_r)."""
    from mcepm.theory import theta_mc
    from mcepm.validation.envelope import envelope_with_ci
    from mcepm.validation.errors import FitFailedError

    pressures = [a.summary.pressure for a in analyses]
    counts = {p: pressures.count(p) for p in set(pressures)}
    if len(counts) < 2 or min(counts.values()) < 2:
        return [Row(name, None, None, paper=PAPER[name],
                    note="needs >= 2 pressures with >= 2 samples each")
                for name in ("phi_r", "c_r", "theta_mc")]
    p_r = [a.summary.p_r for a in analyses]
    sigma_r = [a.summary.sigma_r for a in analyses]
    per_pressure = {f"{p:g}": {"sigma_r": float(np.mean([s for q, s in zip(pressures, sigma_r)
                                                         if q == p])),
                               "p_r": float(np.mean([s for q, s in zip(pressures, p_r) if q == p])),
                               "sigma_peak": float(np.mean([a.summary.sigma_peak for a in analyses
                                                            if a.summary.pressure == p])),
                               "n": counts[p]}
                    for p in sorted(counts)}
    # bootstrap strata: the nominal pressures; abscissa: the measured (strain-averaged) p_r
    try:
        result = envelope_with_ci(p_r, sigma_r, rng, groups=pressures, n_boot=n_boot)
    except FitFailedError as error:
        return [Row(name, None, None, paper=PAPER[name], note=f"envelope fit failed: {error}")
                for name in ("phi_r", "c_r", "theta_mc")]
    residual = ("residual sigma_r = strain average of sigma over the last quarter of each run; "
                "linear fit sigma_r = p sin(phi_r) + c_r cos(phi_r) over "
                f"{len(analyses)} runs at p = {sorted(counts)}; no theory value")
    details = {"per_pressure": per_pressure, "slope": result.fit.slope,
               "intercept": result.fit.intercept}
    return [
        Row("phi_r", None, result.fit.phi_r_deg, result.phi_r.ci_low, result.phi_r.ci_high,
            paper=PAPER["phi_r"], note=residual, details=details),
        Row("c_r", None, result.fit.c_r, result.c_r.ci_low, result.c_r.ci_high,
            paper=PAPER["c_r"], note="macroscopic cohesion from the same fit (units of c)"),
        Row("theta_mc", None, theta_mc(result.fit.phi_r_deg), result.theta_mc.ci_low,
            result.theta_mc.ci_high, paper=PAPER["theta_mc"],
            note="theta_MC = 45 + phi_r/2 (mcepm.theory.theta_mc) of the measured phi_r; the "
                 "paper's point is that it differs from theta_sh"),
    ]


@dataclass
class SuiteResult:
    """Rows of a suite run plus what produced them."""

    rows: list
    preset: SuitePreset
    runtime_s: float
    n_runs: int
    errors: list


def run_suite(preset: str | SuitePreset = "quick", workdir: str | Path = "mcepm-validate", *,
              workers: int = 2, only: Sequence[str] | None = None,
              settings: AnalysisSettings = AnalysisSettings(),
              log: Callable[[str], None] | None = None) -> SuiteResult:
    """Plan, run (cached), analyse and tabulate; see the module docstring."""
    start = time.monotonic()
    if isinstance(preset, str):
        if preset not in PRESETS:
            raise ValueError(f"preset must be one of {sorted(PRESETS)}, got {preset!r}")
        preset = PRESETS[preset]
    families = selected_families(only)
    specs = plan_runs(preset, families)
    log = log or (lambda message: print(message, file=sys.stderr, flush=True))
    log(f"mcepm validate: preset {preset.name}, {len(specs)} runs (n = {preset.n}), "
        f"work folder {workdir}, {workers} worker(s)")
    groups, errors = execute(specs, workdir, workers=workers, settings=settings, log=log)
    rng = np.random.default_rng([preset.seed, 11])
    rows: list[Row] = []
    if "far_field" in families:
        rows += far_field_rows(preset, rng)
    for case in PREPEAK_CASES:
        if f"theta_max_{case.key}" in families:
            runs = groups.get(f"prepeak:{case.key}", [])
            rows += theta_max_rows(case, runs, preset, settings, rng)
    for case in POSTPEAK_CASES:
        if f"theta_sh_{case.key}" in families:
            runs = groups.get(f"postpeak:{case.key}", [])
            rows += theta_sh_rows(case, runs, preset, settings, rng)
    if "stress_strain" in families:
        rows += stress_strain_rows(groups.get("postpeak:phi65", []), rng, preset.pressure)
    if "envelope" in families:
        env = list(groups.get("postpeak:phi65", []))
        for pressure in preset.envelope_pressures:
            env += groups.get(f"envelope:p{pressure:g}", [])
        rows += envelope_rows(env, rng, preset.n_boot)
    return SuiteResult(rows=rows, preset=preset, runtime_s=time.monotonic() - start,
                       n_runs=len(specs), errors=errors)


__all__ = [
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
    "far_field_rows",
    "plan_runs",
    "run_suite",
    "stress_strain_rows",
    "theta_max_rows",
    "theta_sh_rows",
]
