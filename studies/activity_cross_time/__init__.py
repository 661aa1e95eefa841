"""The study ``studies/activity_cross_time/plan.md``."""
