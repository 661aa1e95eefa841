"""Inverse Fourier transform of degree-0 angular fields:
``e^{i n theta_q} -> n i^n e^{i n theta}/(2 pi r^2)``.

A q-space field that depends on the wave-vector angle only,
``F(theta_q) = sum_n c_n e^{i n theta_q}``, has the real-space transform (convention of
:mod:`mcepm.theory.symbols`)::

    f(r, theta) = int F(theta_q) e^{i q.r} d^2q / (2 pi)^2.

Derivation, harmonic by harmonic (each step a function below):

1. Jacobi-Anger: ``e^{i x cos(theta_q - theta)} = sum_m i^m J_m(x) e^{i m (theta_q - theta)}``.
   Orthogonality of ``e^{i (n + m) theta_q}`` on ``[0, 2 pi)`` keeps ``m = -n`` only, so the angular
   integral is ``2 pi i^{-n} J_{-n}(q r) e^{i n theta} = 2 pi i^n J_n(q r) e^{i n theta}``
   (:func:`angular_integral`).
2. Radial integral ``int_0^oo J_n(q r) q dq = (1/r^2) int_0^oo J_n(t) t dt``: divergent as it
   stands, Abel-regularised as ``lim_{s->0+} int_0^oo e^{-s t} J_n(t) t dt = n``
   (:func:`regularised_hankel`).
   The regulator is the transform of a smooth, slightly extended source: the far field does not
   depend on it, and ``n = 0`` (an isotropic q-space constant) gives a delta function at the origin
   and no far field.
3. Together: ``e^{i n theta_q} -> n i^n e^{i n theta} / (2 pi r^2)`` for ``n >= 0`` and
   ``|n| i^|n| e^{i n theta} / (2 pi r^2)`` for ``n < 0`` (:func:`harmonic_transform`), and
   :func:`far_field_from_q` applies this term by term to any trigonometric polynomial in
   ``theta_q``.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import r, theta, theta_q
from mcepm.theory.trig_algebra import angle_symbols, canonical_coefficient, fourier_form, trig_zero

_t = sp.Symbol("t", positive=True)
_s = sp.Symbol("s", positive=True)
_x = sp.Symbol("x", positive=True)
#: The symbolic order of :func:`bessel_laplace_transform`.
ORDER = sp.Symbol("nu", integer=True, nonnegative=True)


def angular_integral(n: int) -> sp.Expr:
    """Step 1: ``int_0^{2pi} e^{i n theta_q} e^{i x cos(theta_q - theta)} d theta_q`` via
    Jacobi-Anger.

    The Jacobi-Anger term ``m`` contributes ``i^m J_m(x) e^{-i m theta} int e^{i (n+m) theta_q}``;
    the orthogonality integral is evaluated by sympy for every ``m`` in ``[-|n|-2, |n|+2]`` (all
    other terms vanish identically by the same integral), leaving ``m = -n``. ``x = q r``.
    """
    total = sp.Integer(0)
    for m in range(-abs(n) - 2, abs(n) + 3):
        total += (
            sp.I**m * sp.besselj(m, _x) * sp.exp(-sp.I * m * theta) * orthogonality_integral(n + m)
        )
    return total


#: An integer harmonic order, the symbol of :func:`orthogonality_integral`'s general result.
_K = sp.Symbol("k", integer=True)


@lru_cache(maxsize=None)
def _orthogonality_integral_general() -> sp.Expr:
    """``int_0^{2 pi} e^{i k theta_q} d theta_q`` for a symbolic integer ``k``, by sympy:
    ``Piecewise((0, k != 0), (2 pi, True))``."""
    return sp.integrate(sp.exp(sp.I * _K * theta_q), (theta_q, 0, 2 * sp.pi))


def orthogonality_integral(k: int) -> sp.Expr:
    """``int_0^{2 pi} e^{i k theta_q} d theta_q`` (``2 pi`` for ``k = 0``, else 0): sympy's
    integral for a symbolic integer order, evaluated at ``k``."""
    return _orthogonality_integral_general().subs(_K, int(k))


@lru_cache(maxsize=None)
def bessel_laplace_transform() -> sp.Expr:
    """``int_0^oo e^{-s t} J_nu(t) dt`` for an integer order ``nu >= 0`` (sympy's Laplace
    transform, in the symbol :data:`ORDER`): ``1 / ((s + sqrt(s^2 + 1))^nu sqrt(s^2 + 1))``."""
    return sp.laplace_transform(sp.besselj(ORDER, _t), _t, _s, noconds=True)


@lru_cache(maxsize=None)
def regularised_hankel(n: int) -> sp.Expr:
    """Step 2: ``lim_{s->0+} int_0^oo e^{-s t} J_n(t) t dt`` (equals ``n`` for integer ``n >= 0``).

    The Laplace transform of ``t J_n(t)`` is ``-d/ds`` of that of ``J_n`` (derived once for a
    symbolic order, :func:`bessel_laplace_transform`); the Abel limit ``s -> 0+`` is taken per
    ``n``."""
    if n < 0:
        raise ValueError(f"order n must be >= 0 (use J_-n = (-1)^n J_n), got {n}")
    laplace = -sp.diff(bessel_laplace_transform(), _s).subs(ORDER, n)
    return sp.limit(laplace, _s, 0, "+")


@lru_cache(maxsize=None)
def harmonic_transform(n: int) -> sp.Expr:
    """Step 3: real-space image of ``e^{i n theta_q}``.

    ``(2 pi)^{-2} int_0^oo q dq [angular integral]``; the angular integral is
    ``c_n J_|n|(q r)`` (step 1), so the result is ``c_n R_|n| / ((2 pi)^2 r^2)`` with ``R`` the
    regularised radial integral of step 2. Returns ``|n| i^|n| e^{i n theta} / (2 pi r^2)``
    (``n i^n ...`` for ``n >= 0``), derived.
    """
    bessel_coefficient = sp.cancel(angular_integral(n) / sp.besselj(abs(n), _x))
    if bessel_coefficient.has(_x):
        raise ArithmeticError(f"angular integral of harmonic {n} is not proportional to J_{abs(n)}")
    return sp.powsimp(bessel_coefficient * regularised_hankel(abs(n)) / ((2 * sp.pi) ** 2 * r**2))


def harmonic_coefficients(expr, variable=theta_q) -> dict[int, sp.Expr]:
    """Fourier coefficients ``{n: c_n}`` of a trigonometric polynomial in ``variable``.

    ``expr = sum_n c_n e^{i n variable}`` exactly (coefficients may contain other symbols, e.g. a
    rotation angle); raises ValueError if ``expr`` is not such a polynomial.
    """
    z = sp.Symbol("z")

    def to_power_of_z(exponential):
        argument = sp.expand(exponential.args[0])
        n = sp.cancel(argument.coeff(variable) / sp.I)
        if not n.is_integer:
            raise ValueError(f"non-integer harmonic {n} of {variable} in {expr}")
        return z**n * sp.exp(sp.expand(argument - sp.I * n * variable))

    rewritten = sp.expand(
        sp.sympify(expr).replace(
            lambda e: (
                isinstance(e, sp.functions.elementary.trigonometric.TrigonometricFunction)
                and e.has(variable)
            ),
            lambda e: e.rewrite(sp.exp),
        )
    )
    rewritten = sp.expand(
        rewritten.replace(
            lambda e: isinstance(e, sp.exp) and e.args[0].has(variable), to_power_of_z
        )
    )
    if rewritten.has(variable):
        raise ValueError(f"not a trigonometric polynomial in {variable}: {expr}")
    numerator, denominator = sp.fraction(sp.cancel(sp.together(rewritten)))
    denominator_poly = sp.Poly(denominator, z)
    if len(denominator_poly.terms()) != 1:
        raise ValueError(f"not a trigonometric polynomial in {variable}: {expr}")
    (((z_power,), denominator_coefficient),) = denominator_poly.terms()
    coefficients = {}
    for (power,), coefficient in sp.Poly(numerator, z).terms():
        coefficient = canonical_coefficient(coefficient / denominator_coefficient)
        if coefficient != 0:
            coefficients[power - z_power] = coefficient
    return coefficients


def far_field_from_q(expr) -> sp.Expr:
    """Real-space far field (``r > 0``) of a degree-0 q-space field ``expr(theta_q)``.

    Applies :func:`harmonic_transform` to each harmonic; the ``n = 0`` part maps to zero (it is a
    delta function at the origin). Returns a real trigonometric expression in ``theta`` over ``r^2``
    (the canonical form of :func:`mcepm.theory.trig_algebra.fourier_form`).
    """
    result = sum(
        (c * harmonic_transform(n) for n, c in harmonic_coefficients(expr).items()), sp.Integer(0)
    )
    return fourier_form(result, angle_symbols(result))


@derived_once
def check_fourier_inverse() -> dict[str, bool]:
    """Symbolic checks: ``e^{i n theta_q} -> n i^n e^{i n theta}/(2 pi r^2)`` for n = 0..4, and the
    two harmonics used by the Eshelby fields (``cos 2theta_q -> -cos 2theta/(pi r^2)``,
    ``cos 4theta_q -> 2 cos 4theta/(pi r^2)``)."""
    harmonics = all(
        trig_zero(
            harmonic_transform(n) - n * sp.I**n * sp.exp(sp.I * n * theta) / (2 * sp.pi * r**2)
        )
        for n in range(0, 5)
    )
    cos2 = trig_zero(far_field_from_q(sp.cos(2 * theta_q)) + sp.cos(2 * theta) / (sp.pi * r**2))
    cos4 = trig_zero(far_field_from_q(sp.cos(4 * theta_q)) - 2 * sp.cos(4 * theta) / (sp.pi * r**2))
    return {"harmonic_transform_n0_to_n4": harmonics, "cos2_harmonic": cos2, "cos4_harmonic": cos4}
