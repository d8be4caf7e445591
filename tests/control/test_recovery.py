"""TVLQR's tracking cost-to-go, and Recovery: the tracker while the plan is
followed, the fallback for good once its cost-to-go says it is lost."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import underact as ua
from underact.exceptions import InputError


@pytest.fixture(scope="module")
def tracker(realaigym_acrobot):
    return ua.swing_up(realaigym_acrobot, method="optimized", torque_limit=6.0)


@pytest.fixture()
def recovery(realaigym_acrobot, tracker):
    fallback = ua.swing_up(realaigym_acrobot, method="energy", torque_limit=6.0)
    controller = ua.Recovery(tracker, fallback, threshold=10.0)
    controller.reset()
    return controller


def test_the_tracking_cost_to_go_is_the_quadratic_form_of_the_plan_error(tracker):
    plan, k = tracker.plan, len(tracker.plan.t) // 3
    t = plan.t[k] + 0.25 * plan.step  # sample k is held over its step
    dq, dv = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    error = np.r_[dq, dv]
    assert tracker.value(t, plan.q[k] + dq, plan.v[k] + dv) == pytest.approx(error @ tracker.S[k] @ error, rel=1e-12)
    assert tracker.value(t, plan.q[k], plan.v[k]) == 0.0
    # a whole turn of an angle is the same state
    turned = plan.q[k] + dq + np.array([2 * np.pi, -4 * np.pi])
    assert tracker.value(t, turned, plan.v[k] + dv) == pytest.approx(error @ tracker.S[k] @ error, rel=1e-9)


def test_after_the_plan_the_cost_to_go_is_the_balances(tracker):
    q, v = tracker.balance.goal + np.array([0.2, -0.1]), np.array([0.5, -1.0])
    after = tracker.plan.duration + 1.0
    assert tracker.value(after, q, v) == pytest.approx(tracker.balance.value(q, v), rel=1e-12)


def test_recovery_is_the_tracker_while_the_plan_is_followed(recovery, tracker):
    plan = tracker.plan
    for k in range(0, len(plan.t), 97):
        q, v = plan.q[k] + 1e-3, plan.v[k]
        expected = tracker(plan.t[k], q, v)
        np.testing.assert_array_equal(recovery(plan.t[k], q, v), expected)
        assert recovery.lost_at is None
    assert recovery.mode == tracker.mode


def test_recovery_hands_over_for_good_once_the_plan_is_lost(recovery, tracker):
    plan, k = tracker.plan, len(tracker.plan.t) // 2
    t, q, v = plan.t[k], plan.q[k] + np.array([0.0, 1.5]), plan.v[k] + 3.0
    assert tracker.value(t, q, v) > recovery.threshold
    fallback = recovery.fallback
    tau = recovery(t, q, v)
    assert recovery.lost_at == t
    fallback_alone = ua.swing_up(tracker.system, method="energy", torque_limit=6.0)
    np.testing.assert_allclose(tau, fallback_alone(t, q, v), rtol=0, atol=1e-12)
    # back on the plan, it stays with the fallback
    later = plan.t[k + 1]
    np.testing.assert_allclose(recovery(later, plan.q[k + 1], plan.v[k + 1]),
                               fallback_alone(later, plan.q[k + 1], plan.v[k + 1]), rtol=0, atol=1e-12)
    assert recovery.lost_at == t and recovery.mode == fallback.mode
    recovery.reset()
    assert recovery.lost_at is None


def test_saturation_counts_and_limits_are_the_parts(realaigym_acrobot, tracker):
    recovery = ua.Recovery(tracker, ua.LQR(realaigym_acrobot, torque_limit=6.0), threshold=10.0)
    recovery.reset()
    assert recovery.torque_limit is tracker.torque_limit
    recovery(0.0, np.zeros(2), np.zeros(2))
    recovery(1.0, np.array([0.0, 3.0]), np.array([20.0, -20.0]))  # lost: the LQR far from its goal saturates
    assert recovery.saturation_count == tracker.saturation_count + recovery.fallback.saturation_count >= 1
    np.testing.assert_array_equal(recovery.peak_demand,
                                  np.maximum(tracker.peak_demand, recovery.fallback.peak_demand))
    assert recovery.peak_demand[0] > 6.0


def test_recovery_refuses_what_it_cannot_use(realaigym_acrobot, tracker):
    fallback = ua.swing_up(realaigym_acrobot, method="energy", torque_limit=6.0)
    with pytest.raises(InputError, match="tracker must be a TVLQR"):
        ua.Recovery(fallback, fallback, 1.0)
    with pytest.raises(InputError, match="fallback must be an underact Controller"):
        ua.Recovery(tracker, lambda t, q, v: np.zeros(1), 1.0)
    other = ua.swing_up(ua.load(ua.models.path("realaigym_acrobot")), method="energy", torque_limit=6.0)
    with pytest.raises(InputError, match="share one System"):
        ua.Recovery(tracker, other, 1.0)
    with pytest.raises(InputError, match="threshold"):
        ua.Recovery(tracker, fallback, 0.0)
    assert "Recovery(tracker=TVLQR(" in repr(ua.Recovery(tracker, fallback, 2.0))


def test_the_recipe_gives_a_lost_plan_up_for_the_named_swing_up(realaigym_acrobot, tracker):
    from underact.control.swing_up import REACH, RECOVERY_RATIO, _default_threshold

    controller = ua.swing_up(realaigym_acrobot, method="optimized", torque_limit=6.0, plan=tracker.plan,
                             recovery="energy")
    assert isinstance(controller, ua.Recovery) and isinstance(controller.tracker, ua.TVLQR)
    assert isinstance(controller.fallback, ua.Supervisor) and isinstance(controller.fallback.swing_up, ua.EnergyPFL)
    expected = RECOVERY_RATIO * _default_threshold(controller.tracker.balance, REACH)
    assert controller.threshold == pytest.approx(expected, rel=1e-12)
    given = ua.swing_up(realaigym_acrobot, method="optimized", torque_limit=6.0, plan=tracker.plan, recovery="energy",
                        exit_threshold=7.0)
    assert given.threshold == 7.0


def test_the_torque_weight_is_r_in_units_of_the_torque_scale(realaigym_acrobot, tracker):
    from underact.model.scales import torque_scale

    dearer = ua.swing_up(realaigym_acrobot, method="optimized", torque_limit=6.0, plan=tracker.plan, torque_weight=60.0)
    np.testing.assert_allclose(dearer.balance.R, 60.0 / torque_scale(realaigym_acrobot) ** 2 * np.eye(1), rtol=1e-12)
    np.testing.assert_allclose(dearer.balance.R, 6.0 * tracker.balance.R, rtol=1e-12)  # the default is 10
    balance = ua.swing_up(realaigym_acrobot, method="energy", torque_limit=6.0, torque_weight=60.0).balance
    np.testing.assert_allclose(balance.R, dearer.balance.R, rtol=1e-12)
    with pytest.raises(InputError, match="R or torque_weight"):
        ua.swing_up(realaigym_acrobot, method="energy", torque_limit=6.0, torque_weight=60.0, R=np.eye(1))
    with pytest.raises(InputError, match="torque_weight"):
        ua.swing_up(realaigym_acrobot, method="energy", torque_limit=6.0, torque_weight=-1.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="energy", recovery="collocated"), "recovery= is for method='optimized'"),
    (dict(method="optimized", tracking="pfl", recovery="collocated"), "with tracking='pfl'"),
    (dict(method="optimized", recovery="optimized"), "recovery must be one of"),
])
def test_the_recipe_refuses_a_recovery_it_cannot_build(realaigym_acrobot, tracker, kwargs, match):
    with pytest.raises(InputError, match=match):
        ua.swing_up(realaigym_acrobot, torque_limit=6.0, plan=tracker.plan, **kwargs)


def test_a_fallback_that_refuses_the_robot_refuses_it_before_planning(monkeypatch):
    def no_planning(*args, **kwargs):
        raise AssertionError("planned before the fallback was checked")

    recipe = importlib.import_module("underact.control.swing_up")  # the module, not the function it exports
    monkeypatch.setattr(recipe, "plan_swing_up", no_planning)
    pendubot = ua.load(ua.models.path("realaigym_pendubot"))
    with pytest.raises(InputError, match="passive joint at the base"):
        ua.swing_up(pendubot, method="optimized", torque_limit=6.0, recovery="noncollocated")
    with pytest.raises(InputError, match="recovery must be one of"):
        ua.swing_up(pendubot, method="optimized", torque_limit=6.0, recovery="optimized")
