"""The coarse far field (mcepm.sim.coarse_far_field) and its backend: the fit's weights reproduce
linear fields, spreading keeps a source's moment and position, the coarse field is as close to the
fine mesh's exact columns as measured (in the biaxial sample, where no continuum kernel is) and
keeps the sample's mean, the late part is the tapered coarse field (so near plus late part is the
finite-element field within R / 2), runs stay near the exact model and resume bit for bit, and
the backend's parameters are checked without touching earlier cache keys."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.sim.coarse_far_field import MIN_NEIGHBOURS, CoarseFarField, fit_weights
from mcepm.sim.model import build_model
from mcepm.sim.parameters import DynamicsParameters, preset
from mcepm.sim.periodic_kernel import periodic_eshelby_kernel
from mcepm.sim.simulation import parameters_hash

#: Rings of target distances (fine spacings) on which the coarse field is compared.
INNER, OUTER = (12.0, 24.0), (24.0, 48.0)


def _model(geometry: str, n: int, **dynamics):
    base = preset("quick") if geometry == "periodic" else preset("quick", "biaxial")
    changes = {f"dynamics__{key}": value for key, value in dynamics.items()}
    return build_model(base.replace(mesh__n=n, seed=1, **changes))


def _coarse_backend(geometry: str, n: int, **dynamics):
    settings = {"near_radius": 12.0, **dynamics}
    return _model(geometry, n, response_backend="coarse_far_field", **settings)


@pytest.mark.parametrize("geometry", ["periodic", "biaxial"])
def test_fit_weights_sum_to_one_and_reproduce_the_point(geometry):
    """Every row of the fit's weights sums to one and maps the coarse centroids onto the point
    (nearest image in the periodic cell): a constant and a linear field are read exactly, at the
    sample's corners too, where the fit's radius grows to take enough centroids."""
    coarse = _model(geometry, 12)
    mesh = coarse.mesh
    rng = np.random.default_rng(0)
    corners = np.array([[0.0, 0.0], [mesh.lx, 0.0], [0.0, mesh.ly], [mesh.lx, mesh.ly]])
    points = np.concatenate([rng.uniform([0, 0], [mesh.lx, mesh.ly], (200, 2)), corners])
    box = (mesh.lx, mesh.ly) if geometry == "periodic" else None
    weights = fit_weights(points, mesh.centroids(), coarse.areas, 1.25 * mesh.h, box)
    assert np.abs(np.asarray(weights.sum(axis=1)).ravel() - 1.0).max() < 1e-12
    assert np.diff(weights.indptr).min() >= MIN_NEIGHBOURS
    centroids = mesh.centroids()
    for row, point in enumerate(points):
        start, stop = weights.indptr[row], weights.indptr[row + 1]
        offset = centroids[weights.indices[start:stop]] - point
        if box is not None:
            offset -= np.round(offset / box) * box
        assert np.abs(weights.data[start:stop] @ offset).max() < 1e-12 * mesh.lx
    with pytest.raises(ValueError, match="radius must be a finite length > 0"):
        fit_weights(points, centroids, coarse.areas, 0.0)


def test_spreading_keeps_the_source_moment_and_its_position():
    """The coarse eigenstrain of a fine source ``s`` has the moment ``A_s`` and the first moment
    ``A_s x_s`` (coarse areas times weights), so the coarse field's leading multipole terms are
    the source's."""
    far = _coarse_backend("biaxial", 32).near_field.far_grid
    fine = _model("biaxial", 32)
    coarse_areas = far.coarse.problem.areas
    coarse_centroids = far.coarse.problem.mesh.centroids()
    moment = np.asarray(far.spread.T @ coarse_areas).ravel()  # (n_el,)
    np.testing.assert_allclose(moment, fine.areas, rtol=1e-12)
    first = far.spread.T @ (coarse_areas[:, None] * coarse_centroids)  # (n_el, 2)
    np.testing.assert_allclose(
        first, fine.areas[:, None] * fine.mesh.centroids(), rtol=0, atol=1e-12
    )


