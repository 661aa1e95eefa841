"""The study ``studies/biaxial_backend_n48/plan.md``: does the near_field backend move the biaxial
theta_sh rows at N = 48 (paired tables).

``python -m studies.biaxial_backend_n48.run EXACT.json NEAR_FIELD.json``, from the checkout's root;
the reading is :func:`studies.shared.backend_comparison.main`'s, shared with the studies that read
the same way.
"""

from __future__ import annotations

from studies.shared.backend_comparison import main as _main


def main(argv=None) -> int:
    """The study's command line (module docstring)."""
    return _main(argv, study="studies/biaxial_backend_n48/plan.md", rows="biaxial")


if __name__ == "__main__":
    raise SystemExit(main())
