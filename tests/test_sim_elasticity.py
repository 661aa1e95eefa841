"""Periodic P1 elasticity: exact solutions, assembly cross-checks, backends, Eshelby far field."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.sparse.linalg import norm as sparse_norm

from mcepm.sim.assembly import shape_function_gradients, stiffness_matrix, stiffness_matrix_numpy
from mcepm.sim.elastic_moduli import ElasticModuli, pressure_and_shear, strain_to_voigt
from mcepm.sim.elasticity import ElasticProblem
from mcepm.sim.linear_solver import FactorizedSPD, cholespy_available, resolve_backend
from mcepm.sim.mesh import build_periodic_mesh
from mcepm.validation.observables.far_field import periodic_far_field

import strategies

MODULI = ElasticModuli(mu=1.0, K=2.0)
MACRO_STRAIN = np.array([[2e-3, 7e-4], [7e-4, -1e-3]])


def _mesh(n, seed=0, **kwargs):
    return build_periodic_mesh(n, rng=np.random.default_rng(seed), **kwargs)


def _random_eigenstrain(n_el, seed=1, scale=1e-3):
    eps = scale * np.random.default_rng(seed).standard_normal((n_el, 2, 2))
    return 0.5 * (eps + eps.transpose(0, 2, 1))


@pytest.fixture(scope="module")
def problem():
    return ElasticProblem(_mesh(24, lx=1.3, ly=1.0), ElasticModuli(mu=1.0, K=2.5), backend="scipy")


@pytest.fixture(scope="module")
def problem_80():
    return ElasticProblem(_mesh(80, seed=3), MODULI)


def _hooke(moduli, strain):
    """Reference C : strain with the explicit Voigt matrix, strain of shape (3, ...)."""
    return np.tensordot(moduli.voigt_matrix(), strain, axes=1)


# --- constitutive conventions -------------------------------------------------------------------


def test_moduli_defaults_and_derived_values():
    assert (MODULI.mu, MODULI.K, MODULI.lam) == (1.0, 2.0, 1.0)
    assert MODULI.poisson_ratio == pytest.approx(1.0 / 3.0)
    strain = np.random.default_rng(0).standard_normal((3, 5))
    assert np.allclose(MODULI.hooke(strain), _hooke(MODULI, strain), rtol=1e-14, atol=0)
    weight = np.arange(1.0, 6.0)
    assert np.allclose(MODULI.hooke(strain, weight), weight * _hooke(MODULI, strain), rtol=1e-14)


def test_voigt_and_stress_invariant_conventions():
    strain = np.array([[1.0, 0.3], [0.3, -2.0]])
    assert np.array_equal(strain_to_voigt(strain), [1.0, -2.0, 0.6])
    stress = np.array([-3.0, -1.0, 0.5])  # compressive
    p, sigma, sigma_xy = pressure_and_shear(stress)
    assert (p, sigma, sigma_xy) == (2.0, -1.0, 0.5)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(mu=0.0), "mu"),
        (dict(mu=-1.0), "mu"),
        (dict(K=0.0), "K"),
        (dict(K=float("nan")), "K"),
        (dict(mu="1"), "mu"),
    ],
)
def test_invalid_moduli_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ElasticModuli(**kwargs)


# --- assembly -------------------------------------------------------------------------------------


@pytest.mark.parametrize("n, lx, moduli", [(16, 1.0, MODULI), (20, 1.4, ElasticModuli(1.3, 3.1))])
def test_scikit_fem_stiffness_equals_numpy_stiffness(n, lx, moduli):
    mesh = _mesh(n, lx=lx)
    reference = stiffness_matrix_numpy(mesh, moduli)
    difference = sparse_norm(stiffness_matrix(mesh, moduli) - reference)
    assert difference <= 1e-13 * sparse_norm(reference)


def test_stiffness_null_space_is_the_two_rigid_translations():
    mesh = _mesh(10)
    stiffness = stiffness_matrix(mesh, MODULI).toarray()
    assert np.allclose(stiffness, stiffness.T, rtol=0, atol=1e-12 * np.abs(stiffness).max())
    eigenvalues, vectors = np.linalg.eigh(stiffness)
    assert np.all(np.abs(eigenvalues[:2]) < 1e-10 * eigenvalues[-1])
    assert eigenvalues[2] > 1e-4 * eigenvalues[-1]
    translations = np.zeros((2 * mesh.n_nodes, 2))
    translations[0::2, 0] = translations[1::2, 1] = 1.0 / math.sqrt(mesh.n_nodes)
    overlap = np.linalg.svd(vectors[:, :2].T @ translations, compute_uv=False)
    assert np.allclose(overlap, 1.0, atol=1e-10)


def test_shape_function_gradients_reproduce_linear_fields():
    mesh = _mesh(12)
    grad = shape_function_gradients(mesh)
    corners = mesh.vertex_positions()
    slope = np.array([0.7, -1.9])
    assert np.allclose(np.einsum("eki,ek->ei", grad, corners @ slope), slope, atol=1e-12)
    assert np.allclose(grad.sum(axis=1), 0.0, atol=1e-9)


def test_periodic_fluctuations_carry_no_mean_strain(problem):
    """For any periodic field the area integral of its gradient vanishes (boundary terms cancel
    between periodic images), so the mean strain of a cell is exactly the imposed E."""
    u = np.random.default_rng(5).standard_normal(problem.n_dofs)
    mean = problem.element_strain(u) @ problem.areas
    assert np.allclose(mean, 0.0, atol=1e-12 * np.abs(problem.element_strain(u)).max())


def test_affine_displacement_is_not_a_periodic_fluctuation(problem):
    """Nodal values of an affine field a.x on the wrapped node positions are periodic dofs, but
    their strain is the affine gradient only away from the box edges: a macroscopic strain cannot be
    represented by the fluctuation and must be imposed through E."""
    gradient = np.array([[1e-3, 0.0], [0.0, 0.0]])
    u = (problem.mesh.nodes @ gradient.T).ravel()
    strain = problem.element_strain(u)
    wraps = np.any(problem.mesh.shifts[:, :, 0] != problem.mesh.shifts[:, :1, 0], axis=1)
    assert np.allclose(strain[:, ~wraps], strain_to_voigt(gradient)[:, None], atol=1e-15)
    assert np.all(np.abs(strain[0, wraps] - 1e-3) > 1e-3)
    assert np.allclose(strain @ problem.areas, 0.0, atol=1e-15)


# --- exact solutions ------------------------------------------------------------------------------


def test_patch_test_uniform_macroscopic_strain(problem):
    eps_eig = np.zeros((problem.mesh.n_el, 2, 2))
    u, stress = problem.equilibrium_state(MACRO_STRAIN, eps_eig)
    expected = _hooke(problem.moduli, strain_to_voigt(MACRO_STRAIN))
    assert np.array_equal(u, np.zeros(problem.n_dofs))
    assert np.allclose(stress, expected[:, None], rtol=1e-14, atol=0)


def test_uniform_eigenstrain_gives_no_fluctuation(problem):
    eigen = np.array([[1e-3, -4e-4], [-4e-4, 3e-4]])
    eps_eig = np.broadcast_to(eigen, (problem.mesh.n_el, 2, 2))
    u, stress = problem.equilibrium_state(MACRO_STRAIN, eps_eig)
    assert np.abs(u).max() < 1e-13 * np.abs(eigen).max() * problem.mesh.lx
    expected = _hooke(problem.moduli, strain_to_voigt(MACRO_STRAIN - eigen))
    assert np.allclose(stress, expected[:, None], rtol=0, atol=1e-12 * np.abs(expected).max())


def test_random_eigenstrain_solution_is_in_equilibrium(problem):
    eps_eig = _random_eigenstrain(problem.mesh.n_el)
    u = problem.solve_fluctuation(eps_eig)
    assert problem.equilibrium_residual(u, eps_eig) < 1e-10
    assert problem.equilibrium_residual(np.zeros_like(u), eps_eig) == pytest.approx(1.0)
    assert np.all(u[:2] == 0.0)


def test_area_weighted_mean_stress_is_exact(problem):
    eps_eig = _random_eigenstrain(problem.mesh.n_el, seed=2)
    u = problem.solve_fluctuation(eps_eig)
    stress = problem.element_stress(MACRO_STRAIN, u, eps_eig)
    area = problem.areas.sum()
    mean_eigen = np.tensordot(problem.areas, eps_eig, axes=1) / area
    expected = _hooke(problem.moduli, strain_to_voigt(MACRO_STRAIN - mean_eigen))
    assert np.allclose(
        stress @ problem.areas / area, expected, rtol=0, atol=1e-12 * np.abs(expected).max()
    )


def test_equilibrium_state_matches_separate_calls(problem):
    eps_eig = _random_eigenstrain(problem.mesh.n_el, seed=4)
    u, stress = problem.equilibrium_state(MACRO_STRAIN, eps_eig)
    assert np.array_equal(u, problem.solve_fluctuation(eps_eig))
    assert np.array_equal(stress, problem.element_stress(MACRO_STRAIN, u, eps_eig))
    assert np.array_equal(u, problem.solve_load(problem.eigenstrain_load(eps_eig)))


# --- backends -------------------------------------------------------------------------------


def test_auto_backend_resolves_to_an_available_one():
    assert resolve_backend("auto") == ("cholespy" if cholespy_available() else "scipy")
    assert resolve_backend("scipy") == "scipy"


def test_cholespy_and_scipy_backends_agree():
    pytest.importorskip("cholespy")
    mesh = _mesh(32, seed=9)
    eps_eig = _random_eigenstrain(mesh.n_el, seed=3)
    results = {}
    for backend in ("cholespy", "scipy"):
        problem = ElasticProblem(mesh, MODULI, backend=backend)
        assert problem.backend == backend
        results[backend] = problem.equilibrium_state(MACRO_STRAIN, eps_eig)
    (u_c, s_c), (u_s, s_s) = results["cholespy"], results["scipy"]
    assert np.abs(u_c - u_s).max() <= 1e-10 * np.abs(u_s).max()
    assert np.abs(s_c - s_s).max() <= 1e-10 * np.abs(s_s).max()


@pytest.mark.parametrize("backend", ["scipy", "cholespy"])
def test_factorization_solves_multiple_right_hand_sides(problem, backend):
    if backend == "cholespy":
        pytest.importorskip("cholespy")
    matrix = problem.stiffness[problem.free_dofs, problem.free_dofs]
    rhs = np.random.default_rng(0).standard_normal((matrix.shape[0], 3))
    solution = FactorizedSPD(matrix, backend).solve(rhs)
    assert np.linalg.norm(matrix @ solution - rhs) < 1e-10 * np.linalg.norm(rhs)


# --- input validation -----------------------------------------------------------------------


def test_invalid_problem_inputs_raise_value_error_naming_them(problem):
    n_el, n_dofs = problem.mesh.n_el, problem.n_dofs
    with pytest.raises(ValueError, match="backend"):
        ElasticProblem(problem.mesh, MODULI, backend="pardiso")
    with pytest.raises(ValueError, match="eps_eig"):
        problem.solve_fluctuation(np.zeros((n_el, 3)))
    with pytest.raises(ValueError, match="eps_eig"):
        problem.element_stress(MACRO_STRAIN, np.zeros(n_dofs), np.zeros((n_el + 1, 2, 2)))
    with pytest.raises(ValueError, match="E must"):
        problem.element_stress(np.zeros(3), np.zeros(n_dofs), np.zeros((n_el, 2, 2)))
    with pytest.raises(ValueError, match="u must"):
        problem.element_strain(np.zeros(n_dofs - 2))
    with pytest.raises(ValueError, match="load must"):
        problem.solve_load(np.zeros((n_dofs, 1)))
    with pytest.raises(ValueError, match="rhs"):
        problem.factor.solve(np.zeros(3))
    with pytest.raises(TypeError, match="mesh"):
        ElasticProblem("mesh", MODULI)


# --- single-element Eshelby inclusion vs the exact far field -------------------------------

RING_EDGES_H = np.arange(8.0, 20.5, 2.0)  # rings [8h, 10h), ..., [18h, 20h)
IMAGE_RANGE = 4  # periodic images summed over |i|, |j| <= 4 boxes (converged to < 1e-4)


def _ring_amplitudes(measured, theory, radius_h):
    """Least-squares ``a`` of ``measured ~ a * theory + b`` on each ring, shape (3, n_rings)."""
    amplitudes = np.empty((3, len(RING_EDGES_H) - 1))
    for k, (lo, hi) in enumerate(zip(RING_EDGES_H[:-1], RING_EDGES_H[1:], strict=True)):
        ring = (radius_h >= lo) & (radius_h < hi)
        for c in range(3):
            design = np.column_stack([theory[c, ring], np.ones(int(ring.sum()))])
            amplitudes[c, k] = np.linalg.lstsq(design, measured[c, ring], rcond=None)[0][0]
    return amplitudes


@pytest.mark.parametrize("psi_deg", [0.0, 30.0])
def test_single_element_eigenstrain_matches_exact_eshelby_far_field(problem_80, psi_deg):
    """One element of an n = 80 mesh gets the pure-shear eigenstrain eps* (cos2psi (xx - yy) +
    sin2psi (xy + yx)); (p, sigma, sigma_xy) at the element centroids on rings 8h <= r < 20h
    (minimum-image distance from the source centroid) are compared with the exact point-source far
    field of strength eps* A_e.

    Comparison: on each 2h-wide ring the least-squares amplitude ``a`` of measured ~ a theory + b.
    The constant ``b`` absorbs the uniform stress -C:eps* A_e / (lx ly) that the fixed macroscopic
    strain imposes on a periodic cell (5-30% of the sigma field on these rings). Because the cell is
    periodic, the theory field is the exact far field summed over the source's periodic images;
    without the image sum the measured amplitude drifts up to 1.03 on the outermost ring (the
    images' field grows relative to the source's like (r/L)^4); with it all rings give 0.98-1.01.

    Tolerance 3%, fixed before measuring: the P1 solution's remaining errors at r >= 8h are the
    source element's finite size and shape (higher multipoles, relative size ~(h/r)^2 <= 1.6%) and
    the piecewise-constant sampling of a field varying on the scale r, averaged over hundreds of
    elements per ring; 3% is twice that bound.
    """
    mesh = problem_80.mesh
    psi = math.radians(psi_deg)
    centroids = mesh.centroids()
    source = int(np.argmin(np.linalg.norm(centroids - 0.5 * mesh.box, axis=1)))
    eps_eig = np.zeros((mesh.n_el, 2, 2))
    eps_eig[source] = [
        [math.cos(2 * psi), math.sin(2 * psi)],
        [math.sin(2 * psi), -math.cos(2 * psi)],
    ]
    _, stress = problem_80.equilibrium_state(np.zeros((2, 2)), eps_eig)
    offset = centroids - centroids[source]
    offset -= np.round(offset / mesh.box) * mesh.box
    radius_h = np.hypot(offset[:, 0], offset[:, 1]) / mesh.h
    sampled = (radius_h >= RING_EDGES_H[0]) & (radius_h < RING_EDGES_H[-1])
    measured = np.array(pressure_and_shear(stress[:, sampled]))
    theory = periodic_far_field(
        offset[sampled, 0],
        offset[sampled, 1],
        mesh.box,
        mu=MODULI.mu,
        K=MODULI.K,
        area=problem_80.areas[source],
        psi=psi,
        images=IMAGE_RANGE,
    )
    amplitudes = _ring_amplitudes(measured, theory, radius_h[sampled])
    assert np.all(np.abs(amplitudes - 1.0) < 0.03), np.round(amplitudes, 4)


@given(mu=strategies.shear_modulus, ratio=strategies.bulk_over_shear, stress=strategies.amplitude)
def test_loading_strain_is_hookes_law_of_each_geometry(mu, ratio, stress):
    """The one strength -> strain-unit conversion: ``sigma / (2 mu)`` (periodic shear) and
    ``2 q / E'`` with ``E'`` the uniaxial plane-strain stiffness of Hooke's law (``s_xx = 0``)."""
    moduli = ElasticModuli(mu=mu, K=ratio * mu)
    assert moduli.loading_strain(stress) == stress / (2.0 * mu)
    c = moduli.voigt_matrix()
    uniaxial = c[1, 1] - c[1, 0] * c[0, 1] / c[0, 0]  # s_yy / e_yy with s_xx = 0 (e_xx free)
    assert moduli.plane_strain_young == pytest.approx(uniaxial, rel=1e-12)
    assert moduli.loading_strain(stress, "biaxial") == pytest.approx(
        2.0 * stress / uniaxial, rel=1e-12, abs=1e-300
    )
    with pytest.raises(ValueError, match="geometry"):
        moduli.loading_strain(stress, "annulus")


