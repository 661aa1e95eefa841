"""HDF5 run files (h5py): parameters + provenance, mesh, records, snapshots, final state.

Layout (``FORMAT_VERSION = 1``)::

    /                  attrs: provenance (mcepm_version, git_revision, created_utc, python,
                       parameters (JSON), seed), status ("complete" | "checkpoint"), format_version,
                       cache_columns and cache_bytes (the response-column cache it ran with),
                       column_prefetch (whether columns were prefetched on a second core; how
                       many depends on timing, so it is not recorded)
    /mesh              nodes (n_nodes, 2), triangles (n_el, 3), shifts (n_el, 3, 2), centroids
                       (n_el, 2), areas (n_el,); a biaxial sample also boundary_bottom,
                       boundary_top, boundary_left, boundary_right (node ids along each side);
                       attrs lx, ly, geometry and the mesh quality report
    /records           stress-strain columns, event log and avalanches (see mcepm.sim.records)
    /snapshots/000000  stress (3, n_el), eigenstrain (3, n_el), cohesion, active, plastic_strain,
                       event_count (n_el,); attr strain
    /state             every ModelState field; attr rng_state (JSON of the bit generator state)

Files are built in memory and written to a temporary file, then renamed
(:func:`mcepm.common.atomic.atomic_hdf5`): a reader never sees a half-written file, and a write
that fails (disk full) is an OSError naming the file, never a crash inside HDF5.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from mcepm.common import atomic_hdf5, provenance
from mcepm.sim.mesh_checks import mesh_quality
from mcepm.sim.model import Model, ModelState
from mcepm.sim.parameters import RunParameters
from mcepm.sim.prefetch import prefetch_enabled
from mcepm.sim.records import SNAPSHOT_FIELDS, RunRecorder

FORMAT_VERSION = 1
_COMPRESSION = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
_GROUPS = ("mesh", "records", "snapshots", "state")  # the layout's groups, all always written


def _dataset(group, name, values):
    values = np.asarray(values)
    options = _COMPRESSION if values.size > 4096 else {}
    group.create_dataset(name, data=values, **options)


def write_run(
    path: str | Path,
    model: Model,
    state: ModelState,
    rng: np.random.Generator,
    recorder: RunRecorder,
    *,
    status: str,
) -> Path:
    """Write one run file atomically; ``status`` is ``"complete"`` or ``"checkpoint"``. A write that
    fails (disk full, quota, I/O error) raises OSError naming ``path``, leaves no temporary file
    and leaves any earlier file at ``path`` (the last good checkpoint) as it was."""
    if status not in ("complete", "checkpoint"):
        raise ValueError(f"status must be 'complete' or 'checkpoint', got {status!r}")
    try:
        _write(path, model, state, rng, recorder, status)
    except OSError as error:  # disk full, quota, I/O error: name the file, not the temporary one
        raise OSError(error.errno, error.strerror or str(error), str(path)) from None
    return Path(path)


def run_attributes(model: Model, status: str) -> dict:
    """The root attributes of a run file of ``model``: provenance, status, format version, the
    column cache it ran with (speed only, never results) and the stress-response backend
    (``exact`` or the named approximation ``near_field``, with its stored near fields' bytes)."""
    parameters = model.parameters
    response = model.response
    columns = int(response.max_columns if response.max_columns < model.n_el else model.n_el)
    return {
        **provenance(parameters.to_dict(), parameters.seed),
        "status": status,
        "format_version": FORMAT_VERSION,
        "cache_columns": columns,
        "cache_bytes": int(columns * response.column_bytes),
        "column_prefetch": bool(prefetch_enabled(parameters.dynamics.prefetch_columns)),
        "response_backend": parameters.dynamics.response_backend,
        "near_field_bytes": 0 if model.near_field is None else model.near_field.nbytes,
    }


def mesh_arrays(model: Model) -> dict:
    """The ``/mesh`` group of a run file of ``model``: arrays (nodes ``(n_nodes, 2)``, triangles
    ``(n_el, 3)``, shifts ``(n_el, 3, 2)``, centroids ``(n_el, 2)``, areas ``(n_el,)``, the biaxial
    sample's ``boundary_<side>`` node ids) and scalars (lx, ly, geometry, the mesh quality
    report)."""
    mesh = model.mesh
    arrays = {
        "nodes": mesh.nodes,
        "triangles": mesh.triangles,
        "shifts": mesh.shifts,
        "centroids": mesh.centroids(),
        "areas": model.areas,
    }
    arrays.update(
        {f"boundary_{side}": nodes for side, nodes in getattr(mesh, "boundary", {}).items()}
    )
    scalars = {
        "lx": mesh.lx,
        "ly": mesh.ly,
        "geometry": model.parameters.mesh.geometry,
        **dataclasses.asdict(mesh_quality(mesh)),
    }
    return {"arrays": arrays, "scalars": scalars}


def _write(path, model, state, rng, recorder, status) -> None:
    with atomic_hdf5(path) as handle:  # built in memory: a full disk is an OSError, not a crash
        handle.attrs.update(run_attributes(model, status))
        mesh_group = handle.create_group("mesh")
        mesh = mesh_arrays(model)
        for name in ("nodes", "triangles", "shifts", "centroids", "areas"):
            _dataset(mesh_group, name, mesh["arrays"][name])
        mesh_group.attrs.update(mesh["scalars"])
        for name, values in mesh["arrays"].items():
            if name.startswith("boundary_"):
                _dataset(mesh_group, name, values)
        records = handle.create_group("records")
        for name, values in recorder.iter_arrays():  # one record's copy at a time
            _dataset(records, name, values)
        snapshots = handle.create_group("snapshots")
        for index, snapshot in enumerate(recorder.snapshots):
            group = snapshots.create_group(f"{index:06d}")
            group.attrs["strain"] = float(snapshot["strain"])
            for name in SNAPSHOT_FIELDS:
                _dataset(group, name, snapshot[name])
        state_group = handle.create_group("state")
        for name, value in state.as_dict().items():
            if name in ModelState.SCALARS:
                state_group.attrs[name] = value
            else:
                _dataset(state_group, name, value)
        state_group.attrs["rng_state"] = json.dumps(rng.bit_generator.state)


@dataclass(frozen=True)
class RunFile:
    """Contents of a run file. ``records``: dict of arrays; ``snapshots``: list of dicts."""

    parameters: RunParameters
    attributes: dict
    mesh: dict
    records: dict
    snapshots: list
    state: ModelState
    rng_state: dict

    @property
    def complete(self) -> bool:
        """Whether the run reached ``strain_max`` (not a checkpoint)."""
        return self.attributes.get("status") == "complete"


def read_run(path: str | Path, *, with_records: bool = True) -> RunFile:
    """Read a run file written by :func:`write_run`; ValueError if it is not one, FileNotFoundError
    (:class:`~mcepm.common.input_files.MissingFileError`, also a ValueError) if it does not exist.

    ``with_records=False`` reads the parameters, attributes, mesh and final state only
    (``records`` is ``{}`` and ``snapshots`` ``[]``): what an analysis of the final fields needs,
    without the event records (about 10^7 entries per long run)."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or a path, got {type(path).__name__}")
    if Path(path).is_dir():
        raise ValueError(f"{path} is a folder, not a run file")
    if not Path(path).exists():
        from mcepm.common.input_files import MissingFileError

        raise MissingFileError(f"run file {path} does not exist", path)
    try:
        handle = h5py.File(path, "r")
    except OSError as error:
        raise ValueError(f"{path}: not a readable HDF5 run file ({_first_line(error)})") from None
    try:
        with handle:
            return _read_open_file(handle, path, with_records)
    except KeyError as error:  # h5py: an object the layout names is absent or will not open
        raise ValueError(f"{path}: damaged or incomplete run file ({_first_line(error)})") from None
    except (OSError, RuntimeError) as error:  # h5py: damaged inside (bad node, checksum, ...)
        raise ValueError(f"{path}: damaged run file ({_first_line(error)})") from None
    except ValueError as error:  # bad stored JSON or parameters: name the file once
        message = str(error).removeprefix(f"{path}: ")
        raise ValueError(f"{path}: {message}") from None


def _first_line(error: BaseException) -> str:
    """The first line of an h5py/OSError/KeyError message, without KeyError's quotes."""
    text = str(error.args[0]) if isinstance(error, KeyError) and error.args else str(error)
    return text.strip().splitlines()[0] if text.strip() else type(error).__name__


def _read_open_file(handle, path, with_records: bool) -> RunFile:
    """:func:`read_run`'s body on an open file (KeyError, OSError, RuntimeError and ValueError
    propagate: :func:`read_run` names the file)."""
    attributes = {
        key: (value.item() if hasattr(value, "item") else value)
        for key, value in handle.attrs.items()
    }
    if attributes.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{path}: unsupported run file format {attributes.get('format_version')!r}"
        )
    missing = [f"group /{name}" for name in _GROUPS if name not in handle]
    missing += [f"attribute {name!r}" for name in ("parameters",) if name not in attributes]
    if missing:
        raise ValueError(f"{path}: not a run file (no {', no '.join(missing)})")
    try:
        stored = json.loads(attributes["parameters"])
    except (TypeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: stored parameters are not JSON ({error})") from None
    parameters = RunParameters.from_dict(stored)
    mesh = {name: handle["mesh"][name][()] for name in handle["mesh"]}
    mesh.update({key: value for key, value in handle["mesh"].attrs.items()})
    records = (
        {name: handle["records"][name][()] for name in handle["records"]} if with_records else {}
    )
    snapshots = []
    for key in sorted(handle["snapshots"]) if with_records else ():
        group = handle["snapshots"][key]
        snapshots.append(
            {
                "strain": np.float64(group.attrs["strain"]),
                **{name: group[name][()] for name in SNAPSHOT_FIELDS},
            }
        )
    state_group = handle["state"]
    state_data = {name: state_group[name][()] for name in ModelState.ARRAYS}
    if "far_pending" in state_group:  # the near_field backend's deferred increments
        state_data["far_pending"] = state_group["far_pending"][()]
    state_data.update({name: state_group.attrs[name] for name in ModelState.SCALARS})
    rng_state = json.loads(state_group.attrs["rng_state"])
    return RunFile(
        parameters,
        attributes,
        mesh,
        records,
        snapshots,
        ModelState.from_dict(state_data),
        rng_state,
    )


def restore_generator(rng_state: dict) -> np.random.Generator:
    """A Generator whose bit generator is in ``rng_state`` (as stored by :func:`write_run`)."""
    bit_generator = getattr(np.random, rng_state["bit_generator"])()
    bit_generator.state = rng_state
    return np.random.Generator(bit_generator)
