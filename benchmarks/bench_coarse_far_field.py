"""A far field from a coarser finite-element mesh: one cheap solve that keeps the platens and the
membrane, measured against the fine mesh's exact columns.

The biaxial sample's far field cannot come from a continuum kernel (its membrane changes the field
by the field's own size, ``bench_biaxial_kernel.py``), and a solve on the sample's own mesh is
27 ms at N = 160. A finite-element solve on a **coarser mesh of the same sample**, with the same
boundary conditions, carries the platens and the membrane by construction and costs a fraction of
that. What it gets wrong is what any coarse representation does: the source is smeared over a
few coarse elements and the stress is read back by interpolation. This measures how much, against
the fine mesh's exact response columns, on the rings the fast backend takes from its far field.

The coarse far field of a source element ``s`` (centroid ``x_s``, area ``A_s``), per unit
eigenstrain of a mode ``m``:

1. *spread*: the coarse elements ``e`` whose centroids span the Delaunay triangle (of all coarse
   centroids) that holds ``x_s`` get the eigenstrain ``m A_s w_e / A_e``, ``w_e`` the barycentric
   weights of ``x_s``: the total eigenstrain moment ``A_s m`` and its first moment (the source's
   position) are kept exactly (outside the centroids' hull: the nearest coarse element);
2. *solve*: one solve on the coarse mesh (``StressResponse.full``), its own eigenstress taken off
   the loaded elements as everywhere;
3. *read*: the coarse element stresses, linearly interpolated at the fine centroids on the same
   Delaunay triangulation (nearest element outside the hull).

In the periodic cell the same construction (with the centroids' periodic images) is compared
side by side with the periodic continuum kernel the fast backend uses there, so the coarse mesh's
error can be read against a far field whose faithfulness is being measured
(`studies/fast_backend_faithfulness/plan.md`). Printed per geometry, coarsening factor and source:
the relative RMS error ``|fine - coarse| / |fine|`` over both shear modes and the three stress
components on the rings ``[12 h, 24 h)`` and ``[24 h, 48 h)``; then the time of one coarse solve
(two right-hand sides, the two modes) at ``--time-n`` against the fine mesh's.

Usage: python benchmarks/bench_coarse_far_field.py [--n 80] [--factors 2 3 4]
       [--distances 2 8 20 40] [--time-n 160]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from field_errors import response_column as fine_column  # benchmarks/field_errors.py
from field_errors import ring_errors  # (the scripts run from this folder)
from scipy.spatial import Delaunay, cKDTree

from mcepm.sim.coarse_far_field import fit_weights
from mcepm.sim.model import build_model
from mcepm.sim.parameters import preset
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel

#: Unit eigenstrain modes (Voigt, engineering shear): axial shear and simple shear.
MODES = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0]])


def model_of(geometry: str, n: int):
    """The quick preset's exact model of ``geometry`` with ``n`` cells across (seed 1)."""
    base = preset("quick") if geometry == "periodic" else preset("quick", "biaxial")
    return build_model(base.replace(mesh__n=n, seed=1))


