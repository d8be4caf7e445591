"""Pinocchio's partitioned dynamics against the paper's closed forms (Section 3.1)."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from support import CART_POLE, TABLE1, URDF


def paper_acrobot_terms(q, v, p=TABLE1):
    """m11, m12, m22, h1, h2, phi1, phi2 of eqs. (51)-(52)."""
    m1, m2, l1, lc1, lc2, I1, I2, g = (p[k] for k in ("m1", "m2", "l1", "lc1", "lc2", "I1", "I2", "g"))
    q1, q2 = q
    q1d, q2d = v
    m11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(q2)) + I1 + I2
    m12 = m2 * (lc2**2 + l1 * lc2 * np.cos(q2)) + I2
    m22 = m2 * lc2**2 + I2
    h1 = -m2 * l1 * lc2 * np.sin(q2) * q2d**2 - 2 * m2 * l1 * lc2 * np.sin(q2) * q2d * q1d
    h2 = m2 * l1 * lc2 * np.sin(q2) * q1d**2
    phi1 = (m1 * lc1 + m2 * l1) * g * np.cos(q1) + m2 * lc2 * g * np.cos(q1 + q2)
    phi2 = m2 * lc2 * g * np.cos(q1 + q2)
    return m11, m12, m22, h1, h2, phi1, phi2


def random_states(rng, count=120, speed=5.0):
    for _ in range(count):
        yield rng.uniform(-2 * np.pi, 2 * np.pi, 2), rng.uniform(-speed, speed, 2)


def test_acrobot_blocks_equal_paper_closed_forms(acrobot, rng):
    for q, v in random_states(rng):
        d = acrobot.dynamics(q, v)
        m11, m12, m22, h1, h2, phi1, phi2 = paper_acrobot_terms(q, v)
        np.testing.assert_allclose(d.M11, [[m11]], atol=1e-10)
        np.testing.assert_allclose(d.M12, [[m12]], atol=1e-10)
        np.testing.assert_allclose(d.M21, [[m12]], atol=1e-10)
        np.testing.assert_allclose(d.M22, [[m22]], atol=1e-10)
        np.testing.assert_allclose([d.h1[0], d.h2[0]], [h1, h2], atol=1e-10)
        np.testing.assert_allclose([d.phi1[0], d.phi2[0]], [phi1, phi2], atol=1e-10)


def test_acrobot_coupling_term_is_paper_value(acrobot, rng):
    for q2 in rng.uniform(-np.pi, np.pi, 50):
        d = acrobot.dynamics([0.3, q2], [0.0, 0.0])
        assert d.M12[0, 0] == pytest.approx(1.25 + 0.5 * np.cos(q2), abs=1e-12)


def test_pendubot_blocks_are_the_acrobot_swapped(acrobot, pendubot, rng):
    for q, v in random_states(rng, count=20):
        a, p = acrobot.dynamics(q, v), pendubot.dynamics(q, v)
        np.testing.assert_allclose(p.M11, a.M22, atol=1e-12)
        np.testing.assert_allclose(p.M12, a.M21, atol=1e-12)
        np.testing.assert_allclose(p.h1, a.h2, atol=1e-12)
        np.testing.assert_allclose(p.phi2, a.phi1, atol=1e-12)


def test_forward_dynamics_solves_equations_1_and_2(acrobot, rng):
    for q, v in random_states(rng, count=30):
        tau = rng.uniform(-10, 10, 1)
        qdd = acrobot.forward_dynamics(q, v, tau)
        d = acrobot.dynamics(q, v)
        np.testing.assert_allclose(d.M @ qdd + d.h + d.phi, [0.0, tau[0]], atol=1e-9)


def test_m22bar_is_symmetric_positive_definite_and_equals_TtMT(acrobot, rng):
    for q, v in random_states(rng, count=30):
        d = acrobot.dynamics(q, v)
        T = np.vstack([-np.linalg.solve(d.M11, d.M12), np.eye(1)])  # eq. (10)
        np.testing.assert_allclose(d.M22bar, T.T @ d.M @ T, atol=1e-12)  # eq. (9)
        assert np.all(np.linalg.eigvalsh(d.M22bar) > 0)


def test_identity_36(acrobot, rng):
    for q, v in random_states(rng, count=30):
        d = acrobot.dynamics(q, v)
        column = np.vstack([np.eye(1), -d.M12_pinv @ d.M11])  # eq. (37)
        np.testing.assert_allclose(d.M @ column, np.vstack([np.zeros((1, 1)), d.M21tilde]), atol=1e-12)


def test_m12_has_no_right_inverse_where_it_loses_rank_or_l_exceeds_m():
    """Eq. (31) needs rank l: a weak Acrobot (I2 = 0.2) where m12 = 0, and a
    chain with two passive joints and one active, are refused, not garbage."""
    weak = ua.models.acrobot(I2=0.2)
    # m12 = m2 lc2^2 + m2 l1 lc2 cos q2 + I2 = 0.25 + 0.5 cos q2 + 0.2 (Table 1): zero at cos q2 = -0.9
    d = weak.dynamics([0.3, np.arccos(-0.9)], [0.0, 0.0])
    assert abs(d.M12[0, 0]) < 1e-12
    for term in ("M12_pinv", "M21tilde", "h2tilde", "phi2tilde"):
        with pytest.raises(ua.CouplingError, match="M12 loses rank at this configuration"):
            getattr(d, term)
    chain = ua.models.planar_chain([1.0] * 3, [0.5] * 3, passive=[0, 1])
    with pytest.raises(ua.CouplingError, match="M12 is 2 x 1: with more passive joints than active ones"):
        _ = chain.dynamics([0.1, 0.2, 0.3], [0.0] * 3).M12_pinv


def central_difference_jacobian(f, x, eps=1e-6):
    columns = []
    for i in range(len(x)):
        step = np.zeros_like(x)
        step[i] = eps
        columns.append((f(x + step) - f(x - step)) / (2 * eps))
    return np.column_stack(columns)


def damped_acrobot(tmp_path, damping: float) -> ua.System:
    """urdf/acrobot.urdf with viscous damping on both joints."""
    text = (URDF / "acrobot.urdf").read_text()
    path = tmp_path / "damped.urdf"
    path.write_text(text.replace('<axis xyz="0 -1 0"/>', f'<axis xyz="0 -1 0"/><dynamics damping="{damping}"/>'))
    return ua.load(path, gravity=9.8)


@pytest.mark.parametrize("damping", [0.0, 0.3])
def test_linearize_matches_finite_differences(tmp_path, rng, damping):
    system = damped_acrobot(tmp_path, damping)
    n = system.n
    for _ in range(5):
        q, v, tau = rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2), rng.uniform(-5, 5, 1)
        A, B = system.linearize(q, v, tau)

        def xdot(x):
            return np.r_[x[n:], system.forward_dynamics(x[:n], x[n:], tau)]

        np.testing.assert_allclose(A, central_difference_jacobian(xdot, np.r_[q, v]), atol=1e-6)
        fd_b = central_difference_jacobian(lambda u: np.r_[v, system.forward_dynamics(q, v, u)], tau)
        np.testing.assert_allclose(B, fd_b, atol=1e-6)


def test_damping_enters_h(tmp_path, acrobot):
    damped = damped_acrobot(tmp_path, 0.5)
    assert damped.damping.tolist() == [0.5, 0.5]
    q, v = np.array([0.2, 0.4]), np.array([1.0, -2.0])
    np.testing.assert_allclose(damped.dynamics(q, v).h - acrobot.dynamics(q, v).h, 0.5 * v, atol=1e-12)
    # and forward dynamics agree with eq. (1)-(2) including it
    qdd = damped.forward_dynamics(q, v, [1.0])
    d = damped.dynamics(q, v)
    np.testing.assert_allclose(d.M @ qdd + d.h + d.phi, [0.0, 1.0], atol=1e-9)


def test_energy_is_kinetic_plus_potential(acrobot, rng):
    p = TABLE1
    for q, v in random_states(rng, count=10):
        M = acrobot.dynamics(q, v).M
        assert acrobot.kinetic_energy(q, v) == pytest.approx(0.5 * v @ M @ v, rel=1e-12)
        q1, q2 = q
        height = p["m1"] * p["lc1"] * np.sin(q1) + p["m2"] * (p["l1"] * np.sin(q1) + p["lc2"] * np.sin(q1 + q2))
        assert acrobot.potential_energy(q) == pytest.approx(p["g"] * height, abs=1e-10)
        assert acrobot.energy(q, v) == pytest.approx(acrobot.kinetic_energy(q, v) + acrobot.potential_energy(q))


def test_rk4_conserves_energy_without_torque(acrobot):
    q0, v0 = np.array([0.3, 1.0]), np.array([0.0, 0.0])
    traj = ua.simulate(acrobot, lambda t, q, v: np.zeros(1), q0, v0, duration=10.0, dt=1e-3)
    energies = np.array([acrobot.energy(q, v) for q, v in zip(traj.q[::100], traj.v[::100])])
    scale = acrobot.potential_energy(acrobot.upright_configuration()) - acrobot.potential_energy(
        acrobot.hanging_configuration())
    assert np.max(np.abs(energies - energies[0])) / scale < 1e-6
    assert np.ptp(traj.q[:, 1]) > 1.0  # it really moved


def test_upright_and_hanging_follow_paper_convention(acrobot, pendubot):
    for system in (acrobot, pendubot):
        np.testing.assert_allclose(system.upright_configuration(), [np.pi / 2, 0.0], atol=1e-9)
        np.testing.assert_allclose(system.hanging_configuration(), [-np.pi / 2, 0.0], atol=1e-9)


def test_an_extremum_at_a_joint_limit_stays_at_the_limit(tmp_path):
    """A prismatic elbow along the link, limited to +-0.5 m: upright and hanging
    it pushes to its outer stop, where gravity's pull on it does not vanish.
    The Newton polish on phi = 0 used to step the elbow off to -7e13 m; it
    now polishes the shoulder alone (its phi vanishes) and leaves the stop."""
    text = (URDF / "acrobot.urdf").read_text()
    text = text.replace('name="elbow" type="continuous"', 'name="elbow" type="prismatic"')
    text = text.replace('<axis xyz="0 -1 0"/>\n  </joint>\n\n  <transmission',
                        '<axis xyz="1 0 0"/><limit lower="-0.5" upper="0.5" effort="10" velocity="1"/>\n'
                        '  </joint>\n\n  <transmission')
    (tmp_path / "prismatic.urdf").write_text(text)
    system = ua.load(tmp_path / "prismatic.urdf")
    assert [j.kind for j in system.joints] == ["continuous", "prismatic"]
    for q, shoulder in ((system.upright_configuration(), np.pi / 2), (system.hanging_configuration(), -np.pi / 2)):
        np.testing.assert_allclose(q, [shoulder, 0.5], atol=1e-9)
        phi = system.dynamics(q, [0.0, 0.0]).phi
        assert abs(phi[0]) < 1e-9 and abs(phi[1]) > 1.0  # the stop holds the elbow against gravity


def test_a_joint_gravity_does_no_work_along_rests_at_zero_upright_and_hanging(tmp_path):
    """A cart-pole's rail and a Furuta-like vertical shoulder: the potential
    does not depend on them, so the search left them anywhere (the cart at
    -1.84 m, next to its stop); they are now at 0, and both are equilibria."""
    (tmp_path / "cartpole.urdf").write_text(CART_POLE)
    cartpole = ua.load(tmp_path / "cartpole.urdf", passive=["pole_joint"])
    text = (URDF / "acrobot.urdf").read_text().replace('<axis xyz="0 -1 0"/>', '<axis xyz="0 0 1"/>', 1)
    (tmp_path / "furuta.urdf").write_text(text)
    furuta = ua.load(tmp_path / "furuta.urdf")
    # a rail made level by a rotation written to four decimals (tilted 3.7e-6 rad), without limits
    tilted = CART_POLE.replace('<axis xyz="1 0 0"/>\n    <limit lower="-2" upper="2" effort="20" velocity="10"/>',
                               '<origin rpy="0 1.5708 0"/><axis xyz="0 0 1"/><limit effort="20" velocity="10"/>')
    assert tilted != CART_POLE
    (tmp_path / "tilted.urdf").write_text(tilted)
    rounded = ua.load(tmp_path / "tilted.urdf", passive=["pole_joint"])
    assert rounded.gravity_free_joints() == ("slider",)
    assert rounded.upright_configuration()[0] == rounded.hanging_configuration()[0] == 0.0
    for system, free in ((cartpole, "slider"), (furuta, "shoulder")):
        assert system.gravity_free_joints() == (free,)
        for q in (system.upright_configuration(), system.hanging_configuration()):
            assert q[0] == 0.0
            np.testing.assert_allclose(system.dynamics(q, [0.0, 0.0]).phi, 0.0, atol=1e-9)
        assert system.potential_energy(system.upright_configuration()) > system.potential_energy(
            system.hanging_configuration()) + 0.1


def test_no_upright_is_found_where_gravity_does_no_work_or_never_stops(tmp_path, capsys):
    """Every axis along gravity: no configuration is singled out. A vertical
    rail without limits: the energy has no extremum (the search ran to
    3.5e61 m)."""
    from underact.apps.cli import main

    text = (URDF / "acrobot.urdf").read_text().replace('<axis xyz="0 -1 0"/>', '<axis xyz="0 0 1"/>')
    (tmp_path / "flat.urdf").write_text(text)
    flat = ua.load(tmp_path / "flat.urdf")
    assert flat.gravity_free_joints() == ("shoulder", "elbow")
    with pytest.raises(ua.ModelError, match="gravity does no work along any joint"):
        flat.upright_configuration()
    assert main(["info", str(tmp_path / "flat.urdf")]) == 0
    assert "upright configuration: none (gravity does no work along any joint" in capsys.readouterr().out
    # the natural scales, which LQR and planning take, fall back to those without gravity
    from underact.model.scales import characteristic_length, natural_frequency, torque_scale

    assert characteristic_length(flat) == natural_frequency(flat) == 1.0
    assert torque_scale(flat) == pytest.approx(2.0)  # the two 1 kg links, at 1 m/s^2 and 1 m
    rail = CART_POLE.replace('<axis xyz="1 0 0"/>\n    <limit lower="-2" upper="2" effort="20" velocity="10"/>',
                             '<axis xyz="0 0 1"/><limit effort="20" velocity="10"/>')  # 0..0: none
    assert rail != CART_POLE
    (tmp_path / "rail.urdf").write_text(rail)
    lift = ua.load(tmp_path / "rail.urdf", passive=["pole_joint"])
    for find, word in ((lift.upright_configuration, "maximum"), (lift.hanging_configuration, "minimum")):
        with pytest.raises(ua.ModelError, match=f"rail.urdf: the potential energy has no {word}: .* prismatic "
                                                "joint 'slider', which gravity acts on and which has no position"):
            find()
    assert main(["info", str(tmp_path / "rail.urdf"), "--passive", "pole_joint"]) == 0
    assert "upright configuration: none (the potential energy has no maximum" in capsys.readouterr().out


def test_gravity_setting_scales_phi(rng):
    root = URDF / "acrobot.urdf"
    default, paper = ua.load(root), ua.load(root, gravity=9.8)
    assert default.gravity == 9.81 and paper.gravity == 9.8
    q = rng.uniform(-3, 3, 2)
    np.testing.assert_allclose(default.dynamics(q, [0, 0]).phi * 9.8 / 9.81, paper.dynamics(q, [0, 0]).phi)
