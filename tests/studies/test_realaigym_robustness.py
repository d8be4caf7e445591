"""The RealAIGym robustness protocol: each effect against its definition on
hand-checked cases, the plant against the URDF and its own equations, the
scoring rules on synthetic results, the state estimator and the delay
compensator, and the benchmark's quick mode."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import underact as ua
from support import ROOT, URDF
from underact.model.integration import rk4_step
from underact.studies import realaigym as protocol
from underact.studies.perturbations import GaussianPushes, MeasurementDelay, TorqueNoise, TorqueResponse

DT = protocol.DT


@pytest.fixture(scope="module")
def acrobot():
    return ua.load(URDF / "realaigym_acrobot.urdf")


class Constant:
    """A controller that commands a fixed torque and remembers what it saw."""

    def __init__(self, tau):
        self.tau, self.seen = np.atleast_1d(np.asarray(tau, dtype=float)), []

    def __call__(self, t, q, v):
        self.seen.append((t, np.array(q), np.array(v)))
        return self.tau.copy()

    def reset(self):
        self.seen = []


def test_the_torque_response_moves_a_fraction_of_the_way_from_the_last_applied_torque():
    lagging = TorqueResponse(Constant(4.0), 0.5, limit=[6.0])
    lagging.reset()
    applied = [float(lagging(k * DT, np.zeros(2), np.zeros(2))[0]) for k in range(4)]
    assert applied == [2.0, 3.0, 3.5, 3.75]  # last + 0.5 (4 - last), from 0
    overshooting = TorqueResponse(Constant(4.0), 2.0, limit=[6.0])
    overshooting.reset()
    applied = [float(overshooting(k * DT, np.zeros(2), np.zeros(2))[0]) for k in range(3)]
    assert applied == [6.0, 2.0, 6.0]  # 8 clipped to 6; 6 + 2 (4 - 6) = 2; 2 + 2 (4 - 2) = 6


def test_torque_noise_is_added_before_the_clip():
    seed = np.random.SeedSequence(3)
    noisy = TorqueNoise(Constant(5.9), 0.5, seed, limit=[6.0])
    noisy.reset()
    draws = np.random.default_rng(seed).standard_normal(50)
    got = [float(noisy(k * DT, np.zeros(2), np.zeros(2))[0]) for k in range(50)]
    np.testing.assert_allclose(got, np.minimum(5.9 + 0.5 * draws, 6.0))
    assert max(got) == 6.0 and min(got) < 5.9


def test_pushes_are_added_after_the_clip_and_may_exceed_the_limit():
    centres, widths = np.array([[1.0, 3.0, 5.0]]), np.array([[0.05, 0.1, 0.08]])
    amplitudes = np.array([[4.0, -2.0, 1.0]])
    pushed = GaussianPushes(TorqueNoise(Constant(6.0), 0.0, np.random.SeedSequence(0), limit=[6.0]), centres, widths,
                            amplitudes)
    pushed.reset()
    at_peak = pushed(1.0, np.zeros(2), np.zeros(2))[0]
    expected = 6.0 + 4.0 + -2.0 * np.exp(-4.0 / 0.02) + 1.0 * np.exp(-16.0 / (2 * 0.08**2))
    assert at_peak == pytest.approx(expected) and at_peak > 6.0
    half = 1.0 + 0.05 * np.sqrt(2 * np.log(2))  # half the amplitude at one half-width
    assert pushed(half, np.zeros(2), np.zeros(2))[0] == pytest.approx(6.0 + 2.0, rel=1e-9)


def test_the_delay_holds_the_start_state_until_there_is_history():
    inner = Constant(0.0)
    delayed = MeasurementDelay(inner, 3 * DT)
    delayed.reset()
    for k in range(8):
        delayed(k * DT, np.array([float(k), 0.0]), np.array([10.0 * k, 0.0]))
    seen = [int(q[0]) for _, q, _ in inner.seen]
    assert seen == [0, 0, 0, 0, 1, 2, 3, 4]  # k - 3, the start state until step 3


def test_the_pushes_are_drawn_as_realaigym_draws_them():
    rng = np.random.default_rng(11)
    for _ in range(200):
        centres, widths, amplitudes = protocol.push_pulses(rng)
        assert centres.shape == widths.shape == amplitudes.shape == (2, 3)
        ordered = np.sort(centres.ravel())
        assert 1.0 <= ordered[0] <= 1.5 and np.all((np.diff(ordered) >= 1.0) & (np.diff(ordered) <= 1.5))
        assert ordered[-1] <= 9.0
        assert np.all((widths >= 0.05) & (widths <= 0.1))
        assert np.all((np.abs(amplitudes) >= 0.5) & (np.abs(amplitudes) <= 5.0))


def test_a_push_run_pushes_the_active_joint_with_its_own_draw(acrobot, monkeypatch):
    made = []

    class Recorded(GaussianPushes):
        def __init__(self, inner, centres, widths, amplitudes):
            super().__init__(inner, centres, widths, amplitudes)
            made.append(self)

    monkeypatch.setattr(protocol, "GaussianPushes", Recorded)
    runs = protocol.protocol_runs("acrobot", "energy (collocated)", quick=True)
    run = next(r for r in runs if r.category == "pushes")
    protocol.run_protocol_item(run)
    centres, widths, amplitudes = protocol.push_pulses(np.random.default_rng(np.random.SeedSequence(list(run.seed))))
    (pushes,) = made
    # the elbow's row only: the shoulder's pulses do nothing in RealAIGym's plant
    np.testing.assert_array_equal(pushes.centres, centres[acrobot.active_index])
    np.testing.assert_array_equal(pushes.amplitudes, amplitudes[acrobot.active_index])


def test_the_plant_is_the_urdf_at_nominal_and_realaigyms_equations_off_it(acrobot):
    nominal = protocol.DoublePendulumParameters.of(acrobot)
    assert nominal.m1 == pytest.approx(0.5234602302310271) and nominal.I2 == pytest.approx(0.05086984812807257)
    rng = np.random.default_rng(0)
    plant = protocol.DoublePendulumPlant(acrobot, nominal)
    for _ in range(5):
        q, v, tau = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 1)
        np.testing.assert_allclose(plant.forward_dynamics(q, v, tau), acrobot.forward_dynamics(q, v, tau), atol=1e-10)
    p = nominal.edited("Ir", 1e-4).edited("cf2", -0.2).edited("b1", 0.1).edited("m2r2", 1.2)
    assert p.r2 == pytest.approx(1.2 * nominal.r2) and p.I2 == nominal.I2 and p.m2 == nominal.m2
    q, v, tau = np.array([0.4, -1.1]), np.array([0.7, -2.0]), np.array([1.5])
    h, c2, s2 = p.m2 * p.l1 * p.r2, np.cos(q[1]), np.sin(q[1])
    M = np.array([[p.I1 + p.I2 + p.m2 * p.l1**2 + 2 * h * c2 + 37 * p.Ir, p.I2 + h * c2 - 6 * p.Ir],
                  [p.I2 + h * c2 - 6 * p.Ir, p.I2 + 36 * p.Ir]])
    C = np.array([[-2 * h * s2 * v[1], -h * s2 * v[1]], [h * s2 * v[0], 0.0]])
    G = np.array([-p.m1 * p.g * p.r1 * np.sin(q[0]) - p.m2 * p.g * (p.l1 * np.sin(q[0]) + p.r2 * np.sin(q.sum())),
                  -p.m2 * p.g * p.r2 * np.sin(q.sum())])
    F = np.array([0.1 * v[0], -0.2 * np.arctan(100 * v[1])])
    expected = np.linalg.solve(M, G + np.array([0.0, tau[0]]) - C @ v - F)
    np.testing.assert_allclose(protocol.DoublePendulumPlant(acrobot, p).forward_dynamics(q, v, tau), expected,
                               rtol=1e-12)


@pytest.mark.parametrize(("q", "v", "success"), [
    ([np.pi, 0.0], [0.0, 0.0], True),
    ([-np.pi, 2 * np.pi], [0.99, -0.99], True),  # q1 wraps to [0, 2 pi), q2 to [-pi, pi)
    ([np.pi + 0.349, -0.349], [0.0, 0.0], True),
    ([np.pi + 0.35, 0.0], [0.0, 0.0], False),  # strict
    ([np.pi, 0.0], [1.0, 0.0], False),
    ([3 * np.pi, 0.2], [0.0, -0.5], True),
    ([0.0, 0.0], [0.0, 0.0], False),
])
def test_only_the_final_state_counts(q, v, success):
    assert protocol.final_state_success(np.array(q), np.array(v)) is success


def test_the_scores_follow_the_leaderboards_rules():
    runs = protocol.protocol_runs("acrobot", "energy (collocated)")
    assert len(runs) == 722
    counts = {c: sum(r.category == c for r in runs) for c in protocol.CATEGORY_ORDER}
    assert counts == {"model": 210, "velocity_noise": 210, "torque_noise": 210, "response": 21, "delay": 21,
                      "pushes": 50}

    def outcome(run):
        if run.category in ("velocity_noise", "torque_noise"):
            # level L: 6 of 10 succeed when L is even, exactly half (5) when odd
            return run.repetition < (6 if run.level % 2 == 0 else 5)
        if run.category == "model":
            return run.parameter in ("Ir", "b1", "cf1")  # 3 of 10 parameters
        if run.category == "pushes":
            return run.repetition < 20
        return run.level < 7  # 7 of 21

    scores = protocol.category_scores(runs, [{"success": outcome(run)} for run in runs])
    assert scores["model"] == pytest.approx(63 / 210)
    assert scores["velocity_noise"] == scores["torque_noise"] == pytest.approx(11 / 21)  # half is not more than half
    assert scores["response"] == scores["delay"] == pytest.approx(7 / 21)
    assert scores["pushes"] == pytest.approx(20 / 50)
    assert scores["overall"] == pytest.approx((63 / 210 + 2 * 11 / 21 + 2 * 7 / 21 + 20 / 50) / 6)


class Replay:
    """A controller that commands recorded torques step by step and keeps the states it is given."""

    def __init__(self, torques, dt):
        self.torques, self.dt, self.seen = torques, dt, []

    def __call__(self, t, q, v):
        self.seen.append(np.r_[q, v])
        return self.torques[int(round(t / self.dt))]

    def reset(self):
        self.seen = []


@pytest.fixture(scope="module")
def swing(acrobot):
    """A known trajectory: the energy swing-up's first 3 s."""
    return ua.simulate(acrobot, ua.swing_up(acrobot, "energy", torque_limit=6.0), np.zeros(2), np.zeros(2),
                       duration=3.0, dt=DT)


