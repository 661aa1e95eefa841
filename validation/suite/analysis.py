"""Analyse any set of runs (run files or :class:`mcepm.Run` objects) into typed measurements.

:func:`analyse_runs` groups runs by physical case (friction, dilatancy, pressure, resolution, box;
loading angles pooled), reduces each run (:func:`mcepm.validation.observables.analyse_run`) and
measures, per case, theta_max (two-time correlations before the peak), theta_sh (S(theta) late),
the stress-strain summary and, over the pressures of a (friction, dilatancy, size) group, the
Mohr-Coulomb envelope. Each measurement is a :class:`~mcepm.validation.suite.report.Row` with its
estimate, 90 % bootstrap interval and details (per-beta values where there are several angles);
:class:`Analysis` holds them by case, so code reads ``analysis.cases[0].theta_sh.measured``
instead of picking rows by name. ``mcepm analyze`` and ``mcepm.analyse`` are this function.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcepm.validation.suite.report import Row, format_table, rows_frame


def _case_key(phi_deg: float, dilatancy: float) -> str:
    key = f"phi{phi_deg:g}"
    if dilatancy:
        key += f"_dilatancy{dilatancy:g}"
    return key


@dataclass(frozen=True)
class CaseAnalysis:
    """The measurements of one physical case (loading angles pooled).

    Attributes
    ----------
    phi_deg, dilatancy, pressure : float
    n : int
        Mesh resolution (elements across the box or sample width).
    runs : tuple of str
        Labels of the runs in the case.
    theta_max_rows, theta_sh_rows : tuple of Row
        The theta_max measurement (far-field estimator) and its companions (other estimators,
        first generation), the theta_sh measurement and its companions (plastic-field band, band
        flow rotation, permanent band); empty when no run reached the window the estimator needs
        (pre-peak two-time maps, late S(r) windows).
    stress_strain : tuple of Row
        Peak and residual stresses, yield strain, ...
        (:func:`mcepm.validation.suite.stress_strain_rows`).
    """

    phi_deg: float
    dilatancy: float
    pressure: float
    n: int
    runs: tuple
    theta_max_rows: tuple
    theta_sh_rows: tuple
    stress_strain: tuple

    @property
    def theta_max(self) -> Row | None:
        """The theta_max measurement (estimate, interval, per-beta details), or None."""
        return self.theta_max_rows[0] if self.theta_max_rows else None

    @property
    def theta_sh(self) -> Row | None:
        """The theta_sh measurement (estimate, interval, per-beta details), or None."""
        return self.theta_sh_rows[0] if self.theta_sh_rows else None

    @property
    def rows(self) -> tuple:
        """Every row of the case, in table order."""
        return self.theta_max_rows + self.theta_sh_rows + self.stress_strain


@dataclass(frozen=True)
class EnvelopeAnalysis:
    """The Mohr-Coulomb envelope over the pressures of one (friction, dilatancy, size) group:
    rows ``phi_r``, ``c_r``, ``theta_mc`` (and the peak envelope's) with intervals."""

    phi_deg: float
    dilatancy: float
    n: int
    pressures: tuple
    rows: tuple


@dataclass(frozen=True)
class Analysis:
    """What :func:`analyse_runs` measured: per case, per envelope, and one summary per run
    (peak, yield strain, residual, persistence, ...: plain dicts, one per input run)."""

    cases: tuple
    envelopes: tuple
    summaries: tuple

    @property
    def rows(self) -> tuple:
        """All rows: every case's, then every envelope's."""
        return tuple(r for c in self.cases for r in c.rows) + tuple(
            r for e in self.envelopes for r in e.rows
        )

    def table(self) -> str:
        """The rows as the text table ``mcepm analyze`` prints."""
        return format_table(list(self.rows))

    def to_frame(self):
        """The rows as a pandas DataFrame (one row per measurement; pandas must be installed)."""
        return rows_frame([r.as_dict() for r in self.rows], "Analysis.to_frame")


def _as_run(item):
    """A run object with ``parameters``, ``records``, ``mesh`` from a path or a run; its label."""
    if isinstance(item, (str, Path)):
        from mcepm.sim.run_file import read_run

        path = Path(item)
        run = read_run(path)  # ValueError naming path: missing, a folder, not a run file, damaged
        if not run.complete:
            raise ValueError(
                f"{path}: not a complete run (status {run.attributes.get('status')!r})"
            )
        return run, path.name
    if not all(hasattr(item, name) for name in ("parameters", "records", "mesh")):
        raise TypeError(f"runs must be run files or mcepm.Run objects, got {type(item).__name__}")
    path = getattr(item, "path", None)
    label = path.name if path is not None else f"seed{item.parameters.seed}"
    return item, label


def analyse_runs(
    runs: Sequence,
    *,
    n_boot: int = 400,
    seed: int = 0,
    settings=None,
    angle_pressures: Sequence[float] | None = None,
) -> Analysis:
    """Measure ``runs`` (paths of complete run files and/or :class:`mcepm.Run` objects, periodic
    cell or biaxial sample) by case; a biaxial case's angles on its measurement window's annuli
    (``settings.for_window()``, as the suite's biaxial rows); bootstrap intervals with
    ``n_boot`` resamples from ``default_rng([seed, 13])``.
    ``settings``: :class:`~mcepm.validation.observables.AnalysisSettings` (default: the suite's).
    ``angle_pressures``: measure theta_max and theta_sh only for the cases at these pressures
    (default: every case; the envelope always uses every run).
    ValueError for an empty list, a missing or incomplete run file; TypeError for other objects."""
    from mcepm.validation.observables.run_analysis import AnalysisSettings, analyse_run
    from mcepm.validation.suite.ledger import profile_settings
    from mcepm.validation.suite.plan import Case, SuitePreset
    from mcepm.validation.suite.rows_angles import theta_max_rows, theta_sh_rows
    from mcepm.validation.suite.rows_material import envelope_rows, stress_strain_rows

    if isinstance(runs, (str, Path)) or not hasattr(runs, "__len__"):
        runs = [runs]
    if len(runs) == 0:
        raise ValueError("runs must name at least one run")
    for name, value, low in (("n_boot", n_boot, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {value!r}")
    settings = AnalysisSettings() if settings is None else settings
    analyses = []
    for item in runs:
        run, label = _as_run(item)
        analyses.append(analyse_run(run, settings, label=label))
    rng = np.random.default_rng([seed, 13])
    groups: dict = {}
    for a in analyses:
        c = a.case
        groups.setdefault(
            (c["phi_deg"], c["dilatancy"], c["pressure"], c["n"], a.geometry.box), []
        ).append(a)
    # the suite's row builders take a plan; only its bootstrap size matters here
    preset = SuitePreset(
        name="analyze",
        n=0,
        prepeak_betas=(),
        prepeak_samples=0,
        prepeak_strain_frac=0.0,
        postpeak_betas=(),
        postpeak_samples=0,
        postpeak_strain_frac=0.0,
        n_boot=n_boot,
    )
    window = tuple(settings.window_frac)
    cases = []
    for (phi, dilatancy, pressure, n, _), members in groups.items():
        key = _case_key(phi, dilatancy)
        suffix = f"_p{pressure:g}_n{n}"
        case = Case(key, phi, dilatancy)
        theta_max, theta_sh = [], []
        angles = angle_pressures is None or pressure in angle_pressures
        # a biaxial run's rows read its measurement window's annulus, as the suite's biaxial rows
        row_settings = profile_settings(members[0].parameters, settings)
        if angles and any(k[0] == window for a in members for k in a.c_maps):
            theta_max = theta_max_rows(
                case, members, preset, row_settings, rng, name=f"theta_max_{key}{suffix}"
            )
        if angles and any(c >= settings.late_min_frac for a in members for c in a.s_maps):
            theta_sh = theta_sh_rows(
                case, members, preset, row_settings, rng, name=f"theta_sh_{key}{suffix}"
            )
        curve = []
        for row in stress_strain_rows(members, rng, pressure):
            row.name = f"{row.name}_{key}_n{n}"
            row.paper = None
            curve.append(row)
        cases.append(
            CaseAnalysis(
                phi,
                dilatancy,
                pressure,
                n,
                tuple(a.label for a in members),
                tuple(theta_max),
                tuple(theta_sh),
                tuple(curve),
            )
        )
    by_envelope: dict = {}
    for (phi, dilatancy, _pressure, n, box), members in groups.items():
        by_envelope.setdefault((phi, dilatancy, n, box), []).extend(members)
    envelopes = []
    for (phi, dilatancy, n, _), members in by_envelope.items():
        pressures = tuple(sorted({a.summary.pressure for a in members}))
        if len(pressures) >= 2:
            rows = []
            for row in envelope_rows(members, rng, n_boot):
                row.name = f"{row.name}_{_case_key(phi, dilatancy)}_n{n}"
                rows.append(row)
            envelopes.append(EnvelopeAnalysis(phi, dilatancy, n, pressures, tuple(rows)))
    summaries = tuple(
        {
            "run": a.label,
            "beta_deg": a.beta_deg,
            "seed": a.parameters["seed"],
            **a.case,
            **a.summary.as_dict(),
            "persistence": a.persistence,
            "prepeak_window_events": a.c_counts.get(window, (0, 0, 0, 0))[2],
        }
        for a in analyses
    )
    return Analysis(tuple(cases), tuple(envelopes), summaries)


def calibrate(runs: Sequence, *, n_boot: int = 400, seed: int = 0, provenance: dict | None = None):
    """Measure the calibration runs ``runs`` (run-file paths or :class:`mcepm.Run` objects of the
    periodic cell; :mod:`mcepm.validation.inverse.calibration`) and tabulate them: the
    :class:`~mcepm.validation.inverse.calibration.CalibrationTable` of :func:`analyse_runs` at the
    calibration's angle pressure. ``provenance``: extra entries for the table's record (the spec's
    hash, the runs' hashes). ValueError for an empty list or a missing run."""
    from mcepm.validation.inverse.calibration import ANGLE_PRESSURE, calibration_from_analysis

    analysis = analyse_runs(runs, n_boot=n_boot, seed=seed, angle_pressures=(ANGLE_PRESSURE,))
    return calibration_from_analysis(analysis, n_boot=n_boot, seed=seed, provenance=provenance)


__all__ = ["calibrate", "Analysis", "CaseAnalysis", "EnvelopeAnalysis", "analyse_runs"]
