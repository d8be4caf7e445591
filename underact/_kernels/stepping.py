"""A plant's RK4 step in compiled code, from Python in one crossing.

A *plant* is the forward dynamics of a simulated robot as a named tuple of
arrays: a body of :data:`~underact._kernels.dynamics.BODIES` (any
underact System, as :meth:`~underact.System.compiled_body` gives it: ABA
with the URDF's damping) or a :class:`DoublePendulum`
(RealAIGym's equations of motion). :func:`plant_accelerations` is one
overloaded function whose implementation numba picks from the plant's
type, as :func:`~underact._kernels.programs.control` does for controllers;
:func:`rk4_steps` integrates with it, in the compiled closed loop and in
a :class:`Stepper`.

A :class:`Stepper` holds a plant with its buffers inside one numba
structref (as :mod:`~underact._kernels.handle` does for a controller), so
that the Python simulation loop and the model-based estimators take a whole
RK4 step, all four stages, in one compiled call instead of four Pinocchio
calls and the Python arithmetic between them.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import types
from numba.experimental import structref
from numba.extending import overload

from .double_pendulum import double_pendulum_kernel
from .dynamics import _OPTIONS, BODIES, damped_aba
from .integrators import rk4_combine, rk4_stage
from .linalg import cholesky_in_place, cholesky_solve_in_place
from .rigid_body import new_workspace

__all__ = ["DoublePendulum", "Stepper", "plant_accelerations", "accelerations_from_terms", "rk4_steps",
           "new_stepper", "step", "vector_step"]


class DoublePendulum(NamedTuple):
    """RealAIGym's double pendulum plant: its 14 parameters
    (m1, m2, l1, r1, r2, I1, I2, g, Ir, gr, b1, b2, cf1, cf2), as
    :func:`~underact._kernels.double_pendulum.double_pendulum_accelerations`
    takes them; angles are the joint positions (rad)."""

    parameters: np.ndarray


def plant_accelerations(plant, active, q, v, tau, full, ws, out):
    """Stub of the plants' compiled forward dynamics: qdd at (q, v) under
    the active torques ``tau`` (m,) on joints ``active`` into ``out`` (n,);
    ``full`` (n,) and ``ws`` (a rigid-body Workspace) are buffers."""


# Inlined into rk4_steps: a call would pass the plant and the Workspace
# member by member four times a step, only to call the dynamics' entry point.
@overload(plant_accelerations, inline="always", jit_options=_OPTIONS)
def _plant_accelerations(plant, active, q, v, tau, full, ws, out):
    kind = getattr(plant, "instance_class", None)
    if kind in BODIES:
        def rigid_body(plant, active, q, v, tau, full, ws, out):
            _full_torque(active, tau, full)
            damped_aba(plant, q, v, full, ws, out)
        return rigid_body
    if kind is DoublePendulum:
        def double_pendulum(plant, active, q, v, tau, full, ws, out):
            _full_torque(active, tau, full)
            double_pendulum_kernel(plant.parameters, np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1]), v,
                                   full, out)
        return double_pendulum
    return None


@numba.njit(inline="always", **_OPTIONS)
def _full_torque(active, tau, full):
    for i in range(full.size):
        full[i] = 0.0
    for i in range(active.size):
        full[active[i]] = tau[i]


@numba.njit(inline="always", **_OPTIONS)
def accelerations_from_terms(M, bias, active, tau, factor, out):
    """qdd = M^-1 (tau - bias) into ``out`` (n,), from the mass matrix M
    (n, n) and the bias h + phi + damping (n,) already computed at the
    state, with ``tau`` (m,) on joints ``active``: eq. (1) solved by a
    Cholesky factor in ``factor`` (n, n), which costs far less than ABA
    when M is at hand."""
    for i in range(out.size):
        out[i] = -bias[i]
        for j in range(i + 1):
            factor[i, j] = M[i, j]
    for i in range(active.size):
        out[active[i]] += tau[i]
    cholesky_in_place(factor)
    cholesky_solve_in_place(factor, out)


@numba.njit(inline="always", **_OPTIONS)
def rk4_steps(plant, active, q, v, tau, h, substeps, stages, states, ws, first_known=False):
    """``substeps`` classical RK4 steps of length h with ``tau`` held, (q,
    v) updated in place; ``stages`` (5, n) and ``states`` (6, n) are buffers.
    With ``first_known``, ``stages[1]`` already holds the accelerations at
    (q, v), the first substep's first stage. Returns whether the state
    stayed finite (it stops at the first step that is not)."""
    full, a1, a2, a3, a4 = stages[0], stages[1], stages[2], stages[3], stages[4]
    q2, v2, q3, v3, q4, v4 = states[0], states[1], states[2], states[3], states[4], states[5]
    for substep in range(substeps):
        if substep > 0 or not first_known:
            plant_accelerations(plant, active, q, v, tau, full, ws, a1)
        rk4_stage(q, v, v, a1, 0.5 * h, q2, v2)
        plant_accelerations(plant, active, q2, v2, tau, full, ws, a2)
        rk4_stage(q, v, v2, a2, 0.5 * h, q3, v3)
        plant_accelerations(plant, active, q3, v3, tau, full, ws, a3)
        rk4_stage(q, v, v3, a3, h, q4, v4)
        plant_accelerations(plant, active, q4, v4, tau, full, ws, a4)
        if not rk4_combine(q, v, v2, v3, v4, a1, a2, a3, a4, h, q, v):
            return False
    return True


@structref.register
class StepperType(types.StructRef):
    """The numba type of a :class:`Stepper`: a plant, its active joints and buffers."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


class Stepper(structref.StructRefProxy):
    """A plant and its RK4 buffers, held by compiled code (built by
    :func:`new_stepper`; Python sees only the pointer)."""

    def __new__(cls, plant, active, stages, states, ws):
        return structref.StructRefProxy.__new__(cls, plant, active, stages, states, ws)


structref.define_proxy(Stepper, StepperType, ["plant", "active", "stages", "states", "ws"])


@numba.njit(cache=True)
def new_stepper(plant, active, n):
    """A :class:`Stepper` of ``plant`` (n joints, ``active`` the active ones' indices)."""
    return Stepper(plant, active, np.zeros((5, n)), np.zeros((6, n)), new_workspace(n))


@numba.njit(cache=True, error_model="numpy")
def step(stepper, q, v, tau, h, substeps, q_next, v_next):
    """``substeps`` RK4 steps of length h from (q, v) with ``tau`` held, the
    result into (q_next, v_next) (Python's arrays: numba's own carry a dtype
    that is not numpy's float64 instance, which the controllers' fast check
    of their input refuses); whether it is finite."""
    for i in range(q.size):
        q_next[i] = q[i]
        v_next[i] = v[i]
    return rk4_steps(stepper.plant, stepper.active, q_next, v_next, tau, h, substeps, stepper.stages,
                     stepper.states, stepper.ws)


def vector_step(stepper: Stepper):
    """:func:`step` compiled for ``stepper`` with C-contiguous float
    vectors, as the compiled function itself (it skips the dispatcher's
    type resolution; it does not check the arguments' types)."""
    vector = types.float64[::1]
    return step.compile((numba.typeof(stepper), vector, vector, vector, types.float64, types.int64, vector, vector))
