"""The named approximate backend ``near_field``: exact near fields every sub-step, the far field
applied exactly but late.

The exact model (:class:`mcepm.sim.response.StressResponse`) adds, in every sub-step, the stress
change of the active elements' eigenstrain increments at *every* element, from cached response
columns of ``3 n_modes n_el`` floats each; past n = 80 those columns no longer fit in memory and
nearly every sub-step falls back to a back-substitution. This backend splits each increment's
stress change at the radius ``R = near_radius h`` around its element:

* **near** (elements whose centroid lies within ``R`` of the source's, nearest periodic image;
  the source included): added in the sub-step, from the finite-element response column restricted
  to those elements, computed once per element by one solve and stored (about ``2 pi R^2 / h^2``
  elements per column: ~400 at R = 8h, 0.8 % of a column at n = 160);
* **far** (everything else): the increments are accumulated in the state (``far_pending``, Voigt
  ``(3, n_el)``) and applied by one exact back-substitution of their sum less their near part
  (:meth:`NearFieldResponse.flush`; from the cached full columns when few elements are pending and
  all full columns would fit in :data:`SPARSE_FLUSH_BYTES`, else by one solve)
  every ``far_field_interval`` sub-steps and whenever an
  avalanche would otherwise end, so that every elastic loading step starts from the exact stress
  field. This holds for any number of active elements: in the large avalanches after the peak,
  where the exact model solves once per sub-step (more than ``incremental_max_active`` active
  elements), this backend solves once per flush. The periodic exact re-solves of the state (every
  ``resolve_interval`` sub-steps) clear what is pending.

A sub-step adds the near change in place, visiting only the elements it reaches
(:meth:`NearFieldResponse.apply_in_place`: about 400 per active element at R = 8h, whatever
``n_el``), and yield-tests only those; the stress has the bits of adding the dense ``(3, n_el)``
change of :meth:`NearFieldResponse.apply`, and the same elements start (tested).

So the only approximation is time: an element at ``r > R`` feels an increment up to
``far_field_interval - 1`` sub-steps late (an elastic signal of finite speed ``R / interval`` per
``tau_pl``, where the exact model's is infinite). With ``far_field_interval = 1`` every sub-step's
change is the exact one up to rounding (tested; the exact model sums its columns in float32, this
one in float64, so trajectories of the chaotic avalanche dynamics still part after a while).
Nothing in the construction is periodic: it serves the biaxial sample too. On the periodic cell
the near fields can instead all be made before the run, by probing (one solve per class of
far-apart elements, ``dynamics.near_field_construction = "probing"``, :mod:`mcepm.sim.probing`).
How much the lag changes the stress-strain curve, theta_max and theta_sh is measured, not assumed
(``benchmarks/bench_near_field.py``).

The second named backend, ``continuum_far_field`` (periodic cell only), is this one with the far
part of a flush taken from the periodic continuum Eshelby kernel by FFT
(:class:`mcepm.sim.far_grid.GridFarField`) instead of a back-substitution: the near part is the
finite-element column times ``1 - w(r)`` and the far part the kernel times ``w(r)``, with the smooth
hand-over ``w`` of :func:`mcepm.sim.far_grid.taper` between ``R / 2`` and ``R``. Its
approximation is in space as well as in time: between two exact re-solves of the state (every
``resolve_interval`` sub-steps, which still use the finite-element operator and so restore the
exact field) the far field of the increments is the continuum's, without the finite-element
columns' mesh-scale scatter about it (16-32 % of the field at 4-8 h,
``benchmarks/bench_far_field.py``). A flush then costs a few FFTs on a grid of the mesh spacing
(3.1 ms for 20 sources at n = 160 against 8-19 ms for a solve, ``benchmarks/bench_far_grid.py``).
"""

from __future__ import annotations

import math
import mmap

import numpy as np
from scipy.spatial import cKDTree

from mcepm.sim.far_grid import GridFarField, taper
from mcepm.sim.mesh import PeriodicMesh
from mcepm.sim.neighbour_lists import neighbour_lists, pair_distances
from mcepm.sim.response import StressResponse

#: Flushes sum cached full columns only where all of them fit in this many bytes (a function of the
#: mesh alone, so results never depend on the machine). Measured (bench_near_field.py, paper
#: protocol): n = 112 (14 GiB of columns) 305-343 s with column flushes, 420 s with solves;
#: n = 160 (59 GiB) 1 922 s with column flushes (64-76 % recomputing evicted columns), 1 488 s with
#: solves.
SPARSE_FLUSH_BYTES = 16 * 2**30


