"""The control layer: one law per module, each a callable
``controller(t, q, v) -> tau`` with ``reset()``; the references of their
outer loops; and the swing-up recipe that assembles them."""

from .base import Controller
from .collocated import CollocatedPFL
from .compiled import CompiledController
from .energy_pfl import EnergyPFL
from .estimation import DelayCompensator, StateEstimator
from .lqr import LQR
from .noncollocated import NonCollocatedPFL
from .recovery import Recovery
from .references import (
    ArctanReference,
    ConstantReference,
    EnergyShapingReference,
    HomoclinicReference,
    PlanReference,
    Reference,
    TimeReference,
)
from .supervisor import Supervisor
from .swing_up import swing_up
from .tvlqr import TVLQR
from .wrapper import ControllerWrapper

__all__ = [
    "Controller",
    "CollocatedPFL",
    "NonCollocatedPFL",
    "EnergyPFL",
    "LQR",
    "Supervisor",
    "Recovery",
    "CompiledController",
    "Reference",
    "ConstantReference",
    "TimeReference",
    "ArctanReference",
    "EnergyShapingReference",
    "HomoclinicReference",
    "PlanReference",
    "TVLQR",
    "swing_up",
    "StateEstimator",
    "DelayCompensator",
    "ControllerWrapper",
]
