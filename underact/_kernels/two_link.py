"""Closed-form dynamics of a planar chain of two revolute joints, compiled (numba).

The Acrobot, the Pendubot and RealAIGym's double pendulum are such chains,
and the studies run them thousands of times. Their equations of motion fit
in a few lines (the paper's eqs. (51)-(52) for the classic Acrobot), a
fraction of the planar recursions' arithmetic, small enough for LLVM to
inline each entry point into its caller instead of passing the model and
its Workspace member by member at every call.

:func:`two_link_body` reduces a :class:`~underact._kernels.planar.PlanarBody`
of that shape once. With body i at the plane angle phi_i (phi_0 = s_0 q_0,
phi_1 = phi_0 + s_1 q_1, s_i = +-1 the axis along the plane's normal or
against it), theta = phi_1 - phi_0 = s_1 q_1, the elbow e (the second
joint's origin from the first's) and the centres of mass c_i (from body
i's joint), both in the plane's basis at phi = 0 as the PlanarBody keeps
them, masses m_i and inertias I_i about the centres, the kinetic energy is

    T = 1/2 (a w_0^2 + b w_1^2) + d(theta) w_0 w_1,    w_i = dphi_i/dt,

with a = I_0 + m_0 |c_0|^2 + m_1 |e|^2, b = I_1 + m_1 |c_1|^2 and
d(theta) = m_1 (e . Rot(theta) c_1) = d_c cos(theta) - d_s sin(theta),
d_c = m_1 e . c_1, d_s = m_1 e x c_1. In the angles phi, Lagrange's
equations give the velocity terms (d' w_1^2, -d' w_0^2), d' = dd/dtheta,
and gravity's -g . d(Rot(phi_0) u_0 + Rot(phi_1) u_1)/dphi_i, with the
first moments u_0 = m_0 c_0 + m_1 e and u_1 = m_1 c_1. Since w = J qdot
with J = [[s_0, 0], [s_0, s_1]], M = J^T [[a, d], [d, b]] J + armature and
h + phi = J^T (the terms in phi).

:func:`forward_kinematics` leaves each body's (cos, sin) of phi_i in
``ws.rotation[i, 0:2, 0]`` (as the planar kinematics do) and
[M00, M01, M11, d', g_0, g_1] in ``ws.scratch[0]`` (g_i: gravity's term in
phi_i), from which the other kernels read.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from .dynamics import _OPTIONS, register_kernels
from .planar import PlanarBody
from .rigid_body import REVOLUTE, Workspace

__all__ = ["TwoLinkBody", "two_link_body"]


class TwoLinkBody(NamedTuple):
    """A planar chain of two revolute joints in the basis (e1, e2, n) of its
    plane, in closed form (built by :func:`two_link_body`).

    Attributes
    ----------
    parent
        (2,): [-1, 0], as in :class:`~underact._kernels.rigid_body.RigidBody`
        (its length sizes the Workspace).
    armature, damping
        As in :class:`~underact._kernels.rigid_body.RigidBody`: (2,).
    sign : numpy.ndarray
        (2,): s_i, +1 or -1, the joint's axis along n or against it.
    inertia_terms : numpy.ndarray
        (4,): a, b, d_c, d_s (kg m^2), the kinetic energy's coefficients.
    moment : numpy.ndarray
        (2, 2): the first moments u_0, u_1 (kg m), in the plane's basis at phi = 0.
    gravity : numpy.ndarray
        (2,): the in-plane gravity acceleration (m/s^2).
    energy_offset : float
        The constant part of the potential energy (J): that of the centres
        of mass' out-of-plane heights and of the total mass at the first
        joint's origin.
    """

    parent: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    sign: np.ndarray
    inertia_terms: np.ndarray
    moment: np.ndarray
    gravity: np.ndarray
    energy_offset: float


def two_link_body(planar: PlanarBody) -> TwoLinkBody | None:
    """The closed form of a planar model, or None when it is not a chain of
    two revolute joints.

    Parameters
    ----------
    planar
        The model's planar reduction.

    Returns
    -------
    TwoLinkBody or None
    """
    if planar.parent.shape[0] != 2 or planar.parent[1] != 0 or np.any(planar.kind != REVOLUTE):
        return None
    (m0, m1), (c0, c1), elbow = planar.mass, planar.lever, planar.offset[1]
    inertia_terms = np.array([planar.inertia[0] + m0 * c0 @ c0 + m1 * elbow @ elbow,
                              planar.inertia[1] + m1 * c1 @ c1,
                              m1 * elbow @ c1,
                              m1 * (elbow[0] * c1[1] - elbow[1] * c1[0])])
    return TwoLinkBody(
        parent=planar.parent, armature=planar.armature, damping=planar.damping,
        sign=planar.sign, inertia_terms=inertia_terms, moment=np.stack([m0 * c0 + m1 * elbow, m1 * c1]),
        gravity=planar.gravity,
        energy_offset=float(planar.energy_offset - (m0 + m1) * planar.gravity @ planar.offset[0]))


@numba.njit(inline="always", **_OPTIONS)
def _first_moment(model, ws, i):
    """Rot(phi_i) u_i, body i's first moment in the plane at its angle (after the kinematics)."""
    c, s = ws.rotation[i, 0, 0], ws.rotation[i, 1, 0]
    ux, uy = model.moment[i, 0], model.moment[i, 1]
    return c * ux - s * uy, s * ux + c * uy


