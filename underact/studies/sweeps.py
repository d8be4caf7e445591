"""Basin-of-attraction maps and gain sweeps of the swing-up, drawn as images.

:func:`basin` runs the swing-up from a grid of initial states and records
which swing up and balance, and how fast; :func:`gain_sweep` does the same
over a grid of gain factors. Both cut the grid into
:class:`~underact.studies.runs.WorkItem` items: many initial states per item
run on the batched simulator (nominal plant, controller with a batched law),
anything else state by state. Items go through any executor and journal, as
in :mod:`underact.studies.battery`. :func:`underact.viz.studies.plot_map`
draws the result.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .._checks import positive_integer
from .._files import write_json
from ..exceptions import InputError
from ..model.scales import natural_frequency
from ..model.system import System
from .criterion import Criterion
from .journal import jsonable, open_journal
from .perturbations import Perturbation
from .runs import WorkItem, run_all
from .specs import SystemSpec, check_starts, controller_spec

__all__ = ["SweepMap", "basin", "gain_sweep"]


@dataclass
class SweepMap:
    """A grid of outcomes: cell (j, i) is ``x[i]``, ``y[j]``.

    ``success`` (ny, nx) is the fraction of the cell's runs that succeeded
    (0 or 1 for a basin map), ``time`` (ny, nx) their mean swing-up time (NaN
    where none did); ``results`` holds each cell's result dicts.

    Attributes
    ----------
    title : str
        Title of the figure.
    x_label, y_label : str
        Axis labels with units (``y_label`` empty for a one-row sweep).
    x, y : numpy.ndarray
        Grid values along each axis (nx,), (ny,): state coordinates (rad,
        rad/s, m) for a basin map, gain factors for a gain sweep.
    success : numpy.ndarray
        (ny, nx) fraction of each cell's runs that succeeded.
    time : numpy.ndarray
        (ny, nx) mean swing-up time (s) of each cell's successful runs, NaN
        where none succeeded.
    results : list of list of dict
        Each cell's result dicts (:func:`~underact.studies.runs.run`), row
        by row (index ``j * nx + i``).
    log_x, log_y : bool
        Whether the axis is drawn on a log scale (the gain factors are).
    """

    title: str
    x_label: str
    y_label: str
    x: np.ndarray
    y: np.ndarray
    success: np.ndarray
    time: np.ndarray
    results: list[list[dict]]
    log_x: bool = False
    log_y: bool = False

    def __repr__(self) -> str:
        ny, nx = self.success.shape
        return (f"SweepMap({self.title!r}, {nx} x {ny} cells, {self.success_fraction:.0%} of runs succeeded)")

    @property
    def success_fraction(self) -> float:
        """Fraction of all cells' runs that succeeded."""
        return float(np.mean(self.success))

    def save(self, path: str | Path) -> Path:
        """Write the map as JSON (results included).

        Parameters
        ----------
        path
            The file to write (missing folders are created).

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        return write_json(path, jsonable(asdict(self)), indent=None)


def basin(
    system: System,
    method: str = "collocated",
    torque_limit=None,
    gains: Mapping | None = None,
    x: str = "q0",
    y: str = "q1",
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    resolution: int | tuple[int, int] = 21,
    center=None,
    duration: float = 20.0,
    dt: float = 1e-3,
    criterion: Criterion | None = None,
    perturbation: Perturbation | None = None,
    chunk: int | None = None,
    executor: Executor | None = None,
    out: str | Path | None = None,
    progress: bool | None = None,
) -> SweepMap:
    """Which initial states swing up and balance, and how fast.

    Parameters
    ----------
    system, method, torque_limit, gains
        The plant and the controller, as for :func:`~underact.swing_up`.
    x, y
        The state coordinates of the two axes: ``"q<i>"``/``"v<i>"`` (index
        in model order) or ``"q:<joint>"``/``"v:<joint>"``.
    x_range, y_range
        Offsets from ``center`` along each axis (default: -pi..pi for an
        angle, -1..1 m for a displacement, -2 w0..2 w0 for a velocity).
    resolution
        Grid points per axis (one number or (nx, ny)).
    center
        The state (q, v) of length 2n the grid is laid around (default:
        hanging at rest).
    perturbation
        Run the map on a perturbed plant (state by state) instead of the
        nominal one.
    chunk
        Initial states per work item (default: the grid split evenly over
        twice the cores, at most 64 per item).
    criterion, duration, dt, executor, out, progress
        As for :func:`~underact.studies.battery.battery`.

    Returns
    -------
    SweepMap
        Success (0 or 1) and swing-up time of each initial state.

    Raises
    ------
    InputError
        An unknown or repeated coordinate, a bad range, resolution or
        ``center``, or bad method, gains or limit: before any run.
    """
    spec = controller_spec(system, method, torque_limit, gains)
    criterion = criterion or Criterion()
    nx, ny = _resolution(resolution)
    ix, iy = _coordinate(system, x), _coordinate(system, y)
    if ix == iy:
        raise InputError(f"the two axes must differ, got {x!r} twice")
    if center is None:
        center = np.r_[system.hanging_configuration(), np.zeros(system.n)]
    try:
        center = np.asarray(center, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"center must be a state (q, v) of {2 * system.n} numbers, got {center!r}") from None
    if center.shape != (2 * system.n,) or not np.all(np.isfinite(center)):
        raise InputError(f"center must be a state (q, v) of {2 * system.n} finite numbers, got {center!r}")
    xs = center[ix] + np.linspace(*_span(system, ix, x_range), nx)
    ys = center[iy] + np.linspace(*_span(system, iy, y_range), ny)
    states = np.tile(center, (ny, nx, 1))
    states[:, :, ix] = xs[None, :]
    states[:, :, iy] = ys[:, None]
    states = states.reshape(-1, 2 * system.n)
    even = int(np.clip(np.ceil(len(states) / (2 * (os.cpu_count() or 1))), 1, 64))  # two work items per core
    size = positive_integer(chunk, "chunk") if chunk is not None else even
    system_spec, n = SystemSpec.of(system), system.n
    items = [WorkItem(key=f"chunk{k}", system=system_spec, controller=spec, Q0=block[:, :n], V0=block[:, n:],
                  duration=duration, dt=dt, criterion=criterion, perturbation=perturbation, seed=(k,))
             for k, block in enumerate(np.array_split(states, range(size, len(states), size)))]
    header = {"job": "basin", "system": system_spec.describe(), "controller": spec.describe(system),
              "criterion": asdict(criterion), "perturbation": perturbation and asdict(perturbation),
              "duration": duration, "dt": dt, "states": states, "chunk": size}
    with open_journal(out, header) as journal:
        results = run_all(items, executor, journal, progress, desc="basin")
    cells = [[result] for chunk_results in results for result in chunk_results]
    return _map(f"{system.model.name}: basin of the {method} swing-up", _label(system, ix),
                _label(system, iy), xs, ys, cells)


#: The gains a sweep varies unless told (the collocated recipe's outer loop).
_DEFAULT_AXES = {"x": "kp", "y": "kd"}


def gain_sweep(
    system: System,
    method: str = "collocated",
    torque_limit=None,
    gains: Mapping | None = None,
    x: str = _DEFAULT_AXES["x"],
    y: str | None = _DEFAULT_AXES["y"],
    x_factors: Sequence[float] | None = None,
    y_factors: Sequence[float] | None = None,
    resolution: int = 7,
    starts=None,
    duration: float = 20.0,
    dt: float = 1e-3,
    criterion: Criterion | None = None,
    perturbation: Perturbation | None = None,
    executor: Executor | None = None,
    out: str | Path | None = None,
    progress: bool | None = None,
) -> SweepMap:
    """Success and swing-up time over a grid of gain factors.

    Parameters
    ----------
    x, y
        Gain names (see :meth:`~underact.studies.specs.ControllerSpec.defaults`); ``y``
        may be None for a one-row sweep.
    x_factors, y_factors
        Multiples of the gain in effect (default: ``resolution`` factors
        from 0.5 to 2, evenly in log).
    resolution
        Number of default factors per axis (default 7), for an axis without
        explicit factors.
    starts
        Initial states (k, 2n), each run at every grid point (default:
        hanging at rest). With several starts a cell's success is the
        fraction that succeeds, and they run batched.
    system, method, torque_limit, gains, criterion, perturbation, duration,
    dt, executor, out, progress
        As for :func:`basin`.

    Returns
    -------
    SweepMap
        Success fraction and mean swing-up time at each pair of factors
        (log axes).

    Raises
    ------
    InputError
        A name that is not a gain of the method, non-positive factors, bad
        starts, method, gains or limit: before any run.
    """
    spec = controller_spec(system, method, torque_limit, gains)
    criterion = criterion or Criterion()
    defaults = spec.defaults(system)
    names = [x] if y is None else [x, y]
    for axis, name in zip("xy", names):
        if name not in defaults:
            default = f" ({axis} defaults to {name!r}, a gain of the collocated recipe)" if (
                name == _DEFAULT_AXES[axis]) else ""
            raise InputError(f"{axis}={name!r} is not a gain of the {method} recipe (it has {sorted(defaults)})"
                             f"{default}")
    if x == y:
        raise InputError(f"the two axes must differ, got {x!r} twice")
    resolution = positive_integer(resolution, "resolution")
    fx = _factors(x_factors, resolution, x)
    fy = np.ones(1) if y is None else _factors(y_factors, resolution, y)
    starts = check_starts(system, starts)
    system_spec, n = SystemSpec.of(system), system.n
    grid = [(a, b) for b in fy for a in fx]
    # every cell draws the same random effects from the same start: cells differ by their gains only
    items = [WorkItem(key=f"{a:.12g}/{b:.12g}", system=system_spec,
                      controller=spec.scaled(defaults, dict(zip(names, (a, b)))),
                  Q0=starts[:, :n], V0=starts[:, n:], duration=duration, dt=dt, criterion=criterion,
                  perturbation=perturbation)
             for a, b in grid]
    header = {"job": "gain_sweep", "system": system_spec.describe(), "controller": spec.describe(system),
              "criterion": asdict(criterion), "perturbation": perturbation and asdict(perturbation),
              "duration": duration, "dt": dt, "starts": starts, "x": x, "y": y}
    with open_journal(out, header) as journal:
        results = run_all(items, executor, journal, progress, desc="gain sweep")
    return _map(f"{system.model.name}: {method} swing-up over gains", _gain_label(x, defaults),
                "" if y is None else _gain_label(y, defaults), fx, fy, results, log_x=True, log_y=y is not None)


def _map(title, x_label, y_label, xs, ys, cells, **log) -> SweepMap:
    success = np.array([np.mean([r["success"] for r in cell]) for cell in cells]).reshape(len(ys), len(xs))
    times = [[r["swing_up_time"] for r in cell if r["success"]] for cell in cells]
    time = np.array([np.mean(t) if t else np.nan for t in times]).reshape(len(ys), len(xs))
    return SweepMap(title, x_label, y_label, np.asarray(xs), np.asarray(ys), success, time, cells, **log)


def _resolution(resolution) -> tuple[int, int]:
    """(nx, ny) from one count or two, each a positive integer."""
    counts = (resolution, resolution) if np.isscalar(resolution) else tuple(np.ravel(resolution).tolist())
    if len(counts) != 2:
        raise InputError(f"resolution must be one positive integer or two, got {resolution!r}")
    return positive_integer(counts[0], "resolution"), positive_integer(counts[1], "resolution")


def _coordinate(system: System, name: str) -> int:
    """Index into the state (q, v) of ``q<i>``, ``v<i>``, ``q:<joint>`` or ``v:<joint>``."""
    if not isinstance(name, str):
        raise InputError(f"a state coordinate is named by a string such as 'q0' or 'v:elbow', got {name!r}")
    kind, rest = name[:1], name[1:].removeprefix(":")
    if kind in ("q", "v"):
        offset = 0 if kind == "q" else system.n
        if rest.isdigit() and int(rest) < system.n:
            return offset + int(rest)
        if rest in system.joint_names:
            return offset + system.joint_names.index(rest)
    raise InputError(f"unknown state coordinate {name!r}: use q<i>/v<i> with i < {system.n}, or "
                     f"q:<joint>/v:<joint> with a joint of {list(system.joint_names)}")


def _span(system: System, index: int, span) -> tuple[float, float]:
    if span is not None:
        try:
            low, high = map(float, span)
        except (TypeError, ValueError):
            raise InputError(f"a range is two numbers (low, high), got {span!r}") from None
        if not (np.isfinite(low) and np.isfinite(high) and low < high):
            raise InputError(f"a range must go from low to high, both finite, got {span!r}")
        return low, high
    if index >= system.n:
        reach = 2.0 * natural_frequency(system)
    else:
        reach = np.pi if system.is_angle[index] else 1.0
    return -reach, reach


def _label(system: System, index: int) -> str:
    kind = "q" if index < system.n else "v"
    joint = system.joint_names[index % system.n]
    unit = ("rad" if system.is_angle[index % system.n] else "m") + ("/s" if kind == "v" else "")
    return f"{kind} {joint} [{unit}]"


def _gain_label(name: str, defaults: Mapping) -> str:
    value = np.ravel(defaults[name])[0]
    return f"{name} / default ({value:.3g})"


def _factors(factors, resolution: int, name: str) -> np.ndarray:
    if factors is None:
        return np.geomspace(0.5, 2.0, resolution)
    arr = np.atleast_1d(np.asarray(factors, dtype=float))
    if arr.ndim != 1 or arr.size == 0 or np.any(~np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError(f"factors of {name!r} must be positive numbers, got {factors!r}")
    return arr
