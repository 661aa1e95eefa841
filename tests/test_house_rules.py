"""The house rule of docs/contributing.md: the project dates its facts by dates, commits and files,
never by how the work was organised (no counters of working periods, no issue numbers).

Scans every file git tracks (``git ls-files``) except JSON data (``*.json``: committed results,
never edited), HDF5 files (``*.h5``) and binary files, and lists each offending line as
``path:line``. Skipped, with the reason, where git or the checkout is not available (an installed
package, an unpacked source archive).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: What the rule forbids: a working-period counter, and an issue number.
PATTERNS = (
    re.compile(r"\bsessions?\b", re.IGNORECASE),
    re.compile(r"\bissues? \d+", re.IGNORECASE),
    # the same counters inside identifiers (a test named after a working period and its number);
    # the brackets keep the pattern from matching its own line
    re.compile(r"(?:se[s]sions?|is[s]ues?)_\d", re.IGNORECASE),
)

#: Suffixes of files that are not scanned: committed data, never edited by hand.
SKIPPED_SUFFIXES = (".json", ".h5")

#: Lines allowed to keep a match: (path, text the line contains, why). The texts are joined from
#: two pieces so that this file does not match itself.
ALLOWED = (
    (
        "examples/calibration.toml",
        "(issue" + " 12, part 2)",
        "the shipped calibration table (validation/calibration/calibration_quick.json, committed "
        "data) records this file's SHA-256 as spec_sha256; rewording its first comment breaks "
        "that link until `mcepm calibrate` remakes the table",
    ),
)


def _tracked_files() -> list[str]:
    if shutil.which("git") is None:
        pytest.skip("git is not installed: the tracked files cannot be listed")
    try:
        listing = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "-z"],
            capture_output=True,
            check=True,
            timeout=60,
        )
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as error:
        pytest.skip(f"not a git checkout (git ls-files failed: {error})")
    return [name for name in listing.stdout.decode("utf-8").split("\0") if name]


def _text(path: Path) -> str | None:
    """The file's text, or None for a binary file (a NUL byte, or not UTF-8)."""
    data = path.read_bytes()
    if b"\0" in data:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def _allowed(name: str, line: str) -> bool:
    return any(name == path and text in line for path, text, _ in ALLOWED)


def offending_lines() -> list[str]:
    """``path:line: text`` of every tracked text line that names a working period or an issue."""
    found = []
    for name in _tracked_files():
        path = ROOT / name
        if name.split("/")[0] == ".git" or name.endswith(SKIPPED_SUFFIXES) or not path.is_file():
            continue
        text = _text(path)
        if text is None:
            continue
        for number, line in enumerate(text.splitlines(), start=1):
            if any(p.search(line) for p in PATTERNS) and not _allowed(name, line):
                found.append(f"{name}:{number}: {line.strip()[:120]}")
    return found


def test_no_working_period_counters_or_issue_numbers():
    found = offending_lines()
    assert not found, (
        f"{len(found)} line(s) date a fact by a working period or an issue number; give a date "
        "(YYYY-MM-DD), a commit or a file instead (docs/contributing.md):\n" + "\n".join(found)
    )


def test_every_allowed_line_still_exists():
    """An allow-list entry whose line has been reworded is removed with it."""
    tracked = set(_tracked_files())
    for path, text, reason in ALLOWED:
        assert reason
        assert path in tracked, path
        assert text in (ROOT / path).read_text(encoding="utf-8"), (path, text)
