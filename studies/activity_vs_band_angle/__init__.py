"""The study ``studies/activity_vs_band_angle/plan.md``."""
