"""``mcepm figures``: regenerate the paper's figures (see :mod:`mcepm.paper_figs.make`)."""
from __future__ import annotations

import argparse
from pathlib import Path


def register(commands) -> None:
    """Add the ``figures`` command to the top-level sub-parsers."""
    from mcepm.paper_figs import data
    from mcepm.paper_figs.make import FIGURES

    figures = commands.add_parser("figures", help="regenerate the paper's figures (PDF + PNG)")
    figures.add_argument("--preset", choices=data.PRESETS, default="quick",
                         help="sample set: quick (minutes), paper (hours), tiny (tests)")
    figures.add_argument("--out", type=Path, default=Path("figures"), help="output folder")
    figures.add_argument("--cache", type=Path, default=None,
                         help=f"run cache folder (default $MCEPM_CACHE or {data.DEFAULT_CACHE})")
    figures.add_argument("--only", nargs="+", choices=sorted(FIGURES), default=None,
                         help="make only these figures")
    figures.add_argument("--workers", type=int, default=2, help="simulation processes")
    figures.set_defaults(handler=figures_command)


def figures_command(arguments: argparse.Namespace) -> int:
    """Forward to :func:`mcepm.paper_figs.make.main`."""
    from mcepm.paper_figs.make import main

    if arguments.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {arguments.workers}")
    argv = ["--preset", arguments.preset, "--out", str(arguments.out),
            "--workers", str(arguments.workers)]
    if arguments.cache is not None:
        argv += ["--cache", str(arguments.cache)]
    if arguments.only:
        argv += ["--only", *arguments.only]
    main(argv)
    return 0
