"""Eshelby fields of point transformations in Fourier space (appendix, eq:effectiveReal ->
eq:displacement -> the q-space stress perturbations).

A transformation (eigenstrain) ``eps_tz_ab = eps0_ab * area * delta(r)`` acts on the surrounding
elastic medium as the effective body force ``f_b = -d_a (C:eps_tz)_ab`` (eq:effectiveReal; for the
traceless shear ``C:eps = 2 mu eps``, for a dilation ``C:eps = K eps_v delta``). In q-space
(eq:effectiveFourier) ``f_hat = -i q_a (C:eps0)_ab area``; the displacement is ``u_hat = O f_hat``
(eq:displacement) with the Oseen tensor derived in :mod:`mcepm.theory.oseen`, and the stress
perturbation is ``C:eps(u)`` (eq:strain, eq:elasticity). Following the paper, the returned stresses
are those of the displacement field alone, ``C:eps(u)``; the total stress ``C:(eps(u) - eps_tz)``
differs by the q-independent term ``-C:eps0 area`` (a delta function at the origin), which does not
contribute to the far field.

All returned expressions are functions of the wave-vector angle ``theta_q`` only (degree-0
homogeneous in ``q``).
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from mcepm.theory.memo import derived_once
from mcepm.theory.oseen import hooke_q, oseen_tensor, strain_q
from mcepm.theory.symbols import K, area, eps_star, eps_v, lam, mu, psi, q, q_x, q_y, theta_q
from mcepm.theory.trig_algebra import angle_symbols, fourier_form, trig_equal


def shear_eigenstrain(angle=psi) -> sp.Matrix:
    """Pure-shear eigenstrain per unit ``area``: ``eps_star * R(angle) (e_x e_x - e_y e_y) R^T``
    (2x2).

    ``angle = 0`` is the paper's axis-aligned transformation
    ``eps_star (delta_xa delta_xb - delta_ya delta_yb)``; a rotation by ``angle`` gives
    ``eps_star [[cos 2angle, sin 2angle], [sin 2angle, -cos 2angle]]``.
    """
    rotation = sp.Matrix([[sp.cos(angle), -sp.sin(angle)], [sp.sin(angle), sp.cos(angle)]])
    return (eps_star * rotation * sp.diag(1, -1) * rotation.T).applyfunc(
        lambda e: fourier_form(e, angle_symbols(e))
    )


def dilation_eigenstrain() -> sp.Matrix:
    """Dilational eigenstrain per unit ``area``: ``(eps_v / 2) delta_ab`` (trace ``eps_v``)
    (2x2)."""
    return eps_v / 2 * sp.eye(2)


def effective_force_q(eigenstrain: sp.Matrix) -> sp.Matrix:
    """eq:effectiveFourier: ``f_hat_b = -i q_a (C:eps0)_ab area`` in polar ``q`` (2x1)."""
    q_vec = q * sp.Matrix([sp.cos(theta_q), sp.sin(theta_q)])
    stress_of_eigenstrain = hooke_q(eigenstrain).subs(lam, K - mu)
    return -sp.I * (q_vec.T * stress_of_eigenstrain).T * area


def displacement_q(eigenstrain: sp.Matrix) -> sp.Matrix:
    """eq:displacement: ``u_hat = O f_hat`` (2x1), with ``O`` from :func:`oseen.oseen_tensor`."""
    return (oseen_tensor() * effective_force_q(eigenstrain)).applyfunc(sp.cancel)


def stress_invariants(stress: sp.Matrix) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """``(p, sigma, sigma_xy) = (-(s_xx + s_yy)/2, (s_xx - s_yy)/2, s_xy)`` of a 2x2 stress."""
    return (-(stress[0, 0] + stress[1, 1]) / 2, (stress[0, 0] - stress[1, 1]) / 2, stress[0, 1])


def stress_fields_q(eigenstrain: sp.Matrix) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """q-space stress perturbation ``(dp_hat, dsigma_hat, dsigma_xy_hat)`` of ``C:eps(u_hat)``.

    Functions of ``theta_q`` only (and of the eigenstrain's angles), in the canonical real Fourier
    form of :func:`mcepm.theory.trig_algebra.fourier_form`; the strain ``eps(u)`` is eq:strain
    with ``q_a = q qhat_a``.
    """
    u_hat = displacement_q(eigenstrain)
    cartesian = {q_x: q * sp.cos(theta_q), q_y: q * sp.sin(theta_q)}
    strain = strain_q(u_hat).subs(cartesian)
    stress = hooke_q(strain).subs(lam, K - mu)
    return tuple(fourier_form(c, angle_symbols(c)) for c in stress_invariants(stress))


@lru_cache(maxsize=None)
def shear_fields_q(angle=psi) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """q-space ``(dp, dsigma, dsigma_xy)`` of a pure shear of strength ``eps_star area``, axis
    ``angle``."""
    return stress_fields_q(shear_eigenstrain(angle))


@lru_cache(maxsize=None)
def dilation_fields_q() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """q-space ``(dp, dsigma, dsigma_xy)`` of a dilation ``(eps_v/2) delta area``."""
    return stress_fields_q(dilation_eigenstrain())


def appendix_shear_fields_q() -> tuple[sp.Expr, sp.Expr]:
    """The appendix's printed q-space shear fields (``psi = 0``) ``(p_bar, sigma_bar)``.

    ``p_bar = -A area cos 2theta_q``,
    ``sigma_bar = 2 mu eps_star area - A area (1 + cos 4theta_q)/2``,
    ``A = 2 mu eps_star / (1 + mu/K)``.
    """
    amplitude = 2 * mu * eps_star / (1 + mu / K)
    return (
        -amplitude * area * sp.cos(2 * theta_q),
        2 * mu * eps_star * area - amplitude * area * (1 + sp.cos(4 * theta_q)) / 2,
    )


def appendix_dilation_fields_q() -> tuple[sp.Expr, sp.Expr]:
    """The appendix's printed q-space dilation fields ``(p_bar, sigma_bar)``.

    ``p_bar = -K eps_v area / (1 + mu/K)``, ``sigma_bar = mu eps_v area cos 2theta_q / (1 + mu/K)``.
    """
    return (
        -K * eps_v * area / (1 + mu / K),
        mu * eps_v * area * sp.cos(2 * theta_q) / (1 + mu / K),
    )


@derived_once
def check_eshelby_fourier() -> dict[str, bool]:
    """Symbolic checks: derived q-space fields equal the appendix, rotation covariance holds."""
    p_shear, s_shear, sxy_shear = shear_fields_q(0)
    p_paper, s_paper = appendix_shear_fields_q()
    p_dil, s_dil, sxy_dil = dilation_fields_q()
    p_dil_paper, s_dil_paper = appendix_dilation_fields_q()
    amplitude = 2 * mu * eps_star / (1 + mu / K)
    p_rot, s_rot, sxy_rot = shear_fields_q(psi)
    # Rotating the source by psi rotates the field: p(theta_q) -> p(theta_q - psi) and the
    # deviatoric pair (sigma + i sigma_xy) -> exp(2 i psi) (sigma + i sigma_xy)(theta_q - psi).
    p0, s0, sxy0 = (e.subs(theta_q, theta_q - psi) for e in (p_shear, s_shear, sxy_shear))
    return {
        "shear_pressure_matches_appendix": trig_equal(p_shear, p_paper),
        "shear_sigma_matches_appendix": trig_equal(s_shear, s_paper),
        "shear_sigma_xy_is_minus_A_sin4theta_over_2": trig_equal(
            sxy_shear, -amplitude * area * sp.sin(4 * theta_q) / 2
        ),
        "dilation_pressure_matches_appendix": trig_equal(p_dil, p_dil_paper),
        "dilation_sigma_matches_appendix": trig_equal(s_dil, s_dil_paper),
        "dilation_sigma_xy_is_sin2theta": trig_equal(
            sxy_dil, mu * eps_v * area * sp.sin(2 * theta_q) / (1 + mu / K)
        ),
        "rotated_shear_is_rotated_field": trig_equal(p_rot, p0)
        and trig_equal(s_rot, sp.cos(2 * psi) * s0 - sp.sin(2 * psi) * sxy0)
        and trig_equal(sxy_rot, sp.sin(2 * psi) * s0 + sp.cos(2 * psi) * sxy0),
    }
