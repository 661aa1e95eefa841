"""Build hook: a built (non-editable) copy of mcepm records the commit it was built from.

Everything else about the build is declared in ``pyproject.toml``. ``build_py`` writes
``mcepm/common/build_revision.txt`` with ``git rev-parse HEAD`` of this checkout (``+dirty`` when
tracked files differ from it, ``unknown`` outside a git checkout), so that result files made by an
installed copy run outside the checkout still name their code
(:func:`mcepm.common.provenance.git_revision`). Editable installs read git directly.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent


def _revision() -> str:
    """The checkout's commit by :func:`mcepm.common.provenance._checkout_revision` (loaded from
    its file: the package is not importable while it is being built; the module is stdlib-only)."""
    spec = importlib.util.spec_from_file_location(
        "_mcepm_provenance", HERE / "common" / "provenance.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module._checkout_revision(HERE) or "unknown"


class BuildPyWithRevision(build_py):
    """``build_py`` that also writes ``mcepm/common/build_revision.txt``."""

    def run(self):
        super().run()
        target = Path(self.build_lib) / "mcepm" / "common" / "build_revision.txt"
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(_revision() + "\n")


setup(cmdclass={"build_py": BuildPyWithRevision})
