"""Characteristic angles: theta_max (eq:thetaMaxDist, eq:thetaMaxDilt), theta_sh (eq:thetaSH,
eq:thetaSHDilt) and theta_MC, derived with sympy, plus fast numeric twins.

All angles are measured from the x axis, the extension (least compressive) axis of the
transformation and of the paper's loading; bands and lobes come in mirror pairs ``theta`` and
``180 deg - theta``. ``d = eps_v / (2 eps_star)`` is the dilatancy ratio and ``s = sin(phi) + d``.

* ``theta_max``: direction of the maximum of the far-field ``delta f_y(theta)`` of one shear
  (+ dilation) transformation, ``cos 2theta_max = -s/4`` (valid for ``|s| <= 4``).
* ``theta_sh``: slip-line direction ``alpha`` maximising ``delta f_y`` on a line of transformations,
  ``cos 2theta_sh = -s/2`` (valid for ``|s| <= 2``).
* ``theta_MC = 45 deg + phi_r/2``: the plane maximising the mobilised Coulomb stress
  ``|tau_n| - sigma_n tan(phi_r)`` of a homogeneous stress state (Mohr-Coulomb phenomenology).
"""

from __future__ import annotations

import math
from functools import lru_cache

import sympy as sp

from mcepm.theory.arguments import phi_radians, require_finite
from mcepm.theory.fourier_inverse import harmonic_coefficients
from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import alpha, area, dilatancy, eps_star, phi, r, shear_amplitude, theta
from mcepm.theory.trig_algebra import angle_symbols, fourier_form, trig_equal
from mcepm.theory.yield_function import far_field_yield_perturbation, slip_line_yield_perturbation

_s = sp.Symbol("s", real=True)  # s = sin(phi) + d
_eta = sp.Symbol("eta", real=True)
_c = sp.Symbol("c", real=True)  # c = cos(2 * angle)
_p_mean, _tau = sp.symbols("p_m tau", positive=True)


def _with_s(expr):
    """``expr`` with ``d = s - sin(phi)``, in its canonical Fourier form (``phi`` cancels)."""
    expr = expr.subs(dilatancy, _s - sp.sin(phi))
    return fourier_form(expr, angle_symbols(expr))


@lru_cache(maxsize=None)
def yield_angular_profile() -> sp.Expr:
    """``delta f_y(theta)`` of one aligned transformation divided by ``A a^2 / (pi r^2)`` (> 0 for
    ``eps_star > 0``), in terms of ``s``. Raises if the quotient still depends on ``r``."""
    profile = _with_s(
        far_field_yield_perturbation(0, 0) / (shear_amplitude * area / (sp.pi * r**2))
    )
    if profile.has(r, area, eps_star):
        raise ArithmeticError(
            f"delta f_y is not A a^2/(pi r^2) times an angular profile: {profile}"
        )
    return profile


@lru_cache(maxsize=None)
def slip_line_profile() -> sp.Expr:
    """``delta f_y(alpha)`` inside a slip line (aligned background) divided by ``A a^2``, in
    ``s``."""
    delta_f = slip_line_yield_perturbation(0, 0)
    profile = _with_s(sp.expand(delta_f / (shear_amplitude * area)))
    if profile.has(area, eps_star):
        raise ArithmeticError(f"slip-line delta f_y does not scale with A a^2: {profile}")
    return profile


def _real_in(value, low, high) -> bool:
    """True when the numeric value of ``value`` is real and lies in ``(low, high)``."""
    real, imaginary = sp.N(value).as_real_imag()
    return abs(imaginary) < 1e-12 and bool(low < real < high)


