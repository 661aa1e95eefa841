"""The study ``studies/near_field_backend/plan.md``: does the near_field backend move a periodic
suite row (paired tables of the exact model and the backend).

``python -m studies.near_field_backend.run EXACT.json NEAR_FIELD.json``, from the checkout's root;
the reading is :func:`studies.shared.backend_comparison.main`'s, shared with the studies that read
the same way.
"""

from __future__ import annotations

from studies.shared.backend_comparison import main as _main


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return _main(argv, study="studies/near_field_backend/plan.md")


if __name__ == "__main__":
    raise SystemExit(main())
