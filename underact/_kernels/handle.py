"""One compiled crossing per controller call from Python.

Passing a program (a named tuple of some 70 arrays) to a compiled function
from Python costs numba an unboxing of every array, about 16 us, several
times the law itself. A :class:`Handle` instead holds the program with its
work buffers inside one numba structref, built once, which crosses into
compiled code as a single pointer: :func:`call` then runs the reference, the
law, the saturation and a Supervisor's switching together, as the compiled
loop's :func:`~underact._kernels.programs.control` does at each step.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numba.experimental import structref
from numba.extending import overload

from .integrators import all_finite
from .programs import NonCollocatedProgram, SupervisorProgram, control, make_work

__all__ = ["Handle", "new_handle", "call", "vector_call", "FIRST_NEAR_SINGULAR", "STATE_NOT_FINITE"]

#: The bit of :func:`call`'s status above the mode code (0 swing-up, 1 balance)
#: that marks a non-collocated law's first near-singular call.
FIRST_NEAR_SINGULAR = 2

#: The status of a :func:`call` refused because q or v has a nan or inf entry
#: (the law did not run, the state is untouched).
STATE_NOT_FINITE = 4


@structref.register
class HandleType(types.StructRef):
    """The numba type of a :class:`Handle`: fields program, work and tau."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


class Handle(structref.StructRefProxy):
    """A program, its work buffers and its torque buffer, held by compiled
    code (built by :func:`new_handle`; Python sees only the pointer)."""

    def __new__(cls, program, work, tau):
        return structref.StructRefProxy.__new__(cls, program, work, tau)


structref.define_proxy(Handle, HandleType, ["program", "work", "tau"])


@numba.njit(cache=True)
def new_handle(program, n, m):
    """A :class:`Handle` of ``program`` with the buffers of an n-joint model
    with m active joints; its calls update run 0 of the program's state."""
    return Handle(program, make_work(n), np.zeros(m))


def near_singular_calls(program):
    """Stub: the near-singular calls a NonCollocatedPFL program (or one under
    a Supervisor) counted in run 0; 0 for every other program."""


@overload(near_singular_calls)
def _near_singular_calls(program):
    kind = getattr(program, "instance_class", None)
    if kind is NonCollocatedProgram:
        return lambda program: program.state[0, 1 + program.active.size]
    if kind is SupervisorProgram:
        return lambda program: near_singular_calls(program.swing)
    return lambda program: 0.0


@numba.njit(cache=True, error_model="numpy")
def call(handle, t, q, v):
    """The saturated torque of the handle's program at (t, q, v), as a new
    array (m,), and a status: the mode code, plus :data:`FIRST_NEAR_SINGULAR` at the first
    near-singular call of a non-collocated law since its state was zero;
    or :data:`STATE_NOT_FINITE` alone, without running the law."""
    program, tau = handle.program, handle.tau
    if not (all_finite(q) and all_finite(v)):
        return tau.copy(), STATE_NOT_FINITE
    before = near_singular_calls(program)
    status = control(program, 0, t, q, v, handle.work, tau)[0]
    if before == 0.0 and near_singular_calls(program) > 0.0:
        status += FIRST_NEAR_SINGULAR
    return tau.copy(), status


def vector_call(handle: Handle):
    """:func:`call` compiled for ``handle`` with C-contiguous float vectors,
    as the compiled function itself: a call skips the dispatcher's
    resolution of the argument types (0.7 us of a 5 us call). It does not
    check them: pass only float64 C-contiguous (n,) vectors."""
    vector = types.float64[::1]
    return call.compile((numba.typeof(handle), types.float64, vector, vector))
