"""Step functions of the elasto-plastic dynamics: pure ``(model, state[, rng]) -> state`` and the
``*_in_place`` versions that the run loop applies to a :class:`~mcepm.sim.model.WorkingState` (the
same arithmetic; the pure ones copy the state first). The per-element loops are in
:mod:`mcepm.sim.kernels`.

**Plastic event** (paper, "Simulation Details"; rules where the paper is silent are ours). An
element with ``f_y >= 0`` turns plastic: it records ``tau_yield = tau_m`` and its target
``tau_final = (1 - delta) tau_yield``. While plastic, its plastic strain grows along its *current*
deviatoric stress direction ``N = [[cos 2w, sin 2w], [sin 2w, -cos 2w]]``
(``tan 2w = sigma_xy/sigma``) at the rate ``d eps_p / dt = (tau_m - tau_final) / (2 mu tau_pl)``
(explicit Euler, synchronous sub-step ``dt``; ``tau_pl = 1``). The plastic strain is isochoric, so
the stress path is perpendicular to the p axis up to the element's own geometry: a triangle's
self-response to a deviatoric eigenstrain is not purely deviatoric (``|dp|/|dtau_m|`` is 0.07 on
average, at most 0.3, on an n = 24 mesh), unlike the continuum's circular inclusion. With dilatancy
``d`` the increment also carries ``eps_v = 2 d |d eps_p|`` (eigenstrain ``(eps_v/2) I``). The
exponential relaxation never reaches its target exactly, so an event ends when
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

from mcepm.sim import kernels
from mcepm.sim.material import draw_cohesion, draw_stress_drop, strength, stress_invariants
from mcepm.sim.model import Model, ModelState, WorkingState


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


def yield_margin(model: Model, state: ModelState | WorkingState) -> np.ndarray:
    """``f_y = tau_m - S`` of every element, shape ``(n_el,)``."""
    pressure, _, _, tau_m = stress_invariants(state.stress)
    return tau_m - strength(pressure, state.cohesion, model.parameters.material)


def _friction(model: Model) -> tuple[float, float]:
    phi = model.parameters.material.phi
    return float(np.sin(phi)), float(np.cos(phi))


def strain_to_next_yield(model: Model, state: ModelState | WorkingState) -> tuple[float, int]:
    """Smallest strain increment ``x >= 0`` that brings an elastic element to ``f_y = 0``, and that
    element. Biaxial sample: :func:`mcepm.sim.kernels.strain_to_next_yield_general` (the
    pressure changes along the path). Periodic cell: the stable root
    ``x = -C / (B + sqrt(B^2 - A C))`` of ``A x^2 + 2 B x + C = 0`` with ``A = |d tau/d eps|^2``,
    ``B = tau . d tau/d eps``, ``C = tau_m^2 - S^2 (< 0 below yield)``.
    """
    if model.biaxial:  # the loading raises the pressure: the strength moves too
        return kernels.strain_to_next_yield_general(
            state.stress, state.cohesion, state.active, model.loading_rate, *_friction(model)
        )
    rate = model.stress_per_strain
    return kernels.strain_to_next_yield(
        state.stress,
        state.cohesion,
        state.active,
        0.5 * (rate[0] - rate[1]),
        rate[2],
        *_friction(model),
    )


def load_in_place(model: Model, work: WorkingState, d_strain: float) -> None:
    """Advance the macroscopic strain of ``work`` by ``d_strain`` (a stress shift, uniform except
    between rough platens)."""
    work.stress += d_strain * model.loading_rate
    work.strain = work.strain + d_strain
    work.below_yield = False  # the loading may have brought elastic elements to yield


def activate_in_place(
    model: Model, work: WorkingState, elements: np.ndarray, rng: np.random.Generator
) -> None:
    """Start events in ``elements`` (sorted ``(k,)``): record ``tau_yield``, draw ``delta``."""
    if elements.size == 0:
        return
    pressure, _, _, tau_m = stress_invariants(work.stress[:, elements])
    delta = draw_stress_drop(rng, elements.size, model.parameters.material)
    work.active[elements] = True
    work.active_elements = np.union1d(work.active_elements, elements)
    work.tau_yield[elements] = tau_m
    work.tau_final[elements] = (1.0 - delta) * tau_m
    work.tension[elements] = pressure < 0.0
    model.response.anticipate(elements)  # their neighbours are likely next (speed only)


def plastic_increment(model: Model, state: ModelState | WorkingState, elements: np.ndarray):
    """Voigt eigenstrain increments ``(3, k)`` and ``d eps_p (k,)`` of one sub-step of
    ``elements``."""
    parameters = model.parameters
    return kernels.plastic_increment(
        state.stress,
        elements,
        state.tau_final,
        parameters.dynamics.dt,
        2.0 * parameters.material.mu,
        parameters.material.dilatancy,
    )


#: Sub-steps of the near-field backends take the former dense path: the near change as a
#: ``(3, n_el)`` array (:meth:`~mcepm.sim.near_field.NearFieldResponse.apply`) added to every
#: element's stress, every element yield-tested (:func:`mcepm.sim.kernels.shift_stress`), and the
#: far part of a flush as an array shifted the same way. The same bits as the default in-place
#: passes; kept, private, for the tests that compare the two.
_DENSE_NEAR_FIELD = False


def relax_in_place(model: Model, work: WorkingState, rng: np.random.Generator) -> SubstepRecord:
    """One synchronous sub-step at fixed macroscopic strain: plastic increments of every active
    element, equilibrium, end of finished events (new cohesion), start of new events.

    The yield function of every element is evaluated once, in the pass that adds the stress change
    (:func:`mcepm.sim.kernels.shift_stress`), with the cohesions before this sub-step; only the
    elements whose events end here draw a new cohesion, so only they are evaluated again.

    The near-field backends add the near change in place at the elements it reaches only
    (:meth:`~mcepm.sim.near_field.NearFieldResponse.apply_in_place`, O(touched elements)) and
    yield-test only those while ``work.below_yield`` holds (every other elastic element is then
    below yield and its stress unchanged); otherwise (the first sub-step after loading, the
    overdamped protocol, a new working state) every element, so the same elements start as with
    a test of all."""
    parameters = model.parameters
    dynamics, material = parameters.dynamics, parameters.material
    sin_phi, cos_phi = _friction(model)
    elements = work.active_elements  # np.flatnonzero(work.active), kept as it changes
    increment, d_eps_p = plastic_increment(model, work, elements)
    kernels.add_increments(work.eigenstrain, work.plastic_strain, elements, increment, d_eps_p)
    work.substep += 1
    near_field = model.near_field
    if work.substep % dynamics.resolve_interval == 0:
        work.stress = model.exact_stress(work.strain, work.eigenstrain)
        if near_field is not None:
            work.far_pending[:] = 0.0  # the exact re-solve applied them
        started = kernels.yield_candidates(
            work.stress, work.cohesion, work.active, sin_phi, cos_phi
        )
    elif near_field is not None and not _DENSE_NEAR_FIELD:
        started = near_field.apply_in_place(
            elements,
            increment,
            pending=work.far_pending,
            stress=work.stress,
            cohesion=work.cohesion,
            active=work.active,
            sin_phi=sin_phi,
            cos_phi=cos_phi,
        )
        if not work.below_yield:  # an element it did not reach may be at yield: test them all
            started = kernels.yield_candidates(
                work.stress, work.cohesion, work.active, sin_phi, cos_phi
            )
    else:
        if near_field is None:
            change = model.response.apply(
                elements, increment, max_sparse=dynamics.incremental_max_active
            )
        else:
            change = near_field.apply(elements, increment, pending=work.far_pending)
        started = kernels.shift_stress(
            work.stress, change, work.cohesion, work.active, sin_phi, cos_phi
        )
    ended = kernels.ended_events(
        work.stress, elements, work.tau_final, work.tau_yield, dynamics.relaxation_tolerance
    )
    if ended.size:
        work.cohesion[ended] = draw_cohesion(rng, ended.size, material)
        work.active[ended] = False
        work.active_elements = np.setdiff1d(work.active_elements, ended, assume_unique=True)
        work.event_count[ended] += 1
        pressure, _, _, tau_ended = stress_invariants(work.stress[:, ended])
        again = ended[tau_ended - strength(pressure, work.cohesion[ended], material) >= 0.0]
        if again.size:
            started = np.sort(np.concatenate([started, again]))
    return finish_substep(model, work, rng, elements, d_eps_p, started, ended)


def finish_substep(
    model: Model,
    work: WorkingState,
    rng: np.random.Generator,
    elements: np.ndarray,
    d_eps_p: np.ndarray,
    started: np.ndarray,
    ended: np.ndarray,
) -> SubstepRecord:
    """The end of :func:`relax_in_place`, after the stress change and the events' ends: the flush
    of the near-field backends when it is due (every ``interval`` sub-steps, or when the avalanche
    would end without it), then the start of the events in ``started`` (sorted ``(j,)``, with what
    the flush brought to yield). ``elements`` ``(k,)`` were plastic in this sub-step with
    increments ``d_eps_p`` ``(k,)``; ``ended`` ``(m,)`` ended in it. Also the tail of a sub-step
    begun in compiled code (:mod:`mcepm.sim.compiled_substeps`)."""
    dynamics = model.parameters.dynamics
    sin_phi, cos_phi = _friction(model)
    near_field = model.near_field
    if near_field is not None and (
        work.substep % near_field.interval == 0
        or (started.size == 0 and work.active_elements.size == 0)
    ):
        if _DENSE_NEAR_FIELD:  # the former path: the far part as an array, then a shift
            far = near_field.flush(work.far_pending)
            more = (
                None
                if far is None
                else kernels.shift_stress(
                    work.stress, far, work.cohesion, work.active, sin_phi, cos_phi
                )
            )
        else:  # due, or the avalanche would end without it
            more = near_field.flush_in_place(
                work.far_pending,
                stress=work.stress,
                cohesion=work.cohesion,
                active=work.active,
                sin_phi=sin_phi,
                cos_phi=cos_phi,
            )
        if more is not None:
            started = np.union1d(started, more)
    record_tension = work.tension[elements]
    work.time = work.time + dynamics.dt
    activate_in_place(model, work, started, rng)
    work.below_yield = True  # every element at or above yield has just started
    return SubstepRecord(elements, d_eps_p, record_tension, started, ended)


def load(model: Model, state: ModelState, d_strain: float) -> ModelState:
    """Pure :func:`load_in_place`: a new state at strain ``state.strain + d_strain``."""
    work = WorkingState(state)
    load_in_place(model, work, d_strain)
    return work.freeze(copy=False)


def activate(
    model: Model, state: ModelState, elements: np.ndarray, rng: np.random.Generator
) -> ModelState:
    """Pure :func:`activate_in_place`."""
    if elements.size == 0:
        return state
    work = WorkingState(state)
    activate_in_place(model, work, elements, rng)
    return work.freeze(copy=False)


def relax_substep(
    model: Model, state: ModelState, rng: np.random.Generator
) -> tuple[ModelState, SubstepRecord]:
    """Pure :func:`relax_in_place`: the state after one sub-step, and what the sub-step did."""
    work = WorkingState(state)
    record = relax_in_place(model, work, rng)
    return work.freeze(copy=False), record
