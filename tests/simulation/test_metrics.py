"""evaluate_swing_up on hand-made trajectories, each field against the value
worked out by hand from its definition; and a trajectory's modes, torques
and saturation surviving a save and load."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from support import CART_POLE

PI = np.pi

#: A 5 s run of the Acrobot (goal (pi/2, 0)) sampled every 0.5 s: swinging up
#: until 1.5 s, balancing from then on. The last BALANCE_HOLD = 3 s are the
#: samples at t >= 5 - 3 = 2.0 s; the one at 1.5 s, 0.3 rad off, lies outside.
RUN_T = 0.5 * np.arange(11)
RUN_MODE = ["swing-up"] * 3 + ["balance"] * 8
RUN_Q = np.array([
    [-PI / 2, 0.0],                  # 0.0 s: hanging, pi from the goal
    [0.0, 1.0],
    [1.0, 0.5],
    [PI / 2 + 0.3, -0.2],            # 1.5 s: switched, outside the window
    [PI / 2 - 0.01, -0.04],          # 2.0 s: on the window's edge, the largest error in it: 0.04
    [PI / 2 + 2 * PI + 0.02, 0.01],  # a turn more: 0.02 off once wrapped
    [PI / 2 - 0.015, -2 * PI + 0.03],
    [PI / 2 + 0.005, 0.0],
    [PI / 2 - 4 * PI, 0.035],        # two turns less: at the goal
    [PI / 2 + 0.001, -0.002],
    [PI / 2, 0.0],
])
#: Signed torques: the largest magnitude, 7.5, is negative; the largest value is 6.
RUN_TAU = [0.0, 3.0, -7.5, 6.0, -2.0, 1.5, 0.5, -0.25, 0.1, 0.0, 0.0]
#: Clipped at 3 samples of 11.
RUN_SATURATED = [False, False, True, True, False, True, False, False, False, False, False]


def acrobot_run(t=RUN_T, q=RUN_Q, mode=RUN_MODE, tau=RUN_TAU, saturated=RUN_SATURATED) -> ua.Trajectory:
    q = np.asarray(q, dtype=float)
    return ua.Trajectory(t, q, np.zeros_like(q), tau, mode, ("shoulder", "elbow"), ("elbow",), saturated)


def at_goal(n_samples: int) -> np.ndarray:
    return np.tile([PI / 2, 0.0], (n_samples, 1))


def test_every_field_of_a_run_that_switches_and_holds(acrobot):
    """Switch at the first "balance" sample (1.5 s); the largest wrapped error
    over t >= 2.0 s (0.04, at the window's first sample), not the 0.3 just
    before it nor the whole turns; max |tau| = 7.5 though max tau = 6."""
    result = ua.evaluate_swing_up(acrobot, acrobot_run())
    assert isinstance(result, ua.SwingUpResult)
    assert result.swing_up_time == 1.5
    np.testing.assert_allclose(result.final_error, 0.04, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(result.peak_torque, [7.5])
    assert result.saturated_fraction == pytest.approx(3 / 11, rel=1e-15)
    assert result.success is True
    assert result.outside_limits == ()


def test_success_needs_the_final_error_under_the_tolerance(acrobot):
    """The same run, 0.04 rad off in its last 3 s: balanced at 0.05 rad, not at 0.039."""
    run = acrobot_run()
    assert ua.evaluate_swing_up(acrobot, run, tolerance=0.05).success
    strict = ua.evaluate_swing_up(acrobot, run, tolerance=0.039)
    assert not strict.success
    np.testing.assert_allclose(strict.final_error, 0.04, rtol=0, atol=1e-9)


def test_a_longer_hold_reaches_back_to_earlier_errors(acrobot):
    """hold = 3.5 s takes in the sample at 1.5 s (0.3 rad off); hold = 0 only
    the last sample (at the goal)."""
    longer = ua.evaluate_swing_up(acrobot, acrobot_run(), hold=3.5)
    np.testing.assert_allclose(longer.final_error, 0.3, rtol=0, atol=1e-9)
    assert not longer.success
    last = ua.evaluate_swing_up(acrobot, acrobot_run(), hold=0.0)
    np.testing.assert_allclose(last.final_error, 0.0, rtol=0, atol=1e-9)
    assert last.success


def test_the_goal_given_replaces_the_upright(acrobot):
    """Against the goal (pi/2, 0.5) the elbow is about 0.5 rad off all through
    the hold, most (0.54) at 2.0 s."""
    result = ua.evaluate_swing_up(acrobot, acrobot_run(), goal=[PI / 2, 0.5])
    np.testing.assert_allclose(result.final_error, 0.54, rtol=0, atol=1e-9)  # the 2.0 s sample: |-0.04 - 0.5|
    assert not result.success


def test_a_run_that_never_switches_has_no_swing_up_time_but_may_still_be_balanced(acrobot):
    """The switch time is None without a "balance" sample; success is the
    state's alone (at the goal over the last 3 s), whatever the mode says."""
    t = 0.5 * np.arange(9)
    result = ua.evaluate_swing_up(acrobot, acrobot_run(t, at_goal(9), ["swing-up"] * 9, np.zeros(9), None))
    assert result.swing_up_time is None
    assert result.success
    assert result.saturated_fraction == 0.0  # no mask given: never clipped
    np.testing.assert_array_equal(result.peak_torque, [0.0])


def test_a_run_that_switches_but_falls_is_not_balanced(acrobot):
    """Balancing from 1.0 s, 0.2 rad off at 3.5 s: switched, yet failed, and
    the fall is the final error."""
    t = 0.5 * np.arange(9)
    q = at_goal(9)
    q[7, 0] -= 0.2
    result = ua.evaluate_swing_up(acrobot, acrobot_run(t, q, ["swing-up"] * 2 + ["balance"] * 7, np.zeros(9), None))
    assert result.swing_up_time == 1.0
    np.testing.assert_allclose(result.final_error, 0.2, rtol=0, atol=1e-9)
    assert not result.success


def test_the_swing_up_time_is_the_first_balance_sample(acrobot):
    """A brief switch at 1.0 s, back to swinging at 1.5 s, balancing again from 2.5 s: 1.0 s."""
    t = 0.5 * np.arange(9)
    mode = ["swing-up", "swing-up", "balance", "swing-up", "swing-up", "balance", "balance", "balance", "balance"]
    assert ua.evaluate_swing_up(acrobot, acrobot_run(t, at_goal(9), mode, np.zeros(9), None)).swing_up_time == 1.0


def test_whole_turns_count_as_at_the_goal(acrobot):
    """q = goal + 2 pi k for k = -3..3 in every joint: no error at all."""
    turns = 2 * PI * np.arange(-3, 4)
    q = at_goal(7) + np.column_stack([turns, turns[::-1]])
    result = ua.evaluate_swing_up(acrobot, acrobot_run(0.5 * np.arange(7), q, ["balance"] * 7, np.zeros(7), None))
    np.testing.assert_allclose(result.final_error, 0.0, rtol=0, atol=1e-9)
    assert result.success


def test_half_a_turn_off_is_pi_whichever_way(acrobot):
    """pi + 0.1 off wraps to 0.1 - pi (|.| = pi - 0.1); pi - 0.1 stays."""
    q = at_goal(7)
    q[-2, 1], q[-1, 1] = PI + 0.1, -(PI - 0.1)
    result = ua.evaluate_swing_up(acrobot, acrobot_run(0.5 * np.arange(7), q, ["balance"] * 7, np.zeros(7), None))
    np.testing.assert_allclose(result.final_error, PI - 0.1, rtol=0, atol=1e-9)


def test_a_run_shorter_than_the_hold_fails_even_at_the_goal(acrobot):
    """2 s of a 3 s hold: every sample is in the window (error 0.02 at the
    first), and the run does not count."""
    q = at_goal(5)
    q[0, 1] = 0.02
    result = ua.evaluate_swing_up(acrobot, acrobot_run(0.5 * np.arange(5), q, ["balance"] * 5, np.zeros(5), None))
    np.testing.assert_allclose(result.final_error, 0.02, rtol=0, atol=1e-9)
    assert not result.success


def test_the_duration_is_measured_from_the_first_sample(acrobot):
    """Samples from 10 s to 12 s last 2 s (fail a 3 s hold); 10 s to 13 s last 3 s (pass)."""
    short = acrobot_run(10.0 + 0.5 * np.arange(5), at_goal(5), ["balance"] * 5, np.zeros(5), None)
    assert not ua.evaluate_swing_up(acrobot, short).success
    enough = acrobot_run(10.0 + 0.5 * np.arange(7), at_goal(7), ["balance"] * 7, np.zeros(7), None)
    assert ua.evaluate_swing_up(acrobot, enough).success


def test_the_peak_torque_is_per_active_joint(gymnast):
    """The gymnast's shoulder and hip: max |tau| column by column, (4, 5),
    though the largest values are 2 and 3."""
    t = np.arange(3.0)
    q = np.zeros((3, 3))
    tau = [[1.0, -2.0], [-4.0, 3.0], [2.0, -5.0]]
    run = ua.Trajectory(t, q, q, tau, ["swing-up"] * 3, gymnast.joint_names, gymnast.active_joints, [True, True, False])
    result = ua.evaluate_swing_up(gymnast, run, goal=np.zeros(3))
    assert result.peak_torque.shape == (2,)
    np.testing.assert_array_equal(result.peak_torque, [4.0, 5.0])
    assert result.saturated_fraction == pytest.approx(2 / 3, rel=1e-15)


@pytest.fixture(scope="module")
def cart_pole(tmp_path_factory) -> ua.System:
    """support.CART_POLE: an active rail within +-2 m carrying a passive pole."""
    path = tmp_path_factory.mktemp("cart_pole") / "cart_pole.urdf"
    path.write_text(CART_POLE)
    return ua.load(path, active=["slider"])


def test_a_prismatic_error_is_a_distance_not_wrapped(cart_pole):
    """The cart 3.8 m from its goal is 3.8 m off (wrapped as an angle it would
    be 2 pi - 3.8 = 2.48); the pole a turn and 0.01 rad off is 0.01 off
    (against a goal the cart reaches)."""
    goal = [-1.9, PI / 2]
    q = np.tile(goal, (7, 1))
    q[-1] = [1.9, PI / 2 + 2 * PI + 0.01]
    run = ua.Trajectory(0.5 * np.arange(7), q, np.zeros_like(q), np.zeros(7), ["balance"] * 7,
                        cart_pole.joint_names, cart_pole.active_joints)
    result = ua.evaluate_swing_up(cart_pole, run, goal=goal)
    np.testing.assert_allclose(result.final_error, 3.8, rtol=0, atol=1e-9)
    last = ua.evaluate_swing_up(cart_pole, run, goal=[1.9, PI / 2], hold=0.0)  # the last sample only
    np.testing.assert_allclose(last.final_error, 0.01, rtol=0, atol=1e-9)


def test_leaving_the_position_limits_at_any_sample_fails(cart_pole):
    """The cart at 2.5 m (limit 2) at the first sample, long before the hold,
    fails a run that ends at the goal; on the limits (+-2 m) it is within them."""
    goal = [0.0, PI / 2]
    q = np.tile(goal, (9, 1))
    q[0, 0] = 2.5
    run = ua.Trajectory(0.5 * np.arange(9), q, np.zeros_like(q), np.zeros(9), ["balance"] * 9,
                        cart_pole.joint_names, cart_pole.active_joints)
    result = ua.evaluate_swing_up(cart_pole, run, goal=goal)
    assert result.outside_limits == ("slider",)
    assert not result.success
    np.testing.assert_allclose(result.final_error, 0.0, rtol=0, atol=1e-9)
    q[0, 0], q[1, 0] = 2.0, -2.0
    on_the_limits = ua.evaluate_swing_up(cart_pole, ua.Trajectory(run.t, q, run.v, run.tau, run.mode), goal=goal)
    assert on_the_limits.outside_limits == () and on_the_limits.success


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_a_saved_trajectory_keeps_its_modes_torques_and_saturation(tmp_path, suffix):
    """A mixed saturation mask, both modes and signed torques come back
    exactly, so a loaded run scores as the one that was saved."""
    run = acrobot_run(tau=np.divide(RUN_TAU, 3))  # digits that a rounded write would lose
    run.v[:] = np.linspace(-1 / 3, 2 / 7, 22).reshape(11, 2)
    back = ua.Trajectory.load(run.save(tmp_path / f"run{suffix}"))
    assert back.saturated.dtype == bool
    np.testing.assert_array_equal(back.saturated, RUN_SATURATED)
    assert back.mode.tolist() == RUN_MODE
    np.testing.assert_array_equal(back.tau[:, 0], np.divide(RUN_TAU, 3))
    for name in ("t", "q", "v"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    assert (back.joint_names, back.active_joints) == (("shoulder", "elbow"), ("elbow",))
