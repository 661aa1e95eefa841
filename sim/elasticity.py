"""Periodic linear-elastic cell with element eigenstrains: factorise once, then back-substitute.

The total strain in element ``e`` is ``E + grad u_e`` where ``E`` (2x2, symmetric) is the imposed
homogeneous macroscopic strain and ``u`` the periodic P1 fluctuation; the stress is
``sigma_e = C : (E + grad u_e - eps_eig_e)``. Equilibrium of the fluctuation reads ``K u = f`` with
``f = sum_e A_e B_e^T C eps_eig_e``. ``E`` does not enter ``f`` (and a uniform eigenstrain gives
``f = 0``), so the macroscopic strain never needs a solve.

Rigid translations, the only null space of the periodic ``K``, are removed by pinning node 0:
``u[0] = u[1] = 0`` and the reduced matrix ``K[2:, 2:]`` is factorised. Because every periodic load
``f`` sums to zero per component, the pin carries no reaction and the full system ``K u = f`` holds.
Stresses do not depend on the pin.

A sample with boundaries (:class:`~mcepm.sim.mesh_rectangle.RectangleMesh`) is solved with the
homogeneous Dirichlet conditions ``u[fixed_dofs] = 0`` of :mod:`mcepm.sim.boundary` instead (its
other edges traction-free for the fluctuation); the constrained dofs then carry reactions (the
platen forces), so there only the free rows of ``K u = f`` hold.

Array conventions are those of :mod:`mcepm.sim.elastic_moduli` (component-major Voigt arrays
of shape ``(3, n_el)``: strain ``[e_xx, e_yy, 2 e_xy]``, stress ``[s_xx, s_yy, s_xy]``) and
:mod:`mcepm.sim.assembly` (fluctuation dofs interleaved by node, shape ``(2 n_nodes,)``).
"""

from __future__ import annotations

import numpy as np

from mcepm.sim.assembly import MESH_TYPES, stiffness_matrix, strain_displacement_matrix
from mcepm.sim.elastic_moduli import ElasticModuli, strain_to_voigt
from mcepm.sim.linear_solver import FactorizedSPD
from mcepm.sim.mesh import PeriodicMesh