def polynomial_in_cos2(profile, variable) -> sp.Expr:
    """Write an even, pi-periodic trigonometric polynomial as ``P(c)`` with ``c = cos 2 variable``.

    From the harmonics ``c_n`` of ``profile`` (only even ``n``, ``c_n = c_-n``):
    ``P(c) = c_0 + sum_{n > 0} 2 c_n T_{n/2}(c)`` (Chebyshev ``T_k(cos x) = cos k x``). Raises if
    ``profile`` is not of that form or if ``P(cos 2 variable)`` does not reproduce it.
    """
    coefficients = harmonic_coefficients(profile, variable)
    if any(n % 2 or sp.simplify(c - coefficients.get(-n, 0)) != 0 for n, c in coefficients.items()):
        raise ArithmeticError(
            f"profile is not an even pi-periodic function of {variable}: {profile}"
        )
    polynomial = coefficients.get(0, sp.Integer(0)) + sum(
        (2 * c * sp.chebyshevt(n // 2, _c) for n, c in coefficients.items() if n > 0), sp.Integer(0)
    )
    polynomial = sp.expand(polynomial)
    if not trig_equal(polynomial.subs(_c, sp.cos(2 * variable)), profile):
        raise ArithmeticError("Chebyshev rewriting failed")
    return polynomial


def _maximise_over_angle(profile, variable) -> dict[str, sp.Expr]:
    """Stationary point of ``profile(variable)`` off the axes, as ``cos 2 variable = c*``.

    ``d profile / d variable = -2 sin(2 variable) P'(c)``: apart from the axes (``sin 2x = 0``) the
    stationary points are the roots of ``P'(c) = 0``; exactly one is expected. Returns the
    polynomial, the root ``c*``, the angle ``acos(c*)/2`` in ``[0, pi/2]``, the second derivative
    there, and the small-phi series of the angle at ``d = 0``.
    """
    polynomial = polynomial_in_cos2(profile, variable)
    roots = sp.solve(sp.diff(polynomial, _c), _c)
    if len(roots) != 1:
        raise ArithmeticError(f"expected one interior stationary point, got cos 2x = {roots}")
    angle = sp.acos(roots[0]) / 2
    return {
        "polynomial": polynomial,
        "cos_2theta": sp.simplify(roots[0]),
        "angle": angle,
        "second_derivative": sp.simplify(
            sp.expand_trig(sp.diff(profile, variable, 2).subs(variable, angle))
        ),
        "series_small_phi": sp.series(angle.subs(_s, sp.sin(phi)), phi, 0, 2).removeO(),
    }


@lru_cache(maxsize=None)
def derive_theta_max() -> dict[str, sp.Expr]:
    """eq:thetaMaxDist / eq:thetaMaxDilt from ``d delta f_y / d theta = 0``.

    ``cos 2theta_max = -s/4``; the second derivative there is ``s^2 - 16`` (< 0 for ``|s| < 4``: a
    maximum); small-phi series at ``d = 0``: ``pi/4 + phi/8``. Keys as :func:`_maximise_over_angle`.
    """
    return _maximise_over_angle(yield_angular_profile(), theta)


@lru_cache(maxsize=None)
def derive_theta_sh() -> dict[str, sp.Expr]:
    """eq:thetaSH / eq:thetaSHDilt from ``d delta f_y / d alpha = 0`` on a slip line.

    ``cos 2theta_sh = -s/2``; second derivative ``2 (s^2 - 4)`` (a maximum for ``|s| < 2``);
    small-phi series ``pi/4 + phi/4``.
    """
    return _maximise_over_angle(slip_line_profile(), alpha)


@lru_cache(maxsize=None)
def derive_theta_mc() -> dict[str, sp.Expr]:
    """theta_MC from maximising ``|tau_n| - sigma_n tan(phi)`` over the plane normal angle ``eta``.

    Principal stresses (compression positive) ``p_m + tau`` along y and ``p_m - tau`` along x; on a
    plane of normal angle ``eta`` from x: ``sigma_n = p_m - tau cos 2eta``,
    ``tau_n = tau sin 2eta``.
    The derivative is ``2 tau cos(2 eta + phi) / cos(phi)``, zero at ``eta = pi/4 - phi/2``; the
    band (the plane itself) is at ``eta + 90 deg``, i.e. the mirror pair of
    ``90 deg - eta = 45 deg + phi/2``.
    """
    mobilised = _tau * sp.sin(2 * _eta) - sp.tan(phi) * (_p_mean - _tau * sp.cos(2 * _eta))
    derivative = sp.trigsimp(sp.expand_trig(sp.diff(mobilised, _eta) * sp.cos(phi) / (2 * _tau)))
    roots = [
        root
        for root in sp.solve(derivative, _eta)
        if _real_in(root.subs(phi, sp.Rational(1, 2)), 0, sp.pi / 2)
    ]
    if len(roots) != 1:
        raise ArithmeticError(f"expected one plane normal in (0, pi/2), got {roots}")
    normal = sp.simplify(roots[0])
    return {
        "derivative_times_cos_phi_over_2tau": derivative,
        "normal_angle": normal,
        "band_angle": sp.simplify(sp.pi / 2 - normal),
        "second_derivative": sp.simplify(sp.diff(mobilised, _eta, 2).subs(_eta, normal)),
    }


@derived_once
def check_angles() -> dict[str, bool]:
    """Closed forms, maxima and small-phi series of theta_max, theta_sh and theta_MC."""
    t_max, t_sh, t_mc = derive_theta_max(), derive_theta_sh(), derive_theta_mc()
    phi_value = {phi: sp.Rational(1, 2)}
    return {
        "theta_max_cos2_is_minus_s_over_4": sp.simplify(t_max["cos_2theta"] + _s / 4) == 0,
        "theta_max_is_maximum_s2_minus_16": sp.simplify(t_max["second_derivative"] - (_s**2 - 16))
        == 0,
        "theta_max_series_45_plus_phi_over_8": sp.simplify(
            t_max["series_small_phi"] - (sp.pi / 4 + phi / 8)
        )
        == 0,
        "theta_sh_cos2_is_minus_s_over_2": sp.simplify(t_sh["cos_2theta"] + _s / 2) == 0,
        "theta_sh_is_maximum_2s2_minus_8": sp.simplify(t_sh["second_derivative"] - 2 * (_s**2 - 4))
        == 0,
        "theta_sh_series_45_plus_phi_over_4": sp.simplify(
            t_sh["series_small_phi"] - (sp.pi / 4 + phi / 4)
        )
        == 0,
        "theta_mc_is_45_plus_phi_over_2": sp.simplify(t_mc["band_angle"] - (sp.pi / 4 + phi / 2))
        == 0,
        "theta_mc_is_maximum": bool(
            sp.N(t_mc["second_derivative"].subs(phi_value).subs({_tau: 1, _p_mean: 1})) < 0
        ),
    }


# ---------------------------------------------------------------------------------------------
# Numeric twins (degrees at this boundary).


def _cos2_argument(phi_deg, dilatancy, divisor: float, name: str) -> float:
    phi_value = phi_radians(phi_deg, include_90=True)
    ratio = require_finite("dilatancy", dilatancy)
    s_value = math.sin(phi_value) + ratio
    argument = -s_value / divisor
    if not -1.0 <= argument <= 1.0:
        raise ValueError(
            f"{name}: sin(phi) + dilatancy must lie in [-{divisor:g}, {divisor:g}] for arccos to "
            f"be defined; got phi_deg={phi_deg!r}, dilatancy={dilatancy!r} (sum {s_value:.6g})"
        )
    return argument


def theta_max(phi_deg, dilatancy=0.0) -> float:
    """theta_max in degrees: ``cos 2theta_max = -(sin(phi) + d)/4`` (eq:thetaMaxDilt).

    ``phi_deg`` in [0, 90]; ``dilatancy = eps_v*/(2 eps*)``; ValueError if ``|sin(phi) + d| > 4``.
    """
    return math.degrees(0.5 * math.acos(_cos2_argument(phi_deg, dilatancy, 4.0, "theta_max")))


def theta_sh(phi_deg, dilatancy=0.0) -> float:
    """theta_sh in degrees: ``cos 2theta_sh = -(sin(phi) + d)/2`` (eq:thetaSHDilt).

    ``phi_deg`` in [0, 90]; ``dilatancy = eps_v*/(2 eps*)``; ValueError if ``|sin(phi) + d| > 2``.
    """
    return math.degrees(0.5 * math.acos(_cos2_argument(phi_deg, dilatancy, 2.0, "theta_sh")))


def theta_mc(phi_r_deg) -> float:
    """Mohr-Coulomb failure-plane angle ``45 + phi_r/2`` in degrees, ``phi_r_deg`` in [0, 90)."""
    return 45.0 + 0.5 * math.degrees(phi_radians(phi_r_deg, name="phi_r_deg"))
