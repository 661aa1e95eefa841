"""Synthetic run files with known answers for the validation analyses.

A :class:`FakeRun` has the attributes the analyses read from :class:`mcepm.sim.run_file.RunFile`
(``parameters``, ``mesh``, ``records``, ``complete``, ``attributes``), built from a jittered
lattice of "element" centroids (equal areas). Strains are chosen so that the measured yield strain
``max(sigma) / (2 mu)`` is exactly ``eps_y``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mcepm.sim.parameters import RunParameters


@dataclass
class FakeRun:
    parameters: RunParameters
    mesh: dict
    records: dict
    attributes: dict = field(default_factory=lambda: {"status": "complete"})

    @property
    def complete(self) -> bool:
        return True


def lattice_mesh(n: int, rng: np.random.Generator, jitter: float = 0.2) -> dict:
    """``2 n^2`` centroids of a jittered lattice in the unit box (two per n x n cell, like a
    triangulation), equal areas."""
    m = int(round(np.sqrt(2) * n))
    g = (np.arange(m) + 0.5) / m
    gx, gy = np.meshgrid(g, g)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts += rng.uniform(-jitter, jitter, pts.shape) / m
    pts = np.mod(pts, 1.0)
    return {
        "centroids": pts,
        "areas": np.full(pts.shape[0], 1.0 / pts.shape[0]),
        "lx": 1.0,
        "ly": 1.0,
    }


def stress_records(eps_y: float, strain_end: float, sigma_end_frac: float = 0.9) -> dict:
    """Stress-strain rows: elastic to the peak ``2 eps_y`` at ``eps_y``, then a drop to
    ``sigma_end_frac`` of it held to ``strain_end``; pressure 8."""
    strain = np.array([0.0, eps_y, eps_y, strain_end])
    sigma = np.array([0.0, 2.0 * eps_y, 2.0 * eps_y * sigma_end_frac, 2.0 * eps_y * sigma_end_frac])
    return {
        "strain": strain,
        "sigma": sigma,
        "p": np.full(4, 8.0),
        "sigma_xy": np.zeros(4),
        "substep": np.arange(4),
        "time": np.arange(4.0),
        "n_active": np.zeros(4, int),
    }


def make_run(
    mesh: dict,
    n: int,
    beta_deg: float,
    starts: tuple,
    eps_y: float,
    strain_end: float,
    seed: int = 0,
    phi_deg: float = 65.0,
    avalanches: dict | None = None,
) -> FakeRun:
    """A fake run with event starts ``(strain, element, tension[, substep])`` arrays and
    optionally the avalanche records (``avalanche_substep/strain/element``)."""
    strain, element, tension = starts[:3]
    substep = starts[3] if len(starts) > 3 else np.zeros(len(strain), np.int64)
    order = np.argsort(strain, kind="stable")
    records = stress_records(eps_y, strain_end)
    records.update(
        start_strain=np.asarray(strain)[order],
        start_element=np.asarray(element)[order].astype(np.int32),
        start_tension=np.asarray(tension)[order].astype(bool),
        start_substep=np.asarray(substep)[order].astype(np.int64),
    )
    if avalanches is not None:
        records.update(avalanches)
    params = RunParameters().replace(
        mesh__n=n,
        loading__beta_deg=beta_deg,
        material__phi_deg=phi_deg,
        loading__strain_max=strain_end,
        seed=seed,
    )
    return FakeRun(parameters=params, mesh=mesh, records=records)


def eshelby_lobe_starts(
    mesh: dict,
    n: int,
    beta_deg: float,
    s: float,
    n_avalanches: int,
    window: tuple,
    rng: np.random.Generator,
    per_bin: int = 2,
    bin_width: float = 5e-4,
    noise_events: int = 0,
) -> tuple:
    """Avalanches of a trigger plus one event drawn with probability proportional to the positive
    part of ``-(cos 4t + s cos 2t) / r^2`` (``t`` from the loading axis at ``beta_deg``) for
    ``3 h <= r < 0.3``; ``per_bin`` avalanches share each strain bin (independent triggers).

    The trigger starts at sub-step ``3 a`` (avalanche ``a``), the lobe event at ``3 a + 1`` (first
    generation); ``noise_events`` further events at uniformly random elements start at
    ``3 a + 2``. Returns ``((strain, element, tension, substep), avalanches)``."""
    pts = mesh["centroids"]
    h = 1.0 / n
    lo, hi = window
    n_bins = int(np.floor((hi - lo) / bin_width))
    strains, elements, substeps = [], [], []
    a_step, a_strain, a_elem = [], [], []
    for a in range(n_avalanches):
        k = (a // per_bin) % n_bins
        eps = lo + (k + 0.5) * bin_width
        t = int(rng.integers(pts.shape[0]))
        rel = pts - pts[t]
        rel -= np.round(rel)
        r = np.hypot(rel[:, 0], rel[:, 1])
        theta = np.arctan2(rel[:, 1], rel[:, 0]) - np.radians(beta_deg)
        w = np.maximum(-np.cos(4 * theta) - s * np.cos(2 * theta), 0.0)
        w = np.where((r >= 3 * h) & (r < 0.3), w / np.maximum(r, 1e-12) ** 2, 0.0)
        e = int(rng.choice(pts.shape[0], p=w / w.sum()))
        noise = rng.integers(pts.shape[0], size=noise_events).tolist()
        strains += [eps] * (2 + noise_events)
        elements += [t, e] + noise
        substeps += [3 * a, 3 * a + 1] + [3 * a + 2] * noise_events
        a_step.append(3 * a)
        a_strain.append(eps)
        a_elem.append(t)
    starts = (
        np.array(strains),
        np.array(elements),
        np.zeros(len(strains), bool),
        np.array(substeps),
    )
    avalanches = {
        "avalanche_substep": np.array(a_step),
        "avalanche_strain": np.array(a_strain),
        "avalanche_element": np.array(a_elem),
    }
    return starts, avalanches


def biaxial_window_sample(n: int = 32, seed: int = 3, settings=None):
    """``(window, centroids (n_el, 2), areas (n_el,))`` of a real biaxial mesh (``n`` elements
    across W, mesh seed ``seed``) and its measurement window: the field on which the estimator
    checks of the synthetic-band studies run."""
    from mcepm.sim.model import build_mesh
    from mcepm.validation.observables.biaxial_analysis import sample_window
    from mcepm.validation.observables.run_analysis import AnalysisSettings

    parameters = RunParameters.from_dict({"mesh": {"n": n, "geometry": "biaxial"}, "seed": seed})
    mesh = build_mesh(parameters)
    centroids, areas = mesh.centroids(), mesh.areas()
    window = sample_window(
        centroids, (mesh.lx, mesh.ly), n, settings if settings is not None else AnalysisSettings()
    )
    return window, centroids, areas