def test_the_estimator_converges_on_a_noisy_measurement_of_a_known_trajectory(acrobot, swing):
    sigma = 0.3
    inner = Replay(swing.tau, DT)
    estimator = ua.StateEstimator(inner, acrobot, DT, velocity_noise=sigma)
    estimator.reset()
    rng = np.random.default_rng(5)
    for k, t in enumerate(swing.t):
        estimator(t, swing.q[k], swing.v[k] + sigma * rng.standard_normal(2))
    error = np.array(inner.seen)[100:, 2:] - swing.v[100:]  # after the first 0.2 s
    rms = np.sqrt(np.mean(error**2, axis=0))
    assert np.all(rms < 0.5 * sigma)  # the filter takes more than half the noise out
    assert np.all(rms < 1.5 * estimator.velocity_std)  # and does as well as its own covariance says
    assert np.all(np.abs(error.mean(axis=0)) < 3 * rms / np.sqrt(len(error) / 50))  # no bias


def test_an_update_is_the_model_prediction_plus_the_gains_times_the_wrapped_innovations(acrobot):
    estimator = ua.StateEstimator(Constant(0.7), acrobot, DT, velocity_noise=0.2)
    estimator.reset()
    q0, v0 = np.array([3.1, -0.4]), np.array([1.5, -2.0])
    estimator(0.0, q0, v0)  # the first measurement is the estimate; the torque 0.7 then acts
    q_meas, v_meas = np.array([-3.1, -0.35]), np.array([1.4, -1.8])  # q1 across the +-pi seam
    q_est, v_est = estimator.update(q_meas, v_meas)
    # the prediction: one RK4 step on Pinocchio's ABA with the torque commanded
    q_pred, v_pred, _ = rk4_step(acrobot, q0, v0, np.array([0.7]), DT, tuple(np.empty(2) for _ in range(6)))
    dq = np.array([q_meas[0] + 2 * np.pi - q_pred[0], q_meas[1] - q_pred[1]])  # the innovation, wrapped
    dv = v_meas - v_pred
    K = estimator.gain
    np.testing.assert_allclose(q_est, q_pred + K[:, 0, 0] * dq + K[:, 0, 1] * dv, rtol=0, atol=1e-12)
    np.testing.assert_allclose(v_est, v_pred + K[:, 1, 0] * dq + K[:, 1, 1] * dv, rtol=0, atol=1e-12)
    assert abs(dq[0]) < 0.2  # the seam was crossed, not taken as a 6 rad error
    with pytest.raises(ua.InputError, match=r"\(2,\) each, got \(3,\)"):
        estimator.update(np.zeros(3), np.zeros(2))


