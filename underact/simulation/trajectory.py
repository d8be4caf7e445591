"""A sampled closed-loop run: times, states, torques and controller modes."""

from __future__ import annotations

import csv
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import InputError

__all__ = ["Trajectory"]


@dataclass
class Trajectory:
    """One row per sample: ``t`` (N,), ``q`` and ``v`` (N, n), ``tau`` (N, m)
    (the torque applied from that sample on), ``mode`` (N,) strings.

    Save with :meth:`save` (``.csv`` or ``.npz``), read with :meth:`load`.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    mode: np.ndarray
    joint_names: tuple[str, ...] = ()
    active_joints: tuple[str, ...] = ()
    saturated: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        try:
            self.t = np.asarray(self.t, dtype=float)
            self.q = np.atleast_2d(np.asarray(self.q, dtype=float))
            self.v = np.atleast_2d(np.asarray(self.v, dtype=float))
            self.tau = np.asarray(self.tau, dtype=float)
        except (TypeError, ValueError) as err:
            raise InputError(f"trajectory t, q, v and tau must be arrays of numbers: {err}") from None
        if self.t.ndim != 1 or self.t.size == 0:
            raise InputError(f"trajectory t must be a non-empty 1-D array of times, got shape {self.t.shape}")
        n_samples = len(self.t)
        if self.tau.ndim == 1:  # one active joint
            self.tau = self.tau.reshape(-1, 1)
        self.mode = np.asarray(self.mode, dtype=str).reshape(-1)
        self.saturated = (np.zeros(n_samples, dtype=bool) if self.saturated is None
                          else np.asarray(self.saturated, dtype=bool).reshape(-1))
        for name in ("q", "v", "tau", "mode", "saturated"):
            value = getattr(self, name)
            if len(value) != n_samples or (name in ("q", "v", "tau") and value.ndim != 2):
                raise InputError(f"trajectory {name} has shape {value.shape}, expected {n_samples} rows "
                                 f"(one per sample of t){', each a vector' if name in ('q', 'v', 'tau') else ''}")
        if self.q.shape != self.v.shape:
            raise InputError(f"trajectory q {self.q.shape} and v {self.v.shape} differ in shape")
        self.joint_names = self._names(self.joint_names, self.q.shape[1], "q", "joint_names")
        self.active_joints = self._names(self.active_joints, self.tau.shape[1], "tau", "active_joints")

    @staticmethod
    def _names(names, columns: int, prefix: str, label: str) -> tuple[str, ...]:
        """Column names (default ``q0, q1, ...``), one per column."""
        if not names:
            return tuple(f"{prefix}{i}" for i in range(columns))
        names = tuple(str(name) for name in names)
        if len(names) != columns:
            raise InputError(f"trajectory {label} names {len(names)} columns {list(names)}, "
                             f"but {prefix} has {columns}")
        return names

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def peak_torque(self) -> np.ndarray:
        """max |tau| per active joint."""
        return np.max(np.abs(self.tau), axis=0)

    def first_time(self, mode: str) -> float | None:
        """Time of the first sample in ``mode`` (None if never)."""
        hits = np.flatnonzero(self.mode == mode)
        return float(self.t[hits[0]]) if hits.size else None

    def __repr__(self) -> str:
        modes = ", ".join(dict.fromkeys(self.mode.tolist()))
        return (f"Trajectory({len(self)} samples, t = {self.t[0]:g}..{self.t[-1]:g} s, "
                f"n = {self.q.shape[1]}, m = {self.tau.shape[1]}, modes: {modes})")

    # -- files -----------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write to ``.csv`` (one column per signal, with a header) or ``.npz``."""
        if not isinstance(path, (str, os.PathLike)):
            raise InputError(f"a trajectory is saved to a path (str or Path), got {path!r}")
        path = Path(path)
        try:
            if path.suffix == ".npz":
                np.savez(path, t=self.t, q=self.q, v=self.v, tau=self.tau, mode=self.mode,
                         saturated=self.saturated, joint_names=np.array(self.joint_names),
                         active_joints=np.array(self.active_joints))
            elif path.suffix == ".csv":
                self._write_csv(path)
            else:
                raise InputError(f"cannot save a trajectory as {path.name!r}: use .csv or .npz")
        except OSError as err:
            raise InputError(f"cannot write trajectory to {path}: {err.strerror}") from None
        return path

    def _write_csv(self, path: Path) -> None:
        header = (["t"] + [f"q:{j}" for j in self.joint_names] + [f"v:{j}" for j in self.joint_names]
                  + [f"tau:{j}" for j in self.active_joints] + ["mode", "saturated"])
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(header)
            for i in range(len(self)):
                writer.writerow([repr(float(self.t[i])), *map(repr, self.q[i].tolist()),
                                 *map(repr, self.v[i].tolist()), *map(repr, self.tau[i].tolist()),
                                 self.mode[i], int(self.saturated[i])])

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read a file written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"trajectory file not found: {path}")
        if path.suffix == ".npz":
            try:
                with np.load(path, allow_pickle=False) as data:
                    return cls(data["t"], data["q"], data["v"], data["tau"], data["mode"],
                               tuple(data["joint_names"].tolist()), tuple(data["active_joints"].tolist()),
                               data["saturated"].astype(bool))
            except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
                raise InputError(f"{path}: not a trajectory file written by Trajectory.save ({err})") from None
        if path.suffix == ".csv":
            return cls._read_csv(path)
        raise InputError(f"cannot read a trajectory from {path.name!r}: use .csv or .npz")

    @classmethod
    def _read_csv(cls, path: Path) -> Trajectory:
        try:
            with path.open(newline="", encoding="utf-8") as handle:
                rows = list(csv.reader(handle))
        except (UnicodeDecodeError, csv.Error) as err:
            raise InputError(f"{path}: not a trajectory CSV ({err})") from None
        if not rows or rows[0][:1] != ["t"]:
            raise InputError(f"{path}: not a trajectory CSV (first header cell must be 't')")
        header = rows[0]
        joints = [h[2:] for h in header if h.startswith("q:")]
        active = [h[4:] for h in header if h.startswith("tau:")]
        n = len(joints)
        expected = ["t", *(f"q:{j}" for j in joints), *(f"v:{j}" for j in joints), *(f"tau:{j}" for j in active),
                    "mode", "saturated"]
        if header != expected:
            raise InputError(f"{path}: the header {header} is not that of Trajectory.save, expected {expected}")
        if len(rows) < 2:
            raise InputError(f"{path}: the trajectory has no samples (a header only)")
        width = len(expected)
        numbers = np.empty((len(rows) - 1, width - 2))
        for k, row in enumerate(rows[1:], start=2):
            if len(row) != width:
                raise InputError(f"{path}: row {k} has {len(row)} columns, expected {width}")
            try:
                numbers[k - 2] = [float(x) for x in row[:-2]]
            except ValueError as err:
                raise InputError(f"{path}: row {k}: {err}") from None
        mode = [row[-2] for row in rows[1:]]
        saturated = np.array([row[-1] == "1" for row in rows[1:]], dtype=bool)
        return cls(numbers[:, 0], numbers[:, 1:1 + n], numbers[:, 1 + n:1 + 2 * n],
                   numbers[:, 1 + 2 * n:], mode, tuple(joints), tuple(active), saturated)
