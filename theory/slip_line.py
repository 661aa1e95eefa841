"""Slip-line (line-source) response: eq:effSource -> eq:pressSigma (sec:MFSlipLineAnalysis).

A band idealised as transformations evenly spread on a line through the origin with direction
``n = (cos alpha, sin alpha)`` has the source density ``eps0 * lambda * delta(r . n_perp)``
(``lambda = N a^d`` per unit length). Its Fourier transform (eq:effSource) is
``eps0 lambda int ds e^{-i s (q.n)} = 2 pi eps0 lambda delta(q . n)``: the q-space source lives on
the line ``q _|_ n``, i.e. at wave-vector angle ``theta_q = alpha + pi/2``
(:func:`line_source_fourier`).
The q-space response kernels ``G(theta_q)`` of :mod:`mcepm.theory.eshelby_fourier` depend on the
angle only and have period ``pi``, so the response is ``G(alpha + pi/2)`` times the same line
source: the stress changes are confined to the line (eq:pressSigma), with line amplitudes
``dp = A cos 2alpha``, ``dsigma = 2 mu eps_star - A (1 + cos 4alpha)/2`` per unit source (shear) and
``dsigma = -mu eps_v cos 2alpha / (1 + mu/K)`` (dilation). Following the paper the stresses are
those of ``C:eps(u)``; the total stress inside the line differs by the alpha-independent
``-C:eps0``.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from mcepm.theory.eshelby_fourier import dilation_fields_q, shear_fields_q
from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import K, alpha, area, eps_star, eps_v, mu, shear_amplitude, theta_q
from mcepm.theory.trig_algebra import angle_symbols, fourier_form, trig_equal

_s = sp.Symbol("s", real=True)
_k = sp.Symbol("k", real=True)


def line_source_fourier() -> dict[str, sp.Expr]:
    """``int_{-oo}^{oo} e^{-i k s} ds = 2 pi delta(k)`` (``s`` along the line, ``k = q . n``),
    derived.

    Abel-regularised: ``D_eta(k) = int e^{-i k s - eta |s|} ds = 2 eta / (eta^2 + k^2)``. Returns
    ``D_eta``, its total weight ``int D_eta dk`` (``2 pi`` for every ``eta > 0``) and its limit at
    ``k != 0`` (zero): a nascent delta function of weight ``2 pi``.
    """
    eta = sp.Symbol("eta", positive=True)
    k_nonzero = sp.Symbol("k_0", positive=True)
    half = sp.integrate(sp.exp(-sp.I * _k * _s - eta * _s), (_s, 0, sp.oo), conds="none")
    regularised = sp.simplify(half + sp.conjugate(half))  # the s < 0 half is the complex conjugate
    return {
        "regularised": regularised,
        "weight": sp.simplify(sp.integrate(regularised, (_k, -sp.oo, sp.oo))),
        "limit_off_zero": sp.limit(regularised.subs(_k, k_nonzero), eta, 0, "+"),
    }


@lru_cache(maxsize=None)
def line_response(shear_axis=0) -> tuple[sp.Expr, sp.Expr, sp.Expr]:
    """Line amplitudes ``(dp, dsigma, dsigma_xy)`` of a line of shear plus dilation transformations.

    ``G(theta_q = alpha + pi/2)`` summed over the shear kernels (axis ``shear_axis``; the paper's
    aligned line is ``0``) and the dilation kernels; per unit source strength ``area``
    (eq:pressSigma).
    """
    kernels = [s + v for s, v in zip(shear_fields_q(shear_axis), dilation_fields_q(), strict=True)]
    return tuple(
        fourier_form(e, angle_symbols(e))
        for e in (g.subs(theta_q, alpha + sp.pi / 2) for g in kernels)
    )


def paper_line_response() -> tuple[sp.Expr, sp.Expr]:
    """eq:pressSigma as printed (shear only): ``(dp, dsigma)`` line amplitudes per unit ``area``."""
    return (
        shear_amplitude * sp.cos(2 * alpha) * area,
        (2 * mu * eps_star - shear_amplitude * (1 + sp.cos(4 * alpha)) / 2) * area,
    )


@derived_once
def check_slip_line() -> dict[str, bool]:
    """Line FT is ``2 pi delta``; the kernels are pi-periodic; shear part equals eq:pressSigma;
    the dilation part adds ``-mu eps_v cos 2alpha/(1 + mu/K)`` to ``dsigma``."""
    line_fourier = line_source_fourier()
    kernels = [s + v for s, v in zip(shear_fields_q(0), dilation_fields_q(), strict=True)]
    periodic = all(
        trig_equal(g.subs(theta_q, alpha + sp.pi / 2), g.subs(theta_q, alpha - sp.pi / 2))
        for g in kernels
    )
    dp_line, dsigma_line, _ = line_response()
    dp_paper, dsigma_paper = paper_line_response()
    shear_only = {eps_v: 0}
    dilation_sigma = dsigma_line - dsigma_line.subs(shear_only)
    return {
        "line_fourier_is_2pi_delta": line_fourier["weight"] == 2 * sp.pi
        and line_fourier["limit_off_zero"] == 0,
        "kernels_pi_periodic": periodic,
        "pressure_matches_eq_pressSigma": trig_equal(dp_line.subs(shear_only), dp_paper),
        "sigma_matches_eq_pressSigma": trig_equal(dsigma_line.subs(shear_only), dsigma_paper),
        "dilation_sigma_is_two_fold": trig_equal(
            dilation_sigma, -mu * eps_v * sp.cos(2 * alpha) * area / (1 + mu / K)
        ),
    }
