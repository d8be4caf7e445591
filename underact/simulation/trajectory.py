"""A sampled closed-loop run: times, states, torques and controller modes."""

from __future__ import annotations

import csv
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import real_array
from .._files import TRAJECTORY_SUFFIXES as SUFFIXES  # what Trajectory.save writes
from .._files import atomic_write, check_size, output_path, read_npz
from ..exceptions import InputError

__all__ = ["Trajectory"]


@dataclass
class Trajectory:
    """One row per sample: ``t`` (N,), ``q`` and ``v`` (N, n), ``tau`` (N, m)
    (the torque applied from that sample on), ``mode`` (N,) strings.

    Save with :meth:`save` (``.csv`` or ``.npz``), read with :meth:`load`.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (N,) (s), non-empty and increasing.
    q : numpy.ndarray
        Joint positions (N, n) (rad, or m), in model order.
    v : numpy.ndarray
        Joint velocities (N, n) (rad/s, or m/s).
    tau : numpy.ndarray
        Active torques (N, m) (N m, or N) applied from each sample on; a
        vector (N,) is read as one active joint.
    mode : numpy.ndarray
        The controller's mode at each sample (N,) strings, e.g.
        ``"swing-up"`` and ``"balance"``.
    joint_names : tuple of str
        Names of the n columns of ``q``/``v`` (default ``q0``, ``q1``, ...).
    active_joints : tuple of str
        Names of the m columns of ``tau`` (default ``tau0``, ...).
    saturated : numpy.ndarray
        Whether the acting law's demand exceeded its torque limit and was
        clipped at each sample (N,) bool (default all False). Under a
        Supervisor's ``"carry"`` hand-over the carried offset is added
        after that, so just after a switch the applied torque can be well
        inside the limit at a saturated sample.

    Raises
    ------
    InputError
        Non-numeric, non-finite or mis-shaped arrays (every one must have N
        rows), times that do not increase, q and v of different shapes, or
        names that do not match the columns.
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
        self.t, self.tau = real_array(self.t, "trajectory t"), real_array(self.tau, "trajectory tau")
        self.q = np.atleast_2d(real_array(self.q, "trajectory q"))
        self.v = np.atleast_2d(real_array(self.v, "trajectory v"))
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
        self.check()
        self.joint_names = self._names(self.joint_names, self.q.shape[1], "q", "joint_names")
        self.active_joints = self._names(self.active_joints, self.tau.shape[1], "tau", "active_joints")

    def check(self) -> None:
        """Refuse non-finite samples and times that do not increase (checked
        at construction; again by whoever reads arrays that may have been
        edited in place since).

        Raises
        ------
        InputError
            Naming the first bad sample and its time.
        """
        for name in ("t", "q", "v", "tau"):
            bad = np.flatnonzero(~np.all(np.isfinite(getattr(self, name).reshape(len(self.t), -1)), axis=1))
            if bad.size:
                raise InputError(f"trajectory {name} is not finite at sample {bad[0]} (t = {self.t[bad[0]]:g} s)"
                                 f"{f' and at {bad.size - 1} more' if bad.size > 1 else ''}")
        steps = np.diff(self.t)
        if np.any(steps <= 0):
            i = int(np.argmax(steps <= 0))
            raise InputError(f"trajectory times must increase, but t[{i + 1}] = {self.t[i + 1]:g} s follows "
                             f"t[{i}] = {self.t[i]:g} s")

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
        """Time of the first sample in ``mode`` (None if never).

        Parameters
        ----------
        mode
            A controller mode, e.g. ``"balance"``.

        Returns
        -------
        float or None
            The time (s) of the first sample whose mode is ``mode``, or None.
        """
        hits = np.flatnonzero(self.mode == mode)
        return float(self.t[hits[0]]) if hits.size else None

    def __repr__(self) -> str:
        modes = ", ".join(dict.fromkeys(self.mode.tolist()))
        return (f"Trajectory({len(self)} samples, t = {self.t[0]:g}..{self.t[-1]:g} s, "
                f"n = {self.q.shape[1]}, m = {self.tau.shape[1]}, modes: {modes})")

    # -- files -----------------------------------------------------------

    def save(self, path: str | Path) -> Path:
        """Write to ``.csv`` (one column per signal, a header, and an end line
        with the row count) or ``.npz``, atomically: a write that fails or is
        interrupted leaves an older file at ``path`` as it was.

        Parameters
        ----------
        path
            The file; its suffix (``.csv`` or ``.npz``, any case) picks the format.

        Returns
        -------
        pathlib.Path
            ``path``.

        Raises
        ------
        InputError
            A trajectory that fails :meth:`check` (its arrays edited since it
            was made), another suffix, a folder, or a folder that cannot be
            written.
        """
        path = output_path(path, SUFFIXES)
        self.check()  # a bad trajectory does not replace a good file
        try:
            if path.suffix.lower() == ".npz":
                with atomic_write(path, binary=True) as handle:
                    np.savez(handle, t=self.t, q=self.q, v=self.v, tau=self.tau, mode=self.mode,
                             saturated=self.saturated, joint_names=np.array(self.joint_names),
                             active_joints=np.array(self.active_joints))
            else:
                with atomic_write(path) as handle:
                    self._write_csv(handle)
        except OSError as err:
            raise InputError(f"cannot write trajectory to {path}: {err.strerror or err}") from None
        return path

    def _header(self) -> list[str]:
        return (["t"] + [f"q:{j}" for j in self.joint_names] + [f"v:{j}" for j in self.joint_names]
                + [f"tau:{j}" for j in self.active_joints] + ["mode", "saturated"])

    def _write_csv(self, handle) -> None:
        writer = csv.writer(handle)
        writer.writerow(self._header())
        for i in range(len(self)):
            writer.writerow([repr(float(self.t[i])), *map(repr, self.q[i].tolist()),
                             *map(repr, self.v[i].tolist()), *map(repr, self.tau[i].tolist()),
                             self.mode[i], int(self.saturated[i])])
        handle.write(f"{_END}{len(self)} rows\n")

    @classmethod
    def load(cls, path: str | Path, max_bytes: int | None = None) -> Trajectory:
        """Read a file written by :meth:`save`.

        Parameters
        ----------
        path
            A ``.csv`` or ``.npz`` file.
        max_bytes
            Largest file (and, for ``.npz``, largest uncompressed contents)
            accepted, in bytes (default: ``underact._files.MAX_READ_BYTES``
            or the environment variable ``UNDERACT_MAX_FILE_BYTES``).

        Returns
        -------
        Trajectory

        Raises
        ------
        InputError
            A missing, oversized, cut short or foreign file, naming it.
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(f"trajectory file not found: {path}")
        check_size(path, max_bytes)
        if path.suffix.lower() == ".npz":
            return cls._read_npz(path, max_bytes)
        if path.suffix.lower() == ".csv":
            return cls._read_csv(path)
        raise InputError(f"cannot read a trajectory from {path.name!r}: use .csv or .npz")

    @classmethod
    def _read_npz(cls, path: Path, max_bytes: int | None) -> Trajectory:
        try:
            arrays = read_npz(path, _NPZ_KEYS, max_bytes)
        except InputError:
            raise
        except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
            raise InputError(f"{path}: not a trajectory file written by Trajectory.save ({err})") from None
        for key in ("joint_names", "active_joints"):
            if arrays[key].ndim != 1 or arrays[key].dtype.kind != "U":
                raise InputError(f"{path}: {key!r} must be a list of names, got {arrays[key].dtype} of shape "
                                 f"{arrays[key].shape}")
        saturated = arrays["saturated"]
        if saturated.dtype != bool and not np.isin(saturated, (0, 1)).all():
            raise InputError(f"{path}: 'saturated' must hold booleans (or 0 and 1), got {saturated.dtype}")
        return cls._of_file(path, arrays["t"], arrays["q"], arrays["v"], arrays["tau"], arrays["mode"],
                            tuple(arrays["joint_names"].tolist()), tuple(arrays["active_joints"].tolist()),
                            saturated.astype(bool))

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
        body = _complete_body(path, rows)
        if not body:
            raise InputError(f"{path}: the trajectory has no samples (a header only)")
        width = len(expected)
        numbers = np.empty((len(body), width - 2))
        for k, row in enumerate(body, start=2):
            if len(row) != width:
                raise InputError(f"{path}: row {k} has {len(row)} columns, expected {width}")
            try:
                numbers[k - 2] = [float(x) for x in row[:-2]]
            except ValueError as err:
                raise InputError(f"{path}: row {k}: {err}") from None
            if row[-1] not in ("0", "1"):
                raise InputError(f"{path}: row {k}: 'saturated' must be 0 or 1, got {row[-1]!r}")
        mode = [row[-2] for row in body]
        saturated = np.array([row[-1] == "1" for row in body], dtype=bool)
        return cls._of_file(path, numbers[:, 0], numbers[:, 1:1 + n], numbers[:, 1 + n:1 + 2 * n],
                            numbers[:, 1 + 2 * n:], mode, tuple(joints), tuple(active), saturated)

    @classmethod
    def _of_file(cls, path: Path, *fields) -> Trajectory:
        """The trajectory of a file's arrays; what is wrong with them names the file."""
        try:
            return cls(*fields)
        except InputError as err:
            raise InputError(f"{path}: {err}") from None


_NPZ_KEYS = ("t", "q", "v", "tau", "mode", "saturated", "joint_names", "active_joints")
#: The last line of a CSV: ``# end: <rows> rows``, so a cut file is detected.
_END = "# end: "


def _complete_body(path: Path, rows: list[list[str]]) -> list[list[str]]:
    """The data rows of a trajectory CSV, after checking its end line
    (blank lines after it, as an editor may add, are not rows)."""
    while len(rows) > 1 and not rows[-1]:
        rows = rows[:-1]
    last = rows[-1] if len(rows) > 1 else []
    if len(last) != 1 or not last[0].startswith(_END):
        raise InputError(f"{path}: the file ends without its '{_END}N rows' line: it was cut short "
                         f"(after {len(rows) - 1} rows), or not written by Trajectory.save")
    try:
        count = int(last[0].removeprefix(_END).removesuffix(" rows"))
    except ValueError:
        raise InputError(f"{path}: malformed end line {last[0]!r}") from None
    if count != len(rows) - 2:
        raise InputError(f"{path}: the end line says {count} rows, the file holds {len(rows) - 2}: it is damaged")
    return rows[1:-1]
