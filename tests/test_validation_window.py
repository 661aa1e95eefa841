"""Measuring in a sample with edges: the window, correlations without wrap, the band direction,
and the reduction of a real biaxial run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mcepm.sim.mesh_rectangle import build_rectangle_mesh
from mcepm.validation.observables.biaxial_analysis import band_angle
from mcepm.validation.observables.window import MeasurementWindow, window_correlation


def _window(n=32, margin_h=4.0, cells_per_h=2):
    mesh = build_rectangle_mesh(n, lx=1.0, ly=2.0, rng=np.random.default_rng(0), smoothing_sweeps=3)
    window = MeasurementWindow.build(
        mesh.centroids(), (1.0, 2.0), mesh.h, margin=margin_h * mesh.h, cells_per_h=cells_per_h
    )
    return mesh, window


def test_window_leaves_out_the_boundary_layer():
    mesh, window = _window()
    x0, y0, x1, y1 = window.bounds
    assert (x0, y0) == pytest.approx((4 * mesh.h, 4 * mesh.h))
    assert (x1, y1) == pytest.approx((1 - 4 * mesh.h, 2 - 4 * mesh.h))
    c = mesh.centroids()
    assert np.array_equal(
        window.inside, (c[:, 0] >= x0) & (c[:, 0] < x1) & (c[:, 1] >= y0) & (c[:, 1] < y1)
    )
    # every cell takes its nearest element's value (no zero stripes at the window's edges)
    values = np.arange(mesh.n_el, dtype=float) + 1.0
    rho = window.density(values * mesh.areas(), mesh.areas())
    np.testing.assert_allclose(rho, values[window.index])
    assert np.all(rho > 0)
    nearest_outside = ~window.inside[window.index]
    assert nearest_outside.mean() < 0.05  # only along the edges, within a cell
    for bad, match in (
        (0.6, "margin must lie in"),
        (None, "margin must lie in"),
        (-0.1, "margin must lie in"),
    ):
        with pytest.raises(ValueError, match=match):
            MeasurementWindow.build(c, (1.0, 2.0), mesh.h, margin=bad)
    with pytest.raises(ValueError, match="sample must be"):
        MeasurementWindow.build(c, (1.0,), mesh.h, margin=0.1)


def test_correlation_equals_the_direct_sum_over_the_window_pairs():
    _, window = _window(n=12)
    rng = np.random.default_rng(1)
    a = rng.normal(size=window.shape)
    b = rng.normal(size=window.shape)
    cmap = window_correlation(window, a, b, connected=False)
    ny, nx = window.shape
    for lag_y, lag_x in ((0, 0), (1, 2), (-3, 1), (5, -4), (ny - 2, 0)):
        rows = slice(max(0, -lag_y), min(ny, ny - lag_y))
        cols = slice(max(0, -lag_x), min(nx, nx - lag_x))
        shifted = b[rows.start + lag_y : rows.stop + lag_y, cols.start + lag_x : cols.stop + lag_x]
        expected = np.mean(a[rows, cols] * shifted)
        assert cmap.values[ny + lag_y, nx + lag_x] == pytest.approx(expected, abs=1e-12)
    dx, dy = window.cell
    assert cmap.x[nx + 2] == pytest.approx(2 * dx) and cmap.y[ny - 3] == pytest.approx(-3 * dy)


def test_correlation_stacks_must_match():
    _, window = _window(n=12)
    a = np.zeros((2,) + window.shape)
    with pytest.raises(ValueError, match="same shape"):
        window_correlation(window, a, a[:1])


def test_connected_correlation_of_a_uniform_field_vanishes():
    _, window = _window(n=12)
    cmap = window_correlation(window, np.full(window.shape, 3.0))
    assert np.max(np.abs(cmap.values)) < 1e-12


@pytest.mark.parametrize("angle", [55.0, 62.0, 118.0])
def test_band_direction_of_a_straight_band_in_the_window(angle):
    mesh, window = _window(n=48, cells_per_h=2)
    c = mesh.centroids() - (0.5, 1.0)
    normal = np.array([-math.sin(math.radians(angle)), math.cos(math.radians(angle))])
    distance = c @ normal
    plastic = np.exp(-0.5 * (distance / (2.5 * mesh.h)) ** 2) * (1.0 + 0.3 * (c[:, 1] > 0))
    measured = band_angle(window, plastic, mesh.areas(), r_min_h=3.0, r_max_frac=0.5, bins=72)
    folded = angle if angle <= 90 else 180.0 - angle
    assert measured == pytest.approx(folded, abs=1.5)


@pytest.fixture(scope="module")
def brittle_biaxial_run(tmp_path_factory):
    from mcepm.sim.parameters import nominal_yield_strain, preset
    from mcepm.sim.run_file import read_run
    from mcepm.sim.simulation import run_simulation

    # the default preparation (stress spread 1.0, not the presets' 2.0): a brittle sample
    base = preset("quick", "biaxial", preparation__stress_spread=1.0)
    eps_y = nominal_yield_strain(base.material, base.loading, "biaxial")
    # through the peak (near 0.5 nominal eps_y) into the first strain windows after it
    parameters = base.replace(
        mesh__n=20,
        mesh__smoothing_sweeps=5,
        loading__strain_max=0.8 * eps_y,
        dynamics__cache_megabytes=64.0,
    )
    return read_run(run_simulation(parameters, tmp_path_factory.mktemp("bx") / "run.h5"))


def test_a_biaxial_run_is_reduced_in_its_window(brittle_biaxial_run):
    from mcepm.validation.observables.run_analysis import AnalysisSettings, analyse_run

    analysis = analyse_run(brittle_biaxial_run)
    settings = AnalysisSettings()
    h = 1.0 / 20
    assert analysis.geometry.box == pytest.approx((1 - 8 * h, 2 - 8 * h))
    assert analysis.geometry.h == pytest.approx(h) and analysis.beta_deg == 0.0
    assert analysis.eps_y == pytest.approx(
        2 * brittle_biaxial_run.records["sigma"].max() / (8.0 / 3.0)
    )
    assert analysis.s_maps and all(c >= 0 for c in analysis.s_counts.values())
    # brittle failure: no event starts before the avalanche that makes the peak
    records = brittle_biaxial_run.records
    peak = records["strain"][np.argmax(records["sigma"])]
    assert np.all(records["start_strain"] >= peak)
    assert analysis.c_counts[tuple(settings.window_frac)][2] == 0
    assert analysis.band_angle_deg is None or 45.0 <= analysis.band_angle_deg <= 90.0


@pytest.fixture(scope="module")
def active_biaxial_run(tmp_path_factory):
    """A biaxial sample with the presets' preparation (stress spread 2.0) at phi = 30, through
    theta_max's pre-peak window (the peak near 0.75 nominal eps_y)."""
    from mcepm.sim.parameters import nominal_yield_strain, preset
    from mcepm.sim.run_file import read_run
    from mcepm.sim.simulation import run_simulation

    base = preset("quick", "biaxial", material__phi_deg=30.0, seed=1)  # N = 24
    eps_y = nominal_yield_strain(base.material, base.loading, "biaxial")
    parameters = base.replace(loading__strain_max=1.0 * eps_y, dynamics__cache_megabytes=64.0)
    return read_run(run_simulation(parameters, tmp_path_factory.mktemp("bx") / "run.h5"))


