"""The periodic continuum Eshelby kernel (mcepm.sim.periodic_kernel), the far field of the named
approximate backend: exact forms, convergence of its tabulated correction, its conventions against
mcepm.theory, and its agreement with the finite-element response columns it is to replace."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from scipy import integrate, special

import mcepm
from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.model import build_model
from mcepm.sim.periodic_kernel import (
    MODES,
    ORDERS,
    fourier_stress,
    harmonic_coefficients,
    periodic_eshelby_kernel,
    smoothed_radial,
)
from mcepm.validation.observables.far_field import periodic_far_field

from strategies import bulk_over_shear, shear_modulus

MODULI = ElasticModuli()


@pytest.fixture(scope="module")
def kernel():
    return periodic_eshelby_kernel(MODULI, 1.0, 1.0)


# --- exact forms ---------------------------------------------------------------------------------


@settings(max_examples=25, deadline=None)
@given(mu=shear_modulus, ratio=bulk_over_shear)
def test_conventions_hold_for_any_moduli(mu, ratio):
    """The plane field equals mcepm.theory.eshelby_far_field (exact prefactors, pressure positive in
    compression) and the q-space stress equals the appendix's printed fields: rounding only."""
    moduli = ElasticModuli(mu=mu, K=mu * ratio)
    checks = periodic_eshelby_kernel(moduli, 1.0, 1.3, points=32).check_conventions(0.07)
    assert checks["plane_far_field"] < 1e-11, checks
    assert checks["appendix_q_space"] < 1e-11, checks


def test_fourier_stress_is_five_harmonics_and_mean_field_at_zero():
    """sigma_hat(theta_q) has only the orders 0, +-2, +-4 (the coefficients rebuild it at arbitrary
    angles) and q = 0 carries -C : mode, the cell mean of an imposed-strain cell."""
    coefficients = harmonic_coefficients(MODULI)
    angles = np.random.default_rng(3).uniform(0, 2 * np.pi, 40)
    rebuilt = np.einsum("mcn,kn->mck", coefficients, np.exp(1j * np.outer(angles, ORDERS))).real
    assert np.allclose(rebuilt, fourier_stress(MODULI, np.cos(angles), np.sin(angles)), atol=1e-13)
    assert np.allclose(fourier_stress(MODULI, 0.0, 0.0), -MODULI.hooke(MODES.T).T, atol=0)


@pytest.mark.parametrize("order", [0, 2, 4])
@pytest.mark.parametrize("radius", [0.3, 1.0, 2.5, 6.0])
def test_smoothed_radial_closed_form_equals_quadrature(order, radius):
    """The hypergeometric closed form of int J_n(q r) exp(-s^2 q^2/2) q dq (s = 1) equals a direct
    quadrature, and for n >= 2 it tends to n / r^2 with the relative correction -6 (s/r)^2 of the
    fourth order (order 2 is harmonic: exponentially small)."""
    direct = integrate.quad(
        lambda q: special.jv(order, q * radius) * math.exp(-0.5 * q * q) * q, 0, 40, limit=400
    )[0]
    assert smoothed_radial(order, radius, 1.0) == pytest.approx(direct, rel=1e-8, abs=1e-12)
    if order and radius >= 6.0:
        expected = order / radius**2 * (1 - (6 / radius**2 if order == 4 else 0.0))
        assert smoothed_radial(order, radius, 1.0) == pytest.approx(expected, rel=2e-3)


# --- the periodic field --------------------------------------------------------------------------


def test_kernel_is_periodic_and_even(kernel):
    rng = np.random.default_rng(4)
    x, y = rng.uniform(0.05, 0.95, (2, 50))
    base = kernel.stress(x, y)
    assert np.allclose(kernel.stress(x + 2.0, y - 1.0), base, rtol=1e-12, atol=1e-9)
    assert np.allclose(kernel.stress(-x, -y), base, rtol=1e-9, atol=1e-9)


def test_image_correction_converges_at_second_order(kernel):
    """B is smooth on the cell's scale: doubling the correction grid cuts the interpolation
    difference ~4x (bilinear), and at 128 points it is < 1e-3 of the field at r = L/16."""
    rng = np.random.default_rng(5)
    x, y = rng.uniform(0, 1, (2, 400))
    values = {
        points: periodic_eshelby_kernel(MODULI, 1.0, 1.0, points=points).image_correction(x, y)
        for points in (32, 64, 128, 512)
    }
    errors = [np.abs(values[p] - values[512]).max() for p in (32, 64, 128)]
    assert errors[0] / errors[1] > 3.0 and errors[1] / errors[2] > 3.0, errors
    field_at_l16 = 2 / (1 + MODULI.mu / MODULI.K) / (math.pi * (1 / 16) ** 2)
    assert errors[2] < 1e-3 * field_at_l16, errors


