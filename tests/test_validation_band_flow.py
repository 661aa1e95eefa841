"""Band direction and flow rotation of a final state (mcepm.validation.observables.band_flow), on
exact fields: a smooth periodic band along a closed-band direction of the box, carrying an
eigenstrain whose axes are rotated by a known psi, recovered exactly (folding and sign conventions
included)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mcepm.sim.kernels.reference import plastic_increment
from mcepm.theory import theta_sh
from mcepm.theory.misaligned_band import theta_sh_misaligned
from mcepm.validation.observables.band_flow import band_direction, flow_rotation

from strategies_validation import examples

#: Integer band normals (i, j) with |(i, j)| <= 4 and their band directions in a square box.
NORMALS = [(1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, -2), (3, 2), (2, -3), (3, 1), (1, 3)]


def _band_state(normal, box, beta_deg, psi_deg, mirror_sign=1.0, n_side=96, rng=None):
    """Element centroids on a jittered grid, plastic strain ``1 + cos(2 pi k.x)`` (a periodic band
    whose normal is ``k = (i / lx, j / ly)``), eigenstrain of magnitude ``eps_p`` whose extension
    axis is at ``beta + mirror_sign * psi`` from the box x axis."""
    lx, ly = box
    rng = rng or np.random.default_rng(0)
    gx, gy = np.meshgrid(
        (np.arange(n_side) + 0.5) / n_side, (np.arange(n_side) + 0.5) / n_side, indexing="ij"
    )
    points = np.column_stack([gx.ravel() * lx, gy.ravel() * ly])
    points += rng.uniform(-0.2, 0.2, points.shape) * np.array([lx, ly]) / n_side
    points %= np.array([lx, ly])
    phase = 2 * np.pi * (normal[0] * points[:, 0] / lx + normal[1] * points[:, 1] / ly)
    eps_p = 1.0 + np.cos(phase)
    two_w = 2 * math.radians(beta_deg + mirror_sign * psi_deg)
    eigen = np.stack(
        [0.5 * eps_p * np.cos(two_w), -0.5 * eps_p * np.cos(two_w), eps_p * np.sin(two_w)]
    )
    return points, eps_p, eigen


def _expected_angle(normal, box, beta_deg):
    normal_deg = math.degrees(math.atan2(normal[1] / box[1], normal[0] / box[0]))
    return (normal_deg + 90.0 - beta_deg) % 180.0


@examples(30)
@given(
    normal=st.sampled_from(NORMALS),
    beta=st.sampled_from([0.0, 10.0, 15.0, 30.0, 45.0]),
    psi=st.floats(-20.0, 20.0),
    aspect=st.sampled_from([1.0, 0.8, 1.25]),
)
def test_band_and_psi_of_an_exact_band_are_recovered(normal, beta, psi, aspect):
    box = (1.0, aspect)
    unfolded = _expected_angle(normal, box, beta)
    mirrored = unfolded > 90.0
    # a band in (90, 180) is the mirror image: its flow is rotated the other way
    points, eps_p, eigen = _band_state(normal, box, beta, psi, -1.0 if mirrored else 1.0)
    band = band_direction(eps_p, points, box, beta)
    assert band.mode in (normal, (-normal[0], -normal[1]))
    assert band.mirrored == mirrored
    assert band.angle_deg == pytest.approx(180.0 - unfolded if mirrored else unfolded, abs=1e-9)
    assert 0.0 <= band.angle_deg <= 90.0
    assert band.power_fraction > 0.9  # a single mode (up to raster aliasing of the jitter)
    # every element has the same axis, so the weighted circular mean is exact
    assert flow_rotation(eigen, eps_p, beta, band) == pytest.approx(psi, abs=1e-9)


def test_only_the_most_strained_elements_set_psi():
    points, eps_p, eigen = _band_state((2, 1), (1.0, 1.0), 0.0, 0.0)
    band = band_direction(eps_p, points, (1.0, 1.0), 0.0)
    top = eps_p >= np.quantile(eps_p, 0.9)
    rotated = eigen.copy()
    two_w = 2 * math.radians(7.0)
    rotated[:, top] = np.stack(
        [
            0.5 * eps_p[top] * np.cos(two_w),
            -0.5 * eps_p[top] * np.cos(two_w),
            eps_p[top] * np.sin(two_w),
        ]
    )
    rotated[:, ~top] *= -1.0  # outside the band: anything; it must not count
    expected = -7.0 if band.mirrored else 7.0  # the (2, 1) normal: a band at 116.6 deg, mirrored
    assert band.mirrored
    assert flow_rotation(rotated, eps_p, 0.0, band) == pytest.approx(expected, abs=1e-9)
    assert flow_rotation(rotated, eps_p, 0.0, band, top_fraction=1.0) != pytest.approx(expected)


def test_bad_inputs_name_the_parameter():
    points, eps_p, eigen = _band_state((1, 1), (1.0, 1.0), 0.0, 0.0, n_side=16)
    band = band_direction(eps_p, points, (1.0, 1.0), 0.0)
    with pytest.raises(ValueError, match="plastic_strain must be a finite array"):
        band_direction(eps_p[:-1], points, (1.0, 1.0), 0.0)
    with pytest.raises(ValueError, match="uniform"):
        band_direction(np.ones_like(eps_p), points, (1.0, 1.0), 0.0)
    with pytest.raises(ValueError, match="grid must be"):
        band_direction(eps_p, points, (1.0, 1.0), 0.0, grid=4)
    with pytest.raises(ValueError, match="k_max must be an integer >= 1"):
        band_direction(eps_p, points, (1.0, 1.0), 0.0, k_max=0.5)
    assert band_direction(
        eps_p, points, (1.0, 1.0), 0.0, grid=np.int64(16)
    ).angle_deg == pytest.approx(band.angle_deg)
    with pytest.raises(ValueError, match="eigenstrain must have shape"):
        flow_rotation(eigen[:2], eps_p, 0.0, band)
    with pytest.raises(ValueError, match="top_fraction must lie in"):
        flow_rotation(eigen, eps_p, 0.0, band, top_fraction=0.0)


def _eigenstrain_from_sim_flow(eps_p, axis_deg):
    """Eigenstrain ``(3, n)`` made by the simulation's own plastic rule
    (:func:`mcepm.sim.kernels.reference.plastic_increment`) from stresses whose deviatoric axis
    is at ``axis_deg`` from the box x axis, scaled per element by ``eps_p``."""
    n = eps_p.size
    two_w = 2 * math.radians(axis_deg)
    tau = 2.0
    stress = np.stack(
        [
            np.full(n, -8.0 + tau * math.cos(two_w)),
            np.full(n, -8.0 - tau * math.cos(two_w)),
            np.full(n, tau * math.sin(two_w)),
        ]
    )
    increment, d_eps_p = plastic_increment(stress, np.arange(n), np.zeros(n), 1.0, 2.0, 0.0)
    return increment / d_eps_p * eps_p


@pytest.mark.parametrize(
    "normal, expected_angle, expected_mirrored, flow_offset",
    [
        # box (1, 0.8), beta = 20: a band along (lx, ly) points atan(0.8) = 38.66 deg from the box x
        # axis, 18.66 deg in the loading frame; one along (lx, -ly) is at -38.66 -> 121.34 deg in
        # the loading frame, the mirror image of 58.66 deg. "Towards the band" is +psi for the first
        # and -psi (clockwise) for the second.
        ((1, -1), math.degrees(math.atan(0.8)) - 20.0, False, +1.0),
        ((1, 1), 180.0 - (180.0 - math.degrees(math.atan(0.8)) - 20.0), True, -1.0),
    ],
)
def test_hand_computed_bands_and_the_sims_own_flow(
    normal, expected_angle, expected_mirrored, flow_offset
):
    box, beta, psi = (1.0, 0.8), 20.0, 6.0
    points, eps_p, _ = _band_state(normal, box, beta, 0.0)
    eigen = _eigenstrain_from_sim_flow(eps_p, beta + flow_offset * psi)
    band = band_direction(eps_p, points, box, beta)
    assert band.angle_deg == pytest.approx(expected_angle, abs=1e-9)
    assert band.mirrored is expected_mirrored
    measured = flow_rotation(eigen, eps_p, beta, band)
    assert measured == pytest.approx(psi, abs=1e-9)
    # the measured psi enters the theory with the same sense: rotation towards the band raises
    # the continued slip-line optimum above eq:thetaSH
    assert theta_sh_misaligned(65.0, measured) > theta_sh(65.0)
