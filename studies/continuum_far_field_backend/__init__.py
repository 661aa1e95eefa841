"""The study ``studies/continuum_far_field_backend/plan.md``."""
