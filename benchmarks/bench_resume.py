"""Cost of a resume with and without the near fields kept beside the checkpoint.

A named-backend run of the paper protocol (p = 8, phi = 65) at ``--n`` is stopped at its first
checkpoint after ``--stop`` nominal eps_y, then resumed twice from copies of that checkpoint: once
with its ``<out>.near_fields.h5`` (the default since 9190d67) and once without it (every near field
solved for again on first use, as before). Printed: the wall time of each resume to
``--strain-max`` nominal eps_y, the near fields reloaded, and whether both resumed runs end with the
same records (they must: the file is speed only). Not a test.

Usage: python benchmarks/bench_resume.py [--n 64] [--stop 1.5] [--strain-max 2.5]
       [--backend near_field|continuum_far_field]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from mcepm.sim.parameters import nominal_yield_strain, preset
from mcepm.sim.run_file import read_run
from mcepm.sim.simulation import checkpoint_path, near_fields_path, run_simulation


class _Stop(Exception):
    pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=64)
    parser.add_argument("--stop", type=float, default=1.5)
    parser.add_argument("--strain-max", type=float, default=2.5)
    parser.add_argument("--backend", default="near_field")
    arguments = parser.parse_args()
    base = preset("paper", mesh__n=arguments.n)
    eps_y = nominal_yield_strain(base.material, base.loading)
    parameters = base.replace(
        loading__strain_max=arguments.strain_max * eps_y,
        output__checkpoint_seconds=1.0,
        dynamics__response_backend=arguments.backend,
    )
    folder = Path(tempfile.mkdtemp(prefix="bench_resume_"))
    first = folder / "first.h5"

    def stop(state, *_):
        if state.strain >= arguments.stop * eps_y:
            raise _Stop

    start = time.perf_counter()
    try:
        run_simulation(parameters, first, on_checkpoint=stop)
    except _Stop:
        pass
    print(
        f"n = {arguments.n} {arguments.backend}: stopped at {arguments.stop} eps_y after "
        f"{time.perf_counter() - start:.1f} s"
    )
    results = {}
    for keep in (True, False):
        out = folder / f"resume_{keep}.h5"
        shutil.copy(checkpoint_path(first), checkpoint_path(out))
        if keep:
            shutil.copy(near_fields_path(first), near_fields_path(out))
        start = time.perf_counter()
        run_simulation(parameters, out, resume=True)
        seconds = time.perf_counter() - start
        results[keep] = read_run(out)
        label = "with the kept near fields" if keep else "solving them again"
        print(f"  resume {label:<26}: {seconds:7.1f} s")
    same = all(
        np.array_equal(results[True].records[k], v) for k, v in results[False].records.items()
    )
    print(f"  same records: {same}")
    shutil.rmtree(folder)


if __name__ == "__main__":
    main()
