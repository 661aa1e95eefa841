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

#: A small trigonometric polynomial in two angles: terms ``(coefficient, k1, k2, kind)`` meaning
#: ``coefficient * f(k1 x) * g(k2 y)`` with ``f, g`` cos or sin by ``kind`` (0-3); coefficients are
#: small integers (exact arithmetic), harmonics up to 4 in the first angle and 2 in the second.
trig_polynomial_terms = st.lists(
    st.tuples(
        st.integers(-3, 3).filter(bool), st.integers(-4, 4), st.integers(-2, 2), st.integers(0, 3)
    ),
    min_size=1,
    max_size=4,
)
