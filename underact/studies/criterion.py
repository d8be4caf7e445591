"""When a study's run counts as a success."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._checks import is_real_number
from ..exceptions import InputError
from ..model.scales import natural_frequency
from ..model.system import System

__all__ = ["Criterion"]


@dataclass(frozen=True)
class Criterion:
    """When a run counts as a success.

    ``kind="height"``: the end-effector stays above ``fraction`` of its reach
    (its height above the base at the upright configuration). The point is
    ``frame`` when given, else the centre of mass of the last link.
    ``kind="box"``: every joint stays within ``tolerance`` (rad or m) of the
    goal and every velocity within ``velocity_tolerance`` (default
    ``tolerance * w0``, w0 the natural frequency).

    Either way the condition must hold from some time until the end of the
    run, with at least the last ``hold`` seconds inside; that time is the
    swing-up time. It is checked every ``sample_period`` seconds. A run
    that leaves a joint's position limits at any sample fails (the
    simulation has no joint stops), as in
    :func:`~underact.evaluate_swing_up`.

    Attributes
    ----------
    kind : str
        ``"height"`` (default) or ``"box"``.
    fraction : float
        For ``"height"``: the fraction of the reach, in (0, 1] (default 0.9).
    hold : float
        Seconds at the end of the run that must all be inside, > 0.
    tolerance : float
        For ``"box"``: the largest wrapped |q - goal| per joint (rad, or m),
        > 0.
    velocity_tolerance : float or None
        For ``"box"``: the largest |v| per joint (rad/s, or m/s), > 0
        (None: ``tolerance * w0``).
    frame : str or None
        For ``"height"``: the model frame whose origin is the end-effector
        (None: the centre of mass of the last link).
    sample_period : float
        Seconds between the samples checked, > 0 (rounded to a whole number
        of the run's samples).

    Raises
    ------
    InputError
        An unknown kind, a fraction outside (0, 1], or a non-positive hold,
        tolerance, velocity tolerance or sample period.
    """

    kind: str = "height"
    fraction: float = 0.9
    hold: float = 2.0
    tolerance: float = 0.1
    velocity_tolerance: float | None = None
    frame: str | None = None
    sample_period: float = 0.01

    def __post_init__(self) -> None:
        if self.kind not in ("height", "box"):
            raise InputError(f"criterion kind must be 'height' or 'box', got {self.kind!r}")
        names = ["fraction", "hold", "tolerance", "sample_period"]
        if self.velocity_tolerance is not None:
            names.append("velocity_tolerance")
        for name in names:
            value = getattr(self, name)
            if not (is_real_number(value) and np.isfinite(value) and value > 0):
                raise InputError(f"criterion {name} must be a positive number, got {value!r}")
        if not self.fraction <= 1:
            raise InputError(f"criterion fraction must be in (0, 1], got {self.fraction}")

    def margin(self, system: System, goal: np.ndarray, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """How far inside the success region each state is (>= 0 inside), shape Q.shape[:-1].

        Parameters
        ----------
        system
            The system the states are of.
        goal
            The goal configuration (n,), for ``"box"``.
        Q, V
            Positions and velocities (..., n) (rad, rad/s).

        Returns
        -------
        numpy.ndarray
            Dimensionless margin per state, shape ``Q.shape[:-1]``: for
            ``"box"`` 1 minus the largest error over its tolerance, for
            ``"height"`` the end-effector height over the reach minus
            ``fraction``.

        Raises
        ------
        InputError
            For ``"height"``: an unknown ``frame``, or an end-effector not
            above the base at the upright configuration.
        """
        if self.kind == "box":
            v_tol = self.velocity_tolerance or self.tolerance * natural_frequency(system)
            excess = np.maximum(np.abs(system.wrap(Q - goal)) / self.tolerance, np.abs(V) / v_tol)
            return 1.0 - np.max(excess, axis=-1)
        joint, point = _end_effector(system, self.frame)
        heights = _heights(system, joint, point, Q.reshape(-1, system.n)).reshape(Q.shape[:-1])
        reach = _heights(system, joint, point, system.upright_configuration()[None])[0]
        if not reach > 0:
            raise InputError(f"{system.source}: the end-effector is not above the base upright; "
                             "use Criterion(kind='box')")
        return heights / reach - self.fraction

    def evaluate(self, system: System, goal: np.ndarray, t: np.ndarray, Q: np.ndarray,
                 V: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(success, swing-up time or NaN, shortfall) per run for samples
        ``t`` (T,), ``Q``/``V`` (T, N, n). The shortfall is the mean distance
        outside the region over the last ``hold`` seconds (0 when inside).

        Parameters
        ----------
        system
            The system the states are of.
        goal
            The goal configuration (n,), for ``"box"``.
        t
            Sample times (T,) (s), evenly spaced.
        Q, V
            Positions and velocities (T, N, n) (rad, rad/s): N runs.

        Returns
        -------
        success : numpy.ndarray
            (N,) bool: inside from some time on, with at least the last
            ``hold`` seconds inside, in a run at least ``hold`` long that
            stays within the position limits at every sample.
        time : numpy.ndarray
            (N,) the time (s) from which the run stays inside, NaN if it does
            not end inside.
        shortfall : numpy.ndarray
            (N,) the mean of ``max(0, -margin)`` over the last ``hold``
            seconds (dimensionless).
        """
        within_limits = ~np.any(system.outside_position_limits(Q), axis=(0, 2))  # every sample, not only strided
        stride = max(1, int(round(self.sample_period / (t[1] - t[0])))) if len(t) > 1 else 1
        keep = np.unique(np.r_[np.arange(0, len(t), stride), len(t) - 1])
        t, margin = t[keep], self.margin(system, goal, Q[keep], V[keep])
        # inside from sample k to the end, for every k
        stays = np.logical_and.accumulate((margin >= 0)[::-1], axis=0)[::-1]
        entered = stays.any(axis=0)
        time = np.where(entered, t[np.argmax(stays, axis=0)], np.nan)
        success = entered & (time <= t[-1] - self.hold + 1e-9) & (t[-1] - t[0] >= self.hold) & within_limits
        window = t >= t[-1] - self.hold
        shortfall = np.mean(np.maximum(0.0, -margin[window]), axis=0)
        return success, time, shortfall


def _end_effector(system: System, frame: str | None) -> tuple[int, np.ndarray]:
    """(joint id, point in that joint's frame) of the criterion's end-effector."""
    model = system.model
    if frame is None:
        joint = model.njoints - 1
        return joint, np.array(model.inertias[joint].lever)
    if not model.existFrame(frame):
        raise InputError(f"{system.source} has no frame {frame!r}")
    f = model.frames[model.getFrameId(frame)]
    return f.parentJoint, np.array(f.placement.translation)


def _heights(system: System, joint: int, point: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Height above the first joint's origin of ``point`` on ``joint``, per row of Q."""
    model, data = system.model, system.data
    out = np.empty(len(Q))
    for k, q in enumerate(Q):
        pin.forwardKinematics(model, data, system.to_pinocchio(q))
        out[k] = data.oMi[joint].act(point)[2] - data.oMi[1].translation[2]
    return out
