"""The study ``studies/near_field_backend/plan.md``."""
