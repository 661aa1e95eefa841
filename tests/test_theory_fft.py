"""Tier 1c: the exact real-space far field against a numeric inverse FFT of the q-space kernels.

The q-space fields of a point transformation (derived in :mod:`mcepm.theory.eshelby_fourier`) are
sampled on an N x N periodic grid of unit spacing and transformed with ``numpy.fft.ifft2``, which
approximates the continuum inverse transform ``int F e^{iq.r} d^2q/(2pi)^2`` of a source of unit
area.

Known biases, measured while fixing this test (before the tolerance was set):

* The continuum kernel is cut at the Brillouin-zone edge, where kernels odd in ``q_x`` or ``q_y``
  (``sin 2theta_q``, ``sin 4theta_q``) jump: this adds a ``(-1)^x`` / ``(-1)^y`` checkerboard
  (design notes). Both sides are therefore averaged over 2 x 2 blocks of grid points, which removes
  it, and points within 10 deg of the axes are left out.
* Periodic images: the four-fold harmonic picks up an O((r/N)^2) correction
  (0.3% at r = 48, N = 1535).
* Lattice corrections to the point source: O(1/r^2), below 0.3% from r = 16.

Measured worst relative L2 error on the 16 <= r <= 48 ring sector: 0.29%. Tolerance 1% (the required
accuracy), more than three times the known bias.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from mcepm.theory import eshelby_far_field
from mcepm.theory.eshelby_fourier import dilation_fields_q, shear_fields_q
from mcepm.theory.symbols import K, area, eps_star, eps_v, mu, theta_q

N = 1535  # odd: no unpaired Nyquist row
MU, BULK = 1.0, 2.0
R_MIN, R_MAX = 16.0, 48.0


def _block_mean(field):
    """Mean over the 2 x 2 block with lower-left corner at each grid point (kills checkerboards)."""
    right = np.roll(field, -1, axis=1)
    return 0.25 * (field + right + np.roll(field, -1, axis=0) + np.roll(right, -1, axis=0))


@pytest.fixture(scope="module")
def grid():
    wave = 2.0 * np.pi * np.fft.fftfreq(N)
    q_x, q_y = np.meshgrid(wave, wave, indexing="xy")
    coordinate = np.fft.fftfreq(N, d=1.0 / N)
    x, y = np.meshgrid(coordinate, coordinate, indexing="xy")
    block_x, block_y = x + 0.5, y + 0.5  # centre of each 2 x 2 block
    radius = np.hypot(block_x, block_y)
    sector = np.degrees(np.arctan2(block_y, block_x)) % 90.0
    mask = (radius >= R_MIN) & (radius <= R_MAX) & (sector > 10.0) & (sector < 80.0)
    return {"angle_q": np.arctan2(q_y, q_x), "x": x, "y": y, "mask": mask}


def _numeric_field(kernel, angle_q):
    values = np.broadcast_to(
        np.asarray(sp.lambdify(theta_q, kernel, "numpy")(angle_q), dtype=float), angle_q.shape
    ).copy()
    values[0, 0] = 0.0  # the q = 0 mode is a uniform stress, not part of the far field
    return np.fft.ifft2(values).real


def _exact_fields(grid, **amplitudes):
    x, y = grid["x"], grid["y"]
    origin = (x == 0) & (y == 0)
    fields = eshelby_far_field(np.where(origin, 1.0, x), y, mu=MU, K=BULK, **amplitudes)
    # The origin value is irrelevant (its blocks are far inside R_MIN); zero it.
    return [np.where(origin, 0.0, field) for field in fields]


@pytest.mark.parametrize("kind", ["shear", "dilation"])
def test_inverse_fft_matches_exact_far_field_to_one_percent(grid, kind):
    symbols = {mu: MU, K: BULK, area: 1.0, eps_star: 1.0, eps_v: 1.0}
    if kind == "shear":
        kernels, exact = shear_fields_q(0), _exact_fields(grid, eps_star=1.0)
    else:
        kernels, exact = dilation_fields_q(), _exact_fields(grid, eps_star=0.0, eps_v=1.0)
    mask = grid["mask"]
    for name, kernel, reference in zip(("p", "sigma", "sigma_xy"), kernels, exact, strict=True):
        numeric = _block_mean(_numeric_field(kernel.subs(symbols), grid["angle_q"]))
        if not np.any(reference):
            # Dilation: the q-space pressure is a constant, so with the q = 0 mode removed the grid
            # field is the uniform -F/N^2 (the delta at the origin compensated): no r dependence.
            assert np.ptp(numeric[mask]) < 1e-12, f"{kind} {name}: far field should vanish"
            continue
        expected = _block_mean(reference)[mask]
        error = np.linalg.norm(numeric[mask] - expected) / np.linalg.norm(expected)
        assert error < 0.01, f"{kind} {name}: relative L2 error {error:.4f}"
