"""One work item of a study, and running many through any executor.

A :class:`WorkItem` is closed-loop runs of one controller from several
initial states under one perturbation (or none). :func:`run` simulates one;
:func:`run_all` maps many over any :class:`concurrent.futures.Executor`
(:mod:`underact.studies.executors`), resuming from a journal.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..exceptions import InputError, SimulationError
from ..model.batch import BatchDynamics
from ..model.system import System
from ..simulation.batch import control_batch, simulate_batch
from ..simulation.checks import check_steps
from ..simulation.compiled import compiled_program
from ..simulation.simulate import simulate
from .criterion import Criterion
from .executors import map_items
from .journal import Journal
from .perturbations import Perturbation
from .specs import SystemSpec

__all__ = ["WorkItem", "run", "run_all", "RESULT_KEYS"]


@dataclass(frozen=True)
class WorkItem:
    """One picklable work item: closed-loop runs of one controller from the rows of
    ``Q0``/``V0`` (each (N, n)), under ``perturbation`` (None: the nominal
    plant). Stochastic effects of row i draw from ``SeedSequence(seed + (i,))``.
    A bad ``duration`` or ``dt``, or a duration shorter than the
    criterion's ``hold`` (no run could succeed), raises :class:`InputError`
    as the item is made, so a study refuses it before it opens a journal or
    starts a run.
    """

    key: str
    system: SystemSpec
    controller: Callable[[System], object]
    Q0: np.ndarray
    V0: np.ndarray
    duration: float
    dt: float
    criterion: Criterion
    perturbation: Perturbation | None = None
    seed: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        check_steps(self.duration, self.dt, None, 1)
        if self.duration < self.criterion.hold:
            raise InputError(f"duration {self.duration:g} s is shorter than the criterion's hold "
                             f"{self.criterion.hold:g} s: no run could succeed")


def run(item: WorkItem) -> list[dict]:
    """Simulate a work item; one result dict per initial state.

    Nominal plants with a controller that has a batched law run on
    :func:`~underact.simulation.batch.simulate_batch`; otherwise, or when a batched run
    diverges, state by state with :func:`~underact.simulate`. Each result
    has ``success``, ``swing_up_time`` (None if never), ``energy`` (J, the
    integral of |tau . q2dot|), ``peak_torque`` (N m), ``integrated_torque``
    (N m s, of |tau|), ``smoothness`` (N m, the total variation of tau),
    ``shortfall`` (see :meth:`Criterion.evaluate`), ``final_q``, ``final_v``
    and ``error`` (the message of a diverged run, else None).
    """
    nominal = item.system.build()
    controller = item.controller(nominal)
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


def _batchable(controller, system: System, item: WorkItem) -> bool:
    if compiled_program(controller, system, "auto") is not None:
        return True
    try:
        control_batch(controller, 0.0, item.Q0[:1], item.V0[:1], BatchDynamics(system, 1))
    except InputError:
        return False
    except SimulationError:  # a batched law that overflows at this start: the batch fails, and is redone run by run
        return True
    return True


RESULT_KEYS = ("success", "swing_up_time", "energy", "peak_torque", "integrated_torque", "smoothness",
                "shortfall", "final_q", "final_v", "error")


def _single(item: WorkItem, nominal: System, controller, goal: np.ndarray, row: int) -> dict:
    plant = nominal
    if item.perturbation is not None:
        seed = np.random.SeedSequence(list(item.seed) + [row])
        plant, controller = item.perturbation.apply(item.system, nominal, controller, seed,
                                                    item.duration - item.criterion.hold)
    try:
        traj = simulate(plant, controller, item.Q0[row], item.V0[row], item.duration, item.dt)
    except SimulationError as err:
        return {**dict.fromkeys(RESULT_KEYS), "success": False, "error": str(err)}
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


def run_all(items: Sequence[WorkItem], executor: Executor | None = None, journal: Journal | None = None,
            progress: bool | None = None, desc: str = "runs", function: Callable = run) -> list:
    """:func:`run` (or ``function``) for every work item, through ``executor``,
    resuming from ``journal``: :func:`~underact.studies.executors.map_items`."""
    return map_items(function, items, executor, journal, progress, desc, preload=(__name__,))
