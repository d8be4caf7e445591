"""Gain tuning: the swing-up and balance gains that minimise a weighted cost
of the swing-up, subject to success under the torque limit.

:func:`tune` searches multiplicative factors on the gains in effect (the
recipe's defaults unless given), as Nelder-Mead on their logarithms with a
small budget. Every candidate runs from each start through an executor, and
the first simplex is evaluated in one parallel batch. A journal (``out``)
keeps every evaluation, so an interrupted tuning rerun with the same file
replays the finished ones from it and goes on.
"""

from __future__ import annotations

import inspect
import json
import warnings
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

import numpy as np

from .._checks import is_real_number, positive_integer, positive_number
from .._files import check_size, write_json
from .._progress import progress_bar
from ..control.swing_up import swing_up
from ..exceptions import InputError, UnderactWarning
from ..model.scales import natural_frequency, torque_scale
from ..model.system import System
from . import runs
from .criterion import Criterion
from .executors import executor_scope
from .journal import Journal, jsonable, open_journal
from .runs import WorkItem, run_all
from .specs import SystemSpec, check_starts, controller_spec

__all__ = ["Objective", "TuneResult", "tune", "load_gains"]

@dataclass(frozen=True)
class Objective:
    """Weights of the cost of one swing-up, each term made dimensionless by
    the system's own scales (w0 the natural frequency, T = 2 pi / w0 its
    period, M g L its torque scale):

    - ``swing_up_time``: the swing-up time in periods T;
    - ``energy``: actuator work, the integral of |tau . q2dot|, over M g L;
    - ``peak_torque``: max |tau| over M g L;
    - ``integrated_torque``: the integral of |tau| over M g L T;
    - ``smoothness``: the total variation of tau over M g L.

    A run that fails costs ``failure`` times (1 + s), with s in [0, 1) growing
    with how far outside the success region it ends (1 if it diverged), so
    any success is cheaper than any failure and the search still has a
    slope among failures. The cost of several starts is their mean.

    Attributes
    ----------
    swing_up_time : float
        Weight of the swing-up time in periods T (default 1).
    energy : float
        Weight of the actuator work over M g L (default 0.1).
    peak_torque : float
        Weight of max |tau| over M g L (default 1).
    integrated_torque : float
        Weight of the integral of |tau| over M g L T (default 0.1).
    smoothness : float
        Weight of the total variation of tau over M g L (default 0.01).
    failure : float
        Cost scale of a failed run (default 100): it costs between
        ``failure`` and ``2 * failure``.

    Raises
    ------
    InputError
        A weight that is negative or not finite.
    """

    swing_up_time: float = 1.0
    energy: float = 0.1
    peak_torque: float = 1.0
    integrated_torque: float = 0.1
    smoothness: float = 0.01
    failure: float = 100.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (is_real_number(value) and np.isfinite(value) and value >= 0):
                raise InputError(f"objective weight {f.name} must be a finite number >= 0, got {value!r}")

    def cost(self, system: System, results: Sequence[Mapping]) -> float:
        """Mean cost of the result dicts of :func:`~underact.studies.runs.run`.

        Parameters
        ----------
        system
            The system run, whose scales (w0, M g L) make the terms
            dimensionless.
        results
            One result dict per start, with ``success``, ``shortfall`` and
            the weighted keys.

        Returns
        -------
        float
            The mean dimensionless cost.
        """
        return float(np.mean([self._cost(result, _units(system)) for result in results]))

    def _cost(self, result: Mapping, units: Mapping[str, float]) -> float:
        if not result["success"]:
            shortfall = result["shortfall"]
            outside = 1.0 if shortfall is None else shortfall / (1.0 + shortfall)
            return self.failure * (1.0 + outside)
        return sum(getattr(self, name) * result[name] / unit for name, unit in units.items())


