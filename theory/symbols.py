"""Shared sympy symbols and sign conventions of :mod:`mcepm.theory`.

Conventions (used by every module of the package):

* Stress decomposition (paper, sec. "Meso-scale Failure Criterion"):
  ``sigma_ab = -p delta_ab + sigma (x_a x_b - y_a y_b) + sigma_xy (x_a y_b + y_a x_b)``, i.e.
  ``p = -(sigma_xx + sigma_yy)/2`` (positive in compression), ``sigma = (sigma_xx - sigma_yy)/2``.
* 2D elasticity: Lame constants ``lam``, ``mu``; 2D bulk modulus ``K = lam + mu``.
* Fourier transform: ``f_hat(q) = int f(r) exp(-i q.r) d^2r`` and
  ``f(r) = int f_hat(q) exp(+i q.r) d^2q / (2 pi)^2``, so ``d/dx_a -> +i q_a``.
* Polar angles: ``theta`` is the real-space angle of ``r`` measured from the x axis; ``theta_q`` the
  angle of the wave vector ``q``. Angles are radians everywhere inside the package.
* A transformation of integrated strength ``eps_star * area`` (``area`` = the paper's ``a^d``,
  d = 2): pure shear ``eps_star (e_x e_x - e_y e_y)`` rotated by ``psi``, and dilation
  ``(eps_v / 2) delta_ab`` (trace ``eps_v``).
"""

from __future__ import annotations

import sympy as sp

# Elastic constants (positive).
mu = sp.Symbol("mu", positive=True)
lam = sp.Symbol("lambda", real=True)
K = sp.Symbol("K", positive=True)

# Wave vector in Cartesian and polar form.
q_x, q_y = sp.symbols("q_x q_y", real=True)
q = sp.Symbol("q", positive=True)
theta_q = sp.Symbol("theta_q", real=True)

# Real-space polar coordinates.
r = sp.Symbol("r", positive=True)
theta = sp.Symbol("theta", real=True)

# Transformation amplitudes and orientation.
eps_star = sp.Symbol("epsilon_*", real=True)
eps_v = sp.Symbol("epsilon_v", real=True)
area = sp.Symbol("a^2", positive=True)
psi = sp.Symbol("psi", real=True)

# Mohr-Coulomb material parameters and background stress.
phi = sp.Symbol("phi", real=True)
cohesion = sp.Symbol("c", positive=True)
p = sp.Symbol("p", real=True)
sigma = sp.Symbol("sigma", real=True)
sigma_xy = sp.Symbol("sigma_xy", real=True)
omega = sp.Symbol("omega", real=True)  # principal-axis angle of the background deviatoric stress
tau_background = sp.Symbol("tau_0", positive=True)

# Slip-line orientation and ratio of volumetric to shear transformation strain.
alpha = sp.Symbol("alpha", real=True)
dilatancy = sp.Symbol("d", real=True)  # d = eps_v / (2 eps_star)

#: ``A = 2 mu eps_star / (1 + mu/K)``: the amplitude shared by all shear far fields.
shear_amplitude = 2 * mu * eps_star / (1 + mu / K)

#: Index pairs of a 2D symmetric tensor.
DIM = 2
