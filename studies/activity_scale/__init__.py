"""The study ``studies/activity_scale/plan.md``."""
