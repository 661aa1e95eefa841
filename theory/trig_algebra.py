"""Exact algebra of trigonometric polynomials: a zero test and a canonical real Fourier form.

Every field of the derivation chain is a trigonometric polynomial in a few angles (``theta``,
``theta_q``, ``psi``, ``alpha``, ``omega``) whose coefficients are rational functions of the other
symbols (moduli, amplitudes, ``sin(phi)``, ...). Substituting ``z_x = exp(i x / L_x)`` for each
angle ``x`` (``L_x`` the common denominator of its multiples) turns such an expression into a
rational function of the ``z``'s, which polynomial arithmetic handles exactly and fast. Two uses:

* :func:`trig_zero` - is an expression identically zero? ``together`` + ``expand`` of the numerator
  decides it exactly (a polynomial identity). It replaces ``sympy.simplify(a - b) == 0`` in the
  checks, which costs seconds per call (``mcepm theory derive`` spent most of its time there).
  Where the substitution cannot represent the expression (an angle outside every trigonometric
  function, e.g. a series in ``phi``) or the fast test finds a non-zero numerator, the answer is
  ``sympy.simplify``'s, so the test never says less than ``simplify`` did.
* :func:`fourier_form` - the canonical real form ``sum_k C_k cos(k . x) + S_k sin(k . x)`` over the
  chosen angles, each coefficient ``factor``-ed: the derived fields are printed in this form (e.g.
  ``A a^2 cos(2 theta - 2 psi) / (pi r^2)``) instead of what ``simplify`` happened to find.

Trigonometric functions of angles not chosen (``sin(phi)`` in a field over ``theta``) stay opaque
coefficients in :func:`fourier_form`; :func:`trig_zero` expands every angle it finds.
"""

from __future__ import annotations

from functools import reduce
from math import lcm

import sympy as sp
from sympy.functions.elementary.trigonometric import TrigonometricFunction


def angle_symbols(expr) -> tuple[sp.Symbol, ...]:
    """The symbols inside the arguments of trigonometric functions and of ``exp`` with an
    imaginary argument in ``expr``, sorted by name."""
    expr = sp.sympify(expr)
    found: set[sp.Symbol] = set()
    for function in expr.atoms(TrigonometricFunction):
        found |= function.args[0].free_symbols
    for power in expr.atoms(sp.exp):
        if power.args[0].has(sp.I):
            found |= power.args[0].free_symbols
    return tuple(sorted(found, key=lambda symbol: symbol.name))


def _harmonic(argument: sp.Expr, angle: sp.Symbol) -> sp.Rational:
    """The rational ``k`` of ``exp(i k angle)`` in ``exp(argument)``; ValueError otherwise."""
    k = sp.expand(argument).coeff(angle) / sp.I
    k = sp.nsimplify(k) if k.is_Float else k
    if not k.is_Rational:
        raise ValueError(f"exp({argument}) is not a harmonic of {angle}")
    return k


def to_laurent(expr, angles) -> tuple[sp.Expr, dict[sp.Symbol, tuple[sp.Dummy, int]]]:
    """``expr`` with every ``exp(i k x)`` of the ``angles`` ``x`` replaced by ``z_x^(k L_x)``
    (trigonometric functions of the angles rewritten as exponentials first).

    Returns the rational expression and ``{x: (z_x, L_x)}``, so ``z_x = exp(i x / L_x)``. Raises
    ValueError where an exponential's argument is not ``i`` times a rational combination of the
    angles plus an angle-free part; the result may still contain an angle outside any
    exponential (callers check).
    """
    angles = tuple(angles)
    expr = sp.sympify(expr)
    expr = expr.replace(
        lambda e: isinstance(e, TrigonometricFunction) and e.has(*angles),
        lambda e: e.rewrite(sp.exp),
    )
    exponentials = [e for e in expr.atoms(sp.exp) if e.args[0].has(*angles)]
    harmonics = {e: {x: _harmonic(e.args[0], x) for x in angles} for e in exponentials}
    scale = {x: reduce(lcm, (int(h[x].q) for h in harmonics.values()), 1) for x in angles}
    z = {x: (sp.Dummy(f"z_{x.name}"), scale[x]) for x in angles}
    replacement = {}
    for exponential, ks in harmonics.items():
        rest = sp.expand(exponential.args[0]) - sum(sp.I * ks[x] * x for x in angles)
        if rest.has(*angles):
            raise ValueError(f"{exponential} is not linear in {angles}")
        monomial = sp.Mul(*(z[x][0] ** int(ks[x] * scale[x]) for x in angles))
        replacement[exponential] = sp.exp(rest) * monomial
    return expr.xreplace(replacement), z


