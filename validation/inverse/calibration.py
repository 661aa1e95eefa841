"""The model's own map from local to macroscopic parameters (docs/inverse.md).

A calibration sweep (``examples/calibration.toml``: local friction angle phi x dilatancy d x four
pressures x seeds, periodic cell at the quick size) is reduced by :func:`calibrate` to one
:class:`CalibrationPoint` per ``(phi, d)``: the residual Mohr-Coulomb envelope over the pressures
(``phi_r``, ``c_r``, from :func:`mcepm.analyse`'s envelope rows: linear fit of the residual
``(p, sigma)``, bootstrap over runs) and the angles theta_max and theta_sh of the runs at the
pressure :data:`ANGLE_PRESSURE` (the validation suite's estimators; ``None`` where an estimator
fails on so few runs). The table (:class:`CalibrationTable`) records the commit that reduced it,
the spec's SHA-256 and the runs' parameter hashes; ``mcepm calibrate`` writes it (atomically).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mcepm.common.input_files import read_text

#: Pressure (units of the mean cohesion) whose runs give a point's angles: the paper's p = 8.
ANGLE_PRESSURE = 8.0


@dataclass(frozen=True)
class CalibrationPoint:
    """One ``(phi_deg, dilatancy)`` of the sweep. Angles in degrees from the extension axis;
    ``*_ci`` are 90 % bootstrap intervals ``(low, high)`` over runs (``(None, None)`` when there
    is none); ``c_r`` in units of the mean cohesion."""

    phi_deg: float
    dilatancy: float
    n: int
    pressures: tuple
    n_runs: int
    phi_r_deg: float | None
    phi_r_ci: tuple
    c_r: float | None
    c_r_ci: tuple
    theta_max_deg: float | None
    theta_max_ci: tuple
    theta_sh_deg: float | None
    theta_sh_ci: tuple


@dataclass(frozen=True)
class CalibrationTable:
    """The reduced calibration: its points sorted by ``(phi, d)`` and its provenance (package
    version, commit, spec SHA-256, parameter hashes of the runs, bootstrap settings)."""

    points: tuple
    provenance: dict

    def to_dict(self) -> dict:
        """A JSON-ready dict (:meth:`from_dict` reads it back)."""
        return {
            "provenance": self.provenance,
            "points": [dataclasses.asdict(point) for point in self.points],
        }

    @classmethod
    def from_dict(cls, data: dict) -> "CalibrationTable":
        """The table of :meth:`to_dict`'s dict; ValueError naming what is missing."""
        try:
            points = tuple(
                CalibrationPoint(
                    **{
                        **p,
                        **{
                            k: tuple(p[k])
                            for k in (
                                "pressures",
                                "phi_r_ci",
                                "c_r_ci",
                                "theta_max_ci",
                                "theta_sh_ci",
                            )
                        },
                    }
                )
                for p in data["points"]
            )
            return cls(points, dict(data["provenance"]))
        except (KeyError, TypeError) as error:
            raise ValueError(f"not a calibration table: {error}") from None


def _row(rows: Sequence, prefix: str):
    return next((row for row in rows if row.name.startswith(prefix)), None)


def _value(row):
    return (None, (None, None)) if row is None else (row.measured, (row.ci_low, row.ci_high))


def calibration_from_analysis(
    analysis, *, n_boot: int, seed: int, provenance: dict | None = None
) -> CalibrationTable:
    """The calibration table of the measured calibration runs ``analysis`` (an
    :class:`~mcepm.validation.suite.analysis.Analysis` of periodic-cell runs at the module's
    pressures; see the module docstring): per ``(phi, d)`` its envelope's ``phi_r``, ``c_r`` and
    the angles at :data:`ANGLE_PRESSURE`. ``n_boot`` and ``seed`` are the analysis' bootstrap
    settings (recorded), ``provenance`` extra entries for the table's record (the spec's hash, the
    runs' hashes). :func:`mcepm.validation.suite.analysis.calibrate` measures and tabulates in
    one call."""
    from mcepm.common.provenance import git_revision, package_version

    cases = {(c.phi_deg, c.dilatancy): c for c in analysis.cases if c.pressure == ANGLE_PRESSURE}
    points = []
    for envelope in analysis.envelopes:
        key = (envelope.phi_deg, envelope.dilatancy)
        phi_r, phi_r_ci = _value(_row(envelope.rows, "phi_r_"))
        c_r, c_r_ci = _value(_row(envelope.rows, "c_r_"))
        case = cases.get(key)
        theta_max, theta_max_ci = _value(case.theta_max if case is not None else None)
        theta_sh, theta_sh_ci = _value(case.theta_sh if case is not None else None)
        n_runs = sum(
            1
            for s in analysis.summaries
            if (s["phi_deg"], s["dilatancy"]) == key and s["n"] == envelope.n
        )
        points.append(
            CalibrationPoint(
                envelope.phi_deg,
                envelope.dilatancy,
                envelope.n,
                tuple(envelope.pressures),
                n_runs,
                phi_r,
                phi_r_ci,
                c_r,
                c_r_ci,
                theta_max,
                theta_max_ci,
                theta_sh,
                theta_sh_ci,
            )
        )
    points.sort(key=lambda p: (p.phi_deg, p.dilatancy, p.n))
    record = {
        "package_version": package_version(),
        "git_revision": git_revision(),
        "n_boot": n_boot,
        "bootstrap_seed": seed,
        "angle_pressure": ANGLE_PRESSURE,
        **(provenance or {}),
    }
    return CalibrationTable(tuple(points), record)


