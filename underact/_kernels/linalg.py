"""Small dense linear algebra inside the control laws: Cholesky factor and solve."""

from __future__ import annotations

import numpy as np

from ._jit import inlined

__all__ = ["cholesky_in_place", "cholesky_solve_in_place", "solve_passive_block"]


@inlined
def cholesky_in_place(A):
    """Lower Cholesky factor of the SPD matrix A, overwriting its lower triangle."""
    k = A.shape[0]
    for j in range(k):
        s = A[j, j]
        for p in range(j):
            s -= A[j, p] * A[j, p]
        A[j, j] = np.sqrt(s)
        for i in range(j + 1, k):
            s = A[i, j]
            for p in range(j):
                s -= A[i, p] * A[j, p]
            A[i, j] = s / A[j, j]


@inlined
def cholesky_solve_in_place(L, x):
    """x <- A^-1 x with L the factor from :func:`cholesky_in_place`."""
    k = L.shape[0]
    for i in range(k):
        s = x[i]
        for p in range(i):
            s -= L[i, p] * x[p]
        x[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):
        s = x[i]
        for p in range(i + 1, k):
            s -= L[p, i] * x[p]
        x[i] = s / L[i, i]


@inlined
def solve_passive_block(M, passive, A, x):
    """x <- M11^-1 x, with ``A`` (l, l) a work buffer for the factor of M11."""
    for i in range(passive.size):
        for j in range(i + 1):
            A[i, j] = M[passive[i], passive[j]]
    cholesky_in_place(A)
    cholesky_solve_in_place(A, x)
