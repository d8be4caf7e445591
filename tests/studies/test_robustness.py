"""Robustness battery, sweeps and tuning: perturbations act on the plant or the
signals only, zero effects reproduce the nominal run, the numbers do not
depend on the executor, journals survive interruption, bad input fails early."""

from __future__ import annotations

import json
import pickle
import warnings

import numpy as np
import pytest

import underact as ua
from support import URDF, limited_elbow_acrobot_urdf
from underact.apps.cli import main
from underact.exceptions import InputError
from underact.studies.battery import battery
from underact.studies.criterion import Criterion
from underact.studies.executors import SerialExecutor, local_executor
from underact.studies.journal import Journal, jsonable
from underact.studies.perturbations import EFFECTS, Perturbation
from underact.studies.runs import run_all
from underact.studies.specs import SystemSpec, controller_spec
from underact.studies.sweeps import basin, gain_sweep
from underact.studies.tuning import load_gains, tune
from underact.viz.studies import plot_battery, plot_map

#: Short runs: the tests check the machinery, not whether 1 s is enough to swing up.
SHORT = dict(duration=1.0, criterion=Criterion(hold=0.5), progress=False)


class Probe:
    """A controller that records the states it is shown and returns a fixed torque."""

    mode = "probe"

    def __init__(self, system):
        self.system = system
        self.seen = []

    def __call__(self, t, q, v):
        self.seen.append(np.r_[q, v])
        return np.full(self.system.n_active, 0.7)

    def reset(self):
        self.seen = []


def _signature(system, perturbation):
    """What a perturbed plant and controller do over a fake run of 0.5 s:
    the plant's accelerations after each control call, the torques
    returned, and the states the controller saw."""
    probe = Probe(system)
    plant, controller = perturbation.apply(SystemSpec.of(system), system, probe,
                                           np.random.SeedSequence(3), horizon=0.4)
    controller.reset()
    out = []
    for t in np.arange(0.0, 0.5, 0.005):
        q, v = np.array([-1.2 + t, 0.3]), np.array([1.0 - t, -0.5])
        tau = controller(t, q, v)
        out.append(np.r_[tau, plant.forward_dynamics(q, v, tau)])
    return plant, np.array(out), np.array(probe.seen)


@pytest.mark.parametrize("name", list(EFFECTS))
def test_each_effect_changes_the_plant_or_the_signals_and_not_the_controller_model(acrobot, name):
    effect = EFFECTS[name]
    link = 2 if effect.per_link else None
    q, v, tau = np.array([0.4, -0.8]), np.array([1.5, -2.0]), np.array([0.3])
    before = acrobot.forward_dynamics(q, v, tau)
    plant, outputs, seen = _signature(acrobot, Perturbation(name, effect.default_sizes(acrobot)[-1], link))
    _, zero_outputs, zero_seen = _signature(acrobot, Perturbation(name, effect.zero, link))
    assert plant is not acrobot
    assert not (np.array_equal(outputs, zero_outputs) and np.array_equal(seen, zero_seen))
    np.testing.assert_array_equal(acrobot.forward_dynamics(q, v, tau), before)


def test_a_heavier_link_changes_the_plant_dynamics_only(acrobot):
    controller = ua.swing_up(acrobot)
    q, v, tau = np.array([0.4, -0.8]), np.array([1.5, -2.0]), np.array([0.3])
    nominal_qdd = acrobot.forward_dynamics(q, v, tau)
    assert acrobot.model.inertias[2].mass == 1.0  # Table 1
    plant, _ = Perturbation("mass", 1.25, link=2).apply(SystemSpec.of(acrobot), acrobot, controller,
                                                        np.random.SeedSequence(0), 1.0)
    assert plant.model.inertias[2].mass == pytest.approx(1.25)
    assert not np.allclose(plant.forward_dynamics(q, v, tau), nominal_qdd)
    # the controller's model, shared with the nominal system, is untouched
    assert controller.system is acrobot
    assert acrobot.model.inertias[2].mass == 1.0
    np.testing.assert_array_equal(acrobot.forward_dynamics(q, v, tau), nominal_qdd)


