"""A planned swing-up: the states and torques of a trajectory, and how the
solver got there; saved to and loaded from ``.npz``, so a robot need not
plan again."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import is_real_number
from .._files import atomic_write, check_size, output_path, read_npz
from ..exceptions import InputError

__all__ = ["SwingUpPlan"]

_ARRAYS = ("t", "q", "v", "tau")


@dataclass(frozen=True)
class SwingUpPlan:
    """A swing-up trajectory sampled at its integration step.

    ``tau[k]`` (the active torques) is held over ``[t[k], t[k+1])``; the last
    sample is the goal at rest with the torque that holds it.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (K,) from 0 (s), every ``step``.
    q, v : numpy.ndarray
        Positions and velocities (K, n) (rad, rad/s; m, m/s for prismatic joints).
    tau : numpy.ndarray
        Active torques (K, m) (N m), ordered as ``active_joints``.
    joint_names, active_joints : tuple of str
        The system's joints and its active joints.
    step : float
        The integration (and control) step (s).
    node_step : float
        The spacing of the shooting nodes (s).
    success : bool
        Whether the solver converged.
    status : str
        The solver's return status.
    cost : float
        The objective at the solution.
    costs : dict
        Its terms by name (torque, torque_rate, velocity, energy).
    iterations : int
        Solver iterations.
    solve_time : float
        Wall time of the solver (s).

    Raises
    ------
    InputError
        Arrays or settings that do not describe one plan (:meth:`check`).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    joint_names: tuple[str, ...]
    active_joints: tuple[str, ...]
    step: float
    node_step: float
    success: bool
    status: str
    cost: float
    costs: dict = field(default_factory=dict)
    iterations: int = 0
    solve_time: float = 0.0

    def __post_init__(self) -> None:
        self.check()

    @property
    def duration(self) -> float:
        """The plan's horizon (s)."""
        return float(self.t[-1])

    @property
    def peak_torque(self) -> np.ndarray:
        """max |tau| per active joint (N m)."""
        return np.max(np.abs(self.tau), axis=0)

    def index(self, t: float) -> int:
        """The sample whose torque is held at time ``t`` (the last one after the plan).

        Parameters
        ----------
        t
            Time from the plan's start (s).

        Returns
        -------
        int
            ``floor(t / step)``, clipped to the plan.
        """
        return int(min(max(np.floor(t / self.step + 1e-9), 0), len(self.t) - 1))

    def __repr__(self) -> str:
        verdict = "solved" if self.success else f"NOT solved ({self.status})"
        return (f"SwingUpPlan({self.duration:g} s in {len(self.t)} steps of {self.step:g} s, {verdict}, "
                f"peak |tau| = {np.round(self.peak_torque, 3).tolist()}, {self.iterations} iterations, "
                f"{self.solve_time:.2f} s)")

    def save(self, path: str | Path) -> Path:
        """Write the plan to ``.npz`` (atomically).

        Parameters
        ----------
        path
            The file.

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        InputError
            A plan that fails :meth:`check`, another suffix, or a folder
            that cannot be written.
        """
        path = output_path(path, (".npz",))
        self.check()  # its arrays may have been edited since: a bad plan does not replace a good file
        meta = {"joint_names": list(self.joint_names), "active_joints": list(self.active_joints), "step": self.step,
                "node_step": self.node_step, "success": self.success, "status": self.status, "cost": self.cost,
                "costs": self.costs, "iterations": self.iterations, "solve_time": self.solve_time}
        try:
            with atomic_write(path, binary=True) as handle:
                np.savez(handle, **{name: getattr(self, name) for name in _ARRAYS}, meta=np.array(json.dumps(meta)))
        except OSError as err:
            raise InputError(f"cannot write the plan to {path}: {err.strerror or err}") from None
        return path

    @classmethod
    def load(cls, path: str | Path) -> SwingUpPlan:
        """Read a plan written by :meth:`save`.

        Parameters
        ----------
        path
            The ``.npz`` file.

        Returns
        -------
        SwingUpPlan

        Raises
        ------
        InputError
            A missing, oversized or foreign file, or one whose arrays or
            metadata do not describe a plan (see :meth:`check`).
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(f"plan file not found: {path}")
        check_size(path)
        try:
            contents = read_npz(path, (*_ARRAYS, "meta"))
        except InputError:
            raise
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
            raise InputError(f"{path}: not a plan written by SwingUpPlan.save ({err})") from None
        try:
            arrays = {name: _real_array(contents[name], name) for name in _ARRAYS}
            meta = json.loads(str(contents["meta"]))
            plan = cls(**arrays, joint_names=_names(meta, "joint_names"), active_joints=_names(meta, "active_joints"),
                       step=_number(meta, "step"), node_step=_number(meta, "node_step"),
                       success=_flag(meta, "success"), status=_text(meta, "status"), cost=_number(meta, "cost"),
                       costs=_costs(meta), iterations=_count(meta, "iterations"),
                       solve_time=_number(meta, "solve_time"))
        except (ValueError, KeyError, TypeError, OverflowError, RecursionError) as err:  # InputError is a ValueError
            raise InputError(f"{path}: not a plan written by SwingUpPlan.save ({err or type(err).__name__})") from None
        return plan

    def mismatch(self, system) -> float:
        """How far the plan's torques move ``system`` off the plan.

        From each sample one RK4 step of ``step`` with the sample's torque;
        the largest velocity error at the next sample, over the largest
        velocity change of one step along the plan. It is about the relative
        error of ``system``'s dynamics against the model the plan was made
        on: 5e-8 for that model (the solver's tolerance), 6e-4 for gravity
        9.81 against 9.8, 0.4 for the Acrobot's links 60 % heavier.

        Parameters
        ----------
        system
            A System of the plan's joints (as a tracker checks).

        Returns
        -------
        float
            The ratio (dimensionless, >= 0).
        """
        from ..model.integration import RK4Stepper

        stepper = RK4Stepper(system)
        error = max(float(np.max(np.abs(stepper.step(q, v, tau, self.step)[1] - after)))
                    for q, v, tau, after in zip(self.q[:-1], self.v[:-1], self.tau[:-1], self.v[1:]))
        change = float(np.max(np.abs(np.diff(self.v, axis=0))))
        return error / change if change > 0 else error

    def check(self) -> None:
        """Refuse arrays that do not describe one plan (shapes, finiteness, times).

        Raises
        ------
        InputError
            Naming the inconsistent array.
        """
        for name in _ARRAYS:
            if not (isinstance(getattr(self, name), np.ndarray) and getattr(self, name).dtype.kind == "f"):
                raise InputError(f"plan {name} must be a float array, got {getattr(self, name)!r:.60}")
        K, n, m = len(self.t), len(self.joint_names), len(self.active_joints)
        for name, shape in (("t", (K,)), ("q", (K, n)), ("v", (K, n)), ("tau", (K, m))):
            value = getattr(self, name)
            if value.shape != shape:
                raise InputError(f"plan {name} has shape {value.shape}, expected {shape}")
            if not np.all(np.isfinite(value)):
                bad = np.argwhere(~np.isfinite(value))[0]
                raise InputError(f"plan {name} holds a non-finite value ({value[tuple(bad)]} at index "
                                 f"{tuple(bad.tolist())})")
        for name in ("step", "node_step"):
            value = getattr(self, name)
            if not (is_real_number(value) and np.isfinite(value) and value > 0):
                raise InputError(f"plan {name} must be a positive number of seconds, got {value!r}")
        if K < 2:
            raise InputError(f"plan has {K} samples; it needs at least 2")
        if abs(self.t[0]) > 1e-9:
            raise InputError(f"plan times must run from 0, but they run from {self.t[0]:g} s")
        if not np.allclose(np.diff(self.t), self.step, rtol=0, atol=1e-9):
            raise InputError(f"plan times must run every step = {self.step:g} s")
        if len(set(self.joint_names)) != n or not set(self.active_joints) <= set(self.joint_names):
            raise InputError(f"plan joints {list(self.joint_names)} must be distinct and include its active joints "
                             f"{list(self.active_joints)}")


def _real_array(value: np.ndarray, name: str) -> np.ndarray:
    """A saved array as floats; a complex, text or object array is not a plan's."""
    if value.dtype.kind not in "fiu":
        raise ValueError(f"{name} holds {value.dtype} values, not real numbers")
    return np.asarray(value, dtype=float)


def _names(meta: dict, key: str) -> tuple[str, ...]:
    """A list of joint names from the plan's metadata."""
    names = meta[key]
    if not isinstance(names, list) or not all(isinstance(name, str) and name for name in names):
        raise ValueError(f"{key} must be a list of joint names, got {names!r}")
    return tuple(names)


def _number(meta: dict, key: str) -> float:
    """A number of the plan's metadata (a JSON number: not a string, not true/false)."""
    if not is_real_number(meta[key]):
        raise ValueError(f"{key} must be a number, got {meta[key]!r}")
    return float(meta[key])


def _count(meta: dict, key: str) -> int:
    """A whole number >= 0 of the plan's metadata (not 3.7, not true)."""
    if not isinstance(meta[key], int) or isinstance(meta[key], bool) or meta[key] < 0:
        raise ValueError(f"{key} must be a whole number >= 0, got {meta[key]!r}")
    return meta[key]


def _text(meta: dict, key: str) -> str:
    """A text entry of the plan's metadata."""
    if not isinstance(meta[key], str):
        raise ValueError(f"{key} must be text, got {meta[key]!r}")
    return meta[key]


def _costs(meta: dict) -> dict[str, float]:
    """The cost's terms of the plan's metadata, each a number."""
    costs = meta["costs"]
    if not isinstance(costs, dict) or not all(is_real_number(value) for value in costs.values()):
        raise ValueError(f"costs must map the cost's terms to numbers, got {costs!r}")
    return {name: float(value) for name, value in costs.items()}


def _flag(meta: dict, key: str) -> bool:
    """A true/false entry of the plan's metadata (JSON's, not a string's truth)."""
    if not isinstance(meta[key], bool):
        raise ValueError(f"{key} must be true or false, got {meta[key]!r}")
    return meta[key]
