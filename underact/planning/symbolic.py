"""The dynamics of a system as CasADi expressions, for the trajectory optimizer.

Built from the model's own arrays (:func:`underact.model.tree.kinematic_tree`,
the same data the compiled kernels use) by the textbook recursions written
with CasADi operations, so they hold for any tree of revolute, continuous
and prismatic joints about any axis, in underact's minimal coordinates (one
angle per continuous joint):

* :func:`rnea`: inverse dynamics ``M(q) a + h(q, v) + phi(q)`` (recursive Newton-Euler);
* :func:`crba`: ``M(q)``, armature on the diagonal (composite rigid bodies);
* :func:`aba`: forward dynamics ``M(q)^-1 (tau - h - phi)`` (articulated bodies).

A motion or force is a pair ``(linear, angular)`` of 3-vectors in a body's
joint frame; ``placement * joint(q_i)`` maps frame i to its parent's.
Why CasADi expressions of our own rather than adam-robotics: they come from
the ``pin.Model`` that the rest of underact uses (any URDF that loads, any
gravity, the armature and damping), with no second URDF parser that
refuses legal files (adam crashes on a joint without ``<origin>``) and no
gravity constant of its own (adam's is 9.80665). ``tests/planning`` checks
them against Pinocchio to 1e-10.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..model.system import System
from ..model.tree import PRISMATIC, KinematicTree, kinematic_tree

__all__ = ["SymbolicDynamics", "symbolic_dynamics", "rnea", "crba", "aba"]


def _skew(a):
    return ca.vertcat(ca.horzcat(0, -a[2], a[1]), ca.horzcat(a[2], 0, -a[0]), ca.horzcat(-a[1], a[0], 0))


def _placement(tree: KinematicTree, i: int, qi):
    """(R, p) of joint i's frame in its parent's at angle or displacement ``qi``."""
    R0, p0, axis = ca.DM(tree.rotation[i]), ca.DM(tree.translation[i]), ca.DM(tree.axis[i])
    if tree.kind[i] == PRISMATIC:
        return R0, p0 + R0 @ (axis * qi)
    K = _skew(axis)
    return R0 @ (ca.DM.eye(3) + ca.sin(qi) * K + (1 - ca.cos(qi)) * (K @ K)), p0


def _subspace(tree: KinematicTree, i: int) -> np.ndarray:
    """The motion subspace S (6,) of joint i in its frame."""
    zero = np.zeros(3)
    return np.r_[tree.axis[i], zero] if tree.kind[i] == PRISMATIC else np.r_[zero, tree.axis[i]]


def _transform(R, p):
    """The 6x6 matrix taking a motion from the parent's frame to the child's
    (its transpose takes a force from the child's frame to the parent's)."""
    Rt = R.T
    return ca.vertcat(ca.horzcat(Rt, -Rt @ _skew(p)), ca.horzcat(ca.DM.zeros(3, 3), Rt))


def _spatial_inertia(tree: KinematicTree, i: int) -> np.ndarray:
    """The 6x6 spatial inertia of body i in its frame (linear, angular)."""
    m, c = tree.mass[i], tree.lever[i]
    C = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    return np.block([[m * np.eye(3), -m * C], [m * C, tree.inertia[i] - m * C @ C]])


def _cross_motion(v, m):
    """v x m for 6-vector motions."""
    return ca.vertcat(ca.cross(v[3:], m[:3]) + ca.cross(v[:3], m[3:]), ca.cross(v[3:], m[3:]))


def _cross_force(v, f):
    """v x* f: a motion acting on a force."""
    return ca.vertcat(ca.cross(v[3:], f[:3]), ca.cross(v[3:], f[3:]) + ca.cross(v[:3], f[:3]))


def _base_acceleration(tree: KinematicTree, gravity: bool):
    """Gravity as a fictitious upward acceleration of the world, [-g; 0]."""
    return ca.DM(np.r_[-tree.gravity, np.zeros(3)] if gravity else np.zeros(6))


def rnea(tree: KinematicTree, q, v, a, gravity: bool = True):
    """Inverse dynamics ``M(q) a + h(q, v) [+ phi(q)]``, armature included.

    Parameters
    ----------
    tree
        The model's arrays.
    q, v, a
        Symbolic (or numeric) positions, velocities, accelerations (n,).
    gravity
        Whether to include phi(q).

    Returns
    -------
    casadi expression
        The generalized forces (n,).
    """
    n = tree.n
    velocity, acceleration, force, frames = [None] * n, [None] * n, [None] * n, [None] * n
    for i in range(n):
        X = _transform(*_placement(tree, i, q[i]))
        S = ca.DM(_subspace(tree, i))
        v_parent = ca.DM.zeros(6) if tree.parent[i] < 0 else velocity[tree.parent[i]]
        a_parent = _base_acceleration(tree, gravity) if tree.parent[i] < 0 else acceleration[tree.parent[i]]
        velocity[i] = X @ v_parent + S * v[i]
        acceleration[i] = X @ a_parent + S * a[i] + _cross_motion(velocity[i], S * v[i])
        inertia = ca.DM(_spatial_inertia(tree, i))
        force[i] = inertia @ acceleration[i] + _cross_force(velocity[i], inertia @ velocity[i])
        frames[i] = X
    tau = [None] * n
    for i in reversed(range(n)):
        tau[i] = ca.dot(ca.DM(_subspace(tree, i)), force[i]) + tree.armature[i] * a[i]
        if tree.parent[i] >= 0:
            force[tree.parent[i]] = force[tree.parent[i]] + frames[i].T @ force[i]
    return ca.vertcat(*tau)


def crba(tree: KinematicTree, q):
    """The mass matrix ``M(q)``, symmetric, armature on the diagonal.

    Parameters
    ----------
    tree
        The model's arrays.
    q
        Symbolic (or numeric) positions (n,).

    Returns
    -------
    casadi expression
        M (n, n).
    """
    n = tree.n
    X = [_transform(*_placement(tree, i, q[i])) for i in range(n)]
    composite = [ca.DM(_spatial_inertia(tree, i)) for i in range(n)]
    M = [[0.0] * n for _ in range(n)]
    for i in reversed(range(n)):
        if tree.parent[i] >= 0:
            composite[tree.parent[i]] = composite[tree.parent[i]] + X[i].T @ composite[i] @ X[i]
        F = composite[i] @ ca.DM(_subspace(tree, i))
        M[i][i] = ca.dot(ca.DM(_subspace(tree, i)), F) + tree.armature[i]
        k = i
        while tree.parent[k] >= 0:
            F = X[k].T @ F
            k = tree.parent[k]
            M[k][i] = M[i][k] = ca.dot(ca.DM(_subspace(tree, k)), F)
    return ca.vertcat(*[ca.horzcat(*row) for row in M])


def aba(tree: KinematicTree, q, v, tau):
    """Forward dynamics ``M(q)^-1 (tau - h(q, v) - phi(q))``, armature included.

    Parameters
    ----------
    tree
        The model's arrays.
    q, v, tau
        Symbolic (or numeric) positions, velocities and generalized forces (n,).

    Returns
    -------
    casadi expression
        The accelerations (n,).
    """
    n = tree.n
    X, S, c, IA, pA, velocity = [None] * n, [None] * n, [None] * n, [None] * n, [None] * n, [None] * n
    for i in range(n):
        X[i] = _transform(*_placement(tree, i, q[i]))
        S[i] = ca.DM(_subspace(tree, i))
        joint_velocity = S[i] * v[i]
        velocity[i] = (0 if tree.parent[i] < 0 else X[i] @ velocity[tree.parent[i]]) + joint_velocity
        c[i] = _cross_motion(velocity[i], joint_velocity)
        IA[i] = ca.DM(_spatial_inertia(tree, i))
        pA[i] = _cross_force(velocity[i], IA[i] @ velocity[i])
    U, D, u = [None] * n, [None] * n, [None] * n
    for i in reversed(range(n)):
        U[i] = IA[i] @ S[i]
        D[i] = ca.dot(S[i], U[i]) + tree.armature[i]
        u[i] = tau[i] - ca.dot(S[i], pA[i])
        if tree.parent[i] >= 0:
            articulated = IA[i] - (U[i] @ U[i].T) / D[i]
            bias = pA[i] + articulated @ c[i] + U[i] * (u[i] / D[i])
            IA[tree.parent[i]] = IA[tree.parent[i]] + X[i].T @ articulated @ X[i]
            pA[tree.parent[i]] = pA[tree.parent[i]] + X[i].T @ bias
    acceleration, qdd = [None] * n, [None] * n
    for i in range(n):
        a_parent = _base_acceleration(tree, True) if tree.parent[i] < 0 else acceleration[tree.parent[i]]
        a = X[i] @ a_parent + c[i]
        qdd[i] = (u[i] - ca.dot(U[i], a)) / D[i]
        acceleration[i] = a + S[i] * qdd[i]
    return ca.vertcat(*qdd)


@dataclass(frozen=True)
class SymbolicDynamics:
    """CasADi functions of a system's dynamics in minimal coordinates.

    Attributes
    ----------
    system : System
        The system they were built from.
    mass_matrix : casadi.Function
        ``q -> M(q)``.
    bias : casadi.Function
        ``(q, v) -> h(q, v) + phi(q)``, viscous damping included.
    gravity : casadi.Function
        ``q -> phi(q)``.
    forward : casadi.Function
        ``(q, v, tau) -> qdd``: ABA on ``tau - damping v`` (tau: all n joints).
    """

    system: System
    mass_matrix: ca.Function
    bias: ca.Function
    gravity: ca.Function
    forward: ca.Function


def symbolic_dynamics(system: System) -> SymbolicDynamics:
    """Build the :class:`SymbolicDynamics` (SX functions) of ``system``.

    Parameters
    ----------
    system
        The system.

    Returns
    -------
    SymbolicDynamics
    """
    tree = kinematic_tree(system.model)
    n = tree.n
    q, v, tau = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("tau", n)
    damping, zero = ca.DM(tree.damping), ca.SX.zeros(n)
    return SymbolicDynamics(
        system,
        mass_matrix=ca.Function("M", [q], [crba(tree, q)], ["q"], ["M"]),
        bias=ca.Function("bias", [q, v], [rnea(tree, q, v, zero) + damping * v], ["q", "v"], ["bias"]),
        gravity=ca.Function("gravity", [q], [rnea(tree, q, zero, zero)], ["q"], ["phi"]),
        forward=ca.Function("forward", [q, v, tau], [aba(tree, q, v, tau - damping * v)], ["q", "v", "tau"],
                            ["qdd"]),
    )
