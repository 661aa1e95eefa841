"""Timings of the periodic FEM foundation: mesh, assembly, factorisation, solve and one sub-step.

Run ``python benchmarks/bench_fem.py [--sizes 40 80 160] [--backend auto|cholespy|scipy]``.
A *sub-step* is what the quasi-static driver repeats: solve the fluctuation for the current
eigenstrains, compute all element stresses, and evaluate the Mohr-Coulomb yield function
``tau_m = sqrt(sigma^2 + sigma_xy^2) - (p sin(phi) + c cos(phi))`` over all elements (target:
sub-step / bare back-substitution <= 1.5). "load" is the eigenstrain load assembly
``f = B^T (A C eps_eig)`` that the full sub-step ("step") includes; "step|f" is the same sub-step
starting from a load vector that a driver keeps up to date incrementally. Not a test.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from mcepm.sim.assembly import stiffness_matrix, strain_displacement_matrix
from mcepm.sim.elastic_moduli import ElasticModuli, pressure_and_shear
from mcepm.sim.elasticity import ElasticProblem
from mcepm.sim.linear_solver import BACKENDS, FactorizedSPD
from mcepm.sim.mesh import build_periodic_mesh

FRICTION_ANGLE = math.radians(30.0)
COHESION = 1e-2
SIN_PHI = math.sin(FRICTION_ANGLE)
C_COS_PHI = COHESION * math.cos(FRICTION_ANGLE)


def _seconds(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def _median_seconds(function, repeats):
    function()  # warm-up
    return statistics.median(_seconds(function)[0] for _ in range(repeats))


def _yielding(stress):
    p, sigma, sigma_xy = pressure_and_shear(stress)
    tau = np.sqrt(sigma * sigma + sigma_xy * sigma_xy) - (p * SIN_PHI + C_COS_PHI)
    return np.flatnonzero(tau > 0.0)


def _sub_step(problem, macro_strain, eps_eig):
    return _yielding(problem.equilibrium_state(macro_strain, eps_eig)[1])


def _sub_step_given_load(problem, macro_strain, eps_eig, load):
    u = problem.solve_load(load)
    return _yielding(problem.element_stress(macro_strain, u, eps_eig))


def bench(n, backend, rng):
    """Timings in seconds for one resolution ``n``; returns a dict of row values."""
    mesh_s, mesh = _seconds(lambda: build_periodic_mesh(n, rng=rng))
    moduli = ElasticModuli()
    assembly_s, stiffness = _seconds(
        lambda: (strain_displacement_matrix(mesh), stiffness_matrix(mesh, moduli))[1]
    )
    problem = ElasticProblem(mesh, moduli, backend=backend)
    free = problem.free_dofs
    factor_s = _seconds(lambda: FactorizedSPD(stiffness[free, free], backend))[0]
    repeats = 200 if n <= 80 else 40
    rhs = rng.standard_normal(problem.factor.n)
    solve_s = _median_seconds(lambda: problem.factor.solve(rhs), repeats)
    macro_strain = np.array([[1e-3, 0.0], [0.0, -1e-3]])
    eps_eig = 1e-3 * rng.standard_normal((mesh.n_el, 2, 2))
    load = problem.eigenstrain_load(eps_eig)
    load_s = _median_seconds(lambda: problem.eigenstrain_load(eps_eig), repeats)
    step_s = _median_seconds(lambda: _sub_step(problem, macro_strain, eps_eig), repeats)
    step_f_s = _median_seconds(
        lambda: _sub_step_given_load(problem, macro_strain, eps_eig, load), repeats
    )
    return dict(
        n=n,
        n_el=mesh.n_el,
        backend=problem.backend,
        mesh=mesh_s,
        assembly=assembly_s,
        factor=factor_s,
        solve=solve_s,
        load=load_s,
        step=step_s,
        step_f=step_f_s,
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[40, 80, 160])
    parser.add_argument("--backend", choices=BACKENDS, default="auto")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    header = (
        f"{'n':>4} {'n_el':>6} {'backend':>8} {'mesh s':>7} {'assem s':>7} {'fact s':>7} "
        f"{'solve ms':>8} {'load ms':>7} {'step ms':>7} {'step/solve':>10} "
        f"{'step|f ms':>9} {'step|f/solve':>12}"
    )
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        row = bench(n, args.backend, rng)
        print(
            f"{row['n']:>4} {row['n_el']:>6} {row['backend']:>8} {row['mesh']:>7.3f} "
            f"{row['assembly']:>7.3f} {row['factor']:>7.3f} {1e3 * row['solve']:>8.3f} "
            f"{1e3 * row['load']:>7.3f} {1e3 * row['step']:>7.3f} "
            f"{row['step'] / row['solve']:>10.2f} {1e3 * row['step_f']:>9.3f} "
            f"{row['step_f'] / row['solve']:>12.2f}"
        )


if __name__ == "__main__":
    main()
