"""The periodic continuum Eshelby kernel: stress of a point eigenstrain in an ``lx x ly`` cell.

This is the far-field operator of a named approximate backend (:mod:`mcepm.sim.far_grid`): beyond a
radius ``R`` the stress response of an element's eigenstrain is taken from the continuum instead of
the element's finite-element response column. It is the exact continuum counterpart of those
columns: the same periodic cell and the same imposed macroscopic strain (a uniform eigenstrain
causes no fluctuation), so the cell average of the field of an eigenstrain ``e`` on an area ``a`` is
``-C:e a / (lx ly)`` in both.

Fourier space (the numeric twin of :mod:`mcepm.theory.eshelby_fourier`, appendix
eq:effectiveFourier -> eq:displacement): an eigenstrain ``e a delta(x)`` loads the medium like the
body force ``-div (C:e) a delta``; with ``tau = C:e`` and the acoustic tensor ``N(qhat) = mu I +
K qhat qhat`` (``K = lambda + mu``, the 2D bulk modulus) equilibrium gives ``u_hat = -i a N^-1 tau
q / q^2``, the strain ``eps_hat = a sym(N^-1 tau qhat (x) qhat)`` and the total stress

    sigma_hat(q) = C : (eps_hat(q) - e) a   (q != 0),        sigma_hat(0) = -C : e a

(:func:`fourier_stress`; the ``q = 0`` fluctuation vanishes because the macroscopic strain is
imposed). For the axial-shear mode this is the appendix's ``p_bar = -A a cos 2theta_q``,
``sigma_bar = -A a (1 + cos 4theta_q) / 2`` (less its delta term), ``A = 2 mu / (1 + mu/K)``.

Real space. ``sigma_hat`` is a sum of angular harmonics ``c_n exp(i n theta_q)``, n in {0, +-2,
+-4} (:func:`harmonic_coefficients`), and ``exp(i n theta_q)`` transforms to ``i^|n| exp(i n theta)
I_|n|(r) / (2 pi)`` with ``I_n(r) = int_0^inf J_n(q r) exp(-s^2 q^2 / 2) q dq`` when smoothed by a
Gaussian of width ``s`` (a hypergeometric closed form, :func:`smoothed_radial`), and to
``|n| i^|n| exp(i n theta) / (2 pi r^2)`` for the point source (``n = 0``: a delta, no far field).
The periodic field is split as

    G_per(x) = w(x*) G_plane(x*) + B(x) + (1 - w(x*)) D(x*),
    B(x) = G_per,s(x) - w(x*) G_plane,s(x*),      D = G_plane - G_plane,s,

exactly, up to the images' share of ``D`` (``O(s^2 / L^4)``), with ``x*`` the nearest-image
separation and ``w`` a smooth window (1 for ``|x*| <= L/4`` along both axes, 0 at the cell's edge,
:func:`window`): the point field of the infinite plane, evaluated exactly, plus a correction ``B``
for the periodic images and the cell mean that is smooth on the cell's scale (near the source the
singular parts cancel, at the cell's edge the window has removed the nearest-image switch), so a
coarse table interpolated bilinearly suffices, plus the smoothing's own bias ``D`` where the window
is below 1 (analytic). ``G_per,s`` is one inverse FFT of the smoothed lattice sum ``(1/(lx ly))
sum_q sigma_hat(q) exp(-s^2 q^2/2) exp(i q.x)`` (``q = 2 pi (k/lx, m/ly)``) on the table's grid;
the default ``s = 2 dx`` puts the Gaussian below 1e-8 at the Nyquist wavenumber. (Smoothing alone
would not do: the degree-4 harmonic is not harmonic in ``x``, so a Gaussian changes it by the
relative ``-6 (s/r)^2`` at every distance.)

Conventions: separations ``x = field point - source`` (any values; wrapped); stresses Voigt
``[s_xx, s_yy, s_xy]``, tension positive (:mod:`mcepm.sim.elastic_moduli`); the modes are
the rows of :data:`MODES` (those of :mod:`mcepm.sim.response`): ``dev = [1, -1, 0]``,
``shear = [0, 0, 1]``, ``vol = [1, 1, 0]``, each per unit area of the source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

from mcepm.sim.elastic_moduli import ElasticModuli

#: Voigt eigenstrain modes ``(3 modes, 3 components)``: axial shear, engineering shear, dilation.
MODES = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
#: The angular orders of ``sigma_hat(theta_q)``.
ORDERS = np.array([-4, -2, 0, 2, 4])
#: Smoothing width in grid spacings (Gaussian below 1e-8 at the Nyquist wavenumber).
SMOOTHING_SPACINGS = 2.0
#: Default correction grid: points along the longer side.
DEFAULT_GRID = 128


def fourier_stress(moduli: ElasticModuli, q_x, q_y, modes: np.ndarray = MODES) -> np.ndarray:
    """Total stress ``sigma_hat(q)`` per unit source area of the eigenstrain ``modes``.

    Parameters
    ----------
    moduli : ElasticModuli
    q_x, q_y : array_like, broadcast to shape ``S``
        Wave vectors (only their direction matters for ``q != 0``); ``q = 0`` gets the mean-field
        value ``-C : mode``.
    modes : ndarray, shape ``(n_modes, 3)``
        Voigt eigenstrains ``[e_xx, e_yy, 2 e_xy]``.

    Returns
    -------
    ndarray, shape ``(n_modes, 3) + S``
        Voigt stresses ``[s_xx, s_yy, s_xy]``.
    """
    q_x, q_y = np.broadcast_arrays(np.asarray(q_x, dtype=float), np.asarray(q_y, dtype=float))
    shape = q_x.shape
    q_x, q_y = q_x.reshape(-1), q_y.reshape(-1)
    norm = np.hypot(q_x, q_y)
    zero = norm == 0.0
    safe = np.where(zero, 1.0, norm)
    c, s = np.where(zero, 1.0, q_x / safe), np.where(zero, 0.0, q_y / safe)
    mu, bulk = moduli.mu, moduli.K
    kappa = bulk / (mu + bulk)  # N^-1 = (I - kappa qhat qhat) / mu
    modes = np.asarray(modes, dtype=float)
    out = np.empty((modes.shape[0], 3) + q_x.shape)
    for index, mode in enumerate(modes):
        tau = moduli.hooke(mode[:, None])[:, 0]  # Voigt C:e
        t_x = tau[0] * c + tau[2] * s  # (tau qhat)_x
        t_y = tau[2] * c + tau[1] * s
        projection = kappa * (c * t_x + s * t_y)
        v_x, v_y = (t_x - projection * c) / mu, (t_y - projection * s) / mu  # N^-1 tau qhat
        strain = np.stack([v_x * c, v_y * s, v_x * s + v_y * c])  # Voigt sym(v (x) qhat)
        strain = np.where(zero, 0.0, strain) - mode[:, None]
        out[index] = moduli.hooke(strain)
    return out.reshape(out.shape[:2] + shape)


def harmonic_coefficients(moduli: ElasticModuli, modes: np.ndarray = MODES) -> np.ndarray:
    """``c_n`` of ``sigma_hat(theta_q) = sum_n c_n exp(i n theta_q)`` for ``n`` in :data:`ORDERS`:
    complex ``(n_modes, 3, 5)``. Exact (16 samples resolve orders up to 7); the tests check that no
    other order is present."""
    angles = 2 * np.pi * np.arange(16) / 16
    samples = fourier_stress(moduli, np.cos(angles), np.sin(angles), modes)  # (n_modes, 3, 16)
    spectrum = np.fft.fft(samples, axis=-1) / 16
    return spectrum[..., ORDERS % 16]


def smoothed_radial(order: int, r: np.ndarray, smoothing: float) -> np.ndarray:
    """``I_n(r) = int_0^inf J_n(q r) exp(-s^2 q^2 / 2) q dq`` for even ``n = order >= 0``:
    ``Gamma(n/2 + 1) r^n / (2^(n+1) a^(n/2+1) n!) 1F1(n/2 + 1; n + 1; -r^2/(4a))``, ``a = s^2/2``
    (Gradshteyn & Ryzhik 6.631.1); tends to ``n / r^2`` for ``r >> s``."""
    a = 0.5 * smoothing**2
    r = np.asarray(r, dtype=float)
    prefactor = math.gamma(order / 2 + 1) / (
        2 ** (order + 1) * a ** (order / 2 + 1) * math.factorial(order)
    )
    return prefactor * r**order * special.hyp1f1(order / 2 + 1, order + 1, -r * r / (4 * a))


def _harmonic_field(coefficients, dx, dy, radial) -> np.ndarray:
    """``sum_n c_n i^|n| radial(|n|, r) exp(i n theta) / (2 pi)``, real ``(n_modes, 3) + S``."""
    r = np.hypot(dx, dy)
    phase = np.exp(1j * np.arctan2(dy, dx))
    total = np.zeros(coefficients.shape[:2] + r.shape, dtype=complex)
    for index, order in enumerate(ORDERS.tolist()):
        weight = (1j ** abs(order)) * radial(abs(order), r) * phase**order / (2 * np.pi)
        total += coefficients[(slice(None), slice(None), index) + (None,) * r.ndim] * weight
    return total.real


def _nearest_image(d: np.ndarray, length: float) -> np.ndarray:
    return d - length * np.round(d / length)


def window(near_x, near_y, lx: float, ly: float) -> np.ndarray:
    """The split's window ``w = c(2|x*|/lx) c(2|y*|/ly)`` of nearest-image separations (shape
    ``S``): ``c(t) = 1`` for ``t <= 1/2``, ``1 - S(2t - 1)`` above with the C2 smoothstep
    ``S(u) = 6u^5 - 15u^4 + 10u^3``, so ``w = 0`` on the cell's edge."""

    def profile(t):
        u = np.clip(2.0 * t - 1.0, 0.0, 1.0)
        return 1.0 - u**3 * (10.0 - 15.0 * u + 6.0 * u * u)

    return profile(2.0 * np.abs(near_x) / lx) * profile(2.0 * np.abs(near_y) / ly)


