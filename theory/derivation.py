"""The derivation chain printed by ``mcepm theory derive``: each step's result and its checks.

Steps follow the paper: Oseen tensor (appendix) -> q-space Eshelby fields -> real-space far fields
(exact 1/pi) -> yield-function perturbation -> slip-line response -> theta_max, theta_sh, theta_MC,
and our extension beyond the paper: theta_sh of a line of transformations misaligned by psi.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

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
from mcepm.theory.memo import derived_once
from mcepm.theory.symbols import psi


@dataclass(frozen=True)
class DerivationStep:
    """One step: ``title`` (with the paper's equation labels), named results, and named checks."""

    title: str
    results: dict[str, sp.Basic] = field(default_factory=dict)
    checks: dict[str, bool] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        """True when every check of this step holds."""
        return all(self.checks.values())


def _oseen_step() -> DerivationStep:
    return DerivationStep(
        "Oseen tensor of a compressible 2D medium (eq:forceBalanceQ, eq:lame -> eq:oseen)",
        {
            "O^-1 (force balance + Hooke)": oseen.inverse_oseen_from_force_balance(),
            "O (symbolic inverse, K = lambda + mu)": oseen.oseen_tensor(),
        },
        oseen.check_oseen(),
    )


def _fourier_fields_step() -> DerivationStep:
    shear = eshelby_fourier.shear_fields_q(0)
    dilation = eshelby_fourier.dilation_fields_q()
    rotated = eshelby_fourier.shear_fields_q(psi)
    names = ("dp_hat", "dsigma_hat", "dsigma_xy_hat")
    results = {f"shear {n}": e for n, e in zip(names, shear, strict=True)}
    results.update({f"dilation {n}": e for n, e in zip(names, dilation, strict=True)})
    results.update({f"shear rotated by psi {n}": e for n, e in zip(names, rotated, strict=True)})
    return DerivationStep(
        "Eshelby fields in q-space, u = O f (eq:effectiveFourier, eq:displacement)",
        results,
        eshelby_fourier.check_eshelby_fourier(),
    )


def _inverse_transform_step() -> DerivationStep:
    return DerivationStep(
        "Inverse Fourier transform of angular harmonics "
        "(Jacobi-Anger + regularised Hankel integral)",
        {f"exp(i {n} theta_q) ->": fourier_inverse.harmonic_transform(n) for n in (1, 2, 3, 4)},
        fourier_inverse.check_fourier_inverse(),
    )


def _far_field_step() -> DerivationStep:
    names = ("dp", "dsigma", "dsigma_xy")
    results = {f"shear {n}": e for n, e in zip(names, far_field.shear_far_field(psi), strict=True)}
    results.update(
        {f"dilation {n}": e for n, e in zip(names, far_field.dilation_far_field(), strict=True)}
    )
    return DerivationStep(
        "Real-space far field r >> a (exact prefactor; the paper drops 1/pi)",
        results,
        far_field.check_far_field(),
    )


def _yield_step() -> DerivationStep:
    return DerivationStep(
        "Yield-function perturbation delta f_y (eq. for delta f_y)",
        {
            "delta f_y (linear, background axis omega)": yield_function.yield_perturbation_linear(),
            "delta f_y far field, aligned, "
            "with dilation d": yield_function.far_field_yield_perturbation(0, 0),
        },
        yield_function.check_yield_function(),
    )


def _slip_line_step() -> DerivationStep:
    names = ("dp", "dsigma", "dsigma_xy")
    return DerivationStep(
        "Slip-line response (eq:effSource -> eq:pressSigma)",
        {f"line {n}": e for n, e in zip(names, slip_line.line_response(), strict=True)},
        slip_line.check_slip_line(),
    )


def _angles_step() -> DerivationStep:
    t_max, t_sh, t_mc = (
        angles.derive_theta_max(),
        angles.derive_theta_sh(),
        angles.derive_theta_mc(),
    )
    return DerivationStep(
        "Angles: theta_max (eq:thetaMaxDist/eq:thetaMaxDilt), "
        "theta_sh (eq:thetaSH/eq:thetaSHDilt), theta_MC; s = sin(phi) + eps_v/(2 eps*)",
        {
            "delta f_y(theta) as P(cos 2theta)": t_max["polynomial"],
            "cos 2theta_max": t_max["cos_2theta"],
            "d2/dtheta2 at theta_max": t_max["second_derivative"],
            "theta_max, small phi (d = 0)": t_max["series_small_phi"],
            "slip line delta f_y(alpha) as P(cos 2alpha)": t_sh["polynomial"],
            "cos 2theta_sh": t_sh["cos_2theta"],
            "d2/dalpha2 at theta_sh": t_sh["second_derivative"],
            "theta_sh, small phi (d = 0)": t_sh["series_small_phi"],
            "theta_MC": t_mc["band_angle"],
        },
        angles.check_angles(),
    )


def _misaligned_band_step() -> DerivationStep:
    return DerivationStep(
        "Beyond the paper: slip line of transformations rotated by psi, aligned background "
        "(theory/misaligned_band.py)",
        {"delta f_y(alpha) / (A a^2)": misaligned_band.misaligned_line_profile()},
        misaligned_band.check_misaligned_band(),
    )


def _inverse_step() -> DerivationStep:
    results = inverse.derive_inverse()
    return DerivationStep(
        "The inverse problem: s = sin(phi) + d from the angles, and cos 2theta_sh = 2 cos "
        "2theta_max for every phi and d (eq:thetaMaxDilt, eq:thetaSHDilt; theory/inverse.py)",
        {name.replace("_", " "): expression for name, expression in results.items()},
        inverse.check_inverse(),
    )


#: Step builders in the order of the derivation.
STEPS: tuple[Callable[[], DerivationStep], ...] = (
    _oseen_step,
    _fourier_fields_step,
    _inverse_transform_step,
    _far_field_step,
    _yield_step,
    _slip_line_step,
    _angles_step,
    _inverse_step,
    _misaligned_band_step,
)


@derived_once
def derivation_chain() -> list[DerivationStep]:
    """Run every step of the derivation (seconds of sympy, ``benchmarks/bench_derive.py``; once
    per process: later calls
    get a copy of the list, e.g. ``mcepm theory derive --latex`` after a plain ``derive``) and
    return them in order."""
    return [build() for build in STEPS]


def format_step(step: DerivationStep, *, latex: bool = False) -> str:
    """Human-readable (sympy pretty) or LaTeX rendering of one step with its check marks."""
    lines = [f"== {step.title}"]
    for name, expression in step.results.items():
        if latex:
            lines.append(f"% {name}\n\\[ {sp.latex(expression)} \\]")
        else:
            lines.append(f"{name}:\n{sp.pretty(expression, use_unicode=False)}")
    for name, ok in step.checks.items():
        lines.append(f"  [{'ok' if ok else 'FAILED'}] {name}")
    return "\n".join(lines)


__all__ = ["DerivationStep", "STEPS", "derivation_chain", "format_step"]
