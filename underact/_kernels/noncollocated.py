"""Non-collocated partial feedback linearization, eqs. (31)-(35), compiled."""

from __future__ import annotations

import numpy as np

from ._jit import inlined, kernel
from .linalg import cholesky_in_place, cholesky_solve_in_place, smallest_eigenvalue_in_place
from .outer_loop import outer_loop_command

__all__ = ["noncollocated_torque", "noncollocated_law", "NonCollocatedLaw"]


@inlined
def _gram(M, passive, active, gram):
    """gram <- M12 M12^T (l, l)."""
    for i in range(passive.size):
        for j in range(i + 1):
            s = 0.0
            for k in range(active.size):
                s += M[passive[i], active[k]] * M[passive[j], active[k]]
            gram[i, j] = s
            gram[j, i] = s


@inlined
def noncollocated_torque(M, bias, v1, passive, active, tol2, posture_accel, use_posture,
                         gram, y, v2, tau):
    """Non-collocated PFL torque, eqs. (31)-(35), for the passive accelerations ``v1``.

    ``v2 = -M12^+ (M11 v1 + h1 + phi1)`` with ``M12^+ = M12^T G^-1`` and
    ``G = M12 M12^T`` (eq. 31), plus, when ``use_posture``, the null-space
    term ``(I - M12^+ M12) w`` with ``w = posture_accel``; then
    ``tau = M21 v1 + M22 v2 + h2 + phi2``. When the smallest eigenvalue of G
    is below ``tol2`` the pseudo-inverse is damped, ``G + tol2 I``. Returns
    that smallest eigenvalue. ``gram`` (l, l) and ``y`` (l,) are work
    buffers; ``v2`` (m,) holds the active accelerations afterwards.
    """
    l, m = passive.size, active.size
    _gram(M, passive, active, gram)
    smallest = gram[0, 0]
    if l > 1:
        smallest = smallest_eigenvalue_in_place(gram)
        _gram(M, passive, active, gram)
    if smallest < tol2:
        for i in range(l):
            gram[i, i] += tol2
    cholesky_in_place(gram)
    for i in range(l):
        s = bias[passive[i]]
        for j in range(l):
            s += M[passive[i], passive[j]] * v1[j]
        y[i] = s
    cholesky_solve_in_place(gram, y)
    for k in range(m):
        s = 0.0
        for i in range(l):
            s -= M[passive[i], active[k]] * y[i]
        v2[k] = s
    if use_posture:
        for i in range(l):  # y <- G^-1 M12 w
            s = 0.0
            for k in range(m):
                s += M[passive[i], active[k]] * posture_accel[k]
            y[i] = s
        cholesky_solve_in_place(gram, y)
        for k in range(m):
            s = posture_accel[k]
            for i in range(l):
                s -= M[passive[i], active[k]] * y[i]
            v2[k] += s
    for i in range(m):
        s = bias[active[i]]
        for j in range(l):
            s += M[active[i], passive[j]] * v1[j]
        for j in range(m):
            s += M[active[i], active[j]] * v2[j]
        tau[i] = s
    return smallest


@inlined
def noncollocated_law(q, v, M, bias, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, tol2, posture,
         posture_kp, posture_kd, posture_wrap, use_posture, gram, y, w, v1, v2, tau):
    """The outer loop on the passive joints into ``v1``, the posture
    acceleration ``w = posture_kp (posture - q2) - posture_kd q2dot`` (when
    ``use_posture``), then :func:`noncollocated_torque`; returns its smallest
    eigenvalue of M12 M12^T."""
    outer_loop_command(q, v, ref_q, ref_v, ref_a, kp, kd, passive, wrap, tracking, v1)
    if use_posture:  # the realizable law reads no reference derivatives: pass the posture for them
        outer_loop_command(q, v, posture, posture, posture, posture_kp, posture_kd, active, posture_wrap,
                           False, w)
    return noncollocated_torque(M, bias, v1, passive, active, tol2, w, use_posture, gram, y, v2, tau)