def _point_radial(order, r):
    return order / (r * r) if order else np.zeros_like(r)


@dataclass(frozen=True, eq=False)
class PeriodicEshelbyKernel:
    """The periodic Eshelby stress kernel of a cell (see the module docstring for its derivation).

    Attributes
    ----------
    moduli : ElasticModuli
    lx, ly : float
        The cell.
    coefficients : ndarray, complex ``(n_modes, 3, 5)``, read-only
        Angular harmonics of ``sigma_hat`` (:func:`harmonic_coefficients`).
    correction : ndarray, ``(n_modes, 3, g_y, g_x)``, read-only
        ``B`` at the separations ``(i lx / g_x, j ly / g_y)`` (``correction[..., j, i]``).
    smoothing : float
        Gaussian width used to build :attr:`correction`.
    """

    moduli: ElasticModuli
    lx: float
    ly: float
    coefficients: np.ndarray
    correction: np.ndarray
    smoothing: float

    @property
    def n_modes(self) -> int:
        return self.coefficients.shape[0]

    def plane_field(self, dx, dy) -> np.ndarray:
        """Point field of the infinite plane ``(n_modes, 3) + S`` at separations ``dx, dy`` (shape
        ``S``, not wrapped, ``r > 0``), per unit source area."""
        dx, dy = np.broadcast_arrays(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))
        return _harmonic_field(self.coefficients, dx, dy, _point_radial)

    def smoothing_bias(self, dx, dy) -> np.ndarray:
        """``D = G_plane - G_plane,s`` ``(n_modes, 3) + S`` at separations ``dx, dy`` (not
        wrapped, ``r > 0``)."""
        dx, dy = np.broadcast_arrays(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))
        smoothing = self.smoothing
        return _harmonic_field(
            self.coefficients,
            dx,
            dy,
            lambda order, r: _point_radial(order, r) - smoothed_radial(order, r, smoothing),
        )

    def image_correction(self, dx, dy) -> np.ndarray:
        """``B`` ``(n_modes, 3) + S`` at separations ``dx, dy`` (wrapped), bilinear in the table."""
        dx, dy = np.broadcast_arrays(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))
        g_y, g_x = self.correction.shape[2:]
        fx = np.mod(dx / self.lx, 1.0) * g_x
        fy = np.mod(dy / self.ly, 1.0) * g_y
        i0, j0 = np.floor(fx).astype(np.int64), np.floor(fy).astype(np.int64)
        wx, wy = fx - i0, fy - j0
        i0, j0 = i0 % g_x, j0 % g_y
        i1, j1 = (i0 + 1) % g_x, (j0 + 1) % g_y
        t = self.correction
        return (1 - wy) * ((1 - wx) * t[:, :, j0, i0] + wx * t[:, :, j0, i1]) + wy * (
            (1 - wx) * t[:, :, j1, i0] + wx * t[:, :, j1, i1]
        )

    def stress(self, dx, dy) -> np.ndarray:
        """Periodic field ``(n_modes, 3) + S`` per unit source area at separations ``dx, dy``
        (shape ``S``, any values; the nearest image must not be the source itself)."""
        dx, dy = np.broadcast_arrays(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))
        near_x, near_y = _nearest_image(dx, self.lx), _nearest_image(dy, self.ly)
        weight = window(near_x, near_y, self.lx, self.ly)
        total = weight * self.plane_field(near_x, near_y) + self.image_correction(dx, dy)
        outer = weight < 1.0
        if np.any(outer):
            total[..., outer] += (1.0 - weight[outer]) * self.smoothing_bias(
                near_x[outer], near_y[outer]
            )
        return total

    def response(self, points: np.ndarray, source, area: float) -> np.ndarray:
        """Voigt stress ``(n_modes, 3, n)`` at ``points`` ``(n, 2)`` of a unit eigenstrain of each
        mode spread on ``area`` at ``source`` ``(2,)`` (a point source of that strength)."""
        separation = np.asarray(points, dtype=float) - np.asarray(source, dtype=float)
        return area * self.stress(separation[:, 0], separation[:, 1])

    def check_conventions(self, radius: float) -> dict[str, float]:
        """The kernel's conventions, checked against :mod:`mcepm.theory` (GooseEPM's habit); both
        numbers are rounding when the conventions hold:

        * ``plane_far_field``: largest deviation of :meth:`plane_field` (axial shear, engineering
          shear and, if present, dilation) from :func:`mcepm.theory.eshelby_far_field` (exact
          prefactors, pressure positive in compression) on a ring of ``radius``, relative to
          ``A / (pi r^2)``;
        * ``appendix_q_space``: largest deviation of :func:`fourier_stress` of the axial shear from
          the appendix's printed ``p_bar``, ``sigma_bar`` (less its delta term ``2 mu eps_star
          area``) over ``theta_q``, relative to ``A``.
        """
        import sympy as sp

        from mcepm.theory import symbols
        from mcepm.theory.eshelby_fourier import appendix_shear_fields_q
        from mcepm.theory.far_field_numeric import eshelby_far_field

        mu, bulk = self.moduli.mu, self.moduli.K
        amplitude = 2 * mu / (1 + mu / bulk)
        angles = np.linspace(0.0, 2 * np.pi, 64, endpoint=False) + 0.1
        x, y = radius * np.cos(angles), radius * np.sin(angles)
        field = self.plane_field(x, y)
        cases = [
            dict(eps_star=1.0),
            dict(eps_star=0.5, psi=math.pi / 4),
            dict(eps_star=0.0, eps_v=2.0),
        ]
        plane = 0.0
        for mode, case in enumerate(cases[: self.n_modes]):
            expected = eshelby_far_field(x, y, mu=mu, K=bulk, **case)
            s_xx, s_yy, s_xy = field[mode]
            got = (-(s_xx + s_yy) / 2, (s_xx - s_yy) / 2, s_xy)
            plane = max(
                plane,
                max(float(np.max(np.abs(g - e))) for g, e in zip(got, expected, strict=True))
                / (amplitude / (math.pi * radius**2)),
            )
        values = {symbols.mu: mu, symbols.K: bulk, symbols.eps_star: 1, symbols.area: 1}
        p_bar, sigma_bar = (
            sp.lambdify(symbols.theta_q, expression.subs(values), "numpy")
            for expression in appendix_shear_fields_q()
        )
        s_xx, s_yy, _ = fourier_stress(self.moduli, np.cos(angles), np.sin(angles), MODES[:1])[0]
        q_space = max(
            float(np.max(np.abs(-(s_xx + s_yy) / 2 - p_bar(angles)))),
            float(np.max(np.abs((s_xx - s_yy) / 2 - (sigma_bar(angles) - 2 * mu)))),
        )
        return {"plane_far_field": plane, "appendix_q_space": q_space / amplitude}


