"""underact: control of underactuated robots by partial feedback linearization.

Pinocchio supplies the dynamics of any URDF whose joints are marked passive
or active; underact partitions them as in Spong, "Partial Feedback
Linearization of Underactuated Mechanical Systems", and builds the control
laws (collocated and non-collocated PFL, LQR balance, swing-up), the
analysis and the simulation around them.

``import underact`` loads the core (model, control, simulation); the
analysis, studies, viz and apps layers load on first use of one of their
names (``ua.find_equilibria``, ``ua.battery``, ``ua.viz``, ...).
"""

from importlib import import_module
from importlib.metadata import version

from .control import (
    LQR,
    TVLQR,
    ArctanReference,
    CollocatedPFL,
    CompiledController,
    ConstantReference,
    Controller,
    DelayCompensator,
    EnergyPFL,
    EnergyShapingReference,
    HomoclinicReference,
    NonCollocatedPFL,
    PlanReference,
    Recovery,
    Reference,
    StateEstimator,
    Supervisor,
    TimeReference,
    swing_up,
)
from .exceptions import (
    AnnotationError,
    CouplingError,
    InputError,
    MeshWarning,
    ModelError,
    SimulationError,
    TorqueLimitError,
    UnderactError,
    UnderactWarning,
)
from .model import CouplingReport, JointInfo, PartitionedDynamics, System, inertial_coupling, load, models, resources
from .planning import PlanWeights, SwingUpPlan, plan_swing_up
from .simulation import RealAIGymScore, SwingUpResult, Trajectory, batch, evaluate_swing_up, realaigym_score, simulate

__version__ = version("underact")

#: Names loaded on first use: name -> the module that defines it.
_LAZY = {
    **dict.fromkeys(["ZeroDynamics", "CollocatedZeroDynamics", "NonCollocatedZeroDynamics", "ZeroDynamicsResponse",
                     "Equilibrium", "PhasePortrait", "find_equilibria", "classify", "phase_portrait"],
                    "underact.analysis"),
    **dict.fromkeys(["battery", "basin", "gain_sweep", "tune", "Objective", "TuneResult"], "underact.studies"),
}
#: Subpackages loaded on first use as attributes (``ua.viz``, ``ua.studies``, ...).
_LAZY_MODULES = ("analysis", "studies", "viz", "apps")

__all__ = [
    "load",
    "System",
    "JointInfo",
    "PartitionedDynamics",
    "inertial_coupling",
    "CouplingReport",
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
    "plan_swing_up",
    "SwingUpPlan",
    "PlanWeights",
    "realaigym_score",
    "RealAIGymScore",
    "evaluate_swing_up",
    "SwingUpResult",
    "simulate",
    "Trajectory",
    "UnderactError",
    "ModelError",
    "AnnotationError",
    "InputError",
    "CouplingError",
    "SimulationError",
    "TorqueLimitError",
    "UnderactWarning",
    "MeshWarning",
    *_LAZY,
    "batch",
    "models",
    "resources",
]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
    elif name in _LAZY_MODULES:
        value = import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY, *_LAZY_MODULES})
