"""Collocated partial feedback linearization, eqs. (7)-(15) and (55)."""

from __future__ import annotations

import numpy as np

from .._kernels.collocated import CollocatedLaw
from .._kernels.programs import CollocatedProgram
from ..model.system import System
from .base import FixedDesign, ModelBasedController, stacked
from .outer_loop import OuterLoop, check_reference
from .references import Reference

__all__ = ["CollocatedPFL"]


class CollocatedPFL(FixedDesign, ModelBasedController):
    """Linearize the active joints: ``tau = M22bar v2 + h2bar + phi2bar``, eq. (11).

    The active accelerations then equal ``v2`` (eq. 13), chosen by the outer
    loop from the reference of the active joints: tracking (15) or
    realizable (55). Computed as ``tau = M21 q1dd + M22 v2 + h2 + phi2`` with
    ``q1dd = -M11^-1 (M12 v2 + h1 + phi1)`` (eq. 7), which equals (11) and
    needs one l x l solve: with ``r = M [0; v2] + h + phi``,
    ``q1dd = -M11^-1 r1`` and ``tau = r2 + M21 q1dd``, in one compiled
    kernel (derivation: docs/derivations.md, section 1 ("Collocated PFL")).

    Parameters
    ----------
    system
        The system (any l and m).
    reference
        Desired active joint positions q2d, size m (a :class:`Reference`);
        default: a :class:`ConstantReference` holding every active joint at
        0.
    kp, kd
        Outer-loop gains of (15)/(55) (1/s^2, 1/s), non-negative scalars or
        one per active joint (m,).
    outer_loop
        ``"tracking"`` (15), ``"realizable"`` (55) or ``"auto"`` (tracking
        when the reference has derivatives).
    torque_limit
        Saturation per active joint (N m, or N for a prismatic joint), a
        scalar or one per active joint (None: unlimited).

    Raises
    ------
    InputError
        The reference is not a :class:`Reference` of size m, the gains are
        negative or of the wrong shape, the outer loop is unknown, or
        ``"tracking"`` is asked of a reference without derivatives.
    """

    mode = "swing-up"
    _fixed = ("reference", "outer_loop", "kp", "kd")

    def __init__(self, system: System, reference: Reference | None = None, kp=50.0, kd=10.0,
                 outer_loop: str = "auto", torque_limit=None) -> None:
        super().__init__(system, torque_limit)
        m = system.n_active
        self.reference = check_reference(reference, system, m, np.zeros(m), "active")
        outer = OuterLoop(system, "active", self.reference, kp, kd, outer_loop)
        self.outer_loop, self.kp, self.kd = outer.loop, outer.kp, outer.kd
        self._outer = outer
        self._law = CollocatedLaw(system.n, system.passive_index, system.active_index, outer.kp, outer.kd,
                                  outer.wrap, outer.tracking)

    @property
    def last_v2(self) -> np.ndarray:
        """The commanded active accelerations v2 of the last call ((N, m) after a batched call)."""
        return self._law.last_commanded()

    def law(self, t, q, v, M, bias):
        ref_q, ref_v, ref_a = self.reference.evaluate(t, q, v, M)
        if q.ndim == 1:
            return self._law.torque(q, v, M, bias, ref_q, ref_v, ref_a)
        return self._law.torques(q, v, M, bias, *stacked(len(q), ref_q, ref_v, ref_a))

    def _program(self, rows: int = 1) -> CollocatedProgram | None:
        reference = self.reference.program()
        if reference is None:
            return None
        system, outer = self.system, self._outer
        return CollocatedProgram(system.compiled_body(), system.passive_index, system.active_index, outer.kp, outer.kd,
                                 outer.wrap, outer.tracking, self._limit(), self._state_rows(rows), reference)

    def reset(self) -> None:
        super().reset()
        self.reference.reset()

    def __repr__(self) -> str:
        return (f"CollocatedPFL({self.reference!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()}, "
                f"outer_loop={self.outer_loop!r}{self._limit_repr()})")
