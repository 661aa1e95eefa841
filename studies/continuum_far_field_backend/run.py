"""The study ``studies/continuum_far_field_backend/plan.md``: does the continuum_far_field backend
move a periodic suite row (paired tables).

``python -m studies.continuum_far_field_backend.run EXACT.json CONTINUUM_FAR_FIELD.json``, from the
checkout's root; the reading is :func:`studies.shared.backend_comparison.main`'s, shared with the
studies that read the same way.
"""

from __future__ import annotations

from studies.shared.backend_comparison import main as _main


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return _main(argv, study="studies/continuum_far_field_backend/plan.md")


if __name__ == "__main__":
    raise SystemExit(main())