def test_delay_compensation_recovers_the_present_state_on_the_acrobot(acrobot, swing):
    steps = 10
    heavier = protocol.DoublePendulumPlant(acrobot, protocol.DoublePendulumParameters.of(acrobot).edited("m2", 1.05))
    for plant, exact in ((acrobot, True), (heavier, False)):
        truth = ua.simulate(plant, Replay(swing.tau, DT), np.zeros(2), np.zeros(2), duration=3.0, dt=DT)
        inner = Replay(truth.tau, DT)
        compensator = ua.DelayCompensator(inner, acrobot, steps * DT, DT)
        compensator.reset()
        for k, t in enumerate(truth.t):
            j = max(k - steps, 0)  # the state measured at step k: the start state until step 10
            compensator(t, truth.q[j], truth.v[j])
        present = np.c_[truth.q, truth.v]
        delayed = present[np.maximum(np.arange(len(present)) - steps, 0)]
        raw = np.abs(delayed - present).max(axis=1)
        compensated = np.abs(np.array(inner.seen) - present).max(axis=1)
        if exact:  # the controller's model is the plant: the prediction is the present state
            assert compensated.max() < 1e-9 < raw.max()
        else:  # 5 % off in link 2's mass: the error left grows over 10 steps only
            assert compensated.max() < 0.1 * raw.max() and compensated.mean() < 0.1 * raw.mean()