@kernel
def _law_one(q, v, M, bias, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, tol2, posture,
             posture_wrap, use_posture, work, tau):
    """:func:`noncollocated_law` with its buffers in one array (v1 in its first l entries)
    and the posture, its kp and kd as the rows of ``posture`` (3, m): the
    entry from Python, where numba checks every argument."""
    l, m = passive.size, active.size
    return noncollocated_law(q, v, M, bias, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, tol2,
                posture[0], posture[1], posture[2], posture_wrap, use_posture,
                work[2 * l + 2 * m:].reshape((l, l)), work[l + 2 * m:2 * l + 2 * m], work[l + m:l + 2 * m],
                work[:l], work[l:l + m], tau)


@kernel
def _law_rows(Q, V, M, B, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, tol2, posture,
              posture_wrap, use_posture, V1, smallest, tau):
    """:func:`noncollocated_law` for each row of stacked states; ``smallest`` receives each
    state's smallest eigenvalue of M12 M12^T."""
    l, m = passive.size, active.size
    gram, y, w, v2 = np.empty((l, l)), np.empty(l), np.empty(m), np.empty(m)
    for k in range(Q.shape[0]):
        smallest[k] = noncollocated_law(Q[k], V[k], M[k], B[k], ref_q[k], ref_v[k], ref_a[k], kp, kd, wrap, tracking,
                           passive, active, tol2, posture[0], posture[1], posture[2], posture_wrap,
                           use_posture, gram, y, w, V1[k], v2, tau[k])


class NonCollocatedLaw:
    """The compiled non-collocated law of one controller: its constants and work buffers.

    Parameters
    ----------
    passive, active
        Joint indices (int arrays) of q1 and q2.
    kp, kd
        Outer-loop gains per passive joint (float arrays).
    wrap
        Which passive joints are angles (bool array).
    tracking
        Tracking outer loop (38) rather than the realizable one (56).
    damping_floor
        ``tol^2``: below this smallest eigenvalue of M12 M12^T the
        pseudo-inverse is damped.
    posture, posture_kp, posture_kd
        The null-space posture of the active joints and its gains (m,), or
        ``posture`` None for no posture term.
    posture_wrap
        Which active joints are angles.
    """

    def __init__(self, passive: np.ndarray, active: np.ndarray, kp: np.ndarray, kd: np.ndarray,
                 wrap: np.ndarray, tracking: bool, damping_floor: float, posture: np.ndarray | None,
                 posture_kp: np.ndarray, posture_kd: np.ndarray, posture_wrap: np.ndarray) -> None:
        l, m = passive.size, active.size
        settings = np.vstack([np.zeros(m) if posture is None else posture, posture_kp, posture_kd])
        self._constants = (kp, kd, wrap, tracking, passive, active, float(damping_floor), settings,
                           posture_wrap, posture is not None)
        self._work = np.zeros(l + 2 * m + l + l * l)
        self._l, self._m = l, m
        self._last_rows: np.ndarray | None = None

    def torque(self, q, v, M, bias, ref_q, ref_v, ref_a) -> tuple[np.ndarray, float]:
        """Torques (m,) at one checked state, and the smallest eigenvalue of M12 M12^T."""
        tau = np.empty(self._m)
        smallest = _law_one(q, v, M, bias, ref_q, ref_v, ref_a, *self._constants, self._work, tau)
        self._last_rows = None
        return tau, smallest

    def torques(self, Q, V, M, B, ref_q, ref_v, ref_a) -> tuple[np.ndarray, np.ndarray]:
        """Torques (N, m) at checked stacked states, and each state's smallest eigenvalue."""
        N = len(Q)
        tau, V1, smallest = np.empty((N, self._m)), np.empty((N, self._l)), np.empty(N)
        _law_rows(Q, V, M, B, ref_q, ref_v, ref_a, *self._constants, V1, smallest, tau)
        self._last_rows = V1
        return tau, smallest

    def last_commanded(self) -> np.ndarray:
        """A copy of the last call's commanded passive accelerations v1 ((N, l) after a batched call)."""
        return (self._work[:self._l] if self._last_rows is None else self._last_rows).copy()
