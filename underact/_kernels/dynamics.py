"""Rigid-body dynamics (RNEA, CRBA, ABA and their entry points), written once
for every kind of body the compiled code runs.

A model reaches compiled code as a
:class:`~underact._kernels.rigid_body.RigidBody` (spatial vectors, any
tree) or, when it moves in one plane, as a
:class:`~underact._kernels.planar.PlanarBody` (3-vectors, about a quarter
of the arithmetic), and a planar chain of two revolute joints as a
:class:`~underact._kernels.two_link.TwoLinkBody` (closed-form equations
of motion, which :func:`register_kernels` takes as they are). Each
recursive kind brings its algebra and kinematics: the size
of its motion and force vectors (6 or 3), their inner product, the
inertia-vector product, the two cross products, its forward kinematics and
its potential energy. Its module registers them with :func:`register_body`,
which builds the recursions on that algebra (loops of constant length, the
algebra inlined, by numba or by LLVM) and makes them the overloads, for
that body type, of the stubs below. The entry points are compiled once per
kind of body, each one call with no dispatch at run time.

The recursions run on the kinematics ``forward_kinematics`` left in the
:class:`~underact._kernels.rigid_body.Workspace`, in world coordinates at
the world origin (Pinocchio's WORLD convention, so moving a quantity to the
parent body is a plain sum): ws.subspace (S_i) and ws.body_inertia (I_i),
the leading 6 or 3 entries of each. Gravity enters as a fictitious base
acceleration. Every entry point takes the body, the inputs (float64
arrays), a Workspace (one per thread) and the output buffer, which must not
alias an input; none allocates.
"""

from __future__ import annotations

import inspect

import numba
import numpy as np
from numba.extending import overload

__all__ = ["BODIES", "register_body", "register_kernels", "rnea", "nonlinear_effects", "generalized_gravity",
           "mass_matrix", "aba", "damped_aba", "mass_and_bias"]

# Compiled without numba's reference counting (``_nrt=False``): the kernels
# only take views of their argument arrays, but the atomic increments and
# decrements of views made in loops with branches (numba/numba#2350) doubled
# the time of ABA; it also guarantees at compile time that no kernel
# allocates. error_model="numpy" drops the zero-division checks.
_OPTIONS = {"cache": True, "error_model": "numpy", "_nrt": False}

#: Every kind of body the entry points run: the NamedTuple classes that the body
#: modules (rigid_body, planar, two_link) register.
BODIES: list[type] = []


def forward_kinematics(body, q, ws):
    """Stub: each body's pose, motion subspace and inertia into ws, at q."""


def potential_energy(body, ws):
    """Stub: the gravitational potential energy of the kinematics in ws,
    zero at the world origin, as ``pin.computePotentialEnergy``."""


def rnea_passes(body, v, a, ws, tau):
    """Stub: RNEA on the kinematics in ws: tau = M(q) a + h(q, v) + phi(q), armature included."""


def crba_passes(body, ws, mass_matrix):
    """Stub: CRBA on the kinematics in ws: the full symmetric M(q), armature on the diagonal."""


def aba_passes(body, v, tau, ws, qdd):
    """Stub: ABA on the kinematics in ws: qdd = M(q)^-1 (tau - h(q, v) - phi(q)), armature included."""


# numba inlines an njit(inline="always") function before typing and an
# overload after; a loop inlined the first way after a call inlined the
# second way lost its body (numba 0.68: a CRBA whose composite inertias
# stayed zero). So the stubs above are the only overloads, each inlined whole
# into an entry point below, and the recursions inside them are inlined the
# first way only; nothing here is inlined into code outside this module.
def register_body(body_class, size: int, dot, matvec, motion_cross, force_cross, kinematics, energy) -> None:
    """Make the stubs above, for bodies of ``body_class`` (a NamedTuple), the
    recursions on the given algebra (compiled kernels, inlined), its vectors
    having ``size`` entries, and its ``kinematics`` and ``energy`` kernels."""
    register_kernels(body_class, kinematics, energy, *_recursions(size, dot, matvec, motion_cross, force_cross))


def register_kernels(body_class, kinematics, energy, inverse_dynamics, inertia_matrix, forward_dynamics) -> None:
    """Make the stubs above, for bodies of ``body_class`` (a NamedTuple), the
    given compiled kernels (inlined), in the stubs' order; a body with
    equations of its own (closed forms) registers them here, not through
    :func:`register_body`'s recursions."""
    for stub, implementation in zip((forward_kinematics, potential_energy, rnea_passes, crba_passes, aba_passes),
                                    (kinematics, energy, inverse_dynamics, inertia_matrix, forward_dynamics)):
        overload(stub, inline="always", jit_options=_OPTIONS)(_for(body_class, implementation))
    BODIES.append(body_class)


