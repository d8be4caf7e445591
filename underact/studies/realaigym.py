"""The RealAIGym robustness leaderboard (v2): its plant, its effects, its
runs and its scores, as dfki-ric-underactuated-lab's ``double_pendulum``
defines them (``analysis/benchmark.py``, ``simulation/perturbations.py``,
``leaderboard/{acrobot,pendubot}/robustness_v2/``).

Every run starts exactly at hanging rest and lasts 10 s of RK4 with the
torque held over each 2 ms step; the controller keeps the nominal model
(built once, reset before each run) and its limit of 6 N m on the active
joint. Six categories, 722 runs per robot and controller:

1. ``model``: one parameter of the plant at a time, 21 levels each, one run
   per level (:data:`MODEL_PARAMETERS`); the plant is then
   :class:`DoublePendulumPlant`, RealAIGym's own equations of motion;
2. ``velocity_noise``: N(0, sigma^2) on both measured velocities, sigma in
   linspace(0, 0.5), 10 runs per level;
3. ``torque_noise``: N(0, sigma^2) on the active torque before the clip,
   sigma in linspace(0, 1.1), 10 runs per level;
4. ``response``: ``applied = last + k (command - last)``, k in
   linspace(0.1, 2.0), one run per level;
5. ``delay``: positions and velocities measured k = 0 ... 20 steps late
   (the start state until there is history), one run per level;
6. ``pushes``: 50 runs, each with RealAIGym's three Gaussian torque pulses
   per joint (:func:`push_pulses`); only the active joint's act (their plant
   multiplies the torque by the actuation matrix), after the clip.

A run succeeds when its final state is within 0.35 rad of the upright in
both joints and its velocities below 1 rad/s (:func:`final_state_success`).
A noise level passes when more than half its runs succeed; the other
categories count successes; the overall score is the mean of the six
(:func:`category_scores`). RealAIGym seeds nothing; here every run draws
from its own seed, so a rerun gives the same numbers.

The effects are :mod:`underact.studies.perturbations`' wrappers
(:class:`VelocityNoise`, :class:`TorqueNoise` with the clip,
:class:`TorqueResponse`, :class:`MeasurementDelay`,
:class:`GaussianPushes`), run through the study machinery
(:func:`~underact.studies.executors.map_items`: any executor, a progress
bar, a resumable journal).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from .._kernels.double_pendulum import double_pendulum_accelerations
from .._kernels.stepping import DoublePendulum
from ..control import StateEstimator, swing_up
from ..exceptions import InputError, SimulationError, UnderactError
from ..model import models
from ..model.system import System, load
from ..simulation.metrics import REALAIGYM_DURATION, REALAIGYM_STEP
from ..simulation.simulate import simulate
from .executors import map_items
from .journal import open_journal
from .perturbations import GaussianPushes, MeasurementDelay, TorqueNoise, TorqueResponse, VelocityNoise

__all__ = ["DT", "DURATION", "TORQUE_LIMIT", "ROBOTS", "METHODS", "ESTIMATED", "MODEL_PARAMETERS", "CATEGORIES",
           "CATEGORY_ORDER",
           "PUBLISHED_ROBUSTNESS", "DoublePendulumParameters", "DoublePendulumPlant", "ProtocolRun",
           "protocol_runs", "run_protocol_item", "estimated", "final_state_success", "push_pulses", "category_scores",
           "refusal", "robustness"]

#: The protocol's step (s), duration (s) and limit on the active joint (N m).
DT, DURATION, TORQUE_LIMIT = REALAIGYM_STEP, REALAIGYM_DURATION, 6.0
ROBOTS = ("acrobot", "pendubot")

#: underact's entries: label -> swing_up arguments, and whether a
#: :class:`StateEstimator` filters what the controller measures.
METHODS = {
    "collocated": dict(method="collocated"),
    "noncollocated": dict(method="noncollocated"),
    "energy (collocated)": dict(method="energy"),
    "optimized (TVLQR)": dict(method="optimized", tracking="tvlqr"),
    "optimized (PFL tracking)": dict(method="optimized", tracking="pfl"),
    "optimized (non-collocated tracking)": dict(method="optimized", tracking="noncollocated"),
}
#: Entries of the robustness protocol only: the recipe seen through a state
#: estimator; the recovery entry gives a lost plan up for the collocated
#: swing-up (:class:`~underact.control.Recovery`), with torque ten times
#: dearer than the recipe's default in the tracking and balance (both
#: chosen on this protocol itself: docs/robustness.md).
ESTIMATED = {
    "energy + estimator": dict(method="energy"),
    "optimized (TVLQR) + estimator": dict(method="optimized", tracking="tvlqr"),
    "optimized (TVLQR) + recovery + estimator": dict(
        method="optimized", tracking="tvlqr", recovery="collocated", torque_weight=100.0),
}
#: The estimator's noise model: velocity noise (rad/s) and model error (in w0^2).
ESTIMATOR_VELOCITY_NOISE, ESTIMATOR_ACCELERATION = 0.25, 1.0

#: The model category's parameters and their 21 levels: absolute values for
#: the motor inertia (kg m^2), damping (N m s/rad) and Coulomb friction
#: (N m); factors of the nominal value for the others.
MODEL_PARAMETERS = {
    "Ir": ("absolute", np.linspace(0.0, 1e-4, 21)),
    "m1r1": ("factor", np.linspace(0.75, 1.25, 21)),
    "I1": ("factor", np.linspace(0.75, 1.25, 21)),
    "b1": ("absolute", np.linspace(-0.1, 0.1, 21)),
    "cf1": ("absolute", np.linspace(-0.2, 0.2, 21)),
    "m2r2": ("factor", np.linspace(0.75, 1.25, 21)),
    "m2": ("factor", np.linspace(0.75, 1.25, 21)),
    "I2": ("factor", np.linspace(0.75, 1.25, 21)),
    "b2": ("absolute", np.linspace(-0.1, 0.1, 21)),
    "cf2": ("absolute", np.linspace(-0.2, 0.2, 21)),
}

#: The other categories: their levels and runs per level.
CATEGORIES = {
    "velocity_noise": (np.linspace(0.0, 0.5, 21), 10),
    "torque_noise": (np.linspace(0.0, 1.1, 21), 10),
    "response": (np.linspace(0.1, 2.0, 21), 1),
    "delay": (np.arange(21.0), 1),
    "pushes": (np.zeros(1), 50),
}
#: Category names in the leaderboard's order.
CATEGORY_ORDER = ("model", *CATEGORIES)

#: Published v2 rows (model, velocity noise, torque noise, response, delay,
#: pushes as fractions), from real_ai_gym_leaderboard's robustness_v2 tables.
PUBLISHED_ROBUSTNESS = {
    "acrobot": {
        "History SAC": (0.581, 0.238, 1.0, 1.0, 0.905, 0.78),
        "AR-EAPO": (0.676, 0.286, 1.0, 1.0, 0.762, 0.64),
        "TVLQR": (0.481, 0.190, 1.0, 0.952, 0.238, 0.78),
        "iLQR MPC": (0.067, 0.095, 0.905, 0.524, 0.048, 0.42),
    },
    "pendubot": {
        "AR-EAPO": (0.876, 0.810, 1.0, 1.0, 0.810, 0.98),
        "History SAC": (0.681, 0.476, 1.0, 1.0, 1.0, 0.46),
        "TVLQR": (0.629, 0.905, 1.0, 1.0, 0.429, 0.64),
        "iLQR MPC": (0.319, 0.905, 1.0, 1.0, 0.381, 0.44),
    },
}


# -- the plant ----------------------------------------------------------------


@dataclass(frozen=True)
class DoublePendulumParameters:
    """RealAIGym's double pendulum: masses (kg), link 1's length, the COM
    distances from the joints (m), inertias about the joint axes (kg m^2),
    gravity (m/s^2), the motor inertia (kg m^2) with its gear ratio, viscous
    damping (N m s/rad) and Coulomb friction (N m) per joint."""

    m1: float
    m2: float
    l1: float
    r1: float
    r2: float
    I1: float
    I2: float
    g: float
    Ir: float = 0.0
    gr: float = 6.0
    b1: float = 0.0
    b2: float = 0.0
    cf1: float = 0.0
    cf2: float = 0.0

    @classmethod
    def of(cls, system: System) -> DoublePendulumParameters:
        """The parameters of a planar two-link System (read from its Pinocchio
        model, so the bundled URDF stays the one source of the numbers).

        Parameters
        ----------
        system
            A two-joint planar chain (the bundled RealAIGym robots).

        Returns
        -------
        DoublePendulumParameters
        """
        model = system.model
        if system.n != 2:
            raise InputError(f"{system.source}: the RealAIGym plant is a double pendulum, not n = {system.n}")
        values = {}
        for index, joint in ((1, 1), (2, 2)):
            body = model.inertias[joint]
            axis = system.rigid_body().axis[joint - 1]
            c = np.asarray(body.lever)
            values[f"m{index}"] = body.mass
            values[f"r{index}"] = float(np.sqrt(c @ c - (axis @ c) ** 2))
            values[f"I{index}"] = float(axis @ np.asarray(body.inertia) @ axis + body.mass * (c @ c - (axis @ c) ** 2))
        return cls(l1=float(np.linalg.norm(model.jointPlacements[2].translation)), g=system.gravity, **values)

    def edited(self, parameter: str, value: float) -> DoublePendulumParameters:
        """The parameters with one changed as the model category does:
        ``Ir``, ``b1``, ``b2``, ``cf1``, ``cf2`` set to ``value``; ``m1r1`` and
        ``m2r2`` scale the COM distance (mass and joint-axis inertia kept),
        ``m2``, ``I1``, ``I2`` scale themselves (the others kept).

        Parameters
        ----------
        parameter
            A name of :data:`MODEL_PARAMETERS`.
        value
            The absolute value, or the factor.

        Returns
        -------
        DoublePendulumParameters
        """
        if parameter not in MODEL_PARAMETERS:
            raise InputError(f"unknown model parameter {parameter!r}; known: {', '.join(MODEL_PARAMETERS)}")
        if MODEL_PARAMETERS[parameter][0] == "absolute":
            return replace(self, **{parameter: float(value)})
        field = {"m1r1": "r1", "m2r2": "r2"}.get(parameter, parameter)
        return replace(self, **{field: getattr(self, field) * float(value)})


class DoublePendulumPlant(System):
    """A System whose forward dynamics are RealAIGym's equations of motion
    for :class:`DoublePendulumParameters` (``plant.py``, with the motor
    inertia ``Ir [[gr^2 + 1, -gr], [-gr, gr^2]]``, friction
    ``b qdot + cf atan(100 qdot)`` and the torque on the active joint only);
    everything else (joints, partition, configurations) is the nominal
    system's. With the nominal parameters it equals the nominal URDF's
    dynamics to rounding.

    Parameters
    ----------
    nominal
        The nominal System (a bundled RealAIGym robot).
    parameters
        The plant's parameters.
    """

    def __init__(self, nominal: System, parameters: DoublePendulumParameters) -> None:
        super().__init__(nominal.model, passive=list(nominal.passive_joints), gravity=nominal.gravity,
                         source=f"{nominal.source} (RealAIGym plant)", upright=nominal.upright_configuration(),
                         hanging=nominal.hanging_configuration())
        self.parameters = parameters
        self._parameters = np.array([getattr(parameters, f.name) for f in fields(parameters)])
        self._full = np.zeros(2)

    def accelerations(self, q_pin: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        self._full[self.active_index] = tau  # the passive entry stays zero
        cos_sin = q_pin if self.model.nq == 4 else np.ravel(np.column_stack([np.cos(q_pin), np.sin(q_pin)]))
        return double_pendulum_accelerations(self._parameters, cos_sin, v, self._full)

    def compiled_dynamics(self) -> DoublePendulum:
        """The same equations for the compiled RK4 step (:class:`~underact.model.integration.RK4Stepper`).

        Returns
        -------
        DoublePendulum
        """
        return DoublePendulum(self._parameters.copy())


# -- the runs -----------------------------------------------------------------


@dataclass(frozen=True)
class ProtocolRun:
    """One run of the protocol (picklable).

    Attributes
    ----------
    key : str
        Unique within a job (the journal's key).
    robot : str
        ``"acrobot"`` or ``"pendubot"``.
    method : str
        A label of :data:`METHODS` or of the estimator entries.
    category : str
        One of :data:`CATEGORY_ORDER`.
    parameter : str or None
        The model parameter (model category only).
    level : int
        The level's index (0-20).
    value : float
        The level: the parameter's value or factor, a noise sigma, the
        response gain, the delay in steps (0 for pushes).
    repetition : int
        The run's index within its level.
    seed : tuple of int
        The run's own seed (noise and pushes).
    """

    key: str
    robot: str
    method: str
    category: str
    parameter: str | None
    level: int
    value: float
    repetition: int
    seed: tuple[int, ...]


def protocol_runs(robot: str, method: str, quick: bool = False, seed: int = 0) -> list[ProtocolRun]:
    """Every run of the protocol for one robot and controller, in the
    leaderboard's order (722; ``quick``: the first, middle and last level of
    each category and of two model parameters, one run each, and two pushes).

    Parameters
    ----------
    robot
        ``"acrobot"`` or ``"pendubot"``.
    method
        An entry label (:data:`METHODS` or the estimator entries).
    quick
        The short version (for the test suite).
    seed
        The base seed of every run's own seed.

    Returns
    -------
    list of ProtocolRun
    """
    if robot not in ROBOTS:
        raise InputError(f"robot must be one of {ROBOTS}, got {robot!r}")
    if method not in {**METHODS, **ESTIMATED}:
        raise InputError(f"unknown method {method!r}; known: {', '.join({**METHODS, **ESTIMATED})}")
    pick = (lambda values: [0, len(values) // 2, len(values) - 1]) if quick else (lambda values: range(len(values)))
    runs = []

    def add(category, parameter, level, value, repetition):
        index = len(runs)
        key = f"{robot}/{method}/{category}/{parameter or '-'}/{level}/{repetition}"
        runs.append(ProtocolRun(key, robot, method, category, parameter, level, float(value), repetition,
                                (seed, ROBOTS.index(robot), CATEGORY_ORDER.index(category), index)))

    for parameter in list(MODEL_PARAMETERS)[:2] if quick else MODEL_PARAMETERS:
        values = MODEL_PARAMETERS[parameter][1]
        for level in pick(values):
            add("model", parameter, level, values[level], 0)
    for category, (values, repetitions) in CATEGORIES.items():
        repetitions = 2 if quick and category == "pushes" else 1 if quick else repetitions
        for level in ([0] if category == "pushes" else pick(values)):
            for repetition in range(repetitions):
                add(category, None, level, values[level], repetition)
    return runs


@functools.cache
def _nominal(robot: str) -> System:
    return load(models.path(f"realaigym_{robot}"))


@functools.cache
def _controller(robot: str, method: str):
    """The entry's controller, built once per process (a plan costs seconds)."""
    system = _nominal(robot)
    if method in METHODS:
        return swing_up(system, torque_limit=TORQUE_LIMIT, **METHODS[method])
    return estimated(system, swing_up(system, torque_limit=TORQUE_LIMIT, **ESTIMATED[method]))


