"""Exact identities of the control laws, LQR balance and the supervisor."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import underact as ua
from support import URDF


def states(rng, count=40):
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, 2), rng.uniform(-4, 4, 2)


@pytest.mark.parametrize("outer_loop", ["tracking", "realizable"])
def test_collocated_active_acceleration_equals_v2(acrobot, pendubot, rng, outer_loop):
    reference = ua.TimeReference(lambda t: (np.sin(t), np.cos(t), -np.sin(t)), size=1)
    for system in (acrobot, pendubot):
        ctrl = ua.CollocatedPFL(system, reference, kp=30.0, kd=7.0, outer_loop=outer_loop)
        for q, v in states(rng):
            t = rng.uniform(0, 5)
            tau = ctrl(t, q, v)
            qdd = system.forward_dynamics(q, v, tau)
            a = system.active_index
            np.testing.assert_allclose(qdd[a], ctrl.last_v2, atol=1e-9)
            # and v2 is the outer loop of eq. (15) / (55)
            error = np.sin(t) - q[a]
            error = (error + np.pi) % (2 * np.pi) - np.pi
            expected = (-np.sin(t) + 7.0 * (np.cos(t) - v[a]) + 30.0 * error if outer_loop == "tracking"
                        else 30.0 * error - 7.0 * v[a])
            np.testing.assert_allclose(ctrl.last_v2, expected, atol=1e-12)


def test_collocated_torque_is_equation_11(acrobot, rng):
    ctrl = ua.CollocatedPFL(acrobot, ua.ArctanReference(acrobot, alpha=1.2), kp=40.0, kd=8.0)
    for q, v in states(rng, 20):
        tau = ctrl(0.0, q, v).copy()
        d = acrobot.dynamics(q, v)
        np.testing.assert_allclose(tau, d.M22bar @ ctrl.last_v2 + d.h2bar + d.phi2bar, atol=1e-9)


def test_arctan_reference_is_equation_53(acrobot, rng):
    ref = ua.ArctanReference(acrobot, alpha=0.8)
    for q, v in states(rng, 10):
        qd, qd_dot, _ = ref(0.0, q, v)
        assert qd[0] == pytest.approx(2 * 0.8 / np.pi * np.arctan(v[0]))
        assert qd_dot[0] == 0.0
    assert not ref.has_derivatives


def test_tracking_needs_reference_derivatives(acrobot):
    with pytest.raises(ua.InputError, match="tracking.*derivatives"):
        ua.CollocatedPFL(acrobot, ua.ArctanReference(acrobot, alpha=1.0), outer_loop="tracking")


def hand_made_plan(system: ua.System) -> ua.SwingUpPlan:
    """Three samples at rest, for the checks of what a plan is given to."""
    t, rest = np.array([0.0, 0.01, 0.02]), np.zeros((3, system.n))
    return ua.SwingUpPlan(t, rest, rest, np.zeros((3, system.n_active)), system.joint_names, system.active_joints,
                          step=0.01, node_step=0.01, success=True, status="Solve_Succeeded", cost=0.0)


def test_a_reference_is_given_only_to_a_law_for_its_joints(acrobot):
    """Eq. (53) is a law for q2 (collocated); a plan's active part is not a target for q1."""
    plan = ua.PlanReference(acrobot, hand_made_plan(acrobot), output="active")
    for law, reference, made_for in [(ua.NonCollocatedPFL, plan, "active"),
                                     (ua.NonCollocatedPFL, ua.ArctanReference(acrobot, alpha=1.0), "active"),
                                     (ua.CollocatedPFL, ua.PlanReference(acrobot, plan.plan, output="passive"),
                                      "passive")]:
        with pytest.raises(ua.InputError, match=f"is made for the {made_for} joints, but this law takes one for"):
            law(acrobot, reference)
    ua.CollocatedPFL(acrobot, plan)  # its own joints: accepted


def test_a_plan_of_another_partition_is_refused(acrobot):
    """Its torques drive the elbow; on a shoulder-driven robot they would move another joint."""
    shoulder_driven = ua.load(URDF / "acrobot.urdf", gravity=9.8, active=["shoulder"])
    with pytest.raises(ua.InputError, match=r"the plan drives active joints \['elbow'\], .* active \['shoulder'\]"):
        ua.PlanReference(shoulder_driven, hand_made_plan(acrobot))


@pytest.mark.parametrize("make, name, value", [
    (lambda s: ua.LQR(s), "K", np.zeros((1, 4))),
    (lambda s: ua.CollocatedPFL(s), "kp", [100.0]),
    (lambda s: ua.NonCollocatedPFL(s), "posture", None),
])
def test_a_controllers_design_is_fixed_once_built(acrobot, make, name, value):
    """Its law and compiled program hold it: a change would reach one loop only
    (an LQR's K halved gave 14 N m compiled and 28 N m from Python)."""
    controller = make(acrobot)
    with pytest.raises(ua.InputError, match=f"{type(controller).__name__}.{name} is fixed once the controller"):
        setattr(controller, name, value)
    held = getattr(controller, name)
    if isinstance(held, np.ndarray):
        with pytest.raises(ValueError, match="read-only"):
            held *= 0.5
    controller.reset()  # its state is not design: it still changes
    controller.saturation_count = 3


