"""The balance, tracking and hand-over laws pinned to their formulas: LQR's
Riccati solution and gain against scipy on an independent finite-difference
linearization, ``tau = tau_eq - K (x - x_eq)`` away from the upright (where
tau_eq is not zero), TVLQR's feedforward at the held sample, and the carried
torque's decay with time constant 0.5 / w0."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import solve_continuous_are, solve_discrete_are
from scipy.optimize import brentq

import underact as ua
from underact.model.scales import natural_frequency

ELBOW = 0.6  # rad: the bent elbow of the equilibrium below
DT = 0.01  # s: the control step of the discrete LQR


def wrapped(dq):
    """Angle differences to [-pi, pi), written out (every joint here is an angle)."""
    return (np.asarray(dq) + np.pi) % (2 * np.pi) - np.pi


def flow(system, x, u):
    """xdot = (v, qdd) from the system's forward dynamics."""
    n = system.n
    return np.r_[x[n:], system.forward_dynamics(x[:n], x[n:], u)]


def rk4(system, x, u, h):
    """One RK4 step with the torque held, written out."""
    k1 = flow(system, x, u)
    k2 = flow(system, x + h / 2 * k1, u)
    k3 = flow(system, x + h / 2 * k2, u)
    k4 = flow(system, x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def central_jacobians(fun, x, u, eps=1e-6):
    """(d fun/dx, d fun/du) by central differences: independent of Pinocchio's derivatives."""
    A = np.column_stack([(fun(x + eps * e, u) - fun(x - eps * e, u)) / (2 * eps) for e in np.eye(len(x))])
    B = np.column_stack([(fun(x, u + eps * e) - fun(x, u - eps * e)) / (2 * eps) for e in np.eye(len(u))])
    return A, B


@pytest.fixture(scope="module")
def bent(acrobot):
    """An Acrobot equilibrium with the elbow bent: the shoulder angle where the
    passive gravity torque phi1 vanishes, found by brentq on the gravity vector."""
    def passive_gravity(shoulder):
        qp = acrobot.to_pinocchio([shoulder, ELBOW])
        return pin.computeGeneralizedGravity(acrobot.model, acrobot.data, qp)[acrobot.passive_index[0]]

    shoulder = brentq(passive_gravity, 0.5, 1.6, xtol=1e-15, rtol=4 * np.finfo(float).eps)
    goal = np.array([shoulder, ELBOW])
    gravity = pin.computeGeneralizedGravity(acrobot.model, acrobot.data, acrobot.to_pinocchio(goal))
    return goal, gravity[acrobot.active_index].copy()


def near(goal, rng, count=4, size=0.05):
    """States about (goal, 0), one of them a 2 pi copy of the shoulder."""
    states = [(goal + rng.uniform(-size, size, 2), rng.uniform(-size, size, 2)) for _ in range(count)]
    q, v = states[0]
    states.append((q + np.array([2 * np.pi, -2 * np.pi]), v))
    return states


def test_lqr_holds_a_bent_equilibrium_with_the_active_gravity_torque(acrobot, bent):
    """Away from the upright tau_eq is phi2 != 0, and it holds the robot still (qdd = 0)."""
    goal, gravity = bent
    lqr = ua.LQR(acrobot, goal=goal)
    assert abs(gravity[0]) > 1.0  # N m: the case a dropped tau_eq would show
    np.testing.assert_allclose(lqr.tau_eq, gravity, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(acrobot.forward_dynamics(goal, np.zeros(2), gravity), 0.0, atol=1e-9)
    np.testing.assert_allclose(lqr(0.0, goal, np.zeros(2)), gravity, rtol=1e-12, atol=1e-12)


def test_continuous_lqr_solves_the_riccati_equation_of_the_finite_difference_linearization(acrobot, bent):
    """S from scipy's CARE on (A, B) by central differences of forward_dynamics, and K = R^-1 B^T S."""
    goal, gravity = bent
    lqr = ua.LQR(acrobot, goal=goal)
    A, B = central_jacobians(lambda x, u: flow(acrobot, x, u), np.r_[goal, 0.0, 0.0], gravity)
    S = solve_continuous_are(A, B, lqr.Q, lqr.R)
    np.testing.assert_allclose(lqr.S, S, rtol=1e-5, atol=1e-7 * np.abs(S).max())
    np.testing.assert_allclose(lqr.K, np.linalg.solve(lqr.R, B.T @ S), rtol=1e-5, atol=1e-7 * np.abs(lqr.K).max())
    residual = A.T @ lqr.S + lqr.S @ A - lqr.S @ B @ np.linalg.solve(lqr.R, B.T @ lqr.S) + lqr.Q
    assert np.abs(residual).max() < 1e-5 * np.abs(lqr.Q).max()
    assert np.all(np.linalg.eigvals(A - B @ lqr.K).real < 0)


def test_continuous_lqr_law_is_tau_eq_minus_K_times_the_wrapped_error(acrobot, bent, rng):
    """tau = phi2(q_eq) - K (x - x_eq), K from scipy, at states near x_eq, one call, a stack and compiled."""
    goal, gravity = bent
    lqr = ua.LQR(acrobot, goal=goal)
    A, B = central_jacobians(lambda x, u: flow(acrobot, x, u), np.r_[goal, 0.0, 0.0], gravity)
    K = np.linalg.solve(lqr.R, B.T @ solve_continuous_are(A, B, lqr.Q, lqr.R))
    compiled = ua.CompiledController(lqr)
    states = near(goal, rng)
    expected = [gravity - K @ np.r_[wrapped(q - goal), v] for q, v in states]
    for (q, v), tau in zip(states, expected):
        atol = 1e-5 * np.abs(K).max() * np.abs(np.r_[wrapped(q - goal), v]).max() + 1e-12
        np.testing.assert_allclose(lqr(0.0, q, v), tau, rtol=0, atol=atol)
        np.testing.assert_allclose(compiled(0.0, q, v), lqr(0.0, q, v), rtol=0, atol=1e-12)
    Q, V = (np.array(column) for column in zip(*states))
    np.testing.assert_allclose(lqr.law(0.0, Q, V), np.array(expected), rtol=0, atol=1e-5 * np.abs(K).max())
    np.testing.assert_allclose(compiled(0.0, goal, np.zeros(2)), gravity, rtol=1e-12, atol=1e-12)


def test_discrete_lqr_solves_the_dare_of_the_rk4_step_and_uses_its_gain(acrobot, bent, rng):
    """With dt: S from scipy's DARE on a finite-difference RK4 step (Q dt, R dt),
    K = (R dt + B^T S B)^-1 B^T S A, and the same tau_eq - K dx law."""
    goal, gravity = bent
    lqr = ua.LQR(acrobot, goal=goal, dt=DT)
    A, B = central_jacobians(lambda x, u: rk4(acrobot, x, u, DT), np.r_[goal, 0.0, 0.0], gravity)
    S = solve_discrete_are(A, B, lqr.Q * DT, lqr.R * DT)
    K = np.linalg.solve(lqr.R * DT + B.T @ S @ B, B.T @ S @ A)
    np.testing.assert_allclose(lqr.S, S, rtol=1e-5, atol=1e-7 * np.abs(S).max())
    np.testing.assert_allclose(lqr.K, K, rtol=1e-5, atol=1e-7 * np.abs(K).max())
    assert np.all(np.abs(np.linalg.eigvals(A - B @ lqr.K)) < 1)
    np.testing.assert_allclose(lqr(0.0, goal, np.zeros(2)), gravity, rtol=1e-12, atol=1e-12)
    for q, v in near(goal, rng):
        dx = np.r_[wrapped(q - goal), v]
        np.testing.assert_allclose(lqr(0.0, q, v), gravity - K @ dx, rtol=0,
                                   atol=1e-5 * np.abs(K).max() * np.abs(dx).max() + 1e-12)


# -- TVLQR along a plan -------------------------------------------------------


@pytest.fixture(scope="module")
def tracker(realaigym_acrobot):
    """TVLQR (no limit, so nothing saturates) on a planned RealAIGym acrobot swing-up (about 3 s to plan)."""
    plan = ua.plan_swing_up(realaigym_acrobot, torque_limit=6.0)
    tvlqr = ua.TVLQR(realaigym_acrobot, plan)
    return tvlqr, ua.CompiledController(tvlqr)


def samples(plan):
    """Sample indices spread over the plan, ending at the last step before the goal."""
    last = len(plan.t) - 2
    return [0, 1, 2, 137, last // 2, last - 3, last]


def test_tvlqr_feeds_forward_the_torque_of_the_sample_it_holds(tracker):
    """On the plan, tau(t, x_k) = tau_k over [t_k, t_{k+1}), in Python and compiled alike."""
    tvlqr, compiled = tracker
    plan = tvlqr.plan
    assert np.abs(np.diff(plan.tau[:, 0])).max() > 1e-3  # neighbours differ: a wrong sample would show
    for k in samples(plan):
        for t in (plan.t[k], plan.t[k] + 0.5 * plan.step, plan.t[k] + 0.99 * plan.step):
            for controller in (tvlqr, compiled):
                np.testing.assert_allclose(controller(t, plan.q[k], plan.v[k]), plan.tau[k], rtol=0, atol=1e-12)
            assert tvlqr.mode == "swing-up"


def test_tvlqr_feedback_is_minus_the_samples_gain_times_the_wrapped_error(tracker, rng):
    """Off the plan, tau(t_k, x_k + delta) = tau_k - K_k delta, also for a 2 pi copy of the state."""
    tvlqr, compiled = tracker
    plan = tvlqr.plan
    for k in samples(plan):
        delta = np.r_[rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.2, 0.2, 2)]
        expected = plan.tau[k] - tvlqr.K[k] @ delta
        q, v = plan.q[k] + delta[:2], plan.v[k] + delta[2:]
        atol = 1e-12 * (1 + np.abs(tvlqr.K[k]).max())
        for controller in (tvlqr, compiled):
            np.testing.assert_allclose(controller(plan.t[k], q, v), expected, rtol=0, atol=atol)
            np.testing.assert_allclose(controller(plan.t[k], q + [-2 * np.pi, 2 * np.pi], v), expected, rtol=0,
                                       atol=1e-9 * (1 + np.abs(tvlqr.K[k]).max()))


def test_after_the_plan_tvlqr_runs_the_balance_law_at_its_goal(tracker, rng):
    """From the last sample on, tau = tau_eq - K_bal (x - x_goal) with tau_eq the goal's active gravity."""
    tvlqr, compiled = tracker
    plan, balance = tvlqr.plan, tvlqr.balance
    system = tvlqr.system
    gravity = pin.computeGeneralizedGravity(system.model, system.data, system.to_pinocchio(plan.q[-1]))
    np.testing.assert_allclose(balance.tau_eq, gravity[system.active_index], rtol=0, atol=1e-12)
    for t in (plan.t[-1], plan.t[-1] + 0.37):
        q, v = plan.q[-1] + rng.uniform(-0.05, 0.05, 2), rng.uniform(-0.1, 0.1, 2)
        expected = balance.tau_eq - balance.K @ np.r_[wrapped(q - plan.q[-1]), v]
        for controller in (tvlqr, compiled):
            np.testing.assert_allclose(controller(t, q, v), expected, rtol=0, atol=1e-10)
        assert tvlqr.mode == "balance"


# -- the energy method's hand-over ----------------------------------------------


@pytest.mark.parametrize("built", ["energy recipe", "Supervisor default"])
def test_the_energy_hand_over_carries_the_last_torque_with_time_constant_half_over_w0(acrobot, built):
    """After the switch at t_s the torque is the balance law plus
    (tau(t_s^-) - law(x_s)) exp(-(t - t_s) / (0.5 / w0)): continuous at t_s,
    and the fitted time constant of the carried part is 0.5 / w0, both for
    swing_up's energy method and for a Supervisor left at its default decay."""
    w0 = natural_frequency(acrobot)
    assert w0 == pytest.approx(np.sqrt(9.8 / 1.0))  # g / L of the paper's 1 m links
    supervisor = ua.swing_up(acrobot, method="energy", torque_limit=20.0)
    assert supervisor.handover == "carry"
    if built == "Supervisor default":
        supervisor = ua.Supervisor(supervisor.swing_up, supervisor.balance, supervisor.threshold,
                                   exit_threshold=supervisor.exit_threshold, handover="carry")
    balance, up = supervisor.balance, acrobot.upright_configuration()

    def law(q, v):
        return balance.tau_eq - balance.K @ np.r_[wrapped(q - up), v]

    t0, ts = 0.1, 0.102
    swinging = (acrobot.hanging_configuration() + [0.3, 0.2], np.array([1.0, -0.5]))
    arrived = (up + [0.01, -0.01], np.zeros(2))
    later = [(ts + dt, up + [0.01 - 0.005 * j, -0.01 + 0.004 * j], np.array([0.02, -0.01 * j]))
             for j, dt in enumerate((0.02, 0.05, 0.16, 0.4, 1.0))]
    for controller in (supervisor, ua.CompiledController(supervisor)):
        controller.reset()
        before = controller(t0, *swinging)
        assert controller.mode == "swing-up"
        carried = before - law(*arrived)
        assert np.abs(carried).max() > 0.3  # N m: a carry worth measuring
        np.testing.assert_allclose(controller(ts, *arrived), before, rtol=0, atol=1e-12)  # continuous
        assert controller.mode == "balance"
        for t, q, v in later:
            tau = controller(t, q, v)
            assert np.abs(tau).max() < 20.0  # unsaturated: the formula holds exactly
            expected = law(q, v) + carried * np.exp(-(t - ts) / (0.5 / w0))
            np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9)
            constant = -(t - ts) / np.log((tau - law(q, v))[0] / carried[0])
            assert constant == pytest.approx(0.5 / w0, rel=1e-6)