def test_system_spec_survives_pickling_exactly(acrobot):
    rebuilt = pickle.loads(pickle.dumps(SystemSpec.of(acrobot))).build()
    q, v, tau = np.array([0.4, -0.8]), np.array([1.5, -2.0]), np.array([0.3])
    np.testing.assert_array_equal(rebuilt.forward_dynamics(q, v, tau), acrobot.forward_dynamics(q, v, tau))
    np.testing.assert_array_equal(rebuilt.upright_configuration(), acrobot.upright_configuration())


def test_every_effect_at_zero_reproduces_the_nominal_swing_up(acrobot):
    zero = {name: [effect.zero] for name, effect in EFFECTS.items()}
    settings = {**SHORT, "duration": 0.6}
    result = battery(acrobot, ranges=zero, repeats=1, executor=SerialExecutor(), **settings)
    direct = ua.simulate(acrobot, ua.swing_up(acrobot), acrobot.hanging_configuration(), np.zeros(2),
                         duration=settings["duration"])
    assert len(result.records) == 3 * 2 + 8  # mass, com, inertia on both links; 8 other effects
    # to rounding: runs whose plant or controller the compiled loop cannot take
    # (friction, signal wrappers) run in the Python loop, with Pinocchio's ABA
    for run in [result.nominal, *result.records]:
        np.testing.assert_allclose(run["final_q"], direct.q[-1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(run["final_v"], direct.v[-1], rtol=0, atol=1e-12)
        assert run["peak_torque"] == pytest.approx(float(np.max(np.abs(direct.tau))), rel=1e-12)
        assert run["energy"] == pytest.approx(result.nominal["energy"], rel=1e-12)


TINY = dict(effects=["mass", "velocity_noise", "pulses"],
            ranges={"mass": [1.2], "velocity_noise": [0.2], "pulses": [2.0]}, repeats=2, seed=7, **SHORT)


@pytest.fixture(scope="module")
def tiny_serial(acrobot):
    return battery(acrobot, executor=SerialExecutor(), **TINY)


def test_the_seed_fixes_the_numbers_serially_and_on_a_process_pool(acrobot, tiny_serial):
    noise = [r["final_q"] for r in tiny_serial.records if r["effect"] == "velocity_noise"]
    assert noise[0] != noise[1]  # each repeat draws its own noise
    assert tiny_serial.records != []
    with local_executor(2) as pool:
        pooled = battery(acrobot, executor=pool, **TINY)
    assert pooled.records == tiny_serial.records
    assert pooled.nominal == tiny_serial.nominal


def test_a_journal_of_other_sizes_is_refused_not_mixed_in(acrobot, tmp_path):
    """A run's seed follows its size's place in the list: the 0.05 runs of
    [0.05] and of [0.02, 0.05] draw different noise."""
    short = dict(TINY, effects=["velocity_noise"], repeats=1)
    battery(acrobot, executor=SerialExecutor(), out=tmp_path / "j.jsonl",
            **dict(short, ranges={"velocity_noise": [0.05]}))
    with pytest.raises(InputError, match="holds the results of another job"):
        battery(acrobot, executor=SerialExecutor(), out=tmp_path / "j.jsonl",
                **dict(short, ranges={"velocity_noise": [0.02, 0.05]}))


def test_sizes_for_an_effect_left_out_are_refused(acrobot):
    with pytest.raises(InputError, match=r"ranges gives sizes for \['delay'\], which effects \['mass'\] leaves out"):
        battery(acrobot, effects=["mass"], ranges={"delay": [0.01]})


def test_the_seed_fixes_the_numbers_on_a_dask_cluster(acrobot, tiny_serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        on_dask = battery(acrobot, executor=client.get_executor(), **TINY)
    assert on_dask.records == tiny_serial.records


def test_battery_table_json_and_figure(tiny_serial, tmp_path):
    assert repr(tiny_serial) == (f"BatteryResult(acrobot, collocated, {len(tiny_serial.records)} perturbed runs of 3 "
                                 f"effects, score {tiny_serial.score:.0%})")
    table = tiny_serial.table()
    assert table.splitlines()[0] == (f"acrobot, collocated: nominal run balanced from "
                                     f"{tiny_serial.nominal['swing_up_time']:.2f} s" if tiny_serial.nominal["success"]
                                     else "acrobot, collocated: nominal run NOT balanced")
    assert "velocity_noise" in table and "overall score" in table
    saved = json.loads(tiny_serial.save(tmp_path / "battery.json").read_text())
    assert set(saved["category_success"]) == {"model", "noise", "disturbance"}
    assert saved["score"] == pytest.approx(np.mean(list(saved["category_success"].values())))
    figure = plot_battery(tiny_serial)
    for axes, effect in zip(figure.axes, ["mass", "velocity_noise", "pulses"]):  # a panel per effect, as run
        records = [r for r in tiny_serial.records if r["effect"] == effect]
        sizes = sorted({r["size"] for r in records})
        fractions = [np.mean([r["success"] for r in records if r["size"] == size]) for size in sizes]
        zero, nominal = EFFECTS[effect].zero, float(tiny_serial.nominal["success"])
        curve, marker = axes.lines[:2]
        np.testing.assert_array_equal(np.column_stack(curve.get_data()), sorted([(zero, nominal),
                                                                                 *zip(sizes, fractions)]))
        np.testing.assert_array_equal(np.column_stack(marker.get_data()), [[zero, nominal]])
    assert figure.axes[0].get_legend() is not None  # the nominal marker is named
    plot_battery(tiny_serial, tmp_path / "battery.png")
    assert (tmp_path / "battery.png").stat().st_size > 0


class Item:
    def __init__(self, key):
        self.key = key


def test_an_interrupted_job_keeps_its_finished_items_and_resumes(tmp_path):
    path = tmp_path / "runs.jsonl"
    items = [Item(f"item{i}") for i in range(5)]

    def interrupted(item):
        if item.key == "item2":
            raise KeyboardInterrupt
        return {"value": item.key}

    with pytest.raises(KeyboardInterrupt), Journal(path, {"job": "test"}) as journal:
        run_all(items, SerialExecutor(), journal, function=interrupted)
    with Journal(path, {"job": "test"}) as journal:
        assert journal.done == {"item0": {"value": "item0"}, "item1": {"value": "item1"}}
    computed = []

    def resumed(item):
        computed.append(item.key)
        return {"value": item.key}

    with Journal(path, {"job": "test"}) as journal:
        results = run_all(items, SerialExecutor(), journal, function=resumed)
    assert computed == ["item2", "item3", "item4"]
    assert results == [{"value": f"item{i}"} for i in range(5)]
    with pytest.raises(InputError, match=f"{path} holds the results of another job"):
        Journal(path, {"job": "another"})


def test_basin_batched_agrees_with_single_runs(acrobot, tmp_path):
    """Around the upright: the column at it balances at once (LQR's basin),
    the one 2.5 rad away cannot swing up and hold 2 s within 3 s."""
    upright = np.r_[acrobot.upright_configuration(), 0.0, 0.0]
    grid = dict(center=upright, resolution=(2, 2), x_range=(0.0, 2.5), y_range=(0.0, 0.02), duration=3.0,
                dt=2e-3, executor=SerialExecutor(), progress=False)
    batched = basin(acrobot, **grid)
    single = basin(acrobot, chunk=1, **grid)  # one state per item: no batch
    np.testing.assert_array_equal(batched.success, [[1.0, 0.0], [1.0, 0.0]])
    np.testing.assert_array_equal(batched.success, single.success)
    assert repr(batched) == "SweepMap('acrobot: basin of the collocated swing-up', 2 x 2 cells, 50% of runs succeeded)"
    for a, b in zip(batched.results, single.results):
        np.testing.assert_allclose(a[0]["final_q"], b[0]["final_q"], atol=1e-8)
    success, time = plot_map(batched).axes[0].collections[0], plot_map(batched).axes[1].collections[0]
    np.testing.assert_array_equal(np.ravel(success.get_array()), np.ravel(batched.success))
    assert np.ma.getmaskarray(time.get_array()).reshape(2, 2)[:, 1].all()  # blank where nothing succeeded
    plot_map(batched, tmp_path / "basin.png")
    assert (tmp_path / "basin.png").stat().st_size > 0


def test_a_batched_law_that_overflows_at_the_first_start_still_batches(acrobot):
    """The probe of whether a law has a batched form calls it at the first
    start; a law that overflows there has one (its run fails, not the item)."""
    from types import SimpleNamespace

    from underact.studies.runs import _batchable

    class Singular(ua.Controller):
        def compute(self, t, q, v):
            return np.array([1.0 / q[0]])

        def batch_torques(self, t, Q, V, dynamics, balancing):
            with np.errstate(divide="ignore"):
                return 1.0 / Q[:, :1]

    starts = SimpleNamespace(Q0=np.array([[0.0, 0.0], [0.5, 0.0]]), V0=np.zeros((2, 2)))
    assert _batchable(Singular(acrobot), acrobot, starts)


def test_gain_sweep_runs_every_gain_from_every_start(acrobot, tmp_path):
    """Each cell's success is the fraction of its starts that balance: the
    two at the upright do, the hanging one cannot within 3 s (2 s held)."""
    hanging = np.r_[acrobot.hanging_configuration(), 0.0, 0.0]
    upright = np.r_[acrobot.upright_configuration(), 0.0, 0.0]
    sweep = gain_sweep(acrobot, x="kp", y=None, x_factors=[0.5, 2.0], starts=[upright, upright + 0.02, hanging],
                       duration=3.0, dt=2e-3, executor=SerialExecutor(), progress=False)
    np.testing.assert_array_equal(sweep.success, [[2 / 3, 2 / 3]])
    assert [[run["success"] for run in cell] for cell in sweep.results] == [[True, True, False]] * 2
    assert sweep.results[0][2]["final_q"] != sweep.results[1][2]["final_q"]  # the gain matters
    plot_map(sweep, tmp_path / "gains.png")


@pytest.fixture
def no_simulation(monkeypatch):
    """Make any simulation fail the test: bad input must be refused before."""
    def refuse(*args, **kwargs):
        raise AssertionError("a simulation started")

    monkeypatch.setattr("underact.studies.runs.simulate", refuse)
    monkeypatch.setattr("underact.studies.runs.simulate_batch", refuse)


@pytest.mark.parametrize("call, message", [
    (lambda s: battery(s, ranges={"mass": [0.9, -1.1]}), "factors must be positive"),
    (lambda s: battery(s, ranges={"viscous": [-0.1]}), ">= 0"),
    (lambda s: battery(s, effects=["gravity"]), "unknown effect 'gravity'"),
    (lambda s: battery(s, ranges={"wind": [1.0]}), "unknown effect 'wind'"),
    (lambda s: battery(s, torque_limit=0.0), "torque_limit must be positive"),
    (lambda s: battery(s, method="bangbang"), "method must be one of"),
    (lambda s: battery(s, repeats="x"), "repeats must be a positive integer, got 'x'"),
    (lambda s: battery(s, repeats=float("nan")), "repeats must be a positive integer"),
    (lambda s: battery(s, ranges={"mass": "ab"}), "sizes of effect 'mass' must be a non-empty list of numbers"),
    (lambda s: battery(s, seed=-1), "seed must be a non-negative integer"),
    (lambda s: battery(s, effects=[]), "effects must name at least one effect"),
    (lambda s: basin(s, torque_limit=0.0), "torque_limit must be positive"),
    (lambda s: basin(s, x="q7"), "unknown state coordinate"),
    (lambda s: gain_sweep(s, x="stiffness"), "x='stiffness' is not a gain of the collocated recipe"),
    (lambda s: gain_sweep(s, method="energy", x="R"),
     r"y='kd' is not a gain of the energy recipe .* \(y defaults to 'kd'"),
    (lambda s: gain_sweep(s, x_factors=[-1.0, 1.0]), "must be positive"),
    (lambda s: basin(s, center=["a"] * 4), "center must be a state"),
    (lambda s: basin(s, center=[np.nan, 0.0, 0.0, 0.0]), "4 finite numbers"),
    (lambda s: basin(s, x_range=5), r"a range is two numbers \(low, high\), got 5"),
    (lambda s: basin(s, x_range=(0.0, np.inf)), "both finite"),
    (lambda s: basin(s, x=3), "named by a string"),
    (lambda s: basin(s, resolution=float("nan")), "resolution must be a positive integer"),
    (lambda s: basin(s, resolution=(2,)), "one positive integer or two"),
    (lambda s: basin(s, chunk=1.5), "chunk must be a positive integer"),
    (lambda s: gain_sweep(s, resolution=2.5), "resolution must be a positive integer"),
    (lambda s: gain_sweep(s, resolution=0), "resolution must be a positive integer"),
    (lambda s: gain_sweep(s, x="kp", y="kp"), "the two axes must differ"),
    (lambda s: tune(s, torque_limit=0.0), "torque_limit must be positive"),
    (lambda s: tune(s, parameters=["bogus"]), "cannot tune"),
    (lambda s: tune(s, objective={"speed": 1.0}), "unknown objective weights"),
    (lambda s: tune(s, objective={"energy": "x"}), "objective weight energy must be a finite number >= 0, got 'x'"),
    (lambda s: tune(s, objective=5), "objective must be an Objective or a mapping"),
    (lambda s: tune(s, budget="x"), "budget must be a positive integer, got 'x'"),
    (lambda s: tune(s, step=float("nan")), "step must be finite"),
    (lambda s: Criterion(fraction=1.5), "fraction"),
    (lambda s: Criterion(fraction="0.5"), "criterion fraction must be a positive number, got '0.5'"),
    (lambda s: Criterion(hold=float("inf")), "criterion hold must be a positive number"),
    (lambda s: Criterion(kind="box", velocity_tolerance=0.0), "criterion velocity_tolerance must be a positive"),
])
def test_bad_input_is_refused_before_any_simulation(acrobot, no_simulation, call, message):
    with pytest.raises(InputError, match=message):
        call(acrobot)


@pytest.mark.parametrize("method", ["collocated", "noncollocated", "energy"])
def test_the_gains_a_spec_reads_back_are_gains_its_method_takes(acrobot, method):
    """What tune starts from and saves: swing_up takes every one, and builds
    the same controller from them (the energy method's spring and damping
    were read back as kp, which it refuses)."""
    defaults = controller_spec(acrobot, method, None, {}).defaults(acrobot)
    again = controller_spec(acrobot, method, None, defaults).defaults(acrobot)
    assert set(again) == set(defaults)
    for name in defaults:
        np.testing.assert_allclose(again[name], defaults[name], rtol=1e-12)


@pytest.mark.parametrize("content, message", [
    ('{"gains": [1, 2]}', '"gains" must be a JSON object of gains by name, got list'),
    ('{"method": "collocated", "kp": 5, "tracking": "pfl"}', r"\['tracking'\] are arguments of swing_up, not gains"),
    ('{"torque_limit": 1, "goal": [0, 0]}', r"\['goal', 'torque_limit'\] are arguments of swing_up"),
])
def test_a_gains_file_holds_gains_only(tmp_path, content, message):
    path = tmp_path / "gains.json"
    path.write_text(content)
    with pytest.raises(InputError, match=f"{path}: {message}"):
        load_gains(path, "collocated")


@pytest.mark.parametrize("method", ["collocated", "noncollocated", "energy"])
def test_the_gains_tune_saves_build_the_same_controller_again(realaigym_acrobot, method):
    """tune writes every gain in effect as read back from the controller
    (alpha as one value per active joint): they must build it again."""
    system = realaigym_acrobot
    spec = controller_spec(system, method, 6.0, None)
    saved = jsonable(spec.defaults(system))
    rebuilt, default = ua.swing_up(system, method, torque_limit=6.0, **saved), spec(system)
    for q, v in [([0.3, -0.2], [0.5, 1.0]), ([2.9, 0.4], [-1.0, 2.0])]:
        np.testing.assert_allclose(rebuilt(0.0, np.array(q), np.array(v)), default(0.0, np.array(q), np.array(v)),
                                   rtol=1e-12, atol=1e-12)


def test_gains_tuned_on_another_robot_are_warned_about(acrobot, pendubot, tmp_path):
    path = tmp_path / "gains.json"
    for content in ({"system": "acrobot", "method": "collocated", "gains": {"kp": 5.0}},
                    {"system": "acrobot", "method": "collocated", "kp": 5.0}):  # TuneResult.save's, and flat
        path.write_text(json.dumps(content))
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # none for the robot they were tuned on
            assert load_gains(path, "collocated", acrobot) == {"kp": 5.0}
        with pytest.warns(ua.UnderactWarning, match="holds gains tuned on 'acrobot', not 'pendubot'"):
            assert load_gains(path, "collocated", pendubot) == {"kp": 5.0}


def test_a_run_outside_the_position_limits_fails_the_criterion(tmp_path):
    """Two runs that stay at the goal but for one sample early on (between
    the criterion's sample period, so only a check of every sample sees
    it), where the elbow is at 0.2 rad and at 0.5 rad: on an elbow limited
    to +-0.3 rad only the first succeeds; on the continuous elbow both do."""
    limited = ua.load(limited_elbow_acrobot_urdf(tmp_path / "limited.urdf"))
    free = ua.load(URDF / "acrobot.urdf")
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)
    goal = free.upright_configuration()
    Q = np.tile(goal, (len(t), 2, 1))
    Q[3, :, 1] = [0.2, 0.5]
    criterion = Criterion(kind="box", hold=0.5, sample_period=0.01)
    assert criterion.evaluate(limited, goal, t, Q, np.zeros_like(Q))[0].tolist() == [True, False]
    assert criterion.evaluate(free, goal, t, Q, np.zeros_like(Q))[0].tolist() == [True, True]


def _binding_limit(system, method):
    """Half the peak torque the default swing-up uses unsaturated."""
    trajectory = ua.simulate(system, ua.swing_up(system, method=method), system.hanging_configuration(),
                             np.zeros(system.n), duration=20.0)
    return 0.5 * float(np.max(np.abs(trajectory.tau)))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["acrobot", "pendubot"])
def test_tuning_improves_the_objective_under_a_binding_limit(name, request):
    system = request.getfixturevalue(name)
    limit = _binding_limit(system, "collocated")
    result = tune(system, torque_limit=limit, budget=9, progress=False)
    assert result.default_results[0]["peak_torque"] == pytest.approx(limit)  # the limit binds
    assert result.default_results[0]["success"], "the default gains no longer swing up under the limit"
    assert result.cost < result.default_cost
    assert result.success
    assert repr(result).startswith(f"TuneResult({system.model.name}, collocated, cost {result.cost:.4g} from "
                                   f"{result.default_cost:.4g} in {len(result.history)} evaluations, ")
    tuned = ua.swing_up(system, torque_limit=limit, **result.gains)
    trajectory = ua.simulate(system, tuned, system.hanging_configuration(), np.zeros(system.n), duration=20.0)
    assert np.max(np.abs(trajectory.tau)) <= limit + 1e-12
    assert ua.evaluate_swing_up(system, trajectory, tolerance=0.3, hold=2.0).success


def test_cli_robustness_tune_and_swingup_with_gains(tmp_path, capsys):
    urdf = str(URDF / "acrobot.urdf")
    out = tmp_path / "battery"
    assert main(["robustness", urdf, "--effects", "lag", "--repeats", "1", "--duration", "2",
                 "--out", str(out)]) == 0
    assert "lag" in capsys.readouterr().out
    assert {p.name for p in out.iterdir()} == {"runs.jsonl", "robustness.json", "robustness.png"}
    gains = tmp_path / "gains.json"
    code = main(["tune", urdf, "--method", "noncollocated", "--budget", "8", "--duration", "2",
                 "--out", str(gains)])
    assert code in (0, 3)  # 2 s is too short to balance; the file is written either way
    assert set(load_gains(gains, "noncollocated")) >= {"kp", "kd", "threshold", "R"}
    assert main(["swingup", urdf, "--method", "noncollocated", "--gains", str(gains),
                 "--duration", "0.5"]) == 3  # too short to count, but it runs
    assert main(["swingup", urdf, "--gains", str(gains)]) == 1
    assert "noncollocated" in capsys.readouterr().err
