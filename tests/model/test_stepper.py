"""RK4Stepper: the compiled RK4 step against the Python one on Pinocchio's
ABA, on every bundled model, a damped branching tree with prismatic and
continuous joints, and RealAIGym's plant; and the Python fallback."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pinocchio as pin
import pytest

import underact as ua
from underact.exceptions import InputError
from underact.model.integration import RK4Stepper, rk4_step
from underact.studies.perturbations import Plant
from underact.studies.realaigym import DoublePendulumParameters, DoublePendulumPlant

TOLERANCE = 1e-12


def python_steps(system, q, v, tau, h, substeps):
    stages = tuple(np.empty(system.n) for _ in range(6))
    for _ in range(substeps):
        q, v, finite = rk4_step(system, q, v, tau, h, stages)
    return q, v, finite


def cart_with_two_poles() -> ua.System:
    """A prismatic cart carrying a revolute pole and a continuous one side
    by side (a branching tree), with damping and armature."""
    model = pin.Model()
    cart = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "cart")
    model.appendBodyToJoint(cart, pin.Inertia.FromBox(2.0, 0.3, 0.2, 0.1), pin.SE3.Identity())
    for name, joint, side in (("left", pin.JointModelRY(), -0.1), ("right", pin.JointModelRUBY(), 0.1)):
        pole = model.addJoint(cart, joint, pin.SE3(np.eye(3), np.array([0.0, side, 0.0])), name)
        model.appendBodyToJoint(pole, pin.Inertia.FromCylinder(0.4, 0.02, 0.6),
                                pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])))
    model.damping = np.array([0.3, 0.05, 0.1])
    model.armature = np.array([0.0, 0.01, 0.0])
    return ua.System.from_pinocchio(model, passive=["left", "right"])


def random_state(system, rng):
    return rng.uniform(-2.0, 2.0, system.n), rng.normal(size=system.n), rng.normal(size=system.n_active)


@pytest.mark.parametrize("name", ua.models.names())
def test_the_compiled_step_is_the_python_step_on_every_bundled_model(name, rng):
    system = ua.load(ua.models.path(name))
    stepper = RK4Stepper(system)
    assert stepper.compiled
    for _ in range(5):
        q, v, tau = random_state(system, rng)
        expected = python_steps(system, q, v, tau, 1e-3, 1)
        q_next, v_next, finite = stepper.step(q, v, tau, 1e-3)
        np.testing.assert_allclose(q_next, expected[0], rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(v_next, expected[1], rtol=0, atol=TOLERANCE * 100)
        assert finite
        assert q_next is not q and v_next is not v


def test_substeps_damping_prismatic_and_continuous_joints_on_a_tree(rng):
    system = cart_with_two_poles()
    stepper = RK4Stepper(system)
    q, v, tau = random_state(system, rng)
    expected = python_steps(system, q, v, tau, 2e-3, 3)
    q_next, v_next, _ = stepper.step(q, v, tau, 2e-3, substeps=3)
    np.testing.assert_allclose(q_next, expected[0], rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(v_next, expected[1], rtol=0, atol=TOLERANCE * 100)


@pytest.mark.parametrize("robot", ["acrobot", "pendubot"])
def test_realaigym_plant_compiles_its_own_equations(robot, rng):
    nominal = ua.load(ua.models.path(f"realaigym_{robot}"))
    parameters = DoublePendulumParameters.of(nominal)
    for parameter, value in (("cf1", 0.15), ("b2", -0.05), ("Ir", 1e-4), ("I2", 0.8)):
        plant = DoublePendulumPlant(nominal, parameters.edited(parameter, value))
        stepper = RK4Stepper(plant)
        assert stepper.compiled
        q, v, tau = random_state(plant, rng)
        expected = python_steps(plant, q, v, tau, 2e-3, 2)
        q_next, v_next, _ = stepper.step(q, v, tau, 2e-3, substeps=2)
        np.testing.assert_allclose(q_next, expected[0], rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(v_next, expected[1], rtol=0, atol=TOLERANCE * 100)


def test_a_plant_with_dynamics_of_its_own_steps_in_python(acrobot, rng):
    plant = Plant(acrobot.model, passive=list(acrobot.passive_joints), viscous=0.2, coulomb=0.1)
    stepper = RK4Stepper(plant)
    assert not stepper.compiled
    q, v, tau = random_state(plant, rng)
    expected = python_steps(plant, q, v, tau, 1e-3, 2)
    np.testing.assert_array_equal(stepper.step(q, v, tau, 1e-3, 2)[1], expected[1])
    # and the friction it adds is not the plain model's step
    assert not np.allclose(RK4Stepper(acrobot).step(q, v, tau, 1e-3, 2)[1], expected[1])


def test_a_non_finite_state_is_reported(acrobot):
    _, _, finite = RK4Stepper(acrobot).step(np.zeros(2), np.array([np.inf, 0.0]), np.zeros(1), 1e-3)
    assert not finite


def test_wrong_sizes_are_refused_before_the_unchecked_step(acrobot):
    stepper = RK4Stepper(acrobot)
    with pytest.raises(InputError, match=r"tau \(1,\), got \(2,\), \(2,\) and \(2,\)"):
        stepper.step(np.zeros(2), np.zeros(2), np.zeros(2), 1e-3)
    with pytest.raises(InputError, match="acrobot"):
        stepper.step(np.zeros(3), np.zeros(2), np.zeros(1), 1e-3)


def test_results_are_numpy_float_arrays_that_controllers_take_as_they_are(acrobot):
    q_next, v_next, _ = RK4Stepper(acrobot).step(np.zeros(2), np.ones(2), np.zeros(1), 1e-3)
    # numba's own arrays carry another float64 dtype instance, which the
    # controllers' fast check of their input sends through check_state
    assert q_next.dtype is np.dtype(float) and v_next.dtype is np.dtype(float)


def test_a_copy_and_a_pickle_build_a_working_stepper(acrobot, rng):
    stepper = RK4Stepper(acrobot)
    q, v, tau = random_state(acrobot, rng)
    expected = stepper.step(q, v, tau, 1e-3)
    for other in (copy.deepcopy(stepper), pickle.loads(pickle.dumps(stepper))):
        assert other.compiled and "compiled=True" in repr(other)
        np.testing.assert_array_equal(other.step(q, v, tau, 1e-3)[1], expected[1])
