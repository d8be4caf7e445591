"""The model layer: URDF reading and annotations, :class:`System`, the
partitioned and batched dynamics, strong inertial coupling, natural scales,
and ready robots (the bundled URDFs and chains built in code)."""

from . import models
from .batch import BatchDynamics
from .coupling import CouplingReport, inertial_coupling
from .dynamics import Blocks, PartitionedDynamics
from .joints import JointInfo
from .system import System, load

__all__ = ["load", "System", "JointInfo", "PartitionedDynamics", "Blocks", "BatchDynamics", "inertial_coupling",
           "CouplingReport", "models"]