def sweep_run_files(spec_path: str | Path, sweep_folder: str | Path) -> tuple[list[Path], dict]:
    """The run files of the sweep spec ``spec_path`` in ``sweep_folder`` and the provenance of
    that set (spec SHA-256, run hashes); ValueError naming how many are missing or incomplete."""
    from mcepm.sim.simulation import parameters_hash
    from mcepm.sweep import load_spec

    spec_path, sweep_folder = Path(spec_path), Path(sweep_folder)
    if not sweep_folder.is_dir():
        raise ValueError(f"sweep folder {sweep_folder} does not exist")
    runs = load_spec(spec_path).runs()
    hashes = [parameters_hash(run.parameters) for run in runs]
    paths = [sweep_folder / f"run-{h}.h5" for h in hashes]
    missing = [p.name for p in paths if not p.is_file()]
    if missing:
        raise ValueError(
            f"{len(missing)} of the {len(paths)} runs of {spec_path} are missing in "
            f"{sweep_folder} (e.g. {missing[0]}): run the sweep first "
            f"(mcepm sweep {spec_path} --out {sweep_folder})"
        )
    digest = hashlib.sha256(spec_path.read_bytes()).hexdigest()
    provenance = {"spec": spec_path.name, "spec_sha256": digest, "run_hashes": hashes}
    geometries = sorted({run.parameters.mesh.geometry for run in runs})
    if len(geometries) == 1:  # the table is of that geometry (mcepm infer checks it)
        provenance["geometry"] = geometries[0]
    return paths, provenance


def write_table(table: CalibrationTable, path: str | Path) -> Path:
    """Write ``table`` as JSON to ``path`` atomically (complete or not at all)."""
    from mcepm.common.atomic import atomic_output_path

    path = Path(path)
    with atomic_output_path(path) as temporary:
        temporary.write_text(json.dumps(table.to_dict(), indent=1, sort_keys=True) + "\n")
    return path


#: The calibration table shipped with the package for each geometry: the quick-size sweeps of
#: ``examples/calibration.toml`` (periodic cell) and ``examples/calibration_biaxial.toml``
#: (biaxial sample), in ``mcepm/validation/calibration/``. Each records its geometry in its
#: provenance (added to both files on 2026-12-25, when tables began to record it; nothing else
#: in them changed).
PACKAGED_TABLES = {
    "periodic": "calibration_quick.json",
    "biaxial": "calibration_biaxial_quick.json",
}


def load_table(path: str | Path | None = None, *, geometry: str = "periodic") -> CalibrationTable:
    """A calibration table from ``path``, or the one shipped with the package for ``geometry``
    (:data:`PACKAGED_TABLES`). ValueError if it cannot be read, if ``geometry`` is not one of
    :data:`PACKAGED_TABLES`, or if the table records another geometry
    (:func:`check_table_geometry`)."""
    from importlib import resources

    if geometry not in PACKAGED_TABLES:
        raise ValueError(f"geometry must be one of {tuple(PACKAGED_TABLES)}, got {geometry!r}")
    if path is None:
        text = (
            resources.files("mcepm.validation")
            .joinpath("calibration", PACKAGED_TABLES[geometry])
            .read_text()
        )
        where = f"the packaged calibration table of the {geometry} geometry"
    else:
        text, where = read_text(path, what="calibration table"), f"calibration table {path}"
    try:
        table = CalibrationTable.from_dict(json.loads(text))
    except json.JSONDecodeError as error:
        raise ValueError(f"{where}: not JSON ({error})") from None
    check_table_geometry(table, geometry, where=where)
    return table


def check_table_geometry(
    table: CalibrationTable, geometry: str, *, where: str = "the calibration table"
) -> None:
    """ValueError when ``table`` records the geometry of its runs (``provenance["geometry"]``,
    written by :func:`sweep_run_files` since 2026-12-25) and it is not ``geometry``: the angles
    and ``phi_r`` of the periodic cell and of the biaxial sample differ, so a table answers for
    its own geometry only. A table without the record is taken as ``geometry``'s."""
    recorded = table.provenance.get("geometry")
    if recorded is not None and recorded != geometry:
        raise ValueError(
            f"{where} was made in the {recorded} geometry, not the {geometry} one: give "
            f"geometry={recorded!r} (--geometry {recorded}), or a table of {geometry} runs"
        )


__all__ = [
    "ANGLE_PRESSURE",
    "CalibrationPoint",
    "CalibrationTable",
    "PACKAGED_TABLES",
    "calibration_from_analysis",
    "check_table_geometry",
    "load_table",
    "sweep_run_files",
    "write_table",
]
