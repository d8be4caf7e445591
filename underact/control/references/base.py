"""What a reference of the outer loops is, and the two plain ones.

A reference returns, for the output joints of its controller (the active
joints for :class:`~underact.CollocatedPFL`, the passive ones for
:class:`~underact.NonCollocatedPFL`), the desired position, velocity and
acceleration at ``(t, q, v)``. References that are feedback functions of the
state, such as the arctan law (53), have no known derivatives
(``has_derivatives = False``): they are used with the realizable outer
loops (55)/(56), which need positions only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np

from ..._checks import finite_vector, positive_integer
from ..._kernels.programs import ConstantRef
from ...exceptions import InputError

__all__ = ["Reference", "ConstantReference", "TimeReference", "rows_of"]


class Reference(ABC):
    """Desired output ``(position, velocity, acceleration)`` at ``(t, q, v)``."""

    #: Length of the output the reference is for.
    size: int
    #: The joints it is made for, ``"active"`` (collocated PFL, eq. 11) or
    #: ``"passive"`` (non-collocated PFL, eq. 35); None for any (a set point,
    #: a function of time).
    output: str | None = None
    #: Whether velocity and acceleration are the true derivatives (needed by
    #: the tracking outer loops (15) and (38)).
    has_derivatives: bool = True

    @abstractmethod
    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The desired position, velocity and acceleration of the output.

        Parameters
        ----------
        t
            Time (s).
        q
            Joint positions of the whole robot (n,), in model order (rad, or
            m), or a stack (N, n) for references that accept one (underact's
            references of the state do).
        v
            Joint velocities of the same shape (rad/s, or m/s).

        Returns
        -------
        position, velocity, acceleration : numpy.ndarray
            The desired output (``size``,) and its first two time
            derivatives (rad, rad/s, rad/s^2 for angles), or one row per state
            (N, ``size``) for a stack; a part that is the same for every
            state may be (``size``,). For a reference without derivatives
            (``has_derivatives = False``) velocity and acceleration are
            zeros, not derivatives.
        """

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray,
                 M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The same as the call, given the mass matrix at ``q`` that the
        controller has already computed (one (n, n) or a stack (N, n, n)).

        The controllers' compiled laws read ``size`` entries without bounds
        checks, so this default checks what the call returns: three float
        arrays of ``size`` entries (or one row per state of a stack), else
        :class:`InputError`. underact's references of the state (constant,
        arctan, energy shaping, homoclinic) override it, skipping the check
        and, where they need M, reusing the controller's.

        Parameters
        ----------
        t
            Time (s).
        q
            Joint positions (n,) or a stack (N, n), checked float arrays
            (rad, or m).
        v
            Joint velocities of the same shape (rad/s, or m/s).
        M
            Mass matrix M(q) of eq. (3), (n, n), or a stack (N, n, n)
            (kg m^2 for revolute joints); underact's references also take
            None, and compute M themselves where they need it.

        Returns
        -------
        position, velocity, acceleration : numpy.ndarray
            As for the call: each (``size``,) or (N, ``size``), as floats.

        Raises
        ------
        InputError
            (This default.) The call does not return three parts of numbers
            of shape (``size``,) or (N, ``size``).
        """
        output = self(t, q, v)
        try:
            parts = tuple(np.asarray(value, dtype=float) for value in output)
        except (TypeError, ValueError):
            parts = ()
        if len(parts) != 3:
            raise InputError(f"reference {self!r} must return (position, velocity, acceleration) as "
                             f"numbers, got {output!r}")
        shapes = ((self.size,), q.shape[:-1] + (self.size,))
        for label, part in zip(("position", "velocity", "acceleration"), parts):
            if part.shape not in shapes:
                raise InputError(f"reference {self!r} returned a {label} of shape {part.shape} at t = {t:g}, "
                                 f"expected {' or '.join(map(str, dict.fromkeys(shapes)))}")
        return parts

    def program(self):
        """This reference as a program of the compiled closed loop, or None
        (the default: its controller then runs in the Python loop).

        Returns
        -------
        NamedTuple or None
            One of the reference programs of :mod:`underact._kernels.programs`.
        """
        # only the class that compiles it: a subclass may have changed the law
        return self._program() if "_program" in type(self).__dict__ else None

    def _program(self):
        """The program of a class with a compiled form."""
        raise NotImplementedError

    def reset(self) -> None:  # noqa: B027 (a hook: most references keep no state)
        """Forget internal state (none by default)."""


class ConstantReference(Reference):
    """A set point: the position is constant, velocity and acceleration zero.

    With a constant reference, (15) reduces to (55) and (38) to (56).

    Parameters
    ----------
    position
        The set point of the output joints (rad, or m): a scalar for one
        joint, or a vector whose length sets ``size``.

    Raises
    ------
    InputError
        ``position`` is not a non-empty vector of finite numbers.
    """

    def __init__(self, position) -> None:
        self.position = finite_vector(position, None, "ConstantReference's position")
        self.size = self.position.size
        self._zeros = np.zeros(self.size)

    def __call__(self, t, q, v):
        return self.position, self._zeros, self._zeros

    def evaluate(self, t, q, v, M):  # the controller's entry, one frame
        return self.position, self._zeros, self._zeros

    def _program(self) -> ConstantRef:
        return ConstantRef(self.position)

    def __repr__(self) -> str:
        return f"ConstantReference({self.position.tolist()})"


class TimeReference(Reference):
    """A trajectory of time: ``function(t) -> (position, velocity, acceleration)``.

    Parameters
    ----------
    function
        ``function(t)`` of the time (s), returning the desired position,
        velocity and acceleration of the output joints, each a scalar or
        ``size`` numbers (rad, rad/s, rad/s^2 for angles). They should be
        true derivatives: the tracking outer loops (15)/(38) feed them
        forward.
    size
        The number of output joints (m for :class:`~underact.CollocatedPFL`,
        l for :class:`~underact.NonCollocatedPFL`).

    Notes
    -----
    The call raises :class:`InputError` when ``function`` does not return
    three parts of numbers; the shapes are checked by :meth:`evaluate`.
    """

    def __init__(self, function: Callable[[float], tuple], size: int) -> None:
        if not callable(function):
            raise InputError(f"function must be a callable of time, got {function!r}")
        self.function = function
        self.size = positive_integer(size, "size")

    def __call__(self, t, q, v):
        output = self.function(t)
        try:
            position, velocity, acceleration = (np.atleast_1d(np.asarray(x, dtype=float)) for x in output)
        except (TypeError, ValueError):
            raise InputError(f"TimeReference's function {self.function!r} must return (position, velocity, "
                             f"acceleration) at t = {t:g}, got {output!r}") from None
        return position, velocity, acceleration

    def __repr__(self) -> str:
        return f"TimeReference({self.function!r}, size={self.size})"


def rows_of(function, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``function(q, v)`` for one state (n,), or row by row for a stack (N, n)."""
    if q.ndim == 1:
        return function(q, v)
    return np.array([function(qi, vi) for qi, vi in zip(q, v)])


