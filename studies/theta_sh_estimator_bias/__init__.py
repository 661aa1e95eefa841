"""The study ``studies/theta_sh_estimator_bias/plan.md``."""
