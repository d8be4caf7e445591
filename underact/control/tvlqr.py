"""Time-varying LQR along a planned swing-up, ending in the balancing LQR."""

from __future__ import annotations

import numpy as np

from .._kernels.lqr import TrackingLQRLaw
from .._kernels.programs import TVLQRProgram
from ..exceptions import InputError
from ..model.system import System
from ..planning.plan import SwingUpPlan
from .base import Controller, angle_flags
from .lqr import LQR

__all__ = ["TVLQR"]


class TVLQR(Controller):
    """Track a :class:`~underact.planning.SwingUpPlan` by time-varying LQR,
    then balance at its goal.

    ``tau = tau_k - K_k (x - x_k)`` at the plan's sample ``k`` (the one
    whose torque is held at time t), ``K_k`` from the finite-horizon
    discrete Riccati recursion along the plan at its step (the dynamics of
    one RK4 step with the torque held, linearized exactly by Pinocchio's ABA
    derivatives), ``Q dt`` and ``R dt`` a step. The recursion starts from
    the balancing LQR's cost-to-go S (a discrete :class:`LQR` at the goal with
    the same weights and step), so at the plan's end the gain and the
    cost-to-go pass continuously to that LQR, which runs from then on.

    Parameters
    ----------
    system
        The controller's model of the robot.
    plan
        The plan (its step is the control step).
    Q, R
        State and input weights (2n, 2n) and (m, m) in continuous time
        (default: those of :class:`LQR`).
    torque_limit
        Saturation per active joint (N m), a scalar or one per active joint.

    Attributes
    ----------
    plan : SwingUpPlan
        The plan tracked.
    balance : LQR
        The discrete LQR at the plan's goal that takes over at its end.
    K : numpy.ndarray
        Gains (K - 1, m, 2n), one per step of the plan.
    S : numpy.ndarray
        Cost-to-go matrices (K, 2n, 2n) at the plan's samples; ``S[-1]`` is
        ``balance.S``.

    Raises
    ------
    InputError
        A plan for other joints than the system's.
    """

    def __init__(self, system: System, plan: SwingUpPlan, Q=None, R=None, torque_limit=None) -> None:
        super().__init__(system, torque_limit)
        if not isinstance(plan, SwingUpPlan):
            raise InputError(f"TVLQR tracks a SwingUpPlan, got {plan!r}")
        if plan.joint_names != system.joint_names or plan.active_joints != system.active_joints:
            raise InputError(f"the plan is for joints {list(plan.joint_names)} (active {list(plan.active_joints)}), "
                             f"{system.source} has {list(system.joint_names)} (active {list(system.active_joints)})")
        self.plan = plan
        self.balance = LQR(system, goal=plan.q[-1], Q=Q, R=R, torque_limit=torque_limit, dt=plan.step)
        Qd, Rd = self.balance.Q * plan.step, self.balance.R * plan.step
        steps, n, m = len(plan.t) - 1, system.n, system.n_active
        self.K = np.empty((steps, m, 2 * n))
        self.S = np.empty((steps + 1, 2 * n, 2 * n))
        S = self.S[-1] = self.balance.S
        for k in range(steps - 1, -1, -1):
            A, B = system.linearize_step(plan.q[k], plan.v[k], plan.tau[k], plan.step)
            BS = B.T @ S
            self.K[k] = np.linalg.solve(Rd + BS @ B, BS @ A)
            S = Qd + A.T @ S @ (A - B @ self.K[k])
            S = self.S[k] = 0.5 * (S + S.T)
        self._law = TrackingLQRLaw(plan.q, plan.v, plan.tau[:-1], self.K, self.S, angle_flags(system, np.arange(n)))
        self._steps = steps

    @property
    def mode(self) -> str:
        """``"swing-up"`` along the plan, ``"balance"`` once the LQR holds the goal."""
        return "balance" if self._balancing else "swing-up"

    def value(self, t: float, q: np.ndarray, v: np.ndarray) -> float:
        """The tracking cost-to-go ``(x - x_k)^T S_k (x - x_k)`` at the plan's
        sample k held at time ``t`` (angle errors wrapped): how far the state
        is from the plan, in the units the gains weigh it; after the plan's
        end, the balance LQR's cost-to-go.

        Parameters
        ----------
        t
            Time (s).
        q, v
            Joint positions and velocities (n,), checked float arrays (rad,
            rad/s, or m, m/s).

        Returns
        -------
        float
        """
        return self._law.cost(self.plan.index(t), q, v)

    def compute(self, t, q, v):
        k = self.plan.index(t)
        self._balancing = k >= self._steps
        if self._balancing:
            return self.balance.law(t, q, v)
        return self._law.torque(k, q, v)

    def _program(self, rows: int = 1) -> TVLQRProgram:
        plan = self.plan
        # state: ..., whether the balance LQR runs
        return TVLQRProgram(plan.step, plan.q, plan.v, plan.tau, np.ascontiguousarray(self.K),
                            angle_flags(self.system, np.arange(self.system.n)), self._limit(),
                            self._state_rows(rows, 1), self.balance.program())

    def absorb(self, program, row: int = 0) -> None:
        super().absorb(program, row)
        self._balancing = bool(program.state[row, 1 + self.system.n_active])

    def reset(self) -> None:
        super().reset()
        self._balancing = False

    _balancing = False

    def __repr__(self) -> str:
        return f"TVLQR({self.plan!r}{self._limit_repr()})"
