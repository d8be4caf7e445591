"""Collocated partial feedback linearization, eq. (11), compiled."""

from __future__ import annotations

import numpy as np

from ._jit import inlined, kernel
from .linalg import solve_passive_block
from .outer_loop import outer_loop_command

__all__ = ["collocated_torque", "collocated_law", "CollocatedLaw"]


@inlined
def collocated_torque(M, bias, v2, passive, active, r, A, q1dd, tau):
    """Collocated PFL torque, eq. (11), for the active accelerations ``v2``.

    ``tau = M22bar v2 + h2bar + phi2bar`` computed as ``r2 + M21 q1dd`` with
    ``r = M [0; v2] + bias`` and ``q1dd = -M11^-1 r1`` (eq. 7): one l x l
    Cholesky solve. ``r`` (n,), ``A`` (l, l) and ``q1dd`` (l,) are work
    buffers; ``q1dd`` holds the passive accelerations afterwards.
    """
    l, m = passive.size, active.size
    for i in range(bias.size):
        s = bias[i]
        for j in range(m):
            s += M[i, active[j]] * v2[j]
        r[i] = s
    for i in range(l):
        q1dd[i] = -r[passive[i]]
    solve_passive_block(M, passive, A, q1dd)
    for i in range(m):
        s = r[active[i]]
        for j in range(l):
            s += M[active[i], passive[j]] * q1dd[j]
        tau[i] = s


@inlined
def collocated_law(q, v, M, bias, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, r, A, q1dd, v2, tau):
    """The outer loop on the active joints into ``v2``, then :func:`collocated_torque`."""
    outer_loop_command(q, v, ref_q, ref_v, ref_a, kp, kd, active, wrap, tracking, v2)
    collocated_torque(M, bias, v2, passive, active, r, A, q1dd, tau)


@kernel
def _law_one(q, v, M, bias, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, work, tau):
    """:func:`collocated_law` with its buffers in one array (v2 in its first m entries):
    the entry from Python, where numba checks every argument (about 60 ns each)."""
    n, l, m = bias.size, passive.size, active.size
    collocated_law(q, v, M, bias, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
         work[m:m + n], work[m + n + l:].reshape((l, l)), work[m + n:m + n + l], work[:m], tau)


@kernel
def _law_rows(Q, V, M, B, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, V2, tau):
    """:func:`collocated_law` for each row of stacked states."""
    l = passive.size
    r, A, q1dd = np.empty(Q.shape[1]), np.empty((l, l)), np.empty(l)
    for k in range(Q.shape[0]):
        collocated_law(Q[k], V[k], M[k], B[k], ref_q[k], ref_v[k], ref_a[k], kp, kd, wrap, tracking, passive, active,
             r, A, q1dd, V2[k], tau[k])


class CollocatedLaw:
    """The compiled collocated law of one controller: its constants and work buffers.

    Parameters
    ----------
    n
        Degrees of freedom.
    passive, active
        Joint indices (int arrays) of q1 and q2.
    kp, kd
        Outer-loop gains per active joint (float arrays).
    wrap
        Which active joints are angles (bool array).
    tracking
        Tracking outer loop (15) rather than the realizable one (55).
    """

    def __init__(self, n: int, passive: np.ndarray, active: np.ndarray, kp: np.ndarray, kd: np.ndarray,
                 wrap: np.ndarray, tracking: bool) -> None:
        l, m = passive.size, active.size
        self._constants = (kp, kd, wrap, tracking, passive, active)
        self._work = np.zeros(m + n + l + l * l)
        self._m = m
        self._last_rows: np.ndarray | None = None

    def torque(self, q, v, M, bias, ref_q, ref_v, ref_a) -> np.ndarray:
        """Torques (m,) at one checked state, ``bias = h + phi``."""
        tau = np.empty(self._m)
        _law_one(q, v, M, bias, ref_q, ref_v, ref_a, *self._constants, self._work, tau)
        self._last_rows = None
        return tau

    def torques(self, Q, V, M, B, ref_q, ref_v, ref_a) -> np.ndarray:
        """Torques (N, m) at checked stacked states; references given per row."""
        tau, V2 = np.empty((len(Q), self._m)), np.empty((len(Q), self._m))
        _law_rows(Q, V, M, B, ref_q, ref_v, ref_a, *self._constants, V2, tau)
        self._last_rows = V2
        return tau

    def last_commanded(self) -> np.ndarray:
        """A copy of the last call's commanded active accelerations v2 ((N, m) after a batched call)."""
        return (self._work[:self._m] if self._last_rows is None else self._last_rows).copy()
