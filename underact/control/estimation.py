"""What a controller sees: a state estimate from noisy measurements, and a
prediction over a measurement delay, each a wrapper around any controller.

Both run the controller's own model forward with the torques the controller
commanded (:class:`underact.model.integration.RK4Stepper`), so they compose:
``StateEstimator(DelayCompensator(controller, system, delay, dt), system, dt,
velocity_noise=..., delay=delay)`` filters the delayed measurement and then
predicts it to the present.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy.linalg import solve_discrete_are

from .._checks import nonnegative_number, positive_number
from .._kernels.estimation import kalman_correction
from ..exceptions import InputError
from ..model.integration import RK4Stepper
from ..model.scales import natural_frequency
from ..model.system import System, check_system
from .wrapper import ControllerWrapper

__all__ = ["StateEstimator", "DelayCompensator"]


def _delay_steps(delay: float, dt: float) -> int:
    steps = delay / dt
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps):
        raise InputError(f"delay = {delay} s must be a whole number of control steps dt = {dt} s")
    return int(round(steps))


class _ModelPrediction(ControllerWrapper):
    """A wrapper that keeps the torques its controller commanded and can run
    the model forward with them, one control step ``dt`` at a time (so it
    must be called every ``dt``: :attr:`control_period`)."""

    @property
    def control_period(self) -> float | None:
        """The period (s) the wrapper must be called at: its model's step
        (None when it keeps no torques, so never steps: a zero delay)."""
        return self.dt if self._kept else None

    def __init__(self, inner, system: System, dt: float, kept: int) -> None:
        super().__init__(inner)
        self.system = check_system(system)
        self.dt = positive_number(dt, "dt")
        self._kept = kept
        self.restart()

    def restart(self) -> None:
        # the model as it is now (a stepper is a snapshot of it)
        self._stepper = RK4Stepper(self.system)
        # before the start the plant rests at its initial state with no torque
        self.commanded = deque([np.zeros(self.system.n_active)] * self._kept, maxlen=max(self._kept, 1))

    def _step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q, v, _ = self._stepper.step(q, v, tau, self.dt)
        return q, v

    def _command(self, t, q, v) -> np.ndarray:
        tau = np.asarray(self.inner(t, q, v), dtype=float)
        self.commanded.append(tau.copy())
        return tau


class DelayCompensator(_ModelPrediction):
    """Predict a measurement delayed by ``delay`` to the present.

    The measurement at step k is the state of step ``k - d`` (d = delay /
    dt); the compensator runs the model from it over the d steps since, with
    the torques the controller commanded at those steps (zero before the
    start, where the plant rested), and hands the prediction to the
    controller. With an exact model and torque the prediction is the
    present state up to rounding; a model error grows over the delay.

    Parameters
    ----------
    inner
        The controller.
    system
        Its model of the robot.
    delay
        The measurement delay (s), a whole number of control steps.
    dt
        The control step (s): the controller is called once per step.
    """

    def __init__(self, inner, system: System, delay: float, dt: float) -> None:
        self.delay = nonnegative_number(delay, "delay")
        self.steps = _delay_steps(self.delay, positive_number(dt, "dt"))
        super().__init__(inner, system, dt, self.steps)

    def predict(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """The present state from the measurement ``(q, v)`` of ``delay`` ago.

        Parameters
        ----------
        q, v
            The delayed measurement (n,) (rad, rad/s).

        Returns
        -------
        q, v : numpy.ndarray
            The predicted present state (n,).
        """
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        for tau in list(self.commanded)[-self.steps:] if self.steps else ():
            q, v = self._step(q, v, tau)
        return q, v

    def __call__(self, t, q, v):
        return self._command(t, *self.predict(q, v))

    def __repr__(self) -> str:
        return f"DelayCompensator({self.inner!r}, delay={self.delay:g} s)"


class StateEstimator(_ModelPrediction):
    """A Kalman filter of the state from noisy measurements of positions and
    velocities, for any controller.

    Each step predicts the state with the model (one RK4 step with the
    torque the controller commanded) and corrects it by the measurement's
    innovation. The model error is taken as an acceleration noise of
    standard deviation ``acceleration_noise`` on each joint, so each joint's
    error obeys a double integrator ``(q, v)`` driven by it; the gains are
    that double integrator's steady-state Kalman gains for the measurement
    noise given (one 2 x 2 gain per joint, from the discrete Riccati
    equation), so the filter costs one model step per call. Angle
    innovations are wrapped.

    With ``delay`` the measurements are of the state ``delay`` ago (a
    :class:`DelayCompensator` inside predicts them to the present): the
    filter then predicts with the torque commanded that long before.

    Parameters
    ----------
    inner
        The controller.
    system
        Its model of the robot.
    dt
        The control step (s): the filter runs once per step.
    velocity_noise
        Standard deviation of the velocity measurements (rad/s), > 0.
    position_noise
        Standard deviation of the position measurements (rad), > 0
        (default 1e-4 rad: an encoder).
    acceleration_noise
        Standard deviation of the model's acceleration error (rad/s^2), > 0
        (default ``w0^2``, the scale of gravity's accelerations: torque
        noise, friction and model error all enter here).
    delay
        The measurement delay (s), a whole number of steps (default 0).

    Attributes
    ----------
    gain : numpy.ndarray
        The Kalman gains (n, 2, 2): row 0 corrects q, row 1 v, by the
        position and velocity innovations.
    velocity_std : numpy.ndarray
        The steady-state standard deviation of each joint's velocity
        estimate (rad/s), from the filter's own covariance.
    """

    def __init__(self, inner, system: System, dt: float, velocity_noise: float, position_noise: float = 1e-4,
                 acceleration_noise: float | None = None, delay: float = 0.0) -> None:
        dt = positive_number(dt, "dt")
        self.delay = nonnegative_number(delay, "delay")
        super().__init__(inner, system, dt, _delay_steps(self.delay, dt) + 1)
        sigma_a = natural_frequency(system) ** 2 if acceleration_noise is None else acceleration_noise
        self.velocity_noise = positive_number(velocity_noise, "velocity_noise")
        self.position_noise = positive_number(position_noise, "position_noise")
        self.acceleration_noise = positive_number(sigma_a, "acceleration_noise")
        F = np.array([[1.0, dt], [0.0, 1.0]])
        G = np.array([[0.5 * dt**2], [dt]])
        Q = self.acceleration_noise**2 * (G @ G.T)
        R = np.diag([self.position_noise**2, self.velocity_noise**2])
        P = solve_discrete_are(F.T, np.eye(2), Q, R)  # the predicted covariance
        K = P @ np.linalg.inv(P + R)
        self.gain = np.broadcast_to(K, (system.n, 2, 2)).copy()
        self.velocity_std = np.full(system.n, np.sqrt(((np.eye(2) - K) @ P)[1, 1]))
        self._is_angle = np.ascontiguousarray(system.is_angle, dtype=bool)

    def restart(self) -> None:
        super().restart()
        self.q: np.ndarray | None = None
        self.v: np.ndarray | None = None

    def update(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """The estimate after the measurement ``(q, v)`` (the first one is taken as it is).

        Parameters
        ----------
        q, v
            The measured positions and velocities (n,) (rad, rad/s).

        Returns
        -------
        q, v : numpy.ndarray
            The estimate (n,), copies.
        """
        if self.q is None:
            self.q, self.v = np.array(q, dtype=float), np.array(v, dtype=float)
        else:
            # the torque that acted over the last step of the measured state
            q_pred, v_pred = self._step(self.q, self.v, self.commanded[0])
            self.q, self.v = kalman_correction(q_pred, v_pred, q, v, self.gain, self._is_angle)
        return self.q.copy(), self.v.copy()

    def __call__(self, t, q, v):
        return self._command(t, *self.update(q, v))

    def __repr__(self) -> str:
        return (f"StateEstimator({self.inner!r}, velocity_noise={self.velocity_noise:g}, "
                f"acceleration_noise={self.acceleration_noise:g})")