def _for(body_class, implementation):
    """The typing of a stub's overload: ``implementation`` for a ``body_class``."""
    def typing(body, *args):
        return implementation.py_func if getattr(body, "instance_class", None) is body_class else None
    typing.__signature__ = inspect.signature(implementation.py_func)  # numba checks it against the implementation's
    return typing


def _recursions(size, dot, matvec, motion_cross, force_cross):
    """RNEA, CRBA and ABA on an algebra of ``size``-vectors (world frame)."""
    @numba.njit(inline="always", **_OPTIONS)
    def body_velocity(model, ws, i, joint_velocity):
        """ws.velocity[i] = the parent's velocity + S_i qdot_i."""
        vel, s, par = ws.velocity[i], ws.subspace[i], model.parent[i]
        for k in range(size):
            vel[k] = s[k] * joint_velocity
            if par >= 0:
                vel[k] += ws.velocity[par, k]

    @numba.njit(inline="always", **_OPTIONS)
    def rnea(model, v, a, ws, tau):
        n = model.parent.shape[0]
        tmp, momentum = ws.scratch[0], ws.scratch[1]
        # Forward pass: body velocities, accelerations and net forces.
        for i in range(n):
            s = ws.subspace[i]
            vel, acc, force = ws.velocity[i], ws.acceleration[i], ws.force[i]
            par = model.parent[i]
            body_velocity(model, ws, i, v[i])
            parent_acc = ws.acceleration[par] if par >= 0 else model.base_acceleration
            motion_cross(vel, s, tmp)
            for k in range(size):
                acc[k] = parent_acc[k] + s[k] * a[i] + tmp[k] * v[i]
            inertia = ws.body_inertia[i]
            matvec(inertia, acc, force)
            matvec(inertia, vel, momentum)
            force_cross(vel, momentum, tmp)
            for k in range(size):
                force[k] += tmp[k]
        # Backward pass: joint torques, subtree forces accumulated into the parents.
        for i in range(n - 1, -1, -1):
            tau[i] = dot(ws.subspace[i], ws.force[i]) + model.armature[i] * a[i]
            par = model.parent[i]
            if par >= 0:
                for k in range(size):
                    ws.force[par, k] += ws.force[i, k]

    @numba.njit(inline="always", **_OPTIONS)
    def crba(model, ws, mass_matrix):
        n = model.parent.shape[0]
        # Backward pass: composite inertias of the subtrees.
        for i in range(n):
            for r in range(size):
                for c in range(size):
                    ws.inertia[i, r, c] = ws.body_inertia[i, r, c]
        for i in range(n - 1, -1, -1):
            par = model.parent[i]
            if par >= 0:
                for r in range(size):
                    for c in range(size):
                        ws.inertia[par, r, c] += ws.inertia[i, r, c]
        # M[i, j] = S_j^T (I^c_i S_i) for j = i and every ancestor j of i; zero elsewhere.
        mass_matrix[:, :] = 0.0
        force = ws.scratch[0]
        for i in range(n):
            matvec(ws.inertia[i], ws.subspace[i], force)
            mass_matrix[i, i] = dot(ws.subspace[i], force) + model.armature[i]
            j = model.parent[i]
            while j >= 0:
                mass_matrix[i, j] = dot(ws.subspace[j], force)
                mass_matrix[j, i] = mass_matrix[i, j]
                j = model.parent[j]

    @numba.njit(inline="always", **_OPTIONS)
    def aba(model, v, tau, ws, qdd):
        n = model.parent.shape[0]
        tmp = ws.scratch[0]
        # Forward pass: velocities, bias accelerations, articulated inertias and bias forces.
        for i in range(n):
            s = ws.subspace[i]
            vel, bias = ws.velocity[i], ws.bias_acceleration[i]
            body_velocity(model, ws, i, v[i])
            motion_cross(vel, s, bias)
            for k in range(size):
                bias[k] *= v[i]
            body_inertia = ws.body_inertia[i]
            for r in range(size):
                for c in range(size):
                    ws.inertia[i, r, c] = body_inertia[r, c]
            matvec(body_inertia, vel, tmp)
            force_cross(vel, tmp, ws.force[i])
        # Backward pass: articulated inertias I^A and bias forces p^A, summed into the parents.
        for i in range(n - 1, -1, -1):
            s = ws.subspace[i]
            inertia, bias_force, u_vec = ws.inertia[i], ws.force[i], ws.joint_force[i]
            matvec(inertia, s, u_vec)
            d = dot(s, u_vec) + model.armature[i]
            u = tau[i] - dot(s, bias_force)
            ws.joint_inertia[i] = d
            ws.joint_torque[i] = u
            par = model.parent[i]
            if par >= 0:
                # p^a = p^A + I^A c + U (u - U^T c) / D ;  I^a = I^A - U U^T / D.
                inv_d = 1.0 / d
                bias = ws.bias_acceleration[i]
                matvec(inertia, bias, tmp)
                gain = (u - dot(u_vec, bias)) * inv_d
                for k in range(size):
                    ws.force[par, k] += bias_force[k] + tmp[k] + u_vec[k] * gain
                for r in range(size):
                    scaled = u_vec[r] * inv_d
                    for c in range(size):
                        ws.inertia[par, r, c] += inertia[r, c] - scaled * u_vec[c]
        # Forward pass: joint and body accelerations.
        for i in range(n):
            s = ws.subspace[i]
            acc = ws.acceleration[i]
            par = model.parent[i]
            parent_acc = ws.acceleration[par] if par >= 0 else model.base_acceleration
            for k in range(size):
                acc[k] = parent_acc[k] + ws.bias_acceleration[i, k]
            qdd[i] = (ws.joint_torque[i] - dot(ws.joint_force[i], acc)) / ws.joint_inertia[i]
            for k in range(size):
                acc[k] += s[k] * qdd[i]

    return rnea, crba, aba


