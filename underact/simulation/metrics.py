"""Swing-up metrics: did a run swing up and stay balanced, and at what cost."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._checks import nonnegative_number, positive_number
from ..exceptions import InputError
from ..model.system import System, check_system
from .trajectory import Trajectory

__all__ = ["SwingUpResult", "evaluate_swing_up", "BALANCE_HOLD", "RealAIGymScore", "realaigym_score",
           "REALAIGYM_NORMALIZERS", "REALAIGYM_STEP", "REALAIGYM_DURATION"]

#: Seconds at the end of a run that :func:`evaluate_swing_up` requires balanced, by default.
BALANCE_HOLD = 3.0


@dataclass(frozen=True)
class SwingUpResult:
    """Did a run swing up and stay balanced? (:func:`evaluate_swing_up`)

    Attributes
    ----------
    success : bool
        Every joint within the tolerance of the goal for the last ``hold``
        seconds, in a run at least ``hold`` long, and no joint outside its
        position limits at any sample.
    swing_up_time : float or None
        Time (s) of the first sample in the ``"balance"`` mode (the switch to
        balance of a :class:`~underact.Supervisor`); None if never.
    final_error : float
        Largest |q - goal| over the last ``hold`` seconds, angles wrapped to
        [-pi, pi) (rad, or m for a prismatic joint).
    peak_torque : numpy.ndarray
        max |tau| per active joint over the run (m,) (N m).
    saturated_fraction : float
        Fraction of the samples at which the acting law clipped its
        demand (see :class:`~underact.Trajectory`'s ``saturated``).
    outside_limits : tuple of str
        The joints whose position left the URDF's limits (lower, upper) at
        some sample: the simulation has no joint stops, so such a run went
        where the robot cannot.
    """

    success: bool
    swing_up_time: float | None
    final_error: float
    peak_torque: np.ndarray
    saturated_fraction: float
    outside_limits: tuple[str, ...] = ()

    def __str__(self) -> str:
        when = f"{self.swing_up_time:.3f} s" if self.swing_up_time is not None else "never"
        verdict = "balanced" if self.success else "NOT balanced"
        beyond = f", outside the position limits of {', '.join(self.outside_limits)}" if self.outside_limits else ""
        return (f"{verdict}: switched to balance at {when}, final error {self.final_error:.3g} rad, "
                f"peak |tau| = {np.round(self.peak_torque, 3).tolist()}, "
                f"saturated {100 * self.saturated_fraction:.1f}% of samples{beyond}")


def evaluate_swing_up(system: System, trajectory, goal=None, hold: float = BALANCE_HOLD,
                      tolerance: float = 0.05) -> SwingUpResult:
    """Success means every joint within ``tolerance`` (rad) of ``goal`` for
    the last ``hold`` seconds of the run, and within its position limits
    throughout (which the simulation does not enforce).

    Parameters
    ----------
    system
        The system the trajectory is of.
    trajectory
        A :class:`~underact.Trajectory` of it (n joints).
    goal
        The goal configuration (n,) (default: ``system.upright_configuration()``).
    hold
        Seconds at the end of the run that must all be within ``tolerance``
        (>= 0); a run shorter than ``hold`` fails.
    tolerance
        Largest wrapped |q - goal| per joint (rad, or m), > 0.

    Returns
    -------
    SwingUpResult
        Success, the switch time to balance, the final error, the peak
        torque, the fraction of saturated samples and the joints that left
        their position limits.

    Raises
    ------
    InputError
        A bad goal, hold or tolerance, or a trajectory with other numbers of
        joints or torques than ``system`` (or non-finite samples).
    """
    _check_trajectory(system, trajectory, samples=1)
    goal = system.upright_configuration() if goal is None else system.check_state(goal)[0]
    hold, tolerance = nonnegative_number(hold, "hold"), positive_number(tolerance, "tolerance")
    window = trajectory.t >= trajectory.t[-1] - hold
    errors = np.abs(system.wrap(trajectory.q[window] - goal))
    final_error = float(np.max(errors))
    outside = _outside_limits(system, trajectory.q)
    success = bool(trajectory.duration >= hold and final_error < tolerance and not outside)
    return SwingUpResult(success, trajectory.first_time("balance"), final_error,
                         trajectory.peak_torque, float(np.mean(trajectory.saturated)), outside)


def _check_trajectory(system: System, trajectory, samples: int) -> None:
    """A :class:`Trajectory` of at least ``samples`` finite samples with the
    system's numbers of joints and torques, else :class:`InputError`."""
    check_system(system)
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"expected a Trajectory of {system.source}, got {type(trajectory).__name__}")
    if trajectory.q.shape[1] != system.n or trajectory.tau.shape[1] != system.n_active or len(trajectory) < samples:
        raise InputError(f"the trajectory ({len(trajectory)} samples of joints {list(trajectory.joint_names)} and "
                         f"torques {list(trajectory.active_joints)}) does not fit {system.source} (n = {system.n}, "
                         f"m = {system.n_active}, at least {samples} samples)")
    trajectory.check()  # its arrays may have been edited since it was built


def _outside_limits(system: System, q: np.ndarray) -> tuple[str, ...]:
    """The joints whose position leaves [lower, upper] at some sample of ``q`` (T, n)."""
    left = np.any(system.outside_position_limits(q), axis=0)
    return tuple(joint.name for joint, out in zip(system.joints, left) if out)


#: RealAIGym's normalizers of the v2 score (``analysis/leaderboard.py``).
REALAIGYM_NORMALIZERS = {"swing_up_time": 20.0, "energy": 60.0, "torque_cost": 20.0, "smoothness": 0.1,
                         "velocity_cost": 400.0}
