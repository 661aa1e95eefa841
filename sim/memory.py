"""Memory of a run: what the machine has, and the response-column cache that fits it.

The column cache (:class:`~mcepm.sim.column_cache.ColumnStore`) is the one large allocation of a
run: one float32 column of ``n_modes x 3 n_el`` entries per element (``48 m n^4`` bytes for all of
them on a periodic n x n mesh with m = 2 modes: 3.9 GB at n = 80, 63 GB at n = 160). Its size only
changes speed, never results (every column is computed the same way whether cached or not).

* ``dynamics.cache_megabytes`` unset (``None``, the default): the cache holds every column if they
  fit in :data:`AUTO_FRACTION` of the memory available when the run starts, else as many as fit
  there; "available" is the least of the machine's available memory, the cgroup limit of a batch
  job and the memory limit of the Dask worker the run is on (:func:`available_memory_bytes`).
  The fraction leaves room for a second run started beside it (a sweep on two workers) and for
  the factorisation and records.
* set: that many megabytes at most (never more than all columns); a cache that would exceed the
  available memory is refused with an error naming the parameter, before any work.

The chosen size is recorded in the run file (``cache_bytes``, ``cache_columns``).
"""

from __future__ import annotations

import os

#: Share of the available memory an automatic cache may take.
AUTO_FRACTION = 0.4


def _machine_available() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` (Linux), else physical pages x page size, else None."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return None


def _cgroup_limit() -> int | None:
    """The memory limit of this process's cgroup (a batch job's allocation), if there is one."""
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path, encoding="ascii") as handle:
                text = handle.read().strip()
        except OSError:
            continue
        if text.isdigit() and int(text) < 2**60:
            return int(text)
    return None


def _dask_worker_limit() -> int | None:
    """The memory limit of the Dask worker this runs on (Dask restarts a worker past it)."""
    try:
        from distributed import get_worker

        limit = get_worker().memory_manager.memory_limit
    except (ImportError, ValueError, AttributeError):
        return None
    return int(limit) if limit else None


def available_memory_bytes() -> int | None:
    """The memory a run may use: the least of the machine's available memory, its cgroup's limit
    (a batch job) and its Dask worker's memory limit; None if none is known."""
    known = [v for v in (_machine_available(), _cgroup_limit(), _dask_worker_limit()) if v]
    return min(known) if known else None


def column_cache_bytes(
    requested_megabytes: float | None,
    column_bytes: int,
    n_columns: int,
    *,
    available: int | None = None,
) -> int:
    """Bytes of the column cache of a run (see the module docstring).

    ``column_bytes``: one column; ``n_columns``: how many exist (the elements);
    ``available``: the machine's available memory (default :func:`available_memory_bytes`).
    """
    everything = column_bytes * n_columns
    available = available_memory_bytes() if available is None else available
    if requested_megabytes is None:
        if available is None:  # unknown machine: the former fixed default
            return min(everything, 2048 * 2**20)
        return int(min(everything, AUTO_FRACTION * available) // column_bytes * column_bytes)
    requested = min(everything, int(requested_megabytes * 2**20) // column_bytes * column_bytes)
    if available is not None and requested > available:
        raise ValueError(
            f"dynamics.cache_megabytes = {requested_megabytes:g} gives a response-column cache of "
            f"{requested / 2**20:.0f} MB ({requested // column_bytes} columns of "
            f"{column_bytes / 2**20:.2f} MB), more than the {available / 2**20:.0f} MB this "
            f"machine has available; lower it, or leave it unset to size the cache automatically"
        )
    return requested


#: Memory of a model without its column cache, per element: mesh, P1 operators, stiffness, the
#: Cholesky factor and the state, plus the transient arrays of building them (measured: 175 MB peak
#: RSS at n = 80, 12 800 elements, 123 MB of it the imports; 4 kB per element, rounded up).
MODEL_BYTES_PER_ELEMENT = 5 * 1024


def element_count(parameters) -> int:
    """About how many elements the mesh of ``parameters`` (RunParameters) will have."""
    mesh = parameters.mesh
    if mesh.geometry == "biaxial":
        return 2 * mesh.n * max(round(mesh.height / (mesh.lx / mesh.n)), 1)
    return 2 * mesh.n * mesh.n


def near_field_bytes(parameters) -> float:
    """Estimated bytes of the near-field backends' stored near fields
    (:mod:`mcepm.sim.near_field`): per element the ``2 pi R^2`` elements within
    ``R = near_radius h`` (two triangles per ``h^2``; 10 % margin; at most all of them), each
    ``3 n_modes`` float32 values (twice that for ``coarse_far_field``, which also keeps each
    element's own coarse field there) and one int32 index; 0 for the exact model."""
    dynamics = parameters.dynamics
    if dynamics.response_backend not in ("near_field", "continuum_far_field", "coarse_far_field"):
        return 0.0
    elements = element_count(parameters)
    n_modes = 3 if parameters.material.dilatancy > 0 else 2
    pairs = min(1.1 * 2 * 3.141592653589793 * dynamics.near_radius**2, elements)
    arrays = 2 if dynamics.response_backend == "coarse_far_field" else 1
    return elements * pairs * (12 * n_modes * arrays + 4)


def check_model_fits(parameters, *, available: int | None = None) -> int:
    """The estimated bytes of a model of ``parameters`` without its cache; ValueError naming
    ``mesh.n`` (and ``dynamics.near_radius`` with the near_field backend) when that exceeds the
    available memory (before anything is allocated)."""
    elements = element_count(parameters)
    near = near_field_bytes(parameters)
    needed = int(elements * MODEL_BYTES_PER_ELEMENT + near)
    available = available_memory_bytes() if available is None else available
    if available is not None and needed > available:
        near_text = (
            f", of which {near / 2**30:.1f} GiB are the near fields within "
            f"dynamics.near_radius = {parameters.dynamics.near_radius:g}"
            if near
            else ""
        )
        raise ValueError(
            f"mesh.n = {parameters.mesh.n} gives about {elements:,} elements, "
            f"which need about {needed / 2**30:.1f} GiB (mesh, factorisation, state{near_text}) "
            f"of the {available / 2**30:.1f} GiB this machine has available; lower mesh.n"
            + (" or mesh.aspect" if parameters.mesh.geometry == "biaxial" else "")
            + (" or dynamics.near_radius" if near else "")
        )
    return needed


__all__ = [
    "AUTO_FRACTION",
    "MODEL_BYTES_PER_ELEMENT",
    "available_memory_bytes",
    "check_model_fits",
    "column_cache_bytes",
    "element_count",
    "near_field_bytes",
]
