"""A run ledger: reduced, committed analyses of single runs, so that a study can span machines.

A study's runs may take longer than the machine that makes them lasts, and nothing but the
repository outlives that machine: run files (tens of MB each at N = 80) and their checkpoints do
not. A :class:`LedgerEntry` is what the rows that read only a run's stress-strain summary, its band
and the *annulus profiles* of its S maps need of one run: a few kB of JSON, exact to the last bit
(floats are written by ``repr``), with the run's parameters, the analysis settings and the
provenance of both the run file and the reduction. :class:`RunLedger` is a folder of them, one file
per run and settings (``run-<parameters_hash>-a<settings digest>.json``), written atomically.

Which rows can be made from entries (:data:`LEDGER_FAMILIES`): the theta_sh rows of the periodic
cell and of the biaxial sample (with their plastic-field, persistence and flow-rotation companions:
:mod:`mcepm.validation.observables.theta_sh` pools stored profiles as it pools maps), the
stress-strain and envelope rows (the summaries) and the theory-only far-field row. The theta_max
rows and those built on them need the runs' two-time maps and are not ledgered: a suite run with a
ledger refuses them. ``mcepm validate --ledger DIR`` (:func:`mcepm.validation.suite.run_suite`)
takes every planned run that has an entry from the ledger, runs the others, adds their entries, and
makes all its rows from entries, so the table does not depend on when, or on which machine, each
run was made.

An entry is checked when it is read (:func:`check_document`: a JSON object with every key, each of
its type, every number finite); one that fails -- cut short, hand-edited, another program's -- is
never used: like a damaged run file it is moved aside to ``*.corrupt-<timestamp>`` (a warning
names it) and its run is analysed again. What the rows need of a run that is not in the ledger yet
(:func:`check_ledgerable`: its S maps must have a profile on the settings' annulus, which a mesh
too coarse for the settings' bins does not give) is checked before the first run.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import types
import warnings
from pathlib import Path

import numpy as np

from mcepm.validation.observables.activity import LedgerGeometry
from mcepm.validation.observables.band_flow import BandMode
from mcepm.validation.observables.run_analysis import AnalysisSettings, RunAnalysis
from mcepm.validation.observables.stress_strain import StressStrainSummary
from mcepm.validation.observables.theta_sh import StructureProfile, map_profile

FORMAT = "mcepm-ledger-entry"
FORMAT_VERSION = 1

#: Row families whose rows are made from ledger entries alone.
LEDGER_FAMILIES = frozenset(
    {
        "far_field",
        "stress_strain",
        "envelope",
        "theta_sh_phi65",
        "theta_sh_phi65_dilatancy0.2",
        "theta_sh_phi30",
        "theta_sh_biaxial_phi65",
        "theta_sh_biaxial_phi30",
        "phi_r_biaxial",
    }
)


def settings_digest(settings: AnalysisSettings) -> str:
    """12 hex digits of the sha256 of the settings (sorted JSON): part of an entry's file name."""
    text = json.dumps(dataclasses.asdict(settings), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def run_backend(parameters: dict) -> str:
    """The response backend of a run's parameters (a dict): ``"exact"`` unless
    ``dynamics.response_backend`` says otherwise."""
    return str(parameters.get("dynamics", {}).get("response_backend", "exact"))


def profile_settings(parameters: dict, settings: AnalysisSettings) -> AnalysisSettings:
    """The settings whose annulus the rows use for a run: a biaxial run's rows read its window
    (:meth:`AnalysisSettings.for_window`), a periodic run's the settings as they are."""
    biaxial = parameters.get("mesh", {}).get("geometry") == "biaxial"
    return settings.for_window() if biaxial else settings


@dataclasses.dataclass(frozen=True, eq=False)
class LedgerEntry:
    """One run reduced to what the ledger's rows read (attributes named as in RunAnalysis).

    ``s_profiles``: ``eps_c -> StructureProfile`` of every S window of the run, on the annulus of
    :func:`profile_settings`; ``settings``: the AnalysisSettings of the reduction (as a dict);
    ``provenance``: ``{"run": the run file's provenance attributes, "analysis": the reduction's}``.
    """

    run: str
    label: str
    parameters: dict
    settings: dict
    geometry: LedgerGeometry
    summary: StressStrainSummary
    eps_y: float
    s_counts: dict
    s_profiles: dict
    persistence: float | None
    band: BandMode | None
    flow_rotation_deg: float | None
    band_angle_deg: float | None
    provenance: dict

    # read through ``geometry`` and ``parameters`` as RunAnalysis reads them: one definition each
    beta_deg = RunAnalysis.beta_deg
    grid_key = RunAnalysis.grid_key
    case = RunAnalysis.case

    @classmethod
    def from_analysis(
        cls, analysis: RunAnalysis, settings: AnalysisSettings, run_provenance: dict
    ) -> "LedgerEntry":
        """Reduce ``analysis`` (made with ``settings``); ``run_provenance``: the attributes of its
        run file (:func:`run_file_provenance`)."""
        from mcepm.common import provenance

        geometry = analysis.geometry
        use = profile_settings(analysis.parameters, settings)
        try:
            profiles = {
                float(c): map_profile(corr, geometry.beta_deg, geometry.h, min(geometry.box), use)
                for c, corr in analysis.s_maps.items()
            }
        except ValueError as error:  # the annulus itself, the same for every run of this size
            raise ValueError(
                f"{analysis.label}: its S maps have no profile on the settings' annulus, so it "
                f"cannot be ledgered ({error})"
            ) from None
        own = provenance()
        return cls(
            run=Path(analysis.label).stem,
            label=analysis.label,
            parameters=analysis.parameters,
            settings=dataclasses.asdict(settings),
            geometry=LedgerGeometry(
                tuple(float(v) for v in geometry.box),
                int(geometry.n),
                float(geometry.beta_deg),
                None if geometry.spacing is None else float(geometry.spacing),
            ),
            summary=analysis.summary,
            eps_y=float(analysis.eps_y),
            s_counts={float(c): int(v) for c, v in analysis.s_counts.items()},
            s_profiles=profiles,
            persistence=analysis.persistence,
            band=analysis.band,
            flow_rotation_deg=analysis.flow_rotation_deg,
            band_angle_deg=analysis.band_angle_deg,
            provenance={
                "run": dict(run_provenance),
                "analysis": {k: own[k] for k in ("mcepm_version", "git_revision", "created_utc")},
            },
        )

    def to_dict(self) -> dict:
        """The JSON document (profiles as lists; every float as Python writes it, exactly)."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "run": self.run,
            "label": self.label,
            "parameters": self.parameters,
            "settings": self.settings,
            "geometry": dataclasses.asdict(self.geometry),
            "summary": dataclasses.asdict(self.summary),
            "eps_y": self.eps_y,
            "s_counts": [[c, n] for c, n in self.s_counts.items()],
            "s_profiles": [
                [
                    c,
                    {  # theta_deg: the bin centres np.arange(n) * (180 / n), not stored
                        "profile": p.profile.tolist(),
                        "n_samples": p.n_samples,
                        "r_min": p.r_min,
                        "r_max": p.r_max,
                        "frame_deg": p.frame_deg,
                    },
                ]
                for c, p in self.s_profiles.items()
            ],
            "persistence": self.persistence,
            "band": None if self.band is None else dataclasses.asdict(self.band),
            "flow_rotation_deg": self.flow_rotation_deg,
            "band_angle_deg": self.band_angle_deg,
            "provenance": self.provenance,
        }

    @classmethod
    def from_dict(cls, document: dict) -> "LedgerEntry":
        """Inverse of :meth:`to_dict`; ValueError saying what is wrong when ``document`` is not a
        ledger entry (:func:`check_document`)."""
        check_document(document)
        geometry = dict(document["geometry"])
        geometry["box"] = tuple(geometry["box"])
        summary = dict(document["summary"])
        summary["residual_range"] = tuple(summary["residual_range"])
        band = document["band"]
        if band is not None:
            band = BandMode(**dict(band, mode=tuple(band["mode"])))
        return cls(
            run=document["run"],
            label=document["label"],
            parameters=document["parameters"],
            settings=document["settings"],
            geometry=LedgerGeometry(**geometry),
            summary=StressStrainSummary(**summary),
            eps_y=document["eps_y"],
            s_counts={float(c): int(n) for c, n in document["s_counts"]},
            s_profiles={
                float(c): StructureProfile(theta_deg=_bin_centres(len(p["profile"])), **p)
                for c, p in document["s_profiles"]
            },
            persistence=document["persistence"],
            band=band,
            flow_rotation_deg=document["flow_rotation_deg"],
            band_angle_deg=document["band_angle_deg"],
            provenance=document["provenance"],
        )


_TOP_KEYS = (
    "format",
    "format_version",
    "run",
    "label",
    "parameters",
    "settings",
    "geometry",
    "summary",
    "eps_y",
    "s_counts",
    "s_profiles",
    "persistence",
    "band",
    "flow_rotation_deg",
    "band_angle_deg",
    "provenance",
)
_PROFILE_KEYS = ("profile", "n_samples", "r_min", "r_max", "frame_deg")
_BAND_KEYS = ("mode", "angle_deg", "mirrored", "power_fraction")
_GEOMETRY_KEYS = ("box", "n", "beta_deg", "spacing")


def _kind(value) -> str:
    """How JSON would call ``value``: object, array, string, number, boolean, null."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        return "a string"
    return "an array" if isinstance(value, list) else "an object"


def _non_finite(value, where: str) -> str | None:
    """The first place inside ``value`` that holds NaN or an infinity, or None."""
    if isinstance(value, float):
        return None if math.isfinite(value) else where
    if isinstance(value, dict):
        inner = ((f"{where}.{key}", item) for key, item in value.items())
    elif isinstance(value, list):
        inner = ((f"{where}[{index}]", item) for index, item in enumerate(value))
    else:
        return None
    for place, item in inner:
        found = _non_finite(item, place)
        if found is not None:
            return found
    return None


def _require(condition: bool, where: str, expected: str, value) -> None:
    if not condition:
        raise ValueError(f"{where} must be {expected}, got {_kind(value)}")


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _integer(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _table(value, where: str, keys: tuple[str, ...], *, exact: bool = True) -> None:
    """``value`` is a JSON object with ``keys`` (and no other when ``exact``)."""
    _require(isinstance(value, dict), where, "an object", value)
    missing = [k for k in keys if k not in value]
    if missing:
        raise ValueError(f"{where} lacks the key(s) {missing}")
    extra = sorted(set(value) - set(keys)) if exact else []
    if extra:
        raise ValueError(f"{where} has unknown key(s) {extra} (it holds {list(keys)})")


def _numbers(value, where: str, size: int | None = None) -> None:
    expected = "an array of numbers" if size is None else f"an array of {size} numbers"
    _require(
        isinstance(value, list)
        and all(_number(v) for v in value)
        and (len(value) > 0 if size is None else len(value) == size),
        where,
        expected,
        value,
    )


def check_document(document) -> None:
    """ValueError saying what is wrong when ``document`` (parsed JSON) is not a ledger entry of
    this format: not an object, another format or version, a key missing or unknown, a value of
    the wrong type, a number that is NaN or infinite. What :meth:`LedgerEntry.from_dict` checks
    first, so that a bad entry is one clear error, never an AttributeError from deep inside."""
    _require(isinstance(document, dict), "the document", f"a JSON object (a {FORMAT})", document)
    if document.get("format") != FORMAT or document.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"not a {FORMAT} of version {FORMAT_VERSION} (format "
            f"{document.get('format')!r}, version {document.get('format_version')!r})"
        )
    _table(document, "the entry", _TOP_KEYS, exact=False)
    where = _non_finite(document, "entry")
    if where is not None:
        raise ValueError(f"{where} is not a finite number (NaN or infinite)")
    for key in ("run", "label"):
        _require(isinstance(document[key], str), key, "a string", document[key])
    for key in ("parameters", "settings", "provenance"):
        _require(isinstance(document[key], dict), key, "an object", document[key])
    geometry = document["geometry"]
    _table(geometry, "geometry", _GEOMETRY_KEYS)
    _numbers(geometry["box"], "geometry.box", 2)
    _require(
        _integer(geometry["n"]) and geometry["n"] >= 1,
        "geometry.n",
        "an integer >= 1",
        geometry["n"],
    )
    _require(_number(geometry["beta_deg"]), "geometry.beta_deg", "a number", geometry["beta_deg"])
    spacing = geometry["spacing"]
    _require(spacing is None or _number(spacing), "geometry.spacing", "a number or null", spacing)
    summary = document["summary"]
    fields = tuple(f.name for f in dataclasses.fields(StressStrainSummary))
    _table(summary, "summary", fields)
    for key in fields:
        if key == "residual_range":
            _numbers(summary[key], "summary.residual_range", 2)
        else:
            _require(_number(summary[key]), f"summary.{key}", "a number", summary[key])
    _require(_number(document["eps_y"]), "eps_y", "a number", document["eps_y"])
    counts = document["s_counts"]
    _require(isinstance(counts, list), "s_counts", "an array of [centre, count] pairs", counts)
    for i, pair in enumerate(counts):
        _require(
            isinstance(pair, list) and len(pair) == 2 and _number(pair[0]) and _integer(pair[1]),
            f"s_counts[{i}]",
            "a pair [centre, count]",
            pair,
        )
    profiles = document["s_profiles"]
    _require(isinstance(profiles, list), "s_profiles", "an array of [centre, profile]", profiles)
    for i, pair in enumerate(profiles):
        _require(
            isinstance(pair, list) and len(pair) == 2 and _number(pair[0]),
            f"s_profiles[{i}]",
            "a pair [centre, profile]",
            pair,
        )
        profile = pair[1]
        _table(profile, f"s_profiles[{i}][1]", _PROFILE_KEYS)
        _numbers(profile["profile"], f"s_profiles[{i}][1].profile")
        _require(
            _integer(profile["n_samples"]),
            f"s_profiles[{i}][1].n_samples",
            "an integer",
            profile["n_samples"],
        )
        for key in ("r_min", "r_max", "frame_deg"):
            _require(_number(profile[key]), f"s_profiles[{i}][1].{key}", "a number", profile[key])
    for key in ("persistence", "flow_rotation_deg", "band_angle_deg"):
        value = document[key]
        _require(value is None or _number(value), key, "a number or null", value)
    band = document["band"]
    if band is not None:
        _table(band, "band", _BAND_KEYS)
        mode = band["mode"]
        _require(
            isinstance(mode, list) and len(mode) == 2 and all(_integer(v) for v in mode),
            "band.mode",
            "a pair of integers",
            mode,
        )
        _require(isinstance(band["mirrored"], bool), "band.mirrored", "a boolean", band["mirrored"])
        for key in ("angle_deg", "power_fraction"):
            _require(_number(band[key]), f"band.{key}", "a number", band[key])


def check_ledgerable(parameters, settings: AnalysisSettings) -> None:
    """ValueError, before any run, when a run of ``parameters`` (RunParameters) could not be
    ledgered with ``settings``: when the S maps its analysis would make have no profile on the
    annulus of :func:`profile_settings` -- a mesh too coarse for the settings' angular bins leaves
    a bin without a grid point (n = 16 with the default settings), which :meth:`from_analysis`
    would find only after the run. The maps' grid depends on the sample, ``n`` and the settings
    only: it is made as the analysis makes it, from a stand-in mesh of four elements."""
    mesh = parameters.mesh
    sample = (float(mesh.lx), float(mesh.height))
    stand_in = types.SimpleNamespace(
        parameters=parameters,
        mesh={
            "lx": sample[0],
            "ly": sample[1],
            "centroids": np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])
            * np.array(sample),
            "areas": np.ones(4),
        },
    )
    try:
        geometry, corr = _stand_in_map(stand_in, settings)
        use = profile_settings(parameters.to_dict(), settings)
        map_profile(corr, geometry.beta_deg, geometry.h, min(geometry.box), use)
    except ValueError as error:
        raise ValueError(
            f"ledger: a {mesh.geometry} run of n = {mesh.n} cannot be ledgered with these "
            f"analysis settings: its S maps would have no profile on their annulus ({error}); "
            "take a larger n"
        ) from None