def estimated(system: System, controller) -> StateEstimator:
    """``controller`` behind the estimator entries' :class:`StateEstimator`
    (the protocol's step; velocity noise :data:`ESTIMATOR_VELOCITY_NOISE`,
    model error :data:`ESTIMATOR_ACCELERATION` w0^2).

    Parameters
    ----------
    system
        The controller's model.
    controller
        The controller that gets the estimate.

    Returns
    -------
    StateEstimator
    """
    from ..model.scales import natural_frequency

    return StateEstimator(controller, system, DT, velocity_noise=ESTIMATOR_VELOCITY_NOISE,
                          acceleration_noise=ESTIMATOR_ACCELERATION * natural_frequency(system) ** 2)


def push_pulses(rng: np.random.Generator, duration: float = DURATION) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RealAIGym's random pushes of one run: three Gaussian pulses per joint.

    Six centres ``mu_0 = 1 + 0.5 U``, ``mu_i = mu_(i-1) + 1 + 0.5 U`` (the
    spacing leaves room for seven seconds in ten), shuffled and dealt three
    per joint; widths ``0.05 + 0.05 U`` s; amplitudes ``a = U(-4.5, 4.5)``
    pushed away from zero by 0.5 (so 0.5 <= |a| <= 5 N m).

    Parameters
    ----------
    rng
        The run's generator.
    duration
        The run's length (s).

    Returns
    -------
    centres, widths, amplitudes : numpy.ndarray
        (2, 3) each, row j for joint j (s, s, N m).
    """
    count, spacing = 6, 1.0
    wiggle = (duration - (count + 1) * spacing) / count
    centres = np.empty(count)
    centres[0] = spacing + rng.uniform() * wiggle
    for i in range(1, count):
        centres[i] = centres[i - 1] + spacing + rng.uniform() * wiggle
    rng.shuffle(centres)
    widths = 0.05 + rng.uniform(size=(2, 3)) * 0.05
    amplitudes = rng.uniform(-4.5, 4.5, size=(2, 3))
    amplitudes += 0.5 * np.sign(amplitudes)
    return centres.reshape(2, 3), widths, amplitudes


def run_protocol_item(run: ProtocolRun) -> dict:
    """Simulate one run; ``{"success", "final", "error"}`` (``final``: q1, q2,
    v1, v2 at t = 10 s; ``error``: the message of a diverged run).

    Parameters
    ----------
    run
        The run.

    Returns
    -------
    dict
    """
    nominal = _nominal(run.robot)
    controller, plant = _controller(run.robot, run.method), nominal
    seed = np.random.SeedSequence(list(run.seed))
    limit = np.full(nominal.n_active, TORQUE_LIMIT)
    if run.category == "model":
        plant = DoublePendulumPlant(nominal, DoublePendulumParameters.of(nominal).edited(run.parameter, run.value))
    elif run.category == "velocity_noise":
        controller = VelocityNoise(controller, run.value, seed)
    elif run.category == "torque_noise":
        controller = TorqueNoise(controller, run.value, seed, limit=limit)
    elif run.category == "response":
        controller = TorqueResponse(controller, run.value, limit=limit)
    elif run.category == "delay":
        controller = MeasurementDelay(controller, run.value * DT)
    elif run.category == "pushes":
        centres, widths, amplitudes = push_pulses(np.random.default_rng(seed))
        active = nominal.active_index  # the passive joint's pulses do nothing in their plant
        controller = GaussianPushes(controller, centres[active], widths[active], amplitudes[active])
    try:
        trajectory = simulate(plant, controller, np.zeros(2), np.zeros(2), duration=DURATION, dt=DT)
    except SimulationError as err:
        return {"success": False, "final": None, "error": str(err)}
    q, v = trajectory.q[-1], trajectory.v[-1]
    return {"success": final_state_success(q, v), "final": [*q.tolist(), *v.tolist()], "error": None}


def final_state_success(q, v) -> bool:
    """RealAIGym's test of a run: the final state, angles wrapped (q1 to
    [0, 2 pi), q2 to [-pi, pi)), within 0.35 rad of (pi, 0) and with both
    velocities below 1 rad/s, all strictly.

    Parameters
    ----------
    q, v
        The final positions and velocities (2,) (rad, rad/s).

    Returns
    -------
    bool
    """
    q1 = np.mod(q[0], 2 * np.pi)
    q2 = np.mod(q[1] + np.pi, 2 * np.pi) - np.pi
    return bool(abs(q1 - np.pi) < 0.35 and abs(q2) < 0.35 and abs(v[0]) < 1.0 and abs(v[1]) < 1.0)


def category_scores(runs: Sequence[ProtocolRun], results: Sequence[dict]) -> dict[str, float]:
    """The six category scores and the overall one.

    ``model``, ``response``, ``delay`` and ``pushes``: the fraction of runs
    that succeed. ``velocity_noise`` and ``torque_noise``: the fraction of
    levels at which more than half the runs succeed. ``overall``: the mean
    of the six.

    Parameters
    ----------
    runs
        The runs (of one robot and method).
    results
        Their results, in the same order (each with ``success``).

    Returns
    -------
    dict
        Category name -> score in [0, 1], and ``"overall"``.
    """
    scores = {}
    for category in CATEGORY_ORDER:
        chosen = [(run, result) for run, result in zip(runs, results) if run.category == category]
        if not chosen:
            raise InputError(f"no runs of the {category} category")
        if category in ("velocity_noise", "torque_noise"):
            levels: dict[int, list[bool]] = {}
            for run, result in chosen:
                levels.setdefault(run.level, []).append(bool(result["success"]))
            scores[category] = float(np.mean([np.mean(outcomes) > 0.5 for outcomes in levels.values()]))
        else:
            scores[category] = float(np.mean([bool(result["success"]) for _, result in chosen]))
    scores["overall"] = float(np.mean([scores[c] for c in CATEGORY_ORDER]))
    return scores


def refusal(error: UnderactError) -> str:
    """Why a method refuses a robot, as a table prints it: the error's
    message without the file it names first.

    Parameters
    ----------
    error
        What building the method's controller raised.

    Returns
    -------
    str
    """
    return str(error).split(": ", 1)[-1]


def _known_names(given, known, label: str) -> list[str]:
    """``given`` as a list of names, each one of ``known``."""
    if isinstance(given, str) or not hasattr(given, "__iter__"):
        raise InputError(f"{label} must be a list of names, got {given!r}")
    given = list(given)  # once: a generator is used up by a look
    if not all(isinstance(name, str) for name in given):
        raise InputError(f"{label} must be a list of names, got {given!r}")
    unknown = [name for name in given if name not in known]
    if unknown:
        raise InputError(f"unknown {label} {unknown}; the protocol knows {list(known)}")
    return given


def robustness(robots: Sequence[str] = ROBOTS, methods: Sequence[str] | None = None, quick: bool = False,
               seed: int = 0, executor: Executor | None = None, out: str | Path | None = None,
               progress: bool | None = None) -> dict[str, dict[str, dict[str, float]]]:
    """Run the protocol for each robot and method.

    Parameters
    ----------
    robots
        Which robots.
    methods
        Entry labels (default: every one of :data:`METHODS` and the
        estimator entries).
    quick
        The short version of each protocol (:func:`protocol_runs`).
    seed
        The base seed.
    executor
        Where the runs go (default: a local process pool); a Dask client's
        ``get_executor()`` works too.
    out
        A JSON-lines journal of finished runs, resumed when it exists.
    progress
        Show a progress bar (default: when stderr is a terminal).

    Returns
    -------
    dict
        robot -> method -> :func:`category_scores`, or ``{"refused": why}``
        for a method that refuses the robot.
    """
    known = {**METHODS, **ESTIMATED}
    robots = _known_names(robots, ROBOTS, "robots")
    methods = _known_names(list(known) if methods is None else methods, known, "methods")
    refused = {}
    for robot in robots:
        for method in methods:
            try:  # refused before any run, by name, as swing_up refuses
                _controller(robot, method)
            except UnderactError as err:
                refused[robot, method] = refusal(err)
    runs = [run for robot in robots for method in methods if (robot, method) not in refused
            for run in protocol_runs(robot, method, quick, seed)]
    header = {"study": "realaigym robustness v2", "quick": quick, "seed": seed}
    with open_journal(out, header) as journal:
        results = map_items(run_protocol_item, runs, executor, journal, progress, "robustness",
                            preload=(__name__,))
    table: dict[str, dict[str, dict]] = {}
    for robot in robots:
        for method in methods:
            if (robot, method) in refused:
                table.setdefault(robot, {})[method] = {"refused": refused[robot, method]}
                continue
            chosen = [(run, result) for run, result in zip(runs, results)
                      if run.robot == robot and run.method == method]
            table.setdefault(robot, {})[method] = category_scores(*zip(*chosen))
    return table
