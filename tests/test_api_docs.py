"""The public API (``import mcepm``) is documented in numpydoc sections: every function has its
Parameters, Returns and Raises, every class its Attributes (read as written, by ``inspect``), and
every documented parameter is one of the signature's."""

from __future__ import annotations

import inspect
import re

import pytest

import mcepm

API = [n for n in mcepm.__all__ if callable(getattr(mcepm, n))]


def _sections(doc: str) -> dict[str, str]:
    """``title -> body`` of the numpydoc sections of ``doc`` (a title underlined by dashes)."""
    parts = re.split(r"^(\w[\w ]*)\n-{3,}\n", doc, flags=re.M)
    return {parts[k]: parts[k + 1] for k in range(1, len(parts) - 1, 2)}


def test_the_api_has_functions_and_classes():
    assert {"preset", "run", "load", "analyse", "validate", "Run", "Report"} <= set(API)


@pytest.mark.parametrize("name", API)
def test_each_public_name_has_its_numpydoc_sections(name):
    obj = getattr(mcepm, name)
    sections = _sections(inspect.getdoc(obj) or "")
    if inspect.isclass(obj):
        assert "Attributes" in sections, f"mcepm.{name} has no Attributes section"
        return
    missing = {"Parameters", "Returns", "Raises"} - set(sections)
    assert not missing, f"mcepm.{name} lacks {sorted(missing)}"
    documented = set()
    for line in sections["Parameters"].splitlines():
        if line and not line.startswith(" "):
            documented.update(p.strip().lstrip("*") for p in line.split(":")[0].split(","))
    signature = set(inspect.signature(obj).parameters)
    assert documented <= signature, f"mcepm.{name} documents {sorted(documented - signature)}"
