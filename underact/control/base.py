"""What every controller shares: the call protocol and torque saturation."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from .._checks import finite_number, float_array, real_array
from .._kernels.saturation import saturate_in_place
from ..exceptions import InputError, SimulationError
from ..model.system import System, check_system

__all__ = ["Controller", "FixedDesign", "ModelBasedController", "SwitchingController", "as_gain", "as_torque_limit",
           "angle_flags", "stacked", "checked_states"]

FLOAT = np.dtype(float)


def _finite_torque(tau) -> bool:
    """Whether a law's torque is finite: the sum of a few Python floats,
    then numpy's test only when the sum is not (it may just overflow). What
    is not an array of numbers passes: the simulators name that."""
    try:  # a law's own array, as it is
        return math.isfinite(sum(tau.tolist())) or bool(np.isfinite(tau).all())
    except (AttributeError, TypeError):  # a list, or not numbers
        try:
            values = np.asarray(tau, dtype=float)
        except (TypeError, ValueError):
            return True
        return bool(np.isfinite(values).all())


class FixedDesign:
    """A controller whose design (gains, goal, reference: the names in
    ``_fixed``) its law and compiled program are built from: each is fixed
    once set, its arrays read-only, since a later change would reach one of
    the two loops and not the other. A mixin of the classes that have one,
    so the laws whose calls set their state (a Supervisor's mode) pay
    nothing for it."""

    _fixed: tuple[str, ...] = ()

    def __setattr__(self, name: str, value) -> None:
        if name in self._fixed:
            if name in self.__dict__:
                raise InputError(f"{type(self).__name__}.{name} is fixed once the controller is built (its law "
                                 f"holds it): build a new {type(self).__name__} with the {name} you want")
            if isinstance(value, np.ndarray):
                value = value.view()
                value.flags.writeable = False
        super().__setattr__(name, value)


class Controller(ABC):
    """A control law ``tau = controller(t, q, v)`` with ``reset()``.

    ``tau`` holds the active torques, ordered as ``system.active_joints``.
    With a ``torque_limit`` the law's demand is saturated to
    ``[-limit, limit]`` per joint; ``saturation_count`` counts the calls that
    clipped and ``peak_demand`` keeps the largest unclipped |tau| per joint,
    so a run can report how much the limit bound. Without a limit neither is
    tracked (the applied torque is the demand; a Trajectory records it).

    Parameters
    ----------
    system
        The system the law is for; ``tau`` has one entry per active joint.
    torque_limit
        Saturation per active joint (N m, or N for a prismatic joint): a
        positive scalar for every joint or one value per joint, ordered as
        ``system.active_joints``; None (default) for no limit.

    Attributes
    ----------
    system : System
        The system.
    torque_limit : numpy.ndarray or None
        The limit (m,), or None.
    saturation_count : int
        Calls whose demand was clipped since the last :meth:`reset`.
    peak_demand : numpy.ndarray
        Largest unclipped |tau| per active joint (m,) since the last
        :meth:`reset` (zeros without a limit).
    """

    #: Label of what the controller is doing, recorded by the simulator.
    mode: str = "control"

    def __init__(self, system: System, torque_limit=None) -> None:
        self.system = check_system(system)
        self.torque_limit = as_torque_limit(torque_limit, system)
        self.saturation_count = 0
        self.peak_demand = np.zeros(system.n_active)
        self._state_shape = (system.n,)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Active torques at time ``t`` and state ``(q, v)``.

        ``q`` and ``v`` go on as given when they are finite float arrays of
        n entries (checked by a few attribute compares and one sum: this
        runs at every control step), else through
        :meth:`System.check_state`, which converts sequences and raises
        :class:`InputError` naming what is wrong. The compiled laws index
        without bounds checks, so nothing else reaches them.

        Parameters
        ----------
        t
            Time (s).
        q
            Joint positions (n,), in model order (rad, or m for a prismatic
            joint).
        v
            Joint velocities (n,) (rad/s, or m/s).

        Returns
        -------
        numpy.ndarray
            Active torques (m,) in N m (N for a prismatic joint), ordered as
            ``system.active_joints``, saturated to ``torque_limit`` when set.

        Raises
        ------
        InputError
            ``t`` is not a finite number, or ``q`` or ``v`` is not a finite
            vector of n numbers.
        SimulationError
            The law overflowed: the torque it gives is not finite (a finite
            but extreme state, e.g. |v| ~ 1e200); the message gives t, q, v.
        """
        try:
            fits = (q.shape == v.shape == self._state_shape and q.dtype is FLOAT and v.dtype is FLOAT
                    and self._finite(t, q, v))
        except (AttributeError, TypeError):
            fits = False
        if not fits:
            t = finite_number(t, "t")
            q, v = self.system.check_state(q, v)
        tau = self._control(t, q, v)
        if not _finite_torque(tau):
            raise SimulationError(f"{type(self).__name__} returned a non-finite torque {np.asarray(tau).tolist()} "
                                  f"at t = {t:.6g} s (q = {q.tolist()}, v = {v.tolist()})")
        return tau

    def _finite(self, t: float, q: np.ndarray, v: np.ndarray) -> bool:
        """A quick test that ``t`` and the float vectors are finite: a nan or
        inf entry makes the sum of them all nan or inf (as Python floats,
        which neither warn nor raise). An overflowing sum says False for
        finite ones, which the full check then passes."""
        return math.isfinite(sum(v.tolist(), sum(q.tolist(), t)))

    def _control(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The call on a state already checked: the law, saturated."""
        tau = self.compute(t, q, v)
        if self.torque_limit is None:
            return tau
        tau = np.asarray(tau, dtype=float)  # a subclass may return a list
        if saturate_in_place(tau, self.torque_limit, self.peak_demand):
            self.saturation_count += 1
        return tau

    @abstractmethod
    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The unsaturated law, as a new float array (m,) that the caller may keep.

        Parameters
        ----------
        t
            Time (s).
        q
            Joint positions (n,), already checked (rad, or m).
        v
            Joint velocities (n,), already checked (rad/s, or m/s).

        Returns
        -------
        numpy.ndarray
            Active torques (m,) in N m (N for a prismatic joint), before
            saturation.
        """

    def reset(self) -> None:
        """Forget internal state and saturation statistics."""
        self.saturation_count = 0
        self.peak_demand[:] = 0.0

    def program(self, rows: int = 1):
        """This controller as a program of the compiled closed loop, or None.

        The simulators run a controller with a program in one compiled call
        (:mod:`underact._kernels.programs`), and the others, a user's own
        controller among them, in the Python loop. The program holds the
        controller's constants and, per run, a row of its state, starting
        from the state after :meth:`reset`.

        Parameters
        ----------
        rows
            Runs the program will hold state for (one per simulated run).

        Returns
        -------
        NamedTuple or None
            The program, or None when this controller (or its reference)
            has no compiled form.
        """
        # only the class that compiles a law: a subclass may have changed it
        return self._program(rows) if "_program" in type(self).__dict__ else None

    def _program(self, rows: int):
        """The program of a class with a compiled form."""
        raise NotImplementedError

    def absorb(self, program, row: int = 0) -> None:
        """Take back the state of run ``row`` of a program that the compiled
        loop has run, as if the Python loop had called this controller.

        Parameters
        ----------
        program
            The program :meth:`program` built.
        row
            The run.
        """
        if self.torque_limit is not None:  # without a limit nothing is tracked, as in the call
            self.saturation_count = int(program.state[row, 0])
            self.peak_demand[:] = program.state[row, 1:1 + self.system.n_active]

    def _limit(self) -> np.ndarray:
        """The limit of the compiled programs (inf: none)."""
        return np.full(self.system.n_active, np.inf) if self.torque_limit is None else self.torque_limit.copy()

    def _state_rows(self, rows: int, extra: int = 0) -> np.ndarray:
        """A program's state after reset: per run the saturation count, the
        peak demand (m) and ``extra`` entries, zero."""
        return np.zeros((rows, 1 + self.system.n_active + extra))

    def batch_torques(self, t: float, Q: np.ndarray, V: np.ndarray, dynamics, balancing: np.ndarray) -> np.ndarray:
        """Saturated torques (N, m) at checked stacked states.

        Parameters
        ----------
        t
            Time (s).
        Q, V
            Stacked states (N, n), already checked.
        dynamics
            A :class:`~underact.model.batch.BatchDynamics` that supplies the terms.
        balancing
            A Supervisor's per-state mode (N,), updated in place.

        Returns
        -------
        numpy.ndarray
            Torques (N, m).

        Raises
        ------
        InputError
            The controller has no batched law.
        """
        raise InputError(
            f"{type(self).__name__} has no batched law; batched evaluation supports "
            "CollocatedPFL, NonCollocatedPFL, LQR and Supervisor"
        )

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Clip torques of any shape (..., m) to the limit, with no bookkeeping.

        Parameters
        ----------
        tau
            Torques (..., m) in N m (N for a prismatic joint), last axis
            ordered as ``system.active_joints``.

        Returns
        -------
        numpy.ndarray
            ``tau`` clipped to ``[-torque_limit, torque_limit]`` (a new
            array), or ``tau`` itself when there is no limit;
            ``saturation_count`` and ``peak_demand`` are left unchanged.
        """
        if self.torque_limit is None:
            return tau
        return np.clip(tau, -self.torque_limit, self.torque_limit)

    def _limit_repr(self) -> str:
        return "" if self.torque_limit is None else f", torque_limit={self.torque_limit.tolist()}"


class SwitchingController(Controller):
    """A controller that runs one of its :attr:`parts` at a time, each
    saturating with its own limit: the limit shown is the first part's,
    the saturation count and peak demand those of all parts together.

    Parameters
    ----------
    **parts
        Each part by its argument name, as ``(controller, kind, what)``:
        ``controller`` must be a ``kind`` (``what`` says which, for the
        error), and all must share one System.

    Raises
    ------
    InputError
        A part is not of its kind, or the parts are on different Systems.
    """

    def __init__(self, **parts: tuple[object, type, str]) -> None:
        for name, (controller, kind, what) in parts.items():
            if not isinstance(controller, kind):
                raise InputError(f"{name} must be {what}, got {type(controller).__name__}")
        systems = {id(controller.system) for controller, _, _ in parts.values()}
        if len(systems) > 1:
            raise InputError(f"{' and '.join(parts)} controllers must share one System")
        super().__init__(next(iter(parts.values()))[0].system)

    @property
    def parts(self) -> tuple[Controller, ...]:
        """The controllers switched between."""
        raise NotImplementedError

    @property
    def torque_limit(self):
        """The first part's limit (informative: each part applies its own)."""
        return self.parts[0].torque_limit

    @torque_limit.setter
    def torque_limit(self, value) -> None:  # limits live in the parts
        pass

    @property
    def saturation_count(self) -> int:
        return sum(part.saturation_count for part in self.parts)

    @saturation_count.setter
    def saturation_count(self, value) -> None:
        pass

    @property
    def peak_demand(self) -> np.ndarray:
        """The parts' largest peak unclipped |tau| (zero for one without a
        limit, which tracks none)."""
        return np.maximum.reduce([part.peak_demand for part in self.parts])

    @peak_demand.setter
    def peak_demand(self, value) -> None:  # kept by the parts
        pass


class ModelBasedController(Controller):
    """A law of the state and the dynamics terms: ``law(t, q, v, M, bias)``
    with ``bias = h + phi``.

    The single-state call evaluates M by CRBA and the bias by RNEA;
    :func:`~underact.simulation.batch.control_batch` supplies them for N
    states at once. ``law`` takes one state ((n,), (n, n)) or stacks
    ((N, n), (N, n, n)) and runs a compiled kernel on it, the batched kernel
    being the single-state one looped over rows.
    """

    def compute(self, t, q, v):
        system = self.system
        qp = system.to_pinocchio(q)
        return self.law(t, q, v, pin.crba(system.model, system.data, qp), system.bias(qp, v))

    def batch_torques(self, t, Q, V, dynamics, balancing):
        M, bias = dynamics.terms(Q, V)
        return self.saturate(self.law(t, Q, V, M, bias))

    @abstractmethod
    def law(self, t: float, q: np.ndarray, v: np.ndarray, M: np.ndarray, bias: np.ndarray) -> np.ndarray:
        """Unsaturated torques from the state and ``M``, ``bias = h + phi``.

        Unchecked (the hot path): float arrays q, v (n,), M (n, n), bias
        (n,), or their stacks. The controller call and
        :func:`~underact.simulation.batch.control_batch` check their inputs first.

        Parameters
        ----------
        t
            Time (s), passed to the reference.
        q
            Joint positions (n,), or a stack (N, n) (rad, or m).
        v
            Joint velocities (n,), or a stack (N, n) (rad/s, or m/s).
        M
            Mass matrix M(q) of eq. (3), (n, n), or a stack (N, n, n)
            (kg m^2 for revolute joints).
        bias
            ``h + phi`` of eqs. (1)-(2) (Coriolis, centrifugal, viscous
            damping and gravity terms), (n,) or a stack (N, n) (N m).

        Returns
        -------
        numpy.ndarray
            Active torques (m,), or (N, m) for a stack, in N m (N for a
            prismatic joint), before saturation.
        """


def as_gain(value, size: int, label: str) -> np.ndarray:
    """A diagonal gain as a vector of ``size`` non-negative entries."""
    arr = float_array(value, label, "a number or a vector of numbers")
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise InputError(f"{label} has shape {arr.shape}, expected a scalar or ({size},)")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise InputError(f"{label} must be finite and non-negative, got {arr.tolist()}")
    return arr


def as_torque_limit(value, system: System) -> np.ndarray | None:
    """``None``, or a positive limit per active joint (N m, or N)."""
    if value is None:
        return None
    arr = float_array(value, "torque_limit", "a number or a vector of numbers")
    if arr.ndim == 0:
        arr = np.full(system.n_active, float(arr))
    if arr.shape != (system.n_active,):
        raise InputError(
            f"torque_limit has shape {arr.shape}, expected a scalar or one value per "
            f"active joint {list(system.active_joints)}"
        )
    if not np.all(arr > 0):
        raise InputError(f"torque_limit must be positive, got {arr.tolist()}")
    return arr


def angle_flags(system: System, index: np.ndarray) -> np.ndarray:
    """Which entries of ``q[index]`` are angles (their errors are wrapped)."""
    return np.ascontiguousarray(system.is_angle[index], dtype=np.bool_)


def stacked(count: int, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """Each array as ``count`` rows (a read-only view: a reference may return
    one value for a whole stack of states)."""
    return tuple(np.broadcast_to(x, (count, x.shape[-1])) for x in arrays)


def checked_states(system: System, q, v) -> tuple[np.ndarray, np.ndarray]:
    """One state (n,) or a stack (N, n) as float arrays, or :class:`InputError`
    naming the shapes: the entry of the references' and LQR's public calls,
    whose kernels index without bounds checks (controllers pass checked
    states to :meth:`Reference.evaluate`). Entries may be NaN: the
    zero-dynamics analysis passes NaN where a reference must not read."""
    q, v = np.atleast_1d(real_array(q, "states")), np.atleast_1d(real_array(v, "states"))
    if q.ndim > 2 or q.shape[-1] != system.n or v.shape != q.shape:
        raise InputError(f"states must be ({system.n},) or (N, {system.n}) arrays of the same "
                         f"shape, got q {q.shape} and v {v.shape}")
    return q, v
