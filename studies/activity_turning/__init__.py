"""The study ``studies/activity_turning/plan.md``."""