def test_a_controllers_repr_gives_its_design(acrobot, gymnast):
    assert repr(ua.LQR(acrobot, dt=0.01)).startswith(f"LQR(goal={[round(np.pi / 2, 6), 0.0]}, dt=0.01")
    law = ua.NonCollocatedPFL(gymnast, posture=[0.1, -0.2], singular_tol=0.05)
    assert "posture=[0.1, -0.2], singular_tol=0.05, on_singular='damp'" in repr(law)


@pytest.mark.parametrize("function, size, message", [(lambda t: (t, 0, 0), 0, "size must be a positive integer"),
                                                     (lambda t: (t, 0, 0), 1.5, "size must be a positive integer"),
                                                     ("sin", 1, "function must be a callable of time")])
def test_a_time_reference_of_no_outputs_or_no_function_is_refused(function, size, message):
    with pytest.raises(ua.InputError, match=message):
        ua.TimeReference(function, size)


def test_reference_of_wrong_size_is_refused(acrobot):
    with pytest.raises(ua.InputError, match="2 outputs.*active joints number 1"):
        ua.CollocatedPFL(acrobot, ua.ConstantReference([0.0, 0.0]))


@pytest.mark.parametrize("q, message", [([1j, 0.0], "real numbers, got complex"),
                                        (["a", "b"], "arrays of numbers: not real numbers"),
                                        (["0.5", "1"], "arrays of numbers: not real numbers"),
                                        ([True, False], "arrays of numbers: not real numbers"),
                                        ([0.5, True], "arrays of numbers: not real numbers"),
                                        (np.array(["2020-01-01", "2020-01-02"], dtype="datetime64[D]"),
                                         "arrays of numbers: not real numbers")])
def test_public_calls_on_states_refuse_what_is_not_real_numbers(acrobot, q, message):
    for call in (ua.LQR(acrobot).cost_to_go, lambda q, v: ua.ArctanReference(acrobot, alpha=1.0)(0.0, q, v)):
        with pytest.raises(ua.InputError, match=message):
            call(q, [0.0, 0.0])
    with pytest.raises(ua.InputError, match=r"states must be \(\.\.\., 2\) arrays, got shape \(3,\)"):
        acrobot.outside_position_limits(np.zeros(3))
    with pytest.raises(ua.InputError, match=message):
        acrobot.outside_position_limits(q)


def test_a_state_unpickled_in_a_worker_is_a_state(acrobot):
    """An unpickled float64 array carries an equal but distinct dtype object,
    which the fast paths' identity test sends through the full check."""
    q, v = (pickle.loads(pickle.dumps(np.array(x))) for x in ([-1.5, 0.2], [0.1, 0.0]))
    assert q.dtype is not np.dtype(float)
    recipe = ua.swing_up(acrobot)
    unpickled = recipe(0.0, q, v)
    recipe.reset()
    np.testing.assert_array_equal(unpickled, recipe(0.0, np.array([-1.5, 0.2]), np.array([0.1, 0.0])))
    checked = acrobot.check_state(q, v)
    assert all(x.dtype is np.dtype(float) for x in checked)


def test_parts_built_for_another_robot_are_refused(acrobot, pendubot):
    """The Acrobot and the Pendubot have as many joints and actuators, but
    the Pendubot's shoulder is its active joint: a reference, a controller
    or batched dynamics of one must not drive the other's joints."""
    other = r"was built for .*acrobot.urdf \(n = 2, active joints \['elbow'\] at \[1\]\), but .*pendubot.urdf " \
            r"has n = 2, active joints \['shoulder'\] at \[0\]"
    with pytest.raises(ua.InputError, match="reference ArctanReference " + other):
        ua.CollocatedPFL(pendubot, ua.ArctanReference(acrobot, alpha=1.0))
    with pytest.raises(ua.InputError, match="controller LQR " + other):
        ua.simulate(pendubot, ua.LQR(acrobot), pendubot.upright_configuration(), np.zeros(2), duration=0.01)
    with pytest.raises(ua.InputError, match="controller LQR " + other):
        ua.batch.simulate_batch(pendubot, ua.LQR(acrobot), np.zeros((2, 2)), np.zeros((2, 2)), duration=0.01)
    with pytest.raises(ua.InputError, match="controller LQR " + other):
        ua.batch.control_batch(ua.LQR(acrobot), 0.0, np.zeros((2, 2)), np.zeros((2, 2)),
                               ua.batch.BatchDynamics(pendubot))
    # another model of the same robot (a study's perturbed plant) is a plant like any other
    heavier = ua.load(URDF / "acrobot.urdf", gravity=9.81)
    assert ua.simulate(heavier, ua.LQR(acrobot), heavier.upright_configuration(), np.zeros(2), duration=0.01)


