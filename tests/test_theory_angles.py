"""Tier 2: properties of theta_max, theta_sh and theta_MC (numeric twins vs the derivation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.theory import theta_max, theta_mc, theta_sh, yield_perturbation
from mcepm.theory.angles import derive_theta_max, derive_theta_sh

import strategies as st_theory

PAPER_PHI = 65.0


def test_acceptance_values_at_phi_65():
    assert round(theta_max(PAPER_PHI), 2) == 51.55
    assert round(theta_sh(PAPER_PHI), 2) == 58.47


def test_theta_mc_of_paper_envelope():
    assert theta_mc(40.0) == pytest.approx(65.0, abs=1e-12)


def test_frictionless_volume_conserving_limit_is_45_degrees():
    assert theta_max(0.0) == pytest.approx(45.0, abs=1e-12)
    assert theta_sh(0.0) == pytest.approx(45.0, abs=1e-12)


def test_upper_bounds_at_phi_90():
    assert theta_max(90.0) == pytest.approx(math.degrees(0.5 * math.acos(-0.25)), abs=1e-12)
    assert theta_max(90.0) == pytest.approx(52.2388, abs=1e-4)
    assert theta_sh(90.0) == pytest.approx(60.0, abs=1e-12)


@settings(max_examples=80, deadline=None)
@given(phi=st_theory.phi_deg)
def test_ordering_45_le_theta_max_le_theta_sh_le_60(phi):
    assert 45.0 <= theta_max(phi) <= theta_sh(phi) <= 60.0


@settings(max_examples=80, deadline=None)
@given(
    phi=st_theory.phi_deg,
    dilatancy=st_theory.small_dilatancy,
    step=st.floats(min_value=1e-3, max_value=5.0),
)
def test_monotonic_in_phi_and_dilatancy(phi, dilatancy, step):
    higher_phi = min(phi + step, 90.0)
    assert theta_max(higher_phi, dilatancy) > theta_max(phi, dilatancy)
    assert theta_sh(higher_phi, dilatancy) > theta_sh(phi, dilatancy)
    more_dilatant = dilatancy + step / 10.0
    assert theta_max(phi, more_dilatant) > theta_max(phi, dilatancy)
    assert theta_sh(phi, more_dilatant) > theta_sh(phi, dilatancy)


@settings(max_examples=40, deadline=None)
@given(phi=st_theory.phi_deg, dilatancy=st_theory.small_dilatancy, ratio=st_theory.bulk_over_shear)
def test_yield_perturbation_peaks_at_theta_max_on_a_dense_scan(phi, dilatancy, ratio):
    angles = np.radians(np.linspace(0.0, 90.0, 90001))  # 0.001 deg resolution
    delta_f = yield_perturbation(
        np.cos(angles),
        np.sin(angles),
        mu=1.0,
        K=ratio,
        phi_deg=phi,
        eps_star=1.0,
        eps_v=2.0 * dilatancy,
    )
    peak = np.degrees(angles[np.argmax(delta_f)])
    assert peak == pytest.approx(theta_max(phi, dilatancy), abs=2e-3)


@settings(max_examples=40, deadline=None)
@given(phi=st_theory.phi_deg, dilatancy=st_theory.small_dilatancy)
def test_twins_equal_symbolic_roots(phi, dilatancy):
    s_value = math.sin(math.radians(phi)) + dilatancy
    s_symbol = sp.Symbol("s", real=True)
    for derive, twin in ((derive_theta_max, theta_max), (derive_theta_sh, theta_sh)):
        derived = float(derive()["angle"].subs(s_symbol, s_value))
        assert math.degrees(derived) == pytest.approx(twin(phi, dilatancy), abs=1e-10)


def test_small_phi_series():
    phi = 0.5  # degrees
    assert theta_max(phi) == pytest.approx(45.0 + phi / 8.0, abs=1e-4)
    assert theta_sh(phi) == pytest.approx(45.0 + phi / 4.0, abs=1e-4)


@pytest.mark.parametrize(
    "function, dilatancy", [(theta_max, 3.5), (theta_sh, 1.5), (theta_sh, -3.0)]
)
def test_arccos_out_of_range_raises_naming_inputs(function, dilatancy):
    with pytest.raises(ValueError, match=r"dilatancy.*\[-\d, \d\]"):
        function(60.0, dilatancy)


@pytest.mark.parametrize("bad_phi", [-1.0, 90.5, float("nan"), float("inf"), "sixty"])
def test_invalid_phi_raises(bad_phi):
    with pytest.raises(ValueError, match="phi_deg"):
        theta_max(bad_phi)
    with pytest.raises(ValueError, match="phi_deg"):
        theta_sh(bad_phi)


@pytest.mark.parametrize("bad_phi_r", [-5.0, 90.0, float("nan")])
def test_invalid_phi_r_raises(bad_phi_r):
    with pytest.raises(ValueError, match="phi_r_deg"):
        theta_mc(bad_phi_r)
