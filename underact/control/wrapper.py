"""A controller seen through something else: a filter of what it measures,
an actuator between it and the plant, a signal effect of a study."""

from __future__ import annotations

from ..exceptions import InputError

__all__ = ["ControllerWrapper"]


class ControllerWrapper:
    """Wraps a controller ``inner`` (any callable ``(t, q, v) -> tau``) and
    reports the inner controller's ``mode`` and ``saturation_count``, so a
    simulation records them as usual; :meth:`reset` resets the inner
    controller and then the wrapper's own state (:meth:`restart`).

    Parameters
    ----------
    inner
        The controller wrapped.
    """

    def __init__(self, inner) -> None:
        if not callable(inner):
            raise InputError(f"the controller wrapped must be callable as controller(t, q, v), got {inner!r}")
        self.inner = inner

    @property
    def control_period(self) -> float | None:
        """The period (s) the inner controller must be called at, if it has one."""
        return getattr(self.inner, "control_period", None)

    @property
    def mode(self) -> str:
        """The inner controller's mode (``""`` without one)."""
        return getattr(self.inner, "mode", "")

    @property
    def saturation_count(self) -> int:
        """The inner controller's saturation count (0 without one)."""
        return getattr(self.inner, "saturation_count", 0)

    def __call__(self, t: float, q, v):
        """The torque the plant gets at time ``t`` and measured state ``(q, v)``.

        Parameters
        ----------
        t
            Time (s).
        q, v
            The state as measured (n,) (rad, rad/s).

        Returns
        -------
        numpy.ndarray
            The active torques (m,) (N m), through the wrapper.
        """
        raise NotImplementedError

    def reset(self) -> None:
        """Reset the inner controller, then the wrapper's own state."""
        if hasattr(self.inner, "reset"):
            self.inner.reset()
        self.restart()

    def restart(self) -> None:
        """Reset the wrapper's own state (none by default)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.inner!r})"
