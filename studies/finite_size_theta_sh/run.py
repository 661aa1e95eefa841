"""The study ``studies/finite_size_theta_sh/plan.md``: the 1/n extrapolation of the periodic cell's
theta_sh over the sizes' suite tables.

``python -m studies.finite_size_theta_sh.run TABLE.json ... [--theory DEG] [--row NAME] [--json
OUT]``, from the checkout's root; the reading is :func:`studies.shared.size_readings.main`'s, shared
with the studies that read the same way.
"""

from __future__ import annotations

from studies.shared.size_readings import main as _main


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return _main(argv, study="studies/finite_size_theta_sh/plan.md")


if __name__ == "__main__":
    raise SystemExit(main())
