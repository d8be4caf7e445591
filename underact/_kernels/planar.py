"""Rigid-body dynamics of planar trees compiled (numba), in 3-vectors.

Most underactuated robots move in one plane: the Acrobot, the Pendubot,
the gymnast, cart-poles and planar chains, every revolute axis parallel to
one world direction n and every prismatic axis orthogonal to it. Their
joint-space dynamics are then exactly those of planar rigid bodies: the
out-of-plane components of the motion are zero, and those of the forces
(torques about in-plane axes, forces along n) never reach a joint torque or
an in-plane component. So the recursions and entry points of
:mod:`~underact._kernels.dynamics` (the same world-frame formulation and
:class:`~underact._kernels.rigid_body.Workspace` as for a spatial body) run
a :class:`PlanarBody` on planar motions [vx; vy; omega], forces
[fx; fy; torque] and 3x3 inertias, with this module's algebra and
kinematics: about a quarter of the arithmetic of the spatial ones.

:func:`planar_body` reduces a :class:`~underact._kernels.rigid_body.RigidBody`
once: in the basis (e1, e2, n), body i's world rotation is Rot_n(phi_i)
R0_i, with R0_i its rotation at q = 0 and phi_i = phi_parent + sign_i q_i
for a revolute joint (sign_i = n . R0_i axis_i = +-1), phi_parent for a
prismatic one. Each body keeps its in-plane joint offset, prismatic
direction and centre of mass (in its frame at phi = 0), its mass and its
inertia about n through the centre of mass, n . R0_i I_i R0_i^T n. The
out-of-plane height of each centre of mass is constant; it enters only
the potential energy, as a constant.

In the Workspace, the planar kinematics use rotation[i, 0:2, 0] for (cos, sin) of
phi_i, translation[i, 0:2] for the joint origin in the plane, and the
leading 3 entries (3x3 blocks) of the other per-body buffers.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .dynamics import _OPTIONS, register_body
from .rigid_body import REVOLUTE, RigidBody, Workspace

__all__ = ["PlanarBody", "planar_body", "PLANAR_TOLERANCE"]


#: Largest deviation of a joint axis from the plane's (unit vectors) still taken as planar.
PLANAR_TOLERANCE = 1e-12


class PlanarBody(NamedTuple):
    """A planar tree of n one-degree-of-freedom joints in the basis (e1, e2, n) of
    its plane (built by :func:`planar_body`).

    Attributes
    ----------
    parent, kind, armature, damping
        As in :class:`~underact._kernels.rigid_body.RigidBody`.
    sign : numpy.ndarray
        (n,): +1 or -1, the revolute joint's axis along n or against it.
    offset : numpy.ndarray
        (n, 2): the joint origin from the parent's (m), in the parent's frame at phi = 0.
    direction : numpy.ndarray
        (n, 2): a prismatic joint's unit axis in its frame at phi = 0 (zero for a revolute joint).
    lever : numpy.ndarray
        (n, 2): the centre of mass from the joint origin (m), in the body's frame at phi = 0.
    mass : numpy.ndarray
        (n,): body masses (kg).
    inertia : numpy.ndarray
        (n,): inertia about n through the centre of mass (kg m^2).
    gravity : numpy.ndarray
        (2,): the in-plane gravity acceleration (m/s^2).
    base_acceleration : numpy.ndarray
        (3,): [-gravity; 0], where the recursions start.
    energy_offset : float
        The potential energy of the centres of mass' out-of-plane heights (J), a constant.
    """

    parent: np.ndarray
    kind: np.ndarray
    sign: np.ndarray
    offset: np.ndarray
    direction: np.ndarray
    lever: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    gravity: np.ndarray
    base_acceleration: np.ndarray
    energy_offset: float


def planar_body(body: RigidBody) -> PlanarBody | None:
    """The planar reduction of a model, or None when it does not move in one
    plane (a revolute axis off the first one's direction, or a prismatic
    axis off its plane, by more than :data:`PLANAR_TOLERANCE`; or no
    revolute joint).

    Parameters
    ----------
    body
        The model's arrays.

    Returns
    -------
    PlanarBody or None
    """
    n = body.parent.shape[0]
    rotation, origin = np.empty((n, 3, 3)), np.empty((n, 3))  # each body's world pose at q = 0
    parent_rotation = np.empty((n, 3, 3))
    for i in range(n):
        parent = body.parent[i]
        parent_rotation[i] = rotation[parent] if parent >= 0 else np.eye(3)
        origin[i] = (origin[parent] if parent >= 0 else 0.0) + parent_rotation[i] @ body.translation[i]
        rotation[i] = parent_rotation[i] @ body.rotation[i]
    axes = np.einsum("nij,nj->ni", rotation, body.axis)
    revolute = body.kind == REVOLUTE
    if not revolute.any():
        return None
    normal = axes[np.argmax(revolute)]
    along = axes @ normal
    sign = np.where(along >= 0.0, 1.0, -1.0)
    off_plane = np.where(revolute, np.linalg.norm(axes - sign[:, None] * normal, axis=1), np.abs(along))
    if np.any(off_plane > PLANAR_TOLERANCE):
        return None
    first = np.eye(3)[np.argmin(np.abs(normal))]
    first -= (first @ normal) * normal
    first /= np.linalg.norm(first)
    plane = np.stack([first, np.cross(normal, first)])  # (e1, e2), with n: right-handed
    lever = np.einsum("nij,nj->ni", rotation, body.lever)
    local_normal = np.einsum("nji,j->ni", rotation, normal)
    height = (origin + lever) @ normal
    gravity = plane @ body.gravity
    return PlanarBody(
        parent=body.parent, kind=body.kind, sign=np.where(revolute, sign, 0.0),
        offset=np.ascontiguousarray(np.einsum("nij,nj->ni", parent_rotation, body.translation) @ plane.T),
        direction=np.ascontiguousarray(np.where(revolute[:, None], 0.0, axes @ plane.T)),
        lever=np.ascontiguousarray(lever @ plane.T), mass=body.mass,
        inertia=np.einsum("ni,nij,nj->n", local_normal, body.inertia, local_normal),
        armature=body.armature, damping=body.damping, gravity=np.ascontiguousarray(gravity),
        base_acceleration=np.r_[-gravity, 0.0],
        energy_offset=float(-(body.mass * height).sum() * (body.gravity @ normal)))


# ---------------------------------------------------------------------------
# Planar algebra on 3-vectors [x; y; angular] and 3x3 inertias.
# ---------------------------------------------------------------------------
# Compiled functions that LLVM inlines, not numba (inline="always"): numba
# copied their IR into each of the recursions' call sites, which made the
# first compile of the gymnast's ABA and M, h + phi 15-17 s instead of 11 s
# and of the recipe's swing-up 52 s instead of 43 (means of four alternating
# runs on a noisy VM), and ran no faster (2026-12-24). The
# spatial algebra in rigid_body stays numba-inlined: left to LLVM, its
# 6-vector products ran ~20 % slower.


@numba.njit(**_OPTIONS)
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@numba.njit(**_OPTIONS)
def _matvec3(matrix, x, out):
    """out = matrix[:3, :3] @ x[:3]."""
    for r in range(3):
        out[r] = matrix[r, 0] * x[0] + matrix[r, 1] * x[1] + matrix[r, 2] * x[2]


@numba.njit(**_OPTIONS)
def _motion_cross(v, m, out):
    """out = v x m for planar motions (the spatial product's in-plane part)."""
    out[0] = v[1] * m[2] - v[2] * m[1]
    out[1] = v[2] * m[0] - v[0] * m[2]
    out[2] = 0.0


@numba.njit(**_OPTIONS)
def _force_cross(v, f, out):
    """out = v x* f for a planar motion and force."""
    out[0] = -v[2] * f[1]
    out[1] = v[2] * f[0]
    out[2] = v[0] * f[1] - v[1] * f[0]


@numba.njit(inline="always", **_OPTIONS)
def _centre_of_mass(model, ws, i):
    """The centre of mass of body i in the plane (after :func:`forward_kinematics`)."""
    c, s = ws.rotation[i, 0, 0], ws.rotation[i, 1, 0]
    lx, ly = model.lever[i, 0], model.lever[i, 1]
    return ws.translation[i, 0] + c * lx - s * ly, ws.translation[i, 1] + s * lx + c * ly


# ---------------------------------------------------------------------------
# Kinematics and energy (the recursions and entry points are in dynamics).
# ---------------------------------------------------------------------------


@numba.njit(inline="always", **_OPTIONS)
def forward_kinematics(model: PlanarBody, q: np.ndarray, ws: Workspace) -> None:
    """Forward pass: each body's orientation, joint origin, motion subspace
    and inertia (about the world origin) in the plane."""
    for i in range(model.parent.shape[0]):
        par = model.parent[i]
        if par >= 0:
            c0, s0 = ws.rotation[par, 0, 0], ws.rotation[par, 1, 0]
            x0, y0 = ws.translation[par, 0], ws.translation[par, 1]
        else:
            c0, s0, x0, y0 = 1.0, 0.0, 0.0, 0.0
        ox, oy = model.offset[i, 0], model.offset[i, 1]
        x, y = x0 + c0 * ox - s0 * oy, y0 + s0 * ox + c0 * oy
        subspace = ws.subspace[i]
        if model.kind[i] == REVOLUTE:
            sign = model.sign[i]
            cq, sq = np.cos(q[i]), sign * np.sin(q[i])
            c, s = c0 * cq - s0 * sq, s0 * cq + c0 * sq
            subspace[0], subspace[1], subspace[2] = sign * y, -sign * x, sign
        else:
            c, s = c0, s0
            dx, dy = model.direction[i, 0], model.direction[i, 1]
            ux, uy = c * dx - s * dy, s * dx + c * dy
            x, y = x + q[i] * ux, y + q[i] * uy
            subspace[0], subspace[1], subspace[2] = ux, uy, 0.0
        ws.rotation[i, 0, 0], ws.rotation[i, 1, 0] = c, s
        ws.translation[i, 0], ws.translation[i, 1] = x, y
        cx, cy = _centre_of_mass(model, ws, i)
        mass, inertia = model.mass[i], ws.body_inertia[i]
        inertia[0, 0], inertia[0, 1], inertia[0, 2] = mass, 0.0, -mass * cy
        inertia[1, 0], inertia[1, 1], inertia[1, 2] = 0.0, mass, mass * cx
        inertia[2, 0], inertia[2, 1] = -mass * cy, mass * cx
        inertia[2, 2] = model.inertia[i] + mass * (cx * cx + cy * cy)


@numba.njit(inline="always", **_OPTIONS)
def potential_energy(model: PlanarBody, ws: Workspace) -> float:
    """Gravitational potential energy of the kinematics in ``ws``, zero at
    the world origin, as ``pin.computePotentialEnergy``."""
    energy = model.energy_offset
    for i in range(model.parent.shape[0]):
        cx, cy = _centre_of_mass(model, ws, i)
        energy -= model.mass[i] * (model.gravity[0] * cx + model.gravity[1] * cy)
    return energy


register_body(PlanarBody, 3, _dot3, _matvec3, _motion_cross, _force_cross, forward_kinematics, potential_energy)
