"""A built-in controller called from Python in one compiled crossing."""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np

from .._kernels.handle import FIRST_NEAR_SINGULAR, STATE_NOT_FINITE, call, new_handle, vector_call
from ..exceptions import InputError
from .base import Controller
from .noncollocated import warn_near_singular

__all__ = ["CompiledController"]

#: The controller modes of the compiled codes (0 and 1), as the compiled loop records them.
_MODE_NAMES = ("swing-up", "balance")


class CompiledController(Controller):
    """A built-in controller whose every call is one crossing into compiled code.

    A call of a built-in controller from Python crosses into compiled code
    once per piece (the dynamics terms, the reference, the law, the
    saturation) and runs the Supervisor's switching in Python. This wrapper
    runs all of them in one compiled call: the controller's program of the
    compiled closed loop (:meth:`Controller.program`), held with its buffers
    in compiled memory. The torques are those of the controller's own call
    to rounding (the same kernels, in one piece); the first call of a kind of
    controller compiles for a few seconds, cached on disk after.

    It is a snapshot: the controller is copied when the wrapper is built,
    so later changes to its gains, references or limits are not seen (build
    a new one). The state starts from the controller's state after
    ``reset()``. ``mode`` and ``saturation_count`` are read from the
    compiled state at once; :attr:`controller` gives the copy with the
    whole state of the compiled calls (``switch_times``, ``peak_demand``,
    ``singular_count``, ...) but not the commanded accelerations
    ``last_v1`` / ``last_v2`` of the laws, which only Python calls record.
    ``simulate`` and ``simulate_batch`` run it in the compiled loop, as the
    controller itself.

    Parameters
    ----------
    controller
        A built-in controller with a compiled form: LQR, TVLQR,
        CollocatedPFL, NonCollocatedPFL (``on_singular="warn"``) or EnergyPFL
        on a built-in reference, or a Supervisor of those.

    Raises
    ------
    InputError
        ``controller`` is not a Controller, or has no compiled form (a
        subclass that changes a law, a :class:`TimeReference` or a user's
        reference, ``on_singular="raise"``).

    Examples
    --------
    >>> import underact as ua
    >>> system = ua.load(ua.models.path("acrobot"))
    >>> fast = ua.CompiledController(ua.swing_up(system))
    >>> tau = fast(0.0, system.hanging_configuration(), [0.0, 0.0])
    """

    def __init__(self, controller: Controller) -> None:
        if not isinstance(controller, Controller):
            raise InputError(f"CompiledController takes an underact Controller, got {controller!r}")
        system = controller.system
        # a snapshot sharing only the System, so later edits of the controller are not half seen
        mirror = copy.deepcopy(controller, {id(system): system})
        mirror.reset()
        program = mirror.program(1)
        if program is None:
            raise InputError(
                f"{controller!r} has no compiled form: compiled calls run the built-in controllers on the "
                "built-in references (not a subclass that changes a law, a TimeReference or a user's "
                "reference, or on_singular='raise')"
            )
        object.__setattr__(self, "system", system)
        self._state_shape = (system.n,)
        self._mirror = mirror
        self._live = program
        self._states = _state_arrays(program)
        self._initial = [state.copy() for state in self._states]
        # the saturation counts of the laws with a limit (as Controller tracks none without one)
        self._counters = [node.state for node in _nodes(program)
                          if hasattr(node, "limit") and np.all(np.isfinite(node.limit))]
        self._handle = new_handle(program, system.n, system.n_active)
        self._vector_call = vector_call(self._handle)
        # a box holding the last call's (torque, status): one item set per call
        self._last = [(np.zeros(system.n_active), 0)]
        self._synced = None  # the call whose state the mirror has

    def compute(self, t, q, v):
        # (q, v) are checked float vectors: the direct entry unless a view is strided
        entry = self._vector_call if q.flags.c_contiguous and v.flags.c_contiguous else call
        last = entry(self._handle, float(t), q, v)
        if last[1] == STATE_NOT_FINITE:
            self.system.check_state(q, v)  # raises InputError, naming the entry
        self._last[0] = last
        if last[1] & FIRST_NEAR_SINGULAR:
            warn_near_singular(t, q, stacklevel=4)
        return last[0]

    # the compiled call saturates (each law of a Supervisor with its own limit): the call is the law
    _control = compute

    def _finite(self, t, q, v) -> bool:
        # the compiled call checks q and v itself, in a few nanoseconds
        return math.isfinite(t)

    @property
    def mode(self) -> str:
        """``"swing-up"`` or ``"balance"``, as the compiled loop records it."""
        return _MODE_NAMES[self._last[0][1] & 1]

    @property
    def saturation_count(self) -> int:
        """Calls whose demand was clipped since the last :meth:`reset` (summed over a Supervisor's laws)."""
        return int(sum(state[0, 0] for state in self._counters))

    @property
    def peak_demand(self) -> np.ndarray:
        """Largest unclipped |tau| per active joint since the last :meth:`reset`."""
        return self.controller.peak_demand

    @property
    def torque_limit(self):
        """The controller's limit (a Supervisor's: its swing-up's)."""
        return self._mirror.torque_limit

    @property
    def controller(self) -> Controller:
        """The copy of the controller, with the state of the compiled calls
        (read it, do not change it: the compiled calls do not see changes)."""
        if self._synced is not self._last[0]:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="M12 near-singular")  # the call warned already
                self._mirror.reset()
                self._mirror.absorb(self._live, 0)
            self._synced = self._last[0]
        return self._mirror

    def reset(self) -> None:
        """Return to the controller's state after ``reset()``."""
        for state, initial in zip(self._states, self._initial):
            state[:] = initial
        self._last[0] = (np.zeros(self.system.n_active), 0)

    def _program(self, rows: int = 1):
        return self._mirror.program(rows)

    def absorb(self, program, row: int = 0) -> None:
        for state, ran in zip(self._states, _state_arrays(program)):
            state[0] = ran[row]
        self._synced = None  # the mirror takes the absorbed state at its next read
        balancing = self.controller.mode == "balance"
        self._last[0] = (self._last[0][0], int(balancing))
        self._synced = self._last[0]

    def batch_torques(self, t, Q, V, dynamics, balancing):
        return self._mirror.batch_torques(t, Q, V, dynamics, balancing)

    def __setattr__(self, name: str, value) -> None:
        if not name.startswith("_"):
            raise InputError(f"a CompiledController is a snapshot: set {name!r} on the controller and "
                             "build a new CompiledController")
        object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        return f"CompiledController({self._mirror!r})"


def _nodes(program):
    """The program and every program nested in it, depth first."""
    yield program
    for field in program:
        if isinstance(field, tuple) and hasattr(field, "_fields"):
            yield from _nodes(field)


def _state_arrays(program) -> list[np.ndarray]:
    """The state arrays of a program and its nested programs, in a fixed order."""
    return [node.state for node in _nodes(program) if "state" in node._fields]
