"""Tier 2: invariants of the far fields (symmetries, rotation covariance, scaling, input errors)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

from mcepm.theory import eshelby_far_field, yield_perturbation

import strategies as st_theory


def _rotate_deviatoric(dsigma, dsigma_xy, angle):
    """Components of a deviatoric pair in a frame rotated by -angle (spin-2 rotation)."""
    c, s = np.cos(2 * angle), np.sin(2 * angle)
    return c * dsigma - s * dsigma_xy, s * dsigma + c * dsigma_xy


@settings(max_examples=60, deadline=None)
@given(
    radius=st_theory.radius,
    angle=st_theory.angle_rad,
    ratio=st_theory.bulk_over_shear,
    eps_vol=st_theory.amplitude,
)
def test_mirror_and_inversion_symmetry(radius, angle, ratio, eps_vol):
    x, y = radius * np.cos(angle), radius * np.sin(angle)
    fields = np.array(eshelby_far_field(x, y, mu=1.0, K=ratio, eps_v=eps_vol))
    mirrored = np.array(eshelby_far_field(x, -y, mu=1.0, K=ratio, eps_v=eps_vol))  # theta -> -theta
    inverted = np.array(
        eshelby_far_field(-x, -y, mu=1.0, K=ratio, eps_v=eps_vol)
    )  # theta -> theta+pi
    scale = 1.0 / radius**2
    np.testing.assert_allclose(inverted, fields, atol=1e-12 * scale)
    np.testing.assert_allclose(mirrored[:2], fields[:2], atol=1e-12 * scale)  # p, sigma even
    np.testing.assert_allclose(mirrored[2], -fields[2], atol=1e-12 * scale)  # sigma_xy odd


@settings(max_examples=60, deadline=None)
@given(
    radius=st_theory.radius,
    angle=st_theory.angle_rad,
    psi=st_theory.angle_rad,
    ratio=st_theory.bulk_over_shear,
)
def test_rotated_transformation_equals_rotated_field(radius, angle, psi, ratio):
    x, y = radius * np.cos(angle), radius * np.sin(angle)
    dp, dsigma, dsigma_xy = eshelby_far_field(x, y, mu=1.0, K=ratio, psi=psi)
    # Axis-aligned field evaluated at the point rotated back by psi, then rotated forward.
    x0, y0 = radius * np.cos(angle - psi), radius * np.sin(angle - psi)
    dp0, dsigma0, dsigma_xy0 = eshelby_far_field(x0, y0, mu=1.0, K=ratio)
    expected_sigma, expected_sigma_xy = _rotate_deviatoric(dsigma0, dsigma_xy0, psi)
    scale = 1.0 / radius**2
    np.testing.assert_allclose(
        [dp, dsigma, dsigma_xy], [dp0, expected_sigma, expected_sigma_xy], atol=1e-12 * scale
    )


@settings(max_examples=40, deadline=None)
@given(
    radius=st_theory.radius,
    angle=st_theory.angle_rad,
    omega=st_theory.angle_rad,
    phi=st_theory.phi_deg,
)
def test_rotated_background_with_aligned_event_is_rotated_yield_field(radius, angle, omega, phi):
    x, y = radius * np.cos(angle), radius * np.sin(angle)
    rotated = yield_perturbation(x, y, mu=1.0, K=2.0, phi_deg=phi, psi=omega, omega=omega)
    x0, y0 = radius * np.cos(angle - omega), radius * np.sin(angle - omega)
    aligned = yield_perturbation(x0, y0, mu=1.0, K=2.0, phi_deg=phi)
    assert rotated == pytest.approx(aligned, abs=1e-12 / radius**2)


def test_exact_prefactor_and_inverse_square_decay():
    mu, bulk = 1.0, 2.0
    amplitude = 2 * mu / (1 + mu / bulk)
    dp, dsigma, dsigma_xy = eshelby_far_field(3.0, 0.0, mu=mu, K=bulk, area=0.5)
    assert dp == pytest.approx(amplitude * 0.5 / (np.pi * 9.0), rel=1e-14)
    assert dsigma == pytest.approx(-amplitude * 0.5 / (np.pi * 9.0), rel=1e-14)
    far = eshelby_far_field(6.0, 0.0, mu=mu, K=bulk, area=0.5)[0]
    assert far == pytest.approx(dp / 4.0, rel=1e-14)


def test_dilation_has_no_far_field_pressure():
    dp, dsigma, _ = eshelby_far_field(1.0, 2.0, mu=1.0, K=2.0, eps_star=0.0, eps_v=0.3)
    assert dp == 0.0
    assert dsigma != 0.0


@pytest.mark.parametrize(
    "keyword, value",
    [("mu", 0.0), ("K", -1.0), ("area", 0.0), ("eps_star", float("nan")), ("psi", "north")],
)
def test_invalid_parameters_raise_naming_the_parameter(keyword, value):
    arguments = {"mu": 1.0, "K": 2.0, keyword: value}
    with pytest.raises(ValueError, match=keyword):
        eshelby_far_field(1.0, 1.0, **arguments)


def test_origin_is_rejected():
    with pytest.raises(ValueError, match="r > 0"):
        eshelby_far_field(np.array([0.0, 1.0]), np.array([0.0, 1.0]), mu=1.0, K=2.0)
