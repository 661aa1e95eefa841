"""Per-element plastic activity of a run, in strain windows or at one sub-step.

Conventions (read with :mod:`mcepm.sim.records`)
-------------------------------------------------
* **Strains are absolute** (``mcepm.sim`` units: ``eps_y`` is about 3-4 at the default
  parameters). Helpers that take strains in units of the yield strain say so (``*_frac``).
* **Yield strain.** :func:`measured_yield_strain` is the paper's ``eps_y = sigma_y / (2 mu)`` with
  ``sigma_y`` the largest macroscopic shear stress of the run (for a run that is still hardening at
  its end this is the flow stress reached there; since the macroscopic stress never exceeds
  ``2 mu eps``, every strain ``eps <= eps_y`` precedes the stress peak).
  :func:`nominal_yield_strain` is the a-priori local-strength estimate of
  :func:`mcepm.sim.parameters.nominal_yield_strain`.
* **Windows are half open**, ``strain_min <= eps < strain_max``.
* **Event starts** (``start_*`` records): one entry per plastic event (the trigger of an avalanche
  and every event it sets off), at the strain of its avalanche. The default protocol is
  quasistatic -- the strain only changes between avalanches -- so the starts in a strain window
  are the events of the avalanches triggered in that window. This is the activity used for
  ``S(r)`` and ``C(r, d_eps)``: each event counts once, where it started.
* **Plastic elements** (``event_*`` records): one entry per (sub-step, plastic element); an
  element is plastic at a sub-step if it took a plastic increment during it.
* **Tension events** start with ``p < 0`` (the sim's tension rule drops the friction term there);
  ``exclude_tension=True`` drops them (starts flagged ``start_tension``, increments flagged
  ``event_tension``).
* Activities are arrays of shape ``(n_el,)`` (counts, float) or sparse matrices of shape
  ``(n_bins, n_el)`` (one row per strain bin); :func:`activity_fields` rasterises them onto a
  :class:`~mcepm.validation.observables.density.NearestElementMap` grid, density per unit area.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sparse

from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.validation._checks import finite_array, finite_float, int_at_least, positive_float
from mcepm.validation.observables.density import NearestElementMap, activity_density

_START_KEYS = ("start_strain", "start_element", "start_tension")
_EVENT_KEYS = ("event_substep", "event_strain", "event_element", "event_tension")


@dataclass(frozen=True, eq=False)
class RunGeometry:
    """Mesh data of a run needed by the analyses.

    Parameters
    ----------
    centroids : numpy.ndarray, shape (n_el, 2)
    areas : numpy.ndarray, shape (n_el,)
    box : tuple of float
        ``(lx, ly)``.
    n : int
        Mesh resolution parameter (``h = sqrt(lx ly) / n``).
    beta_deg : float
        Loading angle: the extension axis points ``beta_deg`` from the box x axis.
    spacing : float or None
        The element size where it is not ``sqrt(lx ly) / n``: a biaxial sample's measurement
        window (``box`` is then the window, :mod:`mcepm.validation.observables.window`).
    """

    centroids: np.ndarray
    areas: np.ndarray
    box: tuple[float, float]
    n: int
    beta_deg: float
    spacing: float | None = None

    @property
    def n_el(self) -> int:
        return int(self.areas.size)

    @property
    def h(self) -> float:
        """Mesh spacing ``sqrt(lx ly) / n`` (or ``spacing`` when set)."""
        if self.spacing is not None:
            return self.spacing
        return math.sqrt(self.box[0] * self.box[1]) / self.n

    def element_map(self, cells_per_h: int = 4) -> NearestElementMap:
        """Nearest-element map on a grid of about ``cells_per_h`` cells per mesh spacing (the same
        shape for every run of the same mesh size, so maps of different runs can be averaged)."""
        k = int_at_least("cells_per_h", cells_per_h, 1)
        if self.spacing is not None:  # a window: the raster of mcepm.validation.observables.window
            shape = (
                max(round(k * self.box[1] / self.spacing), 2),
                max(round(k * self.box[0] / self.spacing), 2),
            )
            return NearestElementMap.build(self.centroids, self.box, shape)
        shape = (
            round(k * self.n * self.box[1] / math.sqrt(self.box[0] * self.box[1])),
            round(k * self.n * self.box[0] / math.sqrt(self.box[0] * self.box[1])),
        )
        return NearestElementMap.build(self.centroids, self.box, shape)


def run_geometry(run) -> RunGeometry:
    """:class:`RunGeometry` of a :class:`mcepm.sim.run_file.RunFile`."""
    mesh = run.mesh
    box = (float(mesh["lx"]), float(mesh["ly"]))
    centroids = np.mod(np.asarray(mesh["centroids"], dtype=float), box)
    return RunGeometry(
        centroids=centroids,
        areas=np.asarray(mesh["areas"], dtype=float),
        box=box,
        n=int(run.parameters.mesh.n),
        beta_deg=float(run.parameters.loading.beta_deg),
    )


def strain_of_stress(parameters, stress: float) -> float:
    """The elastic loading strain of a macroscopic shear stress: ``sigma / (2 mu)`` in the periodic
    cell, ``2 q / E'`` (axial shortening, ``E' = 4 K mu / (K + mu)``) in a biaxial sample."""
    material = parameters.material
    moduli = ElasticModuli(mu=material.mu, K=material.K)
    return moduli.loading_strain(stress, parameters.mesh.geometry)


def measured_yield_strain(run) -> float:
    """``eps_y = max(sigma) / (2 mu)`` of the run's stress-strain record (see module docstring);
    for a biaxial sample ``2 max(q) / E'`` (:func:`strain_of_stress`)."""
    sigma = np.asarray(run.records["sigma"], dtype=float)
    if sigma.size == 0 or not np.max(sigma) > 0.0:
        raise ValueError("run: the stress-strain record has no positive shear stress")
    return strain_of_stress(run.parameters, float(np.max(sigma)))


