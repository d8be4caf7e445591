"""Robustness battery: a controller against plants and signals that differ
from its model, one effect at a time, scaled out through any executor.

The controller is always built on the nominal :class:`~underact.System`; each
effect changes only the simulated plant (a perturbed copy of the Pinocchio
model, joint friction) or the signals between the two (measurement noise and
delay, torque noise and lag, torque pulses). A :class:`Criterion` decides
which runs succeed; :func:`battery` reports the success fraction per effect
size, per category and overall.

The effects themselves are in :mod:`underact.perturbations`. Work is cut
into picklable :class:`Runs` items (the model travels as a Pinocchio model,
the controller as a :class:`Recipe`), mapped by :func:`run_all` over any
:class:`concurrent.futures.Executor` (:mod:`underact.executors`): a local
process pool by default, or a cluster's, e.g.
``dask.distributed.Client(...).get_executor()``. Finished items are
journaled as JSON lines, so an interrupted job keeps its results and a rerun
with the same file resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .batch import BatchDynamics, control_batch, simulate_batch
from .controllers.scaling import natural_frequency
from .exceptions import InputError, SimulationError
# the effects and the executor plumbing moved to their own modules; their
# names stay importable from here, as before the split
from . import executors, perturbations
from .executors import (Journal, SerialExecutor, executor_from, executor_scope, jsonable,  # noqa: F401
                        local_executor, map_items, progress_bar)
from .perturbations import (CATEGORIES, EFFECTS, ActuatorLag, Effect, MeasurementDelay,  # noqa: F401
                            Perturbation, Plant, TorqueNoise, TorquePulses, VelocityNoise, find_effect)
from .recipes import METHODS, swing_up
from .simulate import simulate
from .system import System, link_name

__all__ = [
    # the battery's own
    "Criterion",
    "Recipe",
    "SystemSpec",
    "Runs",
    "run",
    "run_all",
    "make_recipe",
    "check_starts",
    "battery",
    "BatteryResult",
    "plot_battery",
    # moved to perturbations and executors, re-exported
    *perturbations.__all__,
    *executors.__all__,
]


# -- what runs: the system, the controller, the success criterion ------------


@dataclass(frozen=True)
class SystemSpec:
    """A picklable description of a :class:`System` that rebuilds it exactly.

    A live System does not survive pickling (its coordinate buffers are
    views, which pickle as copies), so work items carry this instead: the
    Pinocchio model pickles exactly, and :meth:`build` reruns the
    constructor in the worker. The upright and hanging configurations travel
    along: finding them again costs more than a short simulation.
    """

    model: pin.Model
    passive: tuple[str, ...]
    gravity: float
    source: str
    upright: tuple[float, ...]
    hanging: tuple[float, ...]
    urdf_path: str | None = None
    package_dirs: tuple[str, ...] = ()

    @classmethod
    def of(cls, system: System) -> SystemSpec:
        """The spec of ``system`` (its current model, partition and gravity)."""
        return cls(system.model.copy(), tuple(system.passive_joints), system.gravity, system.source,
                   tuple(system.upright_configuration().tolist()),
                   tuple(system.hanging_configuration().tolist()),
                   None if system.urdf_path is None else str(system.urdf_path),
                   tuple(system.package_dirs))

    def build(self, cls: type[System] = System, model: pin.Model | None = None, **extra) -> System:
        """A new ``cls`` instance on ``model`` (default: this spec's model)."""
        system = cls(self.model if model is None else model, passive=list(self.passive),
                     gravity=self.gravity, source=self.source, **extra)
        system.urdf_path = None if self.urdf_path is None else Path(self.urdf_path)
        system.package_dirs = list(self.package_dirs)
        if model is None:  # the same model: the same equilibria (System's own cache)
            system._upright = np.array(self.upright)
            system._hanging = np.array(self.hanging)
        return system

    def describe(self) -> dict:
        """Source, partition, gravity and a digest of the model (for journals)."""
        digest = hashlib.sha256(pickle.dumps(self.model)).hexdigest()[:16]
        return {"source": self.source, "passive": list(self.passive), "gravity": self.gravity,
                "model": digest}


#: Gains that :func:`Recipe.defaults` reads back from a built controller:
#: name -> attribute path from the :class:`~underact.Supervisor`.
_GAIN_PATHS = {
    "alpha": ("swing_up", "reference", "alpha"),
    "energy_gain": ("swing_up", "reference", "gain"),
    "kp": ("swing_up", "kp"),
    "kd": ("swing_up", "kd"),
    "threshold": ("threshold",),
    "R": ("balance", "R"),
}


@dataclass(frozen=True)
class Recipe:
    """A picklable :func:`~underact.swing_up`: ``Recipe(...)(system)`` builds the controller.

    Any picklable callable ``system -> controller`` can stand in for one
    wherever a recipe is taken.
    """

    method: str = "collocated"
    torque_limit: float | tuple[float, ...] | None = None
    gains: Mapping = field(default_factory=dict)
    goal: tuple[float, ...] | None = None

    def __call__(self, system: System):
        return swing_up(system, method=self.method, torque_limit=self.torque_limit, goal=self.goal,
                        **self.gains)

    def defaults(self, system: System) -> dict[str, np.ndarray]:
        """Every gain in effect for ``system`` (explicit or the recipe's default),
        read back from the built controller, so they follow the defaults of
        :mod:`underact.recipes` whatever those are."""
        controller = self(system)
        gains = {}
        for name, path in _GAIN_PATHS.items():
            value = controller
            for attribute in path:
                value = getattr(value, attribute, None)
            if value is not None:
                gains[name] = np.array(value, dtype=float)
        return gains

    def scaled(self, defaults: Mapping[str, np.ndarray], factors: Mapping[str, float]) -> Recipe:
        """This recipe with each named gain set to its value in ``defaults``
        (from :meth:`defaults`) times its factor."""
        unknown = set(factors) - set(defaults)
        if unknown:
            raise InputError(f"{sorted(unknown)} are not gains of the {self.method} recipe "
                             f"(it has {sorted(defaults)})")
        gains = dict(self.gains)
        gains.update({name: np.asarray(defaults[name]) * factor for name, factor in factors.items()})
        return Recipe(self.method, self.torque_limit, gains, self.goal)

    def describe(self, system: System) -> dict:
        """Method, limit, goal and every gain in effect on ``system`` (so a
        journal notices when the recipe's defaults have changed)."""
        return {"method": self.method, "torque_limit": self.torque_limit, "goal": self.goal,
                "gains": jsonable(self.defaults(system))}


def check_starts(system: System, starts) -> np.ndarray:
    """Initial states as an array (k, 2n) of rows (q, v); None gives hanging at rest."""
    if starts is None:
        return np.r_[system.hanging_configuration(), np.zeros(system.n)][None]
    arr = np.atleast_2d(np.asarray(starts, dtype=float))
    if arr.shape[1:] != (2 * system.n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"starts must be states (k, {2 * system.n}) of finite numbers, got shape {arr.shape}")
    return arr


def make_recipe(system: System, method: str, torque_limit, gains: Mapping | None) -> Recipe:
    """A :class:`Recipe`, built once here so bad gains or limits fail before any work starts."""
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    limit = torque_limit if torque_limit is None or np.isscalar(torque_limit) else tuple(np.ravel(torque_limit))
    recipe = Recipe(method, limit, dict(gains or {}))
    recipe(system)
    return recipe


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
    swing-up time. It is checked every ``sample_period`` seconds.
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
        if not 0 < self.fraction <= 1:
            raise InputError(f"criterion fraction must be in (0, 1], got {self.fraction}")
        for name in ("hold", "tolerance", "sample_period"):
            if not getattr(self, name) > 0:
                raise InputError(f"criterion {name} must be positive, got {getattr(self, name)}")
        if self.velocity_tolerance is not None and not self.velocity_tolerance > 0:
            raise InputError(f"criterion velocity_tolerance must be positive, got {self.velocity_tolerance}")

    def margin(self, system: System, goal: np.ndarray, Q: np.ndarray, V: np.ndarray) -> np.ndarray:
        """How far inside the success region each state is (>= 0 inside), shape Q.shape[:-1]."""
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
        outside the region over the last ``hold`` seconds (0 when inside)."""
        stride = max(1, int(round(self.sample_period / (t[1] - t[0])))) if len(t) > 1 else 1
        keep = np.unique(np.r_[np.arange(0, len(t), stride), len(t) - 1])
        t, margin = t[keep], self.margin(system, goal, Q[keep], V[keep])
        # inside from sample k to the end, for every k
        stays = np.logical_and.accumulate((margin >= 0)[::-1], axis=0)[::-1]
        entered = stays.any(axis=0)
        time = np.where(entered, t[np.argmax(stays, axis=0)], np.nan)
        success = entered & (time <= t[-1] - self.hold + 1e-9) & (t[-1] - t[0] >= self.hold)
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


# -- one work item ------------------------------------------------------------


@dataclass(frozen=True)
class Runs:
    """One picklable work item: closed-loop runs of one recipe from the rows of
    ``Q0``/``V0`` (each (N, n)), under ``perturbation`` (None: the nominal
    plant). Stochastic effects of row i draw from ``SeedSequence(seed + (i,))``.
    """

    key: str
    system: SystemSpec
    recipe: Callable[[System], object]
    Q0: np.ndarray
    V0: np.ndarray
    duration: float
    dt: float
    criterion: Criterion
    perturbation: Perturbation | None = None
    seed: tuple[int, ...] = ()


def run(item: Runs) -> list[dict]:
    """Simulate a work item; one result dict per initial state.

    Nominal plants with a controller that has a batched law run on
    :func:`~underact.batch.simulate_batch`; otherwise, or when a batched run
    diverges, state by state with :func:`~underact.simulate`. Each result
    has ``success``, ``swing_up_time`` (None if never), ``energy`` (J, the
    integral of |tau . q2dot|), ``peak_torque`` (N m), ``integrated_torque``
    (N m s, of |tau|), ``smoothness`` (N m, the total variation of tau),
    ``shortfall`` (see :meth:`Criterion.evaluate`), ``final_q``, ``final_v``
    and ``error`` (the message of a diverged run, else None).
    """
    nominal = item.system.build()
    controller = item.recipe(nominal)
    goal = getattr(getattr(controller, "balance", None), "goal", None)
    goal = nominal.upright_configuration() if goal is None else goal
    if item.perturbation is None and len(item.Q0) > 1 and _batchable(controller, nominal, item):
        try:
            traj = simulate_batch(nominal, controller, item.Q0, item.V0, item.duration, item.dt,
                                  record_every=1, threads=1)
            return _results(nominal, goal, item.criterion, traj.t, traj.q, traj.v, traj.tau)
        except SimulationError:
            pass  # one run diverged: redo them one by one so only that one fails
    return [_single(item, nominal, controller, goal, row) for row in range(len(item.Q0))]


def _batchable(controller, system: System, item: Runs) -> bool:
    try:
        control_batch(controller, 0.0, item.Q0[:1], item.V0[:1], BatchDynamics(system, 1))
    except InputError:
        return False
    return True


_RESULT_KEYS = ("success", "swing_up_time", "energy", "peak_torque", "integrated_torque", "smoothness",
                "shortfall", "final_q", "final_v", "error")


def _single(item: Runs, nominal: System, controller, goal: np.ndarray, row: int) -> dict:
    plant = nominal
    if item.perturbation is not None:
        seed = np.random.SeedSequence(list(item.seed) + [row])
        plant, controller = item.perturbation.apply(item.system, nominal, controller, seed,
                                                    item.duration - item.criterion.hold)
    try:
        traj = simulate(plant, controller, item.Q0[row], item.V0[row], item.duration, item.dt)
    except SimulationError as err:
        return {**dict.fromkeys(_RESULT_KEYS), "success": False, "error": str(err)}
    return _results(nominal, goal, item.criterion, traj.t, traj.q[:, None], traj.v[:, None],
                    traj.tau[:, None])[0]


def _results(system: System, goal: np.ndarray, criterion: Criterion, t, Q, V, TAU) -> list[dict]:
    """Result dicts from samples t (T,), Q/V (T, N, n), TAU (T, N, m)."""
    success, time, shortfall = criterion.evaluate(system, goal, t, Q, V)
    step = np.diff(t)[:, None]  # tau[k] acts over [t_k, t_k+1)
    energy = np.sum(np.abs(np.sum(TAU[:-1] * V[:-1][..., system.active_index], axis=-1)) * step, axis=0)
    integrated = np.sum(np.sum(np.abs(TAU[:-1]), axis=-1) * step, axis=0)
    variation = np.sum(np.abs(np.diff(TAU, axis=0)), axis=(0, 2))
    peak = np.max(np.abs(TAU), axis=(0, 2))
    return [{
        "success": bool(success[i]),
        "swing_up_time": None if np.isnan(time[i]) else float(time[i]),
        "energy": float(energy[i]),
        "peak_torque": float(peak[i]),
        "integrated_torque": float(integrated[i]),
        "smoothness": float(variation[i]),
        "shortfall": float(shortfall[i]),
        "final_q": Q[-1, i].tolist(),
        "final_v": V[-1, i].tolist(),
        "error": None,
    } for i in range(Q.shape[1])]


def run_all(items: Sequence[Runs], executor: Executor | None = None, journal: Journal | None = None,
            progress: bool | None = None, desc: str = "runs", function: Callable = run) -> list:
    """:func:`run` (or ``function``) for every work item, through ``executor``,
    resuming from ``journal``: :func:`~underact.executors.map_items`."""
    return map_items(function, items, executor, journal, progress, desc)


# -- the battery ----------------------------------------------------------------


@dataclass
class BatteryResult:
    """Outcome of :func:`battery`.

    ``system`` is the robot's name, ``nominal`` the unperturbed run's
    result; ``records`` has one dict per perturbed run: ``effect``,
    ``category``, ``size``, ``link`` (the URDF link of a mass, COM or
    inertia factor, else None), ``repeat`` and the result keys of :func:`run`.
    """

    system: str
    recipe: dict
    nominal: dict
    records: list[dict]
    units: dict[str, str]

    def effect_success(self) -> dict[str, list[tuple[float, float]]]:
        """Per effect, (size, success fraction) for each size tried."""
        table: dict[str, dict[float, list[bool]]] = {}
        for record in self.records:
            table.setdefault(record["effect"], {}).setdefault(record["size"], []).append(record["success"])
        return {effect: [(size, float(np.mean(hits))) for size, hits in sizes.items()]
                for effect, sizes in table.items()}

    def category_success(self) -> dict[str, float]:
        """Per category, the fraction of its runs that succeeded."""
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
        """A plain-text table: success per effect size, per category, overall."""
        nominal = "balanced" if self.nominal["success"] else "NOT balanced"
        when = self.nominal.get("swing_up_time")
        lines = [f"{self.system}, {self.recipe['method']}: nominal run {nominal}"
                 + (f" at {when:.2f} s" if when is not None else ""),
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
        """Write :meth:`to_dict` as JSON."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1))
        return path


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
        :func:`~underact.executors.executor_scope`).
    out
        JSON-lines journal of finished runs (resumed when it exists).
    progress
        Show a progress bar (default: when stderr is a terminal).

    Raises
    ------
    InputError
        An unknown effect, a size of the wrong sign, bad gains or a
        non-positive torque limit: before any simulation starts.
    """
    recipe = make_recipe(system, method, torque_limit, gains)
    criterion = criterion or Criterion()
    plan = _plan(system, effects, ranges, repeats)
    spec = SystemSpec.of(system)
    q0, v0 = system.check_state(system.hanging_configuration() if q0 is None else q0,
                                np.zeros(system.n) if v0 is None else v0)
    common = dict(system=spec, recipe=recipe, Q0=q0[None], V0=v0[None], duration=duration, dt=dt,
                  criterion=criterion)
    items = [Runs(key="nominal", **common)]
    items += [Runs(key=f"{p.effect}/{p.size!r}/{p.link}/{repeat}", perturbation=p,
                   seed=(seed, list(EFFECTS).index(p.effect), size_index, p.link or 0, repeat), **common)
              for p, size_index, repeat in plan]
    header = {"job": "battery", "system": spec.describe(), "recipe": recipe.describe(system),
              "criterion": asdict(criterion), "duration": duration, "dt": dt, "seed": seed,
              "q0": q0, "v0": v0}
    journal = Journal(out, header) if out is not None else None
    results = run_all(items, executor, journal, progress, desc="robustness")
    records = [{"effect": p.effect, "category": EFFECTS[p.effect].category, "size": p.size,
                "link": None if p.link is None else link_name(system.model, p.link), "repeat": repeat,
                **result[0]} for (p, _, repeat), result in zip(plan, results[1:])]
    return BatteryResult(system.model.name, recipe.describe(system), results[0][0], records,
                         {name: EFFECTS[name].unit for name in dict.fromkeys(r["effect"] for r in records)})


def _plan(system: System, effects, ranges, repeats: int) -> list[tuple[Perturbation, int, int]]:
    """(perturbation, size index, repeat) of every perturbed run, validated."""
    names = list(EFFECTS) if effects is None else list(effects)
    ranges = dict(ranges or {})
    for name in [*names, *ranges]:
        find_effect(name)
    if int(repeats) != repeats or repeats < 1:
        raise InputError(f"repeats must be a positive integer, got {repeats}")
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


def plot_battery(result: BatteryResult, path: str | Path | None = None):
    """Success fraction against the size of each effect, one panel per effect,
    the nominal run marked at the no-effect size. Returns the Figure (and
    writes it when ``path`` is given)."""
    from .plots import save_figure  # selects the Agg backend first
    import matplotlib.pyplot as plt

    curves = result.effect_success()
    columns = min(4, max(1, len(curves)))  # no empty panels for a short battery
    rows = -(-len(curves) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.6 * rows), squeeze=False,
                             constrained_layout=True)
    nominal = 1.0 if result.nominal["success"] else 0.0
    for ax, (effect, points) in zip(axes.flat, curves.items()):
        sizes, fractions = zip(*sorted([(EFFECTS[effect].zero, nominal), *points]))
        ax.plot(sizes, fractions, "o-", color="#1f77b4")
        ax.plot([EFFECTS[effect].zero], [nominal], "s", color="#2ca02c", label="nominal")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{effect} ({EFFECTS[effect].category})", fontsize="medium")
        ax.set_xlabel(result.units[effect])
        ax.grid(True, alpha=0.3)
    for ax in axes.flat[len(curves):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("success")
    fig.suptitle(f"{result.system}, {result.recipe['method']}: overall score {result.score:.0%}")
    if path is not None:
        save_figure(fig, path)
    return fig
