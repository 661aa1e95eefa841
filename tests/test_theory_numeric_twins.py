"""Tier 1b: the fast numpy twins equal the lambdified symbolic derivations (property-based)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp
from hypothesis import given, settings

from mcepm.theory import eshelby_far_field, yield_perturbation
from mcepm.theory.far_field import dilation_far_field, shear_far_field
from mcepm.theory.symbols import K, area, dilatancy, eps_star, eps_v, mu, omega, phi, psi, r, theta
from mcepm.theory.yield_function import far_field_yield_perturbation

import strategies as st_theory


@lru_cache(maxsize=None)
def lambdified_far_field():
    fields = [s + v for s, v in zip(shear_far_field(psi), dilation_far_field(), strict=True)]
    return sp.lambdify((r, theta, mu, K, eps_star, eps_v, area, psi), fields, "numpy")


@lru_cache(maxsize=None)
def lambdified_yield_perturbation():
    expression = far_field_yield_perturbation(omega, psi)
    return sp.lambdify(
        (r, theta, mu, K, eps_star, dilatancy, area, psi, omega, phi), expression, "numpy"
    )


@settings(max_examples=60, deadline=None)
@given(
    radius=st_theory.radius,
    angle=st_theory.angle_rad,
    mu_value=st_theory.shear_modulus,
    ratio=st_theory.bulk_over_shear,
    eps_s=st_theory.amplitude,
    eps_vol=st_theory.amplitude,
    area_value=st_theory.area,
    psi_value=st_theory.angle_rad,
)
def test_far_field_twin_equals_derivation(
    radius, angle, mu_value, ratio, eps_s, eps_vol, area_value, psi_value
):
    k_value = ratio * mu_value
    expected = lambdified_far_field()(
        radius, angle, mu_value, k_value, eps_s, eps_vol, area_value, psi_value
    )
    got = eshelby_far_field(
        radius * np.cos(angle),
        radius * np.sin(angle),
        mu=mu_value,
        K=k_value,
        eps_star=eps_s,
        eps_v=eps_vol,
        area=area_value,
        psi=psi_value,
    )
    scale = mu_value * area_value * (abs(eps_s) + abs(eps_vol) + 1e-300) / radius**2
    np.testing.assert_allclose(
        np.array(got), np.array(expected, dtype=float), rtol=0, atol=1e-12 * scale
    )


@settings(max_examples=60, deadline=None)
@given(
    radius=st_theory.radius,
    angle=st_theory.angle_rad,
    mu_value=st_theory.shear_modulus,
    ratio=st_theory.bulk_over_shear,
    ratio_d=st_theory.small_dilatancy,
    phi_value=st_theory.phi_deg,
    psi_value=st_theory.angle_rad,
    omega_value=st_theory.angle_rad,
)
def test_yield_perturbation_twin_equals_derivation(
    radius, angle, mu_value, ratio, ratio_d, phi_value, psi_value, omega_value
):
    k_value = ratio * mu_value
    expected = lambdified_yield_perturbation()(
        radius,
        angle,
        mu_value,
        k_value,
        1.0,
        ratio_d,
        1.0,
        psi_value,
        omega_value,
        np.radians(phi_value),
    )
    got = yield_perturbation(
        radius * np.cos(angle),
        radius * np.sin(angle),
        mu=mu_value,
        K=k_value,
        phi_deg=phi_value,
        eps_star=1.0,
        eps_v=2.0 * ratio_d,
        psi=psi_value,
        omega=omega_value,
    )
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * mu_value / radius**2)


def test_twins_broadcast_and_keep_shape():
    x = np.linspace(0.5, 2.0, 6).reshape(2, 3)
    dp, dsigma, dsigma_xy = eshelby_far_field(x, 1.0, mu=1.0, K=2.0)
    assert dp.shape == dsigma.shape == dsigma_xy.shape == (2, 3)
    assert yield_perturbation(x, 1.0, mu=1.0, K=2.0, phi_deg=30.0).shape == (2, 3)
