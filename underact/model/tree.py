"""A Pinocchio model as plain arrays: the kinematic tree and its inertias.

Compiled code (the rigid-body kernels) and symbolic code (the trajectory
optimizer's CasADi dynamics) cannot call Pinocchio, so both evaluate the
dynamics from the same arrays, read here once from the ``pin.Model``:
parents, joint kinds and axes, joint placements, body inertias, armature,
damping and gravity. Pinocchio stays the model and the reference the tests
compare them with.

Body ``i`` (``0 <= i < n``) is Pinocchio joint ``i + 1`` with the bodies
fixed to it, and owns velocity index ``i``; ``parent[i] < i``, -1 for the
world. Supported joints have one degree of freedom: revolute (bounded or
continuous) and prismatic, about any axis.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError

__all__ = ["KinematicTree", "kinematic_tree", "REVOLUTE", "PRISMATIC"]

#: Joint kind codes.
REVOLUTE, PRISMATIC = 0, 1

_KINDS = {
    **dict.fromkeys(["JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned", "JointModelRUBX",
                     "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"], REVOLUTE),
    **dict.fromkeys(["JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"], PRISMATIC),
}


class KinematicTree(NamedTuple):
    """The arrays of a model with n one-degree-of-freedom joints.

    Attributes
    ----------
    parent : numpy.ndarray
        (n,) int64: each body's parent body, -1 for the world.
    kind : numpy.ndarray
        (n,) int64: :data:`REVOLUTE` or :data:`PRISMATIC`.
    axis : numpy.ndarray
        (n, 3): the unit joint axis, in the joint's frame.
    rotation, translation : numpy.ndarray
        (n, 3, 3), (n, 3): the joint's placement in its parent's frame.
    mass : numpy.ndarray
        (n,): body masses (kg).
    lever : numpy.ndarray
        (n, 3): centres of mass in the joint frames (m).
    inertia : numpy.ndarray
        (n, 3, 3): rotational inertias about the centres of mass (kg m^2).
    armature : numpy.ndarray
        (n,): rotor inertias added to the diagonal of M.
    damping : numpy.ndarray
        (n,): viscous damping (N m s/rad or N s/m).
    gravity : numpy.ndarray
        (3,): the gravity acceleration in the world frame (m/s^2).
    """

    parent: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    mass: np.ndarray
    lever: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray

    @property
    def n(self) -> int:
        """Degrees of freedom."""
        return len(self.parent)


def kinematic_tree(model: pin.Model) -> KinematicTree:
    """Read the arrays of :class:`KinematicTree` from a Pinocchio model.

    Parameters
    ----------
    model
        A model of revolute, continuous and prismatic joints.

    Returns
    -------
    KinematicTree

    Raises
    ------
    ModelError
        A joint of another type, naming it.
    """
    n = model.njoints - 1
    if model.nv != n:
        raise ModelError(f"model {model.name!r} has joints of several degrees of freedom; underact supports "
                         "revolute, continuous and prismatic joints")
    neutral = pin.neutral(model)
    parent, kind = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    axis, rotation, translation = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3))
    mass, lever, inertia = np.empty(n), np.empty((n, 3)), np.empty((n, 3, 3))
    for i in range(n):
        j = i + 1
        joint = model.joints[j]
        code = _KINDS.get(joint.shortname())
        if code is None:
            raise ModelError(f"joint {model.names[j]!r} has unsupported type "
                             f"{joint.shortname().removeprefix('JointModel')}")
        parent[i], kind[i] = model.parents[j] - 1, code
        axis[i] = _axis(joint, code, neutral)
        rotation[i], translation[i] = model.jointPlacements[j].rotation, model.jointPlacements[j].translation
        body = model.inertias[j]
        mass[i], lever[i], inertia[i] = body.mass, body.lever, body.inertia
    return KinematicTree(parent, kind, axis, rotation, translation, mass, lever, inertia,
                         np.array(model.armature, dtype=float), np.array(model.damping, dtype=float),
                         np.array(model.gravity.linear, dtype=float))


def _axis(joint, kind: int, neutral: np.ndarray) -> np.ndarray:
    """The unit axis, read from the motion subspace S = [linear; angular]
    (Pinocchio's Python API gives no axis for an unaligned continuous joint)."""
    data = joint.createData()
    joint.calc(data, neutral)
    s = np.asarray(data.S, dtype=float).reshape(6)
    axis = s[3:] if kind == REVOLUTE else s[:3]
    return axis / np.linalg.norm(axis)
