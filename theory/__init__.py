"""Analytic theory of Karimi & Barrat: Oseen tensor, Eshelby fields, yield perturbation, angles.

Public numeric API (angles in degrees at this boundary, radians inside):
:func:`eshelby_far_field`, :func:`yield_perturbation`, and (see :mod:`mcepm.theory.angles`)
:func:`theta_max`, :func:`theta_sh`, :func:`theta_mc`.
"""
from mcepm.theory.far_field_numeric import eshelby_far_field, yield_perturbation

__all__ = ["eshelby_far_field", "yield_perturbation"]
