"""References of the PFL outer loops: set points, trajectories of time, and
the swing-up laws that are feedback functions of the state."""

from .arctan import ArctanReference
from .base import ConstantReference, Reference, TimeReference
from .energy_shaping import EnergyShapingReference
from .homoclinic import HomoclinicReference
from .plan import PlanReference

__all__ = ["Reference", "ConstantReference", "TimeReference", "ArctanReference", "EnergyShapingReference",
           "HomoclinicReference", "PlanReference"]
