"""FEM single-inclusion far field vs the exact theory (the quick preset's cheap rows)."""

from __future__ import annotations

import numpy as np
import pytest

from mcepm.theory import eshelby_far_field
from mcepm.validation.observables.far_field import periodic_far_field, ring_amplitudes
from mcepm.validation.suite import FAR_FIELD_TOLERANCE, PRESETS, far_field_rows


def test_ring_amplitudes_recover_a_known_scale_and_offset():
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.4, 0.4, (2, 4000))
    radius_h = np.hypot(*xy) / 0.0125
    theory = periodic_far_field(xy[0], xy[1], (1.0, 1.0), mu=1.0, K=2.0, psi=0.3, images=1)
    measured = 1.02 * theory + np.array([0.1, -0.2, 0.05])[:, None]
    amps = ring_amplitudes(measured, theory, radius_h, (8.0, 12.0), 2.0)
    np.testing.assert_allclose(amps["pressure"], 1.02, rtol=1e-10)
    np.testing.assert_allclose(amps["shear"], 1.02, rtol=1e-10)


def test_periodic_sum_reduces_to_the_single_source_without_images():
    x, y = np.array([0.1, -0.2]), np.array([0.05, 0.3])
    single = np.array(eshelby_far_field(x, y, mu=1.0, K=2.0, area=2e-4, psi=0.2))
    summed = periodic_far_field(x, y, (1.0, 1.0), mu=1.0, K=2.0, area=2e-4, psi=0.2, images=0)
    np.testing.assert_allclose(summed, single)


@pytest.fixture(scope="module")
def rows():
    return far_field_rows(PRESETS["quick"], np.random.default_rng(0))


def test_quick_far_field_rows_pass(rows):
    # the cheap rows of `mcepm validate --preset quick`: one n = 80 factorisation, 16 solves
    names = [r.name for r in rows]
    for component in ("pressure", "shear"):
        for ring in (8, 12, 16):
            assert f"far_field_{component}_{ring}h" in names
    assert "far_field_dilation_shear_8h" in names
    for row in rows:
        assert row.theory == 1.0 and row.tolerance == FAR_FIELD_TOLERANCE
        assert row.ci_low <= row.measured <= row.ci_high
        assert row.passed is True, (row.name, row.measured)
        assert len(row.details["per_source"]) == PRESETS["quick"].far_field_sources
