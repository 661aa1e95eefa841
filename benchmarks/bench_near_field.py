"""The named approximate backends (``near_field``, ``continuum_far_field``) against the
exact model: wall time.

The paper protocol (p = 8, phi = 65) at each ``--n`` to ``--strain-max`` nominal eps_y, the two
backends one after the other in this one process (ratios compare like with like on a noisy
machine). Printed per run: wall time of the loop, sub-steps, column solves (exact model: cache
misses; near_field: one per element that ever yielded), far-field flushes, the memory of the stored
columns (exact: the cache's slab; near_field: the near fields) and the process's peak RSS so far.
``--exact-max-n``: sizes above it run the near_field backend only (the exact model takes hours
there; its time is then a projection, not a measurement).

Usage: python benchmarks/bench_near_field.py [--n 48 80 112 160] [--strain-max 4]
       [--exact-max-n 80] [--radius 8] [--interval 16] [--backends near_field continuum_far_field]
"""

from __future__ import annotations

import argparse
import os
import resource

from timing import timed_advance  # benchmarks/timing.py (scripts run from this folder)

from mcepm.sim.parameters import RESPONSE_BACKENDS, nominal_yield_strain, preset


def timed(parameters) -> dict:
    model, state, _, seconds = timed_advance(parameters)
    near = model.near_field
    stored = near.nbytes if near is not None else model.response.store.slab.nbytes
    return {
        "seconds": seconds,
        "substeps": int(state.substep),
        "solves": model.response.column_solves,
        "flushes": near.flushes if near is not None else 0,
        "stored_gib": stored / 2**30,
        "rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[48, 80, 112, 160])
    parser.add_argument("--strain-max", type=float, default=4.0, help="units of nominal eps_y")
    parser.add_argument("--exact-max-n", type=int, default=80)
    parser.add_argument("--radius", type=float, default=8.0, help="near_radius, mesh spacings")
    parser.add_argument("--interval", type=int, default=16, help="far_field_interval, sub-steps")
    parser.add_argument(
        "--backends",
        nargs="+",
        default=["near_field"],
        choices=[b for b in RESPONSE_BACKENDS if b != "exact"],
        help="approximate backends to time (after the exact model at n <= --exact-max-n)",
    )
    arguments = parser.parse_args(argv)
    print(
        f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; "
        f"CPUs {len(os.sched_getaffinity(0))}"
    )
    print("   n  backend       run s  sub-steps  col solves  flushes  stored GiB  peak RSS GiB")
    for n in arguments.n:
        base = preset("paper", mesh__n=n)
        eps_y = nominal_yield_strain(base.material, base.loading)
        base = base.replace(loading__strain_max=arguments.strain_max * eps_y)
        backends = (["exact"] if n <= arguments.exact_max_n else []) + arguments.backends
        seconds = {}
        for backend in backends:
            parameters = base.replace(
                dynamics__response_backend=backend,
                dynamics__near_radius=arguments.radius,
                dynamics__far_field_interval=arguments.interval,
            )
            row = timed(parameters)
            seconds[backend] = row["seconds"]
            print(
                f"{n:4d}  {backend:10s} {row['seconds']:8.1f}  {row['substeps']:9d}"
                f"  {row['solves']:10d}  {row['flushes']:7d}  {row['stored_gib']:10.2f}"
                f"  {row['rss_gib']:12.2f}",
                flush=True,
            )
        for backend in arguments.backends:
            if "exact" in seconds:
                print(f"n = {n}: exact / {backend} = {seconds['exact'] / seconds[backend]:.2f}")


if __name__ == "__main__":
    main()
