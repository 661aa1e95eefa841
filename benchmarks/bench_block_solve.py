"""Cost of one back-substitution per right-hand side against the block size.

The named backends compute response columns in blocks of ``NEAR_FIELD_BLOCK_RHS`` right-hand
sides (one factorisation, several columns per solve). This prints, for a periodic mesh of each
``--n``, the median time of a solve of ``k`` random right-hand sides and its cost per right-hand
side, so the block size can be chosen from measurements on the machine at hand. Not a test.

Usage: python benchmarks/bench_block_solve.py [--n 160 320] [--blocks 1 8 16 32 64 128]
       [--repeats 3] [--seed 1]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.elasticity import ElasticProblem
from mcepm.sim.mesh import build_periodic_mesh


def block_costs(n: int, blocks, repeats: int, rng: np.random.Generator) -> list[tuple]:
    """``(k, seconds per solve, seconds per right-hand side)`` per block size ``k``."""
    problem = ElasticProblem(build_periodic_mesh(n, rng=rng), ElasticModuli())
    rows = []
    for k in blocks:
        rhs = rng.standard_normal((problem.factor.n, k))
        problem.factor.solve(rhs)  # warm-up
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            problem.factor.solve(rhs)
            times.append(time.perf_counter() - start)
        seconds = statistics.median(times)
        rows.append((k, seconds, seconds / k))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[160, 320])
    parser.add_argument("--blocks", type=int, nargs="+", default=[1, 8, 16, 32, 64, 128])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    arguments = parser.parse_args()
    rng = np.random.default_rng(arguments.seed)
    print(f"{'n':>5} {'rhs':>5} {'ms/solve':>10} {'ms/rhs':>8}")
    for n in arguments.n:
        for k, seconds, per_rhs in block_costs(n, arguments.blocks, arguments.repeats, rng):
            print(f"{n:5d} {k:5d} {1e3 * seconds:10.1f} {1e3 * per_rhs:8.2f}", flush=True)


if __name__ == "__main__":
    main()
