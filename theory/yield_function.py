"""Mohr-Coulomb yield function and its first-order perturbation by an Eshelby transformation.

``f_y = |tau_m| - (p sin(phi) + c cos(phi))``, ``tau_m = sqrt(sigma^2 + sigma_xy^2)`` (eq. for f_y).
Linearising about a background stress ``(p_0, sigma_0, sigma_xy_0)`` whose deviatoric principal
(extension) axis is at ``omega`` -- ``sigma_0 = tau_0 cos 2omega``,
``sigma_xy_0 = tau_0 sin 2omega``, ``tau_0 > 0`` -- gives
``delta f_y = cos 2omega dsigma + sin 2omega dsigma_xy - sin(phi) dp``; for the paper's background
``sigma > 0, sigma_xy = 0`` (``omega = 0``) this is ``dsigma - sin(phi) dp`` (eq. for delta f_y).
Inserting the far fields of :mod:`mcepm.theory.far_field` (shear of axis ``psi`` plus dilation
``eps_v = 2 d eps_star``) gives the field mapped in the paper's Fig. 1(c).
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from mcepm.theory.far_field import dilation_far_field, shear_far_field
from mcepm.theory.memo import derived_once
from mcepm.theory.slip_line import line_response
from mcepm.theory.symbols import (
    area,
    cohesion,
    dilatancy,
    eps_star,
    eps_v,
    omega,
    p,
    phi,
    psi,
    r,
    shear_amplitude,
    sigma,
    sigma_xy,
    tau_background,
    theta,
)
from mcepm.theory.trig_algebra import angle_symbols, fourier_form, trig_equal, trig_zero

_dp, _dsigma, _dsigma_xy = sp.symbols("delta_p delta_sigma delta_sigma_xy", real=True)


def yield_function(pressure=p, shear=sigma, shear_xy=sigma_xy) -> sp.Expr:
    """Eq. for f_y: ``sqrt(sigma^2 + sigma_xy^2) - (p sin(phi) + c cos(phi))``."""
    return sp.sqrt(shear**2 + shear_xy**2) - (pressure * sp.sin(phi) + cohesion * sp.cos(phi))


@lru_cache(maxsize=None)
def yield_perturbation_linear(background_axis=omega) -> sp.Expr:
    """First-order ``delta f_y`` in the symbols ``delta_p, delta_sigma, delta_sigma_xy``.

    Taylor expansion of :func:`yield_function` about ``(p, tau_0 cos 2omega, tau_0 sin 2omega)``.
    """
    background = {
        sigma: tau_background * sp.cos(2 * background_axis),
        sigma_xy: tau_background * sp.sin(2 * background_axis),
    }
    f = yield_function()
    gradient = [sp.diff(f, variable).subs(background) for variable in (p, sigma, sigma_xy)]
    linear = gradient[0] * _dp + gradient[1] * _dsigma + gradient[2] * _dsigma_xy
    return fourier_form(linear, angle_symbols(linear))


@lru_cache(maxsize=None)
def far_field_yield_perturbation(background_axis=omega, shear_axis=psi) -> sp.Expr:
    """``delta f_y(r, theta)`` of a shear (axis ``shear_axis``) plus dilation
    ``eps_v = 2 d eps_star``."""
    shear = shear_far_field(shear_axis)
    dilation = dilation_far_field()
    total = [
        (s + v).subs(eps_v, 2 * dilatancy * eps_star) for s, v in zip(shear, dilation, strict=True)
    ]
    linear = yield_perturbation_linear(background_axis)
    field = linear.subs({_dp: total[0], _dsigma: total[1], _dsigma_xy: total[2]})
    return fourier_form(field, [a for a in angle_symbols(field) if a != phi])  # sin(phi) opaque


@lru_cache(maxsize=None)
def slip_line_yield_perturbation(background_axis=0, shear_axis=0) -> sp.Expr:
    """``delta f_y(alpha)`` inside a slip line of shear (axis ``shear_axis``) plus dilation
    ``eps_v = 2 d eps_star`` transformations (:func:`mcepm.theory.slip_line.line_response`), in a
    background of axis ``background_axis``; the paper's aligned case is ``(0, 0)``."""
    line = [e.subs(eps_v, 2 * dilatancy * eps_star) for e in line_response(shear_axis)]
    linear = yield_perturbation_linear(background_axis)
    return linear.subs({_dp: line[0], _dsigma: line[1], _dsigma_xy: line[2]})


def far_field_yield_perturbation_closed_form() -> sp.Expr:
    """Aligned case (``omega = psi = 0``):
    ``-A a^2 [cos 4theta + (sin(phi) + d) cos 2theta] / (pi r^2)``."""
    return (
        -shear_amplitude
        * area
        / (sp.pi * r**2)
        * (sp.cos(4 * theta) + (sp.sin(phi) + dilatancy) * sp.cos(2 * theta))
    )


@derived_once
def check_yield_function() -> dict[str, bool]:
    """Symbolic checks of the linearisation and of the far-field ``delta f_y``."""
    aligned_linear = yield_perturbation_linear(0)
    rotated = far_field_yield_perturbation(omega, omega)
    aligned = far_field_yield_perturbation(0, 0)
    return {
        "linear_aligned_is_dsigma_minus_sinphi_dp": trig_zero(
            aligned_linear - (_dsigma - sp.sin(phi) * _dp)
        ),
        "far_field_aligned_closed_form": trig_equal(
            aligned, far_field_yield_perturbation_closed_form()
        ),
        "rotated_background_is_rotated_field": trig_equal(
            rotated, aligned.subs(theta, theta - omega)
        ),
    }
