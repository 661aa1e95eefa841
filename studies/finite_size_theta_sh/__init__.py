"""The study ``studies/finite_size_theta_sh/plan.md``."""
