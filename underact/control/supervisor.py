"""Switch from a swing-up controller to a balance controller."""

from __future__ import annotations

import numpy as np

from .._checks import nonnegative_number, positive_number
from ..exceptions import InputError
from .base import Controller
from .lqr import LQR

__all__ = ["Supervisor"]


class Supervisor(Controller):
    """Run ``swing_up`` until the state enters the LQR basin, then ``balance``.

    The basin is ``x^T S x < threshold`` with S the balance controller's
    cost-to-go (angles wrapped). Hysteresis keeps it from chattering at the
    boundary: once balancing, it returns to swing-up only when the cost
    exceeds ``exit_threshold`` (default ``4 * threshold``).

    ``mode`` is ``"swing-up"`` or ``"balance"``; ``switch_times`` lists
    the times of every switch since the last ``reset()``.

    Parameters
    ----------
    swing_up
        The swing-up controller (any underact :class:`Controller`, e.g. a
        :class:`CollocatedPFL` on an arctan or energy-shaping reference),
        on the same System as ``balance``.
    balance
        The balance :class:`LQR`; its cost-to-go ``(x - x_eq)^T S (x - x_eq)``
        defines the basin.
    threshold
        Positive level of the cost-to-go below which balance takes over
        (:func:`~underact.swing_up` derives one from the joint errors it
        admits).
    exit_threshold
        Cost-to-go above which a balancing run returns to swing-up; at least
        ``threshold`` (default ``4 * threshold``).
    earliest
        Time (s) before which balance never takes over: a tracker of a
        planned swing-up hands over when the plan ends (default 0).

    Raises
    ------
    InputError
        ``swing_up`` is not a Controller, ``balance`` not an LQR, the two are
        on different Systems, a threshold is not positive, or
        ``exit_threshold < threshold``.
    """

    def __init__(self, swing_up: Controller, balance: LQR, threshold: float,
                 exit_threshold: float | None = None, earliest: float = 0.0) -> None:
        if not isinstance(swing_up, Controller):
            raise InputError(f"swing_up must be an underact Controller (e.g. CollocatedPFL), got {swing_up!r}")
        if not isinstance(balance, LQR):
            raise InputError(f"balance must be an LQR (its cost-to-go defines the basin), "
                             f"got {type(balance).__name__}")
        if swing_up.system is not balance.system:
            raise InputError("swing_up and balance controllers must share one System")
        super().__init__(swing_up.system)
        self.swing_up = swing_up
        self.balance = balance
        self.threshold = positive_number(threshold, "threshold")
        self.earliest = nonnegative_number(earliest, "earliest")
        self.exit_threshold = (4.0 * self.threshold if exit_threshold is None
                               else positive_number(exit_threshold, "exit_threshold"))
        if self.exit_threshold < self.threshold:
            raise InputError(f"exit_threshold {self.exit_threshold} is below threshold {self.threshold}")
        self.mode = "swing-up"
        self.switch_times: list[float] = []

    @property
    def torque_limit(self):
        """The swing-up's limit (informative: each wrapped controller applies its own)."""
        return self.swing_up.torque_limit

    @torque_limit.setter
    def torque_limit(self, value) -> None:  # limits live in the wrapped controllers
        pass

    @property
    def saturation_count(self) -> int:
        return self.swing_up.saturation_count + self.balance.saturation_count

    @saturation_count.setter
    def saturation_count(self, value) -> None:
        pass

    @property
    def peak_demand(self) -> np.ndarray:
        """The larger of the wrapped controllers' peak unclipped |tau| (zero
        for one without a limit, which tracks none)."""
        return np.maximum(self.swing_up.peak_demand, self.balance.peak_demand)

    @peak_demand.setter
    def peak_demand(self, value) -> None:  # kept by the wrapped controllers
        pass

    def next_balancing(self, cost, balancing):
        """Whether to balance next, from the cost-to-go and whether balancing now
        (Python scalars, or arrays with one entry per state): enter below
        ``threshold``, leave above ``exit_threshold``.

        Parameters
        ----------
        cost
            The balance LQR's cost-to-go at the current state (float), or
            one per state (N,).
        balancing
            Whether each state is balancing now: a Python bool for one state
            (the single-state hot path uses no numpy call), else a boolean
            array (N,).

        Returns
        -------
        bool or numpy.ndarray
            Whether to balance at the next step, one per state for arrays.
        """
        if isinstance(balancing, bool):  # one state: no numpy call on the hot path
            return cost <= self.exit_threshold if balancing else cost < self.threshold
        return np.where(balancing, cost <= self.exit_threshold, cost < self.threshold)

    def compute(self, t, q, v):
        balancing = self.mode == "balance"
        if t >= self.earliest and self.next_balancing(self.balance.value(q, v), balancing) != balancing:
            self.mode = "swing-up" if balancing else "balance"
            self.switch_times.append(float(t))
        active = self.balance if self.mode == "balance" else self.swing_up
        return active._control(t, q, v)  # (q, v) checked once, by this call

    # each wrapped controller saturates with its own limit: the call is the law
    _control = compute

    def batch_torques(self, t, Q, V, dynamics, balancing):
        """Both laws at every state, each state's mode from its own cost-to-go.

        Parameters
        ----------
        t
            Time (s).
        Q, V
            Stacked states (N, n), already checked.
        dynamics
            A :class:`~underact.model.batch.BatchDynamics` that supplies the terms.
        balancing
            Each state's mode (N,) (True: balancing), read and updated in
            place by :meth:`next_balancing`.

        Returns
        -------
        numpy.ndarray
            Torques (N, m), each row saturated by the controller that acts
            on it.

        Raises
        ------
        InputError
            The swing-up controller has no batched law.
        """
        if t >= self.earliest:
            balancing[:] = self.next_balancing(self.balance.value(Q, V), balancing)
        swing = self.swing_up.batch_torques(t, Q, V, dynamics, balancing)
        balance = self.balance.batch_torques(t, Q, V, dynamics, balancing)
        return np.where(balancing[:, None], balance, swing)

    def reset(self) -> None:
        super().reset()
        self.swing_up.reset()
        self.balance.reset()
        self.mode = "swing-up"
        self.switch_times = []

    def __repr__(self) -> str:
        return (f"Supervisor(swing_up={self.swing_up!r}, balance={self.balance!r}, "
                f"threshold={self.threshold:g}, exit_threshold={self.exit_threshold:g})")