@pytest.mark.parametrize("outer_loop", ["tracking", "realizable"])
def test_noncollocated_passive_acceleration_equals_v1(acrobot, rng, outer_loop):
    reference = ua.TimeReference(lambda t: (np.pi / 2 + 0.3 * np.sin(t), 0.3 * np.cos(t), -0.3 * np.sin(t)), 1)
    ctrl = ua.NonCollocatedPFL(acrobot, reference, kp=20.0, kd=6.0, outer_loop=outer_loop)
    for q, v in states(rng):
        t = rng.uniform(0, 3)
        tau = ctrl(t, q, v).copy()
        qdd = acrobot.forward_dynamics(q, v, tau)
        np.testing.assert_allclose(qdd[acrobot.passive_index], ctrl.last_v1, atol=1e-9)
        # and v1 is the outer loop of eq. (38) / (56) on the passive joint
        error = (np.pi / 2 + 0.3 * np.sin(t) - q[0] + np.pi) % (2 * np.pi) - np.pi
        expected = (-0.3 * np.sin(t) + 6.0 * (0.3 * np.cos(t) - v[0]) + 20.0 * error if outer_loop == "tracking"
                    else 20.0 * error - 6.0 * v[0])
        np.testing.assert_allclose(ctrl.last_v1, [expected], atol=1e-12)
        d = acrobot.dynamics(q, v)
        # eq. (35): tau = M21tilde v1 + h2tilde + phi2tilde
        np.testing.assert_allclose(tau, d.M21tilde @ ctrl.last_v1 + d.h2tilde + d.phi2tilde, atol=1e-9)
        # eq. (34): the active accelerations are the internal dynamics
        np.testing.assert_allclose(qdd[1:], -d.M12_pinv @ (d.M11 @ ctrl.last_v1 + d.h1 + d.phi1), atol=1e-9)


def test_coupling_holds_for_table_1(acrobot):
    report = ua.inertial_coupling(acrobot)
    assert report.holds
    assert report.min_singular_value == pytest.approx(0.75, abs=1e-6)  # 1.25 - 0.5 at q2 = pi
    assert abs(abs(report.worst_configuration[1]) - np.pi) < 1e-3


def test_coupling_fails_when_I2_is_small(weak_acrobot):
    system = weak_acrobot
    report = ua.inertial_coupling(system)
    assert not report.holds
    assert report.min_singular_value < 1e-6
    q2 = report.worst_configuration[1]
    assert np.cos(q2) == pytest.approx(-0.9, abs=1e-4)  # m12 = 0.45 + 0.5 cos q2 = 0
    assert abs(q2) == pytest.approx(np.arccos(-0.9), abs=1e-3)
    with pytest.raises(ua.CouplingError) as err:
        ua.NonCollocatedPFL(system)
    message = str(err.value)
    assert "weak_acrobot.urdf" in message and "elbow=" in message and "(30)" in message


def test_noncollocated_refuses_more_passive_than_active(tmp_path):
    text = """<?xml version="1.0"?><robot name="three"><link name="base"/>""" + "".join(
        f"""<link name="l{i}"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
        <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
        <joint name="j{i}" type="continuous"><parent link="{'base' if i == 0 else f'l{i-1}'}"/>
        <child link="l{i}"/><origin xyz="{0 if i == 0 else 1} 0 0"/><axis xyz="0 -1 0"/></joint>"""
        for i in range(3)) + "</robot>"
    path = tmp_path / "three.urdf"
    path.write_text(text)
    system = ua.load(path, active=["j2"])
    with pytest.raises(ua.CouplingError, match="l = 2 passive.*m = 1 active"):
        ua.NonCollocatedPFL(system)


def test_noncollocated_damps_near_singular_M12(weak_acrobot):
    system = weak_acrobot
    ctrl = ua.NonCollocatedPFL(system, check_coupling=False, singular_tol=0.05)
    q_bad = np.array([0.0, np.arccos(-0.9)])
    with pytest.warns(ua.UnderactWarning, match="near-singular"):
        tau = ctrl(0.0, q_bad, np.zeros(2))
    assert np.all(np.isfinite(tau)) and ctrl.singular_count == 1
    strict = ua.NonCollocatedPFL(system, check_coupling=False, singular_tol=0.05, on_singular="raise")
    with pytest.raises(ua.CouplingError, match="near-singular at t = 0.0000"):
        strict(0.0, q_bad, np.zeros(2))


def test_lqr_closed_loop_is_stable_and_balances(acrobot):
    lqr = ua.LQR(acrobot)
    np.testing.assert_allclose(lqr.goal, [np.pi / 2, 0.0], atol=1e-9)
    assert np.all(lqr.closed_loop_eigenvalues().real < 0)
    np.testing.assert_allclose(lqr.S, lqr.S.T, atol=1e-8)
    assert np.all(np.linalg.eigvalsh(lqr.S) > 0)
    traj = ua.simulate(acrobot, lqr, lqr.goal + [0.05, -0.05], [0.0, 0.0], duration=5.0, dt=1e-3)
    assert np.max(np.abs(acrobot.wrap(traj.q[-1] - lqr.goal))) < 1e-4


def test_lqr_wraps_angles(acrobot):
    lqr = ua.LQR(acrobot)
    q, v = np.array([np.pi / 2 + 0.01 + 2 * np.pi, -0.02]), np.array([0.1, 0.0])
    np.testing.assert_allclose(lqr(0.0, q, v), lqr(0.0, q - [2 * np.pi, 0], v))


