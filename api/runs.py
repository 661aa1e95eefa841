"""A run as one typed object: :func:`run` simulates, :func:`load` reads a run file, both give a
:class:`Run`.

:func:`run` with ``out=None`` keeps everything in memory; with ``out`` it writes the run file
exactly as ``mcepm run --out`` does (:func:`mcepm.sim.simulation.run_simulation`: atomic write,
checkpoints, provenance) and reads it back. Either way the random streams are the runner's
(mesh from ``default_rng([seed, 0])``, dynamics from ``default_rng([seed, 1])``), so the records
are the same bits as the CLI's for the same parameters (tested).
"""

from __future__ import annotations

import os
import types
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mcepm.sim.model import ModelState
from mcepm.sim.parameters import RunParameters
from mcepm.sim.records import (
    AVALANCHE_FIELDS,
    BIAXIAL_COLUMNS,
    EVENT_FIELDS,
    START_FIELDS,
    STRESS_STRAIN_COLUMNS,
)


def _read_only(arrays: dict) -> types.MappingProxyType:
    frozen = {}
    for name, value in arrays.items():
        value = np.asarray(value)
        if value.flags.writeable:
            value = value.copy()
            value.flags.writeable = False
        frozen[name] = value
    return types.MappingProxyType(frozen)


@dataclass(frozen=True, eq=False)
class Run:
    """One simulation: its parameters, records, snapshots, final state, mesh and provenance.

    Attributes
    ----------
    parameters : RunParameters
    records : mapping of str to read-only ndarray
        Every record of :mod:`mcepm.sim.records` (as stored in ``/records`` of a run file); the
        views :attr:`stress_strain`, :attr:`events`, :attr:`starts`, :attr:`avalanches` group them.
    snapshots : tuple of dict
        Element fields at ``output.snapshot_strains``: ``strain`` (float), ``stress`` and
        ``eigenstrain`` ``(3, n_el)`` (Voigt ``[xx, yy, xy]``, engineering ``2 e_xy`` for the
        eigenstrain), ``cohesion``, ``active``, ``plastic_strain``, ``event_count`` ``(n_el,)``.
    state : ModelState
        The final state (``strain`` = ``loading.strain_max``).
    mesh : mapping
        ``nodes (n_nodes, 2)``, ``triangles (n_el, 3)``, ``shifts (n_el, 3, 2)`` (periodic images),
        ``centroids (n_el, 2)``, ``areas (n_el,)``, biaxial ``boundary_<side>`` node ids, and the
        scalars ``lx``, ``ly``, ``geometry`` and the mesh quality report.
    provenance : mapping
        The run file's root attributes: package version, git revision, creation time, Python,
        parameters (JSON), seed, status, format version, the column cache it ran with.
    path : Path or None
        The run file, or None for a run kept in memory.
    """

    parameters: RunParameters
    records: types.MappingProxyType
    snapshots: tuple
    state: ModelState
    mesh: types.MappingProxyType
    provenance: types.MappingProxyType
    path: Path | None = None

    def _columns(self, names) -> dict:
        return {name: self.records[name] for name in names if name in self.records}

    @property
    def stress_strain(self) -> dict:
        """Macroscopic curve, one row per recorded instant, each ``(n_rows,)``: ``substep, strain,
        time, sigma, p, sigma_xy, n_active`` (loading frame; stresses compression-positive ``p``,
        ``sigma = (s_xx - s_yy)/2``), and for the biaxial sample ``eps_v, sigma_1, sigma_3``
        (there ``strain`` is the axial shortening, ``sigma`` is q and ``p`` is s)."""
        return self._columns(STRESS_STRAIN_COLUMNS + BIAXIAL_COLUMNS)

    @property
    def events(self) -> dict:
        """Plastic increments, one entry per (sub-step, plastic element), each ``(n_events,)``:
        ``event_substep, event_strain, event_element, event_d_eps_p, event_tension``."""
        return self._columns(EVENT_FIELDS)

    @property
    def starts(self) -> dict:
        """Started events, each ``(n_starts,)``: ``start_substep, start_strain, start_element,
        start_tension``."""
        return self._columns(START_FIELDS)

    @property
    def avalanches(self) -> dict:
        """Avalanche triggers, each ``(n_avalanches,)``: ``avalanche_substep, avalanche_strain,
        avalanche_element``."""
        return self._columns(AVALANCHE_FIELDS)

    @property
    def n_el(self) -> int:
        """Number of elements."""
        return int(self.mesh["triangles"].shape[0])

    @property
    def snapshot_strains(self) -> np.ndarray:
        """Strains of the snapshots, ``(n_snapshots,)``."""
        return np.array([float(s["strain"]) for s in self.snapshots])

    def snapshot(self, strain: float, *, tolerance: float | None = None) -> dict:
        """The snapshot nearest ``strain`` (a dict as in :attr:`snapshots`). ``tolerance``: refuse
        one farther than this from ``strain`` (default: half the spacing of the snapshots, or any
        distance when there is one). ValueError if the run has none or none is close enough."""
        strains = self.snapshot_strains
        if strains.size == 0:
            raise ValueError(
                "this run has no snapshots: set output.snapshot_strains before running"
            )
        if not np.isfinite(strain):
            raise ValueError(f"strain must be finite, got {strain!r}")
        index = int(np.argmin(np.abs(strains - strain)))
        if tolerance is None:
            tolerance = (
                0.5 * float(np.min(np.diff(np.sort(strains)))) if strains.size > 1 else np.inf
            )
        if abs(strains[index] - strain) > tolerance:
            raise ValueError(
                f"no snapshot within {tolerance:.3g} of strain {strain:.6g}; the run "
                f"has snapshots at {np.array2string(strains, precision=4)}"
            )
        return self.snapshots[index]

    def __repr__(self) -> str:
        where = str(self.path) if self.path is not None else "in memory"
        return (
            f"Run({self.parameters.mesh.geometry}, n = {self.parameters.mesh.n}, "
            f"{self.n_el} elements, seed {self.parameters.seed}, "
            f"{self.records['substep'].size} rows, {len(self.snapshots)} snapshots, {where})"
        )