def test_kernel_is_the_image_sum_up_to_its_conditionally_convergent_constant():
    """The truncated image sum of the exact plane field (validation.observables.far_field,
    |i|, |j| <= M cells) differs from the periodic kernel by a constant (the cell mean and the
    lattice sum's conditionally convergent part) plus a remainder ~ (r / M L)^2 that shrinks as
    more images are summed: at r in [L/20, 0.3 L] it falls > 4x from M = 4 to 16 and ends below 1e-5
    of the field (a 512-point table, so that its interpolation is not the floor)."""
    fine = periodic_eshelby_kernel(MODULI, 1.0, 1.0, points=512)
    rng = np.random.default_rng(6)
    angle = rng.uniform(0, 2 * np.pi, 300)
    radius = rng.uniform(0.05, 0.3, 300)
    x, y = radius * np.cos(angle), radius * np.sin(angle)
    s_xx, s_yy, s_xy = fine.stress(x, y)[0]
    ours = np.array([-(s_xx + s_yy) / 2, (s_xx - s_yy) / 2, s_xy])
    spreads = []
    for images in (4, 16):
        summed = periodic_far_field(x, y, (1.0, 1.0), mu=MODULI.mu, K=MODULI.K, images=images)
        difference = ours - summed
        spreads.append(np.abs(difference - difference.mean(axis=1, keepdims=True)).max())
    scale = np.abs(ours).max()
    assert spreads[1] < 0.25 * spreads[0] and spreads[1] < 1e-5 * scale, (spreads, scale)


def test_invalid_inputs_name_the_parameter():
    for kwargs, name in (
        (dict(lx=0.0, ly=1.0), "lx"),
        (dict(lx=1.0, ly=float("nan")), "ly"),
        (dict(lx=1.0, ly=1.0, points=8), "points"),
        (dict(lx=1.0, ly=1.0, points=True), "points"),
    ):
        with pytest.raises(ValueError, match=name):
            periodic_eshelby_kernel(MODULI, **kwargs)


# --- against the finite-element columns ----------------------------------------------------------


def test_kernel_matches_fem_columns_far_from_the_source():
    """The response columns of a periodic n = 32 mesh (paper moduli) against the kernel at the same
    element centroids (source strength: its area). On rings around 8 sources: the ring-mean
    difference (the systematic part) is < 3 % of the ring's RMS field at 6-14 h, and the RMS
    difference (systematic plus the P1 mesh's element-to-element scatter) falls with distance and
    is < 25 % of the field at 8 h. Tolerances fixed before comparing: the single-inclusion check
    (tests/test_sim_elasticity.py) bounds the systematic part at 3 %; the scatter of P1 element
    stresses on an irregular mesh is O(h / r) of the field."""
    model = build_model(mcepm.preset("paper", n=32))
    mesh, response = model.mesh, model.response
    centroids = mesh.centroids()
    kernel_32 = periodic_eshelby_kernel(model.problem.moduli, mesh.lx, mesh.ly, volumetric=False)
    rng = np.random.default_rng(11)
    bias, rms = {}, {}
    for source in rng.choice(mesh.n_el, 8, replace=False).tolist():
        column = response.column(source).astype(float)  # (2, 3, n_el)
        offset = centroids - centroids[source]
        offset -= np.round(offset / mesh.box) * mesh.box
        radius_h = np.hypot(offset[:, 0], offset[:, 1]) / mesh.h
        for r0 in (6, 8, 10, 12):
            ring = (radius_h >= r0) & (radius_h < r0 + 2)
            field = column[:, :, ring]
            ours = kernel_32.response(centroids[ring], centroids[source], model.areas[source])
            scale = np.sqrt(np.mean(field**2))
            bias.setdefault(r0, []).append(np.abs((field - ours).mean(axis=2)).max() / scale)
            rms.setdefault(r0, []).append(np.sqrt(np.mean((field - ours) ** 2)) / scale)
    mean_rms = {r0: float(np.mean(values)) for r0, values in rms.items()}
    assert max(max(values) for values in bias.values()) < 0.03, bias
    assert mean_rms[8] < 0.25 and mean_rms[12] < mean_rms[6], mean_rms
