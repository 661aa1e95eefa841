"""Reading a user's input file (a run TOML, a sweep spec, the register, a calibration table) with
one set of messages: a file that does not exist, is a folder, cannot be read, is not UTF-8 text or
not TOML raises ValueError naming what the file is for and its path, never an OSError or a
``UnicodeDecodeError`` from inside the standard library. A file that does not exist raises
:class:`MissingFileError`, which is both: a FileNotFoundError to Python callers, and bad input
(exit status 2, as every ValueError) to the command line."""

from __future__ import annotations

import errno
import os
import tomllib
from importlib.resources.abc import Traversable
from pathlib import Path


class MissingFileError(FileNotFoundError, ValueError):
    """An input file that does not exist: ``message`` names its role and ``path``
    (``filename``); ``errno`` is ENOENT. A FileNotFoundError (``except OSError`` catches it) and,
    for the command line, a ValueError: bad input, one line, exit status 2."""

    def __init__(self, message: str, path: str | os.PathLike):
        super().__init__(errno.ENOENT, message, str(path))

    def __str__(self) -> str:
        return str(self.strerror)

    def __reduce__(self):  # pickled by Dask workers: rebuilt from the message and the path
        return type(self), (self.strerror, self.filename)


def _read_bytes(source, what: str) -> bytes:
    """The bytes of ``source``; ValueError when it does not exist (:class:`MissingFileError`), is
    a folder or cannot be read."""
    try:
        return source.read_bytes()
    except FileNotFoundError:
        raise MissingFileError(f"{what} {source} does not exist", source) from None
    except IsADirectoryError:
        raise ValueError(f"{what} {source} is a folder, not a file") from None
    except PermissionError:
        raise ValueError(f"{what} {source} cannot be read (permission denied)") from None
    except OSError as error:
        raise ValueError(f"{what} {source} cannot be read ({error.strerror or error})") from None


def read_text(path: str | os.PathLike | Traversable, *, what: str) -> str:
    """The UTF-8 text of ``path`` (a path, or a package resource); ``what`` names the file's role
    in the messages (e.g. ``"calibration table"``). ValueError when it does not exist, is a folder,
    cannot be read or is not UTF-8 text."""
    source = path if isinstance(path, Traversable) else Path(path)
    try:
        return _read_bytes(source, what).decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"{what} {source} is not UTF-8 text (a binary file?)") from None


def read_toml(path: str | os.PathLike | Traversable, *, what: str) -> dict:
    """The TOML document in ``path`` as a dict; the errors of :func:`read_text`, and ValueError
    ``"<what> <path>: not valid TOML (...)"`` for text that is not TOML or not UTF-8."""
    source = path if isinstance(path, Traversable) else Path(path)
    try:
        return tomllib.loads(_read_bytes(source, what).decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError(f"{what} {source}: not valid TOML (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{what} {source}: not valid TOML ({error})") from None


__all__ = ["MissingFileError", "read_text", "read_toml"]