def test_lqr_refuses_non_equilibrium(acrobot):
    with pytest.raises(ua.InputError, match="not an equilibrium"):
        ua.LQR(acrobot, goal=[0.0, 0.0])


def test_torque_limit_saturates_and_is_reported(acrobot):
    ctrl = ua.CollocatedPFL(acrobot, ua.ConstantReference([1.0]), kp=400.0, kd=40.0, torque_limit=2.0)
    traj = ua.simulate(acrobot, ctrl, [-np.pi / 2, 0.0], [0.0, 0.0], duration=0.5)
    assert np.max(np.abs(traj.tau)) <= 2.0 + 1e-12
    assert traj.saturated.any() and ctrl.saturation_count > 0
    assert ctrl.peak_demand[0] > 2.0
    with pytest.raises(ua.InputError, match="torque_limit must be positive"):
        ua.CollocatedPFL(acrobot, torque_limit=0.0)
    for settings in ({"torque_limit": "5"}, {"torque_limit": [True]}, {"kp": True}, {"kd": "1"}):
        with pytest.raises(ua.InputError, match=f"{next(iter(settings))} must be a number or a vector of numbers"):
            ua.CollocatedPFL(acrobot, **settings)


def test_supervisor_reports_the_peak_demand_of_its_phases(acrobot):
    ctrl = ua.swing_up(acrobot, torque_limit=8.0)
    traj = ua.simulate(acrobot, ctrl, acrobot.hanging_configuration() + [0.05, 0.0], [0.0, 0.0], duration=3.0)
    assert traj.saturated.any()
    # replayed: the unclipped law of the phase that ran at each sample
    demand = [(ctrl.balance if mode == "balance" else ctrl.swing_up).compute(t, q, v)
              for t, q, v, mode in zip(traj.t, traj.q, traj.v, traj.mode)]
    np.testing.assert_allclose(ctrl.peak_demand, np.max(np.abs(demand), axis=0), rtol=1e-12)
    assert ctrl.peak_demand[0] > 8.0
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.peak_demand, [0.0])


def test_supervisor_switches_with_hysteresis(acrobot):
    lqr = ua.LQR(acrobot)

    class Hold(ua.Controller):
        mode = "swing-up"

        def compute(self, t, q, v):
            return np.zeros(1)

    supervisor = ua.Supervisor(Hold(acrobot), lqr, threshold=1.0, exit_threshold=3.0)
    goal = lqr.goal
    inside = np.sqrt(0.5 / lqr.S[0, 0])  # cost 0.5 along q1
    between = np.sqrt(2.0 / lqr.S[0, 0])  # cost 2
    outside = np.sqrt(4.0 / lqr.S[0, 0])  # cost 4
    zero = np.zeros(2)
    supervisor(0.0, goal + [between, 0], zero)
    assert supervisor.mode == "swing-up"
    supervisor(0.1, goal + [inside, 0], zero)
    assert supervisor.mode == "balance"
    supervisor(0.2, goal + [between, 0], zero)
    assert supervisor.mode == "balance"  # hysteresis: not out until cost > 3
    supervisor(0.3, goal + [outside, 0], zero)
    assert supervisor.mode == "swing-up"
    assert supervisor.switch_times == [0.1, 0.3]
    supervisor.reset()
    assert supervisor.mode == "swing-up" and supervisor.switch_times == []


def test_simulation_reports_non_finite_state(acrobot):
    def exploding(t, q, v):
        return np.array([1e300 if t > 0.05 else 0.0])

    with pytest.raises(ua.SimulationError, match=r"non-finite at t = 0\.05"):
        ua.simulate(acrobot, exploding, [0.0, 0.0], [0.0, 0.0], duration=1.0, dt=1e-3)


def test_a_hold_too_long_for_the_balance_law_is_named_as_a_cause(acrobot):
    """LQR's closed loop sampled every 0.1 s by a zero-order hold diverges
    (it balances at 0.05 s): the error names the hold as a cause to try."""
    lqr, start = ua.LQR(acrobot), acrobot.upright_configuration() + [0.01, 0.0]
    assert ua.evaluate_swing_up(acrobot, ua.simulate(acrobot, lqr, start, [0.0, 0.0], duration=30.0, dt=0.05)).success
    with pytest.raises(ua.SimulationError, match=r"try a shorter control period \(the torque is held 0\.1 s\)"):
        ua.simulate(acrobot, lqr, start, [0.0, 0.0], duration=30.0, dt=0.1)


def test_simulation_reports_non_finite_torque(acrobot):
    with pytest.raises(ua.SimulationError, match="non-finite torque.*t = 0"):
        ua.simulate(acrobot, lambda t, q, v: np.array([np.nan]), [0.0, 0.0], [0.0, 0.0], duration=1.0)


