"""Every near field of a periodic cell before the run, by probing: one solve per class of elements
that lie far apart, instead of one per element.

The near-field backends (:mod:`mcepm.sim.near_field`) keep, for every element ``i``, its
finite-element response column restricted to the elements within ``R`` of it (``values[p, mode,
c]``: stress component ``c`` at near element ``j = indices[p]`` per unit eigenstrain of ``mode`` on
``i``). Made on demand, that is one solve of ``n_modes`` right-hand sides per element that ever
yields: ~376 000 right-hand sides at n = 320. Probing makes them all with a number of solves that
does not grow with the cell:

* **classes** (:func:`probe_classes`): the cell is cut into ``m_x x m_y`` equal tiles of side
  ``T >= s`` (``s = probe_separation h``), each tile into cells of about one mesh spacing ``c``;
  a class holds the ``k``-th element (in index order) of the same cell of every tile. Two members
  of a class lie at least ``d = min(T - c)`` apart (nearest image; over the axes cut into more
  than one tile); a cell smaller than ``2 s`` along both axes gives classes of one element;
* **one solve per class**: the unit eigenstrain of each mode on all members together, whose field
  is the sum of the members' columns (linearity);
* **subtraction**: at member ``i``'s near elements the other members' fields are taken out with the
  periodic continuum Eshelby kernel (:class:`~mcepm.sim.periodic_kernel.PeriodicEshelbyKernel`,
  by FFT: :meth:`mcepm.sim.far_grid.GridFarField.mode_fields` with a hand-over from ``R + 2g`` to
  ``d - R - 2g``, grid spacing ``g = h``, so that it holds the sources beyond ``d - R`` in full and
  none of ``i``'s own near field). With the ``coarse_far_field`` backend (either geometry; the
  biaxial sample has no continuum kernel) the local coarse field of the whole class
  (:meth:`mcepm.sim.coarse_far_field.CoarseFarField.mode_fields`, one coarse solve per mode) less
  the member's own (:meth:`~mcepm.sim.coarse_far_field.CoarseFarField.own_field_parts`, from the
  coarse mesh's columns) is taken off instead: what stays of the other members is their
  finite-element field less their coarse field at distances ``>= d - R``.

So a probed near field differs from the member's column by the other members' finite-element
fields less their continuum fields at distances ``>= d - R``: the mesh-scale scatter of far
fields, which is what :func:`probing_error` measures against the columns (the design notes
measured 2.9-3.4e-5 of the self term at s = 32h on n = 64 and 96). A class of one element is that
element's column solve, bit for bit (the same block of right-hand sides; tested), so on a cell
smaller than ``2 s`` probing gives the on-demand near fields exactly.

Conventions: Voigt stresses ``[s_xx, s_yy, s_xy]``, tension positive; modes and their order those
of :class:`mcepm.sim.response.StressResponse`.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import numbers
import os
import signal
import sys
import threading
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mcepm.sim.far_grid import GridFarField
from mcepm.sim.periodic_kernel import PeriodicEshelbyKernel


@dataclass(frozen=True)
class ProbeClasses:
    """Classes of elements that lie far apart (:func:`probe_classes`).

    Attributes
    ----------
    offsets : ndarray, int64 ``(n_classes + 1,)``
        Class ``q`` holds ``members[offsets[q]:offsets[q + 1]]``.
    members : ndarray, int64 ``(n_el,)``
        Every element once, members of a class in ascending order.
    min_separation : float
        The guaranteed smallest nearest-image centroid distance between two members of a class
        (``inf`` when every class has one member).
    tiles : tuple[int, int]
        ``(m_x, m_y)``.
    """

    offsets: np.ndarray
    members: np.ndarray
    min_separation: float
    tiles: tuple[int, int]

    @property
    def count(self) -> int:
        return self.offsets.size - 1

    def members_of(self, q: int) -> np.ndarray:
        return self.members[self.offsets[q] : self.offsets[q + 1]]


def probe_classes(
    centroids: np.ndarray, lx: float, ly: float, *, separation: float, cell: float
) -> ProbeClasses:
    """Classes of the elements with centroids ``(n_el, 2)`` in ``[0, lx) x [0, ly)`` whose members
    lie at least about ``separation`` apart (module docstring): tiles of side ``>= separation``,
    cells of side about ``cell`` (both lengths, ``0 < cell <= separation``)."""
    if not (math.isfinite(separation) and separation > 0.0):
        raise ValueError(f"separation must be a finite length > 0, got {separation!r}")
    if not (math.isfinite(cell) and 0.0 < cell <= separation):
        raise ValueError(f"cell must lie in (0, separation = {separation:g}], got {cell!r}")
    centroids = np.asarray(centroids, dtype=float)
    position = np.mod(centroids, [lx, ly])
    tiles, cells, local_cells, gaps = [], [], [], []
    for axis, length in enumerate((lx, ly)):
        # tiles of side >= separation; a cell that is a whole number of separations (up to
        # rounding: 160 h / 32 h gives 4.99999...) is cut into that number
        count = max(int(math.floor(length / separation * (1.0 + 1e-12))), 1)
        side = length / count
        per_tile = max(int(round(side / cell)), 1)
        width = side / per_tile
        tile = np.minimum((position[:, axis] // side).astype(np.int64), count - 1)
        local = np.minimum(
            ((position[:, axis] - tile * side) // width).astype(np.int64), per_tile - 1
        )
        tiles.append(tile)
        cells.append(per_tile)
        local_cells.append(local)
        if count > 1:
            gaps.append(side - width)
        if axis == 0:
            m_x = count
        else:
            m_y = count
    tile = tiles[1] * m_x + tiles[0]
    local = local_cells[1] * cells[0] + local_cells[0]
    # rank of each element among those of its tile and cell, in element order
    bucket = tile * (cells[0] * cells[1]) + local
    order = np.lexsort((np.arange(bucket.size), bucket))
    sorted_bucket = bucket[order]
    starts = np.flatnonzero(np.r_[True, sorted_bucket[1:] != sorted_bucket[:-1]])
    rank = np.empty(bucket.size, dtype=np.int64)
    rank[order] = np.arange(bucket.size) - np.repeat(starts, np.diff(np.r_[starts, bucket.size]))
    key = rank * (cells[0] * cells[1]) + local  # the class: (rank, cell)
    members = np.lexsort((np.arange(key.size), key))
    keys = key[members]
    boundaries = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1], True])
    min_separation = min(gaps) if gaps else math.inf
    return ProbeClasses(
        boundaries.astype(np.int64), members.astype(np.int64), float(min_separation), (m_x, m_y)
    )


def correction_grid(
    kernel: PeriodicEshelbyKernel,
    centroids: np.ndarray,
    areas: np.ndarray,
    *,
    near_radius: float,
    min_separation: float,
    spacing: float,
) -> GridFarField:
    """The FFT operator of the subtraction: the continuum field of sources farther than
    ``min_separation - near_radius`` in full, of those nearer than ``near_radius`` not at all
    (hand-over between ``near_radius + 2 spacing`` and ``min_separation - near_radius - 2
    spacing``, which spreading and interpolation on the grid smear by up to two spacings).
    ValueError when the classes are too close for that."""
    inner = near_radius + 2.0 * spacing
    outer = min_separation - near_radius - 2.0 * spacing
    if outer - inner < 2.0 * spacing:
        raise ValueError(
            f"probe classes {min_separation:g} apart leave no room for the subtraction's "
            f"hand-over around near fields of radius {near_radius:g}: raise "
            "dynamics.probe_separation or lower dynamics.near_radius"
        )
    return GridFarField(kernel, centroids, areas, radius=outer, spacing=spacing, inner=inner)


def probe_near_fields(
    near_field,
    kernel: PeriodicEshelbyKernel | None,
    *,
    separation: float,
    subtract: bool = True,
    workers: int = 1,
) -> dict:
    """Fill every element's near field of ``near_field`` (a
    :class:`~mcepm.sim.near_field.NearFieldResponse`: on a periodic cell, whose other members'
    fields ``kernel`` subtracts; with a coarse far field on either geometry, whose class field is
    subtracted and ``kernel`` is not used) by probing with classes
    ``separation`` (length) apart, marking them computed and saved (they are rebuilt, not stored
    beside checkpoints). Returns counts: ``classes``, ``right_hand_sides``, ``solves`` (blocks),
    ``tiles``, ``min_separation``, ``workers``. ``subtract=False`` leaves the other members' fields
    in (a diagnostic: what the subtraction removes, tests/test_sim_probing.py).

    ``workers > 1`` shares the block solves between that many processes (forked where the
    platform forks and no other thread runs, :func:`prepare_fork`; one process otherwise, and
    ``counts`` says which): the stored values are in shared memory while the children write, and
    back in this process's own memory after (its peak memory and page sizes as with one
    process); every block is the same solve of the same right-hand sides, so the near fields have
    the same bits whatever the count (tested). The solver holds the interpreter lock, so threads
    would not do.
    """
    if isinstance(workers, bool) or not isinstance(workers, numbers.Integral) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    exact = near_field.exact
    mesh = exact.problem.mesh
    centroids, areas = mesh.centroids(), mesh.areas()
    classes = probe_classes(centroids, mesh.lx, mesh.ly, separation=separation, cell=mesh.h)
    grid = None
    if near_field.untapered_far:  # the coarse backend: its class field is taken off instead
        grid = near_field.far_grid
    elif math.isfinite(classes.min_separation):
        grid = correction_grid(
            kernel,
            centroids,
            areas,
            near_radius=near_field.radius,
            min_separation=classes.min_separation,
            spacing=mesh.h,
        )
    n_modes = exact.modes.shape[0]
    per_block = max(exact.block_rhs // n_modes, 1)
    blocks = [
        (first, min(first + per_block, classes.count))
        for first in range(0, classes.count, per_block)
    ]
    rest = blocks[1:]
    workers = min(workers, len(rest)) if workers > 1 and len(rest) > 1 and prepare_fork() else 1

    def probe(part: list[tuple[int, int]]) -> None:
        for first, stop in part:
            _probe_block(near_field, classes, grid, range(first, stop), subtract)

    if workers > 1:
        near_field.share_values()
    try:
        probe(blocks[:1])  # here first: the compiled kernels load once, before any fork
        if workers > 1:
            run_forked(probe, [rest[w::workers] for w in range(workers)])
        else:
            probe(rest)
    finally:
        if workers > 1:
            near_field.unshare_values()
    near_field.computed[:] = True  # every element is a member of one class
    exact.column_solves += classes.members.size  # near columns made, as on-demand counts them
    near_field._saved[:] = True
    near_field.release_weights()  # every near field is made: the weights are not needed again
    counts = {
        "classes": classes.count,
        "right_hand_sides": classes.count * n_modes,
        "solves": len(blocks),
        "tiles": classes.tiles,
        "min_separation": classes.min_separation,
        "workers": workers,
    }
    near_field.probe_counts = counts  # what the build did (benchmarks print it)
    return counts


def _probe_block(near_field, classes: ProbeClasses, grid, class_range, subtract: bool) -> None:
    """One block solve of the classes ``class_range`` together and the near fields of their
    members from it (module docstring: subtraction of the other members' continuum fields)."""
    exact = near_field.exact
    n_modes = exact.modes.shape[0]
    offsets, indices = near_field.offsets, near_field.indices
    groups = [classes.members_of(q) for q in class_range]
    blocks = exact.group_displacements(groups, caller="probe_near_fields")
    coarse = near_field.untapered_far  # every member's own coarse field is needed too
    for group, block in zip(groups, blocks, strict=True):
        correction = None
        if group.size > 1 and subtract:
            near_all = np.concatenate([indices[offsets[e] : offsets[e + 1]] for e in group])
            if coarse:  # the class's local coarse field (its reading's uniform term left out)
                correction = grid.mode_fields(group, near_all, uniform=False)
            else:
                correction = grid.mode_fields(group, near_all)  # (n_modes, 3, sum of pairs)
        start = 0
        for element in group.tolist():
            near = indices[offsets[element] : offsets[element + 1]]
            values = exact.near_values(
                block, element, near, np.empty((near.size, n_modes, 3), dtype=np.float32)
            )
            own = None
            if coarse:  # the member's own coarse field: local part and uniform term
                local, constant = grid.own_field_parts(element, near)
                own = local + constant[:, :, None]  # (n_modes, 3, p), for the flushes
            if correction is not None:
                others = correction[:, :, start : start + near.size]
                if coarse:  # the class's local coarse field less the member's own
                    others = others - local
                values = (values.astype(np.float64) - others.transpose(2, 0, 1)).astype(np.float32)
                start += near.size
            near_field._keep(element, values, own=own)


def prepare_fork() -> bool:
    """Whether this process may fork workers, after stopping tqdm's monitor thread if it runs
    (tqdm starts another with the next bar): the platform forks, this is the main thread and no
    other thread is left. A thread that computes, a sweep's or a prefetch's, could hold a lock at
    the fork (an FFT plan cache's, say) that a child would then wait on for ever."""
    if not hasattr(os, "fork") or threading.current_thread() is not threading.main_thread():
        return False
    if "tqdm" in sys.modules:
        from tqdm import tqdm

        monitor = getattr(tqdm, "monitor", None)
        if monitor is not None:
            monitor.exit()  # sets its stop flag and joins it
            tqdm.monitor = None
    return threading.active_count() == 1


def available_workers(requested: int | None) -> int:
    """``requested`` processes, or when None the CPUs this process may use: its affinity mask,
    capped by a cgroup CPU quota (``/sys/fs/cgroup/cpu.max``) where there is one; at least 1."""
    if requested is not None:
        return int(requested)
    try:
        count = len(os.sched_getaffinity(0))
    except AttributeError:  # a platform without affinity masks
        count = os.cpu_count() or 1
    try:
        quota, period = Path("/sys/fs/cgroup/cpu.max").read_text().split()[:2]
        if quota != "max":
            count = min(count, math.ceil(int(quota) / int(period)))
    except (OSError, ValueError):  # no cgroup v2 quota to read
        pass
    return max(count, 1)


def run_forked(work, parts: list) -> None:
    """``work(part)`` for every one of ``parts``: the first in this process, each other in a
    forked child (so what ``work`` writes must go to shared memory; the caller checks with
    :func:`prepare_fork` that forking is safe). Waits for every child. RuntimeError naming the
    first failure (its traceback's last lines) if a child failed; if this process's own part
    raises, or a fork fails, the children are stopped (SIGTERM) and reaped and that exception is
    raised as is. A child also stops when this process dies (Linux: the parent-death signal)."""
    parent = os.getpid()
    children: list[tuple[int, int]] = []
    try:
        for part in parts[1:]:
            read, write = os.pipe()
            try:
                pid = os.fork()
            except BaseException:
                os.close(read)
                os.close(write)
                raise
            if pid == 0:  # the child: its part, then out without Python's exit handlers
                code = 0
                try:
                    os.close(read)
                    _stop_with_parent(parent)
                    work(part)
                except BaseException:
                    os.write(write, traceback.format_exc()[-2000:].encode())
                    code = 1
                finally:
                    os._exit(code)
            os.close(write)
            children.append((pid, read))
        work(parts[0])
    except BaseException:
        for pid, _ in children:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)
        raise
    finally:
        failures = []
        for pid, read in children:
            with os.fdopen(read, "rb") as pipe:
                message = pipe.read().decode(errors="replace")
            _, status = os.waitpid(pid, 0)
            if status != 0:
                code = os.waitstatus_to_exitcode(status)
                failures.append(message.strip() or f"exit code {code}")
    if failures:
        raise RuntimeError(f"a probing worker failed: {failures[0]}")