def test_the_coarse_field_has_the_exact_sample_mean():
    """Biaxial N = 32: for sources in the middle, at a membrane, at a platen and in a corner, the
    sample-mean stress of the coarse field (read, with its uniform term) is the exact model's to
    rounding: the coarse mesh carries the spread source's moment under the same boundary
    conditions, and the uniform term undoes the fit's cut disks along the sides (without it the
    mean from a source at a side was 7-55 % off, N = 48, 2026-12-25)."""
    model = _coarse_backend("biaxial", 32)
    far = model.near_field.far_grid
    mesh, areas = model.mesh, model.areas
    centroids, h = mesh.centroids(), mesh.h
    points = [(0.5 * mesh.lx, 0.5 * mesh.ly), (0.5 * h, 0.4 * mesh.ly), (0.6 * mesh.lx, 0.4 * h)]
    points.append((0.5 * h, 0.5 * h))
    increments = np.array([[1e-3], [-1e-3], [5e-4]])
    for point in points:
        source = np.array([int(np.argmin(np.hypot(*(centroids - point).T)))])
        exact = model.response.full(source, increments) @ areas / areas.sum()
        coarse = far.voigt_stress(source, increments) @ areas / areas.sum()
        assert np.abs(coarse - exact).max() < 1e-9 * np.abs(exact).max()


