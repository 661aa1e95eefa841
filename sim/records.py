"""In-memory records of a run: stress-strain curve, event log, avalanches, snapshots.

All records grow by appending; :meth:`RunRecorder.to_arrays` gives plain numpy arrays (what the HDF5
writer stores) and :meth:`RunRecorder.from_arrays` rebuilds a recorder from them
(checkpoint/resume).

* stress-strain, one row per recorded instant (after every sub-step and at every avalanche trigger):
  ``substep, strain, time, sigma, p, sigma_xy, n_active`` (macroscopic, loading frame).
* event log, one entry per (sub-step, plastic element): ``event_substep, event_strain,
  event_element, event_d_eps_p, event_tension`` (flat arrays, sorted by sub-step).
* event starts, one entry per started event: ``start_substep`` (sub-step count when it started; the
  trigger of an avalanche starts at the count before the avalanche's first sub-step),
  ``start_strain``, ``start_element``, ``start_tension`` (started with ``p < 0``).
* avalanches: ``avalanche_substep`` (sub-step count when it was triggered), ``avalanche_strain``,
  ``avalanche_element`` (the triggering element).
* biaxial sample only (:attr:`Model.biaxial`), one entry per stress-strain row: ``eps_v``
  (area change from the confined reference, > 0 dilation), ``sigma_1`` (platen force per unit
  width) and ``sigma_3`` (lateral mean stress, ``= p`` by equilibrium between frictionless
  platens; rough platens' shear moves it off p), compression positive;
  ``strain`` is then the axial shortening ``eps_a``, ``sigma`` is ``q`` and ``p`` is ``s``.
* probes: ``probe_stress`` ``(n_rows, 3, n_probes)``, the Voigt stress of ``output.probe_elements``
  at every stress-strain row (e.g. one element's stress trajectory, paper Fig. 2).
* snapshots: full element fields at requested strains.
"""

from __future__ import annotations

import numpy as np

from mcepm.sim.dynamics import SubstepRecord
from mcepm.sim.model import Model, ModelState

STRESS_STRAIN_COLUMNS = ("substep", "strain", "time", "sigma", "p", "sigma_xy", "n_active")
EVENT_FIELDS = ("event_substep", "event_strain", "event_element", "event_d_eps_p", "event_tension")
EVENT_DTYPES = (np.int64, np.float64, np.int32, np.float64, bool)
START_FIELDS = ("start_substep", "start_strain", "start_element", "start_tension")
START_DTYPES = (np.int64, np.float64, np.int32, bool)
AVALANCHE_FIELDS = ("avalanche_substep", "avalanche_strain", "avalanche_element")
BIAXIAL_COLUMNS = ("eps_v", "sigma_1", "sigma_3")
SNAPSHOT_FIELDS = ("stress", "eigenstrain", "cohesion", "active", "plastic_strain", "event_count")


def _active_count(state) -> int:
    """The number of plastic elements: ``len(active_elements)`` of a working state (kept by the
    dynamics), else a count of ``active``."""
    listed = getattr(state, "active_elements", None)
    return int(np.count_nonzero(state.active)) if listed is None else int(listed.size)


