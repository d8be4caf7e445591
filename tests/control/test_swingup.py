"""Swing-up and balance with the default gains of :func:`underact.swing_up`.

From hanging rest (exactly, and 0.05 rad off in every joint) each recipe
must reach the upright and stay balanced: every joint within 0.05 rad of it
for the last 3 s of the run. The defaults are expressed in the robot's own
scales, so the small Acrobot below uses them untouched.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import underact as ua
from support import URDF, limited_elbow_acrobot_urdf, small_acrobot_urdf
from underact.control import ConstantReference

SMALL_TORQUE_LIMIT = 6.0  # N m

#: Simulated seconds per run: the collocated swing-ups hand over to balance
#: within ~11 s, the non-collocated one within ~2 s (then 3 s must be held).
DURATION = {"collocated": 18.0, "noncollocated": 10.0}


@pytest.fixture(scope="module")
def small_acrobot(tmp_path_factory) -> ua.System:
    path = small_acrobot_urdf(tmp_path_factory.mktemp("small") / "small_acrobot.urdf")
    return ua.load(path, gravity=9.8)


CASES = {
    "acrobot-collocated": ("acrobot", "collocated", None),
    "acrobot-noncollocated": ("acrobot", "noncollocated", None),
    "pendubot-collocated": ("pendubot", "collocated", None),
    "small-acrobot-collocated-6Nm": ("small_acrobot", "collocated", SMALL_TORQUE_LIMIT),
}


@pytest.mark.slow
@pytest.mark.parametrize("offset", [0.0, 0.05], ids=["rest", "offset"])
@pytest.mark.parametrize("case", list(CASES))
def test_default_swing_up_reaches_and_holds_the_upright(case, offset, request, record_property):
    name, method, limit = CASES[case]
    system = request.getfixturevalue(name)
    controller = ua.swing_up(system, method=method, torque_limit=limit)
    q0 = system.hanging_configuration() + offset
    trajectory = ua.simulate(system, controller, q0, np.zeros(system.n), duration=DURATION[method], dt=1e-3)
    result = ua.evaluate_swing_up(system, trajectory)
    record_property("swing_up_time_s", result.swing_up_time)
    record_property("peak_torque_Nm", result.peak_torque.tolist())
    print(f"{case} ({offset:+} rad): {result}")
    assert result.success, str(result)
    assert trajectory.mode[-1] == "balance"
    if limit is not None:
        assert np.all(np.abs(trajectory.tau) <= limit + 1e-12)


def test_small_acrobot_scales(small_acrobot):
    """The helper builds what it says: COM radius 0.225 m, torque scale 2.2 N m."""
    from underact.model.scales import characteristic_length, torque_scale

    assert characteristic_length(small_acrobot) == pytest.approx(0.225)
    assert torque_scale(small_acrobot) == pytest.approx(1.0 * 9.8 * 0.225)
    M = small_acrobot.mass_matrix(np.zeros(2))
    assert M[1, 1] == pytest.approx(0.5 * 0.3**2 / 3)  # rod about its end


def test_a_heavy_fixed_base_changes_no_scale_and_no_gain(acrobot, tmp_path):
    """A 20 kg base link, welded to the world, never moves: the torque scale
    and the LQR it sets are the robot's own."""
    from underact.model.scales import torque_scale

    text = (URDF / "acrobot.urdf").read_text()
    heavy = text.replace('<link name="base"/>', '<link name="base"><inertial><mass value="20"/>'
                         '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    assert heavy != text
    (tmp_path / "heavy.urdf").write_text(heavy)
    based = ua.load(tmp_path / "heavy.urdf", gravity=acrobot.gravity)
    assert based.model.inertias[0].mass == pytest.approx(20.0)
    assert torque_scale(based) == pytest.approx(torque_scale(acrobot))
    np.testing.assert_allclose(ua.LQR(based).K, ua.LQR(acrobot).K, rtol=1e-9)


def test_collocated_law_nudges_itself_from_exact_rest(acrobot):
    """At exact hanging rest the locked velocity is zero: without the nudge
    the law would command nothing, forever; with it, it strokes at once."""
    rest, still = acrobot.hanging_configuration(), np.zeros(2)
    assert np.abs(ua.swing_up(acrobot)(0.0, rest, still)[0]) > 0.1
    assert ua.swing_up(acrobot, nudge=0.0)(0.0, rest, still)[0] == pytest.approx(0.0, abs=1e-9)


def test_pumping_direction_follows_the_gravity_coupling(acrobot, pendubot):
    """The sign of (53) for the Acrobot everywhere; for the Pendubot the
    opposite sign while link 2 hangs, changing as it crosses the horizontal."""
    acrobot_reference = ua.swing_up(acrobot).swing_up.reference
    for shoulder in np.linspace(-np.pi / 2, np.pi / 2, 7):
        assert acrobot_reference.pumping_direction(np.array([shoulder, 0.0]))[0, 0] > 0
    pendubot_reference = ua.swing_up(pendubot).swing_up.reference
    elbow = pendubot_reference.pumping_configuration[1]  # link 2 straight down, link 1 up
    assert pendubot_reference.pumping_direction(np.array([np.pi / 2, elbow + 0.3]))[0, 0] < 0
    assert pendubot_reference.pumping_direction(np.array([np.pi / 2, elbow + 2.0]))[0, 0] > 0


def test_energy_shaping_reference_equals_its_closed_form_on_the_acrobot(acrobot, rng):
    """With q2 at center = 0 both phi1 and phi2 of the Acrobot are multiples
    of cos q1, so D = +1 and the reference is
    ``2 alpha / pi * atan(gain * e * (u / w0 + nudge))``, with u = p1 / M11
    and e the missing locked energy, all from system.dynamics here; one
    state, a state given M, and a stack alike."""
    goal, hanging = acrobot.upright_configuration(), acrobot.hanging_configuration()
    alpha, gain, nudge = 1.1, 7.0, 0.03
    reference = ua.EnergyShapingReference(acrobot, alpha, goal, gain=gain, nudge=nudge)
    w0 = np.sqrt(acrobot.gravity / 1.0)  # L: the COM radius, (m1 lc1 + m2 (l1 + lc2)) / (m1 + m2) = 1 m
    E_goal, E_low = acrobot.potential_energy(goal), acrobot.potential_energy(hanging)
    Q, V = rng.uniform(-np.pi, np.pi, (6, 2)), rng.uniform(-3.0, 3.0, (6, 2))
    expected, deficits = [], []
    for q, v in zip(Q, V):
        M = acrobot.dynamics(q, v).M
        momentum = M[0] @ v
        u = momentum / M[0, 0]
        deficit = (E_goal - 0.5 * momentum * u - acrobot.potential_energy(q)) / (E_goal - E_low)
        deficits.append(deficit)
        expected.append(2 * alpha / np.pi * np.arctan(gain * deficit * (u / w0 + nudge)))
        np.testing.assert_allclose(reference(0.0, q, v)[0], [expected[-1]], rtol=1e-10)
        np.testing.assert_allclose(reference.evaluate(0.0, q, v, M)[0], [expected[-1]], rtol=1e-10)
        assert reference.energy_deficit(q, v) == pytest.approx(deficit, rel=1e-10, abs=1e-12)
    np.testing.assert_allclose(reference(0.0, Q, V)[0][:, 0], expected, rtol=1e-10)
    np.testing.assert_allclose(reference.energy_deficit(Q, V), deficits, rtol=1e-10, atol=1e-12)
    # 1 hanging still, 0 at rest at the goal
    assert reference.energy_deficit(hanging, [0.0, 0.0]) == pytest.approx(1.0, abs=1e-12)
    assert reference.energy_deficit(goal, [0.0, 0.0]) == pytest.approx(0.0, abs=1e-12)


def test_zero_dynamics_energy_is_conserved_on_the_manifold(acrobot):
    """H of HomoclinicReference is the first integral of (57): constant while
    (56) holds the shoulder at pi/2, and 0 at the saddle."""
    reference = ua.HomoclinicReference(acrobot, alpha=0.6, goal=acrobot.upright_configuration())
    assert reference.zero_dynamics_energy(acrobot.upright_configuration(), np.zeros(2)) == pytest.approx(0.0)
    hold = ua.NonCollocatedPFL(acrobot, ConstantReference([np.pi / 2]), kp=100.0, kd=20.0)
    trajectory = ua.simulate(acrobot, hold, [np.pi / 2, 2.0], [0.0, 1.0], duration=1.5, dt=1e-3)
    energy = reference.zero_dynamics_energy(trajectory.q, trajectory.v)
    assert np.ptp(energy) < 1e-4 * reference.depth
    assert np.ptp(trajectory.q[:, 1]) > 0.5  # the elbow did move


def test_holding_torque_above_the_limit_is_refused(acrobot):
    """An equilibrium with link 1 tilted needs an elbow torque to hold."""
    from scipy.optimize import brentq

    def passive_gravity(shoulder):
        return acrobot.dynamics([shoulder, 0.5], np.zeros(2)).phi1[0]

    goal = np.array([brentq(passive_gravity, 0.5, 1.6), 0.5])
    holding = abs(acrobot.dynamics(goal, np.zeros(2)).phi2[0])
    with pytest.raises(ua.TorqueLimitError, match="holding the goal needs"):
        ua.swing_up(acrobot, torque_limit=0.5 * holding, goal=goal)


@pytest.mark.parametrize("gains, message", [
    (dict(threshold="x"), "threshold must be a positive number, got 'x'"),
    (dict(threshold=-1.0), "threshold must be positive"),
    (dict(method="energy", reach=float("nan")), "reach must be finite"),
    (dict(reach=1.0), r"unknown swing-up gains \['reach'\]"),
])
def test_bad_supervisor_gains_are_refused_by_name(acrobot, gains, message):
    with pytest.raises(ua.InputError, match=message):
        ua.swing_up(acrobot, **gains)


def test_the_energy_methods_reach_sets_its_hand_over_threshold(acrobot):
    """The threshold is c = reach^2 / max_i (S^-1)_ii, so it scales as reach^2."""
    from underact.control.swing_up import ENERGY_GAINS

    default = ua.swing_up(acrobot, method="energy").threshold
    half = ua.swing_up(acrobot, method="energy", reach=0.5).threshold
    assert half == pytest.approx(default * (0.5 / ENERGY_GAINS["passive-base"]["reach"]) ** 2, rel=1e-12)


def test_noncollocated_recipe_refuses_a_passive_joint_above_the_base(pendubot):
    with pytest.raises(ua.InputError, match="passive joint at the base.*'elbow'.*collocated"):
        ua.swing_up(pendubot, method="noncollocated")


def test_a_run_that_leaves_the_joint_limits_does_not_count(tmp_path, capsys):
    """The simulation has no joint stops, so the recipe's elbow swings far past
    a URDF's +-0.3 rad: the run balances at the end, but it is not a swing-up
    the robot could do, and the evaluation and the command say so."""
    from underact.apps.cli import main

    path = limited_elbow_acrobot_urdf(tmp_path / "limited.urdf")
    system = ua.load(path)
    assert (system.joints[1].lower, system.joints[1].upper) == (-0.3, 0.3)
    trajectory = ua.simulate(system, ua.swing_up(system), system.hanging_configuration(), np.zeros(2),
                             duration=20.0)
    assert np.max(np.abs(trajectory.q[:, 1])) > 0.3
    result = ua.evaluate_swing_up(system, trajectory)
    assert result.outside_limits == ("elbow",) and not result.success
    assert "outside the position limits of elbow" in str(result)
    free = ua.load(URDF / "acrobot.urdf")  # the same run on continuous joints counts
    assert ua.evaluate_swing_up(free, trajectory).success
    on_the_stops = trajectory.q.copy()
    on_the_stops[:, 1] = np.clip(on_the_stops[:, 1], -0.3, 0.3)  # samples on a limit are within it
    assert ua.evaluate_swing_up(system, dataclasses.replace(trajectory, q=on_the_stops)).outside_limits == ()
    assert main(["swingup", str(path)]) == 3
    said = capsys.readouterr()
    assert "joint limits:    left by elbow" in said.out and "position limits of elbow" in said.err

