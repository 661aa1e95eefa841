"""theta_sh of a slip line whose transformations are rotated by ``psi`` from the background stress.

An extension of eq:thetaSH (sec:MFSlipLineAnalysis), not in the paper. The paper's slip line is made
of transformations aligned with the background deviatoric stress (extension axis along x). In the
simulation the plastic flow follows the *local* deviatoric stress, and inside a developed band it is
rotated by ``psi`` from the loading axes (measured by ``mcepm.validation.observables.band_flow``).
Here the line's transformations have their axis at ``psi`` while the background, whose yield
function is linearised, stays aligned (``omega = 0``):

* :func:`misaligned_line_profile` derives ``delta f_y(alpha) / (A a^2)`` from the q-space kernels of
  the rotated shear (:func:`mcepm.theory.eshelby_fourier.shear_fields_q` at ``psi``) plus the
  dilation, on the line ``theta_q = alpha + pi/2`` (:func:`mcepm.theory.slip_line.line_response`),
  through the linearised yield function at ``omega = 0``
  (:func:`mcepm.theory.yield_function.slip_line_yield_perturbation`, shared with eq:thetaSH's
  :func:`mcepm.theory.angles.slip_line_profile`).
* Its ``alpha``-dependent part is ``-cos(4 alpha - 2 psi)/2 - sin(phi) cos(2 alpha - 2 psi)
  - d cos(2 alpha)`` (checked by :func:`check_misaligned_band`): the shear part rotates with the
  source, the isotropic dilation does not.
* :func:`theta_sh_misaligned` (numeric twin) follows the *local* maximum of it near
  eq:thetaSHDilt from ``psi = 0`` to ``psi``. If the background rotated with the line
  (``omega = psi``) the whole problem would rotate and the optimum would be ``theta_sh + psi``
  exactly (also checked). With an aligned background the local optimum moves by less than ``psi``:
  the ``cos 4`` term, which prefers ``4 alpha - 2 psi = pi``, holds it back.

**Which maximum.** For ``psi != 0`` the two mirror branches are no longer equal:
:func:`misaligned_profile_value` of the continued branch near ``theta_sh`` *decreases* with
``psi > 0`` while the mirror branch near ``180 deg - theta_sh`` rises, and becomes the global
maximum over ``alpha`` (``phi = 65``, ``psi = 6.45``: 0.613 at 62.50 deg against 0.794 at
125.61 deg, 0.705 for both at ``psi = 0``). Transformations imposed at ``psi > 0`` would thus
favour the mirror band, whose flow is rotated *away* from it. In the simulation the rotation is
not imposed: it is measured inside an existing band, rotated towards that band (the band's own
shear turns the local stress), so the statement used here is one of self-consistency: a band
whose flow is turned by ``psi`` towards it sits at a stationary, locally optimal direction
``theta_sh_misaligned(phi, psi)``. It is not a prediction of which band forms.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import sympy as sp
from scipy.optimize import brentq

from mcepm.theory.arguments import phi_radians, require_finite
from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import alpha, area, dilatancy, eps_star, phi, psi, shear_amplitude
from mcepm.theory.trig_algebra import angle_symbols, fourier_form, trig_equal, trig_zero
from mcepm.theory.yield_function import slip_line_yield_perturbation


def _profile(shear_axis, background_axis) -> sp.Expr:
    delta_f = slip_line_yield_perturbation(background_axis, shear_axis)
    scaled = delta_f / (shear_amplitude * area)
    profile = fourier_form(scaled, [a for a in angle_symbols(scaled) if a != phi])
    if profile.has(area, eps_star):
        raise ArithmeticError(f"slip-line delta f_y does not scale with A a^2: {profile}")
    return profile


@lru_cache(maxsize=None)
def misaligned_line_profile() -> sp.Expr:
    """``delta f_y(alpha)`` inside a slip line of transformations with axis ``psi`` in an aligned
    background (``omega = 0``), divided by ``A a^2``; symbols ``alpha, psi, phi, d`` (and ``mu, K``
    in the ``alpha``-independent part)."""
    return _profile(psi, 0)


def misaligned_profile_closed_form() -> sp.Expr:
    """The ``alpha``-dependent part of :func:`misaligned_line_profile` (see the module
    docstring)."""
    return (
        -sp.cos(4 * alpha - 2 * psi) / 2
        - sp.sin(phi) * sp.cos(2 * alpha - 2 * psi)
        - dilatancy * sp.cos(2 * alpha)
    )


@derived_once
def check_misaligned_band() -> dict[str, bool]:
    """The derived profile equals the closed form up to an ``alpha``-independent term; it is the
    aligned profile at ``psi = 0``; a background rotated with the line rotates the profile."""
    profile = misaligned_line_profile()
    difference = sp.diff(profile - misaligned_profile_closed_form(), alpha)
    aligned = _profile(0, 0)
    co_rotated = _profile(psi, psi)
    return {
        "profile_matches_closed_form": trig_zero(difference),
        "psi_zero_is_the_aligned_slip_line": trig_equal(profile.subs(psi, 0), aligned),
        "co_rotated_background_shifts_alpha_by_psi": trig_equal(
            sp.diff(co_rotated, alpha), sp.diff(aligned.subs(alpha, alpha - psi), alpha)
        ),
    }


def misaligned_profile_value(phi_deg, psi_deg, alpha_deg, dilatancy=0.0) -> float:
    """The closed form of :func:`misaligned_line_profile` (its ``alpha``-dependent part) at the
    line direction ``alpha_deg``; degrees in, a number out (numeric twin)."""
    phi_value = phi_radians(phi_deg, include_90=True)
    psi_value = math.radians(require_finite("psi_deg", psi_deg))
    a = math.radians(require_finite("alpha_deg", alpha_deg))
    d = require_finite("dilatancy", dilatancy)
    return (
        -0.5 * math.cos(4 * a - 2 * psi_value)
        - math.sin(phi_value) * math.cos(2 * a - 2 * psi_value)
        - d * math.cos(2 * a)
    )


def theta_sh_misaligned(phi_deg, psi_deg, dilatancy=0.0) -> float:
    """Slip-line angle in degrees (from the background's extension axis) of the local maximum of
    the closed form of :func:`misaligned_line_profile` continued from eq:thetaSHDilt at
    ``psi = 0`` (see "Which maximum" in the module docstring: for ``psi > 0`` the global maximum is
    the mirror branch); ``psi_deg`` in [-45, 45], the transformations' axis.

    ``phi_deg`` in [0, 90]; ``dilatancy = eps_v*/(2 eps*)`` with ``|sin(phi) + d| < 2`` (one
    interior maximum at ``psi = 0``, eq:thetaSHDilt). The maximum is followed from ``psi = 0``
    (the root of ``d profile / d alpha``, refined to ``1e-13`` rad after a local grid search, in
    steps of at most 1 deg of ``psi``); ArithmeticError if that local maximum disappears. Mirror
    pair: ``180 - angle`` at ``-psi``."""
    phi_value = phi_radians(phi_deg, include_90=True)
    psi_value = math.radians(require_finite("psi_deg", psi_deg))
    if not -math.pi / 4 <= psi_value <= math.pi / 4:
        raise ValueError(f"psi_deg must lie in [-45, 45], got {psi_deg!r}")
    d = require_finite("dilatancy", dilatancy)
    if not abs(math.sin(phi_value) + d) < 2.0:
        raise ValueError(
            f"theta_sh_misaligned: sin(phi) + dilatancy must lie in (-2, 2); got "
            f"phi_deg={phi_deg!r}, dilatancy={dilatancy!r}"
        )
    s_phi = math.sin(phi_value)

    def profile(a, rotation):
        return (
            -0.5 * np.cos(4 * a - 2 * rotation)
            - s_phi * np.cos(2 * a - 2 * rotation)
            - d * np.cos(2 * a)
        )

    def slope(a, rotation):
        return (
            2.0 * math.sin(4 * a - 2 * rotation)
            + 2.0 * s_phi * math.sin(2 * a - 2 * rotation)
            + 2.0 * d * math.sin(2 * a)
        )

    # continuation in psi from eq:thetaSHDilt, in steps of at most 1 deg: each step searches the
    # previous maximum's +-10 deg neighbourhood and refines the root of the slope there
    current = 0.5 * math.acos(-(s_phi + d) / 2.0)
    n_steps = max(1, math.ceil(abs(psi_value) / math.radians(1.0)))
    half_width = math.radians(10.0)
    for rotation in np.linspace(0.0, psi_value, n_steps + 1)[1:]:
        grid = current + np.linspace(-half_width, half_width, 2001)
        k = int(np.argmax(profile(grid, rotation)))
        if k in (0, grid.size - 1):
            raise ArithmeticError(
                f"theta_sh_misaligned: the maximum of the aligned branch is lost "
                f"at psi = {math.degrees(rotation):.3g} deg (phi_deg={phi_deg!r}, "
                f"dilatancy={dilatancy!r})"
            )
        step = grid[1] - grid[0]
        current = brentq(slope, grid[k] - step, grid[k] + step, args=(rotation,), xtol=1e-13)
    return math.degrees(current)


__all__ = [
    "check_misaligned_band",
    "misaligned_line_profile",
    "misaligned_profile_closed_form",
    "misaligned_profile_value",
    "theta_sh_misaligned",
]
