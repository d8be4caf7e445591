"""The analysis layer: the zero dynamics of the partially linearized closed
loops, their solutions, equilibria and phase portraits."""

from .equilibria import Equilibrium, classify, find_equilibria, jacobian
from .portraits import PhasePortrait, phase_portrait
from .response import ZeroDynamicsResponse, integrate
from .zero_dynamics import CollocatedZeroDynamics, NonCollocatedZeroDynamics, ZeroDynamics

__all__ = ["ZeroDynamics", "CollocatedZeroDynamics", "NonCollocatedZeroDynamics", "ZeroDynamicsResponse",
           "integrate", "jacobian", "classify", "Equilibrium", "find_equilibria", "PhasePortrait", "phase_portrait"]
