"""Oseen tensor (Green's function) of a compressible 2D elastic continuum (appendix, sec:stz).

Derivation chain, each step a pure function returning a sympy object:

1. :func:`strain_q` -- eq:strain, ``eps_ab = (i/2)(q_a u_b + q_b u_a)``.
2. :func:`hooke_q` -- eq:elasticity, ``sigma_ab = lam eps_cc delta_ab + 2 mu eps_ab``.
3. :func:`inverse_oseen_from_force_balance` -- eq:forceBalanceQ + eq:lame: reading
   ``i q_a sigma_ab + f_b = 0`` as ``O^{-1} u = f`` gives ``O^{-1} = (lam + mu) q q + mu q^2 I``.
4. :func:`oseen_tensor` -- the symbolic inverse of step 3, written with ``K = lam + mu``.
5. :func:`oseen_closed_form` -- eq:oseen, ``O = (I - qhat qhat / (1 + mu/K)) / (mu q^2)``.

:func:`check_oseen` verifies 4 == 5 and ``O O^{-1} = I`` and the longitudinal/transverse eigenmode
form (eq:lameAlter1, eq:lameAlter2).
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import K, lam, mu, q, q_x, q_y, theta_q
from mcepm.theory.trig_algebra import fourier_form, trig_zero

_u_x, _u_y = sp.symbols("u_x u_y")


def wave_vector() -> sp.Matrix:
    """Cartesian wave vector ``(q_x, q_y)`` as a 2x1 sympy matrix."""
    return sp.Matrix([q_x, q_y])


def strain_q(u: sp.Matrix) -> sp.Matrix:
    """eq:strain: Fourier-space small strain ``(i/2)(q_a u_b + q_b u_a)`` of displacement ``u``
    (2x1)."""
    qv = wave_vector()
    return sp.I / 2 * (qv * u.T + u * qv.T)


def hooke_q(strain: sp.Matrix) -> sp.Matrix:
    """eq:elasticity: isotropic Hooke's law ``lam tr(eps) I + 2 mu eps`` (2x2 -> 2x2)."""
    return lam * strain.trace() * sp.eye(2) + 2 * mu * strain


@lru_cache(maxsize=None)
def inverse_oseen_from_force_balance() -> sp.Matrix:
    """eq:forceBalanceQ -> eq:lame: the operator ``O^{-1}`` with ``O^{-1} u = f``.

    Force balance ``i q_a sigma_ab(u) + f_b = 0`` is linear in ``u``; ``O^{-1}_bc`` is the
    coefficient of ``u_c`` in ``-i q_a sigma_ab``. Returned in Cartesian components of ``q`` (2x2).
    """
    u = sp.Matrix([_u_x, _u_y])
    stress = hooke_q(strain_q(u))
    minus_divergence = (-sp.I * wave_vector().T * stress).T  # b-component: -i q_a sigma_ab
    return sp.simplify(minus_divergence.jacobian(u))


def inverse_oseen_closed_form() -> sp.Matrix:
    """eq:lame as printed: ``(lam + mu) q_a q_b + mu q^2 delta_ab`` (2x2)."""
    qv = wave_vector()
    return (lam + mu) * qv * qv.T + mu * (q_x**2 + q_y**2) * sp.eye(2)


def to_polar(expr):
    """Substitute ``q_x = q cos(theta_q)``, ``q_y = q sin(theta_q)``; the canonical Fourier form
    in ``theta_q`` (:func:`mcepm.theory.trig_algebra.fourier_form`, elementwise)."""
    sub = {q_x: q * sp.cos(theta_q), q_y: q * sp.sin(theta_q)}
    if isinstance(expr, sp.MatrixBase):
        return expr.subs(sub).applyfunc(lambda e: fourier_form(e, (theta_q,)))
    return fourier_form(sp.sympify(expr).subs(sub), (theta_q,))


@lru_cache(maxsize=None)
def oseen_tensor() -> sp.Matrix:
    """Symbolic inverse of :func:`inverse_oseen_from_force_balance`, with ``lam = K - mu``, polar
    ``q``.

    Returns the 2x2 Oseen tensor ``O_ab(q, theta_q)`` (eq:oseen, derived).
    """
    inverse = inverse_oseen_from_force_balance().subs(lam, K - mu)
    return to_polar(inverse.inv())


def oseen_closed_form() -> sp.Matrix:
    """eq:oseen as printed: ``(delta_ab - qhat_a qhat_b / (1 + mu/K)) / (mu q^2)`` (2x2, polar
    q)."""
    qhat = sp.Matrix([sp.cos(theta_q), sp.sin(theta_q)])
    return (sp.eye(2) - qhat * qhat.T / (1 + mu / K)) / (mu * q**2)


def is_zero_matrix(matrix: sp.Matrix) -> bool:
    """True when every entry of ``matrix`` is identically zero
    (:func:`mcepm.theory.trig_algebra.trig_zero`)."""
    return all(trig_zero(e) for e in matrix)


@derived_once
def check_oseen() -> dict[str, bool]:
    """Symbolic checks of the Oseen derivation; every value must be True.

    ``force_balance_matches_eq_lame``: step 3 equals eq:lame as printed.
    ``inverse_matches_eq_oseen``: step 4 equals eq:oseen.
    ``product_is_identity``: ``O O^{-1} = I``.
    ``eigenmodes_eq_lameAlter``: ``O^{-1} = (lam+2mu) q q + mu q_perp q_perp`` (eq:lameAlter1) and
    ``q^4 O = q q/(lam+2mu) + q_perp q_perp/mu`` (eq:lameAlter2).
    """
    derived_inverse = inverse_oseen_from_force_balance()
    oseen = oseen_tensor()
    inverse_polar = to_polar(derived_inverse.subs(lam, K - mu))
    qv = wave_vector()
    q_perp = sp.Matrix([-q_y, q_x])
    alter1 = (lam + 2 * mu) * qv * qv.T + mu * q_perp * q_perp.T
    alter2 = qv * qv.T / (lam + 2 * mu) + q_perp * q_perp.T / mu
    q4_oseen = to_polar(alter2).subs(lam, K - mu) - q**4 * oseen
    return {
        "force_balance_matches_eq_lame": is_zero_matrix(
            derived_inverse - inverse_oseen_closed_form()
        ),
        "inverse_matches_eq_oseen": is_zero_matrix(oseen - oseen_closed_form()),
        "product_is_identity": is_zero_matrix(oseen * inverse_polar - sp.eye(2)),
        "eigenmodes_eq_lameAlter": is_zero_matrix(derived_inverse - alter1)
        and is_zero_matrix(q4_oseen),
    }
