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
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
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
        """Inverse of :meth:`to_dict`; ValueError when ``document`` is not a ledger entry."""
        if document.get("format") != FORMAT or document.get("format_version") != FORMAT_VERSION:
            raise ValueError(
                f"not a {FORMAT} of version {FORMAT_VERSION} (format "
                f"{document.get('format')!r}, version {document.get('format_version')!r})"
            )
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
        """The entry of the run of ``parameters`` (RunParameters) or None; ValueError naming the
        file when one exists but is not a readable entry of this run."""
        from mcepm.sweep.runner import run_file_name

        return self.get_file(run_file_name(parameters))

    def get_file(self, run_file: str) -> LedgerEntry | None:
        """The entry of the run file named ``run_file`` (``run-<parameters_hash>.h5``), as
        :meth:`get`."""
        run = Path(run_file).stem
        path = self.path(run)
        if not path.exists():
            return None
        try:
            entry = LedgerEntry.from_dict(json.loads(path.read_text()))
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise ValueError(f"{path}: not a readable ledger entry ({error})") from None
        if entry.run != run:
            raise ValueError(f"{path}: holds the entry of {entry.run}, not of {run}")
        return entry

    def add(self, entry: LedgerEntry) -> Path:
        """Write ``entry`` unless the folder has it; returns its path."""
        from mcepm.common import atomic_output_path

        path = self.path(entry.run)
        if path.exists():
            return path
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_output_path(path) as temporary:
            text = json.dumps(entry.to_dict(), separators=(",", ":"), default=_plain)
            temporary.write_text(text + "\n")
        return path

    def entries(self) -> list[LedgerEntry]:
        """Every entry of these settings in the folder, by file name."""
        return [
            LedgerEntry.from_dict(json.loads(p.read_text()))
            for p in sorted(self.folder.glob(f"run-*-a{self.digest}.json"))
        ]


__all__ = [
    "LEDGER_FAMILIES",
    "LedgerEntry",
    "LedgerGeometry",
    "RunLedger",
    "profile_settings",
    "run_file_provenance",
    "settings_digest",
]
