"""LQR balance, compiled: ``tau = tau_eq - K (x - x_eq)`` and its cost-to-go."""

from __future__ import annotations

import numpy as np

from ._jit import inlined, kernel
from .angles import wrap_angle

__all__ = ["LQRLaw", "TrackingLQRLaw"]


@inlined
def _state_error(q, v, goal, wrap, dx):
    """dx <- (q - q_eq, v) with the angle errors wrapped."""
    n = q.size
    for j in range(n):
        error = q[j] - goal[j]
        dx[j] = wrap_angle(error) if wrap[j] else error
        dx[n + j] = v[j]


@inlined
def lqr_torque(q, v, goal, tau_eq, K, wrap, dx, tau):
    """``tau = tau_eq - K (x - x_eq)`` with the angle errors wrapped; K is
    (m, 2n), ``dx`` (2n,) a work buffer."""
    _state_error(q, v, goal, wrap, dx)
    for i in range(tau.size):
        s = tau_eq[i]
        for j in range(dx.size):
            s -= K[i, j] * dx[j]
        tau[i] = s


@kernel
def _torque_rows(Q, V, goal, tau_eq, K, wrap, tau):
    """:func:`lqr_torque` for each row of stacked states."""
    dx = np.empty(2 * Q.shape[1])
    for k in range(Q.shape[0]):
        lqr_torque(Q[k], V[k], goal, tau_eq, K, wrap, dx, tau[k])


@inlined
def _quadratic(S, dx):
    """``dx^T S dx``."""
    cost = 0.0
    for i in range(dx.size):
        s = 0.0
        for j in range(dx.size):
            s += S[i, j] * dx[j]
        cost += dx[i] * s
    return cost


@inlined
def lqr_cost(q, v, goal, S, wrap, dx):
    """The cost-to-go ``(x - x_eq)^T S (x - x_eq)``; ``dx`` (2n,) is a work buffer."""
    _state_error(q, v, goal, wrap, dx)
    return _quadratic(S, dx)


@kernel
def _cost_rows(Q, V, goal, S, wrap, cost):
    """:func:`lqr_cost` for each row of stacked states."""
    dx = np.empty(2 * Q.shape[1])
    for k in range(Q.shape[0]):
        cost[k] = lqr_cost(Q[k], V[k], goal, S, wrap, dx)



@kernel
def _torque_one(q, v, goal, tau_eq, K, wrap, dx, tau):
    """:func:`lqr_torque` as an entry from Python."""
    lqr_torque(q, v, goal, tau_eq, K, wrap, dx, tau)


@kernel
def _cost_one(q, v, goal, S, wrap, dx):
    """:func:`lqr_cost` as an entry from Python."""
    return lqr_cost(q, v, goal, S, wrap, dx)


class LQRLaw:
    """The compiled LQR law of one controller.

    Parameters
    ----------
    goal
        The equilibrium configuration q_eq (n,).
    tau_eq
        The torque that holds it (m,).
    K
        Gains (m, 2n).
    S
        The cost-to-go matrix (2n, 2n).
    wrap
        Which joints are angles (their errors are wrapped).
    """

    def __init__(self, goal: np.ndarray, tau_eq: np.ndarray, K: np.ndarray, S: np.ndarray,
                 wrap: np.ndarray) -> None:
        self._torque = (goal, tau_eq, np.ascontiguousarray(K), wrap)
        self._cost = (goal, np.ascontiguousarray(S), wrap)
        self._dx = np.empty(2 * goal.size)
        self._m = tau_eq.size

    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques (m,) at one checked state, or (N, m) at stacked ones."""
        if q.ndim == 1:
            tau = np.empty(self._m)
            _torque_one(q, v, *self._torque, self._dx, tau)
        else:
            tau = np.empty((len(q), self._m))
            _torque_rows(q, v, *self._torque, tau)
        return tau

    def cost(self, q: np.ndarray, v: np.ndarray) -> float | np.ndarray:
        """The cost-to-go at one checked state (a float) or at stacked ones (N,)."""
        if q.ndim == 1:
            return _cost_one(q, v, *self._cost, self._dx)
        cost = np.empty(len(q))
        _cost_rows(q, v, *self._cost, cost)
        return cost


@inlined
def _tracking_error(q, v, q_ref, v_ref, wrap, dx):
    """dx <- (q - q_ref, v - v_ref) with the angle errors wrapped."""
    n = q.size
    for j in range(n):
        error = q[j] - q_ref[j]
        dx[j] = wrap_angle(error) if wrap[j] else error
        dx[n + j] = v[j] - v_ref[j]


@inlined
def tracking_torque(q, v, q_ref, v_ref, tau_ref, K, wrap, dx, tau):
    """``tau = tau_ref - K (x - x_ref)`` about a moving reference: angle
    errors wrapped, velocity errors ``v - v_ref``."""
    _tracking_error(q, v, q_ref, v_ref, wrap, dx)
    for i in range(tau.size):
        s = tau_ref[i]
        for j in range(dx.size):
            s -= K[i, j] * dx[j]
        tau[i] = s


@kernel
def _tracking_cost_one(q, v, q_ref, v_ref, S, wrap, dx):
    """``(x - x_ref)^T S (x - x_ref)`` about a moving reference, as an entry from Python."""
    _tracking_error(q, v, q_ref, v_ref, wrap, dx)
    return _quadratic(S, dx)


class TrackingLQRLaw:
    """A time-varying LQR along a sampled trajectory, compiled.

    Parameters
    ----------
    q_ref, v_ref
        The trajectory's states at its samples, the last included (K + 1, n).
    tau_ref
        Its torques (K, m).
    gains
        One gain (m, 2n) per sample but the last (K, m, 2n).
    S
        The cost-to-go matrix at every sample (K + 1, 2n, 2n).
    wrap
        Which joints are angles.
    """

    def __init__(self, q_ref: np.ndarray, v_ref: np.ndarray, tau_ref: np.ndarray, gains: np.ndarray,
                 S: np.ndarray, wrap: np.ndarray) -> None:
        self._q, self._v, self._tau = (np.ascontiguousarray(x) for x in (q_ref, v_ref, tau_ref))
        self._K, self._S = np.ascontiguousarray(gains), np.ascontiguousarray(S)
        self._wrap = wrap
        self._dx = np.empty(2 * q_ref.shape[1])

    def torque(self, k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques (m,) at sample ``k`` for one checked state."""
        tau = np.empty(self._tau.shape[1])
        tracking_torque(q, v, self._q[k], self._v[k], self._tau[k], self._K[k], self._wrap, self._dx, tau)
        return tau

    def cost(self, k: int, q: np.ndarray, v: np.ndarray) -> float:
        """The cost-to-go about sample ``k`` (0 to K) for one checked state."""
        return _tracking_cost_one(q, v, self._q[k], self._v[k], self._S[k], self._wrap, self._dx)
