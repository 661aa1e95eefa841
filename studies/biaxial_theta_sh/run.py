"""The study ``studies/biaxial_theta_sh/plan.md``: the biaxial sample's theta_sh at its sizes: the
largest size's reading and the size differences.

``python -m studies.biaxial_theta_sh.run TABLE.json ... [--theory DEG] [--row NAME] [--json OUT]``,
from the checkout's root; the reading is :func:`studies.shared.size_readings.main`'s, shared with
the studies that read the same way.
"""

from __future__ import annotations

from studies.shared.size_readings import main as _main


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return _main(argv, study="studies/biaxial_theta_sh/plan.md", biaxial=True)


if __name__ == "__main__":
    raise SystemExit(main())
