"""The biaxial sample: its mesh, exact homogeneous states, equilibrium, the single-inclusion far
field, and the refusal of every invalid geometry value."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.mesh_checks import element_angles_deg, mesh_quality
from mcepm.sim.mesh_rectangle import SIDES, build_rectangle_mesh, check_rectangle_conformity
from mcepm.sim.model import build_model
from mcepm.sim.parameters import RunParameters
from mcepm.sim.preparation import prepare


def _biaxial(n=16, **changes):
    return RunParameters().replace(mesh__n=n, mesh__geometry="biaxial", **changes)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rectangle_mesh_tiles_the_sample_and_is_irregular(seed):
    mesh = build_rectangle_mesh(24, lx=1.0, ly=2.0, rng=np.random.default_rng(seed))
    check_rectangle_conformity(mesh)
    assert mesh.h == pytest.approx(1.0 / 24)
    assert len(mesh.boundary["bottom"]) == len(mesh.boundary["top"]) == 25
    assert len(mesh.boundary["left"]) == len(mesh.boundary["right"]) == 49
    quality = mesh_quality(mesh)
    # the periodic builder's quality rules: no sliver, and not a crystal (six-fold valence < 70 %)
    assert quality.min_angle_deg > 20.0 and quality.mean_min_angle_deg > 45.0
    assert quality.six_fold_fraction < 0.7
    assert element_angles_deg(mesh).sum(axis=1) == pytest.approx(180.0)


def test_rectangle_mesh_is_reproducible_from_the_generator():
    a = build_rectangle_mesh(12, rng=np.random.default_rng(4))
    b = build_rectangle_mesh(12, rng=np.random.default_rng(4))
    assert np.array_equal(a.nodes, b.nodes) and np.array_equal(a.triangles, b.triangles)
    for side in SIDES:
        assert np.array_equal(a.boundary[side], b.boundary[side])


@pytest.mark.parametrize("platens", ["frictionless", "rough"])
def test_pure_confinement_is_the_uniform_stress_minus_p_identity(platens):
    model = build_model(_biaxial(loading__pressure=6.0, loading__platens=platens))
    stress = model.exact_stress(0.0, np.zeros((3, model.n_el)))
    np.testing.assert_allclose(
        stress, np.array([[-6.0], [-6.0], [0.0]]) + 0 * stress, rtol=0, atol=1e-13
    )


def test_frictionless_uniaxial_response_is_plane_strain_hooke():
    model = build_model(_biaxial(loading__pressure=8.0))
    moduli = model.problem.moduli
    young = moduli.plane_strain_young
    assert young == pytest.approx(8.0 / 3.0)  # E' = 4 K mu / (K + mu) at K = 2, mu = 1
    strain = 0.37
    stress = model.exact_stress(strain, np.zeros((3, model.n_el)))
    expected = np.array([[-8.0], [-8.0 - young * strain], [0.0]])
    np.testing.assert_allclose(stress, expected + 0 * stress, rtol=0, atol=1e-12)
    eps_v, sigma_1, sigma_3 = model.biaxial_record(stress, np.zeros((3, model.n_el)))
    assert sigma_1 == pytest.approx(8.0 + young * strain, rel=1e-14)
    assert sigma_3 == pytest.approx(8.0, rel=1e-14)
    assert eps_v == pytest.approx((moduli.poisson_ratio - 1.0) * strain, rel=1e-12)


def test_rough_platens_stiffen_the_sample_within_the_exact_bounds():
    # Rough platens add lateral constraint: the mean axial stiffness lies between the free-sided
    # E' and the fully confined lambda + 2 mu (exact bounds), and a taller sample is closer to E'.
    moduli = ElasticModuli()
    stiffness = {}
    for aspect in (1.0, 3.0):
        model = build_model(_biaxial(loading__platens="rough", mesh__aspect=aspect))
        stress = model.exact_stress(1.0, np.zeros((3, model.n_el))) - model.exact_stress(
            0.0, np.zeros((3, model.n_el))
        )
        stiffness[aspect] = (
            model.biaxial_record(
                stress + np.array([[-8.0], [-8.0], [0.0]]), np.zeros((3, model.n_el))
            )[1]
            - 8.0
        )
    young = moduli.plane_strain_young
    assert young < stiffness[3.0] < stiffness[1.0] < moduli.lam + 2.0 * moduli.mu


@pytest.mark.parametrize("platens", ["frictionless", "rough"])
def test_equilibrium_residual_after_a_solve_is_at_machine_precision(platens):
    model = build_model(_biaxial(n=20, loading__platens=platens))
    rng = np.random.default_rng(7)
    eigen = rng.normal(size=(model.n_el, 2, 2))
    u = model.problem.solve_fluctuation(eigen)
    assert model.problem.equilibrium_residual(u, eigen) < 1e-10
    fixed = model.problem.fixed_dofs
    assert np.all(u[fixed] == 0.0)


def test_prepared_sample_is_equilibrated_with_sigma_1_equal_to_sigma_3():
    # Betti: a zero-mean eigenstrain exerts no net force on frictionless platens
    model = build_model(_biaxial(n=16))
    state = prepare(model, np.random.default_rng(3))
    eps_v, sigma_1, sigma_3 = model.biaxial_record(state.stress, state.eigenstrain)
    assert sigma_1 == pytest.approx(8.0, abs=1e-12) and sigma_3 == pytest.approx(8.0, abs=1e-12)
    assert abs(eps_v) < 1e-12
    assert state.stress.std(axis=1).max() > 0.1  # random stresses, not the uniform state


def test_single_element_field_in_a_large_sample_matches_the_exact_far_field():
    """A unit shear eigenstrain in the element nearest the centre of a 3 x 6 sample (n = 120
    across, h = W/120): ring amplitudes on [8h, 12h), [12h, 16h), [16h, 20h) within 3 % of the
    infinite medium (:func:`mcepm.theory.eshelby_far_field`). Image-field bound: the free sides
    are at d = 60 h, the platens at 120 h. The boundary's correction field is that of image
    sources at distance ~2d; on a ring of radius r its part with the far field's angular pattern
    is of relative order (r / 2d)^2, <= 2.8 % at r = 20 h (its uniform part is absorbed by the
    ring offset). Measured on a 2 x 4 sample (d = 40 h, bound 6 %): pressure amplitudes 0.996,
    0.987, 0.959 on the three rings -- the growth with r is the boundary's, so the sample was
    enlarged until the bound is below the tolerance."""
    from mcepm.theory import eshelby_far_field
    from mcepm.validation.observables.far_field import ring_amplitudes

    parameters = _biaxial(
        n=120,
        mesh__lx=3.0,
        mesh__smoothing_sweeps=6,
        loading__pressure=0.0,
        dynamics__cache_megabytes=0.0,
    )
    model = build_model(parameters)
    centroids = model.mesh.centroids()
    centre = model.mesh.box / 2
    source = int(np.argmin(np.hypot(*(centroids - centre).T)))
    eigen = np.zeros((3, model.n_el))
    eigen[:, source] = [1.0, -1.0, 0.0]
    stress = model.exact_stress(0.0, eigen)
    pressure = -0.5 * (stress[0] + stress[1])
    measured = np.array([pressure, 0.5 * (stress[0] - stress[1]), stress[2]])
    offset = centroids - centroids[source]
    radius_h = np.hypot(*offset.T) / model.mesh.h
    sampled = (radius_h >= 8.0) & (radius_h < 20.0)
    theory = np.asarray(
        eshelby_far_field(
            offset[sampled, 0], offset[sampled, 1], mu=1.0, K=2.0, area=float(model.areas[source])
        )
    )
    amplitudes = ring_amplitudes(
        measured[:, sampled], theory, radius_h[sampled], (8.0, 12.0, 16.0), 4.0
    )
    for component in ("pressure", "shear"):
        assert np.all(np.abs(amplitudes[component] - 1.0) < 0.03), (component, amplitudes)


@pytest.mark.parametrize(
    "changes, fragment",
    [
        ({"mesh__geometry": "box"}, "mesh.geometry must be one of"),
        (
            {"mesh__geometry": "biaxial", "mesh__aspect": 0.0},
            "mesh.aspect must lie in [0.0625, 16]",
        ),
        (
            {"mesh__geometry": "biaxial", "mesh__aspect": -1.0},
            "mesh.aspect must lie in [0.0625, 16]",
        ),
        (
            {"mesh__geometry": "biaxial", "mesh__aspect": 1e300},
            "mesh.aspect must lie in [0.0625, 16]",
        ),
        ({"mesh__aspect": 2.0}, "mesh.aspect is the biaxial sample's H/W"),
        ({"mesh__geometry": "biaxial", "mesh__ly": 2.0}, "mesh.ly is the periodic cell's height"),
        (
            {"loading__platens": "rough"},
            "loading.platens applies to mesh.geometry = 'biaxial' only",
        ),
        (
            {"mesh__geometry": "biaxial", "loading__platens": "glued"},
            "loading.platens must be one of",
        ),
        ({"mesh__geometry": "biaxial", "loading__beta_deg": 15.0}, "loading.beta_deg must be 0"),
        (
            {"mesh__geometry": "biaxial", "loading__pressure": -1.0},
            "loading.pressure must lie in [0",
        ),
    ],
)
def test_every_invalid_geometry_value_is_one_clear_error(changes, fragment):
    with pytest.raises(ValueError) as error:
        RunParameters().replace(**changes)
    assert fragment in str(error.value)
    assert "\n" not in str(error.value)


def test_a_periodic_run_keeps_its_cache_key():
    from mcepm.sim.simulation import _result_defining

    data = _result_defining(RunParameters())
    assert "geometry" not in data["mesh"] and "platens" not in data["loading"]
    assert _result_defining(_biaxial())["mesh"]["geometry"] == "biaxial"
    # an unset aspect or platen mode and its explicit default are one run
    assert _result_defining(_biaxial()) == _result_defining(
        _biaxial(mesh__aspect=2.0, loading__platens="frictionless")
    )
    assert _result_defining(_biaxial()) != _result_defining(_biaxial(loading__platens="rough"))
    assert math.isfinite(RunParameters().mesh.height)


# --- whole runs: the one driver, records, run files, resume, export, CLI -------------------------

RUN = _biaxial(n=10, mesh__smoothing_sweeps=5, loading__strain_max=40.0, seed=2).replace(
    output__snapshot_strains=(20.0,), dynamics__resolve_interval=41
)


@pytest.fixture(scope="module")
def biaxial_run(tmp_path_factory):
    from mcepm.sim.simulation import run_simulation

    return run_simulation(RUN, tmp_path_factory.mktemp("biaxial") / "run.h5")


def test_run_records_the_biaxial_test(biaxial_run):
    from mcepm.sim.run_file import read_run

    run = read_run(biaxial_run)
    records = run.records
    assert run.complete and run.mesh["geometry"] == "biaxial"
    assert set(SIDES) <= {name.removeprefix("boundary_") for name in run.mesh}
    n_rows = records["strain"].size
    for name in ("eps_v", "sigma_1", "sigma_3"):
        assert records[name].shape == (n_rows,)
    # sigma_3 is the membrane's p by equilibrium (float32 column sums between exact re-solves)
    np.testing.assert_allclose(records["sigma_3"], 8.0, rtol=1e-6)
    # q and s of the recorded (sigma, p) columns are the principal stresses' half sum/difference
    np.testing.assert_allclose(
        records["sigma"], 0.5 * (records["sigma_1"] - records["sigma_3"]), atol=1e-9
    )
    np.testing.assert_allclose(
        records["p"], 0.5 * (records["sigma_1"] + records["sigma_3"]), atol=1e-9
    )
    # isochoric plastic flow: the area change is the elastic one, -(s - p) / K
    np.testing.assert_allclose(records["eps_v"], -(records["p"] - 8.0) / 2.0, atol=1e-8)
    assert records["event_element"].size > 0 and records["sigma"].max() > 8.0
    assert records["strain"][-1] == pytest.approx(RUN.loading.strain_max)


def test_incremental_stress_matches_an_exact_solve_at_the_end(biaxial_run):
    from mcepm.sim.run_file import read_run

    run = read_run(biaxial_run)
    model = build_model(run.parameters)
    exact = model.exact_stress(run.state.strain, run.state.eigenstrain)
    assert np.max(np.abs(run.state.stress - exact)) < 1e-5 * 8.0


def test_biaxial_resume_after_interruption_is_bit_identical(biaxial_run, tmp_path):
    import h5py

    from mcepm.sim.simulation import checkpoint_path, run_simulation

    class Interrupted(Exception):
        pass

    out = tmp_path / "run.h5"
    parameters = RUN.replace(output__checkpoint_seconds=0.01)
    calls = {"n": 0}

    def interrupt(state, *_):
        calls["n"] += 1
        if calls["n"] == 2:
            raise Interrupted

    with pytest.raises(Interrupted):
        run_simulation(parameters, out, on_checkpoint=interrupt)
    assert checkpoint_path(out).exists()
    run_simulation(parameters, out, resume=True)
    with h5py.File(out) as resumed, h5py.File(biaxial_run) as reference:
        for group in ("records", "state"):
            for name in reference[group]:
                assert np.array_equal(resumed[group][name][()], reference[group][name][()]), name


def test_biaxial_snapshot_exports_for_paraview(biaxial_run, tmp_path):
    import meshio

    from mcepm.cli import main

    out = tmp_path / "final.vtu"
    assert main(["export", str(biaxial_run), "--out", str(out)]) == 0
    assert meshio.read(out).cells[0].data.shape[1] == 3


def test_cli_runs_a_biaxial_sample(tmp_path, capsys):
    from mcepm.cli import main
    from mcepm.sim.run_file import read_run

    out = tmp_path / "b.h5"
    assert (
        main(
            [
                "run",
                "--geometry",
                "biaxial",
                "--aspect",
                "1.5",
                "--platens",
                "rough",
                "--n",
                "8",
                "--strain-max",
                "5",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    parameters = read_run(out).parameters
    assert parameters.mesh.geometry == "biaxial" and parameters.mesh.aspect == 1.5
    assert parameters.loading.platens == "rough"
    assert main(["run", "--aspect", "1.5", "--out", str(tmp_path / "x.h5"), "--quiet"]) == 2
    assert "mesh.aspect is the biaxial sample's H/W" in capsys.readouterr().err
