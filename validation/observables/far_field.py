"""FEM single-inclusion check: the stress field of one transformed element vs the exact far field.

One element of a periodic P1 mesh gets a unit transformation strain (pure shear ``eps* = 1`` with
extension axis ``psi``, or a dilation ``eps_v = 1``) and the periodic fluctuation is solved with
zero macroscopic strain. The element stresses ``(p, sigma, sigma_xy)`` on rings
``[r0, r0 + width)`` (minimum-image distance from the source centroid, in units of the mesh spacing
``h``) are compared with the exact point-source far field of strength ``eps* A_e``
(:func:`mcepm.theory.eshelby_far_field`, exact ``1/pi``), **summed over the periodic images of the
source** (the cell is periodic; without the image sum the amplitude drifts by ~3% at ``20 h`` on an
``n = 80`` mesh).

Ring amplitude: the least-squares ``a`` of ``measured ~ a * theory + b`` on the ring. The constant
``b`` absorbs the uniform stress ``-C : eps* A_e / (lx ly)`` that a fixed macroscopic strain imposes
on a periodic cell. For the pressure ``a`` is fitted on ``p``; for the shear, one ``a`` is fitted
jointly on ``sigma`` and ``sigma_xy`` (with one offset each). ``a = 1`` is exact agreement.

Several source elements (different shapes and orientations) are used; the spread of their
amplitudes is the element-to-element variation of the discretisation error, and the bootstrap over
sources gives the interval reported by the validation suite.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mcepm.validation._checks import int_at_least, positive_float

DEFAULT_RINGS_H = (8.0, 12.0, 16.0)


def periodic_far_field(
    dx: np.ndarray,
    dy: np.ndarray,
    box: Sequence[float],
    *,
    mu: float,
    K: float,
    eps_star: float = 1.0,
    eps_v: float = 0.0,
    area: float = 1.0,
    psi: float = 0.0,
    images: int = 4,
) -> np.ndarray:
    """Exact infinite-medium far field summed over the periodic images of the source.

    ``dx, dy``: minimum-image offsets of the field points from the source (any shape ``S``);
    images ``|i|, |j| <= images`` boxes (4 converges the amplitude to < 1e-4 on ``n = 80``).
    Returns ``(3,) + S``: ``(dp, dsigma, dsigma_xy)``.
    """
    from mcepm.theory import eshelby_far_field

    lx, ly = float(box[0]), float(box[1])
    dx = np.asarray(dx, dtype=float)
    dy = np.asarray(dy, dtype=float)
    total = np.zeros((3,) + dx.shape)
    m = int_at_least("images", images, 0)
    for i in range(-m, m + 1):
        for j in range(-m, m + 1):
            total += eshelby_far_field(
                dx + i * lx,
                dy + j * ly,
                mu=mu,
                K=K,
                eps_star=eps_star,
                eps_v=eps_v,
                area=area,
                psi=psi,
            )
    return np.asarray(total)


def ring_amplitudes(
    measured: np.ndarray,
    theory: np.ndarray,
    radius_h: np.ndarray,
    ring_starts_h: Sequence[float],
    width_h: float,
) -> dict[str, np.ndarray]:
    """Least-squares amplitudes on rings (see the module docstring).

    Parameters
    ----------
    measured, theory : numpy.ndarray, shape (3, n_points)
        ``(p, sigma, sigma_xy)`` at the sampled elements.
    radius_h : numpy.ndarray, shape (n_points,)
        Distance of each point from the source, units of ``h``.
    ring_starts_h : sequence of float
        Inner radius of each ring (units of ``h``).
    width_h : float
        Ring width (units of ``h``).

    Returns
    -------
    dict with ``"pressure"`` and ``"shear"``: arrays of shape (n_rings,); NaN where the theory
    field of that component vanishes on the ring (e.g. the pressure of a dilation).
    """
    width = positive_float("width_h", width_h)
    out = {"pressure": [], "shear": []}
    for r0 in ring_starts_h:
        ring = (radius_h >= r0) & (radius_h < r0 + width)
        k = int(ring.sum())
        if k < 8:
            raise ValueError(f"ring [{r0}, {r0 + width}) h holds {k} elements; need >= 8")
        th_p = theory[0, ring]
        if np.ptp(th_p) <= 1e-12 * max(np.abs(theory[1:, ring]).max(), 1e-300):
            out["pressure"].append(np.nan)
        else:
            design = np.column_stack([th_p, np.ones(k)])
            out["pressure"].append(np.linalg.lstsq(design, measured[0, ring], rcond=None)[0][0])
        design = np.zeros((2 * k, 3))
        design[:k, 0], design[k:, 0] = theory[1, ring], theory[2, ring]
        design[:k, 1], design[k:, 2] = 1.0, 1.0
        target = np.concatenate([measured[1, ring], measured[2, ring]])
        out["shear"].append(np.linalg.lstsq(design, target, rcond=None)[0][0])
    return {key: np.array(val, dtype=float) for key, val in out.items()}


@dataclass(frozen=True, eq=False)
class FarFieldCheck:
    """Ring amplitudes of several single-element sources.

    Attributes
    ----------
    ring_starts_h : tuple of float
    width_h : float
    pressure, shear : numpy.ndarray, shape (n_sources, n_rings)
        Amplitudes (NaN pressure for a dilation source).
    sources : numpy.ndarray of int, shape (n_sources,)
    psi_deg : numpy.ndarray, shape (n_sources,)
    kind : str
        ``"shear"`` or ``"dilation"``.
    n : int
        Mesh resolution.
    """

    ring_starts_h: tuple[float, ...]
    width_h: float
    pressure: np.ndarray
    shear: np.ndarray
    sources: np.ndarray
    psi_deg: np.ndarray
    kind: str
    n: int


def single_inclusion_check(
    n: int = 80,
    *,
    seed: int = 0,
    n_sources: int = 8,
    psi_deg: Sequence[float] = (0.0, 30.0),
    ring_starts_h: Sequence[float] = DEFAULT_RINGS_H,
    width_h: float = 2.0,
    kind: str = "shear",
    mu: float = 1.0,
    K: float = 2.0,
    images: int = 4,
    problem=None,
) -> FarFieldCheck:
    """Solve one-element transformations on a periodic ``n x n`` mesh and fit ring amplitudes.

    Parameters
    ----------
    n : int, default 80
        Mesh resolution (``h = L / n``); the outer ring must stay below ``L / 2``.
    seed : int
        Seeds the mesh and the choice of source elements (nearest to random points).
    n_sources : int, default 8
        Number of source elements, solved one at a time.
    psi_deg : sequence of float
        Extension axes of the shear sources, used in turn.
    ring_starts_h, width_h
        Rings ``[r0, r0 + width_h)`` in units of ``h``.
    kind : {"shear", "dilation"}
        Pure shear ``eps* = 1`` or dilation ``eps_v = 1`` (eigenstrain ``I / 2``).
    mu, K : float
        Moduli (the sim's defaults).
    images : int
        Periodic images summed by :func:`periodic_far_field`.
    problem : mcepm.sim.elasticity.ElasticProblem, optional
        A factorised problem to reuse (its mesh and moduli are then used; ``n`` is ignored).
    """
    from mcepm.sim.elastic_moduli import ElasticModuli, pressure_and_shear
    from mcepm.sim.elasticity import ElasticProblem
    from mcepm.sim.mesh import build_periodic_mesh

    if kind not in ("shear", "dilation"):
        raise ValueError(f"kind must be 'shear' or 'dilation', got {kind!r}")
    count = int_at_least("n_sources", n_sources, 1)
    rng = np.random.default_rng([seed, 7])
    if problem is None:
        mesh = build_periodic_mesh(int_at_least("n", n, 8), rng=np.random.default_rng([seed, 0]))
        problem = ElasticProblem(mesh, ElasticModuli(mu=mu, K=K))
    mesh = problem.mesh
    moduli = problem.moduli
    if 0.5 * min(mesh.lx, mesh.ly) < (max(ring_starts_h) + width_h) * mesh.h:
        raise ValueError("ring_starts_h: the outer ring reaches beyond half the box")
    centroids = mesh.centroids()
    box = np.array([mesh.lx, mesh.ly])
    targets = rng.uniform(0.0, 1.0, (count, 2)) * box
    sources, psis, pressure, shear = [], [], [], []
    for s in range(count):
        offset = centroids - targets[s]
        offset -= np.round(offset / box) * box
        source = int(np.argmin(np.hypot(offset[:, 0], offset[:, 1])))
        psi = math.radians(float(psi_deg[s % len(psi_deg)])) if kind == "shear" else 0.0
        eigen = np.zeros((3, mesh.n_el))
        if kind == "shear":
            eigen[:, source] = [math.cos(2 * psi), -math.cos(2 * psi), 2.0 * math.sin(2 * psi)]
        else:
            eigen[:, source] = [0.5, 0.5, 0.0]
        u = problem.solve_load(problem.load_from_voigt(eigen))
        stress = problem.stress_from_voigt(np.zeros(3), u, eigen)
        rel = centroids - centroids[source]
        rel -= np.round(rel / box) * box
        radius_h = np.hypot(rel[:, 0], rel[:, 1]) / mesh.h
        sampled = (radius_h >= min(ring_starts_h)) & (radius_h < max(ring_starts_h) + width_h)
        measured = np.array(pressure_and_shear(stress[:, sampled]))
        area = float(problem.areas[source])
        theory = periodic_far_field(
            rel[sampled, 0],
            rel[sampled, 1],
            box,
            mu=moduli.mu,
            K=moduli.K,
            eps_star=1.0 if kind == "shear" else 0.0,
            eps_v=1.0 if kind == "dilation" else 0.0,
            area=area,
            psi=psi,
            images=images,
        )
        amps = ring_amplitudes(measured, theory, radius_h[sampled], ring_starts_h, width_h)
        sources.append(source)
        psis.append(math.degrees(psi))
        pressure.append(amps["pressure"])
        shear.append(amps["shear"])
    return FarFieldCheck(
        ring_starts_h=tuple(float(r) for r in ring_starts_h),
        width_h=float(width_h),
        pressure=np.array(pressure),
        shear=np.array(shear),
        sources=np.array(sources),
        psi_deg=np.array(psis),
        kind=kind,
        n=int(round(math.sqrt(mesh.lx * mesh.ly) / mesh.h)),
    )


__all__ = [
    "DEFAULT_RINGS_H",
    "FarFieldCheck",
    "periodic_far_field",
    "ring_amplitudes",
    "single_inclusion_check",
]
