"""Tier 2: theta_sh of a slip line of transformations misaligned by psi (theory/misaligned_band.py):
the numeric twin against the sympy profile, the psi = 0 limit (eq:thetaSHDilt) and its
properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.theory import theta_sh
from mcepm.theory.misaligned_band import (
    misaligned_line_profile,
    misaligned_profile_closed_form,
    misaligned_profile_value,
    theta_sh_misaligned,
)
from mcepm.theory.symbols import K, alpha, dilatancy, mu, phi, psi

import strategies as st_theory

_PROFILE = sp.lambdify(
    (alpha, psi, phi, dilatancy), misaligned_line_profile().subs({K: 2, mu: 1}), "numpy"
)


@settings(max_examples=60, deadline=None)
@given(phi_deg=st_theory.phi_deg, d=st.floats(-0.3, 0.3))
def test_psi_zero_is_eq_thetaSHDilt(phi_deg, d):
    assert theta_sh_misaligned(phi_deg, 0.0, d) == pytest.approx(theta_sh(phi_deg, d), abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(phi_deg=st.floats(0.0, 90.0), psi_deg=st.floats(-20.0, 20.0), d=st.floats(-0.2, 0.2))
def test_twin_maximises_the_derived_profile(phi_deg, psi_deg, d):
    angle = theta_sh_misaligned(phi_deg, psi_deg, d)
    # a local maximum of the sympy profile: zero slope, and nothing higher within +-5 deg
    grid = math.radians(angle) + np.radians(np.linspace(-5.0, 5.0, 100001))
    values = _PROFILE(grid, math.radians(psi_deg), math.radians(phi_deg), d)
    assert angle == pytest.approx(math.degrees(grid[np.argmax(values)]), abs=1e-3)


@settings(max_examples=40, deadline=None)
@given(phi_deg=st.floats(5.0, 85.0), psi_deg=st.floats(0.5, 20.0))
def test_an_aligned_background_lets_the_band_follow_psi_only_part_way(phi_deg, psi_deg):
    shift = theta_sh_misaligned(phi_deg, psi_deg) - theta_sh(phi_deg)
    assert 0.0 < shift < psi_deg


def test_phi_65_values():
    # psi measured in the n = 80 bands (validation/RESULTS.md): 6.45 deg -> 62.50 deg
    assert theta_sh_misaligned(65.0, 6.45) == pytest.approx(62.502, abs=1e-3)
    assert theta_sh_misaligned(65.0, -6.45) == pytest.approx(54.391, abs=1e-3)


@pytest.mark.parametrize(
    "arguments, fragment",
    [
        ((65.0, 50.0), "psi_deg must lie in"),
        ((65.0, float("nan")), "psi_deg"),
        ((95.0, 0.0), "phi_deg"),
        ((65.0, 0.0, 1.5), "sin\\(phi\\) \\+ dilatancy"),
    ],
)
def test_bad_input_names_the_parameter(arguments, fragment):
    with pytest.raises(ValueError, match=fragment):
        theta_sh_misaligned(*arguments)


@settings(max_examples=30, deadline=None)
@given(psi_deg=st.floats(-20.0, 20.0))
def test_without_friction_the_band_turns_by_half_psi(psi_deg):
    # phi = 0, d = 0: the profile is -cos(4 alpha - 2 psi)/2, maximal at 4 alpha - 2 psi = pi
    assert theta_sh_misaligned(0.0, psi_deg) == pytest.approx(45.0 + psi_deg / 2, abs=1e-9)


def test_the_continued_branch_is_local_and_the_mirror_branch_wins_for_positive_psi():
    # documented in the module docstring ("Which maximum"): phi = 65, psi = 6.45
    local = theta_sh_misaligned(65.0, 6.45)
    mirror = 180.0 - theta_sh_misaligned(65.0, -6.45)
    assert local == pytest.approx(62.502, abs=1e-3) and mirror == pytest.approx(125.609, abs=1e-3)
    value_local = misaligned_profile_value(65.0, 6.45, local)
    value_mirror = misaligned_profile_value(65.0, 6.45, mirror)
    value_aligned = misaligned_profile_value(65.0, 0.0, theta_sh(65.0))
    assert value_local == pytest.approx(0.6126, abs=1e-4)
    assert value_mirror == pytest.approx(0.7943, abs=1e-4)
    assert value_local < value_aligned < value_mirror
    grid = np.linspace(0.0, 180.0, 180001)
    values = [misaligned_profile_value(65.0, 6.45, a) for a in grid[::100]]
    assert grid[::100][int(np.argmax(values))] == pytest.approx(mirror, abs=0.1)


@settings(max_examples=30, deadline=None)
@given(
    phi_deg=st.floats(0.0, 90.0),
    psi_deg=st.floats(-20.0, 20.0),
    alpha_deg=st.floats(0, 180),
    d=st.floats(-0.2, 0.2),
)
def test_value_twin_equals_the_sympy_closed_form(phi_deg, psi_deg, alpha_deg, d):
    expected = float(
        misaligned_profile_closed_form().subs(
            {
                alpha: math.radians(alpha_deg),
                psi: math.radians(psi_deg),
                phi: math.radians(phi_deg),
                dilatancy: d,
            }
        )
    )
    assert misaligned_profile_value(phi_deg, psi_deg, alpha_deg, d) == pytest.approx(
        expected, abs=1e-12
    )
