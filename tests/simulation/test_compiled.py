"""The compiled closed loop against the Python loop: the same trajectory, the
same outcome and the same controller state afterwards, for every built-in
controller and the recipe's methods; batched equal to single; and where
the Python loop still runs."""

from __future__ import annotations

import importlib
import signal
import subprocess
import sys
import threading
import warnings

import numpy as np
import pinocchio as pin
import pytest

import underact as ua
from support import URDF
from underact import (
    LQR,
    ArctanReference,
    CollocatedPFL,
    ConstantReference,
    EnergyPFL,
    NonCollocatedPFL,
    Supervisor,
    TimeReference,
)
from underact._kernels.programs import loop_is_compiled, plant_is_the_model
from underact.exceptions import InputError, SimulationError, UnderactWarning
from underact.planning import plan_swing_up
from underact.simulation import simulate_batch
from underact.simulation.compiled import MODE_NAMES, compiled_program
from underact.simulation.simulate import COMPILING, SIMULATING
from underact.studies.perturbations import Plant

SYSTEMS = {name: ua.load(URDF / f"{name}.urdf") for name in
           ("acrobot", "pendubot", "gymnast", "realaigym_acrobot", "realaigym_pendubot")}


@pytest.fixture(scope="module")
def plan():
    return plan_swing_up(SYSTEMS["realaigym_acrobot"])


def limit(system):
    """A limit that the laws below reach in their first second."""
    return 0.05 * ua.model.scales.torque_scale(system)


def built_in(name, system, plan):
    """Every kind of program: each law on each kind of reference, the
    Supervisor with both hand-overs, TVLQR."""
    m = system.n_active
    lqr = LQR(system, torque_limit=limit(system))
    arctan = CollocatedPFL(system, ArctanReference(system, alpha=1.0), kp=50.0, kd=10.0, torque_limit=limit(system))
    return {
        "lqr": lambda: lqr,
        "collocated-constant": lambda: CollocatedPFL(system, ConstantReference(np.full(m, 1.5)), kp=50.0, kd=5.0,
                                                     torque_limit=limit(system)),
        "collocated-arctan": lambda: arctan,
        "noncollocated-constant": lambda: NonCollocatedPFL(system, kp=20.0, kd=8.0, torque_limit=limit(system),
                                                           posture=np.zeros(m) if m > 1 else None),
        "energy": lambda: EnergyPFL(system, torque_limit=limit(system)),
        "supervisor-switch": lambda: Supervisor(arctan, lqr, threshold=5.0, handover="switch"),
        "tvlqr": lambda: ua.TVLQR(system, plan, torque_limit=6.0),
        "optimized-pfl": lambda: ua.swing_up(system, "optimized", plan=plan, tracking="pfl"),
    }[name]()


def recipe(robot, method, plan=None):
    system = SYSTEMS[robot]
    if method == "optimized":
        return ua.swing_up(system, "optimized", plan=plan)
    return ua.swing_up(system, method)


def start(system, offset=0.05, speed=0.3):
    v0 = np.zeros(system.n)
    v0[system.passive_index] = speed
    return system.hanging_configuration() + offset, v0


def snapshot(controller):
    """What a run leaves in a controller."""
    state = {"saturation_count": controller.saturation_count, "peak_demand": controller.peak_demand.copy(),
             "mode": controller.mode}
    for name in ("switch_times", "singular_count", "last_deficit"):
        if hasattr(controller, name):
            state[name] = getattr(controller, name)
    return state


def both_loops(system, controller, duration, q0, v0, **options):
    runs = {}
    for method in ("compiled", "python"):
        trajectory = ua.simulate(system, controller, q0, v0, duration=duration, method=method, **options)
        runs[method] = trajectory, snapshot(controller)
    return runs["compiled"], runs["python"]


def assert_same_run(compiled, python, atol=1e-9):
    (a, state_a), (b, state_b) = compiled, python
    for field in ("q", "v", "tau"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), rtol=0, atol=atol, err_msg=field)
    assert (a.mode == b.mode).all()
    assert (a.saturated == b.saturated).all()
    assert state_a.keys() == state_b.keys()
    for key, value in state_a.items():
        if isinstance(value, str):
            assert value == state_b[key], key
        else:
            np.testing.assert_allclose(np.asarray(value, float), np.asarray(state_b[key], float), rtol=0,
                                       atol=atol, err_msg=key)

