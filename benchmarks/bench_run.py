"""A full quasi-static run (default: the paper preset, n = 80, p = 8, phi = 65, to 4 eps_y).

Prints the time of each stage, the number of sub-steps, avalanches, events and response-column
solves, the mean cost of a sub-step, and the bare back-substitution time measured in the same
process (so the ratio is meaningful on a noisy machine). Target (sim issue): <= 120 s on 2 cores.

Usage: python benchmarks/bench_run.py [--n 80] [--strain-max 4] [--dt 1.0]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from mcepm.sim.driver import advance
from mcepm.sim.model import build_model
from mcepm.sim.parameters import nominal_yield_strain, preset
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder


def bare_solve_seconds(model, repeats=200):
    """Median time of one back-substitution on the model's factorisation."""
    rhs = np.random.default_rng(0).normal(size=model.problem.factor.n)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        model.problem.factor.solve(rhs)
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=80)
    parser.add_argument("--strain-max", type=float, default=4.0, help="units of eps_y (nominal)")
    parser.add_argument("--dt", type=float, default=None, help="relaxation sub-step (default: model's)")
    parser.add_argument("--seed", type=int, default=0)
    arguments = parser.parse_args(argv)
    parameters = preset("paper")
    eps_y = nominal_yield_strain(parameters.material, parameters.loading)
    changes = {"mesh__n": arguments.n, "loading__strain_max": arguments.strain_max * eps_y,
               "seed": arguments.seed}
    if arguments.dt is not None:
        changes["dynamics__dt"] = arguments.dt
    parameters = parameters.replace(**changes)
    start = time.perf_counter()
    model = build_model(parameters)
    built = time.perf_counter()
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    prepared = time.perf_counter()
    recorder = RunRecorder()
    state = advance(model, state, rng, recorder)
    finished = time.perf_counter()
    arrays = recorder.to_arrays()
    solve = bare_solve_seconds(model)
    run_seconds = finished - prepared
    substep = run_seconds / max(state.substep, 1)
    print(f"n = {arguments.n} ({model.n_el} elements), to {arguments.strain_max} eps_y, "
          f"dt = {parameters.dynamics.dt}")
    print(f"mesh + assembly + factorisation {built - start:8.2f} s")
    print(f"preparation                     {prepared - built:8.2f} s")
    print(f"run                             {run_seconds:8.2f} s   (target <= 120 s at n = 80)")
    print(f"sub-steps {state.substep}, avalanches {state.avalanche}, plastic increments "
          f"{arrays['event_element'].size}, events {arrays['start_element'].size} "
          f"({arrays['start_tension'].mean():.1%} in tension), column solves "
          f"{model.response.column_solves}")
    print(f"mean sub-step {substep * 1e3:.3f} ms, bare back-substitution {solve * 1e3:.3f} ms, "
          f"ratio {substep / solve:.2f}")
    peak = int(np.argmax(arrays["sigma"]))
    tail = arrays["strain"] >= arrays["strain"][-1] - 0.5 * eps_y
    print(f"peak sigma {arrays['sigma'][peak]:.3f} at eps = {arrays['strain'][peak] / eps_y:.2f} eps_y; "
          f"residual (last 0.5 eps_y) {arrays['sigma'][tail].mean():.3f}")


if __name__ == "__main__":
    main()
