"""Preparation of the initial state: random stresses around ``-p I`` by random eigenstrains.

Rule (ours; the paper says only "random stresses assigned to each block followed by an equilibration
within a purely elastic framework"): every element draws Gaussian eigenstrain components
``e_xx, e_yy, e_xy`` of standard deviation ``stress_spread / (2 mu)``; their area-weighted mean is
removed (so the macroscopic stress is exactly the confinement ``-p I``); the field is equilibrated
by one solve. Elements at or above yield (``f_y >= 0``) have their eigenstrain halved, and the
procedure repeats until no element is at yield: no plastic event happens during preparation. If
offenders remain after :data:`LOCAL_HALVINGS` rounds (an element weaker than the stress its
neighbours impose, e.g. at phi = 0 where the strength is only ``c cos(phi)``), the whole field is
halved instead, which always terminates for ``p >= 0`` (the homogeneous state ``-p I`` is below
yield). Runs that needed no global halving are unchanged by this fallback.
Cohesions are drawn first, then the eigenstrains, from the run's generator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcepm.sim.material import draw_cohesion, yield_function
from mcepm.sim.model import Model, ModelState

LOCAL_HALVINGS = 20
MAX_HALVINGS = 80


@dataclass(frozen=True)
class PreparationReport:
    """What :func:`prepare_with_report` did: ``halvings`` ``(n_el,)`` the local halvings of each
    element's eigenstrain, ``global_halvings`` those of the whole field, ``rounds`` the
    equilibrations (the last one found no element at yield)."""

    halvings: np.ndarray
    global_halvings: int
    rounds: int


def prepare(model: Model, rng: np.random.Generator) -> ModelState:
    """Equilibrated, sub-yield initial :class:`ModelState` at zero shear strain."""
    return prepare_with_report(model, rng)[0]


def prepare_with_report(
    model: Model, rng: np.random.Generator
) -> tuple[ModelState, PreparationReport]:
    """:func:`prepare` and its :class:`PreparationReport` (the same state, bit for bit)."""
    parameters = model.parameters
    material = parameters.material
    n_el = model.n_el
    cohesion = draw_cohesion(rng, n_el, material)
    eigenstrain = rng.normal(
        0.0, parameters.preparation.stress_spread / (2.0 * material.mu), size=(3, n_el)
    )
    eigenstrain[2] *= 2.0  # Voigt engineering shear 2 e_xy
    halvings = np.zeros(n_el, dtype=np.int64)
    global_halvings = 0
    for round_index in range(MAX_HALVINGS):
        eigenstrain -= (eigenstrain @ model.areas / model.total_area)[:, None]
        stress = model.exact_stress(0.0, eigenstrain)
        at_yield = yield_function(stress, cohesion, material) >= 0.0
        if not at_yield.any():
            break
        if round_index < LOCAL_HALVINGS:
            eigenstrain[:, at_yield] *= 0.5
            halvings[at_yield] += 1
        else:
            eigenstrain *= 0.5
            global_halvings += 1
    else:
        raise RuntimeError(
            f"preparation: {int(at_yield.sum())} elements still at yield after "
            f"{MAX_HALVINGS} halvings; reduce preparation.stress_spread"
        )
    zeros = np.zeros(n_el)
    state = ModelState(
        strain=0.0,
        time=0.0,
        substep=0,
        avalanche=0,
        eigenstrain=eigenstrain,
        stress=stress,
        cohesion=cohesion,
        active=np.zeros(n_el, dtype=bool),
        tau_yield=zeros,
        tau_final=zeros,
        tension=np.zeros(n_el, dtype=bool),
        plastic_strain=zeros,
        event_count=np.zeros(n_el, dtype=np.int64),
        far_pending=None if model.near_field is None else np.zeros((3, n_el)),
    )
    return state, PreparationReport(halvings, global_halvings, round_index + 1)