#: Bins of :attr:`NearFieldResponse.flush_sources` (the last one holds every ``k >= 2^31``).
FLUSH_SOURCE_BINS = 32


def sparse_flush_fits(column_bytes: int, n_el: int) -> bool:
    """Whether flushes may sum cached full columns: all ``n_el`` columns of ``column_bytes``
    would fit in :data:`SPARSE_FLUSH_BYTES`."""
    return column_bytes * n_el <= SPARSE_FLUSH_BYTES


#: Right-hand sides of every column solve of this backend (four elements' two shear modes; ~1.6x
#: cheaper per right-hand side than the exact model's single-element solves).
NEAR_FIELD_BLOCK_RHS = 8

try:
    import numba
except ImportError:  # the numpy twin gives the same results
    numba = None


def _scatter_near_numpy(offsets, indices, values, sources, coefficients, out):
    """``out[:, j] += sum_mode c[mode, a] values[p, mode, :]`` over the near pairs ``p`` of every
    source ``a`` in order (float64 accumulation of the float32 values, modes summed in order)."""
    n_modes = values.shape[1]
    for a, source in enumerate(sources.tolist()):
        pairs = slice(offsets[source], offsets[source + 1])
        block = values[pairs].astype(np.float64)  # (m, n_modes, 3)
        contribution = 0.0 + coefficients[0, a] * block[:, 0, :]
        for mode in range(1, n_modes):
            contribution = contribution + coefficients[mode, a] * block[:, mode, :]
        out[:, indices[pairs]] += contribution.T
    return out


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _scatter_near_numba(offsets, indices, values, sources, coefficients, out):
        n_modes = values.shape[1]
        for a in range(sources.size):
            source = sources[a]
            for p in range(offsets[source], offsets[source + 1]):
                j = indices[p]
                for component in range(3):
                    acc = 0.0 + coefficients[0, a] * np.float64(values[p, 0, component])
                    for mode in range(1, n_modes):
                        acc = acc + coefficients[mode, a] * np.float64(values[p, mode, component])
                    out[component, j] += acc
        return out


def scatter_near(offsets, indices, values, sources, coefficients, out):
    """Add the near fields of ``sources`` ``(k,)`` with mode ``coefficients`` ``(n_modes, k)``
    (float64) to ``out`` ``(3, n_el)`` float64, in place; numba when the kernels use it (the same
    IEEE operations in the same order as the numpy twin)."""
    from mcepm.sim import kernels

    if numba is not None and kernels.implementation == "numba":
        return _scatter_near_numba(offsets, indices, values, sources, coefficients, out)
    return _scatter_near_numpy(offsets, indices, values, sources, coefficients, out)


def _shift_near_numpy(
    offsets,
    indices,
    values,
    sources,
    coefficients,
    stress,
    cohesion,
    active,
    sin_phi,
    cos_phi,
    scratch,
    mark,
    touched,
):
    """:func:`shift_near` with numpy: :func:`_scatter_near_numpy` into ``scratch``, then the
    arithmetic of :func:`mcepm.sim.kernels.reference.shift_stress` at the touched elements, the
    sorted union of the sources' near lists (``mark`` and ``touched`` are not used)."""
    from mcepm.sim.kernels import reference

    near = [indices[offsets[source] : offsets[source + 1]] for source in sources.tolist()]
    elements = np.unique(np.concatenate([np.empty(0, np.int64), *near])).astype(np.int64)
    try:
        _scatter_near_numpy(offsets, indices, values, sources, coefficients, scratch)
        stress[:, elements] += scratch[:, elements]
    finally:  # zero again even if interrupted (KeyboardInterrupt), for the next call
        scratch[:, elements] = 0.0
    found = reference.yield_candidates(
        stress[:, elements], cohesion[elements], active[elements], sin_phi, cos_phi
    )
    return elements[found]


if numba is not None:
    from mcepm.sim.kernels.compiled_substep import shift_near as _shift_near_numba


