"""One classical RK4 step of the closed loop's dynamics, with the torque held."""

from __future__ import annotations

import numpy as np

from .._kernels.integrators import rk4_combine, rk4_stage

__all__ = ["rk4_step"]


def rk4_step(system, q, v, tau, h, stages):
    """One classical Runge-Kutta step of (q, v)' = (v, qdd(q, v, tau)):
    the next (q, v) as new arrays, and whether they are finite. ``stages``
    holds six work buffers (n,).

    Parameters
    ----------
    system
        The plant; its ``accelerations`` give qdd (damping included).
    q, v
        The state (n,), float arrays (rad, rad/s).
    tau
        Active torques (m,), held over the step (N m).
    h
        Step length (s).
    stages
        Six float work buffers (n,) for the intermediate states.

    Returns
    -------
    q_next, v_next : numpy.ndarray
        The state after ``h``, new arrays (n,).
    finite : bool
        Whether every entry of them is finite.
    """
    acc = system.accelerations
    to_pin = system.to_pinocchio
    q2, v2, q3, v3, q4, v4 = stages
    a1 = acc(to_pin(q), v, tau)
    rk4_stage(q, v, v, a1, 0.5 * h, q2, v2)
    a2 = acc(to_pin(q2), v2, tau)
    rk4_stage(q, v, v2, a2, 0.5 * h, q3, v3)
    a3 = acc(to_pin(q3), v3, tau)
    rk4_stage(q, v, v3, a3, h, q4, v4)
    a4 = acc(to_pin(q4), v4, tau)
    q_next, v_next = np.empty_like(q), np.empty_like(v)
    finite = rk4_combine(q, v, v2, v3, v4, a1, a2, a3, a4, h, q_next, v_next)
    return q_next, v_next, finite
