"""How far the biaxial sample's finite-element response is from a continuum kernel, by distance
from the membrane and the platens: what a continuum far field there would have to correct.

The periodic cell's fast backend takes the far field beyond ``R`` from the periodic continuum
Eshelby kernel (:mod:`mcepm.sim.far_grid`). The biaxial sample has no such kernel: its sides are a
membrane (traction free for the fluctuations) and its ends frictionless rigid platens. Two
candidates are measured here against the finite-element response columns of single elements
(exact solves):

* ``plane``: the point field of the infinite plane
  (:meth:`mcepm.sim.periodic_kernel.PeriodicEshelbyKernel.plane_field`);
* ``platen images``: the plane field plus the images of the source in the two platens, repeated
  with period ``2 H`` (``--images`` pairs): a frictionless rigid wall is a mirror (``u_y = 0`` and
  no shear traction on it by symmetry), so this is the exact continuum field of a strip between
  the platens; it says nothing about the membrane.

Sources: elements nearest to points at mid-height ``d`` mesh spacings from the left membrane and
at mid-width ``d`` from the lower platen (``--distances``). For each, the relative RMS error
``|FE - K| / |K|`` over both shear modes and the three stress components on the rings ``[12 h,
24 h)`` and ``[24 h, 48 h)`` of the targets inside the sample. The baseline is the same measure in
the periodic cell of the same ``n`` against its periodic kernel (the finite-element field's own
scatter about the continuum, which no kernel removes). Each candidate is also compared with the
sample average of both fields removed ("less means"): the finite-element field has a uniform part
(the platens' gap is fixed, the membrane's traction is not) that a kernel could add in closed form.

Usage: python benchmarks/bench_biaxial_kernel.py [--n 48] [--distances 2 4 8 16 24]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from field_errors import response_column as column  # benchmarks/field_errors.py (run from here)
from field_errors import ring_errors as _ring_errors

from mcepm.sim.model import build_model
from mcepm.sim.parameters import preset
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel


def ring_errors(reference, model_field, r, h: float) -> list[float]:
    """Relative RMS error of ``model_field`` against ``reference`` on each ring, relative to the
    model field (this benchmark's measure since it was added)."""
    return _ring_errors(reference, model_field, r, h, relative_to="field")


def platen_images(kernel, source, targets, height: float, pairs: int) -> np.ndarray:
    """Plane field of the source and of its mirror images in ``y = 0`` and ``y = height``
    (period ``2 height``, ``pairs`` on each side), ``(n_modes, 3, m)``: the image of a source at
    ``y_s`` in ``y = 0`` sits at ``-y_s`` with the reflected eigenstrain, and its stress at ``t`` is
    the reflected stress of the source's field at the reflected point (``s_xy`` changes sign; the
    reflection of the field already carries that of the eigenstrain). :func:`check_images` checks
    that the sum has no shear traction on either platen."""
    dx = targets[:, 0] - source[0]
    total = np.zeros((kernel.n_modes, 3, targets.shape[0]))
    sign = np.ones((kernel.n_modes, 3, 1))
    sign[:, 2] = -1.0  # s_xy of the reflected field (which is that of the reflected source)
    for k in range(-pairs, pairs + 1):
        shift = 2.0 * k * height
        total += kernel.plane_field(dx, targets[:, 1] - source[1] - shift)
        total += sign * kernel.plane_field(dx, -targets[:, 1] - source[1] - shift)
    return total


def check_images(kernel, width: float, height: float, pairs: int) -> float:
    """Largest ``|s_xy|`` of :func:`platen_images` on the platens ``y = 0`` and ``y = height``
    relative to its largest stress there (both modes; a source at mid-width, a quarter height):
    a frictionless platen carries no shear traction, so this must be small (the image series is
    cut at ``pairs``)."""
    source = np.array([0.5 * width, 0.25 * height])
    x = np.linspace(0.05 * width, 0.95 * width, 37)
    worst = 0.0
    for y in (0.0, height):
        field = platen_images(kernel, source, np.stack([x, np.full_like(x, y)], 1), height, pairs)
        worst = max(worst, float(np.abs(field[:, 2]).max() / np.abs(field).max()))
    return worst


def nearest_element(centroids: np.ndarray, point) -> int:
    return int(np.argmin(np.hypot(*(centroids - np.asarray(point)).T)))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=48, help="elements across the width")
    parser.add_argument("--distances", type=float, nargs="+", default=[2, 4, 8, 16, 24])
    parser.add_argument("--images", type=int, default=8, help="image pairs of the platens")
    arguments = parser.parse_args(argv)
    started = time.perf_counter()

    periodic = build_model(preset("quick", mesh__n=arguments.n, seed=1))
    mesh = periodic.mesh
    kernel = periodic_eshelby_kernel(periodic.problem.moduli, mesh.lx, mesh.ly, volumetric=False)
    source = nearest_element(mesh.centroids(), (0.5 * mesh.lx, 0.5 * mesh.ly))
    separation = mesh.centroids() - mesh.centroids()[source]
    separation -= np.round(separation / [mesh.lx, mesh.ly]) * [mesh.lx, mesh.ly]
    r = np.hypot(*separation.T)
    others = r > 0
    field = periodic.areas[source] * kernel.stress(separation[others, 0], separation[others, 1])
    base = ring_errors(column(periodic, source)[..., others], field, r[others], mesh.h)
    print(f"periodic n = {arguments.n}, centre source, FE vs periodic kernel:")
    print("   ring [12h, 24h) " + f"{base[0]:.3f}" + "   ring [24h, 48h) " + f"{base[1]:.3f}")

    biaxial = build_model(preset("quick", "biaxial").replace(mesh__n=arguments.n, seed=1))
    mesh = biaxial.mesh
    centroids, h, width, height = biaxial.mesh.centroids(), mesh.h, mesh.lx, mesh.ly
    kernel = periodic_eshelby_kernel(biaxial.problem.moduli, 1.0, 1.0, volumetric=False)
    print(f"biaxial n = {arguments.n} ({width / h:.0f} h x {height / h:.0f} h), frictionless:")
    print(
        "   platen images: largest |s_xy| on the platens / largest stress there "
        f"{check_images(kernel, width, height, arguments.images):.1e}"
    )
    print("   source                   d/h   kernel          [12h, 24h)  [24h, 48h)")
    for where in ("membrane", "platen"):
        for d in arguments.distances:
            point = (d * h, 0.5 * height) if where == "membrane" else (0.5 * width, d * h)
            if point[0] > 0.5 * width or point[1] > 0.5 * height:
                continue
            source = nearest_element(centroids, point)
            fe = column(biaxial, source)
            dx, dy = (centroids - centroids[source]).T
            r = np.hypot(dx, dy)
            far = r > 0
            area = biaxial.areas[source]
            candidates = {
                "plane": area * kernel.plane_field(dx[far], dy[far]),
                "platen images": area
                * platen_images(
                    kernel, centroids[source], centroids[far], height, arguments.images
                ),
            }
            weights = biaxial.areas[far] / biaxial.areas[far].sum()
            for name, field in candidates.items():
                errors = ring_errors(fe[..., far], field, r[far], h)
                cells = f"{errors[0]:>10.3f}  {errors[1]:>10.3f}"
                print(f"   {where:<10} {d:>16.0f}   {name:<14}  {cells}")
                # the same with the sample average of each field removed (a uniform term, which
                # the fixed platen gap and the free membrane give the finite-element field)
                name = "  less means"
                fe_fluctuation = fe[..., far] - (fe[..., far] * weights).sum(-1, keepdims=True)
                fluctuation = field - (field * weights).sum(-1, keepdims=True)
                errors = ring_errors(fe_fluctuation, fluctuation, r[far], h)
                cells = f"{errors[0]:>10.3f}  {errors[1]:>10.3f}"
                print(f"   {where:<10} {d:>16.0f}   {name:<14}  {cells}")
    print(f"({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
