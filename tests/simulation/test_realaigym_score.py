"""The RealAIGym v2 score against values computed by hand on a short
synthetic trajectory: each of the five terms and the backward scan."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from underact.simulation.metrics import REALAIGYM_NORMALIZERS


@pytest.fixture(scope="module")
def acrobot():
    return ua.load(ua.models.path("realaigym_acrobot"))


def run(q, v, tau, dt=0.5):
    t = np.arange(len(q)) * dt
    return ua.Trajectory(t, q, v, tau, ["swing-up"] * len(q), ("shoulder", "elbow"), ("elbow",))


def test_each_term_by_hand(acrobot):
    # 6 samples; the last one is dropped, as the leaderboard's log drops it
    up, down = [np.pi, 0.0], [0.0, 0.0]
    q = np.array([down, [1.0, 0.5], up, [np.pi, 0.1], up, up])
    v = np.array([[0.0, 0.0], [1.0, 2.0], [0.0, 1.0], [0.5, 0.0], [0.0, 0.0], [9.0, 9.0]])
    tau = np.array([[1.0], [2.0], [-1.0], [0.5], [0.0], [7.0]])
    score = ua.realaigym_score(acrobot, run(q, v, tau))
    # heights: -0.2 cos q1 - 0.3 cos(q1 + q2) against 0.9 * 0.5 = 0.45: up at samples 2, 3, 4
    assert score.swing_up_time == pytest.approx(1.0)  # sample 2 (scan from sample 3 down, sample 1 is not up)
    assert score.success
    # energy: sum |dq2 u| over the 4 steps of the 5 logged samples (the passive joint has no torque)
    assert score.energy == pytest.approx(abs(0.5 * 1.0) + abs(-0.5 * 2.0) + abs(0.1 * -1.0) + abs(-0.1 * 0.5))
    assert score.torque_cost == pytest.approx(0.5 * (1.0 + 4.0 + 1.0 + 0.25))
    assert score.smoothness == pytest.approx(np.std(np.diff([1.0, 2.0, -1.0, 0.5, 0.0])))
    assert score.velocity_cost == pytest.approx(0.5 * (0.0 + 5.0 + 1.0 + 0.25))
    terms = [score.swing_up_time, score.energy, score.torque_cost, score.smoothness, score.velocity_cost]
    expected = 1 - sum(np.tanh(np.pi * c / n) for c, n in zip(terms, REALAIGYM_NORMALIZERS.values())) / 5
    assert score.score == pytest.approx(expected)


@pytest.mark.parametrize("samples, dt, protocol", [(5001, 0.002, True), (2001, 0.002, False), (10001, 0.001, False)])
def test_a_run_other_than_the_leaderboards_is_marked(acrobot, samples, dt, protocol):
    """The terms are sums over the samples: 4 s, or 10 s at 1 ms, score
    differently from the leaderboard's 10 s at 2 ms for the same motion."""
    hanging = np.zeros((samples, 2))
    score = ua.realaigym_score(acrobot, run(hanging, hanging, np.zeros((samples, 1)), dt=dt))
    assert score.protocol is protocol
    assert ("not the leaderboard's 10 s at 2 ms: compare only with runs like it" in str(score)) is not protocol


def test_the_scan_needs_the_second_to_last_logged_sample_up(acrobot):
    up, down = [np.pi, 0.0], [0.0, 0.0]
    q = np.array([up, up, up, down, up, up])  # logged: up, up, up, down, up
    score = ua.realaigym_score(acrobot, run(q, np.zeros((6, 2)), np.zeros((6, 1))))
    assert not score.success and score.score == 0.0 and score.swing_up_time == pytest.approx(2.0)
    q = np.array([down, up, up, up, down, down])  # the last logged sample is never examined, as theirs
    quirk = ua.realaigym_score(acrobot, run(q, np.zeros((6, 2)), np.zeros((6, 1))))
    assert quirk.success and quirk.swing_up_time == pytest.approx(0.5)  # the scan stops at the second sample


def test_the_scorer_reproduces_the_old_pendubot_recipe_from_the_issue():
    """A regression pin, not a reference: the issue reported 0.110 (up at
    4.37 s) for the collocated recipe on the pendubot with the gains it had
    then (the Acrobot-like set, reach 1.5 rad). The score's terms are
    checked against their definitions in test_each_term_by_hand."""
    system = ua.load(ua.models.path("realaigym_pendubot"))
    w0 = ua.model.scales.natural_frequency(system)
    lqr = ua.LQR(system, R=10.0 * np.eye(1) / ua.model.scales.torque_scale(system) ** 2, torque_limit=6.0)
    threshold = 1.5**2 / np.max(np.diag(np.linalg.inv(lqr.S))[:2])
    controller = ua.swing_up(system, method="collocated", torque_limit=6.0, handover="switch", alpha=1.25,
                             energy_gain=12.0, kp=(2.5 * w0) ** 2, kd=2 * 0.8 * 2.5 * w0, threshold=threshold)
    trajectory = ua.simulate(system, controller, np.zeros(2), np.zeros(2), duration=10.0, dt=0.002)
    score = ua.realaigym_score(system, trajectory)
    assert score.score == pytest.approx(0.110, abs=0.001) and score.swing_up_time == pytest.approx(4.37, abs=0.01)
