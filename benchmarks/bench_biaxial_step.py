"""Per-call cost of the biaxial run loop's whole-sample passes (N = 80 runs of the biaxial sample).

Every sub-step of a biaxial run records eps_v (an area-weighted sum of the total strain's trace
over all elements) and every avalanche starts with the loading step to the next yield along a
path that changes the pressure. The first was five numpy passes and a BLAS ``ddot`` until a217134,
the second ~40 numpy passes until ec12621; both are now one compiled pass (:func:`mcepm.sim.kernels.
area_weighted_trace`, :func:`mcepm.sim.kernels.strain_to_next_yield_general`). This prints the
median and mean time per call of the former and the current arithmetic on the prepared state of a
biaxial sample, interleaved with ~1 ms of other work as in a run (so that BLAS threads go idle
between calls), and, with ``--busy``, while a spinning process occupies one core (the machine as
shared by two runs: OpenBLAS threads a ``ddot`` of more than ~10^4 terms, and waking its second
thread then waits for the busy core). Not a test.

Usage: python benchmarks/bench_biaxial_step.py [--n 80] [--calls 300] [--busy] [--seed 300]
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import time

import numpy as np

from mcepm.sim import kernels
from mcepm.sim.kernels import reference
from mcepm.sim.model import build_model
from mcepm.sim.parameters import preset
from mcepm.sim.preparation import prepare


def former_eps_v(stress, eigenstrain, areas, two_k):
    """eps_v's weighted sum as computed until a217134 (numpy passes and a BLAS ``ddot``)."""
    trace = (stress[0] + stress[1]) / two_k + eigenstrain[0] + eigenstrain[1]
    return float(trace @ areas)


def _spin(stop) -> None:
    while not stop.is_set():
        pass


def per_call(function, calls: int, scratch: np.ndarray) -> tuple[float, float]:
    """Median and mean seconds of ``function()`` over ``calls`` calls, each after a few non-BLAS
    passes (~1 ms, a sub-step's worth of other work)."""
    times = []
    for _ in range(calls):
        for _ in range(5):
            np.sin(scratch, out=scratch)  # other work between calls, as in the run loop
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times), statistics.fmean(times)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=80, help="elements across the sample's width")
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument("--busy", action="store_true", help="keep one core busy meanwhile")
    parser.add_argument("--seed", type=int, default=300)
    arguments = parser.parse_args(argv)

    model = build_model(preset("quick", geometry="biaxial", mesh__n=arguments.n))
    state = prepare(model, np.random.default_rng(arguments.seed))
    stress, eigenstrain, areas = state.stress, state.eigenstrain, model.areas
    two_k = 2.0 * model.problem.moduli.K
    phi = model.parameters.material.phi
    friction = (float(np.sin(phi)), float(np.cos(phi)))
    rate = model.loading_rate
    next_yield = (stress, state.cohesion, state.active, rate, *friction)
    cases = {
        "eps_v sum, former (numpy + BLAS ddot)": lambda: former_eps_v(
            stress, eigenstrain, areas, two_k
        ),
        "eps_v sum, kernels.area_weighted_trace": lambda: kernels.area_weighted_trace(
            stress, eigenstrain, areas, two_k
        ),
        "next yield, numpy twin": lambda: reference.strain_to_next_yield_general(*next_yield),
        "next yield, kernels (numba)": lambda: kernels.strain_to_next_yield_general(*next_yield),
    }
    for function in cases.values():
        function()  # compile / warm up
    scratch = np.random.default_rng(0).random(model.n_el)
    stop, spinner = multiprocessing.Event(), None
    if arguments.busy:
        spinner = multiprocessing.Process(target=_spin, args=(stop,), daemon=True)
        spinner.start()
    try:
        print(
            f"biaxial n = {arguments.n} ({model.n_el} elements), kernels: "
            f"{kernels.implementation}, other core busy: {arguments.busy}"
        )
        print(f"  {'':42s} {'median us':>10s} {'mean us':>10s}")
        for name, function in cases.items():
            median, mean = per_call(function, arguments.calls, scratch)
            print(f"  {name:42s} {median * 1e6:10.1f} {mean * 1e6:10.1f}")
    finally:
        stop.set()
        if spinner is not None:
            spinner.join()


if __name__ == "__main__":
    main()