def _from_parts(parameters, records, snapshots, state, mesh, attributes, path) -> Run:
    snapshots = tuple(
        types.MappingProxyType(
            dict(
                _read_only({k: v for k, v in s.items() if k != "strain"}), strain=float(s["strain"])
            )
        )
        for s in snapshots
    )
    return Run(
        parameters,
        _read_only(records),
        snapshots,
        state,
        types.MappingProxyType(dict(mesh)),
        types.MappingProxyType(dict(attributes)),
        path,
    )


def load(path: str | Path) -> Run:
    """The run in the run file ``path`` (complete or a checkpoint: see ``provenance["status"]``).
    FileNotFoundError naming ``path`` when it does not exist; ValueError when it is a folder or
    not a run file."""
    from mcepm.sim.run_file import read_run

    stored = read_run(path)  # ValueError naming path: missing, a folder, not a run file, damaged
    path = Path(path)
    return _from_parts(
        stored.parameters,
        stored.records,
        stored.snapshots,
        stored.state,
        stored.mesh,
        stored.attributes,
        path,
    )


def run(parameters: RunParameters, out: str | Path | None = None, *, progress: bool = False) -> Run:
    """Simulate ``parameters`` (e.g. from :func:`mcepm.preset`) to ``loading.strain_max``.

    ``out=None``: in memory, nothing written. ``out="x.h5"``: the run file is written as by
    ``mcepm run --out x.h5`` (refused before any work if it cannot be written) and the returned
    run is read back from it. ``progress``: a progress bar on stderr.
    """
    from mcepm.sim.run_loop import advance
    from mcepm.sim.model import build_model
    from mcepm.sim.run_file import mesh_arrays, run_attributes
    from mcepm.sim.preparation import prepare
    from mcepm.sim.records import RunRecorder
    from mcepm.sim.simulation import run_simulation

    if not isinstance(parameters, RunParameters):
        raise TypeError(
            f"parameters must be RunParameters (e.g. mcepm.preset('quick')), got "
            f"{type(parameters).__name__}"
        )
    if out is not None and not isinstance(out, (str, os.PathLike)):
        raise TypeError(f"out must be None, a str or a path, got {type(out).__name__}")
    callback = StrainProgress(parameters) if progress else None
    try:
        if out is not None:
            return load(run_simulation(parameters, out, progress=callback))
        model = build_model(parameters)
        rng = np.random.default_rng([parameters.seed, 1])
        state = prepare(model, rng)
        recorder = RunRecorder()
        state = advance(model, state, rng, recorder, progress=callback)
        mesh = mesh_arrays(model)
        return _from_parts(
            parameters,
            recorder.to_arrays(),
            recorder.snapshots,
            state,
            {**mesh["arrays"], **mesh["scalars"]},
            run_attributes(model, "complete"),
            None,
        )
    finally:
        if callback is not None:
            callback.close()


class StrainProgress:
    """A tqdm bar of the run's strain in nominal yield strains, with avalanches, events and
    sub-steps: a ``Progress`` callback of the run loop (``mcepm run`` and :func:`run` show it).
    ``disable``: no output (the callback still works); :meth:`close` when the run ends. The bar
    opens at the run loop's first report (every 200 steps and at the end of the run), so an input
    or output check that refuses the run before any work ends in its one line of error, with no
    empty bar before it."""

    def __init__(self, parameters: RunParameters, *, disable: bool = False):
        from mcepm.sim.parameters import nominal_yield_strain

        self._eps_y = nominal_yield_strain(
            parameters.material, parameters.loading, parameters.mesh.geometry
        )
        self._total = round(parameters.loading.strain_max / self._eps_y, 3)
        self._disable = disable
        self._bar: Any = None  # a tqdm bar once the run has taken its first step

    def _open(self):
        from tqdm import tqdm

        self._bar = tqdm(
            total=self._total,
            unit="eps_y",
            disable=self._disable,
            bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} eps_y [{elapsed}<{remaining}{postfix}]",
        )
        return self._bar

    def __call__(self, state, recorder) -> None:
        bar = self._bar if self._bar is not None else self._open()
        bar.update(round(state.strain / self._eps_y, 3) - bar.n)
        bar.set_postfix(
            avalanches=state.avalanche,
            events=int(state.event_count.sum()),
            substeps=state.substep,
            refresh=False,
        )

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


__all__ = ["Run", "StrainProgress", "load", "run"]
