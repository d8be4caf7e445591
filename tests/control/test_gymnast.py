"""The three-link gymnast (urdf/gymnast.urdf): its dynamics against an
independent Lagrangian derivation, the non-collocated law (31)-(35) with the
null-space posture term, and swing-up + balance from hanging rest."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import scipy.linalg
import sympy as sp

import underact as ua
from support import URDF
from underact.model.chains import gymnast as gymnast_from_anthropometry

HANDSTAND = np.array([np.pi / 2, 0.0, 0.0])
HANGING = np.array([-np.pi / 2, 0.0, 0.0])


def _wrap(x):
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


# -- independent reference: Lagrange's equations of a planar 3-link chain --


def _urdf_parameters(path) -> dict[str, np.ndarray]:
    """Masses, lengths, COM offsets and inertias read from the URDF's XML,
    after checking it is the planar chain the derivation assumes."""
    robot = ET.parse(path).getroot()
    joints = robot.findall("joint")  # direct children: not the transmissions' <joint>
    links = {link.get("name"): link for link in robot.findall("link")}
    lengths, masses, com, inertias = [], [], [], []
    for joint in joints:
        assert joint.find("axis").get("xyz").split() == ["0", "-1", "0"]
        x, y, z = map(float, joint.find("origin").get("xyz").split())
        assert y == z == 0.0 and joint.find("origin").get("rpy") == "0 0 0"
        lengths.append(x)
        inertial = links[joint.find("child").get("link")].find("inertial")
        cx, cy, cz = map(float, inertial.find("origin").get("xyz").split())
        assert cy == cz == 0.0
        masses.append(float(inertial.find("mass").get("value")))
        com.append(cx)
        inertias.append(float(inertial.find("inertia").get("iyy")))
    # A joint's origin offset is the parent link's length; the first is the bar.
    assert lengths[0] == 0.0
    return dict(masses=np.array(masses), lengths=np.array(lengths[1:]), com=np.array(com),
                inertias=np.array(inertias))


@pytest.fixture(scope="session")
def lagrangian():
    """(q, qd, m, l, lc, I, g) -> (M, h, phi) of a planar three-link chain,
    derived with sympy from T and V and lambdified once.

    Absolute angles theta_i = q1 + ... + qi; a positive angle turns a link
    from +x towards +z (rotation about -y); link i's COM is lc_i along it.
    """
    q = sp.symbols("q1:4")
    qd = sp.symbols("qd1:4")
    m, lc, inertia = sp.symbols("m1:4"), sp.symbols("lc1:4"), sp.symbols("I1:4")
    l12 = sp.symbols("l1:3")
    g = sp.Symbol("g")
    joint = sp.Matrix([0, 0])
    kinetic = potential = 0
    for i in range(3):
        theta = sum(q[: i + 1])
        direction = sp.Matrix([sp.cos(theta), sp.sin(theta)])
        centre = joint + lc[i] * direction
        velocity = centre.jacobian(q) * sp.Matrix(qd)
        kinetic += m[i] * (velocity.T * velocity)[0] / 2 + inertia[i] * sum(qd[: i + 1]) ** 2 / 2
        potential += m[i] * g * centre[1]
        if i < 2:
            joint = joint + l12[i] * direction
    mass = sp.hessian(kinetic, qd)
    # M qdd + h + phi = tau with h = Mdot qd - dT/dq (Lagrange's equations).
    mdot_qd = sum((mass.diff(qk) * qdk for qk, qdk in zip(q, qd)), sp.zeros(3, 3)) * sp.Matrix(qd)
    coriolis = mdot_qd - sp.Matrix([kinetic.diff(qk) for qk in q])
    gravity = sp.Matrix([potential.diff(qk) for qk in q])
    args = (q, qd, m, l12, lc, inertia, g)
    return sp.lambdify(args, [mass, coriolis, gravity], modules="numpy", cse=True)


def test_gymnast_dynamics_match_the_lagrangian_derivation(gymnast, lagrangian, rng):
    p = _urdf_parameters(URDF / "gymnast.urdf")
    assert p["masses"].sum() == pytest.approx(65.0)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        v = rng.uniform(-3.0, 3.0, 3)
        M, h, phi = (np.array(x, dtype=float).reshape(-1) for x in lagrangian(
            q, v, p["masses"], p["lengths"], p["com"], p["inertias"], gymnast.gravity))
        d = gymnast.dynamics(q, v)
        np.testing.assert_allclose(d.M, M.reshape(3, 3), rtol=0, atol=1e-9)
        np.testing.assert_allclose(d.h, h, rtol=0, atol=1e-9)
        np.testing.assert_allclose(d.phi, phi, rtol=0, atol=1e-9)


def test_gymnast_file_is_the_anthropometric_model(gymnast, rng):
    """The numbers in the URDF are the ones its comment derives (Winter's
    tables at 1.70 m, 65 kg), as computed by underact.model.chains."""
    built = gymnast_from_anthropometry(height=1.70, mass=65.0, gravity=gymnast.gravity)
    for _ in range(5):
        q, v = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3)
        a, b = gymnast.dynamics(q, v), built.dynamics(q, v)
        for name in ("M", "h", "phi"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-8, atol=1e-9)


def test_gymnast_partition_and_special_configurations(gymnast):
    assert gymnast.passive_joints == ("hands",)
    assert gymnast.active_joints == ("shoulder", "hip")
    np.testing.assert_allclose(gymnast.hanging_configuration(), HANGING, atol=1e-9)
    np.testing.assert_allclose(gymnast.upright_configuration(), HANDSTAND, atol=1e-9)
    assert ua.inertial_coupling(gymnast).holds


# -- the non-collocated law (31)-(35) with m = 2 > l = 1 -------------------

KP, KD = 20.0, 8.0  # outer loop (56) of the bar joint
POSTURE = np.array([0.3, -0.2])
POSTURE_KP, POSTURE_KD = 10.0, 5.0


@pytest.fixture(scope="module")
def noncollocated(gymnast):
    return ua.NonCollocatedPFL(gymnast, kp=KP, kd=KD, outer_loop="realizable", posture=POSTURE,
                               posture_kp=POSTURE_KP, posture_kd=POSTURE_KD)


def _random_states(rng, count=20):
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, 3), rng.uniform(-2.0, 2.0, 3)


def test_noncollocated_bar_joint_acceleration_is_v1(gymnast, noncollocated, rng):
    for q, v in _random_states(rng):
        qdd = gymnast.forward_dynamics(q, v, noncollocated(0.0, q, v))
        v1 = noncollocated.last_v1
        expected_v1 = KP * _wrap(np.pi / 2 - q[:1]) - KD * v[:1]  # eq. (56)
        np.testing.assert_allclose(v1, expected_v1, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(qdd[:1], v1, rtol=0, atol=1e-9 * max(1.0, abs(v1[0])))


def _null_space_term(d, q, v):
    """(I - M12^+ M12) w from an orthonormal basis of ker M12 (scipy)."""
    basis = scipy.linalg.null_space(d.M12)
    w = POSTURE_KP * _wrap(POSTURE - q[1:]) - POSTURE_KD * v[1:]
    return basis @ (basis.T @ w)


def test_noncollocated_active_accelerations_are_minimum_norm_plus_null_space(gymnast, noncollocated, rng):
    for q, v in _random_states(rng):
        qdd = gymnast.forward_dynamics(q, v, noncollocated(0.0, q, v))
        d = gymnast.dynamics(q, v)
        v1 = noncollocated.last_v1
        # eq. (32): the minimum-norm solution of M12 v2 = -(M11 v1 + h1 + phi1)
        minimum_norm = np.linalg.lstsq(d.M12, -(d.M11 @ v1 + d.h1 + d.phi1), rcond=None)[0]
        expected = minimum_norm + _null_space_term(d, q, v)
        np.testing.assert_allclose(qdd[1:], expected, rtol=0, atol=1e-8 * max(1.0, np.abs(expected).max()))


def test_null_space_term_does_not_disturb_the_bar_joint(gymnast, noncollocated, rng):
    plain = ua.NonCollocatedPFL(gymnast, kp=KP, kd=KD, outer_loop="realizable", check_coupling=False,
                                singular_tol=noncollocated.singular_tol)
    moved = 0
    for q, v in _random_states(rng):
        with_posture = gymnast.forward_dynamics(q, v, noncollocated(0.0, q, v))
        without = gymnast.forward_dynamics(q, v, plain(0.0, q, v))
        scale = max(1.0, np.abs(with_posture).max())
        np.testing.assert_allclose(with_posture[0], without[0], rtol=0, atol=1e-9 * scale)
        d = gymnast.dynamics(q, v)
        difference = with_posture[1:] - without[1:]
        np.testing.assert_allclose(difference, _null_space_term(d, q, v), rtol=0, atol=1e-8 * scale)
        np.testing.assert_allclose(d.M12 @ difference, 0.0, atol=1e-8 * scale * np.abs(d.M12).max())
        moved += np.linalg.norm(difference) > 1e-3
    assert moved > 10  # the posture term does act, in the null space of M12


# -- swing-up and balance ---------------------------------------------------


def _balanced_for(trajectory, seconds: float, tolerance: float) -> bool:
    """In balance mode, every joint within ``tolerance`` of the handstand,
    for the last ``seconds`` of the run."""
    window = trajectory.t >= trajectory.t[-1] - seconds
    error = _wrap(trajectory.q[window] - HANDSTAND)
    return bool(np.all(trajectory.mode[window] == "balance") and np.all(np.abs(error) < tolerance))


@pytest.mark.slow
@pytest.mark.parametrize("offset", [0.0, 0.05, -0.1])
def test_collocated_swing_up_reaches_the_handstand(gymnast, offset, record_property):
    """The recipe's defaults: collocated PFL (11) on the energy-gated arctan
    reference, then LQR, from hanging rest (`offset` rad off at the bar) to
    a balanced handstand held for more than 3 s within 0.05 rad in every
    joint."""
    controller = ua.swing_up(gymnast, method="collocated")
    trajectory = ua.simulate(gymnast, controller, HANGING + [offset, 0.0, 0.0], np.zeros(3),
                             duration=25.0, dt=1e-3)
    assert controller.switch_times, "never entered the LQR basin"
    switched = controller.switch_times[-1]
    assert _balanced_for(trajectory, seconds=3.0, tolerance=0.05)
    peak = trajectory.peak_torque
    record_property("swing_up_time_s", switched)
    record_property("peak_torque_Nm", peak.tolist())
    print(f"gymnast swing-up (offset {offset:+}): balance from t = {switched:.2f} s, "
          f"peak |tau| shoulder {peak[0]:.0f} N m, hip {peak[1]:.0f} N m")


# -- why the non-collocated swing-up does not reach the handstand ----------


def _noncollocated_zero_dynamics(gymnast, x):
    """Eq. (50) on q1 = pi/2 with v1 = 0: (q2, q3, q2dot, q3dot)' under
    v2 = -M12^+ (h1 + phi1) + the null-space posture term (posture 0)."""
    q, v = np.r_[np.pi / 2, x[:2]], np.r_[0.0, x[2:]]
    d = gymnast.dynamics(q, v)
    pinv = np.linalg.pinv(d.M12)
    v2 = -pinv @ (d.h1 + d.phi1) + (np.eye(2) - pinv @ d.M12) @ (-10.0 * x[:2] - 5.0 * x[2:])
    return np.r_[x[2:], v2]


def test_noncollocated_zero_dynamics_has_a_saddle_at_the_handstand(gymnast):
    """As for the Acrobot's (57), the straight handstand is a saddle of the
    zero dynamics: one real unstable and one real stable eigenvalue along
    M12^T (where the posture term has no say), a stable pair in its null space."""
    step = 1e-6
    jacobian = np.column_stack([
        (_noncollocated_zero_dynamics(gymnast, e) - _noncollocated_zero_dynamics(gymnast, -e)) / (2 * step)
        for e in step * np.eye(4)
    ])
    eigenvalues = np.linalg.eigvals(jacobian)
    real = eigenvalues[np.abs(eigenvalues.imag) < 1e-9].real
    assert real.max() > 1.0 and real.min() < -1.0
    assert np.sum(eigenvalues.real > 0) == 1


def test_noncollocated_swing_up_turns_the_body_around_the_shoulders(gymnast):
    """Failure mode of the non-collocated swing-up (35)+(56) on the gymnast.

    The bar joint is linearized as designed and reaches the handstand angle
    within a few seconds, but raising it from hanging in ~1 s needs a violent
    whip of the body, which leaves the zero dynamics (50) with far more energy
    than its saddle at the straight handstand: the trunk and legs keep
    turning around the shoulders (through the arms: the model is planar) on a
    rotation orbit, and the saddle's neighbourhood, where LQR could take
    over, is never reached. The zero dynamics dissipate nothing along M12^T
    (the posture term acts only in its null space), so the turning does not
    decay; no outer-loop gains we tried (kp from (0.1 w0)^2 to (2 w0)^2)
    changed that. The collocated swing-up, which keeps the body's energy
    under control through the active joints, succeeds.
    """
    from underact.model.scales import natural_frequency

    w0 = natural_frequency(gymnast)
    controller = ua.NonCollocatedPFL(gymnast, kp=w0**2, kd=w0, outer_loop="realizable", posture=[0.0, 0.0])
    trajectory = ua.simulate(gymnast, controller, HANGING + [0.05, 0.0, 0.0], np.zeros(3),
                             duration=4.0, dt=1e-3)
    late = trajectory.t >= 3.0
    assert np.all(np.abs(trajectory.q[late, 0] - np.pi / 2) < 0.05)  # q1 -> pi/2, eq. (33)
    assert np.ptp(trajectory.q[:, 1]) > 2 * np.pi  # the trunk turned fully around the shoulders
    recipe = ua.swing_up(gymnast, method="collocated")
    costs = [recipe.balance.cost_to_go(q, v) for q, v in zip(trajectory.q, trajectory.v)]
    assert min(costs) > recipe.threshold  # the Supervisor would never hand over


def test_noncollocated_recipe_refuses_the_gymnast(gymnast):
    """The recipe's non-collocated reference steers the zero dynamics onto
    the homoclinic orbit of (57), a one-degree-of-freedom argument that does
    not carry over to l = 1, m = 2; it says so instead of running."""
    with pytest.raises(ua.InputError, match="one passive joint and one active"):
        ua.swing_up(gymnast, method="noncollocated")
