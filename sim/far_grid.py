"""The far field of eigenstrain increments from the periodic continuum kernel, by FFT on a grid.

Operator of the named approximate backend ``continuum_far_field``
(:mod:`mcepm.sim.near_field`): beyond a radius the stress change of an element's eigenstrain
increment is taken from the periodic continuum Eshelby kernel
(:class:`mcepm.sim.periodic_kernel.PeriodicEshelbyKernel`) instead of the element's
finite-element response column, so that a far-field flush costs a few FFTs instead of a
back-substitution.

The hand-over between the finite-element near part and this far part is smooth: with
``t = (r - r_in) / (R - r_in)`` and the quintic step ``w = 6 t^5 - 15 t^4 + 10 t^3`` (0 for
``r <= r_in``, 1 for ``r >= R``; ``r_in = R / 2``, :data:`TAPER_START`), the near part is the
finite-element column times ``1 - w(r)`` and the far part is the kernel times ``w(r)`` (``r``: the
nearest-image distance between the centroids). The tapered kernel ``w G`` is smooth on the scale
``R / 2`` and bounded (it vanishes where ``G`` is singular), so it can be sampled on a grid of the
mesh spacing and applied by FFT:

* the increments' mode coefficients times their element areas are spread on the periodic grid by
  cloud-in-cell (bilinear) weights of the element centroids;
* one forward real FFT per mode, a product with the tabulated spectrum of ``w G`` (computed once
  from the kernel at the grid's separations, nearest image) and one inverse FFT per stress
  component;
* the grid field is interpolated at every centroid with the same bilinear weights.

Spreading and interpolation each smooth the field by a tent of one grid spacing ``g``; the
tabulated spectrum is divided by their transfer function (``compensate``), which leaves an error
that depends on where the centroids sit in their grid cells: measured against the direct
evaluation of ``w G`` at the centroids (``benchmarks/bench_far_grid.py``; g = h, R = 8h, n = 64
and 160), 1.0-1.1 % RMS of the field
on the ring ``[R, 1.25 R)`` and at most 8-9 % of the field's largest value (in the hand-over zone).
It is small against what the backend replaces: the finite-element columns scatter about the
continuum field by 16-32 % of it at ``r = 4h-8h`` (bench_far_field.py, 2026-12-18,
benchmarks/RESULTS.md).

Conventions are the kernel's: Voigt stresses ``[s_xx, s_yy, s_xy]``, tension positive; mode
coefficients in the basis of :data:`mcepm.sim.periodic_kernel.MODES` (= the modes of
:mod:`mcepm.sim.response`), per unit eigenstrain.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import fft as scipy_fft

from mcepm.sim.periodic_kernel import PeriodicEshelbyKernel
from mcepm.sim.periodic_kernel import _nearest_image as nearest_image

try:
    import numba
except ImportError:  # the numpy twin gives the same results
    numba = None


def _interpolate_numpy(field, corners, weights):
    """``out[c, j] = sum_corner weights[corner, j] field[c, corners[corner, j]]`` (corners in
    order), ``(3, n_el)``."""
    out = weights[0] * np.take(field, corners[0], axis=1)
    for corner in range(1, 4):
        out += weights[corner] * np.take(field, corners[corner], axis=1)
    return out


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _interpolate_numba(field, corners, weights):
        n_el = corners.shape[1]
        out = np.empty((field.shape[0], n_el))
        for j in range(n_el):
            for c in range(field.shape[0]):
                acc = weights[0, j] * field[c, corners[0, j]]
                for corner in range(1, 4):
                    acc = acc + weights[corner, j] * field[c, corners[corner, j]]
                out[c, j] = acc
        return out


def _interpolate_shift_numpy(field, corners, weights, stress, cohesion, active, sin_phi, cos_phi):
    """:func:`interpolate`, then :func:`mcepm.sim.kernels.shift_stress` of the result."""
    from mcepm.sim.kernels import reference

    change = _interpolate_numpy(field, corners, weights)
    return reference.shift_stress(stress, change, cohesion, active, sin_phi, cos_phi)


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _interpolate_shift_numba(
        field, corners, weights, stress, cohesion, active, sin_phi, cos_phi
    ):
        n_el = corners.shape[1]
        margin = np.empty(n_el)
        for j in range(n_el):
            acc_xx = weights[0, j] * field[0, corners[0, j]]
            acc_yy = weights[0, j] * field[1, corners[0, j]]
            acc_xy = weights[0, j] * field[2, corners[0, j]]
            for corner in range(1, 4):
                acc_xx = acc_xx + weights[corner, j] * field[0, corners[corner, j]]
                acc_yy = acc_yy + weights[corner, j] * field[1, corners[corner, j]]
                acc_xy = acc_xy + weights[corner, j] * field[2, corners[corner, j]]
            xx = stress[0, j] + acc_xx
            yy = stress[1, j] + acc_yy
            xy = stress[2, j] + acc_xy
            stress[0, j], stress[1, j], stress[2, j] = xx, yy, xy
            sigma = 0.5 * (xx - yy)
            tau_m = np.sqrt(sigma * sigma + xy * xy)
            pressure = -0.5 * (xx + yy)
            margin[j] = tau_m - (sin_phi * max(pressure, 0.0) + cos_phi * cohesion[j])
        count = 0
        for j in range(n_el):
            if margin[j] >= 0.0 and not active[j]:
                count += 1
        found = np.empty(count, np.int64)
        count = 0
        for j in range(n_el):
            if margin[j] >= 0.0 and not active[j]:
                found[count] = j
                count += 1
        return found


def interpolate_shift(field, corners, weights, stress, cohesion, active, sin_phi, cos_phi):
    """Add the bilinear values of ``field`` ``(3, g_y g_x)`` at every element (``corners`` /
    ``weights`` ``(4, n_el)``) to ``stress`` ``(3, n_el)`` in place and return the elements not in
    ``active`` at or above yield (sorted, int64): :func:`interpolate` followed by
    :func:`mcepm.sim.kernels.shift_stress`, with their bits, in one pass when the kernels use numba
    (no ``(3, n_el)`` change array)."""
    from mcepm.sim import kernels

    if numba is not None and kernels.implementation == "numba":
        return _interpolate_shift_numba(
            field, corners, weights, stress, cohesion, active, sin_phi, cos_phi
        )
    return _interpolate_shift_numpy(
        field, corners, weights, stress, cohesion, active, sin_phi, cos_phi
    )


if numba is not None:

    @numba.njit(cache=True, nogil=True)
    def _spread_numba(elements, coefficients, corners, weights, areas, sources):
        """:meth:`GridFarField.spread` into ``sources`` ``(n_modes, g_y g_x)``, with the bits of its
        np.bincount sums (corner-major, then element order)."""
        sources[:] = 0.0
        for corner in range(4):
            for i in range(elements.size):
                e = elements[i]
                strength = weights[corner, e] * areas[e]
                at = corners[corner, e]
                for mode in range(coefficients.shape[0]):
                    sources[mode, at] += strength * coefficients[mode, i]
        return sources


def interpolate(field, corners, weights):
    """Bilinear values ``(3, n_el)`` of a grid ``field`` ``(3, g_y g_x)`` at the points of
    ``corners``/``weights`` ``(4, n_el)``; numba when the kernels use it (same operations in the
    same order as the numpy twin)."""
    from mcepm.sim import kernels

    if numba is not None and kernels.implementation == "numba":
        return _interpolate_numba(field, corners, weights)
    return _interpolate_numpy(field, corners, weights)


#: Start of the hand-over as a fraction of the near radius ``R`` (the kernel's weight is 0 below
#: ``TAPER_START R`` and 1 beyond ``R``).
TAPER_START = 0.5


def taper(r, radius: float, inner: float | None = None) -> np.ndarray:
    """Weight ``w(r)`` of the continuum far field (quintic step from 0 at ``inner``, default
    ``TAPER_START radius``, to 1 at ``radius``; C2); ``1 - w`` is the finite-element near part's
    weight."""
    inner = TAPER_START * radius if inner is None else inner
    t = np.clip((np.asarray(r, dtype=float) - inner) / (radius - inner), 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


class GridFarField:
    """Far field ``w G`` of eigenstrain increments on a periodic cell, by FFT (module docstring).

    Parameters
    ----------
    kernel : PeriodicEshelbyKernel
        The cell's continuum kernel (its ``n_modes`` must be the model's).
    centroids : ndarray, shape ``(n_el, 2)``
        Element centroids, inside the cell ``[0, lx) x [0, ly)``.
    areas : ndarray, shape ``(n_el,)``
        Element areas (source strengths per unit eigenstrain).
    radius : float
        ``R``: the far field has full weight beyond it (length units).
    spacing : float
        Target grid spacing (the grid gets the even point counts closest to it along each side).
    inner : float or None
        Where the hand-over starts (the kernel's weight is 0 below it); default
        ``TAPER_START radius``. :mod:`mcepm.sim.probing` sets it to take only the field of sources
        farther than a member's near field.
    compensate : bool
        Divide the kernel's spectrum by the transfer function of spreading and interpolation
        (``sinc^4`` along each axis), which removes their leading smoothing error: at ``g = h``,
        ``R = 8h`` the RMS error on the ring ``[R, 1.25 R)`` drops from 2.4 % to 1.0 % of the field
        (n = 64 and 160, 20 random sources; tests/test_sim_far_grid.py).
    """

    def __init__(
        self,
        kernel: PeriodicEshelbyKernel,
        centroids: np.ndarray,
        areas: np.ndarray,
        *,
        radius: float,
        spacing: float,
        inner: float | None = None,
        compensate: bool = True,
    ):
        if not (math.isfinite(radius) and radius > 0.0):
            raise ValueError(f"radius must be a finite length > 0, got {radius!r}")
        inner = TAPER_START * radius if inner is None else float(inner)
        if not (math.isfinite(inner) and 0.0 <= inner < radius):
            raise ValueError(f"inner must lie in [0, radius = {radius:g}), got {inner!r}")
        if not (math.isfinite(spacing) and 0.0 < spacing <= (radius - inner) / 2):
            raise ValueError(
                f"spacing must lie in (0, {(radius - inner) / 2:g}] (half the hand-over "
                f"width: the taper needs two grid points), got {spacing!r}"
            )
        lx, ly = kernel.lx, kernel.ly
        self.kernel = kernel
        self.lx, self.ly, self.radius, self.inner = lx, ly, float(radius), inner
        self.n_modes = kernel.n_modes
        self.shape = (max(2 * round(ly / spacing / 2), 4), max(2 * round(lx / spacing / 2), 4))
        g_y, g_x = self.shape
        x = nearest_image(np.arange(g_x) * (lx / g_x), lx)
        y = nearest_image(np.arange(g_y) * (ly / g_y), ly)
        grid_x, grid_y = np.meshgrid(x, y)  # (g_y, g_x)
        weight = taper(np.hypot(grid_x, grid_y), self.radius, inner)
        tapered = np.zeros((self.n_modes, 3, g_y, g_x))
        outside = weight > 0.0
        tapered[..., outside] = weight[outside] * kernel.stress(grid_x[outside], grid_y[outside])
        #: spectrum of the tapered kernel ``(n_modes, 3, g_y, g_x // 2 + 1)``
        self.spectrum = scipy_fft.rfft2(tapered, axes=(-2, -1))
        if compensate:
            sx = np.sinc(np.fft.rfftfreq(g_x))  # sin(pi k / g) / (pi k / g)
            sy = np.sinc(np.fft.fftfreq(g_y))
            self.spectrum /= (sy[:, None] * sx[None, :]) ** 4
        centroids = np.asarray(centroids, dtype=float)
        self.centroids = centroids
        fx = np.mod(centroids[:, 0] / lx, 1.0) * g_x
        fy = np.mod(centroids[:, 1] / ly, 1.0) * g_y
        i0, j0 = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
        wx, wy = fx - i0, fy - j0
        i0, j0 = i0 % g_x, j0 % g_y
        i1, j1 = (i0 + 1) % g_x, (j0 + 1) % g_y
        #: flat grid indices ``(4, n_el)`` and bilinear weights ``(4, n_el)`` of every centroid
        self.corners = np.stack([j0 * g_x + i0, j0 * g_x + i1, j1 * g_x + i0, j1 * g_x + i1])
        self.weights = np.stack([(1 - wx) * (1 - wy), wx * (1 - wy), (1 - wx) * wy, wx * wy])
        self.areas = np.asarray(areas, dtype=float)
        self.n_el = self.areas.size
        self._sources = np.empty((self.n_modes, g_y * g_x))  # spread_pending's buffer

    def stress(self, elements: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
        """Far-field stress ``(3, n_el)`` at every centroid of the mode ``coefficients``
        ``(n_modes, k)`` of eigenstrain increments on ``elements`` ``(k,)``."""
        return interpolate(self.grid_field(elements, coefficients), self.corners, self.weights)

    def shift(self, elements, coefficients, stress, cohesion, active, sin_phi, cos_phi):
        """Add :meth:`stress` of the ``coefficients`` on ``elements`` to ``stress`` ``(3, n_el)``
        in place and return the elements not in ``active`` now at or above yield (sorted): the bits
        of :meth:`stress` then :func:`mcepm.sim.kernels.shift_stress`, in one pass
        (:func:`interpolate_shift`)."""
        field = self.grid_field(elements, coefficients)
        return interpolate_shift(
            field, self.corners, self.weights, stress, cohesion, active, sin_phi, cos_phi
        )

    def shift_pending(self, pending, stress, cohesion, active, sin_phi, cos_phi):
        """:meth:`spread_pending` then :meth:`shift` of the taken increments, with their bits:
        ``(k, started)`` (``k``: the elements taken, ``started``: the elements not in ``active``
        now at or above yield, sorted), or ``(0, None)`` when nothing is pending."""
        count, sources = self.spread_pending(pending)
        if count == 0:
            return 0, None
        return count, interpolate_shift(
            self.source_field(sources),
            self.corners,
            self.weights,
            stress,
            cohesion,
            active,
            sin_phi,
            cos_phi,
        )

    def grid_field(self, elements: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
        """The far field on the grid ``(3, g_y g_x)`` (C-contiguous) of the mode
        ``coefficients`` ``(n_modes, k)`` on ``elements`` ``(k,)``."""
        return self.source_field(self.spread(np.asarray(elements, dtype=np.int64), coefficients))

    def spread(self, elements: np.ndarray, coefficients: np.ndarray) -> np.ndarray:
        """The mode sources ``(n_modes, g_y g_x)`` of the ``coefficients`` ``(n_modes, k)`` on
        ``elements`` ``(k,)``: area times coefficient, by cloud-in-cell weights (np.bincount)."""
        g_y, g_x = self.shape
        corners = self.corners[:, elements].ravel()
        sources = np.empty((self.n_modes, g_y * g_x))
        strength = self.weights[:, elements] * self.areas[elements]  # (4, k)
        for mode in range(self.n_modes):
            sources[mode] = np.bincount(
                corners, weights=(strength * coefficients[mode]).ravel(), minlength=g_y * g_x
            )
        return sources

    def spread_pending(self, pending: np.ndarray) -> tuple[int, np.ndarray | None]:
        """Take the elements' pending Voigt increments ``pending`` ``(3, n_el)`` (cleared in place
        to ``+0.0``, :func:`mcepm.sim.near_field.take_pending`) and spread their mode sources
        (:func:`mcepm.sim.response.mode_coefficients`) on the grid: ``(k, sources)`` with ``k``
        the elements whose increments were not all zero and ``sources`` ``(n_modes, g_y g_x)``,
        or ``(0, None)``. With numba the spreading is compiled into a buffer that the next call
        overwrites (no full-grid bincount per mode), with the bits of :meth:`spread`."""
        from mcepm.sim import kernels
        from mcepm.sim.near_field import take_pending
        from mcepm.sim.response import mode_coefficients

        elements, increments = take_pending(pending)
        if elements.size == 0:
            return 0, None
        coefficients = mode_coefficients(increments, self.n_modes)
        if numba is None or kernels.implementation != "numba":
            return elements.size, self.spread(elements, coefficients)
        return elements.size, _spread_numba(
            elements, coefficients, self.corners, self.weights, self.areas, self._sources
        )

    def source_field(self, sources: np.ndarray) -> np.ndarray:
        """The far field on the grid ``(3, g_y g_x)`` (C-contiguous) of spread mode sources
        ``(n_modes, g_y g_x)``: forward FFTs, the product with :attr:`spectrum`, inverse FFTs."""
        g_y, g_x = self.shape
        source_spectrum = scipy_fft.rfft2(sources.reshape(self.n_modes, g_y, g_x), axes=(-2, -1))
        field_spectrum = self.spectrum[0] * source_spectrum[0]
        for mode in range(1, self.n_modes):
            field_spectrum += self.spectrum[mode] * source_spectrum[mode]
        field = scipy_fft.irfft2(field_spectrum, s=(g_y, g_x), axes=(-2, -1)).reshape(3, -1)
        return np.ascontiguousarray(field)

    def mode_fields(self, elements: np.ndarray, at: np.ndarray) -> np.ndarray:
        """Far field ``(n_modes, 3, m)`` at the centroids ``at`` ``(m,)`` of a unit eigenstrain of
        each mode on every one of ``elements`` ``(k,)`` together (one spreading, one forward FFT,
        ``3 n_modes`` inverse FFTs): the field of the sum of the elements' sources, per mode."""
        elements = np.asarray(elements, dtype=np.int64)
        at = np.asarray(at, dtype=np.int64)
        g_y, g_x = self.shape
        strength = self.weights[:, elements] * self.areas[elements]  # (4, k)
        sources = np.bincount(
            self.corners[:, elements].ravel(), weights=strength.ravel(), minlength=g_y * g_x
        )
        source_spectrum = scipy_fft.rfft2(sources.reshape(g_y, g_x))
        field = scipy_fft.irfft2(
            self.spectrum * source_spectrum, s=(g_y, g_x), axes=(-2, -1)
        ).reshape(self.n_modes, 3, -1)
        corners, weights = self.corners[:, at], self.weights[:, at]
        return np.stack(
            [interpolate(np.ascontiguousarray(mode), corners, weights) for mode in field]
        )

    def separation(self, source: int) -> np.ndarray:
        """Nearest-image separations ``(n_el, 2)`` of every centroid from ``source``'s."""
        separation = self.centroids - self.centroids[source]
        separation[:, 0] = nearest_image(separation[:, 0], self.lx)
        separation[:, 1] = nearest_image(separation[:, 1], self.ly)
        return separation

    def direct_stress(self, source: int, coefficients: np.ndarray) -> np.ndarray:
        """The reference :meth:`stress` approximates: ``w G`` of one source evaluated directly at
        every centroid ``(3, n_el)`` (``coefficients`` ``(n_modes,)``; no grid, O(n_el) kernel
        evaluations; tests and ``benchmarks/bench_far_grid.py`` measure the grid against it)."""
        separation = self.separation(source)
        weight = taper(np.hypot(*separation.T), self.radius, self.inner)
        field = np.zeros((self.n_modes, 3, self.n_el))
        outside = weight > 0
        field[..., outside] = (
            weight[outside]
            * self.areas[source]
            * self.kernel.stress(separation[outside, 0], separation[outside, 1])
        )
        return np.einsum("m,mcj->cj", np.asarray(coefficients, dtype=float), field)
