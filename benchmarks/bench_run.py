"""A full quasi-static run (default: the paper preset, n = 80, p = 8, phi = 65, to 4 eps_y).

Prints the time of each stage, the number of sub-steps, avalanches, events and response-column
solves, the mean cost of a sub-step, the bare back-substitution time measured in the same process
(so the ratio is meaningful on a noisy machine), the kernel implementation and the load average.
Target: <= 120 s on 2 cores.

``--compare-numpy`` repeats the run with the numpy twins of the compiled kernels
(:mod:`mcepm.sim.kernels.reference`, the reference arithmetic), checks that both runs give
bit-identical records and prints their time ratio. The first run of a fresh checkout includes
numba's compilation (about 2 s; later runs load it from ``sim/kernels/__pycache__``).

Usage: python benchmarks/bench_run.py [--n 80] [--strain-max 4] [--dt 1.0] [--compare-numpy]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from mcepm.sim import kernels
from mcepm.sim.model import build_model
from mcepm.sim.parameters import nominal_yield_strain, preset
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance


def bare_solve_seconds(model, repeats=200):
    """Median time of one back-substitution on the model's factorisation."""
    rhs = np.random.default_rng(0).normal(size=model.problem.factor.n)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.problem.factor.solve(rhs)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def _load() -> str:
    return "load average " + " ".join(f"{value:.2f}" for value in os.getloadavg())


def timed_run(parameters, implementation):
    """Build, prepare and run with the given kernel implementation; returns a dict of results."""
    kernels.select(implementation)
    start = time.perf_counter()
    model = build_model(parameters)
    built = time.perf_counter()
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    prepared = time.perf_counter()
    load_before = _load()
    recorder = RunRecorder()
    state = advance(model, state, rng, recorder)
    finished = time.perf_counter()
    return {
        "model": model,
        "state": state,
        "arrays": recorder.to_arrays(),
        "build": built - start,
        "prepare": prepared - built,
        "run": finished - prepared,
        "load": f"{load_before} before, {_load()} after",
        "solve": bare_solve_seconds(model),
    }


def report(result, arguments, eps_y, implementation):
    model, state, arrays = result["model"], result["state"], result["arrays"]
    substep = result["run"] / max(state.substep, 1)
    print(
        f"[{implementation} kernels] n = {arguments.n} ({model.n_el} elements), to "
        f"{arguments.strain_max} eps_y, dt = {model.parameters.dynamics.dt}; {result['load']}"
    )
    print(f"mesh + assembly + factorisation {result['build']:8.2f} s")
    print(f"preparation                     {result['prepare']:8.2f} s")
    print(f"run                             {result['run']:8.2f} s   (target <= 120 s at n = 80)")
    print(
        f"sub-steps {state.substep}, avalanches {state.avalanche}, plastic increments "
        f"{arrays['event_element'].size}, events {arrays['start_element'].size} "
        f"({arrays['start_tension'].mean():.1%} in tension), column solves "
        f"{model.response.column_solves}"
    )
    print(
        f"mean sub-step {substep * 1e3:.3f} ms, bare back-substitution "
        f"{result['solve'] * 1e3:.3f} ms, ratio {substep / result['solve']:.2f}"
    )
    peak = int(np.argmax(arrays["sigma"]))
    tail = arrays["strain"] >= arrays["strain"][-1] - 0.5 * eps_y
    print(
        f"peak sigma {arrays['sigma'][peak]:.3f} at eps = {arrays['strain'][peak] / eps_y:.2f} "
        f"eps_y; residual (last 0.5 eps_y) {arrays['sigma'][tail].mean():.3f}"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=80)
    parser.add_argument("--strain-max", type=float, default=4.0, help="units of eps_y (nominal)")
    parser.add_argument(
        "--dt", type=float, default=None, help="relaxation sub-step (default: model's)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--compare-numpy",
        action="store_true",
        help="also run with the numpy kernel twins and compare",
    )
    arguments = parser.parse_args(argv)
    parameters = preset("paper")
    eps_y = nominal_yield_strain(parameters.material, parameters.loading)
    changes = {
        "mesh__n": arguments.n,
        "loading__strain_max": arguments.strain_max * eps_y,
        "seed": arguments.seed,
    }
    if arguments.dt is not None:
        changes["dynamics__dt"] = arguments.dt
    parameters = parameters.replace(**changes)
    default = kernels.implementation
    result = timed_run(parameters, default)
    report(result, arguments, eps_y, default)
    if arguments.compare_numpy and default != "numpy":
        del result["model"]  # free its column store before the second run
        reference = timed_run(parameters, "numpy")
        kernels.select(default)
        report(reference, arguments, eps_y, "numpy")
        identical = reference["state"].equal(result["state"]) and all(
            np.array_equal(reference["arrays"][k], result["arrays"][k]) for k in result["arrays"]
        )
        print(
            f"numpy / {default} run time {reference['run'] / result['run']:.2f}; records and final "
            f"state bit-identical: {identical}"
        )


if __name__ == "__main__":
    main()
