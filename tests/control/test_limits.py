"""Swing-ups under the torque limits real robots have, from exact hanging
rest: balanced at the end (the last second within 0.05 rad of the upright,
in balance mode), the torque never above the limit, and the torque step at
every hand-over at most 10 % of the limit; or a refusal, before simulating,
that says why."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from support import FURUTA, URDF, small_acrobot_urdf
from underact.exceptions import InputError
from underact.model.resources import example_robot_data_share, example_robot_data_urdf


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    small = small_acrobot_urdf(tmp_path_factory.mktemp("small") / "small_acrobot.urdf")
    furuta = tmp_path_factory.mktemp("furuta") / "furuta.urdf"
    furuta.write_text(FURUTA)
    return {
        "realaigym_acrobot": ua.load(URDF / "realaigym_acrobot.urdf"),
        "realaigym_pendubot": ua.load(URDF / "realaigym_pendubot.urdf"),
        "double_pendulum": ua.load(example_robot_data_urdf("double_pendulum"), passive=["joint1"],
                                   package_dirs=[example_robot_data_share()]),
        "acrobot": ua.load(URDF / "acrobot.urdf", gravity=9.8),
        "pendubot": ua.load(URDF / "pendubot.urdf", gravity=9.8),
        "small_acrobot": ua.load(small, gravity=9.8),
        "gymnast": ua.load(URDF / "gymnast.urdf"),
        "furuta": ua.load(furuta),
    }


#: robot, method, extra recipe arguments, limit (N m), duration (s), step (s).
#: The RealAIGym runs use its protocol (6 N m, 10 s at 2 ms); the limits of
#: the bundled robots are the README's (section "Torque limits").
CASES = [
    ("realaigym_acrobot", "energy", {}, 6.0, 10.0, 0.002),
    ("realaigym_acrobot", "noncollocated", {}, 6.0, 10.0, 0.002),
    ("realaigym_pendubot", "energy", {}, 6.0, 10.0, 0.002),
    ("realaigym_pendubot", "collocated", {}, 6.0, 10.0, 0.002),
    ("double_pendulum", "optimized", {"tracking": "pfl"}, 3.0, 20.0, 0.002),
    ("acrobot", "collocated", {}, 20.0, 20.0, 0.001),
    ("acrobot", "noncollocated", {}, 20.0, 20.0, 0.001),
    ("acrobot", "energy", {}, 20.0, 20.0, 0.001),
    ("pendubot", "collocated", {}, 40.0, 20.0, 0.001),
    ("small_acrobot", "collocated", {}, 6.0, 20.0, 0.001),
    ("small_acrobot", "energy", {}, 6.0, 20.0, 0.001),
    ("gymnast", "collocated", {}, [300.0, 300.0], 20.0, 0.001),
    ("gymnast", "energy", {}, [300.0, 300.0], 20.0, 0.001),
    ("furuta", "collocated", {}, 1.0, 20.0, 0.001),
    ("furuta", "energy", {}, 1.0, 20.0, 0.001),
]


def handover_steps(trajectory) -> np.ndarray:
    """The largest torque change per joint at each change of mode."""
    switches = np.flatnonzero(trajectory.mode[1:] != trajectory.mode[:-1]) + 1
    return np.array([np.max(np.abs(trajectory.tau[k] - trajectory.tau[k - 1])) for k in switches])


@pytest.mark.parametrize(("robot", "method", "options", "limit", "duration", "dt"), CASES,
                         ids=[f"{c[0]}-{c[1]}{'-' + c[2]['tracking'] if c[2] else ''}" for c in CASES])
def test_the_swing_up_balances_within_the_limit_and_hands_over_smoothly(robots, robot, method, options, limit,
                                                                        duration, dt):
    system = robots[robot]
    controller = ua.swing_up(system, method, torque_limit=limit, **options)
    run = ua.simulate(system, controller, system.hanging_configuration(), np.zeros(system.n), duration=duration,
                      dt=dt)
    last_second = run.q[-int(round(1.0 / dt)):]
    assert np.abs(system.wrap(last_second - system.upright_configuration())).max() < 0.05
    assert run.mode[-1] == "balance"
    limit = np.broadcast_to(limit, (system.n_active,))
    assert np.all(np.abs(run.tau) <= limit + 1e-9)
    steps = handover_steps(run)
    assert len(steps) >= 1
    assert np.all(steps <= 0.1 * np.min(limit)), steps


def test_the_recipe_scores_on_the_realaigym_robots(robots):
    """The best PFL method on each robot against the issue's 0.40 and 5 s."""
    best = {}
    for robot in ("realaigym_acrobot", "realaigym_pendubot"):
        system = robots[robot]
        run = ua.simulate(system, ua.swing_up(system, "energy", torque_limit=6.0), np.zeros(2), np.zeros(2),
                          duration=10.0, dt=0.002)
        best[robot] = ua.realaigym_score(system, run)
        assert best[robot].swing_up_time < 5.0
    assert best["realaigym_acrobot"].score > 0.5 and best["realaigym_pendubot"].score > 0.5


@pytest.mark.parametrize("method", ["collocated", "energy"])
def test_heavy_passive_damping_is_refused_before_simulating(robots, method):
    """The double pendulum's passive damping takes most of the final coast's
    rise; both laws end coasting, so they refuse and name the one that does not."""
    with pytest.raises(InputError, match=r"damping .* takes .* of the .* rise .* method='optimized'"):
        ua.swing_up(robots["double_pendulum"], method, torque_limit=3.0)


def test_the_noncollocated_recipe_refuses_the_realaigym_pendubot(robots):
    with pytest.raises(InputError, match="needs the passive joint at the base"):
        ua.swing_up(robots["realaigym_pendubot"], "noncollocated", torque_limit=6.0)


def test_the_recipe_takes_the_urdfs_effort_limit_when_the_file_gives_one(robots):
    assert robots["realaigym_acrobot"].effort_limit().tolist() == [6.0]
    controller = ua.swing_up(robots["realaigym_acrobot"], "energy")
    assert controller.swing_up.torque_limit.tolist() == controller.balance.torque_limit.tolist() == [6.0]
    for name in ("acrobot", "double_pendulum"):  # no <limit effort>, and example-robot-data's 0: not given
        assert robots[name].effort_limit() is None
    assert ua.swing_up(robots["acrobot"], "collocated").swing_up.torque_limit is None
    assert ua.swing_up(robots["acrobot"], "collocated", torque_limit=20.0).swing_up.torque_limit.tolist() == [20.0]
