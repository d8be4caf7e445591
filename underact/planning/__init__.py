"""The planning layer: trajectory optimization of swing-ups (CasADi + IPOPT)
from the URDF's own dynamics, and saved plans. It sits below the control
layer, whose trajectory trackers follow its plans."""

from .optimizer import PlanWeights, plan_swing_up
from .plan import SwingUpPlan

__all__ = ["plan_swing_up", "PlanWeights", "SwingUpPlan"]
