"""TVLQR along a plan, ending in the balancing LQR's cost-to-go, and the
optimized swing-up from exact rest on the RealAIGym robots and others."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import solve_discrete_are

import underact as ua
from support import URDF
from underact.model.resources import example_robot_data_urdf


@pytest.fixture(scope="module")
def tvlqr(realaigym_acrobot):
    return ua.swing_up(realaigym_acrobot, method="optimized", torque_limit=6.0)


def test_the_last_cost_to_go_is_the_balancing_lqrs(realaigym_acrobot, tvlqr):
    balance = tvlqr.balance
    np.testing.assert_array_equal(tvlqr.S[-1], balance.S)
    A, B = realaigym_acrobot.linearize_step(balance.goal, np.zeros(2), balance.tau_eq, tvlqr.plan.step)
    dt = tvlqr.plan.step
    np.testing.assert_allclose(balance.S, solve_discrete_are(A, B, balance.Q * dt, balance.R * dt), rtol=1e-8)
    assert np.all(np.abs(balance.closed_loop_eigenvalues()) < 1)  # discrete: inside the unit circle


def finite_difference_step(system, q, v, tau, h, eps=1e-6):
    """(A, B) of one RK4 step by central differences of System.forward_dynamics."""
    def step(x, u):
        n = system.n

        def f(z):
            return np.r_[z[n:], system.forward_dynamics(z[:n], z[n:], u)]

        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    x = np.r_[q, v]
    A = np.column_stack([(step(x + eps * e, tau) - step(x - eps * e, tau)) / (2 * eps) for e in np.eye(len(x))])
    B = np.column_stack([(step(x, tau + eps * e) - step(x, tau - eps * e)) / (2 * eps) for e in np.eye(len(tau))])
    return A, B


def test_gains_agree_with_a_finite_difference_linearization_along_the_plan(realaigym_acrobot, tvlqr):
    plan, dt = tvlqr.plan, tvlqr.plan.step
    Qd, Rd = tvlqr.balance.Q * dt, tvlqr.balance.R * dt
    for k in (0, len(plan.t) // 2, len(plan.t) - 2):
        A, B = finite_difference_step(realaigym_acrobot, plan.q[k], plan.v[k], plan.tau[k], dt)
        exact = realaigym_acrobot.linearize_step(plan.q[k], plan.v[k], plan.tau[k], dt)
        np.testing.assert_allclose(exact[0], A, rtol=0, atol=1e-8)
        np.testing.assert_allclose(exact[1], B, rtol=0, atol=1e-8)
        S_next = tvlqr.S[k + 1]
        K = np.linalg.solve(Rd + B.T @ S_next @ B, B.T @ S_next @ A)  # the Riccati step is ill-conditioned:
        np.testing.assert_allclose(tvlqr.K[k], K, rtol=1e-3)  # it amplifies the differences' 1e-10 to 1e-5
        np.testing.assert_allclose(tvlqr.S[k], Qd + A.T @ S_next @ (A - B @ K), rtol=1e-3,
                                   atol=1e-6 * np.abs(tvlqr.S[k]).max())


def balanced(system, controller, duration, dt=0.002, q0=None):
    q0 = system.hanging_configuration() if q0 is None else q0
    run = ua.simulate(system, controller, q0, np.zeros(system.n), duration=duration, dt=dt)
    return run, ua.evaluate_swing_up(system, run, hold=1.0)


@pytest.mark.parametrize("robot", ["acrobot", "pendubot"])
def test_the_optimized_swing_up_balances_the_realaigym_robots_and_beats_the_leaders(robot):
    system = ua.load(ua.models.path(f"realaigym_{robot}"))
    controller = ua.swing_up(system, method="optimized", torque_limit=6.0)
    run, result = balanced(system, controller, 10.0, q0=np.zeros(2))
    assert result.success, str(result)
    assert np.max(np.abs(run.tau)) <= 6.0
    leader = {"acrobot": 0.655, "pendubot": 0.682}[robot]
    assert ua.realaigym_score(system, run).score > leader


@pytest.mark.slow
@pytest.mark.parametrize("name, limit, kwargs", [
    ("double_pendulum", 2.0, dict(passive=["joint1"])),
    ("acrobot", 20.0, dict(gravity=9.8)),
    ("gymnast", [300.0, 300.0], {}),
])
def test_the_optimized_swing_up_balances_other_robots_within_their_limits(name, limit, kwargs):
    path = example_robot_data_urdf(name) if name == "double_pendulum" else URDF / f"{name}.urdf"
    system = ua.load(path, **kwargs)
    controller = ua.swing_up(system, method="optimized", torque_limit=limit)
    run, result = balanced(system, controller, controller.plan.duration + 3.0)
    assert result.success, str(result)
    assert np.all(np.max(np.abs(run.tau), axis=0) <= np.asarray(limit) + 1e-9)


@pytest.mark.parametrize("scale", [(1.05, 1.05), (0.95, 0.95), (1.05, 0.95), (0.95, 1.05)])
def test_the_tracked_plan_reaches_balance_with_masses_five_percent_off(realaigym_acrobot, tvlqr, scale):
    """The feedback is doing work: the plant's links are heavier or lighter
    than the controller's model, and the run still ends balanced."""
    model = realaigym_acrobot.model.copy()
    for joint, factor in zip((1, 2), scale):
        body = model.inertias[joint]
        model.inertias[joint] = pin.Inertia(body.mass * factor, body.lever, body.inertia * factor)
    plant = ua.System(model, passive=["shoulder"], gravity=9.81)
    run, result = balanced(plant, tvlqr, 10.0, q0=np.zeros(2))
    assert result.success, str(result)
    assert run.mode[-1] == "balance"


def test_pfl_tracking_of_the_plan_hands_over_at_its_end(realaigym_acrobot, tvlqr):
    follower = ua.swing_up(realaigym_acrobot, method="optimized", tracking="pfl", plan=tvlqr.plan)
    assert isinstance(follower.swing_up, ua.CollocatedPFL) and follower.swing_up.outer_loop == "tracking"
    run, result = balanced(realaigym_acrobot, follower, 6.0, q0=np.zeros(2))
    assert result.success and follower.switch_times == [pytest.approx(tvlqr.plan.duration)]


def test_noncollocated_tracking_follows_the_plans_passive_joint_and_hands_over(realaigym_acrobot, tvlqr):
    plan = tvlqr.plan
    follower = ua.swing_up(realaigym_acrobot, method="optimized", tracking="noncollocated", plan=plan)
    assert isinstance(follower.swing_up, ua.NonCollocatedPFL) and follower.swing_up.outer_loop == "tracking"
    run, result = balanced(realaigym_acrobot, follower, 6.0, q0=np.zeros(2))
    assert result.success and follower.switch_times == [pytest.approx(plan.duration)]
    # eq. (33): the law makes q1dd = v1, so on the exact model the passive joint is the plan's
    during = run.t <= plan.duration
    np.testing.assert_allclose(run.q[during, 0], np.interp(run.t[during], plan.t, plan.q[:, 0]), atol=1e-6)


def test_a_plan_of_another_robot_is_refused(tvlqr):
    pendubot = ua.load(ua.models.path("realaigym_pendubot"))
    with pytest.raises(ua.InputError, match="the plan is for joints"):
        ua.TVLQR(pendubot, tvlqr.plan)
