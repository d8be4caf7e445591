"""A planned trajectory as the reference of a PFL outer loop (the paper's
way to follow a trajectory: outer loop (15) on the collocated law (11),
or (38) on the non-collocated (35))."""

from __future__ import annotations

import numpy as np

from ..._kernels.programs import PlanRef
from ...exceptions import InputError
from ...model.system import System, check_system
from ...planning.plan import SwingUpPlan
from .base import Reference

__all__ = ["PlanReference"]


class PlanReference(Reference):
    """The position, velocity and acceleration of a plan's active (or
    passive) joints at time t, with true derivatives (for the tracking outer
    loops (15) and (38)).

    The accelerations are the system's forward dynamics at the plan's samples
    under the plan's torques, so a perfect tracker of the reference
    reproduces the plan. Between samples the three are interpolated
    linearly; after the plan ends the reference holds the goal at rest.

    Parameters
    ----------
    system
        The system the plan is for.
    plan
        The plan.
    output
        ``"active"`` (for :class:`~underact.CollocatedPFL`) or ``"passive"``
        (for :class:`~underact.NonCollocatedPFL`).

    Raises
    ------
    InputError
        A plan of other joints, or an unknown ``output``.
    """

    def __init__(self, system: System, plan: SwingUpPlan, output: str = "active") -> None:
        check_system(system)
        if plan.joint_names != system.joint_names:
            raise InputError(f"the plan is for joints {list(plan.joint_names)}, {system.source} has "
                             f"{list(system.joint_names)}")
        if plan.active_joints != system.active_joints:  # its torques would move other joints
            raise InputError(f"the plan drives active joints {list(plan.active_joints)}, {system.source} has "
                             f"active {list(system.active_joints)}")
        if output not in ("active", "passive"):
            raise InputError(f"output must be 'active' or 'passive', got {output!r}")
        index = system.active_index if output == "active" else system.passive_index
        self.system, self.plan, self.output = system, plan, output
        accelerations = np.array([system.forward_dynamics(q, v, tau) for q, v, tau in zip(plan.q, plan.v, plan.tau)])
        accelerations[-1] = 0.0  # the goal, at rest
        self._samples = (plan.q[:, index], plan.v[:, index], accelerations[:, index])
        self.size = len(index)

    def __call__(self, t, q, v):
        position = np.array([np.interp(t, self.plan.t, column) for column in self._samples[0].T])
        velocity = np.array([np.interp(t, self.plan.t, column, right=0.0) for column in self._samples[1].T])
        acceleration = np.array([np.interp(t, self.plan.t, column, right=0.0) for column in self._samples[2].T])
        return position, velocity, acceleration

    def evaluate(self, t, q, v, M):
        # one state or a stack at one time: the reference does not depend on the state
        return self(t, q, v)

    def _program(self) -> PlanRef:
        return PlanRef(self.plan.t, *(np.ascontiguousarray(samples) for samples in self._samples))

    def __repr__(self) -> str:
        return f"PlanReference({self.output} joints of {self.plan!r})"