def _cancel_radicands(expr: sp.Expr) -> sp.Expr:
    """Cancel and factor the bases of non-integer powers (``sqrt(tau^2 (z^2 + ...) / z^2)`` from
    a rewritten ``sqrt(tau^2 cos^2 + tau^2 sin^2)`` becomes ``tau``)."""
    return expr.replace(
        lambda e: e.is_Pow and not e.exp.is_Integer and e.base.has(sp.Dummy),
        lambda e: sp.Pow(sp.factor(sp.cancel(e.base)), e.exp),
    )


def _laurent_or_none(expr, angles):
    try:
        rational, z = to_laurent(expr, angles)
    except ValueError:
        return None, None
    if rational.has(*angles):
        return None, None
    return _cancel_radicands(rational), z


def trig_zero(expr, angles=None) -> bool:
    """True when ``expr`` is identically zero (exact; see the module docstring). ``angles``:
    the angles to expand (default: :func:`angle_symbols` of ``expr``)."""
    expr = sp.sympify(expr)
    if expr == 0:
        return True
    angles = angle_symbols(expr) if angles is None else tuple(angles)
    rational, _ = _laurent_or_none(expr, angles)
    if rational is not None:
        numerator, _ = sp.fraction(sp.together(rational))
        if sp.expand(numerator) == 0:
            return True
    return sp.simplify(expr) == 0


def trig_equal(a, b) -> bool:
    """True when ``a - b`` is identically zero (:func:`trig_zero`)."""
    return trig_zero(sp.sympify(a) - sp.sympify(b))


def canonical_coefficient(expr: sp.Expr) -> sp.Expr:
    """A coefficient (no angle inside) in its cancelled, factored form (``I`` cancelled where
    it can be)."""
    expr = sp.cancel(sp.expand(expr))
    return sp.factor(expr) if expr != 0 else sp.Integer(0)


def fourier_form(expr, angles) -> sp.Expr:
    """The canonical real form of the trigonometric polynomial ``expr`` in ``angles``:
    ``sum_k C_k cos(k . x) + S_k sin(k . x)`` over the harmonics ``k`` (first non-zero component
    positive), coefficients factored (see the module docstring).

    Raises ValueError when ``expr`` is not a trigonometric polynomial in ``angles`` with
    coefficients free of them.
    """
    angles = tuple(angles)
    expr = sp.sympify(expr)
    if not angles or not expr.has(*angles):
        return canonical_coefficient(expr)
    rational, z = _laurent_or_none(expr, angles)
    if rational is None:
        raise ValueError(f"not a trigonometric polynomial in {angles}: {expr}")
    symbols = [z[x][0] for x in angles]
    numerator, denominator = sp.fraction(sp.together(rational))
    denominator_poly = sp.Poly(denominator, *symbols)
    if len(denominator_poly.terms()) != 1:  # a common factor (cos^2 + sin^2 = 1): cancel it
        numerator, denominator = sp.fraction(sp.cancel(rational))
        denominator_poly = sp.Poly(denominator, *symbols)
    if len(denominator_poly.terms()) != 1:
        raise ValueError(f"not a trigonometric polynomial in {angles}: {expr}")
    ((shift, denominator_coefficient),) = denominator_poly.terms()
    terms: dict[tuple[int, ...], sp.Expr] = {}
    for powers, coefficient in sp.Poly(sp.expand(numerator), *symbols).terms():
        k = tuple(power - offset for power, offset in zip(powers, shift, strict=True))
        terms[k] = terms.get(k, 0) + coefficient / denominator_coefficient
    result = sp.Integer(0)
    done: set[tuple[int, ...]] = set()
    for k in sorted(terms, key=lambda ks: (sum(map(abs, ks)), ks)):
        if k in done:
            continue
        minus = tuple(-component for component in k)
        done |= {k, minus}
        if not any(k):
            result += canonical_coefficient(terms[k])
            continue
        if next(component for component in k if component) < 0:
            k, minus = minus, k
        plus_coefficient, minus_coefficient = terms.get(k, 0), terms.get(minus, 0)
        argument = sum(
            sp.Rational(component, z[x][1]) * x for component, x in zip(k, angles, strict=True)
        )
        cosine = canonical_coefficient(plus_coefficient + minus_coefficient)
        sine = canonical_coefficient(sp.I * (plus_coefficient - minus_coefficient))
        result += cosine * sp.cos(argument) + sine * sp.sin(argument)
    return result


__all__ = [
    "angle_symbols",
    "to_laurent",
    "trig_zero",
    "trig_equal",
    "fourier_form",
    "canonical_coefficient",
]