@numba.njit(inline="always", **_OPTIONS)
def _gravity_term(model, ws, i):
    """-g . d(Rot(phi_i) u_i)/dphi_i, the derivative turning Rot(phi_i) u_i by a right angle."""
    x, y = _first_moment(model, ws, i)
    return model.gravity[0] * y - model.gravity[1] * x


@numba.njit(inline="always", **_OPTIONS)
def forward_kinematics(model: TwoLinkBody, q: np.ndarray, ws: Workspace) -> None:
    """Both bodies' orientations, M and the terms in phi of d' and gravity."""
    s0, s1 = model.sign[0], model.sign[1]
    c0, sn0 = np.cos(q[0]), s0 * np.sin(q[0])
    ct, st = np.cos(q[1]), s1 * np.sin(q[1])
    ws.rotation[0, 0, 0], ws.rotation[0, 1, 0] = c0, sn0
    ws.rotation[1, 0, 0], ws.rotation[1, 1, 0] = c0 * ct - sn0 * st, sn0 * ct + c0 * st
    a, b, dc, ds = model.inertia_terms[0], model.inertia_terms[1], model.inertia_terms[2], model.inertia_terms[3]
    d = dc * ct - ds * st
    terms = ws.scratch[0]
    terms[0] = a + b + 2.0 * d + model.armature[0]
    terms[1] = s0 * s1 * (b + d)
    terms[2] = b + model.armature[1]
    terms[3] = -dc * st - ds * ct
    terms[4] = _gravity_term(model, ws, 0)
    terms[5] = _gravity_term(model, ws, 1)


@numba.njit(inline="always", **_OPTIONS)
def _bias(model, v, terms):
    """h + phi at the velocities v: J^T (the velocity and gravity terms in phi)."""
    s0, s1 = model.sign[0], model.sign[1]
    w0 = s0 * v[0]
    w1 = w0 + s1 * v[1]
    second = -terms[3] * w0 * w0 + terms[5]  # the terms of phi_1's equation
    return s0 * (terms[3] * w1 * w1 + terms[4] + second), s1 * second


@numba.njit(inline="always", **_OPTIONS)
def potential_energy(model: TwoLinkBody, ws: Workspace) -> float:
    """Gravitational potential energy of the kinematics in ``ws``, zero at
    the world origin, as ``pin.computePotentialEnergy``."""
    energy = model.energy_offset
    for i in range(2):
        x, y = _first_moment(model, ws, i)
        energy -= model.gravity[0] * x + model.gravity[1] * y
    return energy


@numba.njit(inline="always", **_OPTIONS)
def rnea(model: TwoLinkBody, v: np.ndarray, a: np.ndarray, ws: Workspace, tau: np.ndarray) -> None:
    """tau = M a + h + phi."""
    terms = ws.scratch[0]
    h0, h1 = _bias(model, v, terms)
    tau[0] = terms[0] * a[0] + terms[1] * a[1] + h0
    tau[1] = terms[1] * a[0] + terms[2] * a[1] + h1


@numba.njit(inline="always", **_OPTIONS)
def crba(model: TwoLinkBody, ws: Workspace, mass_matrix: np.ndarray) -> None:
    """M, armature on the diagonal."""
    terms = ws.scratch[0]
    mass_matrix[0, 0], mass_matrix[1, 1] = terms[0], terms[2]
    mass_matrix[0, 1] = mass_matrix[1, 0] = terms[1]


@numba.njit(inline="always", **_OPTIONS)
def aba(model: TwoLinkBody, v: np.ndarray, tau: np.ndarray, ws: Workspace, qdd: np.ndarray) -> None:
    """qdd = M^-1 (tau - h - phi), by Cramer's rule."""
    terms = ws.scratch[0]
    h0, h1 = _bias(model, v, terms)
    r0, r1 = tau[0] - h0, tau[1] - h1
    det = terms[0] * terms[2] - terms[1] * terms[1]
    qdd[0] = (terms[2] * r0 - terms[1] * r1) / det
    qdd[1] = (terms[0] * r1 - terms[1] * r0) / det


register_kernels(TwoLinkBody, forward_kinematics, potential_energy, rnea, crba, aba)