def test_the_estimator_and_the_compensator_compose_in_a_closed_loop(acrobot):
    inner = ua.swing_up(acrobot, "energy", torque_limit=6.0)
    controller = ua.StateEstimator(ua.DelayCompensator(inner, acrobot, 4 * DT, DT), acrobot, DT,
                                   velocity_noise=0.05, delay=4 * DT)
    run = ua.simulate(acrobot, MeasurementDelay(controller, 4 * DT), np.zeros(2), np.zeros(2), duration=10.0, dt=DT)
    assert protocol.final_state_success(run.q[-1], run.v[-1])
    assert run.mode[-1] == "balance"


def test_a_model_predicting_wrapper_runs_only_at_its_own_step(acrobot):
    """Called every 1 ms, an estimator stepping its model by 2 ms would
    predict twice as far as the plant moves."""
    estimator = ua.StateEstimator(Constant(0.0), acrobot, 2e-3, velocity_noise=0.05)
    for controller in (estimator, MeasurementDelay(estimator, 4e-3)):
        with pytest.raises(ua.InputError, match=f"controller {type(controller).__name__} predicts with a model "
                                                "stepped every 0.002 s, but it would be called every 0.001 s"):
            ua.simulate(acrobot, controller, np.zeros(2), np.zeros(2), duration=0.01, dt=1e-3)
        assert ua.simulate(acrobot, controller, np.zeros(2), np.zeros(2), duration=0.01, dt=1e-3, control_dt=2e-3)
    with pytest.raises(ua.InputError, match="the controller wrapped must be callable"):
        ua.StateEstimator(None, acrobot, 2e-3, velocity_noise=0.05)
    no_delay = ua.DelayCompensator(Constant(0.0), acrobot, 0.0, 2e-3)  # predicts nothing: any step will do
    assert ua.simulate(acrobot, no_delay, np.zeros(2), np.zeros(2), duration=0.01, dt=1e-3)


