"""The coarse far field's flush: the fused compiled pass against the unfused one, and its parts.

A flush of the ``coarse_far_field`` backend (:mod:`mcepm.sim.coarse_far_field`) spreads the
pending increments onto the coarse mesh, solves there, reads the coarse stress at every fine
element, takes the pending sources' own part near them off and shifts and yield-tests the fine
stress. ``NearFieldResponse.flush_in_place`` does the read, the subtraction, the shift and the
yield test in one compiled pass (:func:`mcepm.sim.kernels.read_shift`); ``flush`` followed by
``kernels.shift_stress`` is the unfused path with the same bits (checked here on every flush).

Printed, for ``k`` pending sources drawn from a pool of elements whose near fields are made first:
the mean time per flush of both paths and their ratio, then the fused path's parts (take the
pending increments, their mode coefficients, the own part's scatter, the spread, the coarse solve,
the read and shift, the scratch's clearing). Biaxial sample of the quick preset, R = 12 h, on-demand
near fields (the flush does not depend on how they were made).

Usage: python benchmarks/bench_coarse_flush.py [--n 48] [--factor 2] [--repeats 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def _flush_case(near, n_el, draws, pool, count):
    """Pending increments ``(3, n_el)`` of ``count`` elements of ``pool`` and a stress ``(3,
    n_el)`` at p = 8."""
    elements = np.sort(draws.choice(pool, count, replace=False))
    shear = draws.normal(size=(2, count)) * 1e-4
    pending = np.zeros((3, n_el))
    pending[:, elements] = [shear[0], -shear[0], shear[1]]
    stress = np.zeros((3, n_el)) + [[-8.0], [-8.0], [0.0]]
    return pending, stress


def main(argv=None) -> int:
    from mcepm.sim import kernels
    from mcepm.sim.model import build_model
    from mcepm.sim.near_field import scatter_near, take_pending
    from mcepm.sim.parameters import preset

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=48, help="cells across the sample's width")
    parser.add_argument("--factor", type=float, default=2.0, help="dynamics.coarse_factor")
    parser.add_argument("--repeats", type=int, default=100, help="flushes per k and path")
    arguments = parser.parse_args(argv)
    if arguments.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {arguments.repeats}")

    parameters = preset("quick", "biaxial").replace(
        mesh__n=arguments.n,
        seed=11,
        dynamics__response_backend="coarse_far_field",
        dynamics__near_radius=12.0,
        dynamics__coarse_factor=arguments.factor,
    )
    start = time.perf_counter()
    model = build_model(parameters)
    near, n_el = model.near_field, model.mesh.n_el
    grid = near.far_grid
    print(
        f"biaxial N = {arguments.n}, {n_el} elements, coarse factor {arguments.factor:g} "
        f"({grid.read.shape[1]} coarse elements, {grid.read.nnz / n_el:.1f} read weights per "
        f"element); build {time.perf_counter() - start:.1f} s"
    )
    draws = np.random.default_rng(0)
    pool = np.sort(draws.choice(n_el, 64, replace=False))
    near._ensure(pool)
    cohesion, active = np.full(n_el, 10.0), np.zeros(n_el, bool)
    names = ("take", "coefficients", "own", "spread", "solve", "read+shift", "clear")
    print("| k | unfused ms | fused ms | ratio | " + " | ".join(names) + " |")
    print("|---" * (4 + len(names)) + "|")
    for count in (1, 4, 16, 64):
        unfused = fused = 0.0
        parts = dict.fromkeys(names, 0.0)
        for _ in range(arguments.repeats):
            pending, stress = _flush_case(near, n_el, draws, pool, count)
            reference, reference_pending = stress.copy(), pending.copy()
            tick = time.perf_counter()
            late = near.flush(reference_pending)
            kernels.shift_stress(reference, late, cohesion, active, 0.9, 0.4)
            unfused += time.perf_counter() - tick
            tick = time.perf_counter()
            near.flush_in_place(
                pending, stress=stress, cohesion=cohesion, active=active, sin_phi=0.9, cos_phi=0.4
            )
            fused += time.perf_counter() - tick
            if not np.array_equal(stress, reference):
                raise AssertionError("the fused flush's stress differs from the unfused one's")
            # the fused path's parts, one by one
            pending, stress = _flush_case(near, n_el, draws, pool, count)
            ticks = [time.perf_counter()]
            elements, increments = take_pending(pending)
            ticks.append(time.perf_counter())
            coefficients = np.ascontiguousarray(near.exact.mode_coefficients(increments))
            ticks.append(time.perf_counter())
            own = near._own
            scatter_near(near.offsets, near.indices, near.far_values, elements, coefficients, own)
            ticks.append(time.perf_counter())
            touched, coarse_increments = grid.coarse_increments(
                elements, grid.modes.T @ coefficients
            )
            ticks.append(time.perf_counter())
            coarse_stress = grid.coarse.full(touched, coarse_increments)
            ticks.append(time.perf_counter())
            read = grid.read
            kernels.read_shift(
                read.indptr, read.indices, read.data, coarse_stress,
                coarse_stress @ grid.mean_defect, own, stress, cohesion, active, 0.9, 0.4,
            )  # fmt: skip
            ticks.append(time.perf_counter())
            kernels.clear_near(near.offsets, near.indices, elements, own)
            ticks.append(time.perf_counter())
            for name, before, after in zip(names, ticks[:-1], ticks[1:], strict=True):
                parts[name] += after - before
        scale = 1e3 / arguments.repeats
        cells = " | ".join(f"{scale * parts[name]:.3f}" for name in names)
        print(
            f"| {count} | {scale * unfused:.3f} | {scale * fused:.3f} | {unfused / fused:.2f} "
            f"| {cells} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
