"""Factorise a sparse symmetric positive-definite matrix once; every later solve back-substitutes.

Backends
--------
``"cholespy"``
    Sparse Cholesky from the ``cholespy`` wheel (bundled CHOLMOD, simplicial LL^T with nested
    dissection ordering); about 1 ms per solve at 12.8k dofs. The full symmetric matrix is passed in
    CSR form with int32 indices; CHOLMOD reads its lower triangle.
``"scipy"``
    SuperLU from scipy, tuned for symmetric matrices (``permc_spec="MMD_AT_PLUS_A"``,
    ``diag_pivot_thresh=0``, ``SymmetricMode``); about 3x slower per solve, no extra dependency.
``"auto"``
    ``"cholespy"`` when it can be imported, else ``"scipy"``.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

BACKENDS = ("auto", "cholespy", "scipy")


def cholespy_available():
    """bool: whether the optional ``cholespy`` package can be imported."""
    try:
        import cholespy  # noqa: F401
    except ImportError:
        return False
    return True


def resolve_backend(backend):
    """Concrete backend name for ``backend`` in :data:`BACKENDS`.

    Raises
    ------
    ValueError
        If ``backend`` is not one of :data:`BACKENDS`.
    ImportError
        If ``"cholespy"`` is requested but not installed.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "cholespy" if cholespy_available() else "scipy"
    if backend == "cholespy" and not cholespy_available():
        raise ImportError("backend='cholespy' needs the cholespy package (pip install cholespy)")
    return backend


class _CholespyFactor:
    def __init__(self, matrix):
        from cholespy import CholeskySolverD, MatrixType

        self._solver = CholeskySolverD(
            matrix.shape[0],
            matrix.indptr.astype(np.int32),
            matrix.indices.astype(np.int32),
            np.ascontiguousarray(matrix.data, dtype=np.float64),
            MatrixType.CSR,
        )

    def solve(self, rhs):
        rhs = np.ascontiguousarray(rhs, dtype=np.float64)
        solution = np.empty_like(rhs)
        self._solver.solve(rhs, solution)
        return solution


class _SuperLUFactor:
    def __init__(self, matrix):
        self._lu = splu(
            matrix.tocsc(),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options=dict(SymmetricMode=True),
        )

    def solve(self, rhs):
        return self._lu.solve(np.asarray(rhs, dtype=np.float64))


_FACTORS = {"cholespy": _CholespyFactor, "scipy": _SuperLUFactor}


class FactorizedSPD:
    """A factorised sparse symmetric positive-definite matrix.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape ``(n, n)``
        Symmetric positive definite (not checked beyond shape; a singular matrix gives garbage or
        an error from the backend).
    backend : {"auto", "cholespy", "scipy"}
        See the module docstring.

    Attributes
    ----------
    backend : str
        The concrete backend used, ``"cholespy"`` or ``"scipy"``.
    n : int
        Matrix size.
    """

    def __init__(self, matrix, backend="auto"):
        if not sparse.issparse(matrix) or matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
            raise ValueError("matrix must be a square scipy.sparse matrix")
        self.backend = resolve_backend(backend)
        self.n = matrix.shape[0]
        csr = sparse.csr_matrix(matrix, dtype=np.float64, copy=True)
        csr.sum_duplicates()
        self._factor = _FACTORS[self.backend](csr)

    def solve(self, rhs):
        """Solve ``matrix @ x = rhs`` by back-substitution.

        Parameters
        ----------
        rhs : array_like, shape ``(n,)`` or ``(n, k)``

        Returns
        -------
        ndarray, same shape as ``rhs``
        """
        rhs = np.asarray(rhs)
        if rhs.ndim not in (1, 2) or rhs.shape[0] != self.n:
            raise ValueError(f"rhs must have shape ({self.n},) or ({self.n}, k), got {rhs.shape}")
        return self._factor.solve(rhs)
