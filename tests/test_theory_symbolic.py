"""Tier 1: the symbolic derivation chain. Every check of every step must hold exactly."""

from __future__ import annotations

import pytest
import sympy as sp

from mcepm.theory import (
    angles,
    eshelby_fourier,
    far_field,
    fourier_inverse,
    inverse,
    misaligned_band,
    oseen,
    slip_line,
    yield_function,
)
from mcepm.theory.symbols import K, mu, q, theta, theta_q

CHECKS = {
    "oseen": oseen.check_oseen,
    "eshelby_fourier": eshelby_fourier.check_eshelby_fourier,
    "fourier_inverse": fourier_inverse.check_fourier_inverse,
    "far_field": far_field.check_far_field,
    "yield_function": yield_function.check_yield_function,
    "slip_line": slip_line.check_slip_line,
    "angles": angles.check_angles,
    "inverse": inverse.check_inverse,
    "misaligned_band": misaligned_band.check_misaligned_band,
}


@pytest.mark.parametrize("module", sorted(CHECKS))
def test_every_symbolic_check_of_the_step_holds(module):
    results = CHECKS[module]()
    assert results, f"{module} ran no check"
    failed = [name for name, ok in results.items() if ok is not True]
    assert not failed, f"{module}: failed symbolic checks {failed}"


def test_oseen_times_inverse_is_identity_at_a_numeric_wave_vector():
    # Independent of the symbolic simplifier: evaluate both tensors numerically.
    values = {
        mu: sp.Rational(3, 2),
        K: sp.Rational(7, 3),
        q: sp.Rational(5, 4),
        theta_q: sp.Rational(2, 7),
    }
    inverse = oseen.to_polar(oseen.inverse_oseen_closed_form().subs(oseen.lam, K - mu))
    product = (oseen.oseen_tensor() * inverse).subs(values).evalf()
    assert max(abs(float(e)) for e in (product - sp.eye(2))) < 1e-12


def test_harmonic_transform_of_negative_order_follows_from_reality():
    # conj(f)(r) is the image of conj(F) at -r, and e^{i n theta} is odd under r -> -r for odd n:
    # image(e^{-i n theta_q}) = (-1)^n conj(image(e^{i n theta_q})).
    for n in (1, 2, 3, 4):
        positive = fourier_inverse.harmonic_transform(n)
        negative = fourier_inverse.harmonic_transform(-n)
        assert sp.simplify(negative - (-1) ** n * sp.conjugate(positive)) == 0


def test_harmonic_coefficients_reject_non_trigonometric_input():
    with pytest.raises(ValueError, match="theta_q"):
        fourier_inverse.harmonic_coefficients(sp.cos(sp.sqrt(theta_q)))


def test_far_field_from_q_of_isotropic_constant_is_zero():
    assert fourier_inverse.far_field_from_q(sp.Integer(7)) == 0


def test_derived_shear_sigma_has_four_fold_and_pressure_two_fold_symmetry():
    dp, dsigma, _ = far_field.shear_far_field(0)
    harmonics_p = fourier_inverse.harmonic_coefficients(dp, theta)
    harmonics_s = fourier_inverse.harmonic_coefficients(dsigma, theta)
    assert set(harmonics_p) == {-2, 2}
    assert set(harmonics_s) == {-4, 4}
