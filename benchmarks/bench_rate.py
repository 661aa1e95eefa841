"""Strain-rate convergence of the overdamped protocol, against the quasi-static limit.

Runs the same samples (n = 24 by default, p = 8, phi = 65) with the overdamped protocol at strain
rates r, r/2, r/4, ... and with the quasi-static protocol, and prints, for each rate, the relative
difference of the mean stress-strain curve to the next-halved rate and to the quasi-static curve
(max and mean over eps > 0.5 eps_y, in units of the quasi-static peak). The criterion: the
default rate is small enough when halving it changes the curve by < 2%.

Usage: python benchmarks/bench_rate.py [--n 24] [--seeds 2] [--rates 4e-4 2e-4 1e-4 5e-5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from mcepm.sim.model import build_model
from mcepm.sim.parameters import nominal_yield_strain, preset
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance


def mean_curve(parameters, seeds, grid):
    curves, substeps = [], 0
    for seed in range(seeds):
        run_parameters = parameters.replace(seed=seed)
        model = build_model(run_parameters)
        rng = np.random.default_rng([seed, 1])
        recorder = RunRecorder()
        state = advance(model, prepare(model, rng), rng, recorder)
        arrays = recorder.to_arrays()
        curves.append(np.interp(grid, arrays["strain"], arrays["sigma"]))
        substeps += state.substep
    return np.mean(curves, axis=0), substeps / seeds


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=24)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--strain-max", type=float, default=2.5, help="in units of eps_y (nominal)")
    parser.add_argument("--rates", type=float, nargs="+", default=[4e-4, 2e-4, 1e-4, 5e-5])
    arguments = parser.parse_args(argv)
    base = preset("quick")
    eps_y = nominal_yield_strain(base.material, base.loading)
    base = base.replace(mesh__n=arguments.n, loading__strain_max=arguments.strain_max * eps_y)
    grid = np.linspace(0.0, base.loading.strain_max, 400)
    after_yield = grid > 0.5 * eps_y
    start = time.perf_counter()
    reference, substeps = mean_curve(base, arguments.seeds, grid)
    peak = reference.max()
    print(
        f"n = {arguments.n}, {arguments.seeds} seeds, to {arguments.strain_max} eps_y; "
        f"quasistatic: peak {peak:.3f}, {substeps:.0f} sub-steps, "
        f"{time.perf_counter() - start:.1f} s"
    )
    print(
        f"{'rate*tau_pl':>12} {'peak':>7} {'substeps':>9} {'time s':>7} {'vs r/2 max':>11} "
        f"{'vs r/2 mean':>12} {'vs qs max':>10} {'vs qs mean':>11}"
    )
    curves = {}
    for rate in sorted(arguments.rates, reverse=True):
        start = time.perf_counter()
        parameters = base.replace(dynamics__protocol="overdamped", dynamics__strain_rate=rate)
        curves[rate], substeps = mean_curve(parameters, arguments.seeds, grid)
        curves[rate] = (curves[rate], substeps, time.perf_counter() - start)
    rates = sorted(curves, reverse=True)
    for index, rate in enumerate(rates):
        curve, substeps, seconds = curves[rate]
        to_qs = np.abs(curve - reference)[after_yield] / peak
        if index + 1 < len(rates):
            to_half = np.abs(curve - curves[rates[index + 1]][0])[after_yield] / peak
            half_text = f"{to_half.max():11.4f} {to_half.mean():12.4f}"
        else:
            half_text = f"{'-':>11} {'-':>12}"
        print(
            f"{rate:12.2e} {curve.max():7.3f} {substeps:9.0f} {seconds:7.1f} {half_text} "
            f"{to_qs.max():10.4f} {to_qs.mean():11.4f}"
        )


if __name__ == "__main__":
    main()