def test_a_law_that_overflows_at_a_finite_state_says_so(acrobot):
    """At |v| ~ 1e200 the recipe's terms overflow; the call, compiled or
    not, and the batched law name the state rather than return nan."""
    q, fast = np.array([0.1, 0.2]), np.array([1e200, 1e200])
    recipe = ua.swing_up(acrobot)
    for controller in (recipe, ua.CompiledController(recipe)):
        with pytest.raises(ua.SimulationError, match=r"non-finite torque .* at t = 0.5 s \(q = \[0.1, 0.2\], v = "):
            controller(0.5, q, fast)
    batch = ua.batch.BatchDynamics(acrobot)
    Q, V = np.array([[0.1, 0.2], [0.1, 0.2]]), np.array([[0.0, 0.0], fast])
    with pytest.raises(ua.SimulationError, match=r"for state 1 .* \(1 of 2 states\)"):
        ua.batch.control_batch(recipe, 0.0, Q, V, batch)
    assert np.isfinite(ua.batch.control_batch(recipe, 0.0, Q[:1], V[:1], batch)).all()


def test_simulation_zero_order_hold(acrobot):
    calls = []

    def ctrl(t, q, v):
        calls.append(t)
        return np.array([np.sin(10 * t)])

    traj = ua.simulate(acrobot, ctrl, [0.0, 0.0], [0.0, 0.0], duration=0.1, dt=1e-3, control_dt=1e-2, substeps=2)
    assert len(traj) == 101 and len(calls) == 11
    np.testing.assert_allclose(traj.tau[:10, 0], 0.0)
    np.testing.assert_allclose(traj.tau[10:20, 0], np.sin(0.1))
    with pytest.raises(ua.InputError, match="multiple of dt"):
        ua.simulate(acrobot, ctrl, [0.0, 0.0], [0.0, 0.0], duration=0.1, dt=1e-3, control_dt=1.5e-3)


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_trajectory_round_trip(acrobot, tmp_path, suffix):
    traj = ua.simulate(acrobot, ua.LQR(acrobot), [1.5, 0.1], [0.0, 0.0], duration=0.2)
    back = ua.Trajectory.load(traj.save(tmp_path / f"run{suffix}"))
    for name in ("t", "q", "v", "tau"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))
    if suffix == ".csv":  # an editor's blank lines after the end line are not rows
        with (tmp_path / "run.csv").open("a") as csv_file:
            csv_file.write("\n\n")
        np.testing.assert_array_equal(ua.Trajectory.load(tmp_path / "run.csv").q, traj.q)
    assert back.mode.tolist() == traj.mode.tolist()
    assert back.joint_names == ("shoulder", "elbow") and back.active_joints == ("elbow",)
    with pytest.raises(ua.InputError, match="use .csv or .npz"):
        traj.save(tmp_path / "run.txt")


def _csv_lines(acrobot, tmp_path) -> list[str]:
    traj = ua.simulate(acrobot, ua.LQR(acrobot), [1.5, 0.1], [0.0, 0.0], duration=0.003)
    return traj.save(tmp_path / "good.csv").read_text().splitlines()


@pytest.mark.parametrize("corrupt, message", [
    (lambda lines: [lines[0], "# end: 0 rows"], "has no samples"),
    (lambda lines: [lines[0], lines[1], ",".join(lines[2].split(",")[:-2]), "# end: 2 rows"],
     "row 3 has 6 columns, expected 8"),
    (lambda lines: [lines[0], lines[1].replace(lines[1].split(",")[1], "x", 1), "# end: 1 rows"],
     "row 2: could not convert"),
    (lambda lines: [lines[0], lines[1][:-1] + "yes", "# end: 1 rows"], "'saturated' must be 0 or 1, got 'yes'"),
    (lambda lines: [lines[0].replace("v:elbow", "w:elbow"), *lines[1:]], "is not that of Trajectory.save"),
    (lambda lines: lines[:3], "cut short .after 2 rows"),
    (lambda lines: [*lines[:3], lines[-1]], "says 4 rows, the file holds 2"),
    (lambda lines: [lines[0], lines[1].replace(lines[1].split(",")[2], "nan", 1), *lines[2:]],
     r"bad.csv: trajectory q is not finite at sample 0 \(t = 0 s\)"),
    (lambda lines: [lines[0], lines[1], lines[1], *lines[3:]], r"bad.csv: trajectory times must increase, but t\[1\]"),
])
def test_a_corrupt_trajectory_csv_is_refused_by_row(acrobot, tmp_path, corrupt, message):
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(corrupt(_csv_lines(acrobot, tmp_path))) + "\n")
    with pytest.raises(ua.InputError, match=message):
        ua.Trajectory.load(path)


def test_trajectory_arrays_must_agree(tmp_path):
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"t,\xff\xfe\n")
    with pytest.raises(ua.InputError, match="not a trajectory CSV"):
        ua.Trajectory.load(binary)
    with pytest.raises(ua.InputError, match=r"q has shape \(1, 2\), expected 2 rows"):
        ua.Trajectory([0.0, 1.0], [[0.0, 0.0]], [[0.0, 0.0]], [0.0, 0.0], ["a", "a"])
    with pytest.raises(ua.InputError, match=r"active_joints names 1 columns \['elbow'\], but tau has 5"):
        ua.Trajectory([0.0], [[0.0, 0.0]], [[0.0, 0.0]], [[0.0] * 5], ["a"], ("s", "e"), ("elbow",))
    with pytest.raises(ua.InputError, match="non-empty 1-D array of times"):
        ua.Trajectory([[0.0, 1.0]], [[0.0], [0.0]], [[0.0], [0.0]], [0.0, 0.0], ["a", "a"])
    with pytest.raises(ua.InputError, match=r"tau is not finite at sample 1 \(t = 1 s\) and at 1 more"):
        ua.Trajectory([0.0, 1.0, 2.0], np.zeros((3, 2)), np.zeros((3, 2)), [0.0, np.inf, np.nan], ["a"] * 3)


