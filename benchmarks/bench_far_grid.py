"""The FFT far field of the ``continuum_far_field`` backend: accuracy and cost.

For each ``--n``: a periodic mesh (seed 1), the cell's continuum kernel (mu = 1, K = 2, shear
modes), R = ``--radius`` h (default 8), and the grid operator ``mcepm.sim.far_grid.GridFarField``
at grid spacing h with and without the ``sinc^4`` compensation and, compensated, at each of
``--spacings`` (default 0.5 h). Against the direct evaluation of the
tapered kernel ``w G`` at the centroids, for ``--sources`` random sources one at a time: the RMS
error on the ring [R, 1.25 R) relative to the field's RMS there (mean over sources), and the
largest error anywhere relative to the field's largest value (max over sources). Cost: one flush
of the ``--sources`` sources at once (mean of 20), against one back-substitution of the mesh's
elasticity problem (the flush of the ``near_field`` backend at this size).

Usage: python benchmarks/bench_far_grid.py [--n 64 160] [--sources 20] [--radius 12]
       [--spacings 0.5 2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.elasticity import ElasticProblem
from mcepm.sim.far_grid import GridFarField
from mcepm.sim.mesh import build_periodic_mesh
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel


def seconds(function, repeats: int = 20) -> float:
    function()
    start = time.perf_counter()
    for _ in range(repeats):
        function()
    return (time.perf_counter() - start) / repeats


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[64, 160])
    parser.add_argument("--sources", type=int, default=20)
    parser.add_argument("--radius", type=float, default=8.0, help="R in mesh spacings")
    parser.add_argument(
        "--spacings", type=float, nargs="+", default=[0.5], help="compensated grid spacings / h"
    )
    parser.add_argument("--in-place", action="store_true", help="time the run's flush two ways")
    arguments = parser.parse_args(argv)
    moduli = ElasticModuli(mu=1.0, K=2.0)
    kernel = periodic_eshelby_kernel(moduli, 1.0, 1.0, volumetric=False)
    if arguments.in_place:
        return in_place(kernel, arguments)
    print("   n  spacing/h  compensated   grid      ring RMS err  max err   flush ms  solve ms")
    for n in arguments.n:
        mesh = build_periodic_mesh(n, rng=np.random.default_rng(1))
        centroids, areas, h = mesh.centroids(), mesh.areas(), mesh.h
        radius = arguments.radius * h
        rng = np.random.default_rng(0)
        sources = rng.choice(mesh.n_el, arguments.sources, replace=False)
        coefficients = rng.normal(size=(2, arguments.sources))
        reference = GridFarField(kernel, centroids, areas, radius=radius, spacing=h)
        references = [
            (reference.direct_stress(s, coefficients[:, k]), np.hypot(*reference.separation(s).T))
            for k, s in enumerate(sources)
        ]
        problem = ElasticProblem(mesh, moduli)
        free = problem.free_dofs
        load = np.random.default_rng(2).normal(size=(problem.n_dofs, 1))[free]
        solve_s = seconds(lambda problem=problem, load=load: problem.factor.solve(load), 10)
        cases = [(1.0, False), (1.0, True)] + [(g, True) for g in arguments.spacings if g != 1.0]
        for spacing, compensate in cases:
            grid = GridFarField(
                kernel, centroids, areas, radius=radius, spacing=spacing * h, compensate=compensate
            )
            ring_errors, max_errors = [], []
            for k, (expected, r) in enumerate(references):
                got = grid.stress(sources[k : k + 1], coefficients[:, k : k + 1])
                ring = (r >= radius) & (r < 1.25 * radius)
                ring_errors.append(
                    np.sqrt(np.mean((got - expected)[:, ring] ** 2))
                    / np.sqrt(np.mean(expected[:, ring] ** 2))
                )
                max_errors.append(np.abs(got - expected).max() / np.abs(expected).max())
            flush_s = seconds(lambda g=grid, s=sources, c=coefficients: g.stress(s, c))
            print(
                f"{n:4d}  {spacing:9.1f}  {str(compensate):11s}"
                f"  {grid.shape[0]:4d}x{grid.shape[1]:<4d}"
                f"  {np.mean(ring_errors):12.4f}  {np.max(max_errors):7.4f}  {flush_s * 1e3:8.2f}"
                f"  {solve_s * 1e3:8.2f}",
                flush=True,
            )
    return 0


def in_place(kernel, arguments) -> int:
    """``--in-place`` (module docstring)."""
    print("   n  sources  taken-then-shift ms  shift_pending ms  ratio  same bits")
    for n in arguments.n:
        mesh = build_periodic_mesh(n, rng=np.random.default_rng(1))
        grid = GridFarField(
            kernel, mesh.centroids(), mesh.areas(), radius=arguments.radius * mesh.h, spacing=mesh.h
        )
        rng = np.random.default_rng(0)
        pending = np.zeros((3, mesh.n_el))
        sources = rng.choice(mesh.n_el, arguments.sources, replace=False)
        pending[:, sources] = rng.normal(0.0, 1e-4, (3, sources.size))
        pending[1, sources] = -pending[0, sources]  # deviatoric, as the shear-mode kernel
        stress = rng.normal(0.0, 1e-2, (3, mesh.n_el)) - np.array([[8.0], [8.0], [0.0]])
        yield_test = (rng.exponential(1.0, mesh.n_el), np.zeros(mesh.n_el, dtype=bool))
        old, new, same = time_in_place(grid, pending, stress, yield_test)
        print(
            f"{n:4d}  {sources.size:7d}  {old * 1e3:19.3f}  {new * 1e3:16.3f}  {new / old:5.2f}"
            f"  {same}",
            flush=True,
        )
    return 0


def time_in_place(grid, pending, stress, yield_test, rounds: int = 15, repeats: int = 40):
    """Median seconds of the two in-place flushes of ``pending`` ``(3, n_el)`` into copies of
    ``stress`` (``yield_test``: cohesion and active flags), and whether their stresses agree in
    every bit."""
    from mcepm.sim.near_field import take_pending
    from mcepm.sim.response import mode_coefficients

    cohesion, active = yield_test
    sin_phi, cos_phi = np.sin(np.radians(65.0)), np.cos(np.radians(65.0))

    def taken_then_shift(work, out):
        elements, increments = take_pending(work)
        coefficients = mode_coefficients(increments, grid.n_modes)
        return grid.shift(elements, coefficients, out, cohesion, active, sin_phi, cos_phi)

    def shift_pending(work, out):
        return grid.shift_pending(work, out, cohesion, active, sin_phi, cos_phi)[1]

    outs = {}
    times: dict[str, list[float]] = {"old": [], "new": []}
    for _ in range(rounds):
        for name, flush in (("old", taken_then_shift), ("new", shift_pending)):
            works = [pending.copy() for _ in range(repeats)]
            out = stress.copy()
            start = time.perf_counter()
            for work in works:
                flush(work, out)
            times[name].append((time.perf_counter() - start) / repeats)
            outs[name] = out
    same = np.array_equal(outs["old"].view(np.uint64), outs["new"].view(np.uint64))
    return float(np.median(times["old"])), float(np.median(times["new"])), same


if __name__ == "__main__":
    raise SystemExit(main())
