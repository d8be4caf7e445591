"""Rigid-body dynamics compiled (numba), for loops that cannot call Pinocchio.

The kernels reproduce Pinocchio's ``crba``, ``rnea``, ``nonLinearEffects``,
``computeGeneralizedGravity`` and ``aba`` (with the URDF's viscous damping,
underact's convention) from the plain arrays of a model
(:class:`RigidBody`, built from :class:`underact.model.tree.KinematicTree`),
so a compiled closed loop evaluates the dynamics without leaving compiled
code; Pinocchio stays the model and the reference they are tested against.

Body ``i`` is Pinocchio joint ``i + 1`` with the bodies fixed to it, velocity
index ``i``; ``parent[i] < i`` (-1: the world); any tree. ``q`` holds one real
per joint (an angle, continuous joints included, or a displacement).
Spatial vectors are [linear; angular] 6-vectors, the order of Pinocchio's
Motion and Force; inside the recursions they are expressed in the world
frame at the world origin (Pinocchio's WORLD convention), so moving a
quantity to the parent body is a plain sum, with no 6x6 transform. Gravity
enters as a fictitious base acceleration ``[-g; 0]``.

Every kernel takes the :class:`RigidBody`, the inputs (float64 arrays), a
:class:`Workspace` (from :func:`workspace`; one per thread) and the output
buffer, which must not alias an input; the kernels never allocate.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

__all__ = ["RigidBody", "Workspace", "rigid_body", "workspace", "forward_kinematics", "rnea", "nonlinear_effects",
           "generalized_gravity", "mass_matrix", "aba", "damped_aba", "potential_energy", "rnea_passes",
           "crba_passes", "aba_passes", "mass_and_bias", "new_workspace"]

REVOLUTE = 0

# Compiled without numba's reference counting (``_nrt=False``): the kernels
# only take views of their argument arrays, but the atomic increments and
# decrements of views made in loops with branches (numba/numba#2350) doubled
# the time of ABA; it also guarantees at compile time that no kernel
# allocates. error_model="numpy" drops the zero-division checks.
_OPTIONS = {"cache": True, "error_model": "numpy", "_nrt": False}


# The passes (kinematics, RNEA, CRBA, ABA) are inlined into the entry points
# below, which are not: numba passes each of a RigidBody's and Workspace's
# 28 arrays as its fields, about 250 words copied per call, measured at
# 0.15-0.2 us, as much as a 2-link ABA's arithmetic. So each evaluation of
# the dynamics is one call (a 10 s Acrobot swing-up: 51 ms before, 40 ms);
# inlining the entry points into every program as well made its first
# compile 57 s instead of 42 s and ran no faster.
def _jit(inline: str = "never"):
    return numba.njit(inline=inline, **_OPTIONS)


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


@_jit(inline="always")
def _dot6(a, b):
    """Inner product of two 6-vectors (e.g. S^T f)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@_jit(inline="always")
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


@_jit(inline="always")
def _motion_cross(v, m, out):
    """out = v x m, the spatial cross product of two motions."""
    vx, vy, vz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    out[0] = wy * m[2] - wz * m[1] + vy * m[5] - vz * m[4]
    out[1] = wz * m[0] - wx * m[2] + vz * m[3] - vx * m[5]
    out[2] = wx * m[1] - wy * m[0] + vx * m[4] - vy * m[3]
    out[3] = wy * m[5] - wz * m[4]
    out[4] = wz * m[3] - wx * m[5]
    out[5] = wx * m[4] - wy * m[3]


@_jit(inline="always")
def _force_cross(v, f, out):
    """out = v x* f, the spatial cross product of a motion and a force."""
    vx, vy, vz, wx, wy, wz = v[0], v[1], v[2], v[3], v[4], v[5]
    out[0] = wy * f[2] - wz * f[1]
    out[1] = wz * f[0] - wx * f[2]
    out[2] = wx * f[1] - wy * f[0]
    out[3] = wy * f[5] - wz * f[4] + vy * f[2] - vz * f[1]
    out[4] = wz * f[3] - wx * f[5] + vz * f[0] - vx * f[2]
    out[5] = wx * f[4] - wy * f[3] + vx * f[1] - vy * f[0]


@_jit(inline="always")
def _compose(rotation_a, translation_a, rotation_b, translation_b, rotation_out, translation_out):
    """Pose product (R_a, p_a) * (R_b, p_b) = (R_a R_b, p_a + R_a p_b)."""
    for r in range(3):
        a0, a1, a2 = rotation_a[r, 0], rotation_a[r, 1], rotation_a[r, 2]
        for c in range(3):
            rotation_out[r, c] = a0 * rotation_b[0, c] + a1 * rotation_b[1, c] + a2 * rotation_b[2, c]
        translation_out[r] = translation_a[r] + a0 * translation_b[0] + a1 * translation_b[1] + a2 * translation_b[2]