class CoarseReader:
    """Spreading onto and reading from a coarse model's element centroids (Delaunay of the
    centroids; in the periodic cell of their nine images, so both work across the cell's edges).

    ``points``: the triangulated points ``(m, 2)``; ``owner``: the coarse element of each ``(m,)``.
    """

    def __init__(self, coarse, periodic: bool):
        mesh = coarse.mesh
        centroids = mesh.centroids()
        n_el = centroids.shape[0]
        if periodic:
            shifts = [(i * mesh.lx, j * mesh.ly) for i in (-1, 0, 1) for j in (-1, 0, 1)]
            self.points = np.concatenate([centroids + shift for shift in shifts])
            self.owner = np.tile(np.arange(n_el), len(shifts))
        else:
            self.points = centroids
            self.owner = np.arange(n_el)
        self.triangulation = Delaunay(self.points)
        self.tree = cKDTree(centroids)
        self.box = (mesh.lx, mesh.ly)
        self.periodic = periodic

    def weights(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Coarse elements ``(m, 3)`` and barycentric weights ``(m, 3)`` of ``targets (m, 2)``
        (the nearest element with weight 1 outside the hull)."""
        if self.periodic:
            targets = np.mod(targets, self.box)
        simplex = self.triangulation.find_simplex(targets)
        inside = simplex >= 0
        elements = np.zeros((targets.shape[0], 3), dtype=np.int64)
        weights = np.zeros((targets.shape[0], 3))
        transform = self.triangulation.transform[simplex[inside]]  # (k, 3, 2)
        partial = np.einsum("kij,kj->ki", transform[:, :2], targets[inside] - transform[:, 2])
        weights[inside] = np.column_stack([partial, 1.0 - partial.sum(1)])
        elements[inside] = self.owner[self.triangulation.simplices[simplex[inside]]]
        _, nearest = self.tree.query(targets[~inside])
        elements[~inside, 0] = nearest
        weights[~inside, 0] = 1.0
        return elements, weights

    def read(self, coarse_stress: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """Coarse element stresses ``(3, n_coarse)`` read at ``targets (m, 2)``: ``(3, m)``."""
        elements, weights = self.weights(targets)
        return np.einsum("cmk,mk->cm", coarse_stress[:, elements], weights)


class SmoothReader:
    """Spreading and reading by the backend's moving least-squares linear fit
    (:func:`mcepm.sim.coarse_far_field.fit_weights`: weights ``A_e (1 - (d / radius)^2)^2`` over
    the coarse centroids within ``radius`` of a point, the radius grown where fewer than
    ``MIN_NEIGHBOURS`` lie within it): the functional that gives the fit's value at the point.
    Its weights sum to one and reproduce the point's position, so as a spreading it keeps the
    source's moment and first moment, like the barycentric one, but spreads the source over more
    elements, and as a reading it averages the coarse mesh's own element-to-element scatter
    instead of interpolating it."""

    def __init__(self, coarse, periodic: bool, radius: float):
        mesh = coarse.mesh
        self.centroids = mesh.centroids()
        self.areas = coarse.areas
        self.box = (mesh.lx, mesh.ly) if periodic else None
        self.radius = radius

    def weights(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Padded ``(m, k_max)`` elements and weights of ``targets (m, 2)``."""
        fit = fit_weights(targets, self.centroids, self.areas, self.radius, self.box)
        counts = np.diff(fit.indptr)
        elements = np.zeros((targets.shape[0], counts.max()), dtype=np.int64)
        weights = np.zeros((targets.shape[0], counts.max()))
        slot = np.arange(fit.nnz) - np.repeat(fit.indptr[:-1], counts)
        rows = np.repeat(np.arange(targets.shape[0]), counts)
        elements[rows, slot], weights[rows, slot] = fit.indices, fit.data
        return elements, weights

    read = CoarseReader.read


def coarse_field(coarse, reader: CoarseReader, source: np.ndarray, area: float, targets):
    """The coarse far field ``(n_modes, 3, m)`` at ``targets`` of a unit eigenstrain of each mode
    on a fine element at ``source`` (centroid) of area ``area``."""
    elements, weights = reader.weights(source[None, :])
    elements, weights = elements[0], weights[0]
    keep = weights != 0.0
    elements, weights = elements[keep], weights[keep]
    coarse_areas = coarse.areas[elements]
    out = []
    for mode in MODES:
        increments = mode[:, None] * (area * weights / coarse_areas)[None, :]  # (3, k)
        out.append(reader.read(coarse.response.full(elements, increments), targets))
    return np.stack(out)


def sources(model, geometry: str, distances) -> list[tuple[str, float, int]]:
    """``(where, d / h, element)``: the centre of the periodic cell; in the biaxial sample the
    elements nearest to mid-height ``d`` from the left membrane and mid-width ``d`` from the
    lower platen."""
    mesh = model.mesh
    centroids = mesh.centroids()

    def nearest(point) -> int:
        return int(np.argmin(np.hypot(*(centroids - np.asarray(point)).T)))

    if geometry == "periodic":
        return [("centre", float("nan"), nearest((0.5 * mesh.lx, 0.5 * mesh.ly)))]
    out = []
    for d in distances:
        if d * mesh.h <= 0.5 * mesh.lx:
            out.append(("membrane", d, nearest((d * mesh.h, 0.5 * mesh.ly))))
        if d * mesh.h <= 0.5 * mesh.ly:
            out.append(("platen", d, nearest((0.5 * mesh.lx, d * mesh.h))))
    return out


def time_solves(geometry: str, n: int, factors, repeats: int = 5) -> None:
    """Median time of one two-mode solve on the mesh of ``n`` cells and of each coarser one."""
    print(f"one solve, two right-hand sides ({geometry}, median of {repeats}):")
    reference = None
    for factor in (1, *factors):
        model = model_of(geometry, int(round(n / factor)))
        response = model.response
        loads = response._element_loads(np.array([0]), response._mode_stress[:, None, :])
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            response._solve(loads)
            times.append(time.perf_counter() - start)
        median = float(np.median(times))
        reference = median if reference is None else reference
        print(
            f"   n = {model.mesh.lx / model.mesh.h:5.0f} ({model.mesh.n_el:7d} elements, "
            f"factor {factor}): {1e3 * median:7.2f} ms  ({reference / median:5.1f}x faster)"
        )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=80, help="fine cells across the width")
    parser.add_argument("--factors", type=float, nargs="+", default=[2.0, 3.0, 4.0])
    parser.add_argument("--distances", type=float, nargs="+", default=[2, 8, 20, 40])
    parser.add_argument(
        "--smooth", type=float, nargs="*", default=[1.5, 2.5], help="fit radii, coarse spacings"
    )
    parser.add_argument("--time-n", type=int, default=160, help="0 skips the timing")
    arguments = parser.parse_args(argv)
    started = time.perf_counter()
    print(
        "geometry   factor  source      d/h   far field          against fine FE on"
        " [12h, 24h) [24h, 48h) | against the continuum kernel (periodic)"
    )
    for geometry in ("periodic", "biaxial"):
        fine = model_of(geometry, arguments.n)
        mesh = fine.mesh
        centroids, h = mesh.centroids(), mesh.h
        chosen = sources(fine, geometry, arguments.distances)
        columns = {element: fine_column(fine, element) for _, _, element in chosen}
        separations = {}
        for _, _, element in chosen:
            separation = centroids - centroids[element]
            if geometry == "periodic":
                separation -= np.round(separation / [mesh.lx, mesh.ly]) * [mesh.lx, mesh.ly]
            separations[element] = separation
        if geometry == "periodic":
            moduli = fine.problem.moduli
            kernel = periodic_eshelby_kernel(moduli, mesh.lx, mesh.ly, volumetric=False)
            for where, d, element in chosen:
                separation = separations[element]
                r = np.hypot(*separation.T)
                far = r > 0
                field = fine.areas[element] * kernel.stress(separation[far, 0], separation[far, 1])
                errors = ring_errors(columns[element][..., far], field, r[far], h)
                print(
                    f"{geometry:9s}  {'-':>6s}  {where:9s} {d:5.0f}   {'continuum kernel':<18s}"
                    f" {errors[0]:>6.3f} {errors[1]:>6.3f}"
                )
        for factor in arguments.factors:
            coarse = model_of(geometry, int(round(arguments.n / factor)))
            periodic = geometry == "periodic"
            readers = {"coarse, linear": CoarseReader(coarse, periodic)}
            for smooth in arguments.smooth:
                readers[f"coarse, fit {smooth:g} hc"] = SmoothReader(
                    coarse, periodic, smooth * coarse.mesh.h
                )
            for name, reader in readers.items():
                for where, d, element in chosen:
                    r = np.hypot(*separations[element].T)
                    far = r > 0
                    field = coarse_field(
                        coarse, reader, centroids[element], fine.areas[element], centroids[far]
                    )
                    errors = ring_errors(columns[element][..., far], field, r[far], h)
                    row = f"{geometry:9s}  {factor:6.1f}  {where:9s} {d:5.0f}   {name:<18s}"
                    if periodic:  # the coarse field's own error: against the continuum kernel
                        separation = separations[element][far]
                        smooth_field = fine.areas[element] * kernel.stress(*separation.T)
                        own = ring_errors(smooth_field, field, r[far], h)
                        row += f" {errors[0]:>6.3f} {errors[1]:>6.3f}"
                        row += f" | {own[0]:>6.3f} {own[1]:>6.3f}"
                    else:
                        row += f" {errors[0]:>6.3f} {errors[1]:>6.3f}"
                    print(row, flush=True)
    if arguments.time_n:
        time_solves("biaxial", arguments.time_n, arguments.factors)
    print(f"({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
