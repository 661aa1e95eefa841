"""Atomic output: a result file either exists complete or not at all.

The temporary file comes from :func:`tempfile.mkstemp`, which creates it with mode ``0o600``;
before the rename it gets the mode an ordinary ``open(path, "w")`` would have given it
(``0o666`` less the process umask), so result files on shared file systems stay readable by
whoever the umask allows.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator


def _umask() -> int:
    """The process umask, read without changing it where the OS allows (``/proc`` on Linux):
    ``os.umask`` can only be read by setting it, which races with other threads creating files."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_output_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds.

    The temporary file lives in the destination folder (so the final ``os.replace`` is atomic on the
    same file system) and keeps the destination's suffix (so writers that infer the format from the
    name, e.g. matplotlib, still work). On an exception the temporary file is removed and ``path``
    is left untouched. The parent folder is created if missing.
    """
    destination = Path(path)
    destination.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(
        prefix=f".{destination.stem}.", suffix=destination.suffix, dir=destination.parent
    )
    os.close(handle)
    temporary_path = Path(temporary)
    try:
        yield temporary_path
        os.chmod(temporary_path, 0o666 & ~_umask())
        os.replace(temporary_path, destination)
    finally:
        if temporary_path.exists():
            temporary_path.unlink()


def write_json(path: str | os.PathLike, document) -> Path:
    """Write ``document`` as indented JSON (two spaces, a final newline) to ``path`` through
    :func:`atomic_output_path`; returns the path."""
    import json

    destination = Path(path)
    with atomic_output_path(destination) as temporary:
        temporary.write_text(json.dumps(document, indent=2) + "\n")
    return destination


def check_writable(path: str | os.PathLike, *, name: str = "out") -> Path:
    """Make sure a result can be written to ``path`` before any work: its folder is created if
    missing and a temporary file is created and removed there. ValueError naming ``name``, the
    path and the cause otherwise (``path`` itself is never touched)."""
    destination = Path(path)
    if destination.is_dir():
        raise ValueError(f"{name}: {destination} is a folder; give a file name")
    check_folder(destination.parent, name=name, probe=f".{destination.stem}.probe.")
    return destination


def check_folder(path: str | os.PathLike, *, name: str, probe: str = ".probe.") -> Path:
    """Make sure results can be written into the folder ``path`` before any work: it is created
    (with its parents) if missing, and a temporary file named ``probe...`` is created and removed
    there. ValueError naming ``name`` when ``path`` or one of its parents is a file, or the folder
    cannot be created or written (the cause, e.g. permission denied, read-only file system)."""
    folder = Path(path)
    for candidate in (folder, *folder.parents):
        if candidate.exists() or candidate.is_symlink():
            if not candidate.is_dir():
                where = "" if candidate == folder else f" (in {folder})"
                raise ValueError(f"{name}: {candidate} is a file, not a folder{where}")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
        handle, probe_path = tempfile.mkstemp(prefix=probe, dir=folder)
        os.close(handle)
        os.unlink(probe_path)
    except OSError as error:
        raise ValueError(f"{name}: cannot write in {folder} ({error.strerror or error})") from None
    return folder


def move_aside(path: str | os.PathLike) -> Path:
    """Rename an unusable result file to ``<name>.corrupt-<UTC timestamp>`` (kept for inspection,
    never reused); returns the new path."""
    import datetime

    source = Path(path)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%S%fZ")
    target = source.with_name(f"{source.name}.corrupt-{stamp}")
    os.replace(source, target)
    return target
