"""End to end on synthetic shear bands: S(r) -> S(theta) -> two-Gaussian theta_sh (-> bootstrap).

The synthetic bands close periodically (direction (m lx, k ly)), come in the mirror pair
theta0 / 180 - theta0 of the paper's S(theta), and are correlated on an annulus that stays inside
one band spacing (so the correlation ridges of neighbouring band images stay out of it).

Tolerance of the recovered angles: 0.625 deg = a quarter of the 2.5 deg bins. A band's S(theta)
peak is symmetric about theta0 in the continuum, so the only errors are the asymmetric sampling
of each bin by grid points, the overlap and truncation of the two non-Gaussian peaks, and the
noise (white, std up to half the band height); measured at these settings they stay below
0.26 deg for Gaussian bands (300 random cases) and 0.12 deg for Voronoi-rasterised band
elements (100 cases). A half-bin error in the bin labels (1.25 deg) or any frame error would
exceed the tolerance.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mcepm.validation.observables.angular import angular_profile
from mcepm.validation.observables.bootstrap import bootstrap_ci
from mcepm.validation.observables.correlation import average_maps, density_correlation
from mcepm.validation.observables.density import NearestElementMap, activity_density
from mcepm.validation.observables.peak_fit import fit_two_peaks

from strategies_validation import (
    BandGeometry,
    band_activity,
    band_fields,
    band_geometries,
    examples,
    jittered_centroids,
    seeds,
)

TOL_DEG = 0.625
N_BINS = 72


def annulus(geom: BandGeometry) -> tuple[float, float]:
    """(r_min, r_max) with r_min = r_max / 2. r_max stays inside 0.8 band spacings and 32 cells:
    a band w cells wide gives an S(theta) peak of angular width ~ sqrt(2) w / r rad, which at
    32 cells and w = 1 is one 2.5 deg bin, the narrowest peak the fit accepts. r_min = r_max / 2
    keeps the two peaks apart for bands up to 2 cells wide and theta0 <= 72 deg."""
    r_max = min(0.8 * geom.spacing, 32 * geom.h)
    return 0.5 * r_max, r_max


def theta_sh_of(corr, geom):
    theta, prof = angular_profile(corr.values, corr.x, corr.y, *annulus(geom), N_BINS)
    return fit_two_peaks(theta, prof)


@examples(40)
@given(
    geom=band_geometries(),
    width_cells=st.floats(1.0, 2.0),
    noise=st.floats(0.0, 0.5),
    n_fields=st.integers(1, 3),
    seed=seeds,
)
def test_two_gaussian_fit_recovers_the_band_angle(geom, width_cells, noise, n_fields, seed):
    fields = band_fields(geom, width_cells * geom.h, noise, n_fields, np.random.default_rng(seed))
    fit = theta_sh_of(density_correlation(fields, geom.box), geom)
    assert abs(fit.theta_sh_deg - geom.theta0_deg) <= TOL_DEG
    assert abs(fit.lower.center_deg - geom.theta0_deg) <= TOL_DEG
    assert abs(180.0 - fit.upper.center_deg - geom.theta0_deg) <= TOL_DEG


@examples(15)
@given(geom=band_geometries(), seed=seeds)
def test_band_angle_survives_voronoi_rasterisation_of_an_irregular_mesh(geom, seed):
    # Elements of an irregular mesh, 40 per unit length (3.2 grid cells each), are active when
    # their centroid lies within 0.6 mesh spacings of a band; four realisations. A jitter of
    # 0.25 spacings keeps centroids >= 0.5 spacings = 1.6 cells apart, more than a cell
    # diagonal, so every element owns a grid cell.
    rng = np.random.default_rng(seed)
    counts = (round(40 * geom.ly), 40)
    fields = []
    for _ in range(4):
        centroids = jittered_centroids(counts, geom.box, 0.25, rng)
        emap = NearestElementMap.build(centroids, geom.box, geom.shape)
        fields.append(activity_density(emap, band_activity(centroids, geom, 0.6 / 40, rng)))
    fit = theta_sh_of(density_correlation(np.stack(fields), geom.box), geom)
    assert abs(fit.theta_sh_deg - geom.theta0_deg) <= TOL_DEG


def test_bootstrap_over_realisations_brackets_the_band_angle():
    # The paper's procedure: per-realisation maps, resampled, averaged, profiled and fitted.
    # Eight noisy realisations (noise std 2 against unit band height); a fixed seed, so this is
    # one deterministic draw: it checks the wiring (estimate inside its interval, interval
    # around the truth and narrower than 1 deg), the coverage rate itself is tested on a cheap
    # statistic in test_validation_bootstrap.py.
    geom = BandGeometry(m=1, k=2, lx=1.0, ly=0.75, nx=128, ny=96)
    rng = np.random.default_rng(0)
    maps = [density_correlation(f, geom.box) for f in band_fields(geom, 1.5 * geom.h, 2.0, 8, rng)]

    def theta_sh(sample):
        return theta_sh_of(average_maps(sample), geom).theta_sh_deg

    res = bootstrap_ci(maps, theta_sh, rng, n_boot=100, level=0.9)
    assert res.n_failed_fits == 0
    assert res.ci_low <= res.estimate <= res.ci_high
    assert res.ci_low <= geom.theta0_deg <= res.ci_high
    assert res.ci_high - res.ci_low < 1.0
