"""The outer loop of a PFL controller: the commanded acceleration of the
linearized output from its reference, eqs. (15)/(38) and (55)/(56)."""

from __future__ import annotations

from ..exceptions import InputError
from ..model.system import System, check_same_joints
from .base import angle_flags, as_gain
from .references import ConstantReference, Reference

__all__ = ["OuterLoop", "check_reference", "check_outer_loop"]

OUTER_LOOPS = ("tracking", "realizable")


def check_outer_loop(name: str, reference: Reference) -> str:
    """Resolve ``"auto"`` and refuse tracking a reference with no derivatives."""
    if name == "auto":
        return "tracking" if reference.has_derivatives else "realizable"
    if name not in OUTER_LOOPS:
        raise InputError(f"outer_loop must be 'auto', 'tracking' or 'realizable', got {name!r}")
    if name == "tracking" and not reference.has_derivatives:
        raise InputError(
            f"outer_loop='tracking' needs the reference's derivatives, which {reference!r} "
            "does not have (it is a feedback function of the state); use 'realizable'"
        )
    return name


def check_reference(reference: Reference | None, system: System, size: int, default, what: str) -> Reference:
    """The reference, or a set point at ``default``; its size must be
    ``size``, and one built for a system must have been built for one whose
    joints are those of ``system``, active alike."""
    if reference is None:
        return ConstantReference(default)
    if not isinstance(reference, Reference):
        raise InputError(f"reference must be an underact Reference, got {type(reference).__name__}")
    model = getattr(reference, "system", None)
    if isinstance(model, System):
        check_same_joints(model, system, f"reference {type(reference).__name__}")
    if reference.output not in (None, what):  # eq. (53) is a law for q2, not a target for q1
        raise InputError(f"reference {reference!r} is made for the {reference.output} joints, but this law "
                         f"takes one for the {what} joints")
    if reference.size != size:
        raise InputError(
            f"reference {reference!r} has {reference.size} outputs, but the {what} "
            f"joints number {size}"
        )
    return reference


class OuterLoop:
    """Commanded acceleration of the output joints (``"active"`` for the
    collocated law, ``"passive"`` for the non-collocated one).

    ``tracking``, eqs. (15)/(38): ``qdd_d + kd (qd_d - qd) + kp (q_d - q)``;
    ``realizable``, eqs. (55)/(56): ``kp (q_d - q) - kd qd``, with angle
    errors wrapped to [-pi, pi). Which law, which joints and which of them
    are angles are fixed here, once.

    Parameters
    ----------
    system
        The system.
    output
        ``"active"`` or ``"passive"``: the joints the loop commands.
    reference
        Their reference.
    kp, kd
        Gains (1/s^2, 1/s), scalars or one per output joint.
    loop
        ``"tracking"``, ``"realizable"`` or ``"auto"``.
    """

    def __init__(self, system: System, output: str, reference: Reference, kp, kd, loop: str) -> None:
        index = system.active_index if output == "active" else system.passive_index
        self.loop = check_outer_loop(loop, reference)
        self.kp = as_gain(kp, index.size, "kp")
        self.kd = as_gain(kd, index.size, "kd")
        self.wrap = angle_flags(system, index)
        self.tracking = self.loop == "tracking"