CONTROLLERS = ["lqr", "collocated-constant", "collocated-arctan", "noncollocated-constant", "energy",
               "supervisor-switch"]


@pytest.mark.parametrize("robot", ["acrobot", "pendubot", "gymnast"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_compiled_run_equals_the_python_loops_over_the_first_second(robot, name):
    system = SYSTEMS[robot]
    controller = built_in(name, system, None)
    compiled, python = both_loops(system, controller, 1.0, *start(system))
    assert_same_run(compiled, python)
    if name != "supervisor-switch":  # the limit was reached: saturation is compared, not vacuous
        assert compiled[1]["saturation_count"] > 0


@pytest.mark.parametrize("name", ["tvlqr", "optimized-pfl"])
def test_a_compiled_run_of_a_plan_equals_the_python_loops(name, plan):
    system = SYSTEMS["realaigym_acrobot"]
    compiled, python = both_loops(system, built_in(name, system, plan), plan.t[-1] + 2.0,
                                  system.hanging_configuration(), np.zeros(2), dt=plan.step)
    assert_same_run(compiled, python)
    assert compiled[1]["mode"] == "balance"


def test_control_steps_and_substeps_are_those_of_the_python_loop():
    system = SYSTEMS["acrobot"]
    compiled, python = both_loops(system, recipe("acrobot", "collocated"), 1.0, *start(system), dt=1e-3,
                                  control_dt=5e-3, substeps=3)
    assert_same_run(compiled, python)
    assert (np.diff(compiled[0].tau[:, 0])[np.arange(1000) % 5 != 4] == 0).all()  # held between control steps


SWING_UPS = [("acrobot", "collocated"), ("acrobot", "noncollocated"), ("acrobot", "energy"),
             ("pendubot", "collocated"), ("gymnast", "collocated"), ("gymnast", "energy"),
             ("realaigym_acrobot", "energy"), ("realaigym_pendubot", "energy"),
             ("realaigym_acrobot", "optimized")]


@pytest.mark.parametrize(("robot", "method"), SWING_UPS)
def test_a_whole_compiled_swing_up_has_the_python_loops_outcome(robot, method, plan):
    system = SYSTEMS[robot]
    controller = recipe(robot, method, plan)
    (a, state_a), (b, state_b) = both_loops(system, controller, 20.0, *start(system, 0.01, 0.0))
    assert state_a["mode"] == state_b["mode"] == "balance"
    switches_a = np.flatnonzero(a.mode[1:] != a.mode[:-1])
    switches_b = np.flatnonzero(b.mode[1:] != b.mode[:-1])
    assert len(switches_a) == len(switches_b)
    assert np.all(np.abs(switches_a - switches_b) <= 1)  # within one control step
    assert state_a["saturation_count"] == state_b["saturation_count"]
    np.testing.assert_allclose(system.wrap(a.q[-1] - b.q[-1]), 0, atol=1e-6)  # the same equilibrium
    np.testing.assert_allclose(a.v[-1], b.v[-1], atol=1e-6)
    # rounding differences stay far below the 1e-9 of the first second here (README: how far they grow)
    assert np.abs(a.q - b.q).max() < 1e-6, f"the runs drift apart by {np.abs(a.q - b.q).max():.3g} rad"


def test_batched_runs_equal_single_runs_and_the_python_batch():
    system = SYSTEMS["acrobot"]
    controller = recipe("acrobot", "collocated")
    rng = np.random.default_rng(0)
    Q0 = system.hanging_configuration() + rng.uniform(-0.1, 0.1, (4, 2))
    V0 = rng.uniform(-0.2, 0.2, (4, 2))
    batch = simulate_batch(system, controller, Q0, V0, duration=1.0, record_every=7, threads=2)
    python = simulate_batch(system, controller, Q0, V0, duration=1.0, record_every=7, method="python")
    np.testing.assert_allclose(batch.q, python.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(batch.tau, python.tau, rtol=0, atol=1e-9)
    assert (batch.balancing == python.balancing).all()
    np.testing.assert_allclose(batch.t, python.t)
    for i in (0, 3):
        single = ua.simulate(system, controller, Q0[i], V0[i], duration=1.0)
        np.testing.assert_array_equal(batch.q[:, i], single.q[::7][:len(batch.t) - 1].tolist() + [single.q[-1]])
        np.testing.assert_array_equal(batch.tau[:, i, 0], np.r_[single.tau[::7, 0][:len(batch.t) - 1],
                                                               single.tau[-1, 0]])


BATCH = importlib.import_module("underact.simulation.batch")  # the module, not the function
PROGRAMS = importlib.import_module("underact._kernels.programs")


def record_blocks(monkeypatch) -> list[tuple[int, int]]:
    """The (start, stop) runs of each compiled call of a batch, as the calls begin."""
    blocks, run_rows = [], PROGRAMS._run_rows

    def recorded(*args):
        blocks.append(args[4:6])
        run_rows(*args)

    recorded.overloads = run_rows.overloads  # what loop_is_compiled reads
    monkeypatch.setattr(PROGRAMS, "_run_rows", recorded)
    return blocks


@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_in_calls_of_a_few_runs_equals_one_call(monkeypatch, capsys, threads):
    """A batch is cut into calls of at most STEPS_PER_CALL steps, whole runs
    each: Ctrl-C can come between them, and the runs are the same."""
    system = SYSTEMS["acrobot"]
    controller = recipe("acrobot", "collocated")
    Q0, V0 = np.tile(start(system)[0], (5, 1)) + np.linspace(0, 0.2, 5)[:, None], np.zeros((5, 2))
    blocks = record_blocks(monkeypatch)
    whole = simulate_batch(system, controller, Q0, V0, duration=1.0, record_every=3, threads=threads)
    # 1,000 steps a run: five fit in one call of 100,000 steps, a call for each thread
    assert sorted(blocks) == ([(0, 5)] if threads == 1 else [(0, 3), (3, 5)])
    blocks.clear()
    monkeypatch.setattr(BATCH, "STEPS_PER_CALL", 2_500)  # two runs of 1,000 steps a call
    split = simulate_batch(system, controller, Q0, V0, duration=1.0, record_every=3, threads=threads,
                           progress=True)
    assert sorted(blocks) == [(0, 2), (2, 4), (4, 5)]
    shown = capsys.readouterr().err
    assert "5/5" in shown and COMPILING not in shown  # the bar counts runs; the batch's loop is compiled by now
    simulate_batch(system, controller, Q0, V0, duration=0.1, method="python", progress=True)
    assert "100/100" in capsys.readouterr().err  # and steps in the Python loop
    for a, b in ((whole.q, split.q), (whole.v, split.v), (whole.tau, split.tau), (whole.balancing, split.balancing)):
        np.testing.assert_array_equal(a, b)


class StopAtTheFirstBlock:
    """A progress bar whose first update is a Ctrl-C, as the user's would be."""

    def __init__(self, *args, **kwargs) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def set_description(self, text, refresh=True) -> None:
        pass

    def update(self, runs) -> None:
        raise KeyboardInterrupt


@pytest.mark.parametrize("threads", [1, 2])
def test_ctrl_c_in_a_batch_drops_the_calls_not_yet_begun(monkeypatch, threads):
    """40 calls of one run each, Ctrl-C after the first: with one thread no
    other call begins; with two, the calls after the first wait until the
    batch shuts its threads down, so only those the threads had taken by
    then (at most one each) begin, and the rest are dropped."""
    system = SYSTEMS["acrobot"]
    Q0 = np.tile(system.upright_configuration(), (40, 1)) + 0.01
    blocks, released, run_rows = [], threading.Event(), PROGRAMS._run_rows

    def held_after_the_first(*args):
        blocks.append(args[4:6])
        if len(blocks) > 1:
            released.wait(60)
        run_rows(*args)

    held_after_the_first.overloads = run_rows.overloads  # what loop_is_compiled reads

    class ReleasedAtShutdown(PROGRAMS.ThreadPoolExecutor):
        def shutdown(self, wait=True, *, cancel_futures=False):
            super().shutdown(wait=False, cancel_futures=cancel_futures)
            released.set()
            super().shutdown(wait=wait)

    monkeypatch.setattr(PROGRAMS, "_run_rows", held_after_the_first)
    monkeypatch.setattr(PROGRAMS, "ThreadPoolExecutor", ReleasedAtShutdown)
    monkeypatch.setattr(BATCH, "STEPS_PER_CALL", 1_000)  # one run of 1,000 steps a call
    monkeypatch.setattr(BATCH, "progress_bar", StopAtTheFirstBlock)
    with pytest.raises(KeyboardInterrupt):
        simulate_batch(system, LQR(system), Q0, np.zeros((40, 2)), duration=1.0, threads=threads, progress=True)
    assert len(blocks) == 1 if threads == 1 else 1 <= len(blocks) <= threads + 1, blocks


SIGINT_IN_A_BATCH = """
import signal
# Python's own Ctrl-C handler, even under a runner started with SIGINT ignored (nohup, "pytest &")
signal.signal(signal.SIGINT, signal.default_int_handler)
import numpy as np
import underact as ua
from underact.simulation import batch

class Bar:  # each finished call of the batch, on stdout
    def __init__(self, *args, **kwargs): pass
    def __enter__(self): return self
    def __exit__(self, *exc): pass
    def set_description(self, text, refresh=True): pass
    def update(self, runs): print(runs, flush=True)

batch.progress_bar = Bar
system = ua.load(ua.models.path("acrobot"))
Q0 = np.tile(system.upright_configuration(), (2000, 1)) + 0.01
batch.simulate_batch(system, ua.LQR(system), Q0, np.zeros((2000, 2)), duration=10.0, record_every=1000,
                     threads=2, progress=True)
print("finished", flush=True)
"""


def test_a_real_sigint_stops_a_long_batch_within_its_calls():
    """2,000 runs of 10 s (several seconds of work) in calls of ten runs: a
    SIGINT after the first call stops the batch with KeyboardInterrupt."""
    command = subprocess.Popen([sys.executable, "-c", SIGINT_IN_A_BATCH], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    deadline = threading.Timer(600, command.kill)  # should it never get there (a first compile takes a minute)
    deadline.daemon = True
    deadline.start()
    try:
        first = command.stdout.readline()
        command.send_signal(signal.SIGINT)
        rest, stderr = command.communicate(timeout=300)
    finally:
        deadline.cancel()
        command.kill()
        command.wait()
    assert first == "10\n", stderr
    assert stderr.rstrip().endswith("KeyboardInterrupt"), stderr
    assert "finished" not in rest and len(rest.split()) < 100  # of the 200 calls


def test_an_empty_batch_gives_an_empty_result_in_both_loops():
    system = SYSTEMS["acrobot"]
    empty = np.zeros((0, 2))
    compiled, python = (simulate_batch(system, recipe("acrobot", "collocated"), empty, empty, duration=0.01,
                                       record_every=5, threads=2, method=method) for method in ("compiled", "python"))
    for a, b in ((compiled.q, python.q), (compiled.v, python.v), (compiled.tau, python.tau), (compiled.t, python.t)):
        assert a.shape == b.shape
    assert compiled.q.shape == (3, 0, 2)


def test_the_compiled_batch_runs_controllers_the_python_batch_cannot():
    system = SYSTEMS["realaigym_pendubot"]
    controller = recipe("realaigym_pendubot", "energy")
    with pytest.raises(InputError, match="no batched law"):
        simulate_batch(system, controller, system.hanging_configuration(), np.zeros(2), duration=0.1,
                       method="python")
    batch = simulate_batch(system, controller, np.tile(system.hanging_configuration(), (3, 1)), np.zeros((3, 2)),
                           duration=5.0, record_every=10)
    single = ua.simulate(system, controller, system.hanging_configuration(), np.zeros(2), duration=5.0)
    np.testing.assert_array_equal(batch.q[:, 2], single.q[::10])
    assert batch.balancing[-1].all()


def test_a_non_finite_state_stops_with_the_time_and_the_run():
    system = SYSTEMS["acrobot"]
    runaway = CollocatedPFL(system, kp=1e308, kd=0.0)  # an overflowing outer loop
    with pytest.raises(SimulationError, match=r"non-finite torque \[(-?inf|nan)\] at t = 0 s"):
        ua.simulate(system, runaway, [0.0, 3.0], [0.0, 0.0], duration=1.0, method="compiled")
    huge = LQR(system)
    Q0 = np.array([[-1.5, 0.0], [1e150, 0.0]])
    with pytest.raises(SimulationError, match=r"run 1 became non-finite at t = "):
        simulate_batch(system, huge, Q0, np.array([[0.0, 0.0], [0.0, 1e160]]), duration=1.0)
    with pytest.raises(SimulationError, match=r"the state became non-finite at t = 0.001 s \(last finite state "
                                              r"at t = 0 s"):
        ua.simulate(system, huge, [0.0, 0.0], [1e160, 0.0], duration=1.0, method="compiled")


def test_a_users_controller_runs_in_the_python_loop():
    system = SYSTEMS["acrobot"]

    def damping(t, q, v):
        return [-0.5 * v[1]]

    trajectory = ua.simulate(system, damping, [0.3, 0.0], [0.0, 0.0], duration=0.5)
    assert trajectory.q.shape == (501, 2)
    with pytest.raises(InputError, match="no compiled loop"):
        ua.simulate(system, damping, [0.3, 0.0], [0.0, 0.0], duration=0.5, method="compiled")
    with pytest.raises(InputError, match="method must be one of"):
        ua.simulate(system, damping, [0.3, 0.0], [0.0, 0.0], duration=0.5, method="fast")


def test_a_subclass_that_changes_the_law_is_not_compiled_silently():
    system = SYSTEMS["acrobot"]

    class Stiffer(CollocatedPFL):
        def law(self, t, q, v, M, bias):
            return 2.0 * super().law(t, q, v, M, bias)

    class Shifted(ArctanReference):
        def evaluate(self, t, q, v, M):
            position, velocity, acceleration = super().evaluate(t, q, v, M)
            return position + 0.1, velocity, acceleration

    stiffer = Stiffer(system)
    shifted = CollocatedPFL(system, Shifted(system, alpha=1.0))
    clock = CollocatedPFL(system, TimeReference(lambda t: (np.sin(t), np.cos(t), -np.sin(t)), 1))
    for controller in (stiffer, shifted, clock):
        assert controller.program() is None
        assert compiled_program(controller, system, "auto") is None
    a = ua.simulate(system, stiffer, [0.1, 0.0], [0.0, 0.0], duration=0.2)
    b = ua.simulate(system, CollocatedPFL(system), [0.1, 0.0], [0.0, 0.0], duration=0.2)
    assert not np.allclose(a.tau, b.tau)


def test_a_plant_with_dynamics_of_its_own_runs_in_the_python_loop():
    system = SYSTEMS["acrobot"]
    plant = Plant(system.model, viscous=0.5, passive=list(system.passive_joints))
    controller = LQR(plant)
    assert compiled_program(controller, plant, "auto") is None
    with pytest.raises(InputError, match="no compiled loop"):
        ua.simulate(plant, controller, plant.upright_configuration(), np.zeros(2), duration=0.1, method="compiled")


def test_a_controller_of_another_model_runs_on_the_plants_own_dynamics():
    # the loop takes a control step's first RK4 stage from the law's M and
    # bias only when the law's model is the plant: not for a heavier elbow link
    plant = SYSTEMS["acrobot"]
    heavier = ua.load(URDF / "acrobot.urdf")
    link = heavier.model.getJointId("elbow")
    inertia = heavier.model.inertias[link]
    heavier.model.inertias[link] = pin.Inertia(1.3 * inertia.mass, inertia.lever, inertia.inertia)
    controller = ua.swing_up(heavier, "collocated")
    assert not plant_is_the_model(plant.compiled_body(), controller.program())
    assert plant_is_the_model(plant.compiled_body(), ua.swing_up(ua.load(URDF / "acrobot.urdf")).program())
    assert plant_is_the_model(plant.compiled_body(), LQR(heavier).program())  # no terms, nothing to reuse
    compiled, python = both_loops(plant, controller, 1.0, *start(plant))
    assert_same_run(compiled, python)


def test_a_near_singular_coupling_warns_once_from_the_compiled_loop():
    system = SYSTEMS["acrobot"]
    controller = NonCollocatedPFL(system, kp=20.0, kd=8.0, singular_tol=10.0)  # every call is "near-singular"
    with pytest.warns(UnderactWarning, match="M12 near-singular from t = 0.0000"):
        ua.simulate(system, controller, [0.1, 0.0], [0.0, 0.0], duration=0.1, method="compiled")
    assert controller.singular_count == 101
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ua.simulate(system, controller, [0.1, 0.0], [0.0, 0.0], duration=0.1, method="python")
    assert controller.singular_count == 101


def test_a_progress_bar_splits_the_run_without_changing_it():
    system = SYSTEMS["gymnast"]
    controller = recipe("gymnast", "collocated")
    whole = ua.simulate(system, controller, *start(system), duration=2.0, control_dt=0.003, substeps=2)
    switches = list(controller.switch_times)
    split = ua.simulate(system, controller, *start(system), duration=2.0, control_dt=0.003, substeps=2,
                        progress=True)
    np.testing.assert_array_equal(whole.q, split.q)
    np.testing.assert_array_equal(whole.tau, split.tau)
    assert controller.switch_times == switches


def test_a_long_run_is_split_into_calls_ctrl_c_can_come_between_without_changing_it(monkeypatch):
    """A signal is heard only between compiled calls: a long run is several."""
    loop = importlib.import_module("underact.simulation.simulate")  # the module, not the function
    system = SYSTEMS["gymnast"]
    controller = recipe("gymnast", "collocated")
    whole = ua.simulate(system, controller, *start(system), duration=2.0, control_dt=0.003, substeps=2)
    calls, run = [], loop.run
    monkeypatch.setattr(loop, "run", lambda *args: calls.append(args[9]) or run(*args))  # args[9]: the count
    monkeypatch.setattr(loop, "STEPS_PER_CALL", 700)
    split = ua.simulate(system, controller, *start(system), duration=2.0, control_dt=0.003, substeps=2)
    assert calls == [699, 699, 602]  # 2,000 steps of 1 ms, each call whole control periods of 3 steps
    np.testing.assert_array_equal(whole.q, split.q)
    np.testing.assert_array_equal(whole.tau, split.tau)


def test_the_progress_bar_says_when_the_loop_compiles(capsys, monkeypatch):
    system = SYSTEMS["gymnast"]
    controller = recipe("gymnast", "collocated")
    ua.simulate(system, controller, *start(system), duration=0.01)  # compiles it, unless a test before did
    program, plant = compiled_program(controller, system, "compiled"), system.compiled_body()
    assert loop_is_compiled(plant, system.active_index, program)
    assert not loop_is_compiled(plant, system.active_index.astype(np.int32), program)  # another signature
    ua.simulate(system, controller, *start(system), duration=0.5, progress=True)
    shown = capsys.readouterr().err
    assert SIMULATING in shown and COMPILING not in shown
    # the module, not the function the package exports under its name
    monkeypatch.setattr(sys.modules["underact.simulation.simulate"], "loop_is_compiled", lambda *types: False)
    ua.simulate(system, controller, *start(system), duration=0.5, progress=True)
    assert COMPILING in capsys.readouterr().err


# -- one compiled crossing per call from Python (CompiledController) -----------


def assert_same_calls(system, controller, trajectory):
    """The compiled controller's calls along a trajectory equal the controller's
    own, call by call (torque, mode, saturation count: a switch at the same
    call), with the same state after."""
    compiled = ua.CompiledController(controller)
    controller.reset()
    for t, q, v in zip(trajectory.t, trajectory.q, trajectory.v):
        np.testing.assert_allclose(compiled(t, q, v), controller(t, q, v), rtol=0, atol=1e-9, err_msg=f"t = {t}")
        assert compiled.saturation_count == controller.saturation_count, t
        # the compiled loop's mode names: a law that only swings up reports "swing-up"
        assert compiled.mode == MODE_NAMES[int(controller.mode == "balance")], t
    expected, kept = snapshot(controller), snapshot(compiled.controller)
    assert kept.keys() == expected.keys()
    for name, value in expected.items():
        if name != "mode":
            np.testing.assert_allclose(np.asarray(kept[name], float), np.asarray(value, float), rtol=0, atol=1e-9,
                                       err_msg=name)
    np.testing.assert_array_equal(compiled.peak_demand, kept["peak_demand"])
    return compiled


@pytest.mark.parametrize("robot", ["acrobot", "pendubot", "gymnast"])
@pytest.mark.parametrize("name", CONTROLLERS)
def test_a_compiled_call_equals_the_controllers_own_call(robot, name):
    system = SYSTEMS[robot]
    controller = built_in(name, system, None)
    trajectory = ua.simulate(system, controller, *start(system), duration=1.0, method="python")
    compiled = assert_same_calls(system, controller, trajectory)
    if name != "supervisor-switch":  # the limit was reached: saturation is compared, not vacuous
        assert compiled.saturation_count > 0


@pytest.mark.parametrize(("robot", "method"), [("acrobot", "collocated"), ("acrobot", "noncollocated"),
                                               ("realaigym_pendubot", "energy"), ("realaigym_acrobot", "optimized")])
def test_compiled_calls_of_a_whole_swing_up_switch_as_the_controller(robot, method, plan):
    system = SYSTEMS[robot]
    controller = recipe(robot, method, plan)
    trajectory = ua.simulate(system, controller, *start(system, 0.01, 0.0), duration=15.0, dt=2e-3,
                             method="python")
    assert controller.mode == "balance"
    compiled = assert_same_calls(system, controller, trajectory)
    assert compiled.mode == "balance"
    assert getattr(compiled.controller, "switch_times", None) == getattr(controller, "switch_times", None)


def test_a_compiled_controller_resets_and_is_a_snapshot():
    system = SYSTEMS["realaigym_pendubot"]
    controller = ua.swing_up(system, "collocated")  # it saturates, then balances
    compiled = ua.CompiledController(controller)
    run = ua.simulate(system, controller, *start(system, 0.01, 0.0), duration=5.0, dt=2e-3)
    states = list(zip(run.t, run.q, run.v))
    first = [compiled(t, q, v) for t, q, v in states]
    assert compiled.saturation_count > 0 and compiled.mode == "balance"
    compiled.reset()
    assert compiled.saturation_count == 0 and compiled.mode == "swing-up"
    np.testing.assert_array_equal(compiled.peak_demand, 0.0)
    np.testing.assert_array_equal([compiled(t, q, v) for t, q, v in states], first)
    with pytest.raises(ValueError, match="read-only"):  # the design is fixed: no loop can miss a change
        controller.swing_up.kp[:] = 0.0
    with pytest.raises(InputError, match="LQR.K is fixed once the controller is built"):
        controller.balance.K = np.zeros_like(controller.balance.K)
    compiled.reset()
    t, q, v = states[0]
    strided = np.repeat(q, 2)[::2], np.repeat(v, 2)[::2]  # views that are not contiguous take the dispatcher
    assert not strided[0].flags.c_contiguous
    np.testing.assert_array_equal(compiled(t, *strided), first[0])
    with pytest.raises(InputError, match="snapshot: set 'threshold' on the controller"):
        compiled.threshold = 1.0
    with pytest.raises(InputError, match=r"q .*2|shape"):
        compiled(0.0, [0.1], [0.0])


def test_a_compiled_controller_runs_in_the_compiled_loop_and_keeps_its_state():
    system = SYSTEMS["acrobot"]
    controller = recipe("acrobot", "collocated")
    compiled = ua.CompiledController(controller)
    q0, v0 = start(system, 0.01, 0.0)
    assert compiled_program(compiled, system, "compiled") is not None
    a = ua.simulate(system, compiled, q0, v0, duration=12.0)
    b = ua.simulate(system, controller, q0, v0, duration=12.0)
    np.testing.assert_array_equal(a.q, b.q)
    assert compiled.mode == "balance" and compiled.controller.switch_times == controller.switch_times != []
    assert compiled.saturation_count == controller.saturation_count
    # the next call goes on from the run's state: balancing, no switch back
    np.testing.assert_allclose(compiled(12.0, a.q[-1], a.v[-1]), controller(12.0, a.q[-1], a.v[-1]), atol=1e-9)
    assert compiled.mode == controller.mode == "balance"


def test_only_controllers_with_a_compiled_form_compile():
    system = SYSTEMS["acrobot"]
    clock = CollocatedPFL(system, TimeReference(lambda t: (np.sin(t), np.cos(t), -np.sin(t)), 1))
    with pytest.raises(InputError, match="has no compiled form"):
        ua.CompiledController(clock)
    with pytest.raises(InputError, match="takes an underact Controller"):
        ua.CompiledController(lambda t, q, v: [0.0])


def test_a_compiled_near_singular_call_warns_once():
    system = SYSTEMS["acrobot"]
    compiled = ua.CompiledController(NonCollocatedPFL(system, kp=20.0, kd=8.0, singular_tol=10.0))
    with pytest.warns(UnderactWarning, match=r"M12 near-singular at t = 0.0000, q = \[0.1, 0.0\]") as caught:
        for k in range(5):
            compiled(0.001 * k, np.array([0.1, 0.0]), np.zeros(2))
    assert len([w for w in caught if "near-singular" in str(w.message)]) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert compiled.controller.singular_count == 5