class GrowingTable:
    """Columns of fixed dtypes that grow by appending, in chunks of numpy buffers (no Python object
    per entry: a record of millions of sub-steps costs its bytes only).

    ``columns``: ``{name: (dtype, width)}``, ``width`` 0 for a column of scalars, else the length
    of each entry's row. :meth:`append` adds ``k`` entries (scalars are repeated ``k`` times);
    :meth:`column` gives a copy of the filled part, ``(size,)`` or ``(size, width)``. A full chunk
    is never copied: the next one is twice as large (from ``capacity`` up to
    :attr:`MAX_CHUNK` entries), so growing costs no more than the new chunk, not three times the
    data as a doubling buffer that copies itself does (the largest records, the event log of an
    n = 320 run, are gigabytes)."""

    #: entries of the largest chunk (a sub-step's entries may make a larger one)
    MAX_CHUNK = 1 << 20

    def __init__(self, columns: dict[str, tuple[type, int]], capacity: int = 1024):
        self._columns = columns
        self._chunks: list[dict[str, np.ndarray]] = []
        self._filled: list[int] = []
        self._next_capacity = max(int(capacity), 1)
        self.size = 0

    def _new_chunk(self, count: int) -> None:
        capacity = max(count, self._next_capacity)
        self._next_capacity = min(2 * self._next_capacity, self.MAX_CHUNK)
        self._chunks.append(
            {
                name: np.empty((capacity, width) if width else capacity, dtype)
                for name, (dtype, width) in self._columns.items()
            }
        )
        self._filled.append(0)

    def append(self, count: int, **values) -> None:
        """Append ``count`` entries: each column's value is an array of ``count`` entries or a
        scalar (or, for a column of rows, one row) repeated."""
        if count == 0:
            return
        if self._chunks:
            chunk, filled = self._chunks[-1], self._filled[-1]
            room = next(iter(chunk.values())).shape[0] - filled
        else:
            room = 0
        if room < count:  # the entries of one append stay together, in a fresh chunk
            self._new_chunk(count)
            chunk, filled = self._chunks[-1], 0
        stop = filled + count
        for name, value in values.items():
            chunk[name][filled:stop] = value
        self._filled[-1] = stop
        self.size += count

    def column(self, name: str) -> np.ndarray:
        dtype, width = self._columns[name]
        parts = [
            chunk[name][:filled] for chunk, filled in zip(self._chunks, self._filled, strict=True)
        ]
        if not parts:
            return np.empty((0, width) if width else 0, dtype)
        return np.concatenate(parts)


def _event_table(fields, dtypes) -> GrowingTable:
    return GrowingTable({name: (dtype, 0) for name, dtype in zip(fields, dtypes, strict=True)})


