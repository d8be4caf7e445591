"""Batched dynamics, controllers and simulation equal the single-state paths."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from support import URDF
from underact.model.batch import BatchDynamics
from underact.simulation.batch import control_batch, simulate_batch


@pytest.fixture(scope="module", params=["acrobot", "pendubot"])
def system(request, acrobot, pendubot):
    return {"acrobot": acrobot, "pendubot": pendubot}[request.param]


def random_batch(rng, N):
    return rng.uniform(-3, 3, (N, 2)), rng.uniform(-3, 3, (N, 2))


@pytest.mark.parametrize("N", [1, 2, 7])
def test_batched_dynamics_equal_single_state(system, rng, N):
    batch = BatchDynamics(system)
    Q, V = random_batch(rng, N)
    tau = rng.uniform(-2, 2, (N, 1))
    M, b = batch.terms(Q, V)
    bias, gravity = batch.bias(Q, V), batch.gravity(Q)
    accelerations = batch.accelerations(Q, V, tau)
    for i in range(N):
        d = system.dynamics(Q[i], V[i])
        np.testing.assert_allclose(M[i], d.M, atol=1e-10)
        np.testing.assert_allclose(b[i], d.h + d.phi, atol=1e-10)
        np.testing.assert_allclose(bias[i], d.h + d.phi, atol=1e-10)
        np.testing.assert_allclose(gravity[i], d.phi, atol=1e-10)
        np.testing.assert_allclose(accelerations[i], system.forward_dynamics(Q[i], V[i], tau[i]), atol=1e-10)


def controllers(system):
    yield ua.CollocatedPFL(system, ua.ArctanReference(system, alpha=1.0), kp=40, kd=9)
    yield ua.CollocatedPFL(system, ua.TimeReference(lambda t: (np.sin(t), np.cos(t), -np.sin(t)), 1),
                           outer_loop="tracking", torque_limit=5.0)
    yield ua.NonCollocatedPFL(system, kp=20, kd=5)
    yield ua.LQR(system, torque_limit=3.0)
    yield ua.swing_up(system)
    if system.passive_index[0] == 0:  # the recipe refuses a passive joint above the base
        yield ua.swing_up(system, method="noncollocated")  # HomoclinicReference given the batch's M


@pytest.mark.parametrize("N", [1, 5])
def test_batched_controllers_equal_single_state(system, rng, N):
    batch = BatchDynamics(system)
    Q, V = random_batch(rng, N)
    for controller in controllers(system):
        controller.reset()
        batched = control_batch(controller, 0.4, Q, V, batch)
        for i in range(N):
            controller.reset()
            np.testing.assert_allclose(controller(0.4, Q[i], V[i]), batched[i], atol=1e-10,
                                       err_msg=repr(controller))


def test_batched_simulation_equals_single_runs(acrobot, rng):
    Q0 = acrobot.hanging_configuration() + rng.uniform(-0.3, 0.3, (3, 2))
    V0 = rng.uniform(-0.5, 0.5, (3, 2))
    controller = ua.swing_up(acrobot)
    runs = simulate_batch(acrobot, controller, Q0, V0, duration=0.3, dt=1e-3, record_every=50)
    assert runs.q.shape == (7, 3, 2) and runs.t[-1] == pytest.approx(0.3)
    assert repr(runs) == "BatchTrajectory(3 runs x 7 samples, t = 0..0.3 s, n = 2)"
    for i in range(3):
        single = ua.simulate(acrobot, controller, Q0[i], V0[i], duration=0.3, dt=1e-3)
        np.testing.assert_allclose(runs.q[:, i], single.q[::50], atol=1e-10)
        np.testing.assert_allclose(runs.tau[:, i], single.tau[::50], atol=1e-10)
        np.testing.assert_allclose(runs.final_states()[0][i], single.q[-1], atol=1e-10)
        np.testing.assert_allclose(runs.final_states()[1][i], single.v[-1], atol=1e-10)


def test_batched_supervisor_switches_per_state(acrobot):
    controller = ua.swing_up(acrobot)
    goal = acrobot.upright_configuration()
    Q = np.array([goal + [0.01, 0.0], acrobot.hanging_configuration()])
    balancing = np.zeros(2, dtype=bool)
    tau = control_batch(controller, 0.0, Q, np.zeros((2, 2)), BatchDynamics(acrobot), balancing)
    assert balancing.tolist() == [True, False]
    np.testing.assert_allclose(tau[0], controller.balance(0.0, Q[0], np.zeros(2)), atol=1e-12)


def test_batched_input_errors(acrobot):
    batch = BatchDynamics(acrobot)
    with pytest.raises(ua.InputError, match=r"\(N, 2\).*Q \(3, 3\)"):
        batch.check_states(np.zeros((3, 3)), np.zeros((3, 3)))

    class Custom(ua.Controller):
        def compute(self, t, q, v):
            return np.zeros(1)

    with pytest.raises(ua.InputError, match="Custom has no batched law"):
        control_batch(Custom(acrobot), 0.0, np.zeros((2, 2)), np.zeros((2, 2)), batch)
    for call in (lambda f: control_batch(f, 0.0, np.zeros((2, 2)), np.zeros((2, 2)), batch),
                 lambda f: simulate_batch(acrobot, f, np.zeros((2, 2)), np.zeros((2, 2)), duration=0.01)):
        with pytest.raises(ua.InputError, match="needs an underact Controller"):
            call(lambda t, q, v: np.zeros(1))
    # the compiled laws index without bounds checks: wrong shapes never reach them
    for controller in (ua.LQR(acrobot), ua.CollocatedPFL(acrobot)):
        with pytest.raises(ua.InputError, match=r"\(N, 2\).*Q \(4, 1\)"):
            control_batch(controller, 0.0, np.zeros((4, 1)), np.zeros((4, 1)), batch)
    gymnast = ua.load(URDF / "gymnast.urdf")
    with pytest.raises(ua.InputError, match=r"LQR was built for .*gymnast.urdf \(n = 3, .*acrobot.urdf has n = 2"):
        control_batch(ua.LQR(gymnast), 0.0, np.zeros((4, 2)), np.zeros((4, 2)), batch)
    with pytest.raises(ua.InputError, match="built for .*gymnast.urdf.*n = 3"):
        simulate_batch(acrobot, ua.LQR(gymnast), np.zeros((4, 2)), np.zeros((4, 2)), duration=0.01)
    for balancing in (np.zeros(3, dtype=bool), [False] * 4):  # one mode per state, updated in place
        with pytest.raises(ua.InputError, match=r"balancing must be a bool array of one mode per state \(4,\)"):
            control_batch(ua.swing_up(acrobot), 0.0, np.zeros((4, 2)), np.zeros((4, 2)), batch, balancing)
    # the step arguments are checked as simulate checks them
    for kwargs, message in ((dict(duration=0.0105), "whole number"),
                            (dict(duration="long"), "duration must be a number"),
                            (dict(dt=-1e-3), "dt must be positive"),
                            (dict(record_every=0), "record_every must be a positive integer"),
                            (dict(threads=0), "threads must be a positive integer")):
        with pytest.raises(ua.InputError, match=message):
            simulate_batch(acrobot, ua.LQR(acrobot), np.zeros((4, 2)), np.zeros((4, 2)), **{"duration": 0.01, **kwargs})


def test_batched_paths_on_a_damped_chain_with_a_split_partition(rng):
    """Active joints 0 and 2 around a passive joint 1: the fancy-indexed
    blocks, and damping in the batched bias and forward dynamics."""
    chain = ua.models.planar_chain([1.0, 0.8, 0.6], [0.5, 0.4, 0.3], passive=[1], damping=0.1)
    batch = BatchDynamics(chain)
    Q, V = rng.uniform(-3, 3, (4, 3)), rng.uniform(-2, 2, (4, 3))
    tau = rng.uniform(-1, 1, (4, 2))
    M, b = batch.terms(Q, V)
    accelerations = batch.accelerations(Q, V, tau)
    controllers = [ua.CollocatedPFL(chain, ua.ArctanReference(chain, alpha=[0.5, 1.0])),
                   ua.NonCollocatedPFL(chain, posture=[0.0, 0.0], check_coupling=False), ua.LQR(chain)]
    batched = [control_batch(c, 0.2, Q, V, batch) for c in controllers]
    for i in range(4):
        d = chain.dynamics(Q[i], V[i])
        np.testing.assert_allclose(M[i], d.M, atol=1e-10)
        np.testing.assert_allclose(b[i], d.h + d.phi, atol=1e-10)
        np.testing.assert_allclose(accelerations[i], chain.forward_dynamics(Q[i], V[i], tau[i]), atol=1e-10)
        for controller, result in zip(controllers, batched):
            np.testing.assert_allclose(controller(0.2, Q[i], V[i]), result[i], atol=1e-9, err_msg=repr(controller))
