"""The study ``studies/band_angle_estimator_bias/plan.md``."""