def nominal_yield_strain(run) -> float:
    """The a-priori ``eps_y`` of :func:`mcepm.sim.parameters.nominal_yield_strain` in the run's
    geometry (:func:`mcepm.sim.parameters.yield_strain_multiple`)."""
    from mcepm.sim.parameters import yield_strain_multiple

    return float(yield_strain_multiple(run.parameters))


def _starts(run, exclude_tension: bool) -> tuple[np.ndarray, np.ndarray]:
    records = run.records
    missing = [k for k in _START_KEYS if k not in records]
    if missing:
        raise ValueError(f"run: the records lack {missing} (a run file without event starts)")
    strain = np.asarray(records["start_strain"], dtype=float)
    element = np.asarray(records["start_element"], dtype=np.int64)
    if exclude_tension:
        keep = ~np.asarray(records["start_tension"], dtype=bool)
        strain, element = strain[keep], element[keep]
    return strain, element


def start_activity(
    run, strain_min: float, strain_max: float, *, exclude_tension: bool = False
) -> np.ndarray:
    """Event starts per element with ``strain_min <= eps < strain_max``, shape ``(n_el,)``."""
    lo = finite_float("strain_min", strain_min)
    hi = finite_float("strain_max", strain_max)
    if hi <= lo:
        raise ValueError(f"strain_max must be > strain_min={lo}, got {hi}")
    strain, element = _starts(run, exclude_tension)
    sel = (strain >= lo) & (strain < hi)
    n_el = int(np.asarray(run.mesh["areas"]).size)
    return np.bincount(element[sel], minlength=n_el).astype(float)


def binned_start_activity(
    run, edges: Sequence[float], *, exclude_tension: bool = False
) -> sparse.csr_matrix:
    """Event starts per strain bin and element.

    Parameters
    ----------
    run : RunFile
    edges : array_like, shape (n_bins + 1,)
        Strictly increasing absolute strains; bin ``k`` is ``[edges[k], edges[k + 1])``.
    exclude_tension : bool, default False

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n_bins, n_el)
        Counts (float). Row ``k`` is the activity of bin ``k``.
    """
    e = finite_array("edges", edges, 1)
    if e.size < 2 or np.any(np.diff(e) <= 0.0):
        raise ValueError("edges must hold >= 2 strictly increasing strains")
    strain, element = _starts(run, exclude_tension)
    k = np.searchsorted(e, strain, side="right") - 1
    sel = (k >= 0) & (k < e.size - 1)
    n_el = int(np.asarray(run.mesh["areas"]).size)
    return sparse.csr_matrix(
        (np.ones(int(sel.sum())), (k[sel], element[sel])), shape=(e.size - 1, n_el)
    )


