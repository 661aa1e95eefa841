"""Atomic output: a result file either exists complete or not at all.

The temporary file comes from :func:`tempfile.mkstemp`, which creates it with mode ``0o600``;
before the rename it gets the mode an ordinary ``open(path, "w")`` would have given it
(``0o666`` less the process umask), so result files on shared file systems stay readable by
whoever the umask allows.

A temporary file is named ``.<stem>.tmp-<pid>-<host>.<random><suffix>`` beside its target: the
writer's process id and host. A writer killed before its rename (``kill -9``, a lost node) leaves
it behind; the next writer of the same target removes those of its host whose process is gone
(:func:`remove_stale_temporaries`, one warning line naming them). Temporary files of live processes
and of other hosts (a shared file system) are never touched.

A write that fails (disk full, quota, I/O error) raises OSError naming the target, not the
temporary file, and leaves no temporary file. HDF5 files are built in memory and written by this
module (:func:`atomic_hdf5`), never by HDF5 itself: see there why.
"""

from __future__ import annotations

import contextlib
import glob
import os
import re
import socket
import tempfile
import warnings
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


def _host() -> str:
    """This machine's name as it appears in temporary file names (ASCII letters, digits, ``_``
    and ``-``; no dot, which separates the name's parts)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", socket.gethostname()) or "host"


def temporary_prefix(path: str | os.PathLike) -> str:
    """The name prefix of the temporary files of target ``path``: ``.<stem>.tmp-<pid>-<host>.``."""
    return f".{Path(path).stem}.tmp-{os.getpid()}-{_host()}."


def _process_gone(pid: int) -> bool:
    """Whether no process ``pid`` runs on this machine (False when unsure: another user's process,
    or a platform where ``os.kill(pid, 0)`` is not a harmless probe)."""
    if os.name != "posix" or pid == os.getpid() or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except OSError:  # EPERM: alive, another user's
        return False
    return False


def remove_stale_temporaries(path: str | os.PathLike, *, stacklevel: int = 2) -> list[Path]:
    """Remove the temporary files of target ``path`` (see the module docstring) that a process of
    this host left when it died; returns them. One warning names them (nothing when there are
    none). A process id reused since by another process keeps its file: never a live writer's."""
    destination = Path(path)
    pattern = re.compile(
        rf"\.{re.escape(destination.stem)}\.tmp-(?P<pid>[0-9]+)-(?P<host>[A-Za-z0-9_-]+)\."
        rf"[A-Za-z0-9_]+{re.escape(destination.suffix)}"
    )
    host = _host()
    removed, pids = [], []
    candidates = glob.glob(
        glob.escape(f"{destination.parent}{os.sep}.{destination.stem}.tmp-") + "*"
    )
    for candidate in sorted(candidates):
        match = pattern.fullmatch(os.path.basename(candidate))
        if match is None or match["host"] != host or not _process_gone(int(match["pid"])):
            continue
        try:
            os.unlink(candidate)
        except OSError:  # removed meanwhile, or not ours to remove
            continue
        removed.append(Path(candidate))
        pids.append(match["pid"])
    if removed:
        names = ", ".join(p.name for p in removed)
        warnings.warn(
            f"{destination.parent}: removed {len(removed)} temporary file(s) of "
            f"{destination.name} left by process(es) {', '.join(dict.fromkeys(pids))}, "
            f"no longer running: {names}",
            stacklevel=stacklevel,
        )
    return removed


def _naming(error: OSError, temporary: Path, destination: Path) -> OSError:
    """``error`` naming ``destination`` where it named the temporary file or no file."""
    if error.errno is None or error.filename not in (None, str(temporary), temporary):
        return error
    return OSError(error.errno, error.strerror or str(error), str(destination))


@contextlib.contextmanager
def atomic_output_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` only if the block succeeds.

    The temporary file lives in the destination folder (so the final ``os.replace`` is atomic on the
    same file system) and keeps the destination's suffix (so writers that infer the format from the
    name, e.g. matplotlib, still work); its name carries this process's id and host, and the
    temporary files of ``path`` that dead processes of this host left are removed first
    (:func:`remove_stale_temporaries`). On an exception the temporary file is removed and ``path``
    is left untouched; an OSError of the write (disk full, quota) names ``path``. The parent folder
    is created if missing.
    """
    destination = Path(path)
    destination.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(destination, stacklevel=4)
    handle, temporary = tempfile.mkstemp(
        prefix=temporary_prefix(destination), suffix=destination.suffix, dir=destination.parent
    )
    os.close(handle)
    temporary_path = Path(temporary)
    try:
        yield temporary_path
        os.chmod(temporary_path, 0o666 & ~_umask())
        os.replace(temporary_path, destination)
    except OSError as error:
        named = _naming(error, temporary_path, destination)
        if named is error:
            raise
        raise named from error
    finally:
        if temporary_path.exists():
            temporary_path.unlink()


#: Growth step of an HDF5 file built in memory (:func:`atomic_hdf5`).
_HDF5_BLOCK_BYTES = 1 << 20


@contextlib.contextmanager
def atomic_hdf5(path: str | os.PathLike, *, update: bool = False):
    """Yield an ``h5py.File`` built in memory; when the block succeeds its image is written to
    ``path`` through :func:`atomic_output_path` (a temporary file, then a rename).

    ``update``: start from the file at ``path`` (read whole into memory; a new file when there is
    none) instead of an empty one, to append to it.

    Why HDF5 never writes to the disk itself: a write that fails inside HDF5 (disk full, quota)
    cannot be recovered from. HDF5 writes a dataset's chunks when the dataset is closed -- by
    h5py, when its Python object is garbage-collected -- and when that write fails,
    ``H5D_close`` frees the dataset anyway and returns an error, so ``H5I_dec_ref`` keeps its id:
    HDF5's id table then points at freed memory (h5py can only print the error, "Exception ignored
    in ObjectID.__dealloc__", once per dataset), and closing the file walks that table
    (``H5F__dest`` -> ``H5D_flush_all``) and crashes the process with a segmentation fault. Built
    in memory (the ``core`` driver without a backing store), no HDF5 write can fail; the image is
    written by Python, whose failure is an ordinary OSError naming ``path``, with the temporary
    file removed and any earlier file at ``path`` untouched.
    """
    import h5py

    destination = Path(path)
    with atomic_output_path(destination) as temporary:
        source = destination if update and destination.exists() else temporary
        handle = h5py.File(
            source,
            "r+" if source == destination else "w",
            driver="core",
            backing_store=False,
            block_size=_HDF5_BLOCK_BYTES,
        )
        try:
            yield handle
            handle.flush()
            image = handle.id.get_file_image()
        finally:
            handle.close()
        with open(temporary, "wb") as out:
            out.write(image)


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
