"""The study ``studies/activity_turning/plan.md``: each run's early activity angle against its late
one (the turning test), paired.

``python -m studies.activity_turning.run LEDGER --early EPS [--phi DEG] [--pressures P,...]
[--backend B] [--json OUT]``, from the checkout's root; the reading is
:func:`studies.shared.activity_pairs.main`'s, shared with the studies that read the same way.
"""

from __future__ import annotations

from studies.shared.activity_pairs import main as _main


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return _main(argv, require_early=True)


if __name__ == "__main__":
    raise SystemExit(main())