# -- entry points -------------------------------------------------------------
# Not inlined into their callers by numba: numba passes each of a body's and
# a workspace's arrays field by field, about 0.13-0.2 us a call, but inlining
# them into every program made the first compile of a swing-up 74 s instead
# of 39 s (planar kernels) and ran no faster. The two-link closed form's
# entry points are small enough that LLVM inlines them itself.


@numba.njit(**_OPTIONS)
def rnea(model, q: np.ndarray, v: np.ndarray, a: np.ndarray, ws, tau: np.ndarray) -> None:
    """Inverse dynamics, as pin.rnea: tau = M(q) a + h(q, v) + phi(q)."""
    forward_kinematics(model, q, ws)
    rnea_passes(model, v, a, ws, tau)


@numba.njit(**_OPTIONS)
def nonlinear_effects(model, q: np.ndarray, v: np.ndarray, ws, out: np.ndarray) -> None:
    """Bias forces h(q, v) + phi(q), as pin.nonLinearEffects."""
    forward_kinematics(model, q, ws)
    rnea_passes(model, v, ws.zeros, ws, out)


@numba.njit(**_OPTIONS)
def generalized_gravity(model, q: np.ndarray, ws, out: np.ndarray) -> None:
    """Gravity forces phi(q), as pin.computeGeneralizedGravity."""
    forward_kinematics(model, q, ws)
    rnea_passes(model, ws.zeros, ws.zeros, ws, out)


@numba.njit(**_OPTIONS)
def mass_matrix(model, q: np.ndarray, ws, out: np.ndarray) -> None:
    """Joint-space inertia matrix M(q) (full, symmetric, armature added), as pin.crba."""
    forward_kinematics(model, q, ws)
    crba_passes(model, ws, out)


@numba.njit(**_OPTIONS)
def aba(model, q: np.ndarray, v: np.ndarray, tau: np.ndarray, ws, qdd: np.ndarray) -> None:
    """Forward dynamics by the articulated-body algorithm, as pin.aba (no damping).

    Solves M(q) qdd = tau - h(q, v) - phi(q) in O(n), M including the armature.
    """
    forward_kinematics(model, q, ws)
    aba_passes(model, v, tau, ws, qdd)


@numba.njit(**_OPTIONS)
def damped_aba(model, q: np.ndarray, v: np.ndarray, tau: np.ndarray, ws, qdd: np.ndarray) -> None:
    """Forward dynamics with viscous damping (underact's convention): as
    ``pin.aba(q, v, tau - damping * v)``."""
    for i in range(tau.shape[0]):
        ws.generalized[i] = tau[i] - model.damping[i] * v[i]
    forward_kinematics(model, q, ws)
    aba_passes(model, v, ws.generalized, ws, qdd)


@numba.njit(**_OPTIONS)
def mass_and_bias(model, q: np.ndarray, v: np.ndarray, ws, mass_matrix: np.ndarray, bias: np.ndarray) -> float:
    """M(q) (as :func:`mass_matrix`) and h(q, v) + phi(q) (as
    :func:`nonlinear_effects`) from one kinematics pass; returns the
    potential energy at q (as ``pin.computePotentialEnergy``), which the
    energy-based laws need with them."""
    forward_kinematics(model, q, ws)
    crba_passes(model, ws, mass_matrix)
    rnea_passes(model, v, ws.zeros, ws, bias)
    return potential_energy(model, ws)