@given(phi=strategies.phi_deg, pressure=st.floats(min_value=0.01, max_value=20.0))
def test_at_the_nominal_yield_strain_a_uniform_sample_meets_mohr_coulomb(phi, pressure):
    """Loaded elastically to ``eps_y``, a uniform sample of mean cohesion c lies on its envelope:
    periodic ``sigma = 2 mu eps_y = p sin(phi) + c cos(phi)``; biaxial ``q = E' eps_a / 2`` with
    ``q = s sin(phi) + c cos(phi)`` at the mean stress ``s = p + q``."""
    from mcepm.sim.parameters import LoadingParameters, MaterialParameters, nominal_yield_strain

    material = MaterialParameters(phi_deg=phi)
    loading = LoadingParameters(pressure=pressure)
    moduli = ElasticModuli(mu=material.mu, K=material.K)
    sin, cos, c = math.sin(material.phi), math.cos(material.phi), material.cohesion_mean
    sigma = 2.0 * moduli.mu * nominal_yield_strain(material, loading)
    assert sigma == pytest.approx(pressure * sin + c * cos, rel=1e-12)
    q = moduli.plane_strain_young * nominal_yield_strain(material, loading, "biaxial") / 2.0
    assert q == pytest.approx((pressure + q) * sin + c * cos, rel=1e-10)
