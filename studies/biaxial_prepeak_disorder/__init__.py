"""The study ``studies/biaxial_prepeak_disorder/plan.md``."""
