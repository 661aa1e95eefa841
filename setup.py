"""Build hook: a built (non-editable) copy of mcepm records the commit it was built from.

Everything else about the build is declared in ``pyproject.toml``. ``build_py`` writes
``mcepm/common/build_revision.txt`` with ``git rev-parse HEAD`` of this checkout (``+dirty`` when
tracked files differ from it, ``unknown`` outside a git checkout), so that result files made by an
installed copy run outside the checkout still name their code
(:func:`mcepm.common.provenance.git_revision`). Editable installs read git directly.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _revision() -> str:
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"],
            cwd=HERE,
            text=True,
            capture_output=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        if Path(top).resolve() != HERE:
            return "unknown"
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=HERE,
            text=True,
            capture_output=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=HERE,
            text=True,
            capture_output=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return commit + ("+dirty" if dirty.strip() else "")


class BuildPyWithRevision(build_py):
    """``build_py`` that also writes ``mcepm/common/build_revision.txt``."""

    def run(self):
        super().run()
        target = Path(self.build_lib) / "mcepm" / "common" / "build_revision.txt"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(_revision() + "\n")


setup(cmdclass={"build_py": BuildPyWithRevision})
