"""Controller timing: per-call latency, the Pinocchio floor, simulation speed
and batched throughput. Run as ``underact bench`` or
``python benchmarks/bench_controllers.py``; never part of the test verdicts
(the test suite only checks that ``--quick`` runs and writes every row).

Each latency is the median over repeated blocks of calls, after a warm-up,
of the time per call. The floor of a model-based controller is its bare
Pinocchio calls (CRBA and RNEA-based nonlinear effects) timed the same way.
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from unittest import mock

import numpy as np
import pinocchio as pin

from .._files import write_json as write_json_file
from ..control import (
    LQR,
    ArctanReference,
    CollocatedPFL,
    CompiledController,
    NonCollocatedPFL,
    Supervisor,
    swing_up,
)
from ..model import models
from ..model.batch import BatchDynamics
from ..model.system import System, load
from ..simulation.batch import control_batch, simulate_batch
from ..simulation.simulate import simulate

__all__ = ["Row", "median_call_time", "run_benchmarks", "machine_description", "format_table",
           "write_json"]

CHAIN_SIZES = (2, 4, 8, 16, 32)


@dataclass
class Row:
    """One measurement. ``value`` is in ``unit``; ``floor``/``ratio`` only
    for per-call rows with a bare-Pinocchio reference.

    Attributes
    ----------
    group : str
        ``"import"``, ``"load"``, ``"floor"``, ``"latency"``, ``"ratio"``,
        ``"simulation"``, ``"compiled"``, ``"batch"``, ``"drake"`` or
        ``"planning"``.
    system : str
        The robot measured (``"acrobot"``, ``"chain8-half"``, ...).
    what : str
        What was timed.
    value : float
        The measurement, in ``unit``.
    unit : str
        ``"us"``, ``"us/state"``, ``"s"`` or ``"x"`` (a ratio).
    floor : float or None
        The reference ``value`` is compared with, in ``unit``: the bare
        Pinocchio calls (CRBA and nonLinearEffects, or one ``aba``) timed
        the same way, or Drake's measurement in a ``"drake"`` row.
    ratio : float or None
        ``value / floor``.
    """

    group: str
    system: str
    what: str
    value: float
    unit: str
    floor: float | None = None
    ratio: float | None = None


def median_call_time(call: Callable[[], object], calls: int = 2000, repeats: int = 7) -> float:
    """Median seconds per call over ``repeats`` blocks of ``calls``, after a warm-up block.

    Parameters
    ----------
    call
        The function timed, called with no arguments.
    calls
        Calls per timed block (the warm-up makes ``max(1, calls // 10)``).
    repeats
        Timed blocks; the median of their per-call times is returned.

    Returns
    -------
    float
        Seconds per call.
    """
    for _ in range(max(1, calls // 10)):
        call()
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            call()
        samples.append((time.perf_counter() - start) / calls)
    return float(np.median(samples))


def machine_description() -> dict[str, str | int]:
    """The CPU, its cores, the Python, Pinocchio and NumPy versions and the date of a run.

    Returns
    -------
    dict
        ``cpu``, ``cores``, ``python``, ``pinocchio``, ``numpy`` and
        ``date`` (YYYY-MM-DD).
    """
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count() or 1, "python": platform.python_version(),
            "pinocchio": pin.__version__, "numpy": np.__version__,
            "date": time.strftime("%Y-%m-%d")}


def _systems(quick: bool) -> list[tuple[str, System]]:
    systems = [("acrobot", load(models.path("acrobot"), gravity=9.8)),
               ("pendubot", load(models.path("pendubot"), gravity=9.8)),
               ("gymnast", load(models.path("gymnast")))]
    for n in CHAIN_SIZES:
        for label, passive in (("base", [0]), ("half", list(range(0, n, 2)))):
            systems.append((f"chain{n}-{label}", models.planar_chain([1.0] * n, [0.5] * n, passive=passive)))
    return systems


def _controllers(system: System) -> dict[str, Callable]:
    lqr = LQR(system)
    collocated = CollocatedPFL(system, ArctanReference(system, alpha=1.0), kp=50.0, kd=10.0)
    # timing only: the coupling check (a configuration-space search) is skipped
    noncollocated = NonCollocatedPFL(system, kp=50.0, kd=10.0, check_coupling=False, singular_tol=0.0)
    supervisor = Supervisor(collocated, lqr, threshold=1.0)
    return {"CollocatedPFL": collocated, "NonCollocatedPFL": noncollocated, "LQR": lqr,
            "Supervisor": supervisor}


def latency_rows(quick: bool) -> list[Row]:
    """Per-call latency of dynamics and every controller, with the floor."""
    calls = 30 if quick else 3000
    rows = []
    rng = np.random.default_rng(0)
    for name, system in _systems(quick):
        q, v = rng.uniform(-1, 1, system.n), rng.uniform(-1, 1, system.n)
        qp = system.to_pinocchio(q).copy()
        model, data = system.model, system.data
        floor = median_call_time(lambda: (pin.crba(model, data, qp), pin.nonLinearEffects(model, data, qp, v)), calls)
        aba = median_call_time(lambda: pin.aba(model, data, qp, v, np.zeros(system.n)), calls)
        rows.append(Row("floor", name, "crba + nonLinearEffects", floor * 1e6, "us"))
        rows.append(Row("floor", name, "aba", aba * 1e6, "us"))
        dynamics = median_call_time(lambda: system.dynamics(q, v), calls)
        rows.append(Row("latency", name, "System.dynamics", dynamics * 1e6, "us", floor * 1e6, dynamics / floor))
        if system.n_passive > system.n_active:
            continue
        for label, controller in _controllers(system).items():
            per_call = median_call_time(lambda: controller(0.0, q, v), calls)
            reference = floor if label != "LQR" else None
            rows.append(Row("latency", name, label, per_call * 1e6, "us",
                            None if reference is None else reference * 1e6,
                            None if reference is None else per_call / reference))
            if label == "CollocatedPFL":
                rows.append(Row("ratio", name, "CollocatedPFL / aba", per_call / aba, "x"))
    return rows


def simulation_rows(quick: bool) -> list[Row]:
    """A 10 s Acrobot swing-up at dt = 1 ms, one trajectory (0.2 s in quick
    mode), in the compiled closed loop (after its first, compiling run) and
    in the Python loop."""
    system = load(models.path("acrobot"), gravity=9.8)
    controller = swing_up(system)
    duration = 0.2 if quick else 10.0
    rows = []
    for method in ("compiled", "python"):
        def run():
            simulate(system, controller, system.hanging_configuration() + 0.05, np.zeros(2), duration=duration,
                     dt=1e-3, method=method)
        run()
        wall = median_call_time(run, calls=1, repeats=3 if quick or method == "python" else 15)
        rows += [Row("simulation", "acrobot", f"swing-up {duration:g} s at dt = 1 ms, {method} loop, wall time",
                     wall, "s"),
                 Row("simulation", "acrobot", f"simulated seconds per wall second, {method} loop", duration / wall,
                     "x")]
    return rows


def compiled_loop_rows(quick: bool) -> list[Row]:
    """The compiled loop's cost per 1 ms step on chains of 2 to 32 links
    (CollocatedPFL on the arctan reference, passive base) against one bare
    ``pin.aba`` call from Python, and its first-use compile time."""
    rows = []
    steps = 100 if quick else 2000
    for n in CHAIN_SIZES:
        system = models.planar_chain([1.0] * n, [0.5] * n, passive=[0])
        controller = CollocatedPFL(system, ArctanReference(system, alpha=1.0), kp=50.0, kd=10.0)
        q0, v0 = np.full(n, 0.1), np.zeros(n)

        def run():
            simulate(system, controller, q0, v0, duration=steps * 1e-3, dt=1e-3, method="compiled")
        run()
        step = median_call_time(run, calls=1, repeats=3 if quick else 7) / steps
        qp = system.to_pinocchio(q0).copy()
        aba = median_call_time(lambda: pin.aba(system.model, system.data, qp, v0, np.zeros(n)), 30 if quick else 3000)
        rows.append(Row("compiled", f"chain{n}-base", "closed-loop step (law + RK4 step) / one pin.aba call",
                        step * 1e6, "us", aba * 1e6, step / aba))
    return rows + compile_rows(quick)


def compile_rows(quick: bool) -> list[Row]:
    """The first compiled swing-up in a fresh interpreter, with numba's cache
    empty (compiling) and then filled (loading it), each less the same
    interpreter's 0.01 s Python-loop run; quick mode times the second only,
    on the cache the rows before it filled."""
    code = ("import time, numpy as np, underact as ua; s = ua.load(ua.models.path('acrobot')); "
            "c = ua.swing_up(s); q = s.hanging_configuration(); "
            "ua.simulate(s, c, q, np.zeros(2), duration=0.01, method='python'); t = time.perf_counter(); "
            "ua.simulate(s, c, q, np.zeros(2), duration=0.01, method='compiled'); print(time.perf_counter() - t)")
    def seconds(environment) -> float:
        return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                                    env=environment).stdout)

    loads = Row("compiled", "acrobot", "first compiled swing-up, cache filled (loads)", 0.0, "s")
    if quick:
        return [replace(loads, value=seconds(os.environ))]
    with tempfile.TemporaryDirectory() as cache:
        environment = {**os.environ, "NUMBA_CACHE_DIR": cache}
        compiles = seconds(environment)
        return [Row("compiled", "acrobot", "first compiled swing-up, empty cache (compiles)", compiles, "s"),
                replace(loads, value=seconds(environment))]


def batch_rows(quick: bool) -> list[Row]:
    """States per second of the batched paths."""
    system = load(models.path("acrobot"), gravity=9.8)
    batch = BatchDynamics(system)
    rng = np.random.default_rng(1)
    N = 101 if quick else 10_000
    Q, V = rng.uniform(-3, 3, (N, 2)), rng.uniform(-3, 3, (N, 2))
    tau = rng.uniform(-1, 1, (N, 1))
    collocated = CollocatedPFL(system, ArctanReference(system, alpha=1.0), kp=50.0, kd=10.0)
    noncollocated = NonCollocatedPFL(system, kp=50.0, kd=10.0)
    repeats = 3 if quick else 10
    rows = []
    for label, call in (("aba", lambda: batch.accelerations(Q, V, tau)),
                        ("M and h + phi", lambda: batch.terms(Q, V)),
                        ("CollocatedPFL", lambda: control_batch(collocated, 0.0, Q, V, batch)),
                        ("NonCollocatedPFL", lambda: control_batch(noncollocated, 0.0, Q, V, batch))):
        per_batch = median_call_time(call, calls=1, repeats=repeats)
        rows.append(Row("batch", "acrobot", f"{label}, N = {N}", per_batch / N * 1e6, "us/state"))
    runs, duration = (5, 0.1) if quick else (1000, 10.0)
    for method in ("compiled", "python"):
        wall = batched_swing_ups(system, runs, duration, method)
        rows.append(Row("batch", "acrobot", f"closed-loop swing-up, {runs} runs x {duration:g} s, {method} loop, "
                        "wall time", wall, "s"))
        rows.append(Row("batch", "acrobot", f"closed-loop simulated seconds per wall second, {method} loop",
                        runs * duration / wall, "x"))
    return rows


def batched_swing_ups(system: System, runs: int, duration: float, method: str) -> float:
    """Wall time (s) of ``runs`` recipe swing-ups from near hanging rest in
    one :func:`simulate_batch` (after a short run that compiles)."""
    rng = np.random.default_rng(1)
    Q0 = system.hanging_configuration() + rng.uniform(-0.1, 0.1, (runs, 2))
    controller = swing_up(system)
    simulate_batch(system, controller, Q0[:2], np.zeros((2, 2)), duration=0.01, method=method)
    start = time.perf_counter()
    simulate_batch(system, controller, Q0, np.zeros((runs, 2)), duration=duration, dt=1e-3, record_every=100,
                   method=method)
    return time.perf_counter() - start


def drake_rows(quick: bool) -> list[Row]:
    """Drake's AcrobotSpongController and Simulator beside underact's recipe
    (``swing_up``) in the same run, when pydrake is importable: the
    controller called from Python (as it is, and as a
    :class:`~underact.control.compiled.CompiledController`), one 10 s swing-up, and 1,000 of them
    (Drake one by one, underact's batch), with underact / Drake as ratios.

    Drake's acrobot is its own model (Spong's 1995 parameters, theta1 = 0
    hanging) and its Simulator integrates with error-controlled RK3, taking
    far fewer steps than underact's fixed 1 ms RK4, so the wall times
    compare two complete swing-up pipelines, not one integrator.
    """
    try:
        from pydrake.examples import AcrobotPlant, AcrobotSpongController
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import DiagramBuilder
    except ImportError:
        return [Row("drake", "acrobot", "pydrake not importable: skipped", float("nan"), "")]
    builder = DiagramBuilder()
    plant = builder.AddSystem(AcrobotPlant())
    controller = builder.AddSystem(AcrobotSpongController())
    builder.Connect(plant.get_output_port(0), controller.get_input_port(0))
    builder.Connect(controller.get_output_port(0), plant.get_input_port(0))
    diagram = builder.Build()
    context = controller.CreateDefaultContext()
    state, torque = controller.get_input_port(0), controller.get_output_port(0)
    calls = 30 if quick else 3000
    # a call from Python at a new state: set the input, evaluate the output
    drake_call = median_call_time(lambda: (state.FixValue(context, [0.1, 0.2, 0.0, 0.0]), torque.Eval(context)),
                                  calls)

    def drake_swing_ups(runs: int) -> float:
        start = time.perf_counter()
        for offset in np.random.default_rng(2).uniform(-0.1, 0.1, runs):
            simulator = Simulator(diagram)
            plant_context = diagram.GetMutableSubsystemContext(plant, simulator.get_mutable_context())
            plant_context.SetContinuousState([offset, 0.0, 0.0, 0.0])
            simulator.Initialize()
            simulator.AdvanceTo(10.0)
        return time.perf_counter() - start

    runs = 5 if quick else 1000
    drake_one = median_call_time(lambda: drake_swing_ups(1), calls=1, repeats=3 if quick else 15)
    drake_many = drake_swing_ups(runs)
    system = load(models.path("acrobot"), gravity=9.8)
    recipe = swing_up(system)
    q, v = np.array([0.1, 0.2]), np.zeros(2)
    ours_call = median_call_time(lambda: recipe(0.0, q, v), calls)
    compiled = CompiledController(recipe)
    compiled_call = median_call_time(lambda: compiled(0.0, q, v), calls)
    q0 = system.hanging_configuration() + 0.05

    def one_swing_up():
        simulate(system, recipe, q0, np.zeros(2), duration=10.0, dt=1e-3)
    one_swing_up()
    ours_one = median_call_time(one_swing_up, calls=1, repeats=3 if quick else 15)
    ours_many = batched_swing_ups(system, runs, 10.0, "compiled")
    pairs = (("recipe controller, one call from Python", ours_call * 1e6, drake_call * 1e6, "us"),
             ("recipe controller as a CompiledController, one call from Python", compiled_call * 1e6,
              drake_call * 1e6, "us"),
             ("one 10 s swing-up, wall time", ours_one, drake_one, "s"),
             (f"{runs} x 10 s swing-ups (underact batched, Drake one by one), wall time", ours_many, drake_many, "s"))
    return [Row("drake", "acrobot", what, ours, unit, drake, ours / drake) for what, ours, drake, unit in pairs]


def import_rows(quick: bool) -> list[Row]:
    """``import underact`` against ``import pinocchio, numpy, scipy.linalg``,
    each the median wall time of fresh interpreters (target: at most 1.5x)."""
    def seconds(statement: str) -> float:
        code = f"import time; t = time.perf_counter(); {statement}; print(time.perf_counter() - t)"
        return float(np.median([float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                                     check=True).stdout) for _ in range(3 if quick else 9)]))

    base = seconds("import pinocchio, numpy, scipy.linalg")
    ours = seconds("import underact")
    return [Row("import", "-", "import pinocchio, numpy, scipy.linalg", base, "s"),
            Row("import", "-", "import underact", ours, "s", base, ours / base)]


def long_chain_rows(quick: bool) -> list[Row]:
    """Loading a long planar chain (300 links; 60 in quick mode), in a fresh
    interpreter: wall time and peak memory. Pinocchio's ``Data`` grows as
    n^3 (its second-order derivative tensors), so the system makes one."""
    links = 60 if quick else 300
    code = ("import resource, time, underact as ua; t = time.perf_counter(); "
            f"ua.models.planar_chain([1.0] * {links}, [0.1] * {links}, passive=[0]); "
            "print(time.perf_counter() - t, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    wall, peak_kb = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                   check=True).stdout.split()
    return [Row("load", f"chain{links}", "planar_chain, wall time", float(wall), "s"),
            Row("load", f"chain{links}", "planar_chain, peak memory of the process", float(peak_kb) / 1024, "MB")]


def planning_rows(quick: bool) -> list[Row]:
    """``plan_swing_up`` on the RealAIGym robots under 6 N m, the horizon
    search included, on a System whose equilibria are already found: with
    CasADi's interpreter and with the interval compiled to C from a warm
    cache (target: 2 s), and the first compile into an empty cache. Quick:
    one 2 s horizon, interpreted, on the acrobot."""
    from ..planning import plan_swing_up

    robots = ("acrobot",) if quick else ("acrobot", "pendubot")
    rows = []
    for robot in robots:
        system = load(models.path(f"realaigym_{robot}"))
        system.upright_configuration(), system.hanging_configuration()  # found once per System, not timed
        if quick:
            seconds = median_call_time(lambda: plan_swing_up(system, 6.0, duration=2.0), calls=1, repeats=1)
            rows.append(Row("planning", robot, "plan_swing_up, one 2 s horizon, interpreted", seconds, "s"))
            continue
        with tempfile.TemporaryDirectory() as cache, mock.patch.dict(os.environ, {"UNDERACT_CACHE": cache}):
            start = time.perf_counter()
            plan_swing_up(system, 6.0, method="compiled")
            rows.append(Row("planning", robot, "plan_swing_up, compiled, first compile (empty cache)",
                            time.perf_counter() - start, "s"))
            for method in ("interpreted", "compiled"):
                seconds = median_call_time(lambda: plan_swing_up(system, 6.0, method=method), calls=1, repeats=5)
                label = "compiled, cached" if method == "compiled" else method
                rows.append(Row("planning", robot, f"plan_swing_up, {label}", seconds, "s"))
    return rows


def run_benchmarks(quick: bool = False) -> dict:
    """Every row, and the machine they ran on.

    Parameters
    ----------
    quick
        Few calls, short runs and small batches (seconds, for tests) instead
        of the full measurement.

    Returns
    -------
    dict
        ``machine`` (:func:`machine_description`), ``quick`` and ``rows``
        (each a :class:`Row` as a dict).
    """
    rows = (import_rows(quick) + long_chain_rows(quick) + latency_rows(quick) + simulation_rows(quick)
            + compiled_loop_rows(quick) + batch_rows(quick) + drake_rows(quick) + planning_rows(quick))
    return {"machine": machine_description(), "quick": quick, "rows": [asdict(r) for r in rows]}


def format_table(result: dict) -> str:
    """A plain-text table of the rows, and a line naming the machine.

    Parameters
    ----------
    result
        What :func:`run_benchmarks` returned.

    Returns
    -------
    str
        One line per row: group, system, what, value, unit, floor, ratio.
    """
    lines = [f"{'group':<11}{'system':<16}{'what':<58}{'value':>12} {'unit':<9}{'ref':>9}{'ratio':>8}"]
    for r in result["rows"]:
        floor = f"{r['floor']:.2f}" if r["floor"] is not None else ""
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else ""
        lines.append(f"{r['group']:<11}{r['system']:<16}{r['what']:<58}{r['value']:>12.3f} {r['unit']:<9}"
                     f"{floor:>9}{ratio:>8}")
    m = result["machine"]
    lines.append(f"machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, pin {m['pinocchio']}, {m['date']}")
    return "\n".join(lines)


def write_json(result: dict, path: str | Path) -> Path:
    """Write the result of :func:`run_benchmarks` as JSON, atomically.

    Parameters
    ----------
    result
        What :func:`run_benchmarks` returned.
    path
        The file to write; its folder must exist.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        The folder does not exist or is not writable, or the file cannot be
        written.
    """
    return write_json_file(path, result, indent=2)
