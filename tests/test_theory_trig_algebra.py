"""Exact trigonometric algebra (mcepm.theory.trig_algebra): the zero test and the canonical real
Fourier form, against known identities and on random trigonometric polynomials."""

from __future__ import annotations

import math

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.theory.trig_algebra import angle_symbols, fourier_form, trig_equal, trig_zero
from tests.strategies import trig_polynomial_terms

x, y = sp.symbols("x y", real=True)
tau = sp.Symbol("tau", positive=True)
kappa = sp.Symbol("kappa", positive=True)


def _polynomial(terms):
    """``sum c f(k1 x) g(k2 y)`` of :data:`tests.strategies.trig_polynomial_terms`, times kappa
    (a symbolic coefficient the Fourier form must carry through)."""
    functions = ((sp.cos, sp.cos), (sp.cos, sp.sin), (sp.sin, sp.cos), (sp.sin, sp.sin))
    return kappa * sum(
        c * functions[kind][0](k1 * x) * functions[kind][1](k2 * y) for c, k1, k2, kind in terms
    )


def test_known_identities_are_zero_and_non_identities_are_not():
    assert trig_zero(sp.cos(x) ** 2 + sp.sin(x) ** 2 - 1)
    assert trig_zero(
        sp.cos(2 * x - 2 * y) - sp.cos(2 * x) * sp.cos(2 * y) - sp.sin(2 * x) * sp.sin(2 * y)
    )
    assert trig_zero(sp.cos(x / 2) ** 2 - (1 + sp.cos(x)) / 2)  # half angles: z = exp(i x / 2)
    assert trig_zero(sp.sqrt(tau**2 * sp.cos(2 * y) ** 2 + tau**2 * sp.sin(2 * y) ** 2) - tau)
    assert not trig_zero(sp.cos(x) ** 2 - sp.sin(x) ** 2 - 1)
    assert not trig_zero(sp.cos(2 * x - 2 * y) - sp.cos(2 * x + 2 * y))
    assert trig_equal(sp.sin(3 * x), 3 * sp.sin(x) - 4 * sp.sin(x) ** 3)


def test_expressions_beyond_the_substitution_fall_back_to_simplify():
    # x outside every trigonometric function: the Laurent form cannot represent it
    assert trig_zero(x * (sp.cos(x) ** 2 + sp.sin(x) ** 2) - x)
    assert not trig_zero(x * sp.cos(x) ** 2 - x)


def test_fourier_form_is_the_canonical_real_form():
    assert fourier_form(sp.cos(x) ** 2, (x,)) == sp.Rational(1, 2) + sp.cos(2 * x) / 2
    assert fourier_form(sp.cos(x) * sp.cos(y) + sp.sin(x) * sp.sin(y), (x, y)) == sp.cos(x - y)
    assert fourier_form(2 * sp.sin(x) * sp.cos(x), (x,)) == sp.sin(2 * x)
    # angles not chosen stay opaque coefficients
    assert fourier_form(sp.sin(y) * sp.cos(x) ** 2, (x,)) == (
        sp.sin(y) / 2 + sp.sin(y) * sp.cos(2 * x) / 2
    )
    # a rational coefficient with a common factor is cancelled and factored
    assert fourier_form((kappa**2 - 1) / (kappa - 1) * sp.cos(x), (x,)) == (kappa + 1) * sp.cos(x)


def test_fourier_form_rejects_what_is_not_a_trigonometric_polynomial():
    with pytest.raises(ValueError, match="trigonometric polynomial"):
        fourier_form(x * sp.cos(x), (x,))
    with pytest.raises(ValueError, match="trigonometric polynomial"):
        fourier_form(1 / (2 + sp.cos(x)), (x,))


def test_angle_symbols_are_the_arguments_of_trigonometric_functions():
    assert angle_symbols(tau * sp.cos(2 * x - y) + sp.exp(sp.I * x) + sp.exp(tau)) == (x, y)


@settings(max_examples=40, deadline=None)
@given(trig_polynomial_terms, st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_fourier_form_equals_its_input(terms, x_value, y_value):
    expr = _polynomial(terms)
    form = fourier_form(expr, (x, y))
    assert trig_zero(expr - form)
    values = {x: x_value, y: y_value, kappa: 1.7}
    assert math.isclose(
        float(form.subs(values)), float(expr.subs(values)), rel_tol=1e-12, abs_tol=1e-12
    )
    # every term of the form is one harmonic: a coefficient times cos or sin of k1 x + k2 y
    for term in sp.Add.make_args(form):
        assert len(term.atoms(sp.cos, sp.sin)) <= 1


@settings(max_examples=10, deadline=None)
@given(trig_polynomial_terms, st.integers(5, 7))
def test_a_missing_harmonic_is_never_zero(terms, harmonic):
    expr = _polynomial(terms)
    assert not trig_zero(expr - fourier_form(expr, (x, y)) + sp.cos(harmonic * x))