def _stand_in_map(run, settings: AnalysisSettings):
    """``(geometry, S map)`` that the analysis makes of ``run`` (a stand-in with ``parameters``
    and ``mesh``) for a uniform activity: the grid and annulus of the real maps."""
    from mcepm.validation.observables.activity import run_geometry
    from mcepm.validation.observables.correlation import crop_map, density_correlation
    from mcepm.validation.observables.density import activity_density
    from mcepm.validation.observables.run_analysis import map_crop

    ones = np.ones(len(run.mesh["areas"]))
    if run.parameters.mesh.geometry == "biaxial":
        from mcepm.validation.observables.biaxial_analysis import (
            _window_geometry,
            measurement_window,
            window_structure_map,
        )

        window_settings = settings.for_window()  # as analyse_biaxial_run reduces the run
        window = measurement_window(run, window_settings)
        geometry = _window_geometry(run, window)
        crop = map_crop(window_settings, geometry.box)
        return geometry, window_structure_map(window, ones, ones, crop)
    geometry = run_geometry(run)
    density = activity_density(geometry.element_map(settings.cells_per_h), ones, ones)
    return geometry, crop_map(
        density_correlation(density, geometry.box), map_crop(settings, geometry.box)
    )


def _plain(value):
    """JSON for numpy scalars (an integer band mode, a float32 angle): their Python value."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"a ledger entry holds a {type(value).__name__}, which JSON cannot write")


def _bin_centres(n: int) -> np.ndarray:
    """The bin centres of :func:`~mcepm.validation.observables.angular.binned_profile`, bit for
    bit."""
    return np.arange(n) * (180.0 / n)


def run_file_provenance(path: str | Path) -> dict:
    """The provenance attributes of a run file (version, revision, creation time, seed)."""
    import h5py

    keys = ("mcepm_version", "git_revision", "created_utc", "python", "seed", "response_backend")
    with h5py.File(path, "r") as handle:
        return {k: str(handle.attrs[k]) for k in keys if k in handle.attrs}


class RunLedger:
    """A folder of :class:`LedgerEntry` files for one set of analysis settings.

    ``get(parameters)`` -> the entry of that run or None; ``add(entry)`` writes it (atomically;
    an entry already there is left as it is: entries of the same run and settings are the same).
    """

    def __init__(self, folder: str | Path, settings: AnalysisSettings = AnalysisSettings()):
        folder = Path(folder)
        if folder.exists() and not folder.is_dir():
            raise ValueError(f"ledger must be a folder, got the file {folder}")
        self.folder = folder
        self.settings = settings
        self.digest = settings_digest(settings)

    def path(self, run: str) -> Path:
        """``<folder>/<run>-a<digest>.json`` (``run``: ``run-<parameters_hash>``)."""
        return self.folder / f"{run}-a{self.digest}.json"

    def get(self, parameters) -> LedgerEntry | None:
        """The entry of the run of ``parameters`` (RunParameters), or None: when there is none, and
        when the file there is not a readable entry of this run (it is then moved aside with a
        warning naming it, and the run is analysed again: :meth:`_read`); ValueError naming the
        file when it cannot be read at all."""
        from mcepm.sweep.runner import run_file_name

        return self.get_file(run_file_name(parameters))

    def get_file(self, run_file: str) -> LedgerEntry | None:
        """The entry of the run file named ``run_file`` (``run-<parameters_hash>.h5``), as
        :meth:`get`."""
        run = Path(run_file).stem
        path = self.path(run)
        if not path.exists():
            return None
        return self._read(path, run)

    def _read(self, path: Path, run: str | None = None) -> LedgerEntry | None:
        """The entry in ``path`` (of ``run`` when given); an entry that is not one (bad JSON, a
        value of the wrong type or not finite, another run's) is moved aside to
        ``*.corrupt-<timestamp>`` with a warning naming it, and None returned: its run is
        analysed again. ValueError naming ``path`` when it cannot be read at all (permissions)."""
        from mcepm.common import move_aside

        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as error:
            reason = f"not UTF-8 text ({error.reason})"
        except OSError as error:
            raise ValueError(f"{path}: ledger entry cannot be read ({error.strerror})") from None
        else:
            try:
                entry = LedgerEntry.from_dict(json.loads(text))
            except json.JSONDecodeError as error:
                reason = f"not JSON ({error})"
            except (ValueError, KeyError, TypeError) as error:
                reason = str(error)
            else:
                if run is None or entry.run == run:
                    return entry
                reason = f"holds the entry of {entry.run}, not of {run}"
        moved = move_aside(path)
        warnings.warn(
            f"{path}: not a readable ledger entry ({reason}); moved to {moved.name}, its run is "
            "analysed again",
            stacklevel=3,
        )
        return None

    def add(self, entry: LedgerEntry) -> Path:
        """Write ``entry`` unless the folder has it; returns its path."""
        from mcepm.common import atomic_output_path

        path = self.path(entry.run)
        if path.exists():
            return path
        try:  # what a reader would refuse is not written (NaN: JSON's allow_nan is off)
            text = json.dumps(
                entry.to_dict(), separators=(",", ":"), default=_plain, allow_nan=False
            )
            check_document(json.loads(text))
        except ValueError as error:
            raise ValueError(
                f"{entry.label}: its ledger entry would be invalid ({error})"
            ) from None
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_output_path(path) as temporary:
            temporary.write_text(text + "\n")
        return path

    def entries(self) -> list[LedgerEntry]:
        """Every readable entry of these settings in the folder, by file name (a bad one is moved
        aside, as by :meth:`get`)."""
        found = (
            self._read(p, p.name.rpartition("-a")[0])
            for p in sorted(self.folder.glob(f"run-*-a{self.digest}.json"))
        )
        return [entry for entry in found if entry is not None]

    def check_runs(self, parameter_sets) -> None:
        """:func:`check_ledgerable` of each of ``parameter_sets`` (RunParameters: the runs that
        are to be made and ledgered), once per sample geometry, size and loading angle."""
        seen = set()
        for parameters in parameter_sets:
            mesh = parameters.mesh
            key = (mesh.geometry, mesh.n, mesh.lx, mesh.height, parameters.loading.beta_deg)
            if key not in seen:
                seen.add(key)
                check_ledgerable(parameters, self.settings)


__all__ = [
    "LEDGER_FAMILIES",
    "LedgerEntry",
    "LedgerGeometry",
    "RunLedger",
    "check_document",
    "check_ledgerable",
    "profile_settings",
    "run_file_provenance",
    "settings_digest",
]
