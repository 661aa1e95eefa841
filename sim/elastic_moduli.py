"""Linear isotropic 2D elasticity and the Voigt / stress-invariant conventions of :mod:`mcepm.sim`.

Conventions
-----------
* Strain in Voigt form: ``[e_xx, e_yy, 2 e_xy]`` (engineering shear).
* Stress in Voigt form: ``[s_xx, s_yy, s_xy]``; tension positive.
* Voigt arrays are *component-major*: shape ``(3, ...)``, e.g. ``(3, n_el)`` for element fields, so
  each component is a contiguous row and ``s_xx, s_yy, s_xy = stress`` unpacks them.
* Pressure ``p = -(s_xx + s_yy) / 2`` (positive in compression), axial shear
  ``sigma = (s_xx - s_yy) / 2`` and ``sigma_xy = s_xy``.
* Hooke's law ``s = lambda tr(e) I + 2 mu e`` with the 2D bulk modulus ``K = lambda + mu``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ElasticModuli:
    """Isotropic 2D elastic moduli.

    Attributes
    ----------
    mu : float
        Shear modulus, > 0 (the unit of stress: default 1).
    K : float
        2D bulk modulus ``lambda + mu``, > 0 (default 2, i.e. 2D Poisson ratio 1/3).
    """

    mu: float = 1.0
    K: float = 2.0

    def __post_init__(self):
        for name in ("mu", "K"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, numbers.Real)
                or not math.isfinite(value)
                or value <= 0
            ):
                raise ValueError(f"{name} must be a finite real number > 0, got {value!r}")
            object.__setattr__(self, name, float(value))

    @property
    def lam(self):
        """float: first Lame parameter ``lambda = K - mu`` (may be negative in 2D)."""
        return self.K - self.mu

    @property
    def plane_strain_young(self) -> float:
        """float: ``E' = 4 K mu / (K + mu)``, the axial stress per unit axial strain of a
        plane-strain sample with traction-free sides (the biaxial sample's loading modulus)."""
        return 4.0 * self.K * self.mu / (self.K + self.mu)

    def loading_strain(self, stress: float, geometry: str = "periodic") -> float:
        """The elastic loading strain of a macroscopic stress: the toolkit's one conversion of a
        strength into the strain unit ``eps_y``.

        ``geometry = "periodic"``: the shear strain ``sigma / (2 mu)`` of an axial shear stress
        ``sigma`` (the paper's ``eps_y = sigma_y / (2 mu)``); ``"biaxial"``: the axial shortening
        ``2 q / E'`` of a deviator ``q`` (:attr:`plane_strain_young`).
        """
        if geometry == "periodic":
            return float(stress) / (2.0 * self.mu)
        if geometry == "biaxial":
            return 2.0 * float(stress) / self.plane_strain_young
        raise ValueError(f"geometry must be 'periodic' or 'biaxial', got {geometry!r}")

    @property
    def poisson_ratio(self):
        """float: 2D Poisson ratio ``(K - mu) / (K + mu)``."""
        return (self.K - self.mu) / (self.K + self.mu)

    def voigt_matrix(self):
        """Stiffness ``C`` mapping Voigt strain to Voigt stress, ndarray of shape ``(3, 3)``."""
        lam, mu = self.lam, self.mu
        return np.array([[lam + 2.0 * mu, lam, 0.0], [lam, lam + 2.0 * mu, 0.0], [0.0, 0.0, mu]])

    def hooke(self, strain, weight=1.0):
        """Voigt stress ``weight * (C : strain)`` (equal to ``weight * (voigt_matrix() @ strain)``).

        Parameters
        ----------
        strain : ndarray, shape ``(3, ...)``
            Component-major ``[e_xx, e_yy, 2 e_xy]``.
        weight : float or ndarray broadcastable to ``strain[0]``
            Factor applied to the stress, e.g. element areas to get force-like quantities.

        Returns
        -------
        ndarray, shape ``(3, ...)``
            ``[s_xx, s_yy, s_xy]`` (times ``weight``).
        """
        e_xx, e_yy, gamma = strain
        two_mu = 2.0 * self.mu * weight
        volumetric = (self.lam * weight) * (e_xx + e_yy)
        stress = np.empty(np.shape(strain))
        np.multiply(two_mu, e_xx, out=stress[0])
        np.multiply(two_mu, e_yy, out=stress[1])
        stress[:2] += volumetric
        np.multiply(self.mu * weight, gamma, out=stress[2])
        return stress


def strain_to_voigt(strain):
    """Voigt form ``[e_xx, e_yy, 2 e_xy]`` of strain tensors.

    Parameters
    ----------
    strain : array_like, shape ``(..., 2, 2)``
        Strain tensors; only the symmetric part is used (a rotation carries no stress).

    Returns
    -------
    ndarray, shape ``(3, ...)``
        Component-major ``[e_xx, e_yy, 2 e_xy]``.
    """
    strain = np.asarray(strain, dtype=float)
    if strain.shape[-2:] != (2, 2):
        raise ValueError(f"strain must have shape (..., 2, 2), got {strain.shape}")
    return np.stack([strain[..., 0, 0], strain[..., 1, 1], strain[..., 0, 1] + strain[..., 1, 0]])


def pressure_and_shear(stress):
    """Pressure and the two shear-stress components of Voigt stresses.

    Parameters
    ----------
    stress : array_like, shape ``(3, ...)``
        Component-major ``[s_xx, s_yy, s_xy]``.

    Returns
    -------
    p, sigma, sigma_xy : ndarray, each of shape ``(...)``
        ``p = -(s_xx + s_yy)/2`` (compression positive), ``sigma = (s_xx - s_yy)/2``,
        ``sigma_xy = s_xy``.
    """
    stress = np.asarray(stress, dtype=float)
    if stress.shape[:1] != (3,):
        raise ValueError(f"stress must have shape (3, ...), got {stress.shape}")
    s_xx, s_yy, s_xy = stress
    return -0.5 * (s_xx + s_yy), 0.5 * (s_xx - s_yy), s_xy.copy()
