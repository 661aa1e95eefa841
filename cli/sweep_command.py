"""``mcepm sweep SPEC.toml``: an ensemble or a parameter sweep of simulations on Dask.

One HDF5 run file per run in the output folder (``run-<parameters hash>.h5``, as in a run cache)
plus ``index.json`` (parameters -> file, status, error); see :mod:`mcepm.sweep`. Re-running the same
command continues a killed or failed sweep; finished runs are never recomputed. Exit status: 0 when
every run is done, 1 when some failed, 2 for invalid input, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(commands) -> None:
    """Add the ``sweep`` command to the top-level sub-parsers."""
    sweep = commands.add_parser(
        "sweep",
        help="run an ensemble / parameter sweep of simulations on Dask (resumable)",
        description="Run every simulation of a sweep spec (a grid and/or list over run parameters, "
        "plus seeds) on a Dask cluster; one HDF5 file per run and an index.json in the "
        "output folder. Re-run the same command to continue an interrupted sweep.",
    )
    sweep.add_argument("spec", type=Path, help="sweep spec TOML (see examples/sweep_example.toml)")
    sweep.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: the spec's 'out', else <spec stem>.sweep next to the spec)",
    )
    sweep.add_argument(
        "--scheduler",
        default="local",
        metavar="ADDRESS",
        help="'local' (default: a Dask LocalCluster sized to this machine), "
        "'inline' (no Dask: one run after the other in this process) or the "
        "address of a running Dask scheduler, e.g. tcp://HOST:8786",
    )
    sweep.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes of the local cluster (default: the machine's cores)",
    )
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.add_argument(
        "--skip-failed",
        action="store_true",
        help="do not retry runs that failed in an earlier sweep of this folder",
    )
    sweep.add_argument(
        "--list",
        action="store_true",
        help="print every run with its status in the output folder; run nothing",
    )
    sweep.set_defaults(handler=sweep_command)


def output_folder(arguments: argparse.Namespace, spec) -> Path:
    """``--out``, else the spec's ``out``, else ``<spec stem>.sweep`` beside the spec file."""
    if arguments.out is not None:
        return arguments.out
    if spec.out is not None:
        return spec.out
    return arguments.spec.with_name(f"{arguments.spec.stem}.sweep")


def sweep_command(arguments: argparse.Namespace) -> int:
    """Run (or ``--list``) the sweep; one line per finished run on stderr, a summary on stdout."""
    from mcepm.common import check_folder
    from mcepm.sweep.runner import describe, run_sweep, sweep_status
    from mcepm.sweep.spec import load_spec

    if arguments.workers is not None and arguments.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {arguments.workers}")
    if arguments.workers is not None and arguments.scheduler != "local":
        raise ValueError(
            "--workers sizes the local cluster; it cannot be combined with "
            f"--scheduler {arguments.scheduler}"
        )
    spec = load_spec(arguments.spec)
    runs = spec.runs()
    parameter_sets = [run.parameters for run in runs]
    labels = [run.varied for run in runs]
    folder = output_folder(arguments, spec)
    if not arguments.list:
        check_folder(folder, name="--out")
    if arguments.list:
        rows = sweep_status(parameter_sets, folder, labels)
        for row in rows:
            detail = row["error"] if row["status"] == "failed" else row["file"]
            print(f"{row['status']:<11} {describe(row['varied'], row['key'])}  {detail}")
        counts = {
            s: sum(r["status"] == s for r in rows)
            for s in ("done", "failed", "interrupted", "pending")
        }
        print(f"{len(rows)} runs in {folder}: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
        return 0

    def log(line: str) -> None:
        if arguments.no_progress:
            print(line, file=sys.stderr, flush=True)
        else:
            from tqdm import tqdm

            tqdm.write(line, file=sys.stderr)

    print(
        f"mcepm sweep: {len(runs)} runs -> {folder} (scheduler: {arguments.scheduler})",
        file=sys.stderr,
        flush=True,
    )
    try:
        result = run_sweep(
            parameter_sets,
            folder,
            scheduler=arguments.scheduler,
            workers=arguments.workers,
            progress=not arguments.no_progress,
            labels=labels,
            retry_failed=not arguments.skip_failed,
            log=log,
            description={"spec": str(arguments.spec.resolve()), **spec.to_dict()},
        )
    except KeyboardInterrupt:
        print(
            f"mcepm sweep: interrupted; run the same command again to continue "
            f"(index: {folder / 'index.json'})",
            file=sys.stderr,
        )
        return 130
    counts = result.counts()
    print(
        f"{counts['total']} runs: {counts['done']} done ({counts['cached']} already done), "
        f"{counts['failed']} failed; index {result.index} ({result.seconds:.1f} s)"
    )
    for outcome in result.failed:
        print(f"  FAILED {describe(outcome.varied, outcome.key)}: {outcome.error}")
    return 0 if result.ok else 1
