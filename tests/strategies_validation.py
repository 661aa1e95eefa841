"""Synthetic fields with known answers and the hypothesis strategies that draw them.

Shared by the ``tests/test_validation_*.py`` modules. Angles are measured from the x axis,
counter-clockwise; fields are arrays of shape (ny, nx) indexed ``[iy, ix]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import settings
from hypothesis import strategies as st

from mcepm.validation.observables.correlation import lag_axes

# Small coprime (m, k): a band along (m lx, k ly) closes on itself after one period.
BAND_ORDERS = ((1, 1), (1, 2), (2, 3), (1, 3))


@dataclass(frozen=True)
class BandGeometry:
    """A periodic band family in an ``lx x ly`` box gridded with square cells of side ``h``.

    The mirror family (direction ``(-m lx, k ly)``, angle ``180 - theta0``) closes too.
    """

    m: int
    k: int
    lx: float
    ly: float
    nx: int
    ny: int

    @property
    def box(self) -> tuple[float, float]:
        return (self.lx, self.ly)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.ny, self.nx)

    @property
    def h(self) -> float:
        return self.lx / self.nx

    @property
    def theta0_deg(self) -> float:
        """Band angle in (0, 90) degrees."""
        return float(np.degrees(np.arctan2(self.k * self.ly, self.m * self.lx)))

    @property
    def spacing(self) -> float:
        """Distance between neighbouring periodic images of one band, ``lx ly / |d|``."""
        return self.lx * self.ly / np.hypot(self.m * self.lx, self.k * self.ly)


def cell_centres(shape: tuple[int, int], box: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Cell-centre coordinate arrays ``(x, y)``, each of shape (ny, nx)."""
    ny, nx = shape
    lx, ly = box
    return np.meshgrid((np.arange(nx) + 0.5) * lx / nx, (np.arange(ny) + 0.5) * ly / ny)


def band_distance(
    geom: BandGeometry, x: np.ndarray, y: np.ndarray, mirror: bool, offset: float
) -> np.ndarray:
    """Signed distance of the points ``(x, y)`` to the nearest band of the family at ``theta0``
    (at ``180 - theta0`` if ``mirror``) whose bands sit at normal positions
    ``(offset + j) * spacing``, j integer; exactly periodic in the box. Shape of ``x``."""
    m = -geom.m if mirror else geom.m
    normal = np.array([-geom.k * geom.ly, m * geom.lx]) / np.hypot(m * geom.lx, geom.k * geom.ly)
    phase = (normal[0] * x + normal[1] * y) / geom.spacing - offset
    return geom.spacing * (phase - np.round(phase))


def band_fields(
    geom: BandGeometry, width: float, noise: float, n_fields: int, rng: np.random.Generator
) -> np.ndarray:
    """Realisations of a Gaussian band (std ``width``) at ``theta0`` plus one at
    ``180 - theta0``, at random offsets, plus white noise of std ``noise``.
    Shape (n_fields, ny, nx)."""
    gx, gy = cell_centres(geom.shape, geom.box)
    out = np.empty((n_fields,) + geom.shape)
    for i in range(n_fields):
        out[i] = noise * rng.standard_normal(geom.shape)
        for mirror in (False, True):
            dist = band_distance(geom, gx, gy, mirror, rng.random())
            out[i] += np.exp(-0.5 * (dist / width) ** 2)
    return out


def jittered_centroids(
    counts: tuple[int, int], box: tuple[float, float], jitter: float, rng: np.random.Generator
) -> np.ndarray:
    """Centroids of an irregular mesh: a ``counts = (n_y, n_x)`` lattice of cell centres, each
    moved uniformly by up to ``jitter`` lattice spacings per axis, wrapped into the box; any two
    are at least ``1 - 2 jitter`` spacings apart. Shape (n_y n_x, 2)."""
    n_y, n_x = counts
    gx, gy = cell_centres((n_y, n_x), box)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    pts += rng.uniform(-jitter, jitter, pts.shape) * [box[0] / n_x, box[1] / n_y]
    return np.mod(pts, box)


def band_activity(
    centroids: np.ndarray, geom: BandGeometry, half_width: float, rng: np.random.Generator
) -> np.ndarray:
    """Boolean activity, shape (n_el,): elements whose centroid lies within ``half_width`` of a
    band at ``theta0`` or of one at ``180 - theta0`` (random offsets)."""
    active = np.zeros(centroids.shape[0], dtype=bool)
    for mirror in (False, True):
        dist = band_distance(geom, centroids[:, 0], centroids[:, 1], mirror, rng.random())
        active |= np.abs(dist) < half_width
    return active


def eshelby_theta_max_deg(s: float) -> float:
    """Angle of the maximum of ``-cos 4t - s cos 2t`` on (0, 90): ``cos 2t = -s / 4``."""
    return float(np.degrees(0.5 * np.arccos(-s / 4.0)))


def eshelby_map(
    shape: tuple[int, int], box: tuple[float, float], s: float, positive_part: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centred map ``f(theta) / r^2`` with ``f = -cos 4t - s cos 2t`` (its positive part if
    ``positive_part``), zero at the origin; returns ``(values (ny, nx), x (nx,), y (ny,))``."""
    x, y = lag_axes(shape, box)
    gx, gy = np.meshgrid(x, y)
    r2 = gx**2 + gy**2
    t = np.arctan2(gy, gx)
    f = -np.cos(4 * t) - s * np.cos(2 * t)
    if positive_part:
        f = np.maximum(f, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.where(r2 > 0, f / r2, 0.0)
    return values, x, y


def blob_field(
    shape: tuple[int, int],
    box: tuple[float, float],
    centres: np.ndarray,
    angle_deg: float,
    length: float,
    width: float,
) -> np.ndarray:
    """Sum of elongated Gaussian blobs (std ``length`` along ``angle_deg``, ``width`` across)
    centred at ``centres`` (shape (n_blobs, 2), relative to the box centre). Not periodic: the
    caller keeps the blobs well inside the box. Shape (ny, nx)."""
    gx, gy = cell_centres(shape, box)
    gx, gy = gx - 0.5 * box[0], gy - 0.5 * box[1]
    c, s = np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))
    out = np.zeros(shape)
    for cx, cy in centres:
        u = c * (gx - cx) + s * (gy - cy)
        v = -s * (gx - cx) + c * (gy - cy)
        out += np.exp(-0.5 * ((u / length) ** 2 + (v / width) ** 2))
    return out


@st.composite
def band_geometries(draw) -> BandGeometry:
    """Periodic band geometries with ``theta0`` in [52, 72] degrees: an order from
    ``BAND_ORDERS``, aspect ratio ``ly / lx`` in [0.6, 1.6], square cells, ``nx = 128``."""
    m, k = draw(st.sampled_from(BAND_ORDERS))
    # aspect a = ly / lx such that theta0 = atan(k a / m) lies in [52, 72] degrees; the range
    # is non-empty for every order in BAND_ORDERS
    a_lo = max(m * np.tan(np.radians(52.0)) / k, 0.6)
    a_hi = min(m * np.tan(np.radians(72.0)) / k, 1.6)
    nx = 128
    ny = draw(st.integers(int(np.ceil(a_lo * nx)), int(np.floor(a_hi * nx))))
    return BandGeometry(m=m, k=k, lx=1.0, ly=ny / nx, nx=nx, ny=ny)


seeds = st.integers(0, 2**32 - 1)


def examples(n: int) -> settings:
    """Hypothesis settings of these tests: ``n`` examples, no per-example deadline."""
    return settings(max_examples=n, deadline=None)
