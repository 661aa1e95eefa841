"""Bounded least-recently-used store of response columns in one preallocated float32 slab.

A response column of an element is a float32 array ``(n_modes, 3 n_el)`` (see
:mod:`mcepm.sim.response`). The store keeps up to ``capacity`` of them as rows of one slab
``(capacity, n_modes, 3 n_el)``, so a sum over columns reads them in place (no per-column arrays to
allocate or free) and a slot freed by eviction is reused.

Eviction is least-recently-used, a *use* being a look-up or an insertion, in call order: every use
gets the next stamp of a counter and the slot with the smallest stamp is evicted. This is the order
of an ``OrderedDict`` moved-to-end on every use, so the same columns are computed as with the
per-column dictionary it replaces (only speed depends on the store, never results).

The slab is allocated once with ``np.empty``; the operating system backs it with memory only as
slots are first written, and on some virtual machines that first touch costs about as much as the
column's solve. A large slab is therefore pre-faulted by a background thread
(``madvise(MADV_POPULATE_WRITE)``, Linux >= 5.14; it releases the GIL and silently does nothing
elsewhere), ahead of the slots' first use.
"""

from __future__ import annotations

import ctypes
import sys
import threading

import numpy as np

#: Slabs larger than this are pre-faulted in the background.
PREFAULT_BYTES = 64 * 2**20
_CHUNK_BYTES = 32 * 2**20
_MADV_POPULATE_WRITE = 23


def _prefault(array: np.ndarray) -> None:
    """Fault in the pages of ``array`` chunk by chunk (keeps a reference until done)."""
    try:
        madvise = ctypes.CDLL(None, use_errno=True).madvise
    except (OSError, AttributeError):
        return
    madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    page = 4096
    start = -(-array.ctypes.data // page) * page
    end = (array.ctypes.data + array.nbytes) // page * page
    for offset in range(start, end, _CHUNK_BYTES):
        if madvise(offset, min(_CHUNK_BYTES, end - offset), _MADV_POPULATE_WRITE) != 0:
            return  # not supported (or no memory): first writes fault the pages instead


class ColumnStore:
    """Up to ``capacity`` columns of shape ``(n_modes, size)`` of ``n_items`` elements.

    Attributes
    ----------
    slab : ndarray ``(capacity, n_modes, size)`` float32
        Slot ``s`` holds the column of the element stored there.
    capacity : int
    """

    def __init__(self, capacity: int, n_modes: int, size: int, n_items: int):
        self.capacity = max(int(capacity), 0)
        self.slab = np.empty((self.capacity, n_modes, size), dtype=np.float32)
        self._slot_of = np.full(n_items, -1, dtype=np.int64)  # element -> slot
        self._item_of = np.full(self.capacity, -1, dtype=np.int64)  # slot -> element
        self._stamp = np.zeros(self.capacity, dtype=np.int64)  # last use of each slot
        self._clock = 0
        self._filled = 0
        if self.slab.nbytes > PREFAULT_BYTES and sys.platform.startswith("linux"):
            threading.Thread(
                target=_prefault, args=(self.slab,), daemon=True, name="column-slab-prefault"
            ).start()

    def __len__(self) -> int:
        return self._filled

    def __contains__(self, element: int) -> bool:
        return bool(self._slot_of[element] >= 0)

    def lookup(self, elements: np.ndarray) -> np.ndarray | None:
        """Slots ``(k,)`` of ``elements`` ``(k,)``, all marked as used in order, if every one is
        stored; else None and nothing is marked (use :meth:`slot` and :meth:`insert` in order)."""
        slots = self._slot_of[elements]
        if slots.size and slots.min() < 0:
            return None
        self._stamp[slots] = np.arange(self._clock, self._clock + slots.size)
        self._clock += slots.size
        return slots

    def slot(self, element: int) -> int:
        """Slot of ``element`` (marked as just used), or -1 if it is not stored."""
        slot = int(self._slot_of[element])
        if slot >= 0:
            self._stamp[slot] = self._clock
            self._clock += 1
        return slot

    def insert(self, element: int) -> int:
        """A slot for a new ``element`` (not stored yet), evicting the least recently used column
        when the store is full; the caller fills ``slab[slot]``. Needs ``capacity > 0``."""
        if self.capacity == 0:
            raise ValueError("a ColumnStore of capacity 0 stores nothing")
        if self._filled < self.capacity:
            slot = self._filled
            self._filled += 1
        else:
            slot = int(np.argmin(self._stamp))
            self._slot_of[self._item_of[slot]] = -1
        self._slot_of[element] = slot
        self._item_of[slot] = element
        self._stamp[slot] = self._clock
        self._clock += 1
        return slot
