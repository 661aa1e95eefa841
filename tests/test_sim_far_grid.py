"""The named approximate backend ``continuum_far_field`` (mcepm.sim.far_grid): the FFT far field
against the direct evaluation of the tapered continuum kernel, the hand-over between the
finite-element near part and the kernel, the backend's invariants in a run, bit-identical resume,
and the parameters that select it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mcepm.sim import kernels
from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.far_grid import TAPER_START, GridFarField, _interpolate_numpy, interpolate, taper
from mcepm.sim.mesh import build_periodic_mesh
from mcepm.sim.model import build_model
from mcepm.sim.parameters import RunParameters, nominal_yield_strain, preset
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel
from mcepm.sim.preparation import prepare
from mcepm.sim.records import RunRecorder
from mcepm.sim.run_loop import advance
from mcepm.sim.simulation import parameters_hash

from resume import assert_resume_is_bit_identical

CONTINUUM = dict(dynamics__response_backend="continuum_far_field")


@pytest.fixture(scope="module")
def mesh_64():
    return build_periodic_mesh(64, rng=np.random.default_rng(1))


@given(st.floats(0.0, 1.0))
def test_the_taper_is_a_c2_step_between_half_the_radius_and_the_radius(t):
    radius = 8.0
    r = TAPER_START * radius + t * (1 - TAPER_START) * radius
    w = float(taper(r, radius))
    assert 0.0 <= w <= 1.0
    assert w == pytest.approx(t**3 * (6 * t**2 - 15 * t + 10), abs=1e-14)
    assert taper(0.0, radius) == 0.0 and taper(TAPER_START * radius, radius) == 0.0
    assert taper(radius, radius) == 1.0 and taper(3 * radius, radius) == 1.0
    eps = 1e-6  # slope and curvature vanish at both ends (C2)
    for end in (TAPER_START * radius, radius):
        assert abs(taper(end + eps, radius) - taper(end - eps, radius)) < 1e-12


def test_the_fft_far_field_matches_the_direct_tapered_kernel(mesh_64):
    """g = h, R = 8h, 12 random sources one at a time: RMS error on the ring [R, 1.25R) below 2 %
    of the field there (measured 1.0 %, position-dependent spreading error), at most 12 % of the
    field's largest value anywhere (measured 8 %); without the sinc^4 compensation the ring error
    is larger (measured 2.4 %). Twelve sources at once: the sum of their fields (linearity)."""
    kernel = periodic_eshelby_kernel(ElasticModuli(mu=1.0, K=2.0), 1.0, 1.0, volumetric=False)
    h = mesh_64.h
    radius = 8 * h
    grid = GridFarField(kernel, mesh_64.centroids(), mesh_64.areas(), radius=radius, spacing=h)
    plain = GridFarField(
        kernel, mesh_64.centroids(), mesh_64.areas(), radius=radius, spacing=h, compensate=False
    )
    assert grid.shape == (64, 64)
    rng = np.random.default_rng(0)
    sources = rng.choice(mesh_64.n_el, 12, replace=False)
    coefficients = rng.normal(size=(2, 12))
    ring_errors, plain_errors = [], []
    for k, source in enumerate(sources):
        expected = grid.direct_stress(source, coefficients[:, k])
        r = np.hypot(*grid.separation(source).T)
        got = grid.stress(sources[k : k + 1], coefficients[:, k : k + 1])
        ring = (r >= radius) & (r < 1.25 * radius)
        scale = np.sqrt(np.mean(expected[:, ring] ** 2))
        ring_errors.append(np.sqrt(np.mean((got - expected)[:, ring] ** 2)) / scale)
        plain_got = plain.stress(sources[k : k + 1], coefficients[:, k : k + 1])
        plain_errors.append(np.sqrt(np.mean((plain_got - expected)[:, ring] ** 2)) / scale)
        assert np.abs(got - expected).max() < 0.12 * np.abs(expected).max()
        assert np.abs(got[:, r < 0.3 * radius]).max() < 0.02 * np.abs(expected).max()
    assert np.mean(ring_errors) < 0.02
    assert np.mean(ring_errors) < 0.6 * np.mean(plain_errors)
    together = grid.stress(sources, coefficients)
    singles = sum(grid.stress(sources[k : k + 1], coefficients[:, k : k + 1]) for k in range(12))
    assert np.allclose(together, singles, rtol=0, atol=1e-12 * np.abs(singles).max())


def test_numba_interpolation_is_bit_identical_to_its_numpy_twin():
    rng = np.random.default_rng(2)
    field = rng.normal(size=(3, 400))
    corners = rng.integers(0, 400, (4, 1000))
    weights = rng.random((4, 1000))
    reference = _interpolate_numpy(field, corners, weights)
    previous = kernels.implementation
    try:
        kernels.select("numba")
        assert np.array_equal(interpolate(field, corners, weights), reference)
    finally:
        kernels.select(previous)


@pytest.mark.parametrize("n_modes", [2, 3])
def test_spreading_the_pending_increments_has_the_bits_of_taking_then_spreading(mesh_64, n_modes):
    """spread_pending (numba: compiled spreading) gives the k and the source bits of take_pending,
    the mode coefficients and spread(), in either implementation, and clears pending to +0.0; a
    volumetric increment on a deviatoric-only grid is refused."""
    from mcepm.sim.near_field import take_pending
    from mcepm.sim.response import mode_coefficients

    kernel = periodic_eshelby_kernel(
        ElasticModuli(mu=1.0, K=2.0), 1.0, 1.0, volumetric=n_modes == 3
    )
    grid = GridFarField(
        kernel, mesh_64.centroids(), mesh_64.areas(), radius=8 * mesh_64.h, spacing=mesh_64.h
    )
    rng = np.random.default_rng(6)
    pending = np.zeros((3, mesh_64.n_el))
    elements = np.sort(rng.choice(mesh_64.n_el, 40, replace=False))
    pending[:, elements] = rng.normal(size=(3, 40))
    pending[2, elements[:4]] = 0.0  # partly zero columns are taken
    if n_modes == 2:
        pending[1, elements] = -pending[0, elements]
    pending[:, np.setdiff1d(np.arange(6), elements)] = -0.0
    taken, increments = take_pending(pending.copy())
    expected = grid.spread(taken, mode_coefficients(increments, n_modes))
    previous = kernels.implementation
    try:
        for implementation in ("numpy", "numba") if kernels.compiled is not None else ("numpy",):
            kernels.select(implementation)
            work = pending.copy()
            count, sources = grid.spread_pending(work)
            assert count == taken.size == 40, implementation
            assert np.array_equal(sources.view(np.uint64), expected.view(np.uint64))
            assert not work.any() and not np.signbit(work).any()
            assert grid.spread_pending(work) == (0, None)
            if n_modes == 2:
                work[:, elements[0]] = 1e-3
                with pytest.raises(ValueError, match="volumetric"):
                    grid.spread_pending(work)
    finally:
        kernels.select(previous)


@pytest.fixture(scope="module")
def model_24():
    return build_model(RunParameters(seed=3).replace(mesh__n=24, **CONTINUUM))


def test_near_now_plus_continuum_far_is_the_exact_change_up_to_the_kernel(model_24):
    """The near part (finite-element column times 1 - w) plus the flush's continuum part (w G)
    against the exact finite-element change of one increment: equal at r < R/2 (there w = 0, to
    float32 rounding), and beyond R/2 within the mesh-scale scatter of the columns about the
    continuum field (ring RMS below 40 % of the field at [R, 1.25R); 16-32 % measured by
    bench_far_field.py) with no bias of the ring mean beyond 10 %; and the cell mean of the change
    (the kernel's q = 0 term against the finite-element column's) within 5 %."""
    near_field, exact = model_24.near_field, model_24.response
    assert near_field.far_grid is not None and not exact.store.capacity
    centroids = model_24.mesh.centroids()
    radius = near_field.radius
    ring_rms, ring_bias = [], []
    for element in (5, 300, 700):
        increments = np.array([[1e-3], [-1e-3], [4e-4]])
        pending = np.zeros((3, model_24.n_el))
        now = near_field.apply(np.array([element]), increments, pending=pending)
        later = near_field.flush(pending)
        assert not pending.any()
        expected = exact.full(np.array([element]), increments)
        separation = centroids - centroids[element]
        separation -= np.round(separation)
        r = np.hypot(*separation.T)
        inner = r < TAPER_START * radius
        assert (
            np.abs((now + later - expected)[:, inner]).max()
            < 1e-3 * np.abs(expected[:, inner]).max()
        )
        areas = model_24.areas
        assert np.allclose(
            (now + later) @ areas,
            expected @ areas,
            rtol=0.05,
            atol=0.05 * np.abs(expected @ areas).max(),
        )
        ring = (r >= radius) & (r < 1.25 * radius)
        difference = (now + later - expected)[:, ring]
        scale = np.sqrt(np.mean(expected[:, ring] ** 2))
        ring_rms.append(np.sqrt(np.mean(difference**2)) / scale)
        ring_bias.append(
            abs(np.mean(np.sum(difference * expected[:, ring], axis=0)))
            / np.mean(np.sum(expected[:, ring] ** 2, axis=0))
        )
    assert max(ring_rms) < 0.4
    assert max(ring_bias) < 0.1


def _run(parameters):
    model = build_model(parameters)
    rng = np.random.default_rng([parameters.seed, 1])
    state = prepare(model, rng)
    recorder = RunRecorder()
    return model, advance(model, state, rng, recorder), recorder


def test_a_continuum_far_field_run_flushes_and_stays_close_to_the_exact_field():
    """At the run's end nothing is pending; the stress differs from the exact solution for the
    eigenstrains only by the continuum-vs-mesh difference of the increments since the last exact
    re-solve (below 5 % of the largest stress; the re-solves restore the exact field)."""
    base = preset("quick", mesh__n=16, seed=4)
    eps_y = nominal_yield_strain(base.material, base.loading)
    model, state, recorder = _run(base.replace(loading__strain_max=2.0 * eps_y, **CONTINUUM))
    assert recorder.avalanches and not state.active.any() and not state.far_pending.any()
    assert model.near_field.flushes > 0
    exact = model.exact_stress(state.strain, state.eigenstrain)
    assert np.abs(state.stress - exact).max() < 0.05 * np.abs(exact).max()


def test_resume_with_the_continuum_backend_is_bit_identical(tmp_path):
    base = preset("quick", mesh__n=12, seed=5)
    parameters = base.replace(
        loading__strain_max=2.0 * nominal_yield_strain(base.material, base.loading),
        output__checkpoint_seconds=0.01,
        **CONTINUUM,
    )
    resumed, _ = assert_resume_is_bit_identical(parameters, tmp_path)
    assert resumed.parameters.dynamics.response_backend == "continuum_far_field"
    assert resumed.attributes["response_backend"] == "continuum_far_field"


def test_the_backend_is_refused_for_the_biaxial_sample_and_has_its_own_cache_key():
    with pytest.raises(ValueError, match="continuum_far_field.*biaxial"):
        preset("quick", "biaxial", **CONTINUUM)
    near = parameters_hash(preset("quick", dynamics__response_backend="near_field"))
    continuum = parameters_hash(preset("quick", **CONTINUUM))
    assert continuum not in (near, parameters_hash(preset("quick")))


@settings(deadline=None, max_examples=10)
@given(st.floats(0.1, 0.45), st.floats(1e-3, 1e-2))
def test_the_grid_spacing_and_radius_are_checked(fraction, radius):
    kernel = periodic_eshelby_kernel(ElasticModuli(), 1.0, 1.0, volumetric=False)
    centroids, areas = np.array([[0.5, 0.5]]), np.array([1e-4])
    with pytest.raises(ValueError, match="spacing"):
        GridFarField(kernel, centroids, areas, radius=radius, spacing=radius * 0.3)
    with pytest.raises(ValueError, match="radius"):
        GridFarField(kernel, centroids, areas, radius=-radius, spacing=radius * fraction / 2)
