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
    """Did a run swing up and stay balanced?"""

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
    the last ``hold`` seconds of the run."""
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
