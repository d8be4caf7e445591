"""Robustness battery: a controller against plants and signals that differ
from its model, one effect at a time, scaled out through any executor.

The controller is always built on the nominal :class:`~underact.System`; each
effect changes only the simulated plant (a perturbed copy of the Pinocchio
model, joint friction) or the signals between the two (measurement noise and
delay, torque noise and lag, torque pulses). A
:class:`~underact.studies.criterion.Criterion` decides which runs succeed;
:func:`battery` reports the success fraction per effect size, per category
and overall.

The effects are in :mod:`underact.studies.perturbations`; the work items and
their execution in :mod:`underact.studies.runs`. Finished items are
journaled as JSON lines, so an interrupted job keeps its results and a rerun
with the same file resumes where it stopped.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .._checks import positive_integer
from .._files import write_json
from ..exceptions import InputError
from ..model.joints import link_name
from ..model.system import System
from .criterion import Criterion
from .journal import jsonable, open_journal
from .perturbations import EFFECTS, Perturbation, find_effect
from .runs import WorkItem, run_all
from .specs import SystemSpec, controller_spec

__all__ = ["battery", "BatteryResult"]


@dataclass
class BatteryResult:
    """Outcome of :func:`battery`.

    ``system`` is the robot's name, ``controller`` the description of the
    swing-up that ran (method, limit, every gain), ``nominal`` the unperturbed run's
    result; ``records`` has one dict per perturbed run: ``effect``,
    ``category``, ``size``, ``link`` (the URDF link of a mass, COM or
    inertia factor, else None), ``repeat`` and the result keys of :func:`run`.

    Attributes
    ----------
    system : str
        The robot's (Pinocchio model's) name.
    controller : dict
        :meth:`ControllerSpec.describe`: method, torque limit, goal and
        every gain in effect.
    nominal : dict
        The unperturbed run's result (``success``, ``swing_up_time``, ...).
    records : list of dict
        One per perturbed run, as above.
    units : dict of str to str
        The unit of each effect's size, by effect name.
    """

    system: str
    controller: dict
    nominal: dict
    records: list[dict]
    units: dict[str, str]

    def __repr__(self) -> str:
        return (f"BatteryResult({self.system}, {self.controller['method']}, {len(self.records)} perturbed runs of "
                f"{len(self.units)} effects, score {self.score:.0%})")

    def effect_success(self) -> dict[str, list[tuple[float, float]]]:
        """Per effect, (size, success fraction) for each size tried.

        Returns
        -------
        dict
            Effect name -> list of (size in the effect's unit, fraction of
            its runs that succeeded).
        """
        table: dict[str, dict[float, list[bool]]] = {}
        for record in self.records:
            table.setdefault(record["effect"], {}).setdefault(record["size"], []).append(record["success"])
        return {effect: [(size, float(np.mean(hits))) for size, hits in sizes.items()]
                for effect, sizes in table.items()}

    def category_success(self) -> dict[str, float]:
        """Per category, the fraction of its runs that succeeded.

        Returns
        -------
        dict
            Category name -> fraction in [0, 1].
        """
        hits: dict[str, list[bool]] = {}
        for record in self.records:
            hits.setdefault(record["category"], []).append(record["success"])
        return {category: float(np.mean(values)) for category, values in hits.items()}

    @property
    def score(self) -> float:
        """The mean of the category fractions (each category weighs the same)."""
        fractions = list(self.category_success().values())
        return float(np.mean(fractions)) if fractions else float("nan")

    def table(self) -> str:
        """A plain-text table: success per effect size, per category, overall.

        Returns
        -------
        str
            The table, one line per effect and per category.
        """
        when = self.nominal.get("swing_up_time")
        nominal = f"balanced from {when:.2f} s" if self.nominal["success"] else "NOT balanced"
        lines = [f"{self.system}, {self.controller['method']}: nominal run {nominal}",
                 f"{'effect':<16}{'unit':<11}success at each size"]
        for effect, rows in self.effect_success().items():
            cells = "  ".join(f"{size:.3g}: {fraction:4.0%}" for size, fraction in rows)
            lines.append(f"{effect:<16}{self.units[effect]:<11}{cells}")
        lines.append(f"{'category':<16}success")
        lines += [f"{category:<16}{fraction:.0%}" for category, fraction in self.category_success().items()]
        lines.append(f"{'overall score':<16}{self.score:.0%}")
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return jsonable({**asdict(self), "effect_success": self.effect_success(),
                          "category_success": self.category_success(), "score": self.score})

    def save(self, path: str | Path) -> Path:
        """Write :meth:`to_dict` as JSON.

        Parameters
        ----------
        path
            The file to write (missing folders are created).

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        return write_json(path, self.to_dict())


