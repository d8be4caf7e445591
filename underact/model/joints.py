"""The degrees of freedom of a model: their kind, role and URDF limits."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError

__all__ = ["JointInfo", "joint_kinds", "joint_info", "link_name", "units"]

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


@dataclass(frozen=True)
class JointInfo:
    """One degree of freedom of a :class:`~underact.System`.

    Attributes
    ----------
    name : str
        The joint's name.
    kind : str
        ``"revolute"``, ``"continuous"`` or ``"prismatic"``.
    passive : bool
        Whether the joint is unactuated.
    lower, upper : float
        The URDF position limits (``-inf``/``inf`` for a continuous joint,
        or when the URDF gives none: 0..0).
    damping : float
        Viscous damping (N m s/rad or N s/m), applied in ``h``.
    friction : float
        The URDF's ``<dynamics friction>`` (N m or N): read and reported,
        not applied (see the README's annotation section).
    """

    name: str
    kind: str
    passive: bool
    lower: float
    upper: float
    damping: float
    friction: float = 0.0

    @property
    def is_angle(self) -> bool:
        """True for revolute and continuous joints (coordinates in radians)."""
        return self.kind != "prismatic"


def units(joints: Sequence[JointInfo], angular: str, linear: str) -> str:
    """The unit of a quantity of ``joints``: ``angular`` when all are
    revolute or continuous (or none is given), ``linear`` when all are
    prismatic, else both ("rad or m")."""
    kinds = {joint.is_angle for joint in joints}
    return angular if kinds <= {True} else linear if kinds == {False} else f"{angular} or {linear}"


def joint_kinds(model: pin.Model, source: str) -> list[str]:
    """The kind of every joint of ``model``, or :class:`ModelError` naming an
    unsupported one."""
    kinds = []
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        if short in _REVOLUTE:
            kinds.append("revolute")
        elif short in _CONTINUOUS:
            kinds.append("continuous")
        elif short in _PRISMATIC:
            kinds.append("prismatic")
        else:
            raise ModelError(
                f"{source}: joint {model.names[j]!r} has unsupported type {short.removeprefix('JointModel')}; "
                "underact supports revolute, continuous and prismatic joints "
                "(floating, planar, spherical and mimic joints are refused)"
            )
    return kinds


def joint_info(model: pin.Model, j: int, kind: str, passive: bool, source: str) -> JointInfo:
    """The :class:`JointInfo` of Pinocchio joint ``j``, or :class:`ModelError`
    for limits that leave it no range (``source`` names the model); 0..0 is
    URDF's "no limits given"."""
    iq, iv = model.idx_qs[j], model.idx_vs[j]
    lower, upper = -np.inf, np.inf
    if kind != "continuous":
        lo, up = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if up < lo or (up == lo != 0.0):
            raise ModelError(f"{source}: joint {model.names[j]!r} has position limits {lo:g} .. {up:g}, no range "
                             "to move in (a locked joint); give it a range, or make it a fixed joint")
        if np.isfinite(lo) and np.isfinite(up) and up > lo and max(abs(lo), abs(up)) < 1e10:
            lower, upper = lo, up
    return JointInfo(model.names[j], kind, passive, lower, upper, float(model.damping[iv]),
                     float(model.friction[iv]))


def link_name(model: pin.Model, joint: int) -> str:
    """The URDF link that ``joint`` (a Pinocchio joint id) moves: its first
    body frame, or the joint's own name when it has none."""
    return next((f.name for f in model.frames if f.parentJoint == joint and f.type == pin.FrameType.BODY),
                model.names[joint])
