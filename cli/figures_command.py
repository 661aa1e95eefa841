"""``mcepm figures``: regenerate the paper's figures (see :mod:`mcepm.paper_figs.make`)."""

from __future__ import annotations

import argparse


def register(commands) -> None:
    """Add the ``figures`` command (options of :func:`mcepm.paper_figs.make.add_arguments`)."""
    from mcepm.paper_figs.make import add_arguments

    figures = commands.add_parser("figures", help="regenerate the paper's figures (PDF + PNG)")
    add_arguments(figures)
    figures.set_defaults(handler=figures_command)


def figures_command(arguments: argparse.Namespace) -> int:
    """Run :func:`mcepm.paper_figs.make.make` on the parsed options."""
    from mcepm.paper_figs.make import make

    make(arguments)
    return 0