class ElasticProblem:
    """Factorised periodic elasticity problem on a fixed mesh.

    Parameters
    ----------
    mesh : PeriodicMesh
    moduli : ElasticModuli
    backend : {"auto", "cholespy", "scipy"}
        Sparse factorisation backend, see :mod:`mcepm.sim.linear_solver`.

    Attributes
    ----------
    mesh : PeriodicMesh
    moduli : ElasticModuli
    areas : ndarray, shape ``(n_el,)``
        Element areas (read-only).
    strain_matrix : scipy.sparse.csr_matrix, shape ``(3 n_el, 2 n_nodes)``
        ``B``: fluctuation dofs to component-major Voigt element strains.
    stiffness : scipy.sparse.csr_matrix, shape ``(2 n_nodes, 2 n_nodes)``
        Periodic stiffness ``K`` (scikit-fem assembly), singular (translations).
    fixed_dofs : ndarray of int64 or None
        Dofs held at zero (a sample with boundaries); None for the periodic cell (node 0 pinned).
    free_dofs : slice or ndarray of int64
        The unpinned dofs ``2, 3, ..., 2 n_nodes - 1`` (periodic: node 0 is pinned), else the
        sorted complement of ``fixed_dofs``.
    factor : FactorizedSPD
        Factorisation of ``stiffness[free_dofs, free_dofs]``.
    backend : str
        Concrete factorisation backend.
    """

    def __init__(self, mesh, moduli=ElasticModuli(), *, backend="auto", fixed_dofs=None):
        if not isinstance(mesh, MESH_TYPES):
            raise TypeError(
                f"mesh must be a PeriodicMesh or RectangleMesh, got {type(mesh).__name__}"
            )
        if not isinstance(moduli, ElasticModuli):
            raise TypeError(f"moduli must be an ElasticModuli, got {type(moduli).__name__}")
        if (fixed_dofs is None) != isinstance(mesh, PeriodicMesh):
            raise ValueError(
                "fixed_dofs: give them for a sample with boundaries, and only there "
                "(the periodic cell pins node 0 itself)"
            )
        if fixed_dofs is None:
            self.fixed_dofs = None
            self.free_dofs = slice(2, None)
        else:
            fixed = np.unique(np.asarray(fixed_dofs, dtype=np.int64))
            if fixed.size == 0 or fixed[0] < 0 or fixed[-1] >= 2 * mesh.n_nodes:
                raise ValueError(f"fixed_dofs must be non-empty dof ids in [0, {2 * mesh.n_nodes})")
            fixed.setflags(write=False)
            self.fixed_dofs = fixed
            free = np.setdiff1d(np.arange(2 * mesh.n_nodes), fixed)
            free.setflags(write=False)
            self.free_dofs = free
        self.mesh = mesh
        self.moduli = moduli
        self.areas = mesh.areas()
        self.areas.setflags(write=False)
        self.strain_matrix = strain_displacement_matrix(mesh)
        self._strain_matrix_t = self.strain_matrix.T.tocsr()
        self.stiffness = stiffness_matrix(mesh, moduli)
        self.factor = FactorizedSPD(
            self.stiffness[self.free_dofs][:, self.free_dofs].tocsr(), backend
        )

    @property
    def backend(self):
        """str: the concrete factorisation backend, ``"cholespy"`` or ``"scipy"``."""
        return self.factor.backend

    @property
    def n_dofs(self):
        """int: length ``2 n_nodes`` of a fluctuation vector."""
        return 2 * self.mesh.n_nodes

    def _eigenstrain_voigt(self, eps_eig):
        eps_eig = np.asarray(eps_eig, dtype=float)
        if eps_eig.shape != (self.mesh.n_el, 2, 2):
            raise ValueError(
                f"eps_eig must have shape ({self.mesh.n_el}, 2, 2), got {eps_eig.shape}"
            )
        return strain_to_voigt(eps_eig)

    def _fluctuation(self, u):
        u = np.asarray(u, dtype=float)
        if u.shape != (self.n_dofs,):
            raise ValueError(f"u must have shape ({self.n_dofs},), got {u.shape}")
        return u

    def load_from_voigt(self, eigen_voigt):
        """Load vector ``f = sum_e A_e B_e^T C eps_eig_e`` of component-major Voigt eigenstrains.

        Parameters
        ----------
        eigen_voigt : ndarray, shape ``(3, n_el)``
            ``[e_xx, e_yy, 2 e_xy]`` per element.

        Returns
        -------
        ndarray, shape ``(2 n_nodes,)``
        """
        return self._strain_matrix_t @ self.moduli.hooke(eigen_voigt, self.areas).ravel()

    @staticmethod
    def _macro_voigt(E):
        E = np.asarray(E, dtype=float)
        if E.shape != (2, 2):
            raise ValueError(f"E must have shape (2, 2), got {E.shape}")
        return strain_to_voigt(E)

    def stress_from_voigt(self, macro_voigt, u, eigen_voigt):
        """Element stresses ``C : (E + grad u_e - eps_eig_e)`` from Voigt inputs.

        Parameters
        ----------
        macro_voigt : ndarray, shape ``(3,)`` or ``(3, n_el)``
            Macroscopic strain ``[E_xx, E_yy, 2 E_xy]``, uniform or per element (the loading
            field of rough platens).
        u : ndarray, shape ``(2 n_nodes,)``
        eigen_voigt : ndarray, shape ``(3, n_el)``

        Returns
        -------
        ndarray, shape ``(3, n_el)``
        """
        elastic = self.element_strain(u)
        elastic -= eigen_voigt
        elastic += macro_voigt[:, None] if macro_voigt.ndim == 1 else macro_voigt
        return self.moduli.hooke(elastic)

    def eigenstrain_load(self, eps_eig):
        """Load vector ``f = sum_e A_e B_e^T C eps_eig_e``.

        Parameters
        ----------
        eps_eig : array_like, shape ``(n_el, 2, 2)``
            Element eigenstrains (symmetric part used).

        Returns
        -------
        ndarray, shape ``(2 n_nodes,)``
        """
        return self.load_from_voigt(self._eigenstrain_voigt(eps_eig))

    def solve_load(self, load):
        """Periodic fluctuation for a given load vector (one back-substitution), e.g. a load that a
        driver keeps up to date incrementally as a few eigenstrains change.

        Parameters
        ----------
        load : array_like, shape ``(2 n_nodes,)``
            Periodic nodal load, such as :meth:`eigenstrain_load`; its x and y components should
            each sum to zero (the pinned node takes no reaction then).

        Returns
        -------
        u : ndarray, shape ``(2 n_nodes,)``
            Interleaved nodal fluctuation, zero at the pinned node 0 (or the fixed dofs).
        """
        load = np.asarray(load, dtype=float)
        if load.shape != (self.n_dofs,):
            raise ValueError(f"load must have shape ({self.n_dofs},), got {load.shape}")
        u = np.zeros(self.n_dofs)
        u[self.free_dofs] = self.factor.solve(load[self.free_dofs])
        return u

    def solve_fluctuation(self, eps_eig):
        """Periodic fluctuation in equilibrium with the eigenstrains (one back-substitution).

        Parameters
        ----------
        eps_eig : array_like, shape ``(n_el, 2, 2)``

        Returns
        -------
        u : ndarray, shape ``(2 n_nodes,)``
            Interleaved nodal fluctuation, zero at the pinned node 0 (or the fixed dofs).
        """
        return self.solve_load(self.load_from_voigt(self._eigenstrain_voigt(eps_eig)))

    def element_strain(self, u):
        """Voigt strain of the fluctuation in every element.

        Parameters
        ----------
        u : array_like, shape ``(2 n_nodes,)``

        Returns
        -------
        ndarray, shape ``(3, n_el)``
            Component-major ``[e_xx, e_yy, 2 e_xy]`` of ``grad u``.
        """
        return (self.strain_matrix @ self._fluctuation(u)).reshape(3, self.mesh.n_el)

    def element_stress(self, E, u, eps_eig):
        """Element stresses ``C : (E + grad u_e - eps_eig_e)``.

        Parameters
        ----------
        E : array_like, shape ``(2, 2)``
            Macroscopic strain (symmetric part used).
        u : array_like, shape ``(2 n_nodes,)``
            Periodic fluctuation.
        eps_eig : array_like, shape ``(n_el, 2, 2)``
            Element eigenstrains.

        Returns
        -------
        ndarray, shape ``(3, n_el)``
            Component-major Voigt stresses ``[s_xx, s_yy, s_xy]``; see
            :func:`mcepm.sim.elastic_moduli.pressure_and_shear` for ``(p, sigma, sigma_xy)``.
        """
        return self.stress_from_voigt(self._macro_voigt(E), u, self._eigenstrain_voigt(eps_eig))

    def equilibrium_state(self, E, eps_eig):
        """Fluctuation and element stresses in one call (:meth:`solve_fluctuation` followed by
        :meth:`element_stress`, converting the eigenstrains once): the quasi-static sub-step.

        Parameters
        ----------
        E : array_like, shape ``(2, 2)``
        eps_eig : array_like, shape ``(n_el, 2, 2)``

        Returns
        -------
        u : ndarray, shape ``(2 n_nodes,)``
        stress : ndarray, shape ``(3, n_el)``
        """
        macro_voigt = self._macro_voigt(E)
        eigen_voigt = self._eigenstrain_voigt(eps_eig)
        u = self.solve_load(self.load_from_voigt(eigen_voigt))
        return u, self.stress_from_voigt(macro_voigt, u, eigen_voigt)

    def equilibrium_residual(self, u, eps_eig):
        """Relative residual ``||K u - f|| / ||f||`` over the free dofs (all of them for the
        periodic cell; the fixed ones carry reactions) (inf if ``f = 0`` and ``K u != 0``, 0 if
        both vanish).

        Parameters
        ----------
        u : array_like, shape ``(2 n_nodes,)``
        eps_eig : array_like, shape ``(n_el, 2, 2)``

        Returns
        -------
        float
        """
        load = self.eigenstrain_load(eps_eig)
        rows = slice(None) if self.fixed_dofs is None else self.free_dofs
        residual = float(np.linalg.norm((self.stiffness @ self._fluctuation(u) - load)[rows]))
        scale = float(np.linalg.norm(load[rows]))
        if scale == 0.0:
            return 0.0 if residual == 0.0 else float("inf")
        return residual / scale
