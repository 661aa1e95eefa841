"""Per-element Mohr-Coulomb material: strength, yield function, and the random draws of an event.

Yield function (paper, eq. for f_y): ``f_y = tau_m - S`` with ``tau_m = sqrt(sigma^2 + sigma_xy^2)``
and the Mohr-Coulomb strength ``S = p sin(phi) + c cos(phi)``.

**Tension rule (ours; the paper is silent).** In tension (``p < 0``) the friction term is dropped:
``S = c cos(phi)``. ``S`` is then continuous at ``p = 0`` and never below ``c cos(phi) > 0``, so an
element always has a finite strength and avalanches terminate (each event lowers ``tau_m`` by the
factor ``1 - delta``). Flooring the full Mohr-Coulomb strength at 0 instead leaves ~1% of elements
with zero strength after the peak; in a prototype they re-yielded on the long-range noise of almost
every sub-step and made 95-97% of all events (design notes), so event statistics would measure the
cut-off, not the model. Events that start with ``p < 0`` are flagged as *tension events* in the
event log so analyses can include or exclude them.

Cohesions are exponential with mean ``cohesion_mean``; an element draws a new cohesion each time an
event ends (paper: "draws a new c"). Stress drops ``delta`` are uniform in
``stress_drop +- stress_drop_spread``.
"""

from __future__ import annotations

import numpy as np

from mcepm.sim.parameters import MaterialParameters


def stress_invariants(stress):
    """``(p, sigma, sigma_xy, tau_m)`` of component-major Voigt stresses ``(3, n)`` -> each
    ``(n,)``."""
    s_xx, s_yy, s_xy = stress
    sigma = 0.5 * (s_xx - s_yy)
    return -0.5 * (s_xx + s_yy), sigma, s_xy, np.sqrt(sigma * sigma + s_xy * s_xy)


def strength(pressure, cohesion, material: MaterialParameters):
    """Mohr-Coulomb strength with the tension rule: ``p sin(phi) + c cos(phi)``, friction dropped
    for ``p < 0``. Arrays broadcast; returns the same shape."""
    friction = np.sin(material.phi) * np.maximum(pressure, 0.0)
    return friction + np.cos(material.phi) * cohesion


def yield_function(stress, cohesion, material: MaterialParameters):
    """``f_y = tau_m - S`` per element, shape ``(n,)``, for Voigt stresses ``(3, n)``."""
    pressure, _, _, tau_m = stress_invariants(stress)
    return tau_m - strength(pressure, cohesion, material)


def draw_cohesion(rng: np.random.Generator, size, material: MaterialParameters):
    """Exponential cohesions with mean ``cohesion_mean``, shape ``size``."""
    return rng.exponential(material.cohesion_mean, size=size)


def draw_stress_drop(rng: np.random.Generator, size, material: MaterialParameters):
    """Relative stress drops ``delta``, shape ``size``: uniform in ``stress_drop +- spread`` (no
    draw, and no consumption of random numbers, when the spread is 0)."""
    if material.stress_drop_spread == 0.0:
        return np.full(size, material.stress_drop)
    return rng.uniform(
        material.stress_drop - material.stress_drop_spread,
        material.stress_drop + material.stress_drop_spread,
        size=size,
    )