def test_scores_refuse_what_is_not_a_finite_trajectory_of_the_system(acrobot):
    run = ua.simulate(acrobot, ua.LQR(acrobot), acrobot.upright_configuration(), np.zeros(2), duration=0.01)
    run.v[4, 1] = np.nan  # edited after it was built: the scores would read NaN
    for score in (ua.evaluate_swing_up, ua.realaigym_score):
        with pytest.raises(ua.InputError, match=r"trajectory v is not finite at sample 4 \(t = 0.004 s\)"):
            score(acrobot, run)
        with pytest.raises(ua.InputError, match="expected a Trajectory of .*acrobot.urdf, got tuple"):
            score(acrobot, (1, 2))
    wide = ua.Trajectory(run.t, run.q, np.zeros_like(run.q), np.zeros((len(run), 3)), run.mode)
    with pytest.raises(ua.InputError, match=r"torques \['tau0', 'tau1', 'tau2'\]\) does not fit .* m = 1"):
        ua.evaluate_swing_up(acrobot, wide)


def test_lqr_weights_must_be_positive(acrobot):
    with pytest.raises(ua.InputError, match="R must be positive definite"):
        ua.LQR(acrobot, R=-1.0)
    with pytest.raises(ua.InputError, match="Q must be finite and symmetric"):
        ua.LQR(acrobot, Q=np.triu(np.ones((4, 4))))
    with pytest.raises(ua.InputError, match="R must be a matrix of numbers"):
        ua.LQR(acrobot, R="a")


def test_supervisor_refuses_bad_thresholds_and_non_lqr_balance(acrobot):
    pfl = ua.CollocatedPFL(acrobot)
    with pytest.raises(ua.InputError, match="exit_threshold must be finite"):
        ua.Supervisor(pfl, ua.LQR(acrobot), threshold=1.0, exit_threshold=float("nan"))
    with pytest.raises(ua.InputError, match="threshold must be a positive number"):
        ua.Supervisor(pfl, ua.LQR(acrobot), threshold="x")
    with pytest.raises(ua.InputError, match="balance must be an LQR"):
        ua.Supervisor(pfl, pfl, threshold=1.0)


def test_supervisor_applies_each_controllers_own_limit(acrobot):
    """The balance torque is limited by the balance controller, not the swing-up's."""
    supervisor = ua.Supervisor(ua.CollocatedPFL(acrobot, torque_limit=1.0), ua.LQR(acrobot), threshold=1e9)
    q, v = np.array([1.4, 0.1]), np.zeros(2)
    np.testing.assert_allclose(supervisor(0.0, q, v), supervisor.balance.law(0.0, q, v))
    assert abs(supervisor.balance.law(0.0, q, v)[0]) > 1.0


@pytest.mark.parametrize("kwargs, message", [
    (dict(duration=None), "duration must be a number"),
    (dict(dt=5.0, duration=1.0), "whole number"),
    (dict(duration=0.0105, dt=1e-3), "whole number"),
    (dict(substeps="a"), "substeps must be a positive integer"),
])
def test_simulation_step_arguments_are_checked(acrobot, kwargs, message):
    with pytest.raises(ua.InputError, match=message):
        ua.simulate(acrobot, ua.LQR(acrobot), [1.5, 0.0], [0.0, 0.0], **{"duration": 1.0, **kwargs})


def test_simulation_refuses_a_controller_for_another_robot(acrobot):
    gymnast = ua.load(URDF / "gymnast.urdf")
    with pytest.raises(ua.InputError, match="built for .*acrobot.urdf.*n = 2.*gymnast.urdf has n = 3"):
        ua.simulate(gymnast, ua.LQR(acrobot), [0.0] * 3, [0.0] * 3, duration=0.1)
    with pytest.raises(ua.InputError, match="must be callable"):
        ua.simulate(acrobot, "lqr", [0.0] * 2, [0.0] * 2, duration=0.1)


CHECKED_CONTROLLERS = {"collocated": ua.CollocatedPFL, "lqr": lambda s: ua.LQR(s, torque_limit=5.0),
                       "supervisor": lambda s: ua.swing_up(s, torque_limit=20.0),
                       "compiled": lambda s: ua.CompiledController(ua.swing_up(s, torque_limit=20.0))}


