"""Fast numpy twins of the real-space Eshelby far fields and of the yield-function perturbation.

These are the closed forms derived symbolically in :mod:`mcepm.theory.far_field` and
:mod:`mcepm.theory.yield_function`; the test suite checks that each twin equals the lambdified
derivation. Exact prefactors: the paper writes ``(a/r)^d`` and drops a factor ``1/pi``; these
functions carry it, e.g. ``dp = A a^2 cos(2 theta) / (pi r^2)`` with
``A = 2 mu eps_star/(1 + mu/K)``.
"""

from __future__ import annotations

import numpy as np

from mcepm.theory.arguments import phi_radians, require_finite, require_positive


def _polar(x, y):
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    r2 = x * x + y * y
    if np.any(r2 == 0.0):
        raise ValueError(
            "eshelby far field: points (x, y) must differ from the origin (r > 0); "
            "the far field is singular at the transformation site"
        )
    return r2, np.arctan2(y, x)


def eshelby_far_field(x, y, *, mu, K, eps_star=1.0, eps_v=0.0, area=1.0, psi=0.0):
    """Exact far field ``(dp, dsigma, dsigma_xy)`` of a point transformation at the origin.

    Shear part (eq. for delta p, delta sigma, delta sigma_xy in sec. "Meso-scale Failure Criterion",
    with the exact ``1/pi``), for a pure-shear eigenstrain ``eps_star * area`` whose extension axis
    is rotated by ``psi`` (radians) from the x axis::

        dp        =  A area cos(2(theta - psi)) / (pi r^2)
        dsigma    = -A area cos(4 theta - 2 psi) / (pi r^2)
        dsigma_xy = -A area sin(4 theta - 2 psi) / (pi r^2),     A = 2 mu eps_star / (1 + mu/K)

    Dilation part, eigenstrain ``(eps_v/2) delta * area`` (no far-field pressure)::

        dsigma    = -(mu eps_v / (1 + mu/K)) area cos(2 theta) / (pi r^2)
        dsigma_xy = -(mu eps_v / (1 + mu/K)) area sin(2 theta) / (pi r^2)

    Parameters
    ----------
    x, y : array_like
        Field points relative to the transformation, broadcast together; shape ``S``. ``r > 0``.
    mu, K : float
        Shear and 2D bulk modulus (``K = lambda + mu``), both > 0.
    eps_star, eps_v, area : float
        Shear and volumetric transformation strains and the transformed area ``a^2`` (> 0).
    psi : float
        Rotation of the shear eigenstrain's extension axis, radians.

    Returns
    -------
    dp, dsigma, dsigma_xy : ndarray, shape ``S``
        Pressure (positive in compression), axial shear ``(s_xx - s_yy)/2`` and ``s_xy``
        perturbations.
    """
    mu = require_positive("mu", mu)
    K = require_positive("K", K)
    area = require_positive("area", area)
    eps_star = require_finite("eps_star", eps_star)
    eps_v = require_finite("eps_v", eps_v)
    psi = require_finite("psi", psi)
    r2, theta = _polar(x, y)
    scale = area / (np.pi * r2)
    shear = 2.0 * mu * eps_star / (1.0 + mu / K) * scale
    dilation = mu * eps_v / (1.0 + mu / K) * scale
    dp = shear * np.cos(2.0 * (theta - psi))
    dsigma = -shear * np.cos(4.0 * theta - 2.0 * psi) - dilation * np.cos(2.0 * theta)
    dsigma_xy = -shear * np.sin(4.0 * theta - 2.0 * psi) - dilation * np.sin(2.0 * theta)
    return dp, dsigma, dsigma_xy


def yield_perturbation(
    x, y, *, mu, K, phi_deg, eps_star=1.0, eps_v=0.0, area=1.0, psi=0.0, omega=0.0
):
    """First-order change ``delta f_y`` of the Mohr-Coulomb yield function (eq. for delta f_y).

    ``delta f_y = cos(2 omega) dsigma + sin(2 omega) dsigma_xy - sin(phi) dp`` for a background
    whose deviatoric principal (extension) axis is at ``omega`` (radians; ``omega = 0`` is the
    paper's ``sigma > 0, sigma_xy = 0``, where ``delta f_y = dsigma - sin(phi) dp``). ``phi_deg`` in
    degrees, ``0 <= phi_deg < 90``. Other parameters as :func:`eshelby_far_field`; returns shape
    ``S``.
    """
    phi = phi_radians(phi_deg)
    omega = require_finite("omega", omega)
    dp, dsigma, dsigma_xy = eshelby_far_field(
        x, y, mu=mu, K=K, eps_star=eps_star, eps_v=eps_v, area=area, psi=psi
    )
    return np.cos(2.0 * omega) * dsigma + np.sin(2.0 * omega) * dsigma_xy - np.sin(phi) * dp
