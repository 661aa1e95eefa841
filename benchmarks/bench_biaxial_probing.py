"""Near fields by probing in the biaxial sample, where no continuum kernel can be subtracted.

Probing (:mod:`mcepm.sim.probing`) makes every near field of the periodic cell from one solve per
class of elements that lie ``s`` apart, and takes the other members' fields out with the periodic
continuum kernel. The biaxial sample has no such kernel (its membrane changes the far field by
15-55 % from the centre of N = 80, ``bench_biaxial_kernel.py``), so there the other members'
fields would stay in. This measures what that leaves, in the two geometries side by side:

* ``biaxial``: the biaxial sample of ``--n`` cells across (H/W = 2), classes ``s`` apart, no
  subtraction;
* ``periodic``: the periodic cell of the same ``n``, with and without the subtraction (the
  probing the fast backend uses, and the same diagnostic as the biaxial one).

For each ``s`` (``--separations``, mesh spacings) and geometry, ``--classes`` classes drawn at
random are probed (one block solve each) and every member's probed near field (R = ``--radius``
h) is compared with its exact column (one solve each, ``mcepm.sim.probing.probing_error``): the
largest deviation relative to the member's self term. Printed: the classes that probing the
whole mesh would take (and as a share of one column per element), and the median, 90 % and
largest error over the members, apart for members within ``R`` of the membrane or a platen
(biaxial) and the rest. The reading matters for the ``near_field`` backend: its flushes take the
far part as the exact change less the near part, so a near-field error is corrected at the next
flush instead of staying in the field.

Usage: python benchmarks/bench_biaxial_probing.py [--n 80] [--separations 32 48]
       [--classes 6] [--radius 12]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mcepm.sim.model import build_model
from mcepm.sim.parameters import preset
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel
from mcepm.sim.probing import _probe_block, correction_grid, probe_classes, probing_error


def near_field_model(n: int, geometry: str, radius: float):
    """The quick preset's model of ``geometry`` at ``n`` with on-demand near fields of radius
    ``radius`` h (``near_field`` backend, nothing probed yet)."""
    base = preset("quick") if geometry == "periodic" else preset("quick", "biaxial")
    return build_model(
        base.replace(
            mesh__n=n,
            seed=1,
            dynamics__response_backend="near_field",
            dynamics__near_radius=radius,
        )
    )


def measure(model, separation: float, classes_drawn: int, subtract: bool, rng) -> dict:
    """Probe ``classes_drawn`` random classes ``separation`` h apart and compare their members'
    near fields with their columns; the errors ``(members,)`` and each member's distance to the
    nearest side of the sample (inf in the periodic cell)."""
    near_field = model.near_field
    mesh = model.mesh
    h = mesh.h
    centroids = mesh.centroids()
    classes = probe_classes(centroids, mesh.lx, mesh.ly, separation=separation * h, cell=h)
    grid = None
    if subtract and np.isfinite(classes.min_separation):
        kernel = periodic_eshelby_kernel(
            model.response.problem.moduli,
            mesh.lx,
            mesh.ly,
            volumetric=model.response.modes.shape[0] == 3,
        )
        grid = correction_grid(
            kernel,
            centroids,
            mesh.areas(),
            near_radius=near_field.radius,
            min_separation=classes.min_separation,
            spacing=h,
        )
    sizes = np.diff(classes.offsets)
    drawn = rng.choice(np.flatnonzero(sizes == sizes.max()), classes_drawn, replace=False)
    start = time.perf_counter()
    for q in drawn.tolist():
        _probe_block(near_field, classes, grid, range(q, q + 1), subtract)
    probe_s = (time.perf_counter() - start) / classes_drawn
    members = np.concatenate([classes.members_of(q) for q in drawn.tolist()])
    errors = probing_error(near_field, members)
    if model.parameters.mesh.geometry == "periodic":
        boundary = np.full(members.size, np.inf)
    else:
        x, y = centroids[members].T
        boundary = np.minimum.reduce([x, mesh.lx - x, y, mesh.ly - y]) / h
    return {
        "classes": classes.count,
        "members": int(sizes.max()),
        "min_separation": classes.min_separation / h,
        "errors": errors,
        "boundary": boundary,
        "probe_s": probe_s,
    }


def quantiles(values: np.ndarray) -> str:
    if values.size == 0:
        return f"{'-':>28s}"
    median, high = np.quantile(values, [0.5, 0.9])
    return f"{median:8.1e} {high:8.1e} {values.max():8.1e}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=80)
    parser.add_argument("--separations", type=float, nargs="+", default=[32.0, 48.0])
    parser.add_argument("--classes", type=int, default=6)
    parser.add_argument("--radius", type=float, default=12.0)
    arguments = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print(
        "geometry  subtract   s/h  min sep/h  classes  members   rhs share  "
        "error: median      90%      max | near sides: median   90%      max  probe s"
    )
    for geometry in ("periodic", "biaxial"):
        model = near_field_model(arguments.n, geometry, arguments.radius)
        for separation in arguments.separations:
            for subtract in (True, False) if geometry == "periodic" else (False,):
                result = measure(model, separation, arguments.classes, subtract, rng)
                near_sides = result["boundary"] < arguments.radius
                print(
                    f"{geometry:9s} {str(subtract):8s} {separation:5.0f}"
                    f"  {result['min_separation']:9.1f}  {result['classes']:7d}"
                    f"  {result['members']:7d}  {result['classes'] / model.n_el:10.4f}"
                    f"  {quantiles(result['errors'][~near_sides]):>28s}"
                    f" | {quantiles(result['errors'][near_sides]):>28s}"
                    f"  {result['probe_s']:7.2f}",
                    flush=True,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
