"""Scaling of the paper protocol with the mesh size: n = 32, 48, 64, 80, 112, 160.

Each size runs in its own process (so its peak RSS is its own): the paper preset (p = 8,
phi = 65, quasi-static) to ``--strain-max`` nominal eps_y, with the default column cache (sized
from the memory available, ``mcepm.sim.memory``). Printed per size: elements, wall time of the run
(build and preparation apart), sub-steps, column solves, column uses and the cache hit rate
(1 - solves / uses), cache capacity (columns and as a share of all), peak RSS, and the load
average; then the exponent of run time against element count (least squares on log-log) over
the sizes run. Targets (stated here since 771e965, 2026-12-18): n = 160 to 4 eps_y in <= 15 min
with peak RSS <= 12 GiB; n = 320 (``--with-320``) in <= 6 h with <= 20 GiB. ``--backend NAME``
runs sizes above ``--exact-max-n`` (default: all sizes exact) with the named approximate
backend NAME (``near_field`` or ``continuum_far_field``,
``mcepm.sim.parameters.RESPONSE_BACKENDS``); the table names the backend of every row, and the
fitted exponent is printed per backend.

``--parts`` also counts, per size, the avalanches, the far-field flushes (and how many elements
with pending increments each one had) and the near fields built (the approximate backends), and
times the parts of the run by wrapping, in the benchmark's process only, the response operator's
methods: the solves of response columns (``compute_column(s)``, ``compute_near_columns``, ``full``:
back-substitutions), the column sums (``apply`` of the exact operator), the near-field scatter
(``apply_in_place``, the sub-steps' pass that also adds the near change to the stress of the
elements it reaches and yield-tests them, and ``near_change``, the flushes' scatter, each less the
solves it triggers) and the flushes (``flush`` and ``flush_in_place``, which adds the far field and
yield-tests every element, less the solves and scatters inside them; until the in-place flush was
wrapped too, 2026-12-24, its time fell in "loop"); the rest of the run is the sub-step loop itself
(Python and the element kernels). The wrappers cost about a microsecond a call, so a ``--parts``
run is not the timed run: time it without ``--parts``. Where the compiled sub-steps apply
(``mcepm.sim.compiled_substeps``, since 2026-12-24) the sub-steps' near scatter happens inside the
compiled call and counts as "loop"; only the flushes' scatter is "near_scatter".

``--set SECTION.NAME=VALUE`` (repeatable) changes a parameter of the backend's sizes, e.g. the
fast configuration ``--backend continuum_far_field --set dynamics.near_field_construction=probing
--set dynamics.near_radius=12``; with probing the near fields are made while the model is built, so
the table's ``build s`` column (mesh, factorisation, near fields, preparation) belongs to the run's
cost.

``--compare-substeps`` runs every size of the near-field backends a second time with the
compiled sub-steps off (``mcepm.sim.compiled_substeps``: the same sub-steps, bit for bit, made by
the Python loop) and prints the ratio of the two run times, measured one after the other.

``--geometry biaxial`` runs the paper preset's biaxial sample instead (``n`` cells across the
width, H/W = 2, so ``4 n^2`` elements; ``--strain-max`` in units of its nominal eps_y), e.g. the
target's N = 160 with ``--backend coarse_far_field``.

Usage: python benchmarks/bench_scaling.py [--sizes 32 48 64] [--strain-max 4] [--with-320]
       [--backend continuum_far_field --exact-max-n 80] [--parts] [--json out.json]
       [--geometry biaxial]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

DEFAULT_SIZES = (32, 48, 64, 80, 112, 160)


#: ``part -> (class, methods)`` timed by ``--parts``: solves first, then the operations whose own
#: time is what is left when the solves (and, for flushes, the scatters) inside them are taken out.
PARTS = {
    "solves": ("response", ("compute_column", "compute_columns", "compute_near_columns", "full")),
    "column_sums": ("response", ("apply",)),
    "near_scatter": ("near_field", ("apply_in_place", "near_change")),
    "flushes": ("near_field", ("flush", "flush_in_place")),
}


class PartTimer:
    """Wall time per part of :data:`PARTS`, each part's time its own: a call's time less the time
    of the timed calls inside it (a flush that solves counts its solve as a solve)."""

    def __init__(self):
        self.seconds = dict.fromkeys(PARTS, 0.0)
        self.calls = dict.fromkeys(PARTS, 0)
        self._inner = [0.0]  # time of timed calls inside the current one, per nesting level

    def wrap(self, owner, name: str, part: str) -> None:
        method = getattr(owner, name)

        def timed(*args, **kwargs):
            self._inner.append(0.0)
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - start
                inner = self._inner.pop()
                self.seconds[part] += elapsed - inner
                self.calls[part] += 1
                self._inner[-1] += elapsed

        setattr(owner, name, timed)

    def install(self, model) -> None:
        """Wrap the methods of ``model.response`` and ``model.near_field`` (instances only)."""
        owners = {"response": model.response, "near_field": model.near_field}
        for part, (owner, names) in PARTS.items():
            if owners[owner] is None:
                continue
            for name in names:
                self.wrap(owners[owner], name, part)


def flush_size_text(bins: list[int]) -> str:
    """The flushes by their count ``k`` of elements with pending increments, as cumulative
    shares at k = 1, 3, 7, 15, ... (``bins[b]``: flushes with ``2^b <= k < 2^(b+1)``,
    :attr:`mcepm.sim.near_field.NearFieldResponse.flush_sources`)."""
    total = sum(bins)
    if not total:
        return "pending per flush: no flush"
    last = max(b for b, count in enumerate(bins) if count)
    shares = np.cumsum(bins[: last + 1]) / total
    return "pending per flush: " + ", ".join(
        f"k<={2 ** (b + 1) - 1} {share:.0%}" for b, share in enumerate(shares)
    )


def single(
    n: int,
    strain_max: float,
    backend: str = "exact",
    parts: bool = False,
    settings: tuple[str, ...] = (),
    python_substeps: bool = False,
    geometry: str = "periodic",
) -> dict:
    """One size in this process: the measurements of the module docstring (``settings``:
    ``SECTION.NAME=VALUE`` texts of ``--set``; ``python_substeps``: the compiled sub-steps off;
    ``geometry``: the paper preset's periodic cell or its biaxial sample, ``n`` across ``W``)."""
    from mcepm.cli.analysis_commands import parse_assignment
    from mcepm.sim.model import build_model
    from mcepm.sim.parameters import nominal_yield_strain, preset
    from mcepm.sim.preparation import prepare
    from mcepm.sim.records import RunRecorder
    from mcepm.sim.run_loop import advance

    if python_substeps:
        from mcepm.sim import compiled_substeps

        compiled_substeps.ENABLED = False
    parameters = preset("paper", geometry)
    eps_y = nominal_yield_strain(parameters.material, parameters.loading, geometry)
    changes = {name.replace(".", "__"): value for name, value in map(parse_assignment, settings)}
    parameters = parameters.replace(
        mesh__n=n,
        loading__strain_max=strain_max * eps_y,
        dynamics__response_backend=backend,
        **changes,
    )
    start = time.perf_counter()
    model = build_model(parameters)
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    timer = None
    if parts:
        timer = PartTimer()
        timer.install(model)
    prepared = time.perf_counter()
    load = os.getloadavg()[0]
    state = advance(model, state, rng, RunRecorder())
    finished = time.perf_counter()
    response = model.response
    capacity = min(response.max_columns, model.n_el)
    extra: dict = {}
    if timer is not None:
        near = model.near_field
        run_s = finished - prepared
        extra = {
            "avalanches": int(state.avalanche),
            "flushes": None if near is None else int(near.flushes),
            "flush_sources": None if near is None else near.flush_sources.tolist(),
            "near_fields_built": None if near is None else int(near.computed.sum()),
            "probe_block_solves": (
                None if near is None or near.probe_counts is None else near.probe_counts["solves"]
            ),
            "part_seconds": dict(timer.seconds, loop=run_s - sum(timer.seconds.values())),
            "part_calls": timer.calls,
        }
    return {
        "n": n,
        "geometry": geometry,
        "backend": backend,
        "settings": list(settings),
        "python_substeps": python_substeps,
        "elements": model.n_el,
        "build_and_prepare_s": prepared - start,
        "run_s": finished - prepared,
        "substeps": state.substep,
        "column_solves": response.column_solves,
        "column_uses": response.column_uses,
        "hit_rate": (
            1.0 - response.column_solves / response.column_uses if response.column_uses else None
        ),
        "cache_columns": capacity,
        "cache_share": capacity / model.n_el,
        "peak_rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
        "load_before": load,
        "load_after": os.getloadavg()[0],
        **extra,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(DEFAULT_SIZES))
    parser.add_argument("--strain-max", type=float, default=4.0, help="units of nominal eps_y")
    parser.add_argument("--with-320", action="store_true", help="also n = 320 (hours)")
    parser.add_argument("--json", default=None, help="write the table as JSON")
    parser.add_argument(
        "--backend", default="exact", help="response backend of the sizes above --exact-max-n"
    )
    parser.add_argument(
        "--exact-max-n",
        type=int,
        default=None,
        help="largest size run exact when --backend is given (default: none)",
    )
    parser.add_argument(
        "--parts",
        action="store_true",
        help="also count avalanches, flushes and near fields and time the run's parts",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.NAME=VALUE",
        help="change a parameter of the --backend sizes (repeatable)",
    )
    parser.add_argument(
        "--compare-substeps",
        action="store_true",
        help="run the near-field sizes again with the compiled sub-steps off; print the ratio",
    )
    parser.add_argument(
        "--geometry",
        choices=("periodic", "biaxial"),
        default="periodic",
        help="the paper preset's periodic cell (default) or its biaxial sample (n across W, "
        "H/W = 2; strains in units of the biaxial nominal eps_y)",
    )
    parser.add_argument("--python-substeps", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--single", type=int, default=None, help=argparse.SUPPRESS)
    arguments = parser.parse_args(argv)
    if arguments.single is not None:
        row = single(
            arguments.single,
            arguments.strain_max,
            arguments.backend,
            arguments.parts,
            tuple(arguments.set),
            arguments.python_substeps,
            arguments.geometry,
        )
        print(json.dumps(row))
        return 0
    from mcepm.sim.parameters import RESPONSE_BACKENDS

    if arguments.backend not in RESPONSE_BACKENDS:
        parser.error(f"--backend must be one of {RESPONSE_BACKENDS}, got {arguments.backend!r}")
    exact_max = -1 if arguments.exact_max_n is None else arguments.exact_max_n
    sizes = list(arguments.sizes) + ([320] if arguments.with_320 else [])
    rows = []
    print(f"geometry: {arguments.geometry}")
    print(
        f"{'n':>4} {'backend':>19} {'elements':>8} {'build s':>8} {'run s':>9} {'sub-steps':>10} "
        f"{'solves':>8} {'hit':>6} {'cache':>12} {'RSS GiB':>8} {'load':>9}"
    )
    runs = [
        (n, "exact" if n <= exact_max else arguments.backend, python)
        for n in sizes
        for python in (False, True)
        if not python or (arguments.compare_substeps and n > exact_max)
    ]
    for n, backend, python in runs:
        output = subprocess.run(
            [
                sys.executable,
                __file__,
                "--single",
                str(n),
                "--strain-max",
                str(arguments.strain_max),
                "--backend",
                backend,
                "--geometry",
                arguments.geometry,
                *(["--parts"] if arguments.parts else []),
                *(["--python-substeps"] if python else []),
                *(
                    f"--set={setting}"
                    for setting in (arguments.set if backend == arguments.backend else [])
                ),
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        row = json.loads(output.strip().splitlines()[-1])
        if python:
            compiled = rows[-1]
            print(
                f"     compiled sub-steps off: run {row['run_s']:.1f} s, compiled/off "
                f"{compiled['run_s'] / row['run_s']:.2f}, same sub-steps: "
                f"{'yes' if row['substeps'] == compiled['substeps'] else 'NO'}",
                flush=True,
            )
            compiled["python_substeps_run_s"] = row["run_s"]
            continue
        rows.append(row)
        hit = "-" if row["hit_rate"] is None else f"{row['hit_rate']:.3f}"
        print(
            f"{n:4d} {backend:>19} {row['elements']:8d} {row['build_and_prepare_s']:8.1f} "
            f"{row['run_s']:9.1f} {row['substeps']:10d} "
            f"{row['column_solves']:8d} {hit:>6} "
            f"{row['cache_columns']:6d} ({row['cache_share']:.0%}) {row['peak_rss_gib']:8.2f} "
            f"{row['load_before']:4.1f}/{row['load_after']:4.1f}",
            flush=True,
        )
        if arguments.parts:
            shares = ", ".join(
                f"{part} {seconds / row['run_s']:.0%}"
                for part, seconds in row["part_seconds"].items()
            )
            counts = ", ".join(
                f"{key} {row[key]}"
                for key in ("avalanches", "flushes", "near_fields_built", "probe_block_solves")
                if row[key] is not None
            )
            print(f"     {counts}; time: {shares}", flush=True)
            if row.get("flush_sources"):
                print(f"     {flush_size_text(row['flush_sources'])}", flush=True)
    for backend in dict.fromkeys(r["backend"] for r in rows):
        same = [r for r in rows if r["backend"] == backend]
        if len(same) >= 2:
            elements = np.log([r["elements"] for r in same])
            times = np.log([r["run_s"] for r in same])
            exponent = float(np.polyfit(elements, times, 1)[0])
            print(
                f"{backend}: run time ~ elements^{exponent:.2f} over n = {[r['n'] for r in same]}"
            )
    if arguments.json:
        with open(arguments.json, "w", encoding="utf-8") as handle:
            json.dump(
                {
                    "rows": rows,
                    "geometry": arguments.geometry,
                    "strain_max_eps_y": arguments.strain_max,
                },
                handle,
                indent=2,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