@_jit(inline="always")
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


@_jit(inline="always")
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


@_jit(inline="always")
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
# Kinematics and the recursions.
# ---------------------------------------------------------------------------


@_jit(inline="always")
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


@_jit(inline="always")
def _body_velocity(model, ws, i, joint_velocity):
    """ws.velocity[i] = the parent's velocity + S_i qdot_i (world frame)."""
    vel, s, par = ws.velocity[i], ws.subspace[i], model.parent[i]
    for k in range(6):
        vel[k] = s[k] * joint_velocity
        if par >= 0:
            vel[k] += ws.velocity[par, k]


@_jit(inline="always")
def rnea_passes(model, v, a, ws, tau):
    """RNEA on the kinematics in ws (after :func:`forward_kinematics`):
    tau = M(q) a + h(q, v) + phi(q), armature included."""
    n = model.parent.shape[0]
    tmp, momentum = ws.scratch[0], ws.scratch[1]
    # Forward pass: body velocities, accelerations and net forces.
    for i in range(n):
        s = ws.subspace[i]
        vel, acc, force = ws.velocity[i], ws.acceleration[i], ws.force[i]
        par = model.parent[i]
        _body_velocity(model, ws, i, v[i])
        parent_acc = ws.acceleration[par] if par >= 0 else model.base_acceleration
        _motion_cross(vel, s, tmp)
        for k in range(6):
            acc[k] = parent_acc[k] + s[k] * a[i] + tmp[k] * v[i]
        inertia = ws.body_inertia[i]
        _matvec6(inertia, acc, force)
        _matvec6(inertia, vel, momentum)
        _force_cross(vel, momentum, tmp)
        for k in range(6):
            force[k] += tmp[k]
    # Backward pass: joint torques, subtree forces accumulated into the parents.
    for i in range(n - 1, -1, -1):
        tau[i] = _dot6(ws.subspace[i], ws.force[i]) + model.armature[i] * a[i]
        par = model.parent[i]
        if par >= 0:
            for k in range(6):
                ws.force[par, k] += ws.force[i, k]


@_jit(inline="always")
def crba_passes(model, ws, mass_matrix):
    """CRBA on the kinematics in ws (after :func:`forward_kinematics`): the
    full symmetric M(q), armature on the diagonal."""
    n = model.parent.shape[0]
    # Backward pass: composite inertias of the subtrees.
    for i in range(n):
        for r in range(6):
            for c in range(6):
                ws.inertia[i, r, c] = ws.body_inertia[i, r, c]
    for i in range(n - 1, -1, -1):
        par = model.parent[i]
        if par >= 0:
            for r in range(6):
                for c in range(6):
                    ws.inertia[par, r, c] += ws.inertia[i, r, c]
    # M[i, j] = S_j^T (I^c_i S_i) for j = i and every ancestor j of i; zero elsewhere.
    mass_matrix[:, :] = 0.0
    force = ws.scratch[0]
    for i in range(n):
        _matvec6(ws.inertia[i], ws.subspace[i], force)
        mass_matrix[i, i] = _dot6(ws.subspace[i], force) + model.armature[i]
        j = model.parent[i]
        while j >= 0:
            mass_matrix[i, j] = _dot6(ws.subspace[j], force)
            mass_matrix[j, i] = mass_matrix[i, j]
            j = model.parent[j]


@_jit()
def rnea(model: RigidBody, q: np.ndarray, v: np.ndarray, a: np.ndarray, ws: Workspace, tau: np.ndarray) -> None:
    """Inverse dynamics, as pin.rnea: tau = M(q) a + h(q, v) + phi(q)."""
    forward_kinematics(model, q, ws)
    rnea_passes(model, v, a, ws, tau)


@_jit()
def nonlinear_effects(model: RigidBody, q: np.ndarray, v: np.ndarray, ws: Workspace, out: np.ndarray) -> None:
    """Bias forces h(q, v) + phi(q), as pin.nonLinearEffects."""
    forward_kinematics(model, q, ws)
    rnea_passes(model, v, ws.zeros, ws, out)


@_jit()
def generalized_gravity(model: RigidBody, q: np.ndarray, ws: Workspace, out: np.ndarray) -> None:
    """Gravity forces phi(q), as pin.computeGeneralizedGravity."""
    forward_kinematics(model, q, ws)
    rnea_passes(model, ws.zeros, ws.zeros, ws, out)


