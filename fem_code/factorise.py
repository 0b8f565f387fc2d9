"""Sparse direct solves of the structure's symmetric positive definite matrices.

The Newmark effective stiffness K + gamma/(beta dt) C + M/(beta dt^2) and the mass
matrix are SPD on the free DOFs, so a sparse Cholesky factor (CHOLMOD, through
``cholespy``) serves where SuperLU's LU would take both triangles.  Measured on the
roof-impact tank (quadratic hexahedra, 22 110 free DOF, 3.4e6 non-zeros): SuperLU
with MMD_AT_PLUS_A 101 s to factorise and 0.24 s a solve, with COLAMD 12.8 s and
0.10 s, CHOLMOD 6.7 s and 0.025 s.  CHOLMOD leaves relative residuals of ~1e-9 on
these thin-walled meshes (condition numbers ~1e7); ``refine`` adds one step of
iterative refinement (twice the cost) for the few solves that want round-off.
"""
from __future__ import annotations

import numpy as np
from cholespy import CholeskySolverD, MatrixType


class Cholesky:
    """x = A^-1 b for a sparse SPD matrix A (scipy sparse), factorised once."""

    def __init__(self, A, refine: bool = False):
        self.refine = refine
        coo = A.tocoo()
        self.A = A.tocsr()
        self.n = A.shape[0]
        self._factor = CholeskySolverD(self.n, coo.row.astype(np.int32), coo.col.astype(np.int32),
                                       coo.data.astype(np.float64), MatrixType.COO)

    def _solve(self, b: np.ndarray) -> np.ndarray:
        x = np.zeros(self.n)
        self._factor.solve(np.ascontiguousarray(b, dtype=np.float64), x)
        return x

    def solve(self, b: np.ndarray) -> np.ndarray:
        x = self._solve(b)
        return x + self._solve(b - self.A @ x) if self.refine else x
