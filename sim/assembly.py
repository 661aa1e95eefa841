"""P1 finite-element operators on a periodic mesh (or a rectangle, whose image shifts are all zero):
strain-displacement matrix and stiffness.

Degrees of freedom
------------------
The periodic fluctuation ``u`` is a vector of shape ``(2 n_nodes,)``, interleaved by node:
``u[2 i]`` and ``u[2 i + 1]`` are the x and y displacement of periodic node ``i``.

Two independent stiffness assemblies are provided:

* :func:`stiffness_matrix` (production) uses scikit-fem. The periodic mesh is *unfolded* into an
  ordinary :class:`skfem.MeshTri` whose vertices are the distinct ``(node id, image shift)`` pairs
  of the triangle corners (so an element crossing the box edge keeps its true shape), the vector P1
  elasticity form is assembled there, and the unfolded dofs are folded onto the periodic ones with a
  0/1 sparse matrix ``P``: ``K = P^T K_unfolded P``. This avoids depending on the vertex reordering
  done internally by ``MeshTri1DG.periodic``.
* :func:`stiffness_matrix_numpy` is ``B^T diag(A_e C) B`` from the vectorised strain-displacement
  matrix of :func:`strain_displacement_matrix`, used to cross-check the first.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from skfem import Basis, ElementTriP1, ElementVector, MeshTri, asm
from skfem.models.elasticity import linear_elasticity

from mcepm.sim.elastic_moduli import ElasticModuli
from mcepm.sim.mesh import PeriodicMesh
from mcepm.sim.mesh_rectangle import RectangleMesh

#: The meshes these operators accept (a rectangle is a mesh without periodic images).
MESH_TYPES = (PeriodicMesh, RectangleMesh)


def _require(mesh, moduli=None):
    if not isinstance(mesh, MESH_TYPES):
        raise TypeError(f"mesh must be a PeriodicMesh or RectangleMesh, got {type(mesh).__name__}")
    if moduli is not None and not isinstance(moduli, ElasticModuli):
        raise TypeError(f"moduli must be an ElasticModuli, got {type(moduli).__name__}")


def shape_function_gradients(mesh):
    """Constant gradients of the three P1 shape functions of every element.

    Parameters
    ----------
    mesh : PeriodicMesh

    Returns
    -------
    ndarray, shape ``(n_el, 3, 2)``
        ``[e, k, :]`` is the gradient of the hat function of vertex ``k`` of element ``e``.
    """
    _require(mesh)
    corners = mesh.vertex_positions()
    opposite = np.roll(corners, -2, axis=1) - np.roll(corners, -1, axis=1)  # x_{k+2} - x_{k+1}
    twice_area = 2.0 * mesh.areas()
    return np.stack([-opposite[..., 1], opposite[..., 0]], axis=-1) / twice_area[:, None, None]


def strain_displacement_matrix(mesh):
    """Sparse ``B`` mapping the periodic dof vector to the Voigt strain of every element.

    Parameters
    ----------
    mesh : PeriodicMesh

    Returns
    -------
    scipy.sparse.csr_matrix, shape ``(3 n_el, 2 n_nodes)``
        Component-major rows: row ``c n_el + e`` gives component ``c`` of ``[e_xx, e_yy, 2 e_xy]``
        in element ``e``, so ``(B @ u).reshape(3, n_el)`` are the Voigt element strains of ``u``.
    """
    grad = shape_function_gradients(mesh)
    gx, gy = grad[..., 0], grad[..., 1]
    ux, uy = 2 * mesh.triangles, 2 * mesh.triangles + 1
    element = np.repeat(np.arange(mesh.n_el)[:, None], 3, axis=1)
    xx, yy, xy = element, element + mesh.n_el, element + 2 * mesh.n_el
    rows = np.concatenate([xx, yy, xy, xy], axis=1).ravel()
    cols = np.concatenate([ux, uy, ux, uy], axis=1).ravel()
    vals = np.concatenate([gx, gy, gy, gx], axis=1).ravel()
    shape = (3 * mesh.n_el, 2 * mesh.n_nodes)
    return sparse.csr_matrix((vals, (rows, cols)), shape=shape)


def stiffness_matrix_numpy(mesh, moduli):
    """Periodic stiffness ``B^T diag(A_e C) B`` from the numpy strain-displacement matrix.

    Parameters
    ----------
    mesh : PeriodicMesh
    moduli : ElasticModuli

    Returns
    -------
    scipy.sparse.csr_matrix, shape ``(2 n_nodes, 2 n_nodes)``
    """
    _require(mesh, moduli)
    b = strain_displacement_matrix(mesh)
    weighted = sparse.kron(moduli.voigt_matrix(), sparse.diags(mesh.areas()), format="csr")
    return (b.T @ weighted @ b).tocsr()


def stiffness_matrix(mesh, moduli):
    """Periodic stiffness assembled with scikit-fem on the unfolded mesh (see module docstring).

    Parameters
    ----------
    mesh : PeriodicMesh
    moduli : ElasticModuli

    Returns
    -------
    scipy.sparse.csr_matrix, shape ``(2 n_nodes, 2 n_nodes)``
        Symmetric positive semi-definite; its null space is the two rigid translations.
    """
    _require(mesh, moduli)
    corner_keys = np.concatenate([mesh.triangles[..., None], mesh.shifts], axis=2).reshape(-1, 3)
    keys, corner_vertex = np.unique(corner_keys, axis=0, return_inverse=True)
    node = keys[:, 0]
    positions = mesh.nodes[node] + keys[:, 1:] * mesh.box
    unfolded = MeshTri(
        np.ascontiguousarray(positions.T),
        np.ascontiguousarray(corner_vertex.reshape(mesh.n_el, 3).T),
    )
    basis = Basis(unfolded, ElementVector(ElementTriP1()))
    k_unfolded = asm(linear_elasticity(moduli.lam, moduli.mu), basis)
    periodic_dof = 2 * node[None, :] + np.arange(2)[:, None]  # matches basis.nodal_dofs (2, n)
    fold = sparse.csr_matrix(
        (np.ones(periodic_dof.size), (basis.nodal_dofs.ravel(), periodic_dof.ravel())),
        shape=(basis.N, 2 * mesh.n_nodes),
    )
    return (fold.T @ k_unfolded @ fold).tocsr()