@_jit()
def mass_matrix(model: RigidBody, q: np.ndarray, ws: Workspace, out: np.ndarray) -> None:
    """Joint-space inertia matrix M(q) (full, symmetric, armature added), as pin.crba."""
    forward_kinematics(model, q, ws)
    crba_passes(model, ws, out)


@_jit(inline="always")
def aba_passes(model, v, tau, ws, qdd):
    """ABA on the kinematics in ws (after :func:`forward_kinematics`):
    qdd = M(q)^-1 (tau - h(q, v) - phi(q)), armature included."""
    n = model.parent.shape[0]
    tmp = ws.scratch[0]
    # Forward pass: velocities, bias accelerations, articulated inertias and bias forces.
    for i in range(n):
        s = ws.subspace[i]
        vel, bias = ws.velocity[i], ws.bias_acceleration[i]
        _body_velocity(model, ws, i, v[i])
        _motion_cross(vel, s, bias)
        for k in range(6):
            bias[k] *= v[i]
        body_inertia = ws.body_inertia[i]
        for r in range(6):
            for c in range(6):
                ws.inertia[i, r, c] = body_inertia[r, c]
        _matvec6(body_inertia, vel, tmp)
        _force_cross(vel, tmp, ws.force[i])
    # Backward pass: articulated inertias I^A and bias forces p^A, summed into the parents.
    for i in range(n - 1, -1, -1):
        s = ws.subspace[i]
        inertia, bias_force, u_vec = ws.inertia[i], ws.force[i], ws.joint_force[i]
        _matvec6(inertia, s, u_vec)
        d = _dot6(s, u_vec) + model.armature[i]
        u = tau[i] - _dot6(s, bias_force)
        ws.joint_inertia[i] = d
        ws.joint_torque[i] = u
        par = model.parent[i]
        if par >= 0:
            # p^a = p^A + I^A c + U (u - U^T c) / D ;  I^a = I^A - U U^T / D.
            inv_d = 1.0 / d
            bias = ws.bias_acceleration[i]
            _matvec6(inertia, bias, tmp)
            gain = (u - _dot6(u_vec, bias)) * inv_d
            for k in range(6):
                ws.force[par, k] += bias_force[k] + tmp[k] + u_vec[k] * gain
            for r in range(6):
                scaled = u_vec[r] * inv_d
                for c in range(6):
                    ws.inertia[par, r, c] += inertia[r, c] - scaled * u_vec[c]
    # Forward pass: joint and body accelerations.
    for i in range(n):
        s = ws.subspace[i]
        acc = ws.acceleration[i]
        par = model.parent[i]
        parent_acc = ws.acceleration[par] if par >= 0 else model.base_acceleration
        for k in range(6):
            acc[k] = parent_acc[k] + ws.bias_acceleration[i, k]
        qdd[i] = (ws.joint_torque[i] - _dot6(ws.joint_force[i], acc)) / ws.joint_inertia[i]
        for k in range(6):
            acc[k] += s[k] * qdd[i]


@_jit()
def aba(model: RigidBody, q: np.ndarray, v: np.ndarray, tau: np.ndarray, ws: Workspace, qdd: np.ndarray) -> None:
    """Forward dynamics by the articulated-body algorithm, as pin.aba (no damping).

    Solves M(q) qdd = tau - h(q, v) - phi(q) in O(n), M including the armature.
    """
    forward_kinematics(model, q, ws)
    aba_passes(model, v, tau, ws, qdd)


@_jit()
def damped_aba(model: RigidBody, q: np.ndarray, v: np.ndarray, tau: np.ndarray, ws: Workspace, qdd: np.ndarray) -> None:
    """Forward dynamics with viscous damping (underact's convention): as
    ``pin.aba(q, v, tau - damping * v)``."""
    for i in range(tau.shape[0]):
        ws.generalized[i] = tau[i] - model.damping[i] * v[i]
    forward_kinematics(model, q, ws)
    aba_passes(model, v, ws.generalized, ws, qdd)


@_jit()
def mass_and_bias(model: RigidBody, q: np.ndarray, v: np.ndarray, ws: Workspace, mass_matrix: np.ndarray,
                  bias: np.ndarray) -> None:
    """M(q) (as :func:`mass_matrix`) and h(q, v) + phi(q) (as
    :func:`nonlinear_effects`) from one kinematics pass, which stays in ws
    (for :func:`potential_energy`)."""
    forward_kinematics(model, q, ws)
    crba_passes(model, ws, mass_matrix)
    rnea_passes(model, v, ws.zeros, ws, bias)


@_jit(inline="always")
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
