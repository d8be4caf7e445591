"""Classical RK4 steps of the closed loop's dynamics, with the torque held."""

from __future__ import annotations

import numpy as np

from .._kernels.integrators import rk4_combine, rk4_stage
from .._kernels.stepping import new_stepper, vector_step
from ..exceptions import InputError

__all__ = ["rk4_step", "RK4Stepper"]


def rk4_step(system, q, v, tau, h, stages):
    """One classical Runge-Kutta step of (q, v)' = (v, qdd(q, v, tau)):
    the next (q, v) as new arrays, and whether they are finite. ``stages``
    holds six work buffers (n,).

    Parameters
    ----------
    system
        The plant; its ``accelerations`` give qdd (damping included).
    q, v
        The state (n,), float arrays (rad, rad/s).
    tau
        Active torques (m,), held over the step (N m).
    h
        Step length (s).
    stages
        Six float work buffers (n,) for the intermediate states.

    Returns
    -------
    q_next, v_next : numpy.ndarray
        The state after ``h``, new arrays (n,).
    finite : bool
        Whether every entry of them is finite.
    """
    acc = system.accelerations
    to_pin = system.to_pinocchio
    q2, v2, q3, v3, q4, v4 = stages
    a1 = acc(to_pin(q), v, tau)
    rk4_stage(q, v, v, a1, 0.5 * h, q2, v2)
    a2 = acc(to_pin(q2), v2, tau)
    rk4_stage(q, v, v2, a2, 0.5 * h, q3, v3)
    a3 = acc(to_pin(q3), v3, tau)
    rk4_stage(q, v, v3, a3, h, q4, v4)
    a4 = acc(to_pin(q4), v4, tau)
    q_next, v_next = np.empty_like(q), np.empty_like(v)
    finite = rk4_combine(q, v, v2, v3, v4, a1, a2, a3, a4, h, q_next, v_next)
    return q_next, v_next, finite


class RK4Stepper:
    """RK4 steps of one system's dynamics, each in one compiled call when the
    system has compiled dynamics (:meth:`~underact.System.compiled_dynamics`:
    a plain System, or RealAIGym's plant), by :func:`rk4_step` from Python
    otherwise (a subclass with friction or pushes of its own). Both give the
    same step to rounding: the compiled rigid-body kernels equal Pinocchio's
    ABA (tests/kernels).

    The compiled plant is the model as it is when the stepper is built: a
    later edit of ``system.model`` needs a new stepper. A copy or a pickle
    builds a new one from the system.

    Parameters
    ----------
    system
        The plant.

    Attributes
    ----------
    compiled : bool
        Whether the steps run in compiled code.
    """

    def __init__(self, system) -> None:
        self.system = system
        plant = system.compiled_dynamics()
        self.compiled = plant is not None
        if self.compiled:
            active = np.ascontiguousarray(system.active_index, dtype=np.int64)
            self._stepper = new_stepper(plant, active, system.n)
            self._step = vector_step(self._stepper)
        else:
            self._stages = tuple(np.empty(system.n) for _ in range(6))

    def step(self, q, v, tau, h: float, substeps: int = 1) -> tuple[np.ndarray, np.ndarray, bool]:
        """``substeps`` classical RK4 steps of length ``h`` with ``tau`` held.

        Parameters
        ----------
        q, v
            The state (n,) (rad, rad/s).
        tau
            Active torques (m,) (N m).
        h
            Step length (s).
        substeps
            How many steps (a positive integer).

        Returns
        -------
        q_next, v_next : numpy.ndarray
            The state after ``substeps * h``, new arrays (n,).
        finite : bool
            Whether every entry of them is finite.

        Raises
        ------
        InputError
            ``q``, ``v`` or ``tau`` of the wrong size.
        """
        q, v, tau = (np.ascontiguousarray(x, dtype=float) for x in (q, v, tau))
        n, m = self.system.n, self.system.n_active
        if q.shape != (n,) or v.shape != (n,) or tau.shape != (m,):
            # the compiled step reads them unchecked
            raise InputError(f"RK4Stepper of {self.system.source}: q and v must be ({n},) and tau ({m},), got "
                             f"{q.shape}, {v.shape} and {tau.shape}")
        if self.compiled:
            q_next, v_next = np.empty(n), np.empty(n)
            finite = self._step(self._stepper, q, v, tau, float(h), int(substeps), q_next, v_next)
            return q_next, v_next, finite
        finite = True
        for _ in range(substeps):
            q, v, finite = rk4_step(self.system, q, v, tau, h, self._stages)
        return q, v, finite

    def __reduce__(self):
        return RK4Stepper, (self.system,)

    def __repr__(self) -> str:
        return f"RK4Stepper({self.system.source}, compiled={self.compiled})"