@pytest.mark.parametrize("geometry", ["periodic", "biaxial"])
def test_an_elements_own_field_from_coarse_columns_is_its_solved_field(geometry):
    """At an element's near elements, its own coarse field made from the coarse mesh's columns
    (one per coarse element, packed in one table when the model is built) is the field of its own
    spread source solved directly, to rounding; at the sample's corner and sides too."""
    model = _coarse_backend(geometry, 24, near_radius=6.0)
    near, far = model.near_field, model.near_field.far_grid
    for element in (0, 5, model.n_el // 2, model.n_el - 1):
        at = near.indices[near.offsets[element] : near.offsets[element + 1]]
        solved = far.mode_fields([element], at)
        assert np.abs(far.own_field(element, at) - solved).max() < 1e-12 * np.abs(solved).max()
    offsets, indices, values, constants = far.column_table()
    n_coarse = far.coarse.problem.mesh.n_el
    assert offsets.size == n_coarse + 1 and values.shape == (3 * far.n_modes, indices.size)
    assert constants.shape == (n_coarse, 3 * far.n_modes) and not far._columns


def _ring_error(reference, field, r, ring, h):
    inside = (r >= ring[0] * h) & (r < ring[1] * h)
    error = reference[..., inside] - field[..., inside]
    return float(np.sqrt(np.mean(error**2) / np.mean(reference[..., inside] ** 2)))


def test_the_coarse_field_carries_the_membrane_and_the_platens():
    """Biaxial N = 48, factor 2, fit 1.25: the coarse field of sources 2 h from the membrane and
    from a platen is within 0.15 (RMS) of the exact finite-element column on [12, 24) h and 0.10
    on [24, 48) h, where the infinite plane's kernel misses 0.4-1 of it (the bound: 0.101-0.111 and
    0.044-0.069 measured by ``benchmarks/bench_coarse_far_field.py`` at N = 48 and 80, with the
    fine mesh's own scatter about any smooth field, 0.09, as the floor; the plane kernel's miss:
    ``bench_biaxial_kernel.py``, checked here too)."""
    model = _coarse_backend("biaxial", 48)
    far = model.near_field.far_grid
    mesh = model.mesh
    centroids, h = mesh.centroids(), mesh.h
    kernel = periodic_eshelby_kernel(model.problem.moduli, 1.0, 1.0, volumetric=False)
    for point in ((2.0 * h, 0.5 * mesh.ly), (0.5 * mesh.lx, 2.0 * h)):
        source = int(np.argmin(np.hypot(*(centroids - point).T)))
        column = np.empty((2, 3 * mesh.n_el), dtype=np.float32)
        model.response.compute_column(source, column)
        column = column.reshape(2, 3, -1).astype(float)
        dx, dy = (centroids - centroids[source]).T
        r = np.hypot(dx, dy)
        others = np.flatnonzero(r > 0)
        coarse = far.mode_fields([source], others)
        exact = column[..., others]
        assert _ring_error(exact, coarse, r[others], INNER, h) < 0.15
        assert _ring_error(exact, coarse, r[others], OUTER, h) < 0.10
        plane = model.areas[source] * kernel.plane_field(dx[others], dy[others])
        assert _ring_error(exact, plane, r[others], OUTER, h) > 0.3


@pytest.mark.parametrize("geometry", ["periodic", "biaxial"])
def test_the_late_part_is_the_tapered_coarse_field(geometry):
    """The near part now is ``(1 - w) FE`` and a flush brings ``w G_c``: the coarse field less the
    source's own near it (``far_values``). So the late part vanishes within ``R / 2`` of the source
    (to the float32 rounding of ``far_values``), near part plus late part is the exact change there
    (to the float32 rounding of the stored near field) and the coarse field beyond ``R``."""
    model = _coarse_backend(geometry, 32, near_radius=6.0)
    near = model.near_field
    mesh = model.mesh
    centroids = mesh.centroids()
    source = int(np.argmin(np.hypot(*(centroids - [0.3 * mesh.lx, 0.4 * mesh.ly]).T)))
    increments = np.array([[1e-3], [-1e-3], [4e-4]])
    elements = np.array([source])
    pending = np.zeros((3, mesh.n_el))
    now = near.apply(elements, increments, pending=pending)
    late = near.flush(pending)
    assert not pending.any()
    coarse = near.far_grid.voigt_stress(elements, increments)
    exact = model.response.full(elements, increments)
    separation = centroids - centroids[source]
    if geometry == "periodic":
        separation -= np.round(separation / [mesh.lx, mesh.ly]) * [mesh.lx, mesh.ly]
    r = np.hypot(*separation.T)
    inner, outer = r < 0.5 * near.radius, r >= near.radius
    scale = np.abs(exact).max()
    assert np.abs(late[:, inner]).max() < 1e-7 * scale
    assert np.abs(now + late - exact)[:, inner].max() < 1e-6 * scale
    assert not now[:, outer].any() and np.array_equal(late[:, outer], coarse[:, outer])
    assert np.abs(coarse - exact)[:, inner].max() > 1e-3 * scale  # the coarse field alone is not


@pytest.mark.parametrize("geometry", ["periodic", "biaxial"])
def test_the_fused_flush_has_the_bits_of_the_late_part_shifted(geometry):
    """``flush_in_place`` (spread, solve, read, own part taken off, shift and yield test in one
    compiled pass) gives the stress and the yield candidates of :meth:`flush` shifted by
    ``shift_stress``, bit for bit, with the numba kernels and with their numpy twins, for one
    source and for many (their near lists overlapping), and leaves its scratch zero."""
    from mcepm.sim import kernels

    model = _coarse_backend(geometry, 24, near_radius=6.0)
    near = model.near_field
    n_el = model.mesh.n_el
    previous = kernels.implementation
    results = {}
    try:
        for implementation in ("numba", "numpy") if kernels.compiled else ("numpy",):
            kernels.select(implementation)
            draws = np.random.default_rng(5)
            for trial, count in enumerate((1, 3, 12, 40)):
                elements = np.sort(draws.choice(n_el, count, replace=False))
                near._ensure(elements)  # their near fields and own far values
                assert np.abs(near.far_values[near.offsets[elements[0]]]).max() > 0.0
                shear = draws.normal(size=(2, count)) * 1e-3
                pending = np.zeros((3, n_el))
                pending[:, elements] = [shear[0], -shear[0], shear[1]]
                stress = draws.normal(size=(3, n_el)) + [[-8.0], [-8.0], [0.0]]
                cohesion = np.full(n_el, 2.0)
                active = draws.random(n_el) < 0.1
                reference = stress.copy()
                late = near.flush(pending.copy())
                expected = kernels.shift_stress(reference, late, cohesion, active, 0.9, 0.42)
                started = near.flush_in_place(
                    pending,
                    stress=stress,
                    cohesion=cohesion,
                    active=active,
                    sin_phi=0.9,
                    cos_phi=0.42,
                )
                assert not pending.any() and not near._own.any()
                assert np.array_equal(stress, reference) and np.array_equal(started, expected)
                results[implementation, trial] = stress
    finally:
        kernels.select(previous)
    if kernels.compiled:
        for trial in range(4):
            assert np.array_equal(results["numba", trial], results["numpy", trial])


def test_own_and_class_fields_have_the_same_bits_with_either_kernel_set():
    """An element's own coarse field (from the coarse columns) and a class's field (probing's
    subtraction) read at fine elements by the compiled ``read_rows`` give the numpy twin's bits
    (scipy's row slice and product)."""
    from mcepm.sim import kernels

    if kernels.compiled is None:
        pytest.skip("numba is not installed")
    grid = _coarse_backend("biaxial", 24, near_radius=6.0).near_field.far_grid
    at = np.arange(0, grid.n_el, 7)
    previous = kernels.implementation
    fields = {}
    try:
        for implementation in ("numba", "numpy"):
            kernels.select(implementation)
            fields[implementation] = (
                *grid.own_field_parts(11, at),
                *grid.mode_field_parts(np.array([3, 400, 900]), at),
            )
    finally:
        kernels.select(previous)
    for compiled, twin in zip(fields["numba"], fields["numpy"], strict=True):
        assert np.array_equal(compiled, twin)
    assert np.abs(fields["numba"][0]).max() > 0.0


def test_a_biaxial_run_with_the_coarse_backend_stays_near_the_exact_one():
    """Biaxial N = 24 to the quick preset's end: the coarse backend's peak of sigma is within
    5 % of the exact model's (a run that diverges, as one with an untapered late part did, ends
    orders of magnitude off), and after its last avalanche the stress is within 5 % (RMS) of the
    exact solution for its eigenstrains (the late coarse parts since the last exact re-solve)."""
    from mcepm.sim.preparation import prepare
    from mcepm.sim.records import RunRecorder
    from mcepm.sim.run_loop import advance

    peaks = {}
    for backend in ("exact", "coarse_far_field"):
        parameters = preset("quick", "biaxial").replace(
            mesh__n=24, seed=7, dynamics__response_backend=backend
        )
        model = build_model(parameters)
        rng = np.random.default_rng([parameters.seed, 1])
        recorder = RunRecorder()
        state = advance(model, prepare(model, rng), rng, recorder)
        records = recorder.to_arrays()
        peaks[backend] = float(np.max(np.abs(records["sigma"])))
        if backend == "coarse_far_field":
            exact = model.exact_stress(state.strain, state.eigenstrain)
            error = np.sqrt(np.mean((state.stress - exact) ** 2) / np.mean(exact**2))
            assert error < 0.05
    assert abs(peaks["coarse_far_field"] - peaks["exact"]) < 0.05 * peaks["exact"]


def test_probing_in_the_biaxial_sample_takes_the_coarse_class_field_off():
    """Biaxial N = 40, R = 6 h, classes 20 h apart (shared solves, 2 x 4 tiles): the probed near
    fields, the class's coarse field less the member's own taken off, against the on-demand ones
    (the columns), relative to the self term: what stays is the other members' fields less their
    coarse fields, at >= 14 h. Measured 2026-12-25 (the near fields weighted by ``1 - w``): median
    1.2e-4, largest 5.0e-4, against 2.5e-3 and 5.3e-3 with the other members' fields left in
    (``subtract=False``); asserted: the subtraction takes off at least nine tenths of the median
    and leaves no member worse than a quarter of the unsubtracted median."""
    from mcepm.sim.probing import probe_near_fields

    settings = dict(near_radius=6.0, probe_separation=20.0)
    probed = _coarse_backend("biaxial", 40, near_field_construction="probing", **settings)
    near = probed.near_field
    assert near.probe_counts["classes"] < probed.n_el  # classes share solves
    on_demand = _coarse_backend("biaxial", 40, **settings).near_field
    elements = np.arange(0, probed.n_el, 97)
    on_demand._ensure(elements)

    def errors_of(values):
        out = []
        for element in elements.tolist():
            pairs = slice(near.offsets[element], near.offsets[element + 1])
            reference = on_demand.values[pairs]
            out.append(np.abs(values[pairs] - reference).max() / np.abs(reference).max())
        return np.array(out)

    errors = errors_of(near.values)
    bare = _coarse_backend("biaxial", 40, **settings).near_field
    probe_near_fields(bare, None, separation=20.0 * probed.mesh.h, subtract=False)
    bare_errors = errors_of(bare.values)
    assert np.median(errors) < 0.1 * np.median(bare_errors)
    assert errors.max() < 0.25 * np.median(bare_errors)


def test_a_biaxial_run_with_the_coarse_backend_and_probing_is_recorded(tmp_path):
    """``mcepm run --geometry biaxial --backend coarse_far_field --near-fields probing`` runs past
    its first avalanches, flushes through the coarse mesh and records its settings."""
    from mcepm.cli import main
    from mcepm.sim.run_file import read_run

    out = tmp_path / "coarse.h5"
    arguments = ["run", "--geometry", "biaxial", "--n", "24", "--backend", "coarse_far_field"]
    arguments += ["--near-fields", "probing", "--strain-max", "0.03", "--out", str(out)]
    assert main([*arguments, "--quiet"]) == 0
    run = read_run(out)
    dynamics = run.parameters.dynamics
    assert dynamics.response_backend == "coarse_far_field"
    assert dynamics.near_field_construction == "probing" and dynamics.coarse_factor == 2.0


def test_resume_with_the_coarse_backend_is_bit_identical(tmp_path):
    """A biaxial run with the coarse backend (N = 16, coarse mesh of 8 cells across) interrupted
    at a checkpoint and resumed ends as the run made in one go, bit for bit (the coarse mesh is
    rebuilt from the run's parameters; its near fields reloaded from beside the checkpoint)."""
    from resume import assert_resume_is_bit_identical

    base = preset("quick", "biaxial")
    parameters = base.replace(
        mesh__n=16,
        seed=5,
        loading__strain_max=0.25 * base.loading.strain_max,
        output__checkpoint_seconds=1e-6,  # at every pass of the run loop: many checkpoints
        dynamics__response_backend="coarse_far_field",
    )
    resumed, _ = assert_resume_is_bit_identical(parameters, tmp_path)
    assert resumed.parameters.dynamics.response_backend == "coarse_far_field"


def test_coarse_parameters_are_checked_and_other_keys_unchanged():
    """Each parameter's bad values are refused naming it and its range; the coarse mesh must keep
    8 cells across; the two settings are in the key of a coarse run only."""
    for kwargs, text in (
        (dict(coarse_factor=1.0), r"dynamics.coarse_factor must lie in \(1, 8\]"),
        (dict(coarse_factor=9.0), r"dynamics.coarse_factor must lie in \(1, 8\]"),
        (dict(coarse_fit=0.25), r"dynamics.coarse_fit must lie in \[0.5, 4\]"),
    ):
        with pytest.raises(ValueError, match=text):
            DynamicsParameters(**kwargs)
    base = preset("quick", mesh__n=24)
    with pytest.raises(ValueError, match="dynamics.coarse_factor must be at most mesh.n / 7.5"):
        base.replace(dynamics__response_backend="coarse_far_field", dynamics__coarse_factor=4.0)
    assert parameters_hash(base.replace(dynamics__coarse_factor=3.0)) == parameters_hash(base)
    near = base.replace(dynamics__response_backend="near_field")
    assert parameters_hash(near.replace(dynamics__coarse_fit=2.0)) == parameters_hash(near)
    coarse = base.replace(dynamics__response_backend="coarse_far_field")
    assert parameters_hash(coarse) != parameters_hash(near)
    assert parameters_hash(coarse.replace(dynamics__coarse_factor=2.5)) != parameters_hash(coarse)


def test_the_operator_refuses_bad_settings():
    model = _model("periodic", 16)
    centroids, areas = model.mesh.centroids(), model.areas
    with pytest.raises(ValueError, match="fit must be a number of coarse spacings > 0"):
        CoarseFarField(model.response, centroids, areas, radius=0.1, fit=0.0)
    with pytest.raises(ValueError, match="radius must be a finite length > 0"):
        CoarseFarField(model.response, centroids, areas, radius=float("nan"), fit=1.25)