def _units(system: System) -> dict[str, float]:
    period, torque = 2 * np.pi / natural_frequency(system), torque_scale(system)
    return {"swing_up_time": period, "energy": torque, "peak_torque": torque,
            "integrated_torque": torque * period, "smoothness": torque}


@dataclass
class TuneResult:
    """Outcome of :func:`tune`: the tuned ``gains`` (every gain in effect, as
    plain lists, ready for ``swing_up(system, **gains)``), their ``factors``
    over the start, the cost and per-start results of the tuned and of the
    starting gains, and the ``history`` of (log-factors, cost) evaluated.

    Attributes
    ----------
    system : str
        The robot's (Pinocchio model's) name.
    method : str
        The swing-up method tuned.
    torque_limit : float, list of float or None
        The limit every run was saturated to (N m).
    objective : dict
        The :class:`Objective`'s weights.
    gains : dict
        Every gain in effect with the tuned factors, as plain lists.
    factors : dict of str to float
        The tuned factor of each tuned gain over its starting value.
    cost, default_cost : float
        The cost of the tuned and of the starting gains.
    results, default_results : list of dict
        Their per-start results (:func:`~underact.studies.runs.run`).
    history : list of tuple
        (log-factors, cost) of every point evaluated, in order.
    """

    system: str
    method: str
    torque_limit: float | list[float] | None
    objective: dict
    gains: dict
    factors: dict[str, float]
    cost: float
    default_cost: float
    results: list[dict]
    default_results: list[dict]
    history: list[tuple[list[float], float]]

    def __repr__(self) -> str:
        factors = ", ".join(f"{name} x{factor:.3g}" for name, factor in self.factors.items())
        return (f"TuneResult({self.system}, {self.method}, cost {self.cost:.4g} from {self.default_cost:.4g} in "
                f"{self.evaluations} evaluations, {factors})")

    @property
    def success(self) -> bool:
        """Whether the tuned gains succeed from every start."""
        return all(result["success"] for result in self.results)

    @property
    def evaluations(self) -> int:
        return len(self.history)

    def table(self) -> str:
        """Starting against tuned gains: cost, swing-up time, energy, peak torque.

        Returns
        -------
        str
            A plain-text table, one line per gain set, and the tuned factors.
        """
        rows = [("start", self.default_cost, self.default_results), ("tuned", self.cost, self.results)]
        lines = [f"{self.system}, {self.method}, {self.evaluations} evaluations",
                 f"{'gains':<8}{'cost':>10}{'success':>9}{'time [s]':>10}{'energy [J]':>12}{'peak [N m]':>12}"]
        for label, cost, results in rows:
            ok = [r for r in results if r["success"]]
            mean = {key: np.mean([r[key] for r in ok]) if ok else np.nan
                    for key in ("swing_up_time", "energy", "peak_torque")}
            lines.append(f"{label:<8}{cost:>10.4g}{len(ok):>5}/{len(results):<3}{mean['swing_up_time']:>10.3f}"
                         f"{mean['energy']:>12.3f}{mean['peak_torque']:>12.3f}")
        lines.append("factors: " + ", ".join(f"{k} x{v:.3g}" for k, v in self.factors.items()))
        return "\n".join(lines)

    def save(self, path: str | Path) -> Path:
        """Write the result as JSON; :func:`load_gains` reads the gains back.

        Parameters
        ----------
        path
            The file to write (missing folders are created).

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        return write_json(path, jsonable(asdict(self)))


def load_gains(path: str | Path, method: str | None = None, system: System | None = None) -> dict:
    """The gains saved by :meth:`TuneResult.save` (or a flat JSON object of
    gains, which may also give the ``"method"`` and ``"system"`` they are
    for), for ``swing_up(system, **gains)``.

    Parameters
    ----------
    path
        The JSON file.
    method
        The method the gains are for; a file that names another method is
        refused (default None: no check).
    system
        The system they are for; a file tuned on a model of another name
        is warned about (default None: no check).

    Returns
    -------
    dict
        The gains, by name.

    Raises
    ------
    InputError
        Unreadable file, gains that are not a JSON object, an argument of
        :func:`~underact.swing_up` given as a gain (``method``, ``goal``,
        ...), or gains tuned for another ``method``.
    """
    path = Path(path)
    try:
        check_size(path)
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as err:
        raise InputError(f"cannot read gains from {path}: {err}") from None
    if not isinstance(data, dict):
        raise InputError(f"{path} holds no JSON object of gains")
    if method is not None and data.get("method", method) != method:
        raise InputError(f"{path} holds gains for the {data['method']} method, not {method}")
    tuned_on = data.get("system")
    if system is not None and tuned_on is not None and tuned_on != system.model.name:
        warnings.warn(f"{path} holds gains tuned on {tuned_on!r}, not {system.model.name!r} ({system.source})",
                      UnderactWarning, stacklevel=2)
    # a flat file's "method" and "system" say what the gains are for, as TuneResult.save's entries do
    gains = data["gains"] if "gains" in data else {k: v for k, v in data.items() if k not in ("method", "system")}
    if not isinstance(gains, dict):
        raise InputError(f'{path}: "gains" must be a JSON object of gains by name, got {type(gains).__name__}')
    arguments = sorted(set(gains) & set(_SWING_UP_ARGUMENTS))
    if arguments:
        raise InputError(f"{path}: {arguments} are arguments of swing_up, not gains; give them as such")
    return dict(gains)


#: swing_up's own parameters, which a file of gains must not set.
_SWING_UP_ARGUMENTS = tuple(name for name, parameter in inspect.signature(swing_up).parameters.items()
                            if parameter.kind is not parameter.VAR_KEYWORD)


def tune(
    system: System,
    method: str = "collocated",
    torque_limit=None,
    objective: Objective | Mapping[str, float] | None = None,
    gains: Mapping | None = None,
    parameters: Sequence[str] | None = None,
    budget: int = 40,
    step: float = 0.5,
    starts=None,
    duration: float = 20.0,
    dt: float = 1e-3,
    criterion: Criterion | None = None,
    executor: Executor | None = None,
    out: str | Path | None = None,
    progress: bool | None = None,
) -> TuneResult:
    """Tune the swing-up and balance gains of :func:`~underact.swing_up`.

    Parameters
    ----------
    system, method, torque_limit
        As for :func:`~underact.swing_up`; the limit saturates every run,
        so the tuned controller respects it by construction.
    objective
        The cost weights (an :class:`Objective` or a mapping of its fields).
    gains
        Starting gains (default: the recipe's defaults); the others stay at
        their defaults.
    parameters
        The gains to tune (default: every gain of
        :meth:`~underact.studies.specs.ControllerSpec.defaults`).
    budget
        Cost evaluations in all, the first simplex included.
    step
        Size of the first simplex in log-factor (0.5: gains x1.65).
    starts
        Initial states (k, 2n) every candidate runs from (default: hanging
        at rest).
    duration, dt, criterion, executor, out, progress
        As for :func:`~underact.studies.battery.battery`.

    Returns
    -------
    TuneResult
        The cheapest gains found, against the starting ones.

    Raises
    ------
    InputError
        Bad method, gains, limit, weights or parameters: before any run.
    """
    from scipy.optimize import minimize

    spec = controller_spec(system, method, torque_limit, gains)
    objective = _objective(objective)
    criterion = criterion or Criterion()
    defaults = spec.defaults(system)
    names = _check_search(list(parameters or defaults), defaults, method, budget, step)
    starts = check_starts(system, starts)
    system_spec = SystemSpec.of(system)
    header = {"job": "tune", "system": system_spec.describe(), "controller": spec.describe(system),
              "parameters": names,
              "criterion": asdict(criterion), "duration": duration, "dt": dt, "starts": starts}
    templates = [WorkItem(key="", system=system_spec, controller=spec, Q0=start[None, :system.n],
                          V0=start[None, system.n:], duration=duration, dt=dt, criterion=criterion)
                 for start in starts]
    simplex = np.vstack([np.zeros(len(names)), step * np.eye(len(names))])
    with open_journal(out, header) as journal, \
            executor_scope(executor, budget * len(starts), preload=(runs.__name__,)) as pool, \
            progress_bar(budget, 0, progress, "tune") as bar:
        search = _Search(system, spec, defaults, names, objective, templates, journal)
        search.pool, search.bar = pool, bar
        search.costs(list(simplex))  # the first simplex in one parallel batch
        minimize(lambda x: search.costs([x])[0], simplex[0], method="Nelder-Mead",
                 options={"initial_simplex": simplex, "maxfev": budget, "xatol": 1e-3, "fatol": 1e-6})
    return search.result(method)


def _check_search(names: list[str], defaults: Mapping, method: str, budget: int, step: float) -> list[str]:
    unknown = set(names) - set(defaults)
    if unknown or not names:
        raise InputError(f"cannot tune {sorted(unknown) or 'nothing'}: the {method} recipe has "
                         f"gains {sorted(defaults)}")
    if positive_integer(budget, "budget") < len(names) + 1:
        raise InputError(f"budget must be an integer >= {len(names) + 1} (the first simplex), got {budget}")
    positive_number(step, "step")
    return names


class _Search:
    """The cost of points in log-factor space, each run once from every start
    (``items``: one template item per start) and remembered."""

    def __init__(self, system: System, spec, defaults: Mapping, names: list[str], objective: Objective,
                 items: list[WorkItem], journal: Journal | None) -> None:
        self.system, self.spec, self.defaults, self.names = system, spec, defaults, names
        self.objective, self.items, self.journal = objective, items, journal
        self.evaluated: dict[str, tuple[float, list[dict]]] = {}
        self.pool: Executor | None = None
        self.bar = None

    def spec_at(self, key: str):
        return self.spec.scaled(self.defaults, dict(zip(self.names, np.exp(json.loads(key)))))

    def costs(self, points: list[np.ndarray]) -> list[float]:
        keys = [json.dumps(np.round(x, 12).tolist()) for x in points]
        new = list(dict.fromkeys(key for key in keys if key not in self.evaluated))
        items = [replace(item, key=f"{key}/{i}", controller=self.spec_at(key))
                 for key in new for i, item in enumerate(self.items)]
        results = [r[0] for r in run_all(items, self.pool, self.journal, progress=False)]
        k = len(self.items)
        for j, key in enumerate(new):
            mine = results[j * k:(j + 1) * k]
            self.evaluated[key] = (self.objective.cost(self.system, mine), mine)
            self.bar.update(1)
        return [self.evaluated[key][0] for key in keys]

    def result(self, method: str) -> TuneResult:
        """The cheapest point found, against the start (the first point evaluated)."""
        best, (cost, results) = min(self.evaluated.items(), key=lambda item: item[1][0])
        start_cost, start_results = next(iter(self.evaluated.values()))
        tuned = self.spec_at(best)
        return TuneResult(self.system.model.name, method, jsonable(self.spec.torque_limit),
                          asdict(self.objective), jsonable({**self.defaults, **tuned.gains}),
                          dict(zip(self.names, np.exp(json.loads(best)).tolist())), cost, start_cost,
                          results, start_results,
                          [(json.loads(key), c) for key, (c, _) in self.evaluated.items()])


def _objective(objective) -> Objective:
    if objective is None or isinstance(objective, Objective):
        return objective or Objective()
    if not isinstance(objective, Mapping):
        raise InputError(f"objective must be an Objective or a mapping of its weights by name, got {objective!r}")
    unknown = set(objective) - {f.name for f in fields(Objective)}
    if unknown:
        raise InputError(f"unknown objective weights {sorted(unknown)}; known: "
                         f"{[f.name for f in fields(Objective)]}")
    return Objective(**objective)
