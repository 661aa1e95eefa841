"""The study ``studies/fast_backend_faithfulness/plan.md``."""
