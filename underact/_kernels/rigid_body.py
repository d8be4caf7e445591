"""A model's arrays for compiled code, and its spatial kinematics.

Compiled loops cannot call Pinocchio, so the kernels of
:mod:`~underact._kernels.dynamics` reproduce its ``crba``, ``rnea``,
``nonLinearEffects``, ``computeGeneralizedGravity`` and ``aba`` (with the
URDF's viscous damping, underact's convention) from the plain arrays of a
model: a :class:`RigidBody`, built from
:class:`underact.model.tree.KinematicTree`; Pinocchio stays the model and
the reference they are tested against. This module holds the
:class:`RigidBody`, the :class:`Workspace` every kernel writes into, and
what the recursions need of a spatial body: its algebra and its forward
kinematics (registered with :func:`~underact._kernels.dynamics.register_body`).

Body ``i`` is Pinocchio joint ``i + 1`` with the bodies fixed to it, velocity
index ``i``; ``parent[i] < i`` (-1: the world); any tree. ``q`` holds one real
per joint (an angle, continuous joints included, or a displacement).
Spatial vectors are [linear; angular] 6-vectors, the order of Pinocchio's
Motion and Force, expressed in the world frame at the world origin.
Gravity enters as a fictitious base acceleration ``[-g; 0]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .dynamics import _OPTIONS, register_body

__all__ = ["RigidBody", "Workspace", "rigid_body", "workspace", "new_workspace", "REVOLUTE"]

REVOLUTE = 0



_inline = numba.njit(inline="always", **_OPTIONS)


class RigidBody(NamedTuple):
    """The arrays of a model with n one-degree-of-freedom joints (see
    :class:`underact.model.tree.KinematicTree` for each field's meaning), with
    the base acceleration ``[-g; 0]`` (6,) the recursions start from."""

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
    base_acceleration: np.ndarray


class Workspace(NamedTuple):
    """Buffers of the kernels, in world coordinates: per body its pose
    (``rotation`` (n, 3, 3), ``translation`` (n, 3)), motion subspace
    (n, 6) and spatial inertia (n, 6, 6); the recursions' velocities,
    accelerations, bias accelerations, forces, joint forces (n, 6),
    composite or articulated inertias (n, 6, 6), ABA's joint inertias and
    torques (n,); a mass matrix (n, n), a generalized force (n,), zeros (n,)
    and two scratch 6-vectors."""

    rotation: np.ndarray
    translation: np.ndarray
    subspace: np.ndarray
    body_inertia: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    bias_acceleration: np.ndarray
    force: np.ndarray
    inertia: np.ndarray
    joint_force: np.ndarray
    joint_inertia: np.ndarray
    joint_torque: np.ndarray
    mass_matrix: np.ndarray
    generalized: np.ndarray
    zeros: np.ndarray
    scratch: np.ndarray


def rigid_body(tree) -> RigidBody:
    """The :class:`RigidBody` of a kinematic tree (any object with the fields
    of :class:`underact.model.tree.KinematicTree`), as contiguous float arrays.

    Parameters
    ----------
    tree
        The model's arrays.

    Returns
    -------
    RigidBody
    """
    gravity = np.ascontiguousarray(tree.gravity, dtype=float)
    return RigidBody(*(np.ascontiguousarray(getattr(tree, name)) for name in RigidBody._fields[:-2]),
                     gravity, np.r_[-gravity, np.zeros(3)])


def workspace(body: RigidBody) -> Workspace:
    """Buffers for the kernels of a model of ``n`` bodies (allocate one per thread).

    Parameters
    ----------
    body
        The model.

    Returns
    -------
    Workspace
    """
    return new_workspace(body.parent.shape[0])


@numba.njit(cache=True)
def new_workspace(n):
    """:func:`workspace` for ``n`` bodies, callable from compiled code."""
    return Workspace(np.zeros((n, 3, 3)), np.zeros((n, 3)), np.zeros((n, 6)), np.zeros((n, 6, 6)), np.zeros((n, 6)),
                     np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6, 6)), np.zeros((n, 6)),
                     np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros((2, 6)))


# ---------------------------------------------------------------------------
# Spatial algebra on 6-vectors [linear; angular] and 6x6 inertias.
# ---------------------------------------------------------------------------


@_inline
def _dot6(a, b):
    """Inner product of two 6-vectors (e.g. S^T f)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@_inline
def _matvec6(matrix, x, out):
    """out = matrix @ x for a 6x6 matrix."""
    for r in range(6):
        out[r] = (
            matrix[r, 0] * x[0]
            + matrix[r, 1] * x[1]
            + matrix[r, 2] * x[2]
            + matrix[r, 3] * x[3]
            + matrix[r, 4] * x[4]
            + matrix[r, 5] * x[5]
        )


@_inline
def _motion_cross(v, m, out):
    """out = v x m, the spatial cross product of two motions."""
    vx, vy, vz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    out[0] = wy * m[2] - wz * m[1] + vy * m[5] - vz * m[4]
    out[1] = wz * m[0] - wx * m[2] + vz * m[3] - vx * m[5]
    out[2] = wx * m[1] - wy * m[0] + vx * m[4] - vy * m[3]
    out[3] = wy * m[5] - wz * m[4]
    out[4] = wz * m[3] - wx * m[5]
    out[5] = wx * m[4] - wy * m[3]


@_inline
def _force_cross(v, f, out):
    """out = v x* f, the spatial cross product of a motion and a force."""
    vx, vy, vz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    out[0] = wy * f[2] - wz * f[1]
    out[1] = wz * f[0] - wx * f[2]
    out[2] = wx * f[1] - wy * f[0]
    out[3] = wy * f[5] - wz * f[4] + vy * f[2] - vz * f[1]
    out[4] = wz * f[3] - wx * f[5] + vz * f[0] - vx * f[2]
    out[5] = wx * f[4] - wy * f[3] + vx * f[1] - vy * f[0]


@_inline
def _compose(rotation_a, translation_a, rotation_b, translation_b, rotation_out, translation_out):
    """Pose product (R_a, p_a) * (R_b, p_b) = (R_a R_b, p_a + R_a p_b)."""
    for r in range(3):
        a0, a1, a2 = rotation_a[r, 0], rotation_a[r, 1], rotation_a[r, 2]
        for c in range(3):
            rotation_out[r, c] = a0 * rotation_b[0, c] + a1 * rotation_b[1, c] + a2 * rotation_b[2, c]
        translation_out[r] = translation_a[r] + a0 * translation_b[0] + a1 * translation_b[1] + a2 * translation_b[2]


@_inline
def _rotate_about_axis(rotation, axis, angle):
    """rotation <- rotation @ Rodrigues(axis, angle), in place."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    m00, m01, m02 = t * x * x + c, t * x * y - s * z, t * x * z + s * y
    m10, m11, m12 = t * x * y + s * z, t * y * y + c, t * y * z - s * x
    m20, m21, m22 = t * x * z - s * y, t * y * z + s * x, t * z * z + c
    for r in range(3):
        a0, a1, a2 = rotation[r, 0], rotation[r, 1], rotation[r, 2]
        rotation[r, 0] = a0 * m00 + a1 * m10 + a2 * m20
        rotation[r, 1] = a0 * m01 + a1 * m11 + a2 * m21
        rotation[r, 2] = a0 * m02 + a1 * m12 + a2 * m22


@_inline
def _joint_subspace(kind, rotation, translation, axis, out):
    """World motion subspace of a joint at pose (R, p): [p x Ra; Ra] or [Ra; 0]."""
    ax = rotation[0, 0] * axis[0] + rotation[0, 1] * axis[1] + rotation[0, 2] * axis[2]
    ay = rotation[1, 0] * axis[0] + rotation[1, 1] * axis[1] + rotation[1, 2] * axis[2]
    az = rotation[2, 0] * axis[0] + rotation[2, 1] * axis[1] + rotation[2, 2] * axis[2]
    if kind == REVOLUTE:
        px, py, pz = translation[0], translation[1], translation[2]
        out[0] = py * az - pz * ay
        out[1] = pz * ax - px * az
        out[2] = px * ay - py * ax
        out[3], out[4], out[5] = ax, ay, az
    else:
        out[0], out[1], out[2] = ax, ay, az
        out[3], out[4], out[5] = 0.0, 0.0, 0.0


@_inline
def _world_inertia(mass, lever, inertia, rotation, translation, out):
    """Spatial inertia of a body (mass, COM lever, COM inertia) at pose (R, p).

    out = [[m 1, -m [c]x], [m [c]x, R I R^T - m [c]x [c]x]] with c = R lever + p,
    the layout of pin.Inertia.matrix().
    """
    cx = translation[0] + rotation[0, 0] * lever[0] + rotation[0, 1] * lever[1] + rotation[0, 2] * lever[2]
    cy = translation[1] + rotation[1, 0] * lever[0] + rotation[1, 1] * lever[1] + rotation[1, 2] * lever[2]
    cz = translation[2] + rotation[2, 0] * lever[0] + rotation[2, 1] * lever[1] + rotation[2, 2] * lever[2]
    # Angular block: R I R^T + m (|c|^2 1 - c c^T).
    for r in range(3):
        t0 = rotation[r, 0] * inertia[0, 0] + rotation[r, 1] * inertia[1, 0] + rotation[r, 2] * inertia[2, 0]
        t1 = rotation[r, 0] * inertia[0, 1] + rotation[r, 1] * inertia[1, 1] + rotation[r, 2] * inertia[2, 1]
        t2 = rotation[r, 0] * inertia[0, 2] + rotation[r, 1] * inertia[1, 2] + rotation[r, 2] * inertia[2, 2]
        for c in range(r, 3):
            out[3 + r, 3 + c] = t0 * rotation[c, 0] + t1 * rotation[c, 1] + t2 * rotation[c, 2]
    c2 = cx * cx + cy * cy + cz * cz
    out[3, 3] += mass * (c2 - cx * cx)
    out[4, 4] += mass * (c2 - cy * cy)
    out[5, 5] += mass * (c2 - cz * cz)
    out[3, 4] -= mass * cx * cy
    out[3, 5] -= mass * cx * cz
    out[4, 5] -= mass * cy * cz
    out[4, 3], out[5, 3], out[5, 4] = out[3, 4], out[3, 5], out[4, 5]
    # Linear block m 1 and coupling blocks -m [c]x (upper right), m [c]x (lower left).
    mcx, mcy, mcz = mass * cx, mass * cy, mass * cz
    out[0, 0], out[0, 1], out[0, 2], out[0, 3], out[0, 4], out[0, 5] = mass, 0.0, 0.0, 0.0, mcz, -mcy
    out[1, 0], out[1, 1], out[1, 2], out[1, 3], out[1, 4], out[1, 5] = 0.0, mass, 0.0, -mcz, 0.0, mcx
    out[2, 0], out[2, 1], out[2, 2], out[2, 3], out[2, 4], out[2, 5] = 0.0, 0.0, mass, mcy, -mcx, 0.0
    out[3, 0], out[3, 1], out[3, 2] = 0.0, -mcz, mcy
    out[4, 0], out[4, 1], out[4, 2] = mcz, 0.0, -mcx
    out[5, 0], out[5, 1], out[5, 2] = -mcy, mcx, 0.0


# ---------------------------------------------------------------------------
# Kinematics and energy (the recursions and entry points are in dynamics).
# ---------------------------------------------------------------------------


@_inline
def forward_kinematics(model: RigidBody, q: np.ndarray, ws: Workspace) -> None:
    """Forward pass: world pose, motion subspace and spatial inertia of every body.

    Fills ws.rotation, ws.translation, ws.subspace and ws.body_inertia.
    """
    for i in range(model.parent.shape[0]):
        rotation, translation = ws.rotation[i], ws.translation[i]
        placement_rotation, placement_translation = model.rotation[i], model.translation[i]
        par = model.parent[i]
        if par >= 0:
            _compose(
                ws.rotation[par], ws.translation[par], placement_rotation, placement_translation, rotation, translation
            )
        else:
            for r in range(3):
                for c in range(3):
                    rotation[r, c] = placement_rotation[r, c]
                translation[r] = placement_translation[r]
        axis = model.axis[i]
        if model.kind[i] == REVOLUTE:
            _rotate_about_axis(rotation, axis, q[i])
        else:
            for r in range(3):
                translation[r] += q[i] * (
                    rotation[r, 0] * axis[0] + rotation[r, 1] * axis[1] + rotation[r, 2] * axis[2]
                )
        _joint_subspace(model.kind[i], rotation, translation, axis, ws.subspace[i])
        _world_inertia(model.mass[i], model.lever[i], model.inertia[i], rotation, translation, ws.body_inertia[i])


@_inline
def potential_energy(model: RigidBody, ws: Workspace) -> float:
    """Gravitational potential energy of the kinematics in ``ws`` (after
    :func:`forward_kinematics`), zero at the world origin, as
    ``pin.computePotentialEnergy``."""
    energy = 0.0
    for i in range(model.parent.shape[0]):
        rotation, translation, lever = ws.rotation[i], ws.translation[i], model.lever[i]
        for r in range(3):
            com = translation[r] + rotation[r, 0] * lever[0] + rotation[r, 1] * lever[1] + rotation[r, 2] * lever[2]
            energy -= model.mass[i] * model.gravity[r] * com
    return energy


register_body(RigidBody, 6, _dot6, _matvec6, _motion_cross, _force_cross, forward_kinematics, potential_energy)
