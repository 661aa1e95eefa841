"""Command-line interface ``mcepm``: one sub-command group per part of the toolkit."""

from __future__ import annotations

import argparse
import os
import sys

from mcepm.cli import (
    analysis_commands,
    figures_command,
    infer_command,
    run_command,
    sweep_command,
    theory_commands,
)
from mcepm.common.provenance import package_version


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="mcepm",
        description="Mohr-Coulomb elasto-plastic model: analytic theory, reference simulation and "
        "validation (Karimi & Barrat).",
    )
    parser.add_argument("--version", action="version", version=f"mcepm {package_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    theory_commands.register(commands)
    run_command.register(commands)
    sweep_command.register(commands)
    analysis_commands.register(commands)
    figures_command.register(commands)
    infer_command.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``mcepm`` console script; returns the process exit status."""
    parser = build_parser()
    arguments = parser.parse_args(argv)
    try:
        return int(arguments.handler(arguments) or 0)
    except ValueError as error:  # invalid user input, already phrased for the user
        if os.environ.get("MCEPM_TRACEBACK") == "1":  # a ValueError from deep inside: show where
            raise
        print(f"mcepm: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a read or write failed (disk full, quota, permissions, I/O error)
        if os.environ.get("MCEPM_TRACEBACK") == "1":
            raise
        where = f" {error.filename}" if getattr(error, "filename", None) else ""
        print(
            f"mcepm: error: cannot read or write{where}: {error.strerror or error}", file=sys.stderr
        )
        return 1