def test_analyse_runs_reads_a_biaxial_case_on_its_window_like_the_suite(active_biaxial_run):
    """``mcepm analyze`` / :func:`mcepm.analyse` measure a biaxial case with the window's
    annulus (``for_window``), as the suite's biaxial rows do, not the periodic cell's quarter."""
    from mcepm.validation.observables.run_analysis import AnalysisSettings, analyse_run
    from mcepm.validation.suite.analysis import analyse_runs
    from mcepm.validation.suite.plan import PRESETS, Case
    from mcepm.validation.suite.rows_biaxial import theta_max_biaxial_rows

    assert active_biaxial_run.parameters.preparation.stress_spread == 2.0
    analysis = analyse_runs([active_biaxial_run], n_boot=20)
    (case,) = analysis.cases
    row = case.theta_max
    assert row.name == "theta_max_phi30_p8_n24"
    suite_row = theta_max_biaxial_rows(
        Case("phi30", 30.0),
        [analyse_run(active_biaxial_run)],
        PRESETS["tiny"],
        AnalysisSettings(),
        np.random.default_rng(0),
    )[0]
    assert row.details["r_range_h"] == suite_row.details["r_range_h"]
    # the window (1 - 8h wide at N = 24) out to half its width, 8 h (a quarter: 4 h, no annulus)
    assert row.details["r_range_h"] == pytest.approx([4.0, 8.0])
    assert row.details["n_pairs"] == suite_row.details["n_pairs"] > 100
    assert row.measured == suite_row.measured is not None
