"""Swing-up metrics: did a run swing up and stay balanced, and at what cost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import nonnegative_number, positive_number
from ..exceptions import InputError
from ..model.system import System, check_system

__all__ = ["SwingUpResult", "evaluate_swing_up"]


@dataclass(frozen=True)
class SwingUpResult:
    """Did a run swing up and stay balanced? (:func:`evaluate_swing_up`)

    Attributes
    ----------
    success : bool
        Every joint within the tolerance of the goal for the last ``hold``
        seconds, in a run at least ``hold`` long.
    swing_up_time : float or None
        Time (s) of the first sample in the ``"balance"`` mode (the switch to
        balance of a :class:`~underact.Supervisor`); None if never.
    final_error : float
        Largest |q - goal| over the last ``hold`` seconds, angles wrapped to
        [-pi, pi) (rad, or m for a prismatic joint).
    peak_torque : numpy.ndarray
        max |tau| per active joint over the run (m,) (N m).
    saturated_fraction : float
        Fraction of the samples at which the controller clipped its torque.
    """

    success: bool
    swing_up_time: float | None
    final_error: float
    peak_torque: np.ndarray
    saturated_fraction: float

    def __str__(self) -> str:
        when = f"{self.swing_up_time:.3f} s" if self.swing_up_time is not None else "never"
        verdict = "balanced" if self.success else "NOT balanced"
        return (f"{verdict}: switched to balance at {when}, final error {self.final_error:.3g} rad, "
                f"peak |tau| = {np.round(self.peak_torque, 3).tolist()}, "
                f"saturated {100 * self.saturated_fraction:.1f}% of samples")


def evaluate_swing_up(system: System, trajectory, goal=None, hold: float = 3.0,
                      tolerance: float = 0.05) -> SwingUpResult:
    """Success means every joint within ``tolerance`` (rad) of ``goal`` for
    the last ``hold`` seconds of the run.

    Parameters
    ----------
    system
        The system the trajectory is of.
    trajectory
        A :class:`~underact.Trajectory` of it (n joints).
    goal
        The goal configuration (n,) (default: ``system.upright_configuration()``).
    hold
        Seconds at the end of the run that must all be within ``tolerance``
        (>= 0); a run shorter than ``hold`` fails.
    tolerance
        Largest wrapped |q - goal| per joint (rad, or m), > 0.

    Returns
    -------
    SwingUpResult
        Success, the switch time to balance, the final error, the peak
        torque and the fraction of saturated samples.

    Raises
    ------
    InputError
        A bad goal, hold or tolerance, or a trajectory with another number
        of joints than ``system``.
    """
    check_system(system)
    goal = system.upright_configuration() if goal is None else system.check_state(goal)[0]
    hold, tolerance = nonnegative_number(hold, "hold"), positive_number(tolerance, "tolerance")
    if trajectory.q.shape[1] != system.n:
        raise InputError(f"the trajectory has {trajectory.q.shape[1]} joints {list(trajectory.joint_names)}, "
                         f"{system.source} has {system.n}")
    window = trajectory.t >= trajectory.t[-1] - hold
    errors = np.abs(system.wrap(trajectory.q[window] - goal))
    final_error = float(np.max(errors))
    success = bool(trajectory.duration >= hold and final_error < tolerance)
    return SwingUpResult(success, trajectory.first_time("balance"), final_error,
                         trajectory.peak_torque, float(np.mean(trajectory.saturated)))
