"""The dynamics a digital controller sees: one RK4 step of length dt with
the torque held over it, and its exact linearization."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["rk4_step_jacobians"]


def rk4_step_jacobians(model: pin.Model, data: pin.Data, to_pinocchio, damping: np.ndarray, q: np.ndarray,
                       v: np.ndarray, tau: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The state after one classical RK4 step of ``dt`` with the generalized
    force ``tau`` (n,) held, and the step's exact Jacobians.

    ``xdot = (v, aba(q, v, tau - damping v))``; the Jacobians follow the chain
    rule through the four stages, each linearized by Pinocchio's ABA
    derivatives, so they are exact up to rounding.

    Parameters
    ----------
    model, data
        The Pinocchio model and a workspace of it.
    to_pinocchio
        The map from minimal coordinates to Pinocchio's configuration.
    damping
        Viscous damping per joint (n,).
    q, v
        The state (n,).
    tau
        Generalized forces (n,), every joint's.
    dt
        The step (s).

    Returns
    -------
    x_next : numpy.ndarray
        The state (2n,) after the step.
    A : numpy.ndarray
        d x_next / d x (2n, 2n).
    B : numpy.ndarray
        d x_next / d tau (2n, n).
    """
    n = model.nv
    x = np.r_[q, v]
    identity = np.eye(2 * n)
    slopes, slope_x, slope_u = [], [], []
    for c in (0.0, 0.5, 0.5, 1.0):
        if slopes:
            y, dy_x, dy_u = x + c * dt * slopes[-1], identity + c * dt * slope_x[-1], c * dt * slope_u[-1]
        else:
            y, dy_x, dy_u = x, identity, np.zeros((2 * n, n))
        f, f_x, f_u = _linearized(model, data, to_pinocchio, damping, y, tau)
        slopes.append(f)
        slope_x.append(f_x @ dy_x)
        slope_u.append(f_x @ dy_u + f_u)
    weights = (1.0, 2.0, 2.0, 1.0)
    x_next = x + dt / 6 * sum(w * k for w, k in zip(weights, slopes))
    A = identity + dt / 6 * sum(w * k for w, k in zip(weights, slope_x))
    B = dt / 6 * sum(w * k for w, k in zip(weights, slope_u))
    return x_next, A, B


def _linearized(model, data, to_pinocchio, damping, x, tau):
    """xdot, d xdot / dx and d xdot / dtau at ``x`` (ABA derivatives, damping included)."""
    n = model.nv
    q, v = x[:n], x[n:]
    ddq_dq, ddq_dv, minv = pin.computeABADerivatives(model, data, to_pinocchio(np.ascontiguousarray(q)), v,
                                                     tau - damping * v)
    minv = np.array(minv)
    f_x = np.zeros((2 * n, 2 * n))
    f_x[:n, n:] = np.eye(n)
    f_x[n:, :n] = ddq_dq
    f_x[n:, n:] = ddq_dv - minv * damping
    f_u = np.zeros((2 * n, n))
    f_u[n:] = minv
    return np.r_[v, data.ddq], f_x, f_u
