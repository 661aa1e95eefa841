"""Response columns computed ahead of their first use, in a background thread.

A column miss costs the run loop one back-substitution
(:meth:`~mcepm.sim.response.StressResponse.compute_column`), ~40 % of a run's time at n = 80 to 2
eps_y while the cache fills (py-spy profile of 2026-12-18, benchmarks/RESULTS.md). Plastic activity
spreads from an element to its neighbours (the Eshelby kick is strongest next to it), so when events
start, :class:`ColumnPrefetcher` queues the neighbours (elements sharing a node) that have no column
yet and computes them on a second core with its own factorisation of the same matrix, while the loop
goes on. The back-substitution (cholespy) and the column kernel (numba, ``nogil``) release the GIL.

Results never change: a prefetched column is computed by the same code, with a factorisation of the
same matrix (bit-identical solves, tested), into the same float32 layout, so it has the bits the
loop would have computed; and which columns are cached never changes a result
(:mod:`mcepm.sim.response`). The prefetcher only fills *free* slots of the store (it never
evicts), so a slot the loop is reading is never written. Store look-ups and insertions of both
threads go through the response's lock; the loop waits for a column the prefetcher is computing
instead of computing it twice. The thread runs at a lower priority (nice + 10, Linux), so workers
that already fill every core lose little to it.

Measured (``benchmarks/bench_prefetch.py``, 2-core machine, paper protocol to 4 eps_y): the loop's
own column solves drop from 1 746 / 6 452 / 9 870 to about 220 / 1 529 / 2 848 at n = 32 / 64 / 80,
but the speed ratio (off / on) is 0.95 / 0.95 / 0.77, i.e. the runs take 5-30 % longer (not
isolated; the likely cause is the prefetch thread's back-substitutions, about as many again,
streaming the factor through the memory bandwidth and cache the loop's column sums need). It is
therefore off unless asked for (``dynamics.prefetch_columns = true``), for machines where a run has
idle cores and memory bandwidth to spare; it never changes a result.
"""

from __future__ import annotations

import os
import queue
import threading

import numpy as np


def node_neighbours(triangles: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Elements sharing a node with each element, as CSR ``(indptr (n_el + 1,), indices)`` with
    sorted indices (the element itself excluded); ``triangles (n_el, 3)`` node ids (periodic
    images share ids, so neighbours across the box edge count)."""
    from scipy import sparse

    n_el = triangles.shape[0]
    incidence = sparse.csr_matrix(
        (np.ones(3 * n_el), (np.repeat(np.arange(n_el), 3), triangles.ravel())),
        shape=(n_el, n_nodes),
    )
    adjacency = (incidence @ incidence.T).tocsr()
    adjacency.setdiag(0)
    adjacency.eliminate_zeros()
    adjacency.sort_indices()
    return adjacency.indptr.astype(np.int64), adjacency.indices.astype(np.int64)


def prefetch_enabled(requested: bool | None) -> bool:
    """Whether to prefetch: only when asked (``dynamics.prefetch_columns = true``). Unset means off:
    on the 2-core machine of ``benchmarks/RESULTS.md`` prefetching avoids 71-88 % of the loop's
    column solves but makes the run 5-30 % slower (n = 32-80), so it is not a default."""
    return bool(requested)


class ColumnPrefetcher:
    """Background computation of the columns of ``response`` (a
    :class:`~mcepm.sim.response.StressResponse`) for the neighbours of elements that start events.

    ``factor``: a second factorisation of the response's matrix (one per thread). Start with
    :meth:`start`, stop with :meth:`stop` (idempotent; the run loop does both)."""

    def __init__(self, response, factor, neighbours: tuple[np.ndarray, np.ndarray]):
        self._response = response
        self._factor = factor
        self._indptr, self._indices = neighbours
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._requested = np.zeros(response.problem.mesh.n_el, dtype=bool)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.in_flight = -1  # element being computed (read and written under response.lock)
        self.done = threading.Event()
        self.done.set()
        self.computed = 0  # columns this prefetcher stored

    def start(self) -> None:
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._work, daemon=True, name="column-prefetch")
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def anticipate(self, elements: np.ndarray) -> None:
        """Queue the neighbours of ``elements`` ``(k,)`` that have no column and were never
        queued."""
        if self._thread is None or elements.size == 0:
            return
        store = self._response.store
        candidates = np.concatenate(
            [self._indices[self._indptr[e] : self._indptr[e + 1]] for e in elements.tolist()]
        )
        candidates = np.unique(candidates)
        fresh = candidates[~self._requested[candidates]]
        fresh = fresh[[element not in store for element in fresh.tolist()]]
        self._requested[fresh] = True
        for element in fresh.tolist():
            self._queue.put(element)

    def _work(self) -> None:
        try:  # Linux: a thread's own nice value
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
        except (AttributeError, OSError):
            pass
        response, store = self._response, self._response.store
        buffer = np.empty(store.slab.shape[1:], dtype=np.float32)
        while not self._stop.is_set():
            try:
                element = self._queue.get(timeout=0.05)
            except queue.Empty:
                continue
            with response.lock:
                if element in store or len(store) >= store.capacity:
                    continue
                self.in_flight = element
                self.done.clear()
            try:
                response.compute_column(element, buffer, factor=self._factor)
                with response.lock:
                    if element not in store and len(store) < store.capacity:
                        store.slab[store.insert(element)] = buffer
                        self.computed += 1
            finally:
                with response.lock:
                    self.in_flight = -1
                    self.done.set()


__all__ = ["ColumnPrefetcher", "node_neighbours", "prefetch_enabled"]