def test_the_robustness_benchmark_quick_mode_writes_every_category(tmp_path):
    out = tmp_path / "robustness.json"
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "realaigym.py"), "--robustness", "--quick",
                           "--robot", "acrobot", "--methods", "energy (collocated)", "--json", str(out)],
                          check=False, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(out.read_text())
    scores = result["robustness"]["acrobot"]["energy (collocated)"]
    assert set(scores) == {*protocol.CATEGORY_ORDER, "overall"}
    assert "History SAC" in done.stdout and "overall" in done.stdout
    assert result["wall_time_s"] > 0 and result["journal"] is None and "wall time:" in done.stdout


def test_a_method_that_refuses_the_robot_is_reported_without_running():
    from underact.studies.executors import SerialExecutor

    table = protocol.robustness(("pendubot",), ["noncollocated"], quick=True, executor=SerialExecutor(),
                                progress=False)
    assert "passive joint at the base" in table["pendubot"]["noncollocated"]["refused"]


def test_recovery_swings_the_pendubot_up_again_where_the_lost_plan_leaves_it_spinning():
    """Link 2's inertia at 0.85 of nominal: the planned swing-up, tracked on
    the nominal model, ends spinning; the same tracker given up for the
    collocated swing-up balances by t = 10 s."""
    recovering = "optimized (TVLQR) + recovery + estimator"
    plain = protocol.ESTIMATED[recovering] | dict(recovery=None)
    level = 4  # of linspace(0.75, 1.25, 21)
    system = protocol._nominal("pendubot")
    parameters = protocol.DoublePendulumParameters.of(system).edited("I2", protocol.MODEL_PARAMETERS["I2"][1][level])
    plant = protocol.DoublePendulumPlant(system, parameters)
    finals = {}
    for label, arguments in (("plain", plain), ("recovering", protocol.ESTIMATED[recovering])):
        controller = protocol.estimated(system, ua.swing_up(system, torque_limit=6.0, **arguments))
        controller.reset()
        run = ua.simulate(plant, controller, np.zeros(2), np.zeros(2), duration=protocol.DURATION, dt=DT)
        finals[label] = (run.q[-1], run.v[-1], controller.inner)
    assert not protocol.final_state_success(*finals["plain"][:2])
    assert np.abs(finals["plain"][1][0]) > 10.0  # spinning
    q, v, recovery = finals["recovering"]
    assert protocol.final_state_success(q, v)
    assert recovery.lost_at is not None and recovery.lost_at < 3.0 and recovery.mode == "balance"


@pytest.mark.parametrize("arguments, message", [
    (dict(robots="acrobot"), "robots must be a list of names, got 'acrobot'"),
    (dict(robots=["cartpole"]), r"unknown robots \['cartpole'\]; the protocol knows \['acrobot', 'pendubot'\]"),
    (dict(methods=["nosuch"]), r"unknown methods \['nosuch'\]; the protocol knows \['collocated', "),
])
def test_robots_and_methods_it_does_not_know_are_refused_by_name(arguments, message):
    with pytest.raises(ua.InputError, match=message):
        protocol.robustness(**arguments)