def battery(
    system: System,
    method: str = "collocated",
    torque_limit=None,
    gains: Mapping | None = None,
    effects: Sequence[str] | None = None,
    ranges: Mapping[str, Sequence[float]] | None = None,
    repeats: int = 2,
    seed: int = 0,
    duration: float = 20.0,
    dt: float = 1e-3,
    q0=None,
    v0=None,
    criterion: Criterion | None = None,
    executor: Executor | None = None,
    out: str | Path | None = None,
    progress: bool | None = None,
) -> BatteryResult:
    """Run the swing-up recipe against one effect at a time.

    Parameters
    ----------
    system
        The nominal system: the controller's model, and the plant of the
        nominal run.
    method, torque_limit, gains
        The controller, as for :func:`~underact.swing_up`.
    effects
        Effect names (default: all of :data:`EFFECTS`).
    ranges
        Sizes per effect name, in its physical unit (default: the effect's
        sizes for this system, :meth:`Effect.default_sizes`). ``mass``,
        ``com`` and ``inertia`` are tried on each link in turn.
    repeats
        Runs per size of a stochastic effect (noise, pulses), each with its
        own seed.
    seed
        Seed of every random draw: the same seed gives the same numbers on
        any executor.
    duration, dt, q0, v0
        Each run (default start: hanging at rest).
    criterion
        Success criterion (default :class:`Criterion`).
    executor
        Any :class:`concurrent.futures.Executor` (default: local, see
        :func:`~underact.studies.executors.executor_scope`).
    out
        JSON-lines journal of finished runs (resumed when it exists).
    progress
        Show a progress bar (default: when stderr is a terminal).

    Returns
    -------
    BatteryResult
        The nominal run and every perturbed run, with success per effect
        size, per category and overall (:attr:`BatteryResult.score`).

    Raises
    ------
    InputError
        An unknown effect, a size of the wrong sign, bad gains or a
        non-positive torque limit: before any simulation starts.
    """
    spec = controller_spec(system, method, torque_limit, gains)
    criterion = criterion or Criterion()
    plan = _plan(system, effects, ranges, repeats)
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"seed must be a non-negative integer (numpy's SeedSequence), got {seed!r}")
    system_spec = SystemSpec.of(system)
    q0, v0 = system.check_state(system.hanging_configuration() if q0 is None else q0,
                                np.zeros(system.n) if v0 is None else v0)
    common = dict(system=system_spec, controller=spec, Q0=q0[None], V0=v0[None], duration=duration, dt=dt,
                  criterion=criterion)
    items = [WorkItem(key="nominal", **common)]
    items += [WorkItem(key=f"{p.effect}/{p.size!r}/{p.link}/{repeat}", perturbation=p,
                   seed=(seed, list(EFFECTS).index(p.effect), size_index, p.link or 0, repeat), **common)
              for p, size_index, repeat in plan]
    header = {"job": "battery", "system": system_spec.describe(), "controller": spec.describe(system),
              "criterion": asdict(criterion), "duration": duration, "dt": dt, "seed": seed,
              "q0": q0, "v0": v0, "sizes": _sizes(plan)}
    with open_journal(out, header) as journal:
        results = run_all(items, executor, journal, progress, desc="robustness")
    records = [{"effect": p.effect, "category": EFFECTS[p.effect].category, "size": p.size,
                "link": None if p.link is None else link_name(system.model, p.link), "repeat": repeat,
                **result[0]} for (p, _, repeat), result in zip(plan, results[1:])]
    return BatteryResult(system.model.name, spec.describe(system), results[0][0], records,
                         {name: EFFECTS[name].unit for name in dict.fromkeys(r["effect"] for r in records)})


def _sizes(plan: list[tuple[Perturbation, int, int]]) -> dict[str, list[float]]:
    """Each effect's sizes in their order: a run's seed follows its size's
    place in the list, so the lists are part of what identifies the job."""
    sizes: dict[str, list[float]] = {}
    for perturbation, index, _ in plan:
        listed = sizes.setdefault(perturbation.effect, [])
        if index == len(listed):
            listed.append(perturbation.size)
    return sizes


def _plan(system: System, effects, ranges, repeats: int) -> list[tuple[Perturbation, int, int]]:
    """(perturbation, size index, repeat) of every perturbed run, validated."""
    names = list(EFFECTS) if effects is None else list(effects)
    if not names:
        raise InputError(f"effects must name at least one effect of {list(EFFECTS)}")
    ranges = dict(ranges or {})
    for name in [*names, *ranges]:
        find_effect(name)
    unused = [name for name in ranges if name not in names]
    if unused:
        raise InputError(f"ranges gives sizes for {unused}, which effects {names} leaves out")
    repeats = positive_integer(repeats, "repeats")
    plan = []
    links = range(1, system.model.njoints)
    for name in names:
        effect = EFFECTS[name]
        sizes = effect.check_sizes(ranges[name]) if name in ranges else effect.default_sizes(system)
        for index, size in enumerate(sizes):
            for link in (links if effect.per_link else [None]):
                for repeat in range(repeats if effect.stochastic else 1):
                    plan.append((Perturbation(name, size, link), index, repeat))
    return plan
