"""The study ``studies/biaxial_flow_rotation/plan.md``."""
