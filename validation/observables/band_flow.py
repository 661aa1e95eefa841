"""The permanent band of a run and the rotation of the plastic flow inside it (final state).

Two per-run numbers that the S(theta) estimator of ``theta_sh`` cannot give:

* **Band direction** (:func:`band_direction`): the accumulated plastic strain ``eps_p`` of the
  final state, put on a regular ``grid x grid`` raster of the box (cell mean of the element
  values; empty cells get the field's mean), Fourier transformed; the dominant mode among the
  wave vectors ``k = 2 pi (i / lx, j / ly)`` with integer index norm ``0 < |(i, j)| <= k_max``
  (for ``lx != ly`` this is not a bound on the physical ``|k|``) is the band's normal, so the band
  runs along ``k`` rotated by 90 deg, i.e. along the closed-band vector ``(-j lx, i ly)``: it is
  the box-quantised band of the run, not a free estimate. Of tied modes the first in FFT order
  wins. Angles are returned in the loading frame (from the
  extension axis, which points ``beta`` from the box x axis), folded into ``[0, 90]`` deg; a band
  in ``(90, 180)`` is the mirror image and is reported as ``180 - angle`` with ``mirrored=True``.
* **Flow rotation** ``psi`` (:func:`flow_rotation`): the orientation of the deviatoric eigenstrain
  of the most-strained elements (top ``top_fraction`` of ``eps_p``), relative to the loading
  axes, as the ``|dev|``-weighted circular mean of the doubled angles,
  ``psi = 1/2 arg sum_e w_e exp(i (2 w_e - 2 beta))`` with ``tan 2w_e = e_xy / ((e_xx - e_yy)/2)``;
  its sign is flipped for a mirrored band, so ``psi > 0`` means the flow in the band is rotated
  from the loading's extension axis *towards* the band direction. The top elements are taken from
  the whole box: a second band of the other orientation would enter with the opposite sign and
  pull ``psi`` towards 0. The theory of ``theta_sh``
  (eq:thetaSH) assumes transformations aligned with the loading (``psi = 0``); a line of
  transformations rotated by ``psi`` in a background rotated alike has its slip-line optimum at
  ``theta_sh + psi``. The final eigenstrain includes the preparation eigenstrain (standard
  deviation ``stress_spread / (2 mu)`` per component); in the top decile of a post-peak run the
  plastic part dominates it, which is why only those elements are used.

Array conventions: ``centroids (n_el, 2)`` in ``[0, lx) x [0, ly)``; ``plastic_strain (n_el,)``
(accumulated ``|d eps_p|``); ``eigenstrain (3, n_el)`` Voigt ``[e_xx, e_yy, 2 e_xy]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mcepm.validation._checks import box_lengths, int_at_least


@dataclass(frozen=True)
class BandMode:
    """The dominant band of one final plastic-strain field.

    ``mode``: integer wave vector ``(i, j)`` of the band's normal; ``angle_deg``: band direction in
    the loading frame folded into ``[0, 90]``; ``mirrored``: the unfolded angle was in
    ``(90, 180)``; ``power_fraction``: the mode's share of the power in ``0 < |(i, j)| <= k_max``.
    """

    mode: tuple[int, int]
    angle_deg: float
    mirrored: bool
    power_fraction: float


def _check_field(name: str, values: np.ndarray, n_el: int) -> np.ndarray:
    values = np.asarray(values, dtype=float)
    if values.shape != (n_el,) or not np.all(np.isfinite(values)):
        raise ValueError(
            f"{name} must be a finite array of shape ({n_el},), got shape {values.shape}"
        )
    return values


def band_direction(
    plastic_strain,
    centroids,
    box: tuple[float, float],
    beta_deg: float,
    *,
    grid: int = 128,
    k_max: int = 4,
) -> BandMode:
    """The box-quantised band of a final plastic-strain field (see the module docstring)."""
    centroids = np.asarray(centroids, dtype=float)
    if centroids.ndim != 2 or centroids.shape[1] != 2:
        raise ValueError(f"centroids must have shape (n_el, 2), got {centroids.shape}")
    field = _check_field("plastic_strain", plastic_strain, centroids.shape[0])
    k_max = int_at_least("k_max", k_max, 1)
    grid = int_at_least("grid", grid, 2 * k_max + 2)
    lx, ly = box_lengths("box", box)
    if np.std(field) == 0.0:
        raise ValueError("plastic_strain is uniform: no band to find")
    ix = np.floor(centroids[:, 0] / lx * grid).astype(int) % grid
    iy = np.floor(centroids[:, 1] / ly * grid).astype(int) % grid
    total = np.zeros((grid, grid))
    count = np.zeros((grid, grid))
    np.add.at(total, (ix, iy), field)
    np.add.at(count, (ix, iy), 1.0)
    raster = np.where(count > 0, total / np.maximum(count, 1.0), field.mean())
    power = np.abs(np.fft.fft2(raster - raster.mean())) ** 2
    index = np.fft.fftfreq(grid, 1.0 / grid).round().astype(int)
    i, j = np.meshgrid(index, index, indexing="ij")
    window = (i * i + j * j > 0) & (i * i + j * j <= k_max * k_max)
    candidates = np.where(window, power, -1.0)
    best = np.unravel_index(int(np.argmax(candidates)), power.shape)
    mode = (int(i[best]), int(j[best]))
    normal_deg = math.degrees(math.atan2(mode[1] / ly, mode[0] / lx))
    angle = (normal_deg + 90.0 - beta_deg) % 180.0
    mirrored = angle > 90.0
    # the mode and its conjugate (-i, -j) carry the same power: both belong to the band
    total_power = float(power[window].sum())
    fraction = 2.0 * power[best] / total_power if total_power > 0.0 else 0.0
    return BandMode(
        mode=mode,
        angle_deg=180.0 - angle if mirrored else angle,
        mirrored=mirrored,
        power_fraction=float(min(fraction, 1.0)),
    )


def flow_rotation(
    eigenstrain, plastic_strain, beta_deg: float, band: BandMode, *, top_fraction: float = 0.1
) -> float:
    """``psi`` in degrees: rotation of the flow of the most-strained elements towards the band."""
    field = np.asarray(plastic_strain, dtype=float)
    eigen = np.asarray(eigenstrain, dtype=float)
    if eigen.ndim != 2 or eigen.shape[0] != 3:
        raise ValueError(f"eigenstrain must have shape (3, n_el), got {eigen.shape}")
    field = _check_field("plastic_strain", field, eigen.shape[1])
    if not 0.0 < top_fraction <= 1.0:
        raise ValueError(f"top_fraction must lie in (0, 1], got {top_fraction!r}")
    top = field >= np.quantile(field, 1.0 - top_fraction)
    deviatoric = 0.5 * (eigen[0, top] - eigen[1, top])
    shear = 0.5 * eigen[2, top]
    weight = np.hypot(deviatoric, shear)
    if not np.any(weight > 0):
        raise ValueError("the most-strained elements carry no deviatoric eigenstrain")
    phase = np.exp(1j * (np.arctan2(shear, deviatoric) - 2.0 * math.radians(beta_deg)))
    psi = 0.5 * math.degrees(float(np.angle(np.sum(weight * phase))))
    return -psi if band.mirrored else psi


__all__ = ["BandMode", "band_direction", "flow_rotation"]
