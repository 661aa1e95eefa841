"""Throughput of a 2-worker local Dask sweep vs the same runs one after the other in one process.

Both make the same runs (``--runs`` seeds of the quick preset at ``--n``, to ``--strain-max``
nominal eps_y) into fresh folders: serially with ``run_sweep(..., scheduler="inline")`` (no Dask),
then on a ``LocalCluster`` of ``--workers`` single-threaded worker processes (start-up, including
the workers' imports of mcepm, timed apart). Prints both wall
times, the cluster start-up time, the throughput ratio (serial time / sweep time, with and without
start-up) and checks that both produced bit-identical records. On a machine shared with other jobs
the ratio is bounded by the cores actually free.

Usage: python benchmarks/bench_sweep.py [--runs 8] [--n 24] [--strain-max 2] [--workers 2]
"""

from __future__ import annotations

import argparse
import importlib
import tempfile
import time
from pathlib import Path

import h5py
import numpy as np

from mcepm.sim.parameters import nominal_yield_strain, preset
from mcepm.sweep import run_sweep


def records(path: Path) -> dict:
    with h5py.File(path, "r") as handle:
        return {name: handle["records"][name][()] for name in handle["records"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--n", type=int, default=24)
    parser.add_argument("--strain-max", type=float, default=2.0, help="units of eps_y (nominal)")
    parser.add_argument("--workers", type=int, default=2)
    arguments = parser.parse_args(argv)
    from dask.distributed import Client, LocalCluster

    base = preset("quick")
    eps_y = nominal_yield_strain(base.material, base.loading)
    runs = [
        base.replace(
            mesh__n=arguments.n, loading__strain_max=arguments.strain_max * eps_y, seed=seed
        )
        for seed in range(arguments.runs)
    ]
    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        start = time.perf_counter()
        serial = run_sweep(runs, scratch / "serial", scheduler="inline", progress=False)
        serial_seconds = time.perf_counter() - start
        start = time.perf_counter()
        cluster = LocalCluster(
            n_workers=arguments.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
        )
        client = Client(cluster)
        client.wait_for_workers(arguments.workers)
        client.run(lambda: importlib.import_module("mcepm.sweep.runner") and None)  # start-up
        startup_seconds = time.perf_counter() - start
        try:
            start = time.perf_counter()
            swept = run_sweep(runs, scratch / "dask", client=client, progress=False)
            sweep_seconds = time.perf_counter() - start
        finally:
            client.close()
            cluster.close()
        assert serial.ok and swept.ok
        identical = all(
            all(np.array_equal(a[name], b[name]) for name in a)
            for a, b in (
                (records(x), records(y)) for x, y in zip(serial.paths, swept.paths, strict=True)
            )
        )
    per_run = serial_seconds / len(runs)
    print(
        f"{len(runs)} runs, n = {arguments.n} ({2 * arguments.n**2} elements), to "
        f"{arguments.strain_max} eps_y; {per_run:.2f} s per run serially"
    )
    print(f"serial (inline, 1 process)          {serial_seconds:8.2f} s")
    print(f"local cluster start-up ({arguments.workers} workers)  {startup_seconds:8.2f} s")
    print(f"sweep on {arguments.workers} workers                  {sweep_seconds:8.2f} s")
    print(
        f"throughput ratio (serial / sweep)   {serial_seconds / sweep_seconds:8.2f}   "
        f"(with start-up {serial_seconds / (sweep_seconds + startup_seconds):.2f}; "
        f"ideal {arguments.workers})"
    )
    print(f"records bit-identical: {identical}")


if __name__ == "__main__":
    main()