@pytest.mark.parametrize("make", CHECKED_CONTROLLERS.values(), ids=CHECKED_CONTROLLERS.keys())
def test_controllers_check_the_state_before_their_compiled_laws(acrobot, make):
    """Sequences are converted (same torque as arrays); a state of the wrong
    length is refused by name, never read past its end."""
    controller = make(acrobot)
    q, v = np.array([-1.2, 0.4]), np.array([0.3, -0.1])
    np.testing.assert_array_equal(controller(0.0, q.tolist(), v.tolist()), controller(0.0, q, v))
    with pytest.raises(ua.InputError, match=r"q has shape \(3,\), expected \(2,\)"):
        controller(0.0, np.zeros(3), np.zeros(3))
    with pytest.raises(ua.InputError, match=r"v has shape \(1,\), expected \(2,\)"):
        controller(0.0, q, np.zeros(1))


@pytest.mark.parametrize("make", CHECKED_CONTROLLERS.values(), ids=CHECKED_CONTROLLERS.keys())
def test_a_non_finite_time_or_state_is_refused_by_name_and_changes_nothing(acrobot, make):
    """A nan or inf in t, q or v, as floats, float arrays or lists, raises
    InputError naming it, not a nan torque (saturation would pass it on);
    the refused call leaves the controller as it was, so the next call
    equals a fresh controller's. Finite entries whose sum overflows pass."""
    controller, fresh = make(acrobot), make(acrobot)
    q, v = np.array([1.4, 0.1]), np.array([0.3, -0.1])
    for t, bad_q, bad_v, name in [(np.nan, q, v, "t"), (np.inf, q, v, "t"), ("soon", q, v, "t"),
                                  (0.0, np.array([np.nan, 0.1]), v, "q"), (0.0, [1.4, -np.inf], v, "q"),
                                  (0.0, q, np.array([np.inf, -np.inf]), "v"), (0.0, q, np.array([0.0, np.nan]), "v")]:
        with pytest.raises(ua.InputError, match=rf"^{name}\b.*(finite|number)"):
            controller(t, bad_q, bad_v)
    np.testing.assert_array_equal(controller(0.0, q, v), fresh(0.0, q, v))
    assert controller.saturation_count == fresh.saturation_count
    huge = np.array([1e308, 1e308])
    np.testing.assert_array_equal(controller(0.0, huge, v), fresh(0.0, huge, v))


def test_to_pinocchio_refuses_a_configuration_of_the_wrong_length(acrobot, rng, tmp_path):
    revolute = (URDF / "acrobot.urdf").read_text().replace(
        'type="continuous">', 'type="revolute">\n    <limit lower="-3.2" upper="3.2" effort="100" velocity="10"/>')
    (tmp_path / "revolute.urdf").write_text(revolute)
    bounded = ua.load(tmp_path / "revolute.urdf")  # no cos/sin pairs: q is Pinocchio's configuration
    assert bounded.model.nq == 2
    for system in (acrobot, bounded):
        with pytest.raises(ua.InputError, match=r"q has shape \(3,\), expected \(2,\)"):
            system.to_pinocchio(np.zeros(3))
        q = rng.uniform(-3, 3, 2)
        # a list is converted, to the same configuration
        np.testing.assert_array_equal(system.to_pinocchio(q.tolist()).copy(), system.to_pinocchio(q))
    with pytest.raises(ua.InputError, match=r"q_pin has shape \(2,\), expected \(4,\)"):
        acrobot.from_pinocchio_configuration([1.0, 0.0])
    with pytest.raises(ua.InputError, match="2 entries per row"):
        acrobot.wrap([0.1])


def test_references_and_the_cost_to_go_check_shapes(acrobot):
    """Their kernels index without bounds checks too."""
    references = [ua.ArctanReference(acrobot, alpha=1.0), ua.swing_up(acrobot).swing_up.reference,
                  ua.swing_up(acrobot, method="noncollocated").swing_up.reference]
    for reference in references:
        with pytest.raises(ua.InputError, match=r"states must be \(2,\) or \(N, 2\).*q \(3,\)"):
            reference(0.0, np.zeros(3), np.zeros(3))
        # and a stack of the right width, or a list for one state, is fine
        assert reference(0.0, np.zeros((4, 2)), np.zeros((4, 2)))[0].shape == (4, 1)
        np.testing.assert_array_equal(reference(0.0, [0.1, 0.2], [0.0, 0.3])[0],
                                      reference(0.0, np.array([0.1, 0.2]), np.array([0.0, 0.3]))[0])
    with pytest.raises(ua.InputError, match=r"q \(4, 1\) and v \(4, 1\)"):
        ua.LQR(acrobot).cost_to_go(np.zeros((4, 1)), np.zeros((4, 1)))


