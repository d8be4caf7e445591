"""The simulation layer: closed-loop integration (one run, a batch),
the :class:`Trajectory` it records, and the swing-up metrics."""

from .batch import BatchTrajectory, control_batch, simulate_batch
from .metrics import RealAIGymScore, SwingUpResult, evaluate_swing_up, realaigym_score
from .simulate import simulate
from .trajectory import Trajectory

__all__ = ["simulate", "simulate_batch", "control_batch", "BatchTrajectory", "Trajectory", "SwingUpResult",
           "evaluate_swing_up", "realaigym_score", "RealAIGymScore"]