def shift_near(
    offsets,
    indices,
    values,
    sources,
    coefficients,
    stress,
    cohesion,
    active,
    sin_phi,
    cos_phi,
    scratch,
    mark,
    touched,
):
    """Add the near fields of ``sources`` ``(k,)`` with mode ``coefficients`` ``(n_modes, k)`` to
    ``stress`` float64 ``(3, n_el)`` in place, visiting only the elements they reach, and return
    those of them not in ``active`` ``(n_el,)`` whose yield function
    ``tau_m - (sin_phi max(p, 0) + cos_phi cohesion)`` is ``>= 0`` at the new stress (sorted,
    int64).

    The stress, and the yield test of the elements reached, have the bits of :func:`scatter_near`
    into a zero ``(3, n_el)`` array followed by :func:`mcepm.sim.kernels.shift_stress` (the same
    sums in the same order; an element reached by no source gets no ``+ 0.0``, which leaves its
    stress as it was unless that is ``-0.0``). ``values`` float32 ``(pairs, n_modes, 3)`` as in
    :func:`scatter_near`; ``scratch`` float64 ``(3, n_el)`` and ``mark`` bool ``(n_el,)`` must be
    all zero and are left so; ``touched`` int64 ``(n_el,)`` is workspace. numba when the kernels
    use it and ``n_modes`` is 2 or 3, else the numpy twin (the same IEEE operations in the same
    order)."""
    from mcepm.sim import kernels

    shift = _shift_near_numpy
    if numba is not None and kernels.implementation == "numba" and values.shape[1] in (2, 3):
        shift = _shift_near_numba
    return shift(
        offsets,
        indices,
        values,
        sources,
        coefficients,
        stress,
        cohesion,
        active,
        sin_phi,
        cos_phi,
        scratch,
        mark,
        touched,
    )


def _take_pending_numpy(pending):
    elements = np.flatnonzero(np.any(pending != 0.0, axis=0))
    increments = pending[:, elements].copy()
    pending[:] = 0.0
    return elements, increments


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _take_pending_numba(pending):
        n_el = pending.shape[1]
        count = 0
        for j in range(n_el):
            if pending[0, j] != 0.0 or pending[1, j] != 0.0 or pending[2, j] != 0.0:
                count += 1
            else:  # all zero: leave +0.0 everywhere, as pending[:] = 0.0 does
                for c in range(3):
                    if math.copysign(1.0, pending[c, j]) < 0.0:
                        pending[c, j] = 0.0
        elements = np.empty(count, np.int64)
        increments = np.empty((3, count))
        count = 0
        for j in range(n_el):
            if pending[0, j] != 0.0 or pending[1, j] != 0.0 or pending[2, j] != 0.0:
                elements[count] = j
                for c in range(3):
                    increments[c, count] = pending[c, j]
                    pending[c, j] = 0.0
                count += 1
        return elements, increments