@pytest.mark.parametrize("make, message", [
    (lambda s: ua.ArctanReference(s, 1.0, gain=np.nan), "gain must be finite"),
    (lambda s: ua.ArctanReference(s, 1.0, gain="a"), "gain must be a number, got 'a'"),
    (lambda s: ua.ArctanReference(s, 1.0, driver=[[np.nan]]), r"driver \(m, l\) must be finite"),
    (lambda s: ua.ArctanReference(s, 1.0, driver=[1.0, 2.0]), r"driver \(m, l\) has shape \(2,\), expected \(1, 1\)"),
    (lambda s: ua.ConstantReference([np.nan]), "position must be finite"),
    (lambda s: ua.ConstantReference(None), "position must be numbers"),
    (lambda s: ua.ConstantReference([[0.5]]), r"position has shape \(1, 1\)"),
    (lambda s: ua.EnergyShapingReference(s, 1.0, s.upright_configuration(), nudge=np.nan), "nudge must be finite"),
    (lambda s: ua.EnergyShapingReference(s, 1.0, s.upright_configuration(), center="a"), "center must be numbers"),
    (lambda s: ua.NonCollocatedPFL(s, posture=[np.nan]), r"posture \(active joints \['elbow'\]\) must be finite"),
    (lambda s: ua.NonCollocatedPFL(s, singular_tol=-1.0), "singular_tol must be non-negative"),
    (lambda s: ua.NonCollocatedPFL(s, singular_tol=np.nan), "singular_tol must be finite"),
    (lambda s: ua.swing_up(s, energy_gain=np.nan), "energy_gain must be finite"),
    (lambda s: ua.swing_up(s, method="noncollocated", alpha=np.nan), "alpha must be finite"),
])
def test_reference_and_law_parameters_are_checked_by_name(acrobot, make, message):
    with pytest.raises(ua.InputError, match=message):
        make(acrobot)


def test_a_reference_output_of_the_wrong_size_is_refused():
    """The compiled laws would read past a short output: the default
    Reference.evaluate checks what a user's reference returns."""
    chain = ua.models.planar_chain([1.0] * 3, [0.5] * 3)
    short = ua.TimeReference(lambda t: ([0.3], [0.0], [0.0]), size=2)
    controller = ua.CollocatedPFL(chain, short, outer_loop="tracking")
    with pytest.raises(ua.InputError, match=r"returned a position of shape \(1,\) at t = 0, expected \(2,\)"):
        controller(0.0, np.array([-1.5, 0.1, 0.2]), np.zeros(3))
    two = ua.TimeReference(lambda t: ([0.3, 0.3], [0.0, 0.0]), size=2)
    with pytest.raises(ua.InputError, match=r"must return \(position, velocity, acceleration\)"):
        ua.CollocatedPFL(chain, two, outer_loop="tracking")(0.0, np.zeros(3), np.zeros(3))


@pytest.mark.parametrize("call, message", [
    (lambda s: ua.simulate("acrobot.urdf", ua.LQR(s), [0.0, 0.0], [0.0, 0.0]),
     r"system must be an underact System \(load it first"),
    (lambda s: ua.swing_up("acrobot.urdf"), "system must be an underact System"),
    (lambda s: ua.inertial_coupling(None), "system must be an underact System, got None"),
    (lambda s: ua.CollocatedPFL("acrobot.urdf"), "system must be an underact System"),
    (lambda s: ua.ArctanReference("acrobot.urdf", 1.0), "system must be an underact System"),
    (lambda s: ua.EnergyShapingReference("acrobot.urdf", 1.0, [0.0, 0.0]), "system must be an underact System"),
    (lambda s: ua.evaluate_swing_up("acrobot.urdf", None, goal=[0.0, 0.0]), "system must be an underact System"),
    (lambda s: ua.Supervisor(lambda t, q, v: [0.0], ua.LQR(s), 1.0), "swing_up must be an underact Controller"),
    (lambda s: ua.simulate(s, lambda t, q, v: None, [0.0, 0.0], [0.0, 0.0], duration=0.01),
     "did not return torques at t = 0 s: it returned None"),
    (lambda s: ua.simulate(s, ua.LQR(s), [0.0, 0.0], [0.0, 0.0], duration=True), "duration must be a number"),
    (lambda s: ua.evaluate_swing_up(s, ua.simulate(s, ua.LQR(s), [1.5, 0.0], [0.0, 0.0], duration=0.01),
                                    goal=[0.1]), r"q has shape \(1,\), expected \(2,\)"),
    (lambda s: ua.evaluate_swing_up(s, ua.simulate(s, ua.LQR(s), [1.5, 0.0], [0.0, 0.0], duration=0.01),
                                    hold=-1.0), "hold must be non-negative"),
])
def test_wrong_kinds_of_argument_are_refused_by_name(acrobot, call, message):
    with pytest.raises(ua.InputError, match=message):
        call(acrobot)


def test_an_error_inside_the_controller_reaches_the_user_unchanged(acrobot):
    """Not relabelled as a bad return value: the traceback points into the law."""
    def broken(t, q, v):
        raise ValueError("inside the user's law")

    with pytest.raises(ValueError, match="inside the user's law") as caught:
        ua.simulate(acrobot, broken, [0.0, 0.0], [0.0, 0.0], duration=0.01)
    assert type(caught.value) is ValueError  # not an InputError (a ValueError too) about the return value


def test_ragged_vectors_are_refused_by_name(acrobot):
    with pytest.raises(ua.InputError, match="ConstantReference's position must be a vector of numbers"):
        ua.ConstantReference([[1.0, 2.0], [3.0]])
    with pytest.raises(ua.InputError, match="posture .* must be a vector of numbers"):
        ua.NonCollocatedPFL(acrobot, posture=[[1.0], [2.0, 3.0]])