def uniform_bins(strain_min: float, strain_max: float, width: float) -> np.ndarray:
    """Edges ``strain_min + k width`` of the whole bins that fit in ``[strain_min, strain_max]``
    (at least one bin: ``ValueError`` if ``width > strain_max - strain_min``)."""
    lo = finite_float("strain_min", strain_min)
    hi = finite_float("strain_max", strain_max)
    w = positive_float("width", width)
    n_bins = int(math.floor((hi - lo) / w * (1.0 + 1e-12)))
    if n_bins < 1:
        raise ValueError(f"width={w} exceeds the window [{lo}, {hi}]")
    return lo + w * np.arange(n_bins + 1)


def plastic_elements_at_substep(run, substep: int, *, exclude_tension: bool = False) -> np.ndarray:
    """Boolean ``(n_el,)``: elements that took a plastic increment during sub-step ``substep``."""
    step = int_at_least("substep", substep, 0)
    records = run.records
    missing = [k for k in _EVENT_KEYS if k not in records]
    if missing:
        raise ValueError(f"run: the records lack {missing}")
    sel = np.asarray(records["event_substep"]) == step
    if exclude_tension:
        sel &= ~np.asarray(records["event_tension"], dtype=bool)
    n_el = int(np.asarray(run.mesh["areas"]).size)
    active = np.zeros(n_el, dtype=bool)
    active[np.asarray(records["event_element"])[sel]] = True
    return active


def plastic_activity(
    run, strain_min: float, strain_max: float, *, exclude_tension: bool = False
) -> np.ndarray:
    """Plastic sub-steps per element with ``strain_min <= eps < strain_max``, shape ``(n_el,)``:
    how many sub-steps each element spent plastic in the avalanches of that window."""
    lo = finite_float("strain_min", strain_min)
    hi = finite_float("strain_max", strain_max)
    if hi <= lo:
        raise ValueError(f"strain_max must be > strain_min={lo}, got {hi}")
    records = run.records
    strain = np.asarray(records["event_strain"], dtype=float)
    sel = (strain >= lo) & (strain < hi)
    if exclude_tension:
        sel &= ~np.asarray(records["event_tension"], dtype=bool)
    n_el = int(np.asarray(run.mesh["areas"]).size)
    return np.bincount(np.asarray(records["event_element"])[sel], minlength=n_el).astype(float)


def activity_fields(
    element_map: NearestElementMap,
    activity,
    areas: np.ndarray | None = None,
    *,
    skip_empty: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Rasterise activities: density per unit area on the grid of ``element_map``.

    Parameters
    ----------
    element_map : NearestElementMap
    activity : array_like of shape (n_el,) or (n_rows, n_el), or a scipy sparse matrix
    areas : array_like, shape (n_el,), optional
        Element areas (default: equal areas).
    skip_empty : bool, default False
        Leave out rows with no activity.

    Returns
    -------
    fields : numpy.ndarray, shape (n_kept, ny, nx)
    rows : numpy.ndarray of int, shape (n_kept,)
        Index of each kept row in ``activity``.
    """
    if sparse.issparse(activity):
        matrix = sparse.csr_matrix(activity)
        totals = np.asarray(matrix.sum(axis=1)).ravel()
        rows = np.flatnonzero(totals > 0) if skip_empty else np.arange(matrix.shape[0])
        dense = [np.asarray(matrix[i].todense()).ravel() for i in rows]
    else:
        arr = np.asarray(activity, dtype=float)
        arr = arr.reshape((-1, arr.shape[-1]))
        rows = np.flatnonzero(arr.sum(axis=1) > 0) if skip_empty else np.arange(arr.shape[0])
        dense = [arr[i] for i in rows]
    shape = element_map.shape
    fields = np.empty((len(dense),) + shape)
    for j, row in enumerate(dense):
        fields[j] = activity_density(element_map, row, areas)
    return fields, rows


@dataclass(frozen=True)
class LedgerGeometry:
    """What the rows read of a run's geometry (:class:`RunGeometry` less its element arrays): the
    geometry a run ledger keeps (:mod:`mcepm.validation.suite.ledger`) and a synthetic run has."""

    box: tuple[float, float]
    n: int
    beta_deg: float
    spacing: float | None = None

    h = RunGeometry.h  # the mesh spacing, one definition


__all__ = [
    "LedgerGeometry",
    "RunGeometry",
    "activity_fields",
    "binned_start_activity",
    "measured_yield_strain",
    "nominal_yield_strain",
    "plastic_activity",
    "plastic_elements_at_substep",
    "run_geometry",
    "start_activity",
    "uniform_bins",
]
