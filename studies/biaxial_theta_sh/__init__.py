"""The study ``studies/biaxial_theta_sh/plan.md``."""
