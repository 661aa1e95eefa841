"""Provenance of every result file: package version, git revision, time, host, parameters, seed."""

from __future__ import annotations

import datetime
import json
import platform
import subprocess
from pathlib import Path


def package_version() -> str:
    """Installed version of the ``mcepm`` distribution, or ``"unknown"``."""
    # imported here: importlib.metadata is most of this module's import time, and every
    # ``import mcepm`` imports this module (``mcepm.common`` binds ``provenance`` eagerly)
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("mcepm")
    except PackageNotFoundError:
        return "unknown"


def _is_mcepm_checkout(folder: Path) -> bool:
    pyproject = folder / "pyproject.toml"
    return pyproject.is_file() and 'name = "mcepm"' in pyproject.read_text(errors="replace")


def _checkout_revision(start: Path) -> str | None:
    """Commit (``+dirty`` if tracked files differ) of the mcepm git checkout containing ``start``,
    or None when ``start`` is not inside one (or git is missing)."""
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"],
            cwd=start,
            text=True,
            capture_output=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        if not _is_mcepm_checkout(Path(top)):
            return None
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=top,
            text=True,
            capture_output=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=top,
            text=True,
            capture_output=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("+dirty" if dirty.strip() else "")


def _recorded_revision() -> str | None:
    """The commit recorded by the build of an installed copy (``build_revision.txt``, written by
    ``setup.py``'s build hook), or None."""
    try:
        recorded = Path(__file__).with_name("build_revision.txt").read_text().strip()
    except OSError:
        return None
    return recorded if recorded and recorded != "unknown" else None


def git_revision() -> str:
    """Commit of the mcepm code that runs (``+dirty`` if modified), or ``"unknown"``.

    Looks in the folder of this module (editable installs), then at the commit a built copy
    recorded (a non-editable install, run from anywhere), then in the current folder (an install
    whose build could not see git, run from its checkout); only a checkout of mcepm counts.
    """
    for source in (
        lambda: _checkout_revision(Path(__file__).resolve().parent),
        _recorded_revision,
        lambda: _checkout_revision(Path.cwd()),
    ):
        revision = source()
        if revision is not None:
            return revision
    return "unknown"


def provenance(parameters: dict | None = None, seed: int | None = None) -> dict[str, str]:
    """A flat record of strings for file metadata (HDF5 attributes, PDF/PNG metadata, JSON).

    ``parameters`` is stored as sorted JSON; ``seed`` as a decimal string (``"none"`` if absent).
    """
    return {
        "mcepm_version": package_version(),
        "git_revision": git_revision(),
        "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "parameters": json.dumps(parameters or {}, sort_keys=True, default=str),
        "seed": "none" if seed is None else str(int(seed)),
    }