def take_pending(pending: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The elements ``(k,)`` (sorted, int64) whose pending increments ``pending`` ``(3, n_el)``
    are not all zero, and those increments ``(3, k)``; clears ``pending`` in place (every entry
    ends ``+0.0``, as ``pending[:] = 0.0`` leaves it). numba when the kernels use it."""
    from mcepm.sim import kernels

    if numba is not None and kernels.implementation == "numba":
        return _take_pending_numba(pending)
    return _take_pending_numpy(pending)


def centroid_tree(mesh) -> tuple[cKDTree, np.ndarray]:
    """A k-d tree of the element centroids ``(n_el, 2)`` (periodic on a :class:`PeriodicMesh`, whose
    centroids lie in the box) and the centroids themselves."""
    centroids = mesh.centroids()
    box = np.array([mesh.lx, mesh.ly]) if isinstance(mesh, PeriodicMesh) else None
    return cKDTree(centroids, boxsize=box), centroids


def periodic_box(mesh) -> tuple[float, float] | None:
    """``(lx, ly)`` of a :class:`PeriodicMesh`, None for a mesh that does not wrap."""
    return (mesh.lx, mesh.ly) if isinstance(mesh, PeriodicMesh) else None


def near_pairs(mesh, radius: float, tree=None) -> tuple[np.ndarray, np.ndarray]:
    """CSR lists of the elements within ``radius`` of each element (centroid distance, nearest
    periodic image on a :class:`PeriodicMesh`, the element itself included, sorted):
    ``(offsets (n_el + 1,) int64, indices (pairs,) int32)``, from the compiled cell list of
    :func:`mcepm.sim.neighbour_lists.neighbour_lists` (the same arrays as the k-d tree's query,
    without its Python lists). ``tree``: :func:`centroid_tree`'s result, if already built (spares
    the centroids; the tree itself serves the cKDTree twin only)."""
    tree, centroids = (None, mesh.centroids()) if tree is None else tree
    return neighbour_lists(centroids, radius, periodic_box(mesh), tree=tree)


#: Pairs per chunk of :func:`near_weights` (a few float64 arrays of this many, 8 MiB each, at a
#: time).
WEIGHT_CHUNK_PAIRS = 1 << 20


def near_weights(mesh, offsets, indices, radius: float, centroids=None) -> np.ndarray:
    """``1 - taper(r, radius)`` of every near pair ``(pairs,)`` float32 (the continuum backend's
    near weight), ``r`` the nearest-image centroid distance
    (:func:`mcepm.sim.neighbour_lists.pair_distances`), in chunks of
    :data:`WEIGHT_CHUNK_PAIRS` pairs so that no float64 array of all pairs is made (the same bits
    as the taper of all distances at once: every operation is elementwise)."""
    centroids = mesh.centroids() if centroids is None else centroids
    box = periodic_box(mesh)
    weights = np.empty(indices.size, dtype=np.float32)
    for start in range(0, indices.size, WEIGHT_CHUNK_PAIRS):
        stop = min(start + WEIGHT_CHUNK_PAIRS, indices.size)
        distance = pair_distances(centroids, offsets, indices, box, start, stop)
        weights[start:stop] = 1.0 - taper(distance, radius)
    return weights


class NearFieldResponse:
    """The ``near_field`` backend's stress response (see the module docstring).

    Parameters
    ----------
    exact : StressResponse
        The exact operator: its solves make the columns and the far-field flushes.
    radius : float
        ``R`` in length units (``near_radius * h``).
    interval : int
        Sub-steps between far-field flushes (``far_field_interval``).
    max_sparse : int
        A flush of at most this many pending elements sums their full response columns from the
        exact operator's cache (float32, as the exact model's sub-steps do; computed on a miss, the
        same way whatever the cache holds, so results never depend on it); more take one solve,
        and so does every flush of a mesh whose full columns exceed :data:`SPARSE_FLUSH_BYTES`.
    far_grid : GridFarField or CoarseFarField or None
        The ``continuum_far_field`` backend (a :class:`~mcepm.sim.far_grid.GridFarField`) or the
        ``coarse_far_field`` one (a :class:`~mcepm.sim.coarse_far_field.CoarseFarField`): flushes
        take the far part from this operator (built with the same ``radius``), and the stored near
        fields are weighted by ``1 - taper(r)``; None (``near_field``): flushes are exact. The
        coarse operator's field is not tapered (:attr:`untapered_far`): for it every element also
        keeps its own coarse field at its near elements times ``1 - taper(r)``
        (:attr:`far_values`), which each flush takes off the coarse field of the pending
        increments, so that the late part is ``w G_c`` and vanishes within ``R / 2`` of a source
        as the continuum kernel's does (a late part at the source itself, which an untapered far
        field would bring, made the sub-steps overshoot and runs diverge in the biaxial sample).
    """

    def __init__(
        self,
        exact: StressResponse,
        *,
        radius: float,
        interval: int,
        max_sparse: int,
        far_grid: GridFarField | None = None,
    ):
        self.exact = exact
        self.interval = int(interval)
        self.max_sparse = int(max_sparse)
        self.radius = float(radius)
        mesh = exact.problem.mesh
        tree = centroid_tree(mesh)
        self.offsets, self.indices = near_pairs(mesh, self.radius, tree)
        n_modes = exact.modes.shape[0]
        self.values = np.zeros((self.indices.size, n_modes, 3), dtype=np.float32)
        self.computed = np.zeros(mesh.n_el, dtype=bool)
        per_block = max(exact.block_rhs // n_modes, 1)
        self._scratch = np.empty((per_block, n_modes, 3 * mesh.n_el), dtype=np.float32)
        neighbours = min(2 * per_block, mesh.n_el)
        self._nearest = tree[0].query(tree[1], k=neighbours)[1].reshape(mesh.n_el, -1)
        self.sparse_flush = sparse_flush_fits(exact.column_bytes, mesh.n_el)
        self.flushes = 0
        #: flushes by the number ``k`` of elements with pending increments, in powers of two:
        #: entry ``b`` counts the flushes with ``2^b <= k < 2^(b+1)`` (a diagnostic: what a
        #: flush's cost depends on; ``benchmarks/bench_scaling.py --parts`` prints it)
        self.flush_sources = np.zeros(FLUSH_SOURCE_BINS, dtype=np.int64)
        #: the counts of :func:`mcepm.sim.probing.probe_near_fields` when it made the near fields
        self.probe_counts: dict | None = None
        #: :meth:`apply_in_place`'s workspace (:func:`shift_near`): the near change being summed,
        #: float64 ``(3, n_el)``, and the marks of the elements it reaches, ``(n_el,)``, both zero
        #: between calls; the list of those elements, int64 ``(n_el,)``
        self._change = np.zeros((3, mesh.n_el))
        self._reached = np.zeros(mesh.n_el, dtype=bool)
        self._reached_list = np.empty(mesh.n_el, dtype=np.int64)
        self._saved = np.zeros(mesh.n_el, dtype=bool)  # already in the file of save_computed
        self._shared_buffer = None  # the mapping of share_values while the values are in it
        self.far_grid = far_grid
        self._near_weight = None
        if far_grid is not None:
            if not np.isclose(far_grid.radius, self.radius, rtol=1e-12):
                raise ValueError(
                    f"far_grid.radius {far_grid.radius!r} differs from radius {self.radius!r}"
                )
            #: ``1 - w(r)`` of every near pair ``(pairs,)``, float32 like the stored values
            self._near_weight = near_weights(
                mesh, self.offsets, self.indices, self.radius, centroids=tree[1]
            )
        #: an untapered far operator's field of each element at its near elements times
        #: ``1 - w(r)``, float32 ``(pairs, n_modes, 3)`` (:attr:`untapered_far`), else None
        self.far_values = np.zeros_like(self.values) if self.untapered_far else None
        #: float64 ``(3, n_el)``, zero between flushes: the pending sources' own far values
        self._own = np.zeros((3, mesh.n_el)) if self.untapered_far else None

    def near_weight(self) -> np.ndarray | None:
        """``1 - taper(r)`` of every near pair ``(pairs,)`` float32 (the continuum backend), or
        None (``near_field``): kept while near fields remain to be made, rebuilt (the same bits)
        after :meth:`release_weights`."""
        if self.far_grid is None:
            return None
        if self._near_weight is None:
            mesh = self.exact.problem.mesh
            return near_weights(mesh, self.offsets, self.indices, self.radius)
        return self._near_weight

    def release_weights(self) -> None:
        """Free the near weights once every near field is made (probing makes them all before
        the run; 4 bytes a pair, 0.74 GB at n = 320 and R = 12 h). ValueError while some are not
        made."""
        if not self.computed.all():
            raise ValueError("release_weights: some near fields are not made yet")
        self._near_weight = None

    def _shared_names(self) -> tuple[str, ...]:
        return ("values", "far_values") if self.far_values is not None else ("values",)

    def share_values(self) -> None:
        """Move the stored near fields (and :attr:`far_values`, where kept) to anonymous shared
        memory (the same shape, dtype and contents), so that processes forked from this one write
        into this one's arrays (:func:`mcepm.sim.probing.probe_near_fields` with several
        workers); :meth:`unshare_values` moves them back. An array with nothing computed is not
        copied (its pages stay untouched, as the zeros it replaces); otherwise the copy touches
        every page."""
        buffers = {}
        for name in self._shared_names():
            values = getattr(self, name)
            buffer = mmap.mmap(-1, max(values.nbytes, 1))
            shared = np.frombuffer(buffer, dtype=values.dtype, count=values.size)
            shared = shared.reshape(values.shape)
            if self.computed.any():
                shared[...] = values
            setattr(self, name, shared)
            buffers[name] = buffer
        self._shared_buffer = buffers

    def unshare_values(self, chunk_bytes: int = 1 << 26) -> None:
        """Move the arrays of :meth:`share_values` back into this process's own memory, the same
        bits, ``chunk_bytes`` at a time, releasing each copied part of the shared mapping as it
        goes (``MADV_REMOVE`` where the platform has it), so that the peak grows by one chunk, not
        by the whole array; private memory gets the transparent huge pages that shared memory
        here does not. Nothing to do when the values are not shared."""
        buffers = self._shared_buffer
        if buffers is None:
            return
        step = max(chunk_bytes // mmap.PAGESIZE, 1) * mmap.PAGESIZE
        release = getattr(mmap, "MADV_REMOVE", None)
        for name, buffer in buffers.items():
            shared = getattr(self, name)
            private = np.empty_like(shared)
            flat_shared = shared.reshape(-1).view(np.uint8)
            flat_private = private.reshape(-1).view(np.uint8)
            for start in range(0, flat_shared.size, step):
                stop = min(start + step, flat_shared.size)
                flat_private[start:stop] = flat_shared[start:stop]
                if release is not None:
                    buffer.madvise(release, start, stop - start)
            setattr(self, name, private)
        self._shared_buffer = None  # the mappings go with their last views

    @property
    def nbytes(self) -> int:
        """Memory of the stored near fields (and :attr:`far_values`) and their index lists."""
        far = 0 if self.far_values is None else self.far_values.nbytes
        return int(self.values.nbytes + far + self.indices.nbytes + self.offsets.nbytes)

    def _ensure(self, sources: np.ndarray) -> None:
        """Compute the near fields of the ``sources`` that lack them, each in a block solve
        together with its nearest elements that lack theirs (likely to yield soon; the block's
        bits do not depend on its other columns, so neither do results)."""
        exact = self.exact
        n_el = exact.problem.mesh.n_el
        per_block = self._scratch.shape[0]
        for source in sources[~self.computed[sources]].tolist():
            if self.computed[source]:  # computed with an earlier source's block
                continue
            group = [source] + [
                int(e) for e in self._nearest[source] if not self.computed[e] and e != source
            ][: per_block - 1]
            if not exact.store.capacity:  # no full column is kept: form the near entries only
                self._compute_near_only(group)
                continue
            exact.compute_columns(group, list(self._scratch[: len(group)]))
            for element, column in zip(group, self._scratch[: len(group)], strict=True):
                column = column.reshape(-1, 3, n_el)
                pairs = slice(self.offsets[element], self.offsets[element + 1])
                self._keep(element, column[:, :, self.indices[pairs]].transpose(2, 0, 1))
                with exact.lock:  # keep the full column for the flushes
                    if element not in exact.store:
                        exact.store.slab[exact.store.insert(element)] = column.reshape(
                            exact.store.slab.shape[1:]
                        )

    @property
    def untapered_far(self) -> bool:
        """Whether the far operator's field is untapered (the coarse backend's): then
        :attr:`far_values` holds what each flush takes off it."""
        return bool(getattr(self.far_grid, "untapered", False))

    def _keep_far(self, element: int, pairs: slice, weights: np.ndarray, own) -> None:
        """:attr:`far_values` of ``element`` (its near ``pairs``): its own far field ``own``
        ``(n_modes, 3, p)`` (the far operator's ``own_field`` when None) times the pairs'
        ``weights``."""
        if own is None:
            own = self.far_grid.own_field(element, self.indices[pairs])
        weight = weights[pairs, None, None].astype(np.float64)
        self.far_values[pairs] = (own.transpose(2, 0, 1) * weight).astype(np.float32)

    def _keep(self, element: int, values: np.ndarray, *, own: np.ndarray | None = None) -> None:
        """Store ``element``'s near field ``values`` float32 ``(pairs, n_modes, 3)`` (weighted by
        ``1 - taper`` for the far-field backends) and mark it computed. With an untapered far
        operator also its own far field ``own`` ``(n_modes, 3, pairs)`` at the near elements
        (computed here when not given) times ``1 - taper`` into :attr:`far_values`."""
        pairs = slice(self.offsets[element], self.offsets[element + 1])
        if self.untapered_far:
            self._keep_far(element, pairs, self._near_weight, own)
        self.values[pairs] = values
        if self.far_grid is not None:
            self.values[pairs] *= self._near_weight[pairs, None, None]
        self.computed[element] = True

    # -- persistence beside the checkpoint (mcepm.sim.simulation) -------------------------------

    def save_computed(self, path, key: str) -> int:
        """Append the near fields computed since the last save to the HDF5 file ``path`` (made on
        first use, tagged with ``key``, the run's cache key); returns how many were appended.

        A resume then reloads them (:meth:`load_computed`) instead of solving for each again. The
        values are stored as kept (float32, continuum weights applied), so a reloaded near field
        has the bits it had. The file is appended to in memory and written back atomically
        (:func:`mcepm.common.atomic.atomic_hdf5`): a write that fails (disk full) is an OSError
        naming ``path`` and leaves the file of the last checkpoint as it was.
        """
        from mcepm.common.atomic import atomic_hdf5

        new = np.flatnonzero(self.computed & ~self._saved)
        if new.size == 0:
            return 0
        rows = np.concatenate([self.values[self.offsets[e] : self.offsets[e + 1]] for e in new])
        with atomic_hdf5(path, update=True) as handle:
            if "elements" not in handle:
                handle.attrs.update(key=key, n_el=self.computed.size, pairs=self.indices.size)
                handle.create_dataset(
                    "values",
                    (0, *self.values.shape[1:]),
                    "f4",
                    maxshape=(None, *self.values.shape[1:]),
                    chunks=True,
                )
                handle.create_dataset("elements", (0,), "i8", maxshape=(None,), chunks=True)
            values, elements = handle["values"], handle["elements"]
            start = values.shape[0]
            values.resize(start + rows.shape[0], axis=0)
            values[start:] = rows
            listed = elements.shape[0]
            elements.resize(listed + new.size, axis=0)
            elements[listed:] = new
        self._saved[new] = True
        return int(new.size)

    def load_computed(self, path, key: str) -> int:
        """Take the near fields stored in ``path`` by :meth:`save_computed` (same ``key`` and mesh,
        else ValueError); returns how many. Elements whose values the file lacks are skipped."""
        import h5py

        with h5py.File(path, "r") as handle:
            attrs = handle.attrs
            if (
                attrs.get("key") != key
                or attrs.get("n_el") != self.computed.size
                or attrs.get("pairs") != self.indices.size
            ):
                raise ValueError(f"{path}: near fields of another run")
            elements = np.asarray(handle["elements"][:], dtype=np.int64)
            values = handle["values"][:]
        if elements.size and (elements.min() < 0 or elements.max() >= self.computed.size):
            raise ValueError(f"{path}: element index out of range")
        counts = self.offsets[elements + 1] - self.offsets[elements]
        ends = np.cumsum(counts)
        complete = int(np.searchsorted(ends, values.shape[0], side="right"))
        start = 0
        for element, end in zip(elements[:complete], ends[:complete], strict=True):
            self.values[self.offsets[element] : self.offsets[element + 1]] = values[start:end]
            start = int(end)
        self.computed[elements[:complete]] = True
        if self.untapered_far:  # not stored: made again, the same solves and bits
            weights = self.near_weight()
            for element in elements[:complete].tolist():
                pairs = slice(self.offsets[element], self.offsets[element + 1])
                self._keep_far(element, pairs, weights, None)
        self._saved = self.computed.copy()
        return complete

    def _compute_near_only(self, group: list[int]) -> None:
        """The near fields of ``group`` by one block solve, forming only their near elements'
        stresses (the same bits as the full columns' entries:
        ``StressResponse.compute_near_columns``)."""
        pairs = [slice(self.offsets[e], self.offsets[e + 1]) for e in group]
        outs = [
            np.empty((p.stop - p.start, self.values.shape[1], 3), dtype=np.float32) for p in pairs
        ]
        self.exact.compute_near_columns(group, [self.indices[p] for p in pairs], outs)
        for element, out in zip(group, outs, strict=True):
            self._keep(element, out)

    def _store_full_columns(self, elements: np.ndarray) -> None:
        """Compute the full columns of ``elements`` missing from the exact operator's cache in
        shared blocks (as many per solve as a block holds) and store them, so that the flush's
        column sum finds them all."""
        exact = self.exact
        with exact.lock:  # mark the stored ones used first: the insertions must not evict them
            missing = [int(e) for e in elements if exact.store.slot(int(e)) < 0]
        per_block = self._scratch.shape[0]
        for start in range(0, len(missing), per_block):
            group = missing[start : start + per_block]
            exact.compute_columns(group, list(self._scratch[: len(group)]))
            with exact.lock:
                for element, column in zip(group, self._scratch[: len(group)], strict=True):
                    exact.store.slab[exact.store.insert(element)] = column

    def near_change(self, elements: np.ndarray, increments: np.ndarray) -> np.ndarray:
        """Near part ``(3, n_el)`` float64 of the stress change of Voigt ``increments`` ``(3, k)``
        on ``elements`` ``(k,)`` (columns computed on first use)."""
        elements = np.asarray(elements, dtype=np.int64)
        coefficients = self.exact.mode_coefficients(np.asarray(increments, dtype=float))
        self._ensure(elements)
        out = np.zeros((3, self.exact.problem.mesh.n_el))
        return scatter_near(
            self.offsets,
            self.indices,
            self.values,
            elements,
            np.ascontiguousarray(coefficients),
            out,
        )

    def apply(self, elements, increments, *, pending: np.ndarray) -> np.ndarray:
        """Stress change ``(3, n_el)`` to add now: the near part of the increments ``(3, k)`` on
        ``elements`` ``(k,)``, which are added to ``pending`` ``(3, n_el)`` (in place) for the
        next :meth:`flush`."""
        elements = np.asarray(elements, dtype=np.int64)
        if elements.size == 0:
            return np.zeros((3, self.exact.problem.mesh.n_el))
        pending[:, elements] += increments
        return self.near_change(elements, increments)

    def apply_in_place(
        self,
        elements,
        increments,
        *,
        pending: np.ndarray,
        stress: np.ndarray,
        cohesion: np.ndarray,
        active: np.ndarray,
        sin_phi: float,
        cos_phi: float,
    ) -> np.ndarray:
        """:meth:`apply` and :func:`mcepm.sim.kernels.shift_stress` of its change in one pass over
        the elements within the near radius of ``elements`` only, O(touched elements), not
        O(n_el).

        Adds the Voigt ``increments`` ``(3, k)`` on ``elements`` ``(k,)`` to ``pending``
        ``(3, n_el)`` for the next :meth:`flush` and their near change to ``stress`` float64
        ``(3, n_el)`` (both in place; near fields computed on first use), and returns the sorted
        elements (int64 ``(j,)``) among those whose stress it changed that are not in ``active``
        ``(n_el,)`` and at or above yield (``tau_m - (sin_phi max(p, 0) + cos_phi cohesion) >= 0``,
        cohesion ``(n_el,)``). The stress has the bits of ``stress += apply(...)`` (every element
        it reaches gets the same sum; the others ``+ 0.0``, no change unless a stress component is
        ``-0.0``); the elements returned are ``shift_stress``'s where every element it does not
        reach was already below yield or active (:func:`mcepm.sim.dynamics.relax_in_place` tests
        every element where that is not known)."""
        elements = np.asarray(elements, dtype=np.int64)
        if elements.size == 0:
            return np.empty(0, dtype=np.int64)
        pending[:, elements] += increments
        coefficients = self.exact.mode_coefficients(np.asarray(increments, dtype=float))
        self._ensure(elements)
        return shift_near(
            self.offsets,
            self.indices,
            self.values,
            elements,
            np.ascontiguousarray(coefficients),
            stress,
            cohesion,
            active,
            float(sin_phi),
            float(cos_phi),
            self._change,
            self._reached,
            self._reached_list,
        )

    def _count_flush(self, sources: int) -> None:
        self.flushes += 1
        self.flush_sources[min(sources.bit_length() - 1, FLUSH_SOURCE_BINS - 1)] += 1

    def flush_in_place(self, pending, *, stress, cohesion, active, sin_phi, cos_phi):
        """:meth:`flush` and :func:`mcepm.sim.kernels.shift_stress` of its result, with their
        bits: add the far part of ``pending`` to ``stress`` in place (clearing ``pending``) and
        return the elements not in ``active`` now at or above yield (sorted), or None when nothing
        is pending. The continuum backend spreads the increments in compiled code and
        interpolates and shifts in one pass
        (:meth:`~mcepm.sim.far_grid.GridFarField.shift_pending`); the coarse one scatters the
        sources' own far values into a scratch array and reads, subtracts and shifts in one pass
        (:meth:`~mcepm.sim.coarse_far_field.CoarseFarField.shift`); the exact flush shifts its
        change."""
        from mcepm.sim import kernels

        if self.untapered_far:  # the coarse field less the sources' own near them, in one pass
            elements, increments = take_pending(pending)
            if elements.size == 0:
                return None
            self._count_flush(elements.size)
            coefficients = np.ascontiguousarray(self.exact.mode_coefficients(increments))
            own = self._own
            try:
                scatter_near(
                    self.offsets, self.indices, self.far_values, elements, coefficients, own
                )
                return self.far_grid.shift(
                    elements, coefficients, own, stress, cohesion, active, sin_phi, cos_phi
                )
            finally:  # zero again even if interrupted, for the next flush
                kernels.clear_near(self.offsets, self.indices, elements, own)
        if self.far_grid is None:
            far = self.flush(pending)
            if far is None:
                return None
            return kernels.shift_stress(stress, far, cohesion, active, sin_phi, cos_phi)
        count, started = self.far_grid.shift_pending(
            pending, stress, cohesion, active, sin_phi, cos_phi
        )
        if count == 0:
            return None
        self._count_flush(count)
        return started

    def flush(self, pending: np.ndarray) -> np.ndarray | None:
        """The far part ``(3, n_el)`` of the increments in ``pending`` (their exact change, from
        the full columns for at most :attr:`max_sparse` elements or by one solve, less their near
        part), clearing ``pending`` in place; None when nothing is pending."""
        elements, increments = take_pending(pending)
        if elements.size == 0:
            return None
        self._count_flush(elements.size)
        exact = self.exact
        if self.untapered_far:  # w G_c: the coarse field less each source's own near its source
            coefficients = exact.mode_coefficients(increments)
            own = scatter_near(
                self.offsets,
                self.indices,
                self.far_values,
                elements,
                np.ascontiguousarray(coefficients),
                np.zeros((3, exact.problem.mesh.n_el)),
            )
            return self.far_grid.stress(elements, coefficients) - own
        if self.far_grid is not None:
            return self.far_grid.stress(elements, exact.mode_coefficients(increments))
        if not self.sparse_flush:
            return exact.full(elements, increments) - self.near_change(elements, increments)
        if elements.size <= self.max_sparse and exact.store.capacity >= elements.size:
            self._store_full_columns(elements)
        total = exact.apply(elements, increments, max_sparse=self.max_sparse)
        return total - self.near_change(elements, increments)