class RunRecorder:
    """Accumulates the records of one run (see the module docstring for the fields) in
    :class:`GrowingTable` buffers: the stress-strain rows ``(n, 7)`` float64 (then ``substep`` and
    ``n_active`` as int64, as :meth:`to_arrays` always gave them), the event log and the starts
    in their stored dtypes."""

    def __init__(self):
        self._rows = GrowingTable({"row": (np.float64, len(STRESS_STRAIN_COLUMNS))})
        self._events = _event_table(EVENT_FIELDS, EVENT_DTYPES)
        self._starts = _event_table(START_FIELDS, START_DTYPES)
        self.avalanches: list[tuple[int, float, int]] = []
        self.snapshots: list[dict[str, np.ndarray]] = []
        self.probe_stress: list[np.ndarray] = []
        self._biaxial = GrowingTable({"row": (np.float64, len(BIAXIAL_COLUMNS))})

    @property
    def row_count(self) -> int:
        """Stress-strain rows recorded so far."""
        return self._rows.size

    def record_stress(self, model: Model, state: ModelState) -> None:
        """Append the macroscopic stress of ``state``."""
        mean = model.mean_stress(state.stress)
        sigma, pressure, sigma_xy = model.macroscopic_stress(state.stress, mean=mean)
        self._rows.append(
            1,
            row=(
                state.substep,
                state.strain,
                state.time,
                sigma,
                pressure,
                sigma_xy,
                _active_count(state),
            ),
        )
        probes = model.parameters.output.probe_elements
        if probes:
            self.probe_stress.append(state.stress[:, list(probes)])
        if model.biaxial:
            self._biaxial.append(
                1, row=model.biaxial_record(state.stress, state.eigenstrain, mean=mean)
            )

    def record_substep(self, model: Model, state: ModelState, record: SubstepRecord) -> None:
        """Append one sub-step: its plastic increments and the stress after it."""
        self._events.append(
            record.elements.size,
            event_substep=state.substep,
            event_strain=state.strain,
            event_element=record.elements,
            event_d_eps_p=record.d_eps_p,
            event_tension=record.tension,
        )
        self._record_starts(state, record.started)
        self.record_stress(model, state)

    def extend_substeps(
        self, *, strain, events, starts, rows, probe_rows=None, biaxial_rows=None
    ) -> None:
        """Append the records of consecutive sub-steps at one ``strain`` made elsewhere
        (:mod:`mcepm.sim.compiled_substeps`): ``events`` ``(substep, element, d_eps_p,
        tension)`` and ``starts`` ``(substep, element, tension)`` as arrays in the stored dtypes,
        ``rows`` ``(r, 7)`` stress-strain rows, ``probe_rows`` ``(r, 3, n_probes)`` or None,
        ``biaxial_rows`` ``(r, 3)`` (``eps_v, sigma_1, sigma_3``) or None."""
        substep, element, d_eps_p, tension = events
        self._events.append(
            element.size,
            event_substep=substep,
            event_strain=strain,
            event_element=element,
            event_d_eps_p=d_eps_p,
            event_tension=tension,
        )
        substep, element, tension = starts
        self._starts.append(
            element.size,
            start_substep=substep,
            start_strain=strain,
            start_element=element,
            start_tension=tension,
        )
        self._rows.append(rows.shape[0], row=rows)
        if probe_rows is not None:
            self.probe_stress.extend(probe_rows.copy())
        if biaxial_rows is not None:
            self._biaxial.append(biaxial_rows.shape[0], row=biaxial_rows)

    def _record_starts(self, state: ModelState, elements: np.ndarray) -> None:
        self._starts.append(
            elements.size,
            start_substep=state.substep,
            start_strain=state.strain,
            start_element=elements,
            start_tension=state.tension[elements],
        )

    def record_avalanche(self, state: ModelState, element: int) -> None:
        """Append the trigger of an avalanche (called after the triggering element is activated)."""
        self.avalanches.append((state.substep, state.strain, element))
        self._record_starts(state, np.array([element]))

    def record_snapshot(self, state: ModelState) -> None:
        """Append the element fields of ``state`` (copies are not needed: states are immutable)."""
        self.snapshots.append(
            {
                "strain": np.float64(state.strain),
                **{name: getattr(state, name) for name in SNAPSHOT_FIELDS},
            }
        )

    def substeps_in_current_avalanche(self, state: ModelState) -> int:
        """Sub-steps since the last avalanche trigger."""
        return state.substep - (self.avalanches[-1][0] if self.avalanches else 0)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat dict of arrays: stress-strain columns, event fields and avalanche fields."""
        return dict(self.iter_arrays())

    def iter_arrays(self):
        """The ``(name, array)`` pairs of :meth:`to_arrays`, in its order, each made when it is
        asked for (a writer that stores one before asking for the next holds one copy of one
        record at a time, not of all)."""
        table = self._rows.column("row")
        for i, name in enumerate(STRESS_STRAIN_COLUMNS):
            column = table[:, i]
            yield name, column.astype(np.int64) if name in ("substep", "n_active") else column
        del table
        for log, fields in ((self._events, EVENT_FIELDS), (self._starts, START_FIELDS)):
            for name in fields:
                yield name, log.column(name)
        avalanche = np.array(self.avalanches, dtype=np.float64).reshape(-1, 3)
        yield "avalanche_substep", avalanche[:, 0].astype(np.int64)
        yield "avalanche_strain", avalanche[:, 1]
        yield "avalanche_element", avalanche[:, 2].astype(np.int64)
        if self.probe_stress:
            yield "probe_stress", np.stack(self.probe_stress)
        if self._biaxial.size:
            extra = self._biaxial.column("row")
            for i, name in enumerate(BIAXIAL_COLUMNS):
                yield name, extra[:, i]

    @classmethod
    def from_arrays(
        cls, arrays: dict[str, np.ndarray], snapshots: list[dict[str, np.ndarray]]
    ) -> "RunRecorder":
        """Rebuild a recorder from :meth:`to_arrays` output and a snapshot list."""
        recorder = cls()
        table = np.stack(
            [np.asarray(arrays[name], np.float64) for name in STRESS_STRAIN_COLUMNS], 1
        )
        recorder._rows.append(table.shape[0], row=table)
        for log, fields in ((recorder._events, EVENT_FIELDS), (recorder._starts, START_FIELDS)):
            count = int(np.asarray(arrays[fields[0]]).size)
            log.append(count, **{name: np.asarray(arrays[name]) for name in fields})
        recorder.avalanches = [
            (int(s), float(e), int(el))
            for s, e, el in zip(
                arrays["avalanche_substep"],
                arrays["avalanche_strain"],
                arrays["avalanche_element"],
                strict=True,
            )
        ]
        recorder.snapshots = list(snapshots)
        if "probe_stress" in arrays:
            recorder.probe_stress = list(arrays["probe_stress"])
        if BIAXIAL_COLUMNS[0] in arrays:
            extra = np.stack([np.asarray(arrays[name], np.float64) for name in BIAXIAL_COLUMNS], 1)
            recorder._biaxial.append(extra.shape[0], row=extra)
        return recorder
