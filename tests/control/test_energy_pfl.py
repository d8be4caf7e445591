"""EnergyPFL (collocated PFL (11) with a passivity outer loop) and the carry hand-over."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from support import small_acrobot_urdf
from underact._kernels.saturation import scale_into_box


def reference_law(system, ctrl, q, v):
    """The law of EnergyPFL in plain numpy, for one state (no reference, no limit)."""
    p, a = system.passive_index, system.active_index
    M = system.mass_matrix(q)
    b = system.bias(system.to_pinocchio(q).copy(), v)
    X = np.linalg.solve(M[np.ix_(p, p)], np.c_[M[np.ix_(p, a)], b[p]])
    M22bar = M[np.ix_(a, a)] - M[np.ix_(a, p)] @ X[:, :-1]
    w = b[a] - M[np.ix_(a, p)] @ X[:, -1]
    excess = system.energy(q, v) - ctrl.goal_energy
    e = np.clip(-excess / ctrl.energy_range, 0, 1)
    w0 = ctrl.w0
    phi = ctrl.kmax * np.tanh(excess / ctrl.energy_range / ctrl.band) / np.tanh(1 / ctrl.band)
    damping = (ctrl.kv - ctrl.pump * e**2) * w0
    rhs = -damping * v[a] - ctrl.kp * w0**2 * np.sin(q[a] - ctrl.goal[a]) - phi * w
    v2 = np.linalg.solve(np.eye(len(a)) + phi * M22bar, rhs) + ctrl.kick * w0**2 * e**4 * ctrl.kick_direction
    return M22bar @ v2 + w


@pytest.mark.parametrize("name", ["acrobot", "pendubot", "gymnast"])
def test_kernel_matches_the_equations(name, request, rng):
    system = request.getfixturevalue(name)
    ctrl = ua.EnergyPFL(system, rho=0.6, kp=0.7, kv=0.4, pump=0.9, kick=0.3, band=0.5)
    for _ in range(5):
        q, v = rng.uniform(-3, 3, system.n), rng.uniform(-4, 4, system.n)
        np.testing.assert_allclose(ctrl(0.0, q, v), reference_law(system, ctrl, q, v), rtol=1e-9, atol=1e-9)


def test_lyapunov_function_decays_at_rate_kv(acrobot):
    """Without pump, kick or limit: dV/dt = -kv |q2dot|^2 along the closed loop."""
    ctrl = ua.EnergyPFL(acrobot, rho=0.6, kp=0.5, kv=0.5, pump=0.0, kick=0.0, band=0.7)
    traj = ua.simulate(acrobot, ctrl, acrobot.hanging_configuration() + [0.3, 0.4], [0.5, -1.0],
                       duration=3.0, dt=1e-3)
    w0, a = ctrl.w0, acrobot.active_index
    x = np.array([acrobot.energy(q, v) - ctrl.goal_energy for q, v in zip(traj.q, traj.v)]) / ctrl.energy_range
    band = ctrl.band
    # Phi(Et) = kmax dE band log cosh(x / band) / tanh(1 / band)
    Phi = ctrl.kmax * ctrl.energy_range * band * np.log(np.cosh(x / band)) / np.tanh(1 / band)
    V = Phi + 0.5 * np.sum(traj.v[:, a] ** 2, axis=1) + ctrl.kp * w0**2 * np.sum(
        1 - np.cos(traj.q[:, a] - ctrl.goal[a]), axis=1)
    rate = np.gradient(V, traj.t)
    expected = -ctrl.kv * w0 * np.sum(traj.v[:, a] ** 2, axis=1)
    assert np.max(np.abs(rate - expected)[5:-5]) < 1e-3 * (1 + np.max(np.abs(expected)))
    assert np.all(np.diff(V) <= 1e-9 * np.max(V))


def test_rho_must_keep_the_solve_definite(acrobot):
    with pytest.raises(ua.InputError, match="rho"):
        ua.EnergyPFL(acrobot, rho=1.0)


def test_scaling_into_the_box_keeps_the_direction():
    tau, peak = np.array([3.0, -12.0]), np.zeros(2)
    assert scale_into_box(tau, np.array([6.0, 6.0]), peak)
    np.testing.assert_allclose(tau, [1.5, -6.0])
    np.testing.assert_allclose(peak, [3.0, 12.0])


def test_carry_handover_is_continuous(acrobot):
    """With handover='carry' the torque applied at the switch is the last
    swing-up torque, and the carried difference then decays."""
    ctrl = ua.swing_up(acrobot, method="collocated", handover="carry")
    assert ctrl.handover == "carry"
    traj = ua.simulate(acrobot, ctrl, acrobot.hanging_configuration(), np.zeros(2), duration=12.0, dt=1e-3)
    switch = np.flatnonzero(traj.mode[1:] != traj.mode[:-1])
    assert switch.size, "no hand-over to test"
    k = switch[0] + 1
    np.testing.assert_allclose(traj.tau[k], traj.tau[k - 1], atol=1e-9)
    carried = traj.tau[k:k + 2000] - np.array([ctrl.balance.law(0.0, q, v) for q, v in
                                               zip(traj.q[k:k + 2000], traj.v[k:k + 2000])])
    assert np.abs(carried[-1]).max() < 1e-3 * max(1.0, np.abs(carried[0]).max())


@pytest.mark.slow
def test_energy_recipe_swings_up_the_small_acrobot_under_its_limit(tmp_path):
    system = ua.load(small_acrobot_urdf(tmp_path / "small.urdf"), gravity=9.8)
    ctrl = ua.swing_up(system, method="energy", torque_limit=6.0)
    traj = ua.simulate(system, ctrl, system.hanging_configuration(), np.zeros(2), duration=20.0, dt=1e-3)
    result = ua.evaluate_swing_up(system, traj)
    assert result.success, str(result)
    assert np.abs(traj.tau).max() <= 6.0 + 1e-12
    switch = np.flatnonzero(traj.mode[1:] != traj.mode[:-1])[0] + 1
    assert np.abs(np.diff(traj.tau[switch - 5:switch + 5], axis=0)).max() < 0.6
