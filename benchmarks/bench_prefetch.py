"""Column prefetching on a second core: the same run with and without it, alternately.

The paper protocol (p = 8, phi = 65) at each ``--n`` to ``--strain-max`` nominal eps_y, run
``--repeats`` times in the order off, on, off, on, ... in this one process (so the ratio compares
like with like on a noisy machine). Prints each run's wall time, the columns the loop computed
itself and the columns the prefetch thread stored, the median time ratio off/on, and whether the
records and final states are bit-identical (they must be: prefetching changes speed only).

Usage: python benchmarks/bench_prefetch.py [--n 32 64 80] [--strain-max 4] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import statistics

import numpy as np
from timing import timed_advance  # benchmarks/timing.py (scripts run from this folder)

from mcepm.sim.parameters import nominal_yield_strain, preset


def timed(parameters):
    model, state, recorder, seconds = timed_advance(parameters)
    response = model.response
    return {
        "seconds": seconds,
        "solves": response.column_solves,
        "prefetched": response.column_prefetches,
        "state": state,
        "arrays": recorder.to_arrays(),
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, nargs="+", default=[32, 64, 80])
    parser.add_argument("--strain-max", type=float, default=4.0, help="units of nominal eps_y")
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args(argv)
    print(
        f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; "
        f"CPUs {len(os.sched_getaffinity(0))}"
    )
    print("   n  prefetch   run s  loop solves  prefetched")
    for n in arguments.n:
        base = preset("paper", mesh__n=n)
        eps_y = nominal_yield_strain(base.material, base.loading)
        base = base.replace(loading__strain_max=arguments.strain_max * eps_y)
        times = {False: [], True: []}
        reference = {}
        for _ in range(arguments.repeats):
            for enabled in (False, True):
                result = timed(base.replace(dynamics__prefetch_columns=enabled))
                times[enabled].append(result["seconds"])
                reference.setdefault(enabled, result)
                print(
                    f"{n:4d}  {str(enabled):8s} {result['seconds']:7.1f}  "
                    f"{result['solves']:11d}  {result['prefetched']:10d}",
                    flush=True,
                )
        off, on = reference[False], reference[True]
        identical = off["state"].equal(on["state"]) and all(
            np.array_equal(off["arrays"][k], on["arrays"][k]) for k in off["arrays"]
        )
        ratio = statistics.median(times[False]) / statistics.median(times[True])
        print(
            f"n = {n}: median off / on = {ratio:.2f}; records and final state bit-identical: "
            f"{identical}"
        )
    print(f"load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
