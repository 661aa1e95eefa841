"""Analytic theory of Karimi & Barrat: Oseen tensor, Eshelby fields, yield perturbation, angles.

Symbolic derivations live in the submodules (``oseen``, ``eshelby_fourier``, ``fourier_inverse``,
``far_field``, ``yield_function``, ``slip_line``, ``angles``, chained in ``derivation``). The public
numeric API below is fast numpy; angles are in degrees at this boundary and radians inside.
"""

from mcepm.theory.angles import theta_max, theta_mc, theta_sh
from mcepm.theory.far_field_numeric import eshelby_far_field, yield_perturbation
from mcepm.theory.inverse import infer_friction

__all__ = [
    "eshelby_far_field",
    "infer_friction",
    "yield_perturbation",
    "theta_max",
    "theta_sh",
    "theta_mc",
]