def periodic_eshelby_kernel(
    moduli: ElasticModuli,
    lx: float,
    ly: float,
    *,
    points: int = DEFAULT_GRID,
    volumetric: bool = True,
) -> PeriodicEshelbyKernel:
    """Build the periodic kernel of an ``lx x ly`` cell.

    Parameters
    ----------
    moduli : ElasticModuli
    lx, ly : float
        Cell sides, > 0.
    points : int
        Correction-grid points along the longer side (>= 16; the other side gets the same spacing,
        rounded to an even count). ``B`` varies on the cell's scale: 128 interpolates it to < 1e-3
        of the field at ``r = L/16`` (tested).
    volumetric : bool
        Three modes (with dilation) or the two shear modes.
    """
    for name, value in (("lx", lx), ("ly", ly)):
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
            or value <= 0
        ):
            raise ValueError(f"{name} must be a finite length > 0, got {value!r}")
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 16:
        raise ValueError(f"points must be an integer >= 16, got {points!r}")
    spacing = max(lx, ly) / int(points)
    g_x = max(2 * round(lx / spacing / 2), 4)
    g_y = max(2 * round(ly / spacing / 2), 4)
    smoothing = SMOOTHING_SPACINGS * max(lx / g_x, ly / g_y)
    modes = MODES if volumetric else MODES[:2]
    q_x = 2 * np.pi * np.fft.fftfreq(g_x, d=lx / g_x)
    q_y = 2 * np.pi * np.fft.fftfreq(g_y, d=ly / g_y)
    qx, qy = np.meshgrid(q_x, q_y)  # (g_y, g_x)
    spectrum = fourier_stress(moduli, qx, qy, modes) * np.exp(-0.5 * smoothing**2 * (qx**2 + qy**2))
    smoothed_lattice = np.fft.ifft2(spectrum, axes=(-2, -1)).real * (g_x * g_y / (lx * ly))
    coefficients = harmonic_coefficients(moduli, modes)
    x = _nearest_image(np.arange(g_x) * (lx / g_x), lx)
    y = _nearest_image(np.arange(g_y) * (ly / g_y), ly)
    grid_x, grid_y = np.meshgrid(x, y)
    smoothed_plane = _harmonic_field(
        coefficients, grid_x, grid_y, lambda order, r: smoothed_radial(order, r, smoothing)
    )
    correction = smoothed_lattice - window(grid_x, grid_y, lx, ly) * smoothed_plane
    coefficients.setflags(write=False)
    correction.setflags(write=False)
    return PeriodicEshelbyKernel(
        moduli, float(lx), float(ly), coefficients, correction, float(smoothing)
    )
