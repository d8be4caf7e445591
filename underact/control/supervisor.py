"""Switch from a swing-up controller to a balance controller."""

from __future__ import annotations

import warnings

import numpy as np

from .._checks import nonnegative_number, positive_number
from .._kernels.programs import SWITCH_TIMES, SupervisorProgram
from ..exceptions import InputError, UnderactWarning
from ..model.scales import natural_frequency
from .base import Controller, SwitchingController
from .lqr import LQR

__all__ = ["Supervisor", "HANDOVERS", "HANDOVER_DECAY"]

#: How balance takes over: at once, or carrying the last torque over (see :class:`Supervisor`).
HANDOVERS = ("switch", "carry")
#: The carried torque of the hand-over decays with this time constant, in 1/w0
#: (93 ms on the RealAIGym robots): short beside a swing, long beside a step.
HANDOVER_DECAY = 0.5


class Supervisor(SwitchingController):
    """Run ``swing_up`` until the state enters the LQR basin, then ``balance``.

    The basin is ``x^T S x < threshold`` with S the balance controller's
    cost-to-go (angles wrapped). Hysteresis keeps it from chattering at the
    boundary: once balancing, it returns to swing-up only when the cost
    exceeds ``exit_threshold`` (default ``4 * threshold``).

    ``mode`` is ``"swing-up"`` or ``"balance"``; ``switch_times`` lists
    the times of every switch since the last ``reset()``.

    Hand-over (``handover``): ``"switch"`` applies the new law at once (the
    torque jumps by the difference of the two laws' demands). ``"carry"``
    carries the last applied torque over: at a switch at ``t_s`` the
    difference ``delta = tau(t_s^-) - law(t_s)`` is added to the new law and
    decays as ``delta exp(-(t - t_s) / decay)``, so the applied torque is
    continuous and changes per control step by at most ``|delta| dt /
    decay`` beyond the new law's own change (the sum saturated to the new
    law's limit). Both directions are carried. The new law saturates its
    own demand before the offset is added, and counts that as saturation:
    a run's ``saturated`` flag can be set just after a switch while the
    applied torque is well inside the limit.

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
    handover
        ``"switch"`` or ``"carry"`` (see above).
    decay
        Time constant (s) of the carried torque (default
        :data:`HANDOVER_DECAY` ``/ w0`` = ``0.5 / w0``,
        :func:`~underact.model.scales.natural_frequency`).

    Raises
    ------
    InputError
        ``swing_up`` is not a Controller, ``balance`` not an LQR, the two are
        on different Systems, a threshold is not positive, or
        ``exit_threshold < threshold``.
    """

    def __init__(self, swing_up: Controller, balance: LQR, threshold: float,
                 exit_threshold: float | None = None, earliest: float = 0.0, handover: str = "switch",
                 decay: float | None = None) -> None:
        super().__init__(swing_up=(swing_up, Controller, "an underact Controller (e.g. CollocatedPFL)"),
                         balance=(balance, LQR, "an LQR (its cost-to-go defines the basin)"))
        self.swing_up = swing_up
        self.balance = balance
        self.threshold = positive_number(threshold, "threshold")
        self.earliest = nonnegative_number(earliest, "earliest")
        self.exit_threshold = (4.0 * self.threshold if exit_threshold is None
                               else positive_number(exit_threshold, "exit_threshold"))
        if self.exit_threshold < self.threshold:
            raise InputError(f"exit_threshold {self.exit_threshold} is below threshold {self.threshold}")
        if handover not in HANDOVERS:
            raise InputError(f"handover must be one of {HANDOVERS}, got {handover!r}")
        self.handover = handover
        self.decay = positive_number(HANDOVER_DECAY / natural_frequency(swing_up.system) if decay is None else decay,
                                     "decay")
        m = swing_up.system.n_active
        self._last = np.zeros(m)  # the torque applied at the last call
        self._offset = np.zeros(m)  # delta of the last switch
        self._switched_at = 0.0
        self._batch_carry: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.mode = "swing-up"
        self.switch_times: list[float] = []

    @property
    def parts(self) -> tuple[Controller, Controller]:
        """The swing-up and balance controllers."""
        return self.swing_up, self.balance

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
        switched = t >= self.earliest and self.next_balancing(self.balance.value(q, v), balancing) != balancing
        if switched:
            self.mode = "swing-up" if balancing else "balance"
            self.switch_times.append(float(t))
        active = self.balance if self.mode == "balance" else self.swing_up
        tau = active._control(t, q, v)  # (q, v) checked once, by this call
        if self.handover == "carry":
            if switched and t > 0:
                self._offset[:] = self._last - tau
                self._switched_at = float(t)
            if self._offset.any():
                tau = tau + self._offset * np.exp(-(t - self._switched_at) / self.decay)
                if active.torque_limit is not None:
                    np.clip(tau, -active.torque_limit, active.torque_limit, out=tau)
            self._last[:] = tau
        return tau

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
        before = balancing.copy()
        if t >= self.earliest:
            balancing[:] = self.next_balancing(self.balance.value(Q, V), balancing)
        swing = self.swing_up.batch_torques(t, Q, V, dynamics, balancing)
        balance = self.balance.batch_torques(t, Q, V, dynamics, balancing)
        tau = np.where(balancing[:, None], balance, swing)
        if self.handover == "carry":
            tau = self._carried(t, tau, balancing, before)
        return tau

    def _carried(self, t: float, tau: np.ndarray, balancing: np.ndarray, before: np.ndarray) -> np.ndarray:
        """The batched torques with each state's carried offset (see the class docstring)."""
        if self._batch_carry is None or self._batch_carry[0].shape != tau.shape:
            self._batch_carry = (np.zeros_like(tau), np.zeros_like(tau), np.zeros(len(tau)))
        last, offset, switched_at = self._batch_carry
        switched = (balancing != before) & (t > 0)
        offset[switched] = last[switched] - tau[switched]
        switched_at[switched] = t
        tau = tau + offset * np.exp(-(t - switched_at) / self.decay)[:, None]
        limits = [np.inf if law.torque_limit is None else law.torque_limit for law in (self.balance, self.swing_up)]
        limit = np.where(balancing[:, None], limits[0], limits[1])
        tau = np.clip(tau, -limit, limit)
        last[:] = tau
        return tau

    def _program(self, rows: int = 1) -> SupervisorProgram | None:
        swing = self.swing_up.program(rows)
        if swing is None:
            return None
        m = self.system.n_active
        # state: mode, time of the last switch, switches, carried offset (m), last torque (m), switch times
        return SupervisorProgram(swing, self.balance.program(rows), self.threshold, self.exit_threshold,
                                 self.earliest, self.handover == "carry", self.decay,
                                 np.zeros((rows, 3 + 2 * m + SWITCH_TIMES)))

    def absorb(self, program, row: int = 0) -> None:
        self.swing_up.absorb(program.swing, row)
        self.balance.absorb(program.balance, row)
        state, m = program.state[row], self.system.n_active
        self.mode = "balance" if state[0] == 1.0 else "swing-up"
        self._switched_at = float(state[1])
        count = int(state[2])
        self._offset[:], self._last[:] = state[3:3 + m], state[3 + m:3 + 2 * m]
        self.switch_times = state[3 + 2 * m:3 + 2 * m + min(count, SWITCH_TIMES)].tolist()
        if count > SWITCH_TIMES:
            warnings.warn(f"the supervisor switched {count} times; switch_times keeps the first {SWITCH_TIMES}",
                          UnderactWarning, stacklevel=4)

    def reset(self) -> None:
        super().reset()
        self.swing_up.reset()
        self.balance.reset()
        self.mode = "swing-up"
        self.switch_times = []
        self._last[:] = 0.0
        self._offset[:] = 0.0
        self._switched_at = 0.0
        self._batch_carry = None

    def __repr__(self) -> str:
        return (f"Supervisor(swing_up={self.swing_up!r}, balance={self.balance!r}, "
                f"threshold={self.threshold:g}, exit_threshold={self.exit_threshold:g}, handover={self.handover!r})")
