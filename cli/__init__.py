"""Command-line interface ``mcepm``: one sub-command group per part of the toolkit.

Every error is one line ``mcepm: error: ...`` on stderr: bad input (argparse's own errors
included: the usage block is shown by ``--help`` only) exits with status 2, a failed read or write
(disk full, quota, permissions) with 1. Warnings are one line ``mcepm: warning: ...``.
``MCEPM_TRACEBACK=1`` shows the traceback of an error and warnings as Python formats them.
"""

from __future__ import annotations

import argparse
import errno
import os
import re
import sys
import warnings

from mcepm.cli import (
    analysis_commands,
    figures_command,
    infer_command,
    run_command,
    sweep_command,
    theory_commands,
)
from mcepm.common.provenance import package_version


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors (an unknown choice, a value of the wrong type, a missing
    option) are the one line ``mcepm: error: ...`` of every other error, exit status 2; the sub-
    commands' parsers are of this class too (``add_subparsers`` makes them of the parent's)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # "-1e308" is a negative number, not an unknown option (argparse before Python 3.13 knew
        # only "-1" and "-1.5", and said of "--pressure -1e3" that it "expected one argument")
        self._negative_number_matcher = re.compile(r"^-(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?$")

    def error(self, message: str):
        self.exit(2, f"mcepm: error: {message}\n")


#: Errors of a write that no retry helps: said as "cannot write", not "cannot read or write".
_WRITE_ERRORS = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG)


def _warning_line(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` of the command line: one line, without the source location."""
    print(f"mcepm: warning: {message}", file=sys.stderr if file is None else file, flush=True)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every sub-command registered."""
    parser = OneLineParser(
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
    traceback = os.environ.get("MCEPM_TRACEBACK") == "1"
    try:
        with warnings.catch_warnings():
            if not traceback:
                warnings.showwarning = _warning_line
            return int(arguments.handler(arguments) or 0)
    except ValueError as error:  # invalid user input (a missing input file too), phrased for users
        if traceback:  # a ValueError from deep inside: show where
            raise
        print(f"mcepm: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # a read or write failed (disk full, quota, permissions, I/O error)
        if traceback:
            raise
        where = f" {error.filename}" if getattr(error, "filename", None) else ""
        verb = "cannot write" if error.errno in _WRITE_ERRORS else "cannot read or write"
        print(f"mcepm: error: {verb}{where}: {error.strerror or error}", file=sys.stderr)
        return 1
