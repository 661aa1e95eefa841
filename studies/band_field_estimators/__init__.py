"""The study ``studies/band_field_estimators/plan.md``."""
