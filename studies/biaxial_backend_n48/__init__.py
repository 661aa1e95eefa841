"""The study ``studies/biaxial_backend_n48/plan.md``."""
