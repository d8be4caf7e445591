"""Collocated partial feedback linearization, eqs. (7)-(15) and (55)."""

from __future__ import annotations

import numpy as np

from ..system import System
from .base import ModelBasedController, stacked
from .kernels import collocated_control_packed, collocated_controls, collocated_work
from .outer_loop import OuterLoop, check_reference
from .references import Reference

__all__ = ["CollocatedPFL"]


class CollocatedPFL(ModelBasedController):
    """Linearize the active joints: ``tau = M22bar v2 + h2bar + phi2bar``, eq. (11).

    The active accelerations then equal ``v2`` (eq. 13), chosen by the outer
    loop from the reference of the active joints: tracking (15) or
    realizable (55). Computed as ``tau = M21 q1dd + M22 v2 + h2 + phi2`` with
    ``q1dd = -M11^-1 (M12 v2 + h1 + phi1)`` (eq. 7), which equals (11) and
    needs one l x l solve: with ``r = M [0; v2] + h + phi``,
    ``q1dd = -M11^-1 r1`` and ``tau = r2 + M21 q1dd``, in one compiled
    kernel (:func:`~underact.controllers.kernels.collocated_control`).

    Parameters
    ----------
    system
        The system.
    reference
        Desired active joint positions (default: hold the current zero).
    kp, kd
        Outer-loop gains (1/s^2, 1/s), scalars or one per active joint.
    outer_loop
        ``"tracking"`` (15), ``"realizable"`` (55) or ``"auto"`` (tracking
        when the reference has derivatives).
    torque_limit
        Saturation per active joint (None: unlimited).
    """

    mode = "swing-up"

    def __init__(self, system: System, reference: Reference | None = None, kp=50.0, kd=10.0,
                 outer_loop: str = "auto", torque_limit=None) -> None:
        super().__init__(system, torque_limit)
        l, m = system.n_passive, system.n_active
        self.reference = check_reference(reference, m, np.zeros(m), "active")
        outer = OuterLoop(system, "active", self.reference, kp, kd, outer_loop)
        self.outer_loop, self.kp, self.kd = outer.loop, outer.kp, outer.kd
        self._arguments = (*outer.arguments, system.passive_index, system.active_index)
        work = collocated_work(system.n, l, m)
        work[:] = 0.0
        self._arguments_and_work = (*self._arguments, work)
        self._v2 = work[:m]
        #: The commanded active accelerations v2 of the last call (a buffer
        #: that the next call overwrites; (N, m) after a batched call).
        self.last_v2 = self._v2

    def law(self, t, q, v, M, b):
        ref_q, ref_v, ref_a = self.reference.evaluate(t, q, v, M)
        m = self.system.n_active
        if q.ndim == 1:
            tau = np.empty(m)
            collocated_control_packed(q, v, M, b, ref_q, ref_v, ref_a, *self._arguments_and_work, tau)
            self.last_v2 = self._v2
        else:
            tau, self.last_v2 = np.empty((len(q), m)), np.empty((len(q), m))
            collocated_controls(q, v, M, b, *stacked(len(q), ref_q, ref_v, ref_a), *self._arguments,
                                self.last_v2, tau)
        return tau

    def reset(self) -> None:
        super().reset()
        self.reference.reset()

    def __repr__(self) -> str:
        return (f"CollocatedPFL({self.reference!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()}, "
                f"outer_loop={self.outer_loop!r}{self._limit_repr()})")