#: The leaderboard's runs: sampled every 2 ms for 10 s. The terms are sums
#: over the samples, so a score of another run compares only with its like.
REALAIGYM_STEP, REALAIGYM_DURATION = 0.002, 10.0


@dataclass(frozen=True)
class RealAIGymScore:
    """The RealAIGym simulation leaderboard's v2 score of one run.

    Attributes
    ----------
    success : bool
        The end-effector is "up" over a final unbroken stretch that starts
        before the last sample.
    swing_up_time : float
        The start of that stretch (s); the last sample's time when never up.
    energy : float
        ``sum_j sum_k |dq_jk u_jk|`` (J), dq over each step, u at its start.
    torque_cost : float
        ``sum_k dt_k |u_k|^2`` (N^2 m^2 s).
    smoothness : float
        ``sum_j std(diff(u_j))`` (N m), the population standard deviation.
    velocity_cost : float
        ``sum_k dt_k |qdot_k|^2`` (rad^2/s).
    score : float
        ``success * (1 - 1/5 sum_i tanh(pi c_i / n_i))`` over the five terms
        with the normalizers n of :data:`REALAIGYM_NORMALIZERS`.
    protocol : bool
        Whether the run is the leaderboard's (:data:`REALAIGYM_DURATION`
        sampled every :data:`REALAIGYM_STEP`); the score of another run does
        not compare with the leaderboard's (its text says so).
    """

    success: bool
    swing_up_time: float
    energy: float
    torque_cost: float
    smoothness: float
    velocity_cost: float
    score: float
    protocol: bool = True

    def __str__(self) -> str:
        verdict = "up" if self.success else "NOT up"
        off = "" if self.protocol else (f"; not the leaderboard's {REALAIGYM_DURATION:g} s at "
                                        f"{1000 * REALAIGYM_STEP:g} ms: compare only with runs like it")
        return (f"score {self.score:.3f} ({verdict} from {self.swing_up_time:.2f} s, energy {self.energy:.2f} J, "
                f"torque cost {self.torque_cost:.2f}, smoothness {self.smoothness:.3f}, "
                f"velocity cost {self.velocity_cost:.1f}{off})")


def realaigym_score(system: System, trajectory, frame: str = "tip", fraction: float = 0.9) -> RealAIGymScore:
    """Score a run as the RealAIGym simulation leaderboard (v2) does.

    The leaderboard logs the state at the start of each step with the torque
    applied over it, so the run's last sample (which no torque follows) is
    left out, as their log leaves it out. "Up" is the end-effector ``frame``
    higher than ``fraction`` of its height at the upright configuration
    (their 0.9 (l1 + l2)), strictly; the swing-up time is the start of the
    final unbroken up stretch, found by scanning back from the second-to-
    last logged sample down to the second one.

    Parameters
    ----------
    system
        The system that ran (its end-effector frame gives the height).
    trajectory
        The run: the leaderboard's are 10 s sampled every 2 ms (another
        run is scored all the same, marked ``protocol=False``).
    frame
        The end-effector frame (the bundled RealAIGym models call it ``tip``).
    fraction
        Share of the upright height above which the end-effector counts as up.

    Returns
    -------
    RealAIGymScore

    Raises
    ------
    InputError
        The system has no such frame, the fraction is not positive, or the
        trajectory does not fit the system (or has non-finite samples).
    """
    _check_trajectory(system, trajectory, samples=3)
    if not isinstance(frame, str) or not system.model.existFrame(frame):
        raise InputError(f"{system.source} has no frame {frame!r} to measure the end-effector's height by")
    fraction = positive_number(fraction, "fraction")
    t, q, v, u = trajectory.t[:-1], trajectory.q[:-1], trajectory.v[:-1], trajectory.tau[:-1]
    height = _heights(system, frame, q)
    up = height > fraction * _heights(system, frame, system.upright_configuration()[None])[0]
    start = len(t) - 1
    for i in range(len(t) - 2, 0, -1):
        if not up[i]:
            break
        start = i
    swing_up_time = float(t[start])
    success = swing_up_time < t[-1]
    step = np.diff(t)
    active = q[:, system.active_index]
    costs = {"swing_up_time": swing_up_time,
             "energy": float(np.sum(np.abs(np.diff(active, axis=0) * u[:-1]))),
             "torque_cost": float(np.sum(step * np.sum(u[:-1] ** 2, axis=1))),
             "smoothness": float(np.sum(np.std(np.diff(u, axis=0), axis=0))),
             "velocity_cost": float(np.sum(step * np.sum(v[:-1] ** 2, axis=1)))}
    penalty = sum(np.tanh(np.pi * value / REALAIGYM_NORMALIZERS[name]) for name, value in costs.items())
    protocol = (np.allclose(np.diff(trajectory.t), REALAIGYM_STEP, rtol=1e-6, atol=0)
                and abs(trajectory.duration - REALAIGYM_DURATION) < 0.5 * REALAIGYM_STEP)
    return RealAIGymScore(bool(success), **costs, score=float(success) * float(1.0 - penalty / 5.0),
                          protocol=bool(protocol))


def _heights(system: System, frame: str, Q: np.ndarray) -> np.ndarray:
    """Height of ``frame`` above the first joint's origin, per row of Q."""
    model, data = system.model, system.data
    frame_id = model.getFrameId(frame)
    out = np.empty(len(Q))
    for k, q in enumerate(Q):
        pin.framesForwardKinematics(model, data, system.to_pinocchio(np.asarray(q, dtype=float)))
        out[k] = data.oMf[frame_id].translation[2] - data.oMi[1].translation[2]
    return out
