"""Observables on synthetic runs with known answers: C -> theta_max, S -> theta_sh, persistence.

The synthetic runs (tests/synthetic_runs.py) carry event starts only; the analyses read nothing
else of a run apart from its stress-strain rows (which fix ``eps_y = 1``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sparse

from mcepm.theory import theta_max
from mcepm.validation.observables import (
    AnalysisSettings,
    analyse_run,
    theta_max_measurement,
    theta_sh_measurement,
    theta_sh_versus_strain,
)
from mcepm.validation.observables.activity import run_geometry
from mcepm.validation.observables.angular import annulus_points, harmonic_fit
from mcepm.validation.observables.bias import lobe_bias
from mcepm.validation.observables.correlation import (
    crop_map,
    density_correlation,
    two_time_correlation,
)
from mcepm.validation.observables.density import NearestElementMap, activity_density
from mcepm.validation.observables.two_time import two_time_maps

from strategies_validation import BandGeometry, band_activity
from synthetic_runs import eshelby_lobe_starts, lattice_mesh, make_run

N = 32
S65 = math.sin(math.radians(65.0))


def test_accumulated_two_time_maps_equal_the_direct_correlation():
    rng = np.random.default_rng(0)
    mesh = lattice_mesh(8, rng)
    run = make_run(mesh, 8, 0.0, (np.zeros(0), np.zeros(0, int), np.zeros(0, bool)), 1.0, 2.0)
    geom = run_geometry(run)
    emap = NearestElementMap.build(geom.centroids, geom.box, (32, 32))
    dense = (rng.random((12, geom.n_el)) < 0.05).astype(float)
    dense[[3, 4, 9]] = 0.0  # empty bins count in the strain average
    n_window = 9
    maps = two_time_maps(geom, emap, sparse.csr_matrix(dense), n_window, (0, 1, 3))
    fields = np.stack([activity_density(emap, row, geom.areas) for row in dense])
    for lag in (0, 1, 3):
        early, late = fields[:n_window], fields[lag : n_window + lag]
        for kind, connected in (("raw", False), ("connected", True)):
            direct = two_time_correlation(early, late, geom.box, connected=connected)
            np.testing.assert_allclose(
                maps[lag][kind].values, direct.values, atol=1e-12 * np.abs(direct.values).max()
            )
            assert maps[lag][kind].n_samples == n_window


def test_cropped_maps_give_the_same_annulus_reduction():
    rng = np.random.default_rng(1)
    corr = density_correlation(rng.random((64, 64)), (1.0, 1.0))
    small = crop_map(corr, 0.25)
    assert small.values.shape == (34, 34) and small.x[17] == 0.0 and small.x[-1] >= 0.25
    full = annulus_points(corr.values, corr.x, corr.y, 0.1, 0.25, 2.0, frame_deg=20.0)
    cut = annulus_points(small.values, small.x, small.y, 0.1, 0.25, 2.0, frame_deg=20.0)
    assert sorted(full[1].tolist()) == pytest.approx(sorted(cut[1].tolist()))


@pytest.fixture(scope="module")
def lobe_runs():
    """Two synthetic runs (beta = 0 and 30 deg): each avalanche is a trigger plus one event drawn
    from the positive part of the phi = 65 Eshelby yield-function lobe, rotated with the loading
    axes; 2400 avalanches per run in the pre-peak window."""
    rng = np.random.default_rng(1)
    mesh = lattice_mesh(N, rng)
    runs = []
    for seed, beta in enumerate((0.0, 30.0)):
        starts, avalanches = eshelby_lobe_starts(mesh, N, beta, S65, 2400, (0.25, 1.0), rng)
        runs.append(
            make_run(
                mesh, N, beta, starts, eps_y=1.0, strain_end=1.5, seed=seed, avalanches=avalanches
            )
        )
    settings = AnalysisSettings(lags=(0, 4), extra_windows=())
    return [analyse_run(r, settings) for r in runs], settings


def test_eshelby_lobe_activity_gives_theta_max_through_the_known_estimator_bias(lobe_runs):
    # A pure positive-part lobe as activity: the far-field harmonic estimate must sit at
    # theta_max + the estimator's bias on that shape (computed independently on the ideal lobe,
    # -3.3 deg), per loading angle and pooled. Tolerance 1 deg: the sampling noise of 2400 pairs
    # per run, measured at 0.3-0.6 deg over seeds.
    analyses, settings = lobe_runs
    rng = np.random.default_rng(0)
    bias = lobe_bias((4 * N, 4 * N), (1.0, 1.0), S65, 4.0 / N, 0.25)
    expected = theta_max(65.0) + bias.positive
    assert bias.positive == pytest.approx(-3.31, abs=0.05) and abs(bias.signed) < 1e-6
    for a in analyses:
        m = theta_max_measurement([a], rng, settings=settings, n_boot=0)
        assert m.estimate == pytest.approx(expected, abs=1.0)
    pooled = theta_max_measurement(analyses, rng, settings=settings, n_boot=100)
    assert pooled.estimate == pytest.approx(expected, abs=1.0)
    assert set(pooled.per_beta) == {0.0, 30.0}
    assert pooled.bootstrap is not None and pooled.ci[0] <= pooled.estimate <= pooled.ci[1]


def test_first_generation_map_isolates_the_trigger_response():
    # Each avalanche: trigger, one lobe event in the first sub-step, then 6 events at random
    # elements (a later, uncorrelated generation). The pair correlation of all events is diluted
    # by the noise; the trigger -> first-generation map sees only the lobe: it must give the same
    # answer as the clean pair correlation (theta_max + positive-lobe bias, within 1 deg).
    rng = np.random.default_rng(2)
    mesh = lattice_mesh(N, rng)
    starts, avalanches = eshelby_lobe_starts(
        mesh, N, 0.0, S65, 1500, (0.25, 1.0), rng, per_bin=1, noise_events=6
    )
    run = make_run(mesh, N, 0.0, starts, eps_y=1.0, strain_end=1.5, avalanches=avalanches)
    settings = AnalysisSettings(lags=(0,), extra_windows=())
    analysis = analyse_run(run, settings)
    assert analysis.first_generation_counts == (1500, 1500)
    bias = lobe_bias((4 * N, 4 * N), (1.0, 1.0), S65, 4.0 / N, 0.25)
    m = theta_max_measurement(
        [analysis], rng, settings=settings, estimator="first_generation", n_boot=0
    )
    assert m.estimate == pytest.approx(theta_max(65.0) + bias.positive, abs=1.0)
    assert m.details["n_avalanches"] == 1500 and m.details["n_events"] == 1500


def test_rotating_the_loading_axes_rotates_the_box_frame_answer(lobe_runs):
    # Same map, two frames: the box-frame maximum of the beta = 30 run is its loading-frame maximum
    # plus 30 deg (exactly: the frame only relabels the angles). Across runs, the loading-frame
    # answers agree within the sampling noise (1.5 deg).
    analyses, settings = lobe_runs
    key = (settings.window_frac, 0)
    fits = {}
    for label, a, frame in (
        ("0", analyses[0], 0.0),
        ("30box", analyses[1], 0.0),
        ("30load", analyses[1], 30.0),
    ):
        m = a.c_maps[key]["connected"]
        t, v = annulus_points(m.values, m.x, m.y, 4.0 / N, 0.25, 2.0, frame_deg=frame)
        fits[label] = harmonic_fit(t, v)
    assert fits["30box"].theta_deg == pytest.approx(fits["30load"].theta_deg + 30.0, abs=1e-6)
    assert fits["30load"].theta_sym_deg == pytest.approx(fits["0"].theta_sym_deg, abs=1.5)


def test_uncorrelated_lags_show_no_lobe(lobe_runs):
    # avalanches are independent: at a lag of 4 bins (no shared avalanche) the connected map holds
    # no anisotropy comparable with lag 0
    analyses, settings = lobe_runs
    a = analyses[0]
    amp = {}
    for lag in (0, 4):
        m = a.c_maps[(settings.window_frac, lag)]["connected"]
        t, v = annulus_points(m.values, m.x, m.y, 4.0 / N, 0.25, 2.0)
        coeffs = (
            harmonic_fit(t, v).coefficients
            if lag == 0
            else np.linalg.lstsq(
                np.column_stack(
                    [np.ones_like(t), np.cos(2 * t), np.sin(2 * t), np.cos(4 * t), np.sin(4 * t)]
                ),
                v,
                rcond=None,
            )[0]
        )
        amp[lag] = float(np.hypot(coeffs[3], coeffs[4]))
    assert amp[4] < 0.2 * amp[0]


def _band_run(mesh, beta, order, windows, seed, moving=False):
    """Activity concentrated on a periodic band family of direction ``order`` = (m, k) in each
    late window (same position in every window unless ``moving``)."""
    geom = BandGeometry(m=order[0], k=order[1], lx=1.0, ly=1.0, nx=4 * N, ny=4 * N)
    strains, elements = [], []
    band_rng = np.random.default_rng(seed)
    state = band_rng.bit_generator.state
    for centre in windows:
        if not moving:
            band_rng.bit_generator.state = state  # same random offset: a permanent band
        # band_activity activates the family and its mirror (direction (-m, k))
        active = np.flatnonzero(band_activity(mesh["centroids"], geom, 0.6 / N, band_rng))
        strains += [centre] * active.size
        elements += active.tolist()
    return make_run(
        mesh,
        N,
        beta,
        (np.array(strains), np.array(elements), np.zeros(len(strains), bool)),
        eps_y=1.0,
        strain_end=3.8,
        seed=seed,
    )


def test_band_activity_gives_its_loading_frame_angle_and_a_high_persistence():
    # Two runs whose bands close on the box along (1, 2) (63.43 deg) at beta = 0 and along (1, 1)
    # (45 deg) at beta = -18.43 deg: both are bands at 63.43 deg in the loading frame. The mirror
    # families drawn by band_activity sit at 116.57 deg (beta = 0) and 135 + 18.43 = 153.43 deg in
    # the loading frame, so the symmetrised, beta-averaged S(theta) has its strong pair at
    # 63.43 / 116.57 deg. Tolerance 1.25 deg (half a 2.5 deg bin).
    rng = np.random.default_rng(5)
    mesh = lattice_mesh(N, rng)
    settings = AnalysisSettings(extra_windows=())
    late = [c for c in settings.s_centres_frac if c >= 2.0]
    beta_11 = -math.degrees(math.atan(2.0)) + 45.0  # -18.43
    runs = [_band_run(mesh, 0.0, (1, 2), late, 0), _band_run(mesh, beta_11, (1, 1), late, 1)]
    analyses = [analyse_run(r, settings) for r in runs]
    m = theta_sh_measurement(analyses, np.random.default_rng(0), settings=settings, n_boot=0)
    target = math.degrees(math.atan(2.0))
    assert m.estimate == pytest.approx(target, abs=1.25)
    versus = theta_sh_versus_strain(analyses, settings=settings)
    assert versus[1.2] is None and versus[2.0] == pytest.approx(target, abs=1.25)
    assert all(a.persistence is not None and a.persistence > 0.9 for a in analyses)


def test_moving_activity_is_not_persistent():
    rng = np.random.default_rng(6)
    mesh = lattice_mesh(N, rng)
    settings = AnalysisSettings(extra_windows=(), s_centres_frac=(2.9, 3.2, 3.4, 3.7))
    run = _band_run(mesh, 0.0, (1, 2), settings.s_centres_frac, 0, moving=True)
    assert abs(analyse_run(run, settings).persistence) < 0.3
