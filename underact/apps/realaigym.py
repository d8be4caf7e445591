"""The RealAIGym simulation leaderboard (v2) for underact's swing-ups.

dfki-ric-underactuated-lab's leaderboard scores swing-ups of their double
pendulum (design C.1, model 1.0 with motor inertia, damping and friction
zeroed) in simulation: RK4 with the torque held over each 2 ms step, 10 s
from exact hanging rest, 6 N m on the active joint, scored by
:func:`underact.simulation.metrics.realaigym_score`. This module runs every
underact method on the bundled ``realaigym_acrobot`` and
``realaigym_pendubot`` under that protocol and sets the results beside the
published rows (``underact realaigym``, ``benchmarks/realaigym.py``).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .._files import output_path
from ..control import swing_up
from ..exceptions import UnderactError
from ..model import models
from ..model.system import System, load
from ..simulation.metrics import realaigym_score
from ..simulation.simulate import simulate
from ..studies.realaigym import (
    CATEGORY_ORDER,
    DT,
    DURATION,
    METHODS,
    PUBLISHED_ROBUSTNESS,
    TORQUE_LIMIT,
    refusal,
)

__all__ = ["PUBLISHED", "METHODS", "Entry", "run_leaderboard", "format_leaderboard", "format_robustness"]

#: Published v2 rows (score, swing-up time s, energy J, torque cost, smoothness,
#: velocity cost), from real_ai_gym_leaderboard's leaderboards/*_v2.csv.
PUBLISHED = {
    "acrobot": {
        "History SAC": (0.655, 1.00, 8.08, 1.80, 0.010, 88.5),
        "AR-EAPO": (0.633, 1.39, 8.32, 1.52, 0.008, 117.96),
        "evolsac": (0.524, 0.96, 9.26, 2.71, 0.030, 96.56),
        "TVLQR (iLQR)": (0.504, 4.05, 10.43, 1.87, 0.016, 105.83),
        "iLQR Riccati": (0.396, 4.04, 10.55, 1.98, 0.067, 106.49),
        "iLQR MPC": (0.345, 4.86, 11.54, 2.68, 0.096, 110.4),
    },
    "pendubot": {
        "History SAC": (0.682, 1.15, 7.67, 2.36, 0.007, 62.07),
        "AR-EAPO": (0.659, 1.15, 7.72, 2.43, 0.010, 64.33),
        "evolsac": (0.596, 0.71, 9.83, 4.37, 0.014, 58.15),
        "iLQR Riccati": (0.536, 4.13, 9.53, 1.25, 0.005, 211.34),
        "TVLQR": (0.526, 4.13, 9.53, 1.26, 0.007, 211.12),
        "iLQR MPC": (0.353, 4.12, 9.91, 1.77, 0.083, 211.98),
    },
}

@dataclass
class Entry:
    """One underact method on one robot.

    Attributes
    ----------
    robot, method : str
        Which.
    score, swing_up_time, energy, torque_cost, smoothness, velocity_cost : float
        The v2 score and its terms (NaN when the method refused).
    success : bool
        Up at the end.
    peak_torque : float
        max |tau| over the run (N m).
    handover_step : float
        The largest torque change between two control steps around the
        switches to balance (N m; NaN without a switch).
    build_time : float
        Seconds to build the controller (planning included).
    note : str
        Why a method refused, else "".
    duration : float
        The run's simulated seconds (the protocol's 10, or a quick run's 2).
    """

    robot: str
    method: str
    score: float
    success: bool
    swing_up_time: float
    energy: float
    torque_cost: float
    smoothness: float
    velocity_cost: float
    peak_torque: float
    handover_step: float
    build_time: float
    note: str = ""
    duration: float = DURATION


def run_leaderboard(robots=("acrobot", "pendubot"), methods=None, duration: float = DURATION,
                    figures: str | Path | None = None) -> list[Entry]:
    """Every method of :data:`METHODS` on each robot, under the protocol.

    Parameters
    ----------
    robots
        Among ``"acrobot"`` and ``"pendubot"``.
    methods
        Labels of :data:`METHODS` (default: all).
    duration
        Simulated seconds (the protocol's 10; shorter for a smoke test).
    figures
        A folder for each run's time-history figure (None: none).

    Returns
    -------
    list of Entry
    """
    if figures is not None:  # every figure's file, before the first run
        for robot in robots:
            for label in methods or METHODS:
                output_path(_figure_path(figures, robot, label), (".png",), creates_folders=True)
    entries = []
    for robot in robots:
        system = load(models.path(f"realaigym_{robot}"))
        for label in methods or METHODS:
            entries.append(_run(system, robot, label, duration, figures))
    return entries


def _figure_path(figures: str | Path, robot: str, label: str) -> Path:
    """Where an entry's time-history figure goes: ``acrobot-optimized-TVLQR.png``."""
    return Path(figures) / f"{robot}-{label.replace(' ', '-').replace('(', '').replace(')', '')}.png"


def _run(system: System, robot: str, label: str, duration: float, figures) -> Entry:
    start = time.perf_counter()
    try:
        controller = swing_up(system, torque_limit=TORQUE_LIMIT, **METHODS[label])
    except UnderactError as err:
        nan = float("nan")
        return Entry(robot, label, nan, False, nan, nan, nan, nan, nan, nan, nan, time.perf_counter() - start,
                     note=refusal(err), duration=duration)
    build_time = time.perf_counter() - start
    trajectory = simulate(system, controller, np.zeros(system.n), np.zeros(system.n), duration=duration, dt=DT)
    score = realaigym_score(system, trajectory)
    if figures is not None:
        from ..viz.plots import plot_time_history, save_figure

        path = _figure_path(figures, robot, label)
        path.parent.mkdir(parents=True, exist_ok=True)
        save_figure(plot_time_history(trajectory, system, title=f"RealAIGym {robot}: {label}, {score}"), path)
    return Entry(robot, label, score.score, score.success, score.swing_up_time, score.energy, score.torque_cost,
                 score.smoothness, score.velocity_cost, float(np.max(np.abs(trajectory.tau))),
                 _handover_step(trajectory), build_time, duration=duration)


def _handover_step(trajectory) -> float:
    """The largest |tau[k+1] - tau[k]| within two steps of each switch to balance."""
    mode = trajectory.mode
    switches = np.flatnonzero((mode[1:] == "balance") & (mode[:-1] != "balance")) + 1
    if not switches.size:
        return float("nan")
    steps = np.abs(np.diff(trajectory.tau, axis=0)).max(axis=1)
    return float(max(steps[max(0, k - 2):k + 2].max() for k in switches))


def format_leaderboard(entries: list[Entry]) -> str:
    """One table per robot: underact's entries among the published ones, by score.

    Parameters
    ----------
    entries
        What :func:`run_leaderboard` returned.

    Returns
    -------
    str
        The tables.
    """
    lines = []
    for robot in dict.fromkeys(entry.robot for entry in entries):
        rows = [(values[0], f"{name} (published)", *values[1:], "", "") for name, values in PUBLISHED[robot].items()]
        for e in (e for e in entries if e.robot == robot):
            if e.note:
                rows.append((-1.0, f"underact {e.method}", None, None, None, None, None, "", f"refused: {e.note}"))
            else:
                rows.append((e.score, f"underact {e.method}", e.swing_up_time if e.success else None, e.energy,
                             e.torque_cost, e.smoothness, e.velocity_cost, f"{e.peak_torque:.2f}",
                             "" if np.isnan(e.handover_step) else f"{e.handover_step:.3f}"))
        width = _label_width(row[1] for row in rows)
        seconds = "/".join(f"{d:g}" for d in sorted({e.duration for e in entries if e.robot == robot}))
        runs = f"{seconds} s" if seconds == f"{DURATION:g}" else \
            f"underact's runs {seconds} s, the published {DURATION:g} s"
        lines.append(f"RealAIGym {robot} (v2, 6 N m, {runs}, RK4 at 2 ms)")
        lines.append(f"  {'entry':<{width}}{'score':>7}{'t up':>7}{'E [J]':>8}{'tau cost':>9}{'smooth':>8}{'vel':>9}"
                     f"{'peak':>7}{'step':>7}")
        for score, name, *terms, peak, step in sorted(rows, key=lambda row: -row[0]):
            if name.startswith("underact") and score < 0:
                lines.append(f"  {name:<{width}}{'-':>7}  {step}")
                continue
            t_up, energy, cost, smooth, vel = terms
            up = "-" if t_up is None else f"{t_up:.2f}"
            lines.append(f"  {name:<{width}}{score:>7.3f}{up:>7}{energy:>8.2f}{cost:>9.2f}{smooth:>8.3f}{vel:>9.1f}"
                         f"{peak:>7}{step:>7}")
        lines.append("")
    return "\n".join(lines).rstrip()


def _label_width(labels) -> int:
    """The entry column's width: the longest label and two spaces."""
    return max(len(label) for label in labels) + 2


def as_json(entries: list[Entry]) -> list[dict]:
    """The entries as JSON-ready dicts (NaN written as null).

    Parameters
    ----------
    entries
        What :func:`run_leaderboard` returned.

    Returns
    -------
    list of dict
    """
    return [{key: (None if isinstance(value, float) and np.isnan(value) else value)
             for key, value in asdict(entry).items()} for entry in entries]


def format_robustness(table: dict, quick: bool = False) -> str:
    """One table per robot of the robustness protocol's category scores (%)
    and overall score, underact's entries among the published ones.

    Parameters
    ----------
    table
        What :func:`underact.studies.realaigym.robustness` returned.
    quick
        Whether it ran the quick protocol (said in the title).

    Returns
    -------
    str
        The tables.
    """
    names = ("model", "vel noise", "tau noise", "response", "delay", "pushes")
    lines = []
    for robot, entries in table.items():
        rows = [(float(np.mean(values)), f"{name} (published)", values)
                for name, values in PUBLISHED_ROBUSTNESS[robot].items()]
        rows += [(scores["overall"], f"underact {method}", [scores[c] for c in CATEGORY_ORDER])
                 for method, scores in entries.items() if "refused" not in scores]
        width = _label_width([row[1] for row in rows] + [f"underact {method}" for method in entries])
        runs = "the quick protocol: 20 runs per entry" if quick else "722 runs per entry"
        lines.append(f"RealAIGym {robot} robustness (v2, {runs}, 6 N m, 10 s at 2 ms)")
        lines.append(f"  {'entry':<{width}}" + "".join(f"{name:>10}" for name in names) + f"{'overall':>9}")
        for overall, name, values in sorted(rows, key=lambda row: -row[0]):
            lines.append(f"  {name:<{width}}" + "".join(f"{100 * value:>9.1f}%" for value in values)
                         + f"{overall:>9.3f}")
        lines += [f"  {'underact ' + method:<{width}}refused: {scores['refused']}"
                  for method, scores in entries.items() if "refused" in scores]
        lines.append("")
    return "\n".join(lines).rstrip()
