"""Shared hypothesis strategies for the theory tests (one place, reused by every module)."""
from __future__ import annotations

from hypothesis import strategies as st

#: Local friction angle in degrees, open interval (0, 90).
phi_deg = st.floats(min_value=0.01, max_value=89.99, allow_nan=False)

#: Small dilatancy ratio eps_v*/(2 eps*) (the theory's linear regime; keeps arccos defined).
small_dilatancy = st.floats(min_value=0.0, max_value=0.5, allow_nan=False)

#: Shear modulus and K/mu > 0 over three decades.
shear_modulus = st.floats(min_value=0.1, max_value=10.0, allow_nan=False)
bulk_over_shear = st.floats(min_value=0.05, max_value=50.0, allow_nan=False)

#: Angles in radians (transformation axis psi, background axis omega, polar angle theta).
angle_rad = st.floats(min_value=-3.2, max_value=3.2, allow_nan=False)

#: Distances from the source, r > 0, and signed transformation amplitudes.
radius = st.floats(min_value=0.05, max_value=50.0, allow_nan=False)
amplitude = st.floats(min_value=-2.0, max_value=2.0, allow_nan=False)
area = st.floats(min_value=1e-3, max_value=10.0, allow_nan=False)