def _stop_with_parent(parent: int) -> None:
    """In a child of :func:`run_forked`: ask the kernel for SIGTERM when the parent dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``; nothing elsewhere), and stop now if it already has."""
    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(1)


def probing_error(near_field, elements: np.ndarray) -> np.ndarray:
    """Largest deviation of the stored near fields of ``elements`` ``(k,)`` from their exact
    finite-element columns (one column solve each, weighted like the stored values), relative to
    each element's self term (its largest stress per unit mode on itself), ``(k,)``."""
    exact = near_field.exact
    n_modes = exact.modes.shape[0]
    weight = near_field.near_weight()
    out = np.empty(len(elements))
    for index, element in enumerate(np.asarray(elements, dtype=np.int64).tolist()):
        near = near_field.indices[near_field.offsets[element] : near_field.offsets[element + 1]]
        blocks = exact.group_displacements([np.array([element])], caller="probing_error")
        reference = exact.near_values(
            blocks[0], element, near, np.empty((near.size, n_modes, 3), dtype=np.float32)
        )
        pairs = slice(near_field.offsets[element], near_field.offsets[element + 1])
        self_term = np.abs(reference[near == element]).max()
        if weight is not None:
            reference = reference * weight[pairs, None, None]
        out[index] = np.abs(near_field.values[pairs].astype(float) - reference).max() / self_term
    return out
