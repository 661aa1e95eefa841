"""Real-space Eshelby far fields (sec. "Meso-scale Failure Criterion", exact prefactors).

Derived by applying the harmonic inverse Fourier transform (:mod:`mcepm.theory.fourier_inverse`) to
the q-space fields of :mod:`mcepm.theory.eshelby_fourier`. For a shear transformation of strength
``eps_star a^2`` (``a^2`` = ``area``) with axis ``psi`` and ``A = 2 mu eps_star/(1 + mu/K)``::

    dp        =  A a^2 cos(2 theta - 2 psi) / (pi r^2)
    dsigma    = -A a^2 cos(4 theta - 2 psi) / (pi r^2)
    dsigma_xy = -A a^2 sin(4 theta - 2 psi) / (pi r^2)

and for a dilation ``(eps_v/2) delta a^2``: ``dp = 0`` (the q-space pressure is a constant: a delta
function at the origin), ``dsigma = -mu eps_v a^2 cos 2theta / ((1 + mu/K) pi r^2)``,
``dsigma_xy = -mu eps_v a^2 sin 2theta / ((1 + mu/K) pi r^2)``.

The paper prints ``(a/r)^d`` in place of ``a^2/(pi r^2)``: it drops the factor ``1/pi``. This module
(and its numeric twin :func:`mcepm.theory.eshelby_far_field`) carries the exact prefactor.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from mcepm.theory.eshelby_fourier import dilation_fields_q, shear_fields_q
from mcepm.theory.fourier_inverse import far_field_from_q
from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import K, area, eps_v, mu, psi, r, shear_amplitude, theta
from mcepm.theory.trig_algebra import trig_equal


@lru_cache(maxsize=None)
def shear_far_field(angle=psi) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Derived real-space ``(dp, dsigma, dsigma_xy)`` of a shear transformation with axis
    ``angle``."""
    return tuple(far_field_from_q(field) for field in shear_fields_q(angle))


@lru_cache(maxsize=None)
def dilation_far_field() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Derived real-space ``(dp, dsigma, dsigma_xy)`` of a dilation ``(eps_v/2) delta area``."""
    return tuple(far_field_from_q(field) for field in dilation_fields_q())


def shear_far_field_closed_form(angle=psi) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """The closed form quoted in the module docstring (with the exact ``1/pi``)."""
    scale = shear_amplitude * area / (sp.pi * r**2)
    return (
        scale * sp.cos(2 * theta - 2 * angle),
        -scale * sp.cos(4 * theta - 2 * angle),
        -scale * sp.sin(4 * theta - 2 * angle),
    )


def dilation_far_field_closed_form() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Closed-form dilation far field (no pressure; two-fold shear)."""
    scale = mu * eps_v / (1 + mu / K) * area / (sp.pi * r**2)
    return (sp.Integer(0), -scale * sp.cos(2 * theta), -scale * sp.sin(2 * theta))


def paper_far_field() -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """The paper's printed far field (``psi = 0``, ``(a/r)^d`` with d = 2): lacks the ``1/pi``."""
    scale = shear_amplitude * area / r**2
    return (scale * sp.cos(2 * theta), -scale * sp.cos(4 * theta), -scale * sp.sin(4 * theta))


@derived_once
def check_far_field() -> dict[str, bool]:
    """Derived fields equal the closed forms; the paper's form is the derived one times ``pi``."""
    derived_shear = shear_far_field(psi)
    derived_dilation = dilation_far_field()
    aligned = shear_far_field(0)
    return {
        "shear_far_field_closed_form": all(
            trig_equal(d, c)
            for d, c in zip(derived_shear, shear_far_field_closed_form(psi), strict=True)
        ),
        "dilation_far_field_closed_form": all(
            trig_equal(d, c)
            for d, c in zip(derived_dilation, dilation_far_field_closed_form(), strict=True)
        ),
        "dilation_has_no_far_field_pressure": derived_dilation[0] == 0,
        "paper_prefactor_is_derived_times_pi": all(
            trig_equal(sp.pi * d, c) for d, c in zip(aligned, paper_far_field(), strict=True)
        ),
    }


__all__ = [
    "shear_far_field",
    "dilation_far_field",
    "shear_far_field_closed_form",
    "dilation_far_field_closed_form",
    "paper_far_field",
    "check_far_field",
]
