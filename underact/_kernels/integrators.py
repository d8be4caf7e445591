"""The pieces of a classical RK4 step that the Python simulation loop compiles."""

from __future__ import annotations

import numpy as np

from ._jit import kernel

__all__ = ["rk4_stage", "rk4_combine", "all_finite"]


@kernel
def rk4_stage(q, v, dq, dv, c, q_out, v_out):
    """An RK4 stage's state: ``q_out = q + c dq``, ``v_out = v + c dv``."""
    for i in range(q.size):
        q_out[i] = q[i] + c * dq[i]
        v_out[i] = v[i] + c * dv[i]


@kernel
def rk4_combine(q, v, v2, v3, v4, a1, a2, a3, a4, h, q_out, v_out):
    """The RK4 update from the four stages' derivatives (v_k, a_k); returns
    whether every entry of the result is finite."""
    w = h / 6.0
    finite = True
    for i in range(q.size):
        q_out[i] = q[i] + w * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        v_out[i] = v[i] + w * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
        finite &= np.isfinite(q_out[i]) and np.isfinite(v_out[i])
    return finite


@kernel
def all_finite(x):
    """Whether every entry of the 1-D array x is finite."""
    for value in x:
        if not np.isfinite(value):
            return False
    return True
