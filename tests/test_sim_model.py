"""The elasto-plastic model: parameters, material rules, step functions, protocols, invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcepm.sim.dynamics import (
    activate,
    load,
    plastic_increment,
    relax_substep,
    strain_to_next_yield,
    yield_margin,
)
from mcepm.sim.material import strength, stress_invariants
from mcepm.sim.model import build_mesh, build_model
from mcepm.sim.parameters import (
    DynamicsParameters,
    LoadingParameters,
    MaterialParameters,
    MeshParameters,
    OutputParameters,
    PreparationParameters,
    RunParameters,
    load_toml,
    nominal_yield_strain,
    preset,
)
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance

SMALL = RunParameters(mesh=MeshParameters(n=12), seed=3).replace(loading__strain_max=6.0)


@pytest.fixture(scope="module")
def small_model():
    return build_model(SMALL)


@pytest.fixture()
def prepared(small_model):
    rng = np.random.default_rng([SMALL.seed, 1])
    return small_model, prepare(small_model, rng), rng


@pytest.mark.parametrize(
    "factory, keyword, value, fragment",
    [
        (MaterialParameters, "phi_deg", 90.0, "material.phi_deg must lie in [0, 90)"),
        (MaterialParameters, "phi_deg", -1.0, "material.phi_deg"),
        (MaterialParameters, "mu", 0.0, "material.mu"),
        (MaterialParameters, "K", -2.0, "material.K"),
        (MaterialParameters, "cohesion_mean", 0.0, "material.cohesion_mean"),
        (MaterialParameters, "stress_drop", 1.0, "material.stress_drop"),
        (MaterialParameters, "stress_drop_spread", 0.3, "material.stress_drop_spread"),
        (MaterialParameters, "dilatancy", -0.1, "material.dilatancy"),
        (MeshParameters, "n", 7, "mesh.n must be an integer >= 8"),
        (MeshParameters, "lx", 0.0, "mesh.lx"),
        (LoadingParameters, "strain_max", 0.0, "loading.strain_max"),
        (LoadingParameters, "beta_deg", 100.0, "loading.beta_deg"),
        (LoadingParameters, "pressure", float("nan"), "loading.pressure"),
        (DynamicsParameters, "dt", 0.0, "dynamics.dt"),
        (DynamicsParameters, "dt", 1.5, "dynamics.dt"),
        (DynamicsParameters, "strain_rate", -1.0, "dynamics.strain_rate"),
        (DynamicsParameters, "protocol", "explicit", "dynamics.protocol"),
        (DynamicsParameters, "resolve_interval", 0, "dynamics.resolve_interval"),
        (PreparationParameters, "stress_spread", -1.0, "preparation.stress_spread"),
        (OutputParameters, "checkpoint_seconds", 0.0, "output.checkpoint_seconds"),
    ],
)
def test_every_invalid_parameter_names_itself_and_its_range(factory, keyword, value, fragment):
    with pytest.raises(ValueError) as error:
        factory(**{keyword: value})
    assert fragment in str(error.value)


def test_toml_round_trip_and_unknown_keys(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(
        "seed = 4\n[material]\nphi_deg = 30.0\n[mesh]\nn = 16\n"
        "[output]\nsnapshot_strains = [2.0, 1.0]\n"
    )
    parameters = load_toml(path)
    assert parameters.seed == 4 and parameters.material.phi_deg == 30.0 and parameters.mesh.n == 16
    assert parameters.output.snapshot_strains == (1.0, 2.0)
    assert RunParameters.from_dict(parameters.to_dict()) == parameters
    path.write_text("[material]\nfriction = 3\n")
    with pytest.raises(ValueError, match="friction"):
        load_toml(path)
    path.write_text("[material\n")
    with pytest.raises(ValueError, match="not valid TOML"):
        load_toml(path)


def test_presets():
    quick, paper = preset("quick"), preset("paper")
    assert quick.mesh.n == 32 and paper.mesh.n == 80
    eps_y = nominal_yield_strain(paper.material, paper.loading)
    assert paper.loading.strain_max == pytest.approx(4 * eps_y)
    with pytest.raises(ValueError, match="preset"):
        preset("huge")
    # a preset's length follows the pressure it is run at, in nominal eps_y
    low = preset("quick", loading__pressure=2.0)
    assert low.loading.strain_max == pytest.approx(
        3 * nominal_yield_strain(low.material, low.loading)
    )
    assert preset("quick", loading__strain_max=5.0).loading.strain_max == 5.0
    assert preset("quick", "biaxial").mesh.geometry == "biaxial"
    with pytest.raises(ValueError, match=r"loading.pressure must lie in \[0, 1e\+12\]"):
        preset("quick", loading__pressure=-1.0)


def test_tension_rule_keeps_strength_positive_and_continuous():
    material = MaterialParameters(phi_deg=65.0)
    cohesion = np.array([0.5, 0.5, 0.5])
    values = strength(np.array([-3.0, 0.0, 2.0]), cohesion, material)
    assert values[0] == pytest.approx(0.5 * math.cos(material.phi))
    assert values[1] == pytest.approx(values[0])
    assert values[2] == pytest.approx(2.0 * math.sin(material.phi) + 0.5 * math.cos(material.phi))


def test_confinement_and_loading_direction(small_model):
    model = small_model
    eigenstrain = np.zeros((3, model.n_el))
    stress = model.exact_stress(0.25, eigenstrain)
    pressure, sigma, sigma_xy, _ = stress_invariants(stress)
    np.testing.assert_allclose(pressure, SMALL.loading.pressure, rtol=1e-12)
    np.testing.assert_allclose(sigma, 2 * SMALL.material.mu * 0.25, rtol=1e-12)
    np.testing.assert_allclose(sigma_xy, 0.0, atol=1e-12)


def test_rotated_loading_is_axial_shear_in_the_loading_frame():
    parameters = SMALL.replace(loading__beta_deg=30.0)
    model = build_model(parameters)
    stress = model.exact_stress(0.5, np.zeros((3, model.n_el)))
    sigma, pressure, sigma_xy = model.macroscopic_stress(stress)
    assert sigma == pytest.approx(2 * parameters.material.mu * 0.5, rel=1e-12)
    assert sigma_xy == pytest.approx(0.0, abs=1e-12)
    assert pressure == pytest.approx(parameters.loading.pressure, rel=1e-12)


def test_preparation_is_equilibrated_sub_yield_and_macroscopically_confined(prepared):
    model, state, _ = prepared
    assert np.all(yield_margin(model, state) < 0)
    sigma, pressure, sigma_xy = model.macroscopic_stress(state.stress)
    assert pressure == pytest.approx(SMALL.loading.pressure, abs=1e-12)
    assert abs(sigma) < 1e-12 and abs(sigma_xy) < 1e-12
    spread = np.std(stress_invariants(state.stress)[1])
    assert 0.05 < spread < 2.0  # random stresses around -p I, not a homogeneous state
    np.testing.assert_allclose(state.stress, model.exact_stress(0.0, state.eigenstrain), atol=1e-12)


def test_strain_to_next_yield_lands_exactly_on_the_surface(prepared):
    model, state, _ = prepared
    increment, element = strain_to_next_yield(model, state)
    assert increment > 0
    loaded = load(model, state, increment)
    margins = yield_margin(model, loaded)
    assert margins[element] == pytest.approx(0.0, abs=1e-10)
    assert np.all(np.delete(margins, element) < 1e-10)
    before = load(model, state, 0.999 * increment)
    assert np.all(yield_margin(model, before) < 0)


def test_plastic_increment_is_deviatoric_along_current_stress_and_relaxes(prepared):
    model, state, rng = prepared
    increment, element = strain_to_next_yield(model, state)
    state = activate(model, load(model, state, increment), np.array([element]), rng)
    voigt, d_eps_p = plastic_increment(model, state, np.array([element]))
    assert voigt[0, 0] + voigt[1, 0] == pytest.approx(0.0, abs=1e-15)  # no dilatancy: traceless
    _, sigma, sigma_xy, tau_m = stress_invariants(state.stress[:, [element]])
    direction = np.array([(voigt[0, 0] - voigt[1, 0]) / 2, voigt[2, 0] / 2]) / d_eps_p[0]
    np.testing.assert_allclose(direction, [sigma[0] / tau_m[0], sigma_xy[0] / tau_m[0]], rtol=1e-12)
    pressure_before = stress_invariants(state.stress[:, [element]])[0][0]
    relaxed, record = relax_substep(model, state, rng)
    p_after, _, _, tau_after = stress_invariants(relaxed.stress[:, [element]])
    assert tau_after[0] < tau_m[0]
    # The plastic strain is isochoric; the element's own pressure still moves a little because a
    # triangle's self-response is not purely deviatoric (|dp|/|dtau| measured 0.07 mean, 0.31 max
    # over the elements of an n = 24 mesh), far from the frictional coupling sin(phi) ~ 0.9.
    assert abs(p_after[0] - pressure_before) < 0.35 * (tau_m[0] - tau_after[0])
    assert record.elements.tolist() == [element]


def test_dilatant_increment_has_the_prescribed_trace():
    parameters = SMALL.replace(material__dilatancy=0.2)
    model = build_model(parameters)
    rng = np.random.default_rng(0)
    state = prepare(model, rng)
    increment, element = strain_to_next_yield(model, state)
    state = activate(model, load(model, state, increment), np.array([element]), rng)
    voigt, d_eps_p = plastic_increment(model, state, np.array([element]))
    assert voigt[0, 0] + voigt[1, 0] == pytest.approx(2 * 0.2 * d_eps_p[0], rel=1e-12)


def _run(parameters):
    model = build_model(parameters)
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    recorder = RunRecorder()
    state = advance(model, state, rng, recorder)
    return model, state, recorder


@pytest.mark.parametrize("protocol", ["quasistatic", "overdamped"])
def test_run_invariants(protocol):
    parameters = SMALL.replace(
        dynamics__protocol=protocol,
        dynamics__strain_rate=2e-3,
        loading__strain_max=5.0,
        dynamics__resolve_interval=37,
    )
    model, state, recorder = _run(parameters)
    arrays = recorder.to_arrays()
    assert state.strain == pytest.approx(parameters.loading.strain_max)
    assert state.avalanche > 10 and arrays["event_element"].size > 0
    # Mean pressure is fixed by the constant area (no dilatancy) through the whole run.
    np.testing.assert_allclose(arrays["p"], parameters.loading.pressure, rtol=1e-9)
    # The incrementally updated stress equals an exact solve of the final eigenstrain.
    exact = model.exact_stress(state.strain, state.eigenstrain)
    assert np.max(np.abs(state.stress - exact)) < 1e-5 * parameters.loading.pressure
    # Area-weighted mean stress = C : (E - mean eigenstrain).
    mean_eigenstrain = state.eigenstrain @ model.areas / model.total_area
    expected = model.problem.moduli.hooke(
        (model.macro_strain(state.strain) - mean_eigenstrain)[:, None]
    )[:, 0]
    np.testing.assert_allclose(state.stress @ model.areas / model.total_area, expected, atol=1e-6)
    assert np.all(np.diff(arrays["strain"]) >= 0) and np.all(np.diff(arrays["substep"]) >= 0)
    assert not state.active.any() or protocol == "overdamped"


def test_same_seed_is_bit_identical_and_other_seed_differs():
    parameters = SMALL.replace(loading__strain_max=4.0)
    first, second = _run(parameters)[2].to_arrays(), _run(parameters)[2].to_arrays()
    assert all(np.array_equal(first[k], second[k]) for k in first)
    other = _run(parameters.replace(seed=4))[2].to_arrays()
    assert not np.array_equal(first["sigma"], other["sigma"])


def test_sparse_and_full_response_paths_agree():
    # All-full (incremental_max_active = 0) against mostly sparse: the same physics, so the final
    # macroscopic curves agree closely even though rounding differs.
    parameters = SMALL.replace(loading__strain_max=3.0)
    full = _run(parameters.replace(dynamics__incremental_max_active=0))[2].to_arrays()
    sparse = _run(parameters.replace(dynamics__incremental_max_active=1000))[2].to_arrays()
    n = min(len(full["sigma"]), len(sparse["sigma"]), 200)
    np.testing.assert_allclose(sparse["sigma"][:n], full["sigma"][:n], atol=1e-4)


def test_avalanches_terminate_in_tension():
    # An unconfined sample (p = 0) with a wide preparation spread: about half the elements are in
    # local tension, where the tension rule keeps every strength >= c cos(phi) > 0. (A negative,
    # pulling, confinement is refused by the parameters.)
    parameters = SMALL.replace(
        loading__pressure=0.0,
        loading__strain_max=2.0,
        preparation__stress_spread=3.0,
        dynamics__max_substeps_per_avalanche=20_000,
    )
    model, state, recorder = _run(parameters)
    arrays = recorder.to_arrays()
    assert state.avalanche > 0 and arrays["event_tension"].mean() > 0.2
    assert not state.active.any()


def test_runaway_avalanche_guard_raises():
    parameters = SMALL.replace(loading__strain_max=6.0, dynamics__max_substeps_per_avalanche=1)
    with pytest.raises(RuntimeError, match="did not end"):
        _run(parameters)


def test_snapshots_at_requested_strains():
    parameters = SMALL.replace(loading__strain_max=4.0, output__snapshot_strains=(0.5, 3.5))
    _, _, recorder = _run(parameters)
    strains = [float(s["strain"]) for s in recorder.snapshots]
    assert len(strains) == 2
    assert strains[0] == pytest.approx(0.5)  # in the elastic range: exact
    assert strains[1] >= 3.5 - 1e-12


def test_event_starts_are_logged_once_per_event():
    parameters = SMALL.replace(loading__strain_max=4.0)
    _, state, recorder = _run(parameters)
    arrays = recorder.to_arrays()
    # Every started event has ended (quasistatic run ends with no plastic element) and been counted.
    assert arrays["start_element"].size == state.event_count.sum()
    np.testing.assert_array_equal(
        np.bincount(arrays["start_element"], minlength=state.event_count.size), state.event_count
    )
    # Avalanche triggers are starts at the trigger's strain.
    triggers = set(
        zip(arrays["avalanche_substep"].tolist(), arrays["avalanche_element"].tolist(), strict=True)
    )
    starts = set(
        zip(arrays["start_substep"].tolist(), arrays["start_element"].tolist(), strict=True)
    )
    assert triggers <= starts


def test_probe_elements_record_their_stress_history():
    parameters = SMALL.replace(loading__strain_max=3.0, output__probe_elements=(0, 17))
    model, state, recorder = _run(parameters)
    arrays = recorder.to_arrays()
    assert arrays["probe_stress"].shape == (arrays["strain"].size, 3, 2)
    np.testing.assert_array_equal(arrays["probe_stress"][-1], state.stress[:, [0, 17]])
    with pytest.raises(ValueError, match="output.probe_elements"):
        build_model(SMALL.replace(output__probe_elements=(10_000,)))


def test_frictionless_preparation_falls_back_to_global_halving():
    # phi = 0: strength is only c, weaker than the neighbours' random stresses for many elements;
    # local halving alone cannot reach a sub-yield state, the global fallback must.
    parameters = SMALL.replace(material__phi_deg=0.0, preparation__stress_spread=1.0)
    model = build_model(parameters)
    state = prepare(model, np.random.default_rng(0))
    assert np.all(yield_margin(model, state) < 0)
    assert np.std(stress_invariants(state.stress)[1]) > 0  # still a disordered initial state


@pytest.mark.parametrize(
    "changes",
    [
        {"mesh__geometry": "periodic", "mesh__ly": 1.5},
        {"mesh__geometry": "biaxial", "mesh__ly": 1.0, "mesh__aspect": 1.5},
    ],
)
def test_build_mesh_is_the_models_mesh(changes):
    # analyses rebuild a run's mesh from its parameters alone (studies.theta_sh_estimator_bias.run)
    parameters = SMALL.replace(seed=5, **changes)
    model_mesh = build_model(parameters).mesh
    mesh = build_mesh(parameters)
    assert type(mesh) is type(model_mesh)
    assert (mesh.lx, mesh.ly) == (model_mesh.lx, model_mesh.ly) == (1.0, 1.5)
    assert np.array_equal(mesh.nodes, model_mesh.nodes)
    assert np.array_equal(mesh.triangles, model_mesh.triangles)
