"""Pure step functions of the elasto-plastic dynamics: ``(model, state[, rng]) -> state``.

**Plastic event** (paper, "Simulation Details"; rules where the paper is silent are ours). An element
with ``f_y >= 0`` turns plastic: it records ``tau_yield = tau_m`` and its target
``tau_final = (1 - delta) tau_yield``. While plastic, its plastic strain grows along its *current*
deviatoric stress direction ``N = [[cos 2w, sin 2w], [sin 2w, -cos 2w]]`` (``tan 2w = sigma_xy/sigma``)
at the rate ``d eps_p / dt = (tau_m - tau_final) / (2 mu tau_pl)`` (explicit Euler, synchronous
sub-step ``dt``; ``tau_pl = 1``). The plastic strain is isochoric, so the stress path is
perpendicular to the p axis up to the element's own geometry: a triangle's self-response to a
deviatoric eigenstrain is not purely deviatoric (``|dp|/|dtau_m|`` is 0.07 on average, at most 0.3,
on an n = 24 mesh), unlike the continuum's circular inclusion. With dilatancy ``d`` the increment also carries ``eps_v = 2 d |d eps_p|`` (eigenstrain
``(eps_v/2) I``). The exponential relaxation never reaches its target exactly, so an event ends when
``tau_m <= tau_final + relaxation_tolerance (tau_yield - tau_final)``; the element is then elastic
and draws a new cohesion (and may yield again at once if that cohesion is too small).

**Elasticity** is instantaneous: after every sub-step the stress field is in equilibrium with the
eigenstrains, evaluated incrementally (:class:`mcepm.sim.response.StressResponse`) and recomputed
exactly by a full solve every ``resolve_interval`` sub-steps.

**Loading** along the linear path ``E(eps)`` shifts all stresses uniformly. With no plastic element
the response is linear, and :func:`strain_to_next_yield` solves, per element, the quadratic
``|tau(eps + x)|^2 = S^2`` for the smallest ``x >= 0`` (the strength ``S`` does not change: the
loading is area preserving, so ``p`` is constant).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcepm.sim.material import draw_cohesion, draw_stress_drop, strength, stress_invariants
from mcepm.sim.model import Model, ModelState


@dataclass(frozen=True)
class SubstepRecord:
    """What one relaxation sub-step did: elements ``(k,)`` with plastic increments ``d_eps_p (k,)``
    and whether each one's event is a tension event ``(k,)``; the elements whose events ended
    ``(m,)`` and started ``(j,)`` at the end of the sub-step."""

    elements: np.ndarray
    d_eps_p: np.ndarray
    tension: np.ndarray
    started: np.ndarray
    ended: np.ndarray


def yield_margin(model: Model, state: ModelState) -> np.ndarray:
    """``f_y = tau_m - S`` of every element, shape ``(n_el,)``."""
    pressure, _, _, tau_m = stress_invariants(state.stress)
    return tau_m - strength(pressure, state.cohesion, model.parameters.material)


def strain_to_next_yield(model: Model, state: ModelState) -> tuple[float, int]:
    """Smallest strain increment ``x >= 0`` that brings an elastic element to ``f_y = 0``, and that
    element. Uses the stable root ``x = -C / (B + sqrt(B^2 - A C))`` of ``A x^2 + 2 B x + C = 0``
    with ``A = |d tau/d eps|^2``, ``B = tau . d tau/d eps``, ``C = tau_m^2 - S^2 (< 0 below yield)``.
    """
    pressure, sigma, sigma_xy, tau_m = stress_invariants(state.stress)
    rate = model.stress_per_strain
    d_sigma, d_sigma_xy = 0.5 * (rate[0] - rate[1]), rate[2]
    a = d_sigma * d_sigma + d_sigma_xy * d_sigma_xy
    b = sigma * d_sigma + sigma_xy * d_sigma_xy
    c = tau_m * tau_m - strength(pressure, state.cohesion, model.parameters.material) ** 2
    increment = np.where(c < 0.0, -c / (b + np.sqrt(np.maximum(b * b - a * c, 0.0))), 0.0)
    increment = np.where(state.active, np.inf, increment)
    element = int(np.argmin(increment))
    return float(increment[element]), element


def load(model: Model, state: ModelState, d_strain: float) -> ModelState:
    """Advance the macroscopic shear strain by ``d_strain`` (uniform stress shift, no solve)."""
    stress = state.stress + d_strain * model.stress_per_strain[:, None]
    return state.replace(strain=state.strain + d_strain, stress=stress)


def activate(model: Model, state: ModelState, elements: np.ndarray,
             rng: np.random.Generator) -> ModelState:
    """Start events in ``elements`` (sorted ``(k,)``): record ``tau_yield``, draw ``delta``."""
    if elements.size == 0:
        return state
    pressure, _, _, tau_m = stress_invariants(state.stress[:, elements])
    delta = draw_stress_drop(rng, elements.size, model.parameters.material)
    active, tau_yield, tau_final, tension = (state.active.copy(), state.tau_yield.copy(),
                                             state.tau_final.copy(), state.tension.copy())
    active[elements] = True
    tau_yield[elements] = tau_m
    tau_final[elements] = (1.0 - delta) * tau_m
    tension[elements] = pressure < 0.0
    return state.replace(active=active, tau_yield=tau_yield, tau_final=tau_final, tension=tension)


def plastic_increment(model: Model, state: ModelState, elements: np.ndarray):
    """Voigt eigenstrain increments ``(3, k)`` and ``d eps_p (k,)`` of one sub-step of ``elements``."""
    parameters = model.parameters
    _, sigma, sigma_xy, tau_m = stress_invariants(state.stress[:, elements])
    gap = np.maximum(tau_m - state.tau_final[elements], 0.0)
    d_eps_p = gap * parameters.dynamics.dt / (2.0 * parameters.material.mu)
    safe_tau = np.where(tau_m > 0.0, tau_m, 1.0)
    cos_2w, sin_2w = sigma / safe_tau, sigma_xy / safe_tau
    half_volumetric = parameters.material.dilatancy * d_eps_p  # eps_v / 2 = d |d eps_p|
    increment = np.stack([d_eps_p * cos_2w + half_volumetric, -d_eps_p * cos_2w + half_volumetric,
                          2.0 * d_eps_p * sin_2w])
    return increment, d_eps_p


def relax_substep(model: Model, state: ModelState,
                  rng: np.random.Generator) -> tuple[ModelState, SubstepRecord]:
    """One synchronous sub-step at fixed macroscopic strain: plastic increments of every active
    element, equilibrium, end of finished events (new cohesion), start of new events."""
    parameters = model.parameters
    dynamics = parameters.dynamics
    elements = np.flatnonzero(state.active)
    increment, d_eps_p = plastic_increment(model, state, elements)
    eigenstrain = state.eigenstrain.copy()
    eigenstrain[:, elements] += increment
    substep = state.substep + 1
    if substep % dynamics.resolve_interval == 0:
        stress = model.exact_stress(state.strain, eigenstrain)
    else:
        stress = state.stress + model.response.apply(elements, increment,
                                                      max_sparse=dynamics.incremental_max_active)
    plastic_strain = state.plastic_strain.copy()
    plastic_strain[elements] += d_eps_p
    pressure, _, _, tau_m = stress_invariants(stress)
    tau_final = state.tau_final[elements]
    threshold = tau_final + dynamics.relaxation_tolerance * (state.tau_yield[elements] - tau_final)
    ended = elements[tau_m[elements] <= threshold]
    cohesion, active, event_count = state.cohesion, state.active, state.event_count
    if ended.size:
        cohesion, active, event_count = cohesion.copy(), active.copy(), event_count.copy()
        cohesion[ended] = draw_cohesion(rng, ended.size, parameters.material)
        active[ended] = False
        event_count[ended] += 1
    record_tension = state.tension[elements]
    state = state.replace(time=state.time + dynamics.dt, substep=substep, eigenstrain=eigenstrain,
                          stress=stress, cohesion=cohesion, active=active,
                          plastic_strain=plastic_strain, event_count=event_count)
    margin = tau_m - strength(pressure, cohesion, parameters.material)
    started = np.flatnonzero(~active & (margin >= 0.0))
    state = activate(model, state, started, rng)
    return state, SubstepRecord(elements, d_eps_p, record_tension, started, ended)
