"""Analytic theory of Karimi & Barrat: Oseen tensor, Eshelby fields, yield perturbation, angles.

Symbolic derivations live in the submodules (``oseen``, ``eshelby_fourier``, ``fourier_inverse``,
``far_field``, ``yield_function``, ``slip_line``, ``angles``, chained in ``derivation``). The public
numeric API below is fast numpy; angles are in degrees at this boundary and radians inside.

The names below, and the submodules as attributes (``mcepm.theory.angles``), are imported on
first use (PEP 562): importing a numpy-only module (``mcepm.theory.arguments``,
``mcepm.theory.far_field_numeric``) does not import sympy through this file.
"""

from typing import TYPE_CHECKING

from mcepm.common.lazy import lazy_exports

if TYPE_CHECKING:  # the names as type checkers and IDEs see them
    from mcepm.theory.angles import theta_max, theta_mc, theta_sh
    from mcepm.theory.far_field_numeric import eshelby_far_field, yield_perturbation
    from mcepm.theory.inverse import infer_friction

_EXPORTS = {
    "theta_max": "angles",
    "theta_mc": "angles",
    "theta_sh": "angles",
    "eshelby_far_field": "far_field_numeric",
    "yield_perturbation": "far_field_numeric",
    "infer_friction": "inverse",
}
_SUBMODULES = (
    "angles",
    "arguments",
    "derivation",
    "eshelby_fourier",
    "far_field",
    "far_field_numeric",
    "fourier_inverse",
    "inverse",
    "memo",
    "misaligned_band",
    "oseen",
    "slip_line",
    "symbols",
    "trig_algebra",
    "yield_function",
)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, _SUBMODULES)

__all__ = [
    "eshelby_far_field",
    "infer_friction",
    "yield_perturbation",
    "theta_max",
    "theta_sh",
    "theta_mc",
]
