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

import numpy as np

from mcepm.sim.model import ModelState
from mcepm.sim.parameters import RunParameters
from mcepm.sim.progress import StrainProgress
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

    Made by :func:`run` (a run simulated now) and :func:`load` (a run file), not by hand. Frozen:
    the mappings are read-only views, and the arrays of the records and snapshots are read-only.

    Units are the simulation's (shear modulus ``mu = 1``, mean cohesion 1, box side 1, time in
    ``tau_pl``; :mod:`mcepm.sim.parameters`). Stress arrays are Voigt ``[s_xx, s_yy, s_xy]``,
    tension positive (:mod:`mcepm.sim.elastic_moduli`); the pressure ``p = -(s_xx + s_yy)/2`` of
    the records is positive in compression. Angles in :attr:`parameters` are in degrees
    (``phi_deg``, ``beta_deg``).

    Attributes
    ----------
    parameters : RunParameters
        What was run (:class:`mcepm.sim.parameters.RunParameters`).
    records : mapping of str to read-only ndarray
        Every record of :mod:`mcepm.sim.records` (as stored in ``/records`` of a run file); the
        views :attr:`stress_strain`, :attr:`events`, :attr:`starts`, :attr:`avalanches` group them.
    snapshots : tuple of mapping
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

    See Also
    --------
    run, load, mcepm.analyse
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
        """The macroscopic stress-strain curve, one row per recorded instant.

        Returns
        -------
        dict of str to read-only ndarray
            Each ``(n_rows,)``: ``substep, strain, time, sigma, p, sigma_xy, n_active``, the
            area-weighted mean stress in the loading frame (axes turned by ``beta_deg`` from the
            box): ``p = -(s_xx + s_yy)/2`` positive in compression, ``sigma = (s_xx - s_yy)/2``,
            ``sigma_xy``. For the biaxial sample also ``eps_v`` (area change, > 0 dilation),
            ``sigma_1`` and ``sigma_3`` (compression positive); there ``strain`` is the axial
            shortening, ``sigma`` is q and ``p`` is s (:mod:`mcepm.sim.records`).
        """
        return self._columns(STRESS_STRAIN_COLUMNS + BIAXIAL_COLUMNS)

    @property
    def events(self) -> dict:
        """The plastic increments, one entry per (sub-step, plastic element), by sub-step.

        Returns
        -------
        dict of str to read-only ndarray
            Each ``(n_events,)``: ``event_substep, event_strain, event_element, event_d_eps_p,
            event_tension``.
        """
        return self._columns(EVENT_FIELDS)

    @property
    def starts(self) -> dict:
        """The started events, one entry per event.

        Returns
        -------
        dict of str to read-only ndarray
            Each ``(n_starts,)``: ``start_substep, start_strain, start_element, start_tension``
            (``start_tension``: started with ``p < 0``).
        """
        return self._columns(START_FIELDS)

    @property
    def avalanches(self) -> dict:
        """The avalanche triggers, one entry per avalanche.

        Returns
        -------
        dict of str to read-only ndarray
            Each ``(n_avalanches,)``: ``avalanche_substep, avalanche_strain, avalanche_element``
            (the triggering element).
        """
        return self._columns(AVALANCHE_FIELDS)

    @property
    def n_el(self) -> int:
        """The number of elements of the mesh, ``n_el``.

        Returns
        -------
        int
        """
        return int(self.mesh["triangles"].shape[0])

    @property
    def snapshot_strains(self) -> np.ndarray:
        """The strains of the snapshots, in the order of :attr:`snapshots`.

        Returns
        -------
        ndarray, shape (n_snapshots,)
            Empty for a run without snapshots.
        """
        return np.array([float(s["strain"]) for s in self.snapshots])

    def snapshot(self, strain: float, *, tolerance: float | None = None) -> dict:
        """The snapshot nearest ``strain``.

        Parameters
        ----------
        strain : float
            The strain wanted, as in the ``strain`` column of :attr:`stress_strain` (absolute,
            not in yield strains).
        tolerance : float, optional
            Refuse a snapshot farther than this from ``strain``. Default: half the smallest spacing
            of the snapshots' strains, or any distance when the run has one snapshot.

        Returns
        -------
        mapping
            The snapshot, as in :attr:`snapshots` (its ``strain`` and element fields).

        Raises
        ------
        ValueError
            If the run has no snapshots, ``strain`` is not finite, or no snapshot lies within
            ``tolerance`` of it (the message lists the snapshots' strains).
        """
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
    """Read the run in a run file.

    Parameters
    ----------
    path : str or path-like
        A run file written by ``mcepm run`` or :func:`run` (``out=``), complete or a checkpoint:
        ``provenance["status"]`` is ``"complete"`` or ``"checkpoint"``.

    Returns
    -------
    Run
        The run, with :attr:`Run.path` ``path``.

    Raises
    ------
    TypeError
        If ``path`` is not a str or a path.
    FileNotFoundError
        Naming ``path``, when it does not exist (a
        :class:`~mcepm.common.input_files.MissingFileError`, also a ValueError).
    ValueError
        Naming ``path``, when it is a folder, is not a readable HDF5 run file, or is damaged or
        incomplete inside.
    """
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
    """Simulate ``parameters`` to ``loading.strain_max``.

    The records are the same bits as ``mcepm run`` gives for the same parameters (the same
    random streams from ``parameters.seed``).

    Parameters
    ----------
    parameters : RunParameters
        What to run, e.g. from :func:`mcepm.preset` (angles in degrees: ``phi_deg``,
        ``beta_deg``).
    out : str or path-like, optional
        None (default): the run is kept in memory and nothing is written. A file name ending in
        ``.h5``: the run file is written as by ``mcepm run --out`` (atomic write, checkpoints,
        provenance; checked before any work) and the returned run is read back from it.
    progress : bool, optional
        Show a progress bar on stderr (:class:`mcepm.sim.progress.StrainProgress`). Default
        False.

    Returns
    -------
    Run
        The run to ``loading.strain_max``; its :attr:`Run.path` is ``Path(out)`` (None in
        memory).

    Raises
    ------
    TypeError
        If ``parameters`` is not a :class:`~mcepm.sim.parameters.RunParameters` or ``out`` is
        neither None, a str nor a path.
    ValueError
        If ``out`` does not end in ``.h5`` or cannot be written (before any work).
    """
    from mcepm.sim.model import build_model
    from mcepm.sim.preparation import prepare
    from mcepm.sim.records import RunRecorder
    from mcepm.sim.run_file import mesh_arrays, run_attributes
    from mcepm.sim.run_loop import advance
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


__all__ = ["Run", "StrainProgress", "load", "run"]
