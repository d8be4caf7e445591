"""Small dense linear algebra inside the control laws: Cholesky factor and
solve, and the smallest eigenvalue of a symmetric matrix; none allocates
(the compiled closed loop runs without numba's memory manager)."""

from __future__ import annotations

import numpy as np

from ._jit import inlined

__all__ = ["cholesky_in_place", "cholesky_solve_in_place", "solve_passive_block", "smallest_eigenvalue_in_place"]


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


@inlined
def smallest_eigenvalue_in_place(A):
    """The smallest eigenvalue of the small symmetric matrix A, by cyclic
    Jacobi rotations that overwrite A (to machine precision: sweeps until the
    off-diagonal part is below 1e-15 of the diagonal, at most 50)."""
    k = A.shape[0]
    for _ in range(50):
        off, diagonal = 0.0, 0.0
        for i in range(k):
            diagonal += A[i, i] * A[i, i]
            for j in range(i + 1, k):
                off += A[i, j] * A[i, j]
        if off <= 1e-30 * diagonal:
            break
        for p in range(k - 1):
            for r in range(p + 1, k):
                if A[p, r] == 0.0:
                    continue
                theta = (A[r, r] - A[p, p]) / (2.0 * A[p, r])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for i in range(k):  # A <- A J: columns p and r
                    a_ip, a_ir = A[i, p], A[i, r]
                    A[i, p], A[i, r] = c * a_ip - s * a_ir, s * a_ip + c * a_ir
                for i in range(k):  # A <- J^T A: rows p and r
                    a_pi, a_ri = A[p, i], A[r, i]
                    A[p, i], A[r, i] = c * a_pi - s * a_ri, s * a_pi + c * a_ri
    smallest = A[0, 0]
    for i in range(1, k):
        smallest = min(smallest, A[i, i])
    return smallest
