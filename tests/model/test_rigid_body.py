"""The compiled rigid-body kernels against Pinocchio: random trees (hypothesis)
and every model the tests load; the planar kernels on random planar trees
and on the models that move in one plane; the two-link closed form on
random planar chains of two revolute joints and on the two-joint models."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import underact as ua
from support import URDF
from underact._kernels import dynamics, planar, two_link
from underact._kernels import rigid_body as rb
from underact.exceptions import ModelError
from underact.model.resources import example_robot_data_urdf
from underact.model.tree import PRISMATIC, REVOLUTE, kinematic_tree

TOLERANCE = 1e-10

JOINT_TYPES = ("RX", "RY", "RZ", "RevoluteUnaligned", "RUBX", "RUBY", "RUBZ", "RevoluteUnboundedUnaligned",
               "PX", "PY", "PZ", "PrismaticUnaligned")
PRISMATIC_TYPES = {"PX", "PY", "PZ", "PrismaticUnaligned"}


def continuous_unaligned_joint(axis: np.ndarray) -> pin.JointModel:
    """A JointModelRevoluteUnboundedUnaligned about ``axis`` (its Python
    constructor takes no axis: built by the URDF parser)."""
    x, y, z = (float(a) for a in axis)
    urdf = f"""<robot name="axis"><link name="a"/><link name="b"/>
      <joint name="j" type="continuous"><parent link="a"/><child link="b"/><axis xyz="{x!r} {y!r} {z!r}"/></joint>
    </robot>"""
    joint = pin.buildModelFromXML(urdf).joints[1]
    assert joint.shortname() == "JointModelRevoluteUnboundedUnaligned"
    return joint


def unit_vector(rng: np.random.Generator) -> np.ndarray:
    vector = rng.normal(size=3)
    return vector / np.linalg.norm(vector)


def joint_model(joint_type: str, rng: np.random.Generator) -> pin.JointModel:
    if "Unaligned" not in joint_type:
        return getattr(pin, f"JointModel{joint_type}")()
    axis = unit_vector(rng)
    if joint_type == "RevoluteUnboundedUnaligned":
        return continuous_unaligned_joint(axis)
    return getattr(pin, f"JointModel{joint_type}")(axis)


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    quaternion = rng.normal(size=4)
    return pin.Quaternion(*(quaternion / np.linalg.norm(quaternion))).matrix()


def random_inertia(rng: np.random.Generator) -> pin.Inertia:
    rotation = random_rotation(rng)
    principal = rng.uniform(0.01, 1.0, size=3)
    return pin.Inertia(rng.uniform(0.1, 5.0), rng.normal(scale=0.3, size=3), rotation @ np.diag(principal) @ rotation.T)


def build_model(parents: list[int], joint_types: list[str], rng: np.random.Generator) -> pin.Model:
    """Joint k + 1 with parent ``parents[k]``, random placement, inertia,
    sometimes a second body fixed to it, random armature, damping and gravity."""
    model = pin.Model()
    for k, (parent, joint_type) in enumerate(zip(parents, joint_types)):
        placement = pin.SE3(random_rotation(rng), rng.normal(scale=0.5, size=3))
        joint_id = model.addJoint(parent, joint_model(joint_type, rng), placement, f"joint{k}")
        model.appendBodyToJoint(joint_id, random_inertia(rng), pin.SE3.Identity())
        if rng.random() < 0.3:  # a second rigidly attached body, merged by Pinocchio
            model.appendBodyToJoint(joint_id, random_inertia(rng),
                                    pin.SE3(random_rotation(rng), rng.normal(scale=0.5, size=3)))
    model.armature = rng.uniform(0.0, 0.5, size=model.nv) * (rng.random(model.nv) < 0.7)
    model.damping = rng.uniform(0.0, 2.0, size=model.nv)
    model.gravity = pin.Motion(rng.normal(scale=5.0, size=3), np.zeros(3))
    return model


class Case(NamedTuple):
    model: pin.Model
    depth_first: bool
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray


@st.composite
def cases(draw: st.DrawFn) -> Case:
    """Chains and branching trees of 1 to 12 joints (numbered depth first or
    not), every joint type, random states."""
    n = draw(st.integers(1, 12))
    shape = draw(st.sampled_from(["chain", "depth-first tree", "any tree"]))
    parents: list[int] = []
    path: list[int] = []  # joints from the root to the last added one
    for k in range(n):
        if shape == "chain":
            parent = k
        elif shape == "depth-first tree":  # on the root-to-last path: subtrees stay contiguous
            parent = draw(st.sampled_from([0, *path]))
            path = [*path[: path.index(parent) + 1], k + 1] if parent else [k + 1]
        else:
            parent = draw(st.integers(0, k))
        parents.append(parent)
    joint_types = draw(st.lists(st.sampled_from(JOINT_TYPES), min_size=n, max_size=n))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    model = build_model(parents, joint_types, rng)
    prismatic = np.array([t in PRISMATIC_TYPES for t in joint_types])
    q = np.where(prismatic, rng.normal(size=n), rng.uniform(-4.0, 4.0, size=n))
    return Case(model, shape != "any tree", q, rng.normal(size=n), rng.normal(size=n), rng.normal(scale=5.0, size=n))


def pinocchio_configuration(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration of one real per joint: (cos, sin) for a continuous joint."""
    q_pin = np.empty(model.nq)
    for j in range(1, model.njoints):
        joint, value = model.joints[j], q[model.joints[j].idx_v]
        q_pin[joint.idx_q:joint.idx_q + joint.nq] = (np.cos(value), np.sin(value)) if joint.nq == 2 else value
    return q_pin


def reference_mass_matrix(model: pin.Model, data: pin.Data, q_pin: np.ndarray) -> np.ndarray:
    """M(q) from columns of pin.rnea: pin.crba assumes contiguous subtrees,
    which pin.Model.addJoint does not enforce."""
    zero = np.zeros(model.nv)
    gravity = pin.rnea(model, data, q_pin, zero, zero).copy()
    return np.column_stack([pin.rnea(model, data, q_pin, zero, e) - gravity for e in np.eye(model.nv)])


def assert_close(actual: np.ndarray, expected: np.ndarray) -> None:
    scale = max(1.0, float(np.abs(expected).max()))
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=TOLERANCE * scale)


def check_against_pinocchio(model: pin.Model, q, v, a, tau, depth_first: bool = True, kernels=rb) -> None:
    """Every entry point of the dynamics kernels on the model's RigidBody
    (``kernels`` rigid_body), its PlanarBody (planar) or its TwoLinkBody
    (two_link) against Pinocchio."""
    data = model.createData()
    q_pin = pinocchio_configuration(model, q)
    body = rb.rigid_body(kinematic_tree(model))
    ws = rb.workspace(body)
    if kernels is not rb:
        body = planar.planar_body(body)
        assert body is not None
    if kernels is two_link:
        body = two_link.two_link_body(body)
        assert body is not None
    n = model.nv
    out, mass = np.empty(n), np.empty((n, n))
    dynamics.mass_matrix(body, q, ws, mass)
    assert_close(mass, pin.crba(model, data, q_pin) if depth_first else reference_mass_matrix(model, data, q_pin))
    dynamics.nonlinear_effects(body, q, v, ws, out)
    assert_close(out, pin.nonLinearEffects(model, data, q_pin, v))
    dynamics.generalized_gravity(body, q, ws, out)
    assert_close(out, pin.computeGeneralizedGravity(model, data, q_pin))
    dynamics.rnea(body, q, v, a, ws, out)
    assert_close(out, pin.rnea(model, data, q_pin, v, a))
    dynamics.aba(body, q, v, tau, ws, out)
    assert_close(out, pin.aba(model, data, q_pin, v, tau))
    dynamics.damped_aba(body, q, v, tau, ws, out)  # underact's convention: the URDF's damping opposes v
    assert_close(out, pin.aba(model, data, q_pin, v, tau - model.damping * v))
    both = np.empty((n, n))
    potential = dynamics.mass_and_bias(body, q, v, ws, both, out)  # the controllers' one pass: M, h + phi, V
    assert_close(both, mass)
    assert_close(out, pin.nonLinearEffects(model, data, q_pin, v))
    np.testing.assert_allclose(potential, pin.computePotentialEnergy(model, data, q_pin),
                               rtol=0, atol=TOLERANCE * max(1.0, abs(data.potential_energy)))


@settings(max_examples=60, deadline=None)
@given(cases())
def test_kernels_equal_pinocchio_on_random_trees(case):
    check_against_pinocchio(case.model, case.q, case.v, case.a, case.tau, case.depth_first)


MODELS = [(URDF / f"{name}.urdf", None) for name in ua.models.names()] + [
    (example_robot_data_urdf("double_pendulum"), ["joint1"])]


@pytest.mark.parametrize("kernels", [rb, planar, two_link], ids=["spatial", "planar", "two-link"])
@pytest.mark.parametrize(("path", "passive"), MODELS, ids=lambda item: getattr(item, "stem", ""))
def test_kernels_equal_pinocchio_on_the_models_the_tests_load(path, passive, kernels):
    system = ua.load(path, passive=passive)
    assert system.rigid_body().parent.shape == (system.n,)
    # every model here moves in one plane; those of two joints are chains
    closed_form = system.n == 2
    assert isinstance(system.compiled_body(), two_link.TwoLinkBody if closed_form else planar.PlanarBody)
    if kernels is two_link and not closed_form:
        assert two_link.two_link_body(planar.planar_body(system.rigid_body())) is None
        return
    rng = np.random.default_rng(0)
    for _ in range(5):
        n = system.n
        check_against_pinocchio(system.model, rng.uniform(-4, 4, n), rng.normal(size=n), rng.normal(size=n),
                                rng.normal(size=n), kernels=kernels)


@pytest.mark.parametrize("kernels", [rb, planar], ids=["spatial", "planar"])
def test_planar_chain_of_32_links(kernels):
    system = ua.models.planar_chain([1.0] * 32, [0.5] * 32, passive=[0])
    rng = np.random.default_rng(1)
    check_against_pinocchio(system.model, rng.uniform(-4, 4, 32), rng.normal(size=32), rng.normal(size=32),
                            rng.normal(size=32), kernels=kernels)


def planar_joint(kind: str, world_axis: np.ndarray, world_rotation: np.ndarray) -> pin.JointModel:
    """A joint whose axis is ``world_axis`` once its frame has ``world_rotation``."""
    axis = world_rotation.T @ world_axis
    if kind == "revolute":
        return pin.JointModelRevoluteUnaligned(axis)
    if kind == "continuous":
        return continuous_unaligned_joint(axis)
    return pin.JointModelPrismaticUnaligned(axis)


PLANAR_SIZES, PLANAR_KINDS, CHAIN_OR_TREE = st.integers(1, 12), ("revolute", "continuous", "prismatic"), st.booleans()


@st.composite
def planar_cases(draw: st.DrawFn, sizes=PLANAR_SIZES, kinds_after_the_first=PLANAR_KINDS,
                 chains=CHAIN_OR_TREE) -> Case:
    """Trees of 1 to 12 joints (``sizes``) moving in a random plane, the
    first revolute, the others of ``kinds_after_the_first``, a chain or
    not (``chains``): random placements (any rotation), each revolute axis
    along the plane's normal or against it, each prismatic axis in the
    plane; inertias, levers and gravity with out-of-plane parts, which must
    not change the joint-space dynamics."""
    n = draw(sizes)
    chain = draw(chains)
    kinds = ["revolute", *draw(st.lists(st.sampled_from(kinds_after_the_first), min_size=n - 1, max_size=n - 1))]
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    normal = unit_vector(rng)
    model, world = pin.Model(), [np.eye(3)]
    for k, kind in enumerate(kinds):
        parent = k if chain else int(rng.integers(0, k + 1))
        placement = pin.SE3(random_rotation(rng), rng.normal(scale=0.5, size=3))
        rotation = world[parent] @ placement.rotation
        in_plane = np.cross(normal, unit_vector(rng))
        direction = in_plane / np.linalg.norm(in_plane) if kind == "prismatic" else rng.choice([-1.0, 1.0]) * normal
        joint_id = model.addJoint(parent, planar_joint(kind, direction, rotation), placement, f"joint{k}")
        model.appendBodyToJoint(joint_id, random_inertia(rng), pin.SE3.Identity())
        world.append(rotation)
    model.armature = rng.uniform(0.0, 0.5, size=n)
    model.damping = rng.uniform(0.0, 2.0, size=n)
    model.gravity = pin.Motion(rng.normal(scale=5.0, size=3), np.zeros(3))
    q = np.where(np.array(kinds) == "prismatic", rng.normal(size=n), rng.uniform(-4.0, 4.0, size=n))
    return Case(model, chain, q, rng.normal(size=n), rng.normal(size=n), rng.normal(scale=5.0, size=n))


@settings(max_examples=60, deadline=None)
@given(planar_cases())
def test_planar_kernels_equal_pinocchio_on_random_planar_trees(case):
    check_against_pinocchio(case.model, case.q, case.v, case.a, case.tau, case.depth_first, kernels=planar)


@settings(max_examples=60, deadline=None)
@given(planar_cases(st.just(2), ("revolute", "continuous"), st.just(True)))
def test_two_link_kernels_equal_pinocchio_on_random_planar_chains(case):
    check_against_pinocchio(case.model, case.q, case.v, case.a, case.tau, kernels=two_link)


def two_joint_body(elbow: pin.JointModel) -> rb.RigidBody:
    """A shoulder about y, then ``elbow`` 1 m below it."""
    model = pin.Model()
    model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "shoulder")
    model.addJoint(1, elbow, pin.SE3(np.eye(3), np.array([0.0, 0.0, -1.0])), "elbow")
    for joint in (1, 2):
        model.appendBodyToJoint(joint, random_inertia(np.random.default_rng(joint)), pin.SE3.Identity())
    return rb.rigid_body(kinematic_tree(model))


@pytest.mark.parametrize(("in_plane", "off_plane"), [
    (pin.JointModelRY(), pin.JointModelRevoluteUnaligned(np.array([1e-9, 1.0, 0.0]) / np.hypot(1e-9, 1.0))),
    (pin.JointModelPX(), pin.JointModelPrismaticUnaligned(np.array([1.0, 1e-9, 0.0]) / np.hypot(1e-9, 1.0)))],
    ids=["revolute", "prismatic"])
def test_a_tree_off_one_plane_by_1e9_has_no_planar_reduction(in_plane, off_plane):
    assert planar.planar_body(two_joint_body(in_plane)) is not None
    assert planar.planar_body(two_joint_body(off_plane)) is None


def test_only_a_chain_of_two_revolute_joints_has_a_closed_form():
    assert two_link.two_link_body(planar.planar_body(two_joint_body(pin.JointModelRY()))) is not None
    assert two_link.two_link_body(planar.planar_body(two_joint_body(pin.JointModelPX()))) is None
    branches = pin.Model()  # both joints on the base: a tree, not a chain
    for k in (1, 2):
        branches.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), f"branch{k}")
        branches.appendBodyToJoint(k, random_inertia(np.random.default_rng(k)), pin.SE3.Identity())
    assert two_link.two_link_body(planar.planar_body(rb.rigid_body(kinematic_tree(branches)))) is None
    three = ua.models.planar_chain([1.0] * 3, [0.5] * 3, passive=[0])
    assert two_link.two_link_body(planar.planar_body(three.rigid_body())) is None


def test_a_tree_of_prismatic_joints_only_has_no_planar_reduction():
    model = pin.Model()
    model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "rail")
    model.appendBodyToJoint(1, random_inertia(np.random.default_rng(0)), pin.SE3.Identity())
    assert planar.planar_body(rb.rigid_body(kinematic_tree(model))) is None


def test_axes_and_kinds_are_read_for_every_joint_type():
    axis = unit_vector(np.random.default_rng(1))
    model = pin.Model()
    joints = [pin.JointModelRY(), pin.JointModelRevoluteUnaligned(axis), continuous_unaligned_joint(axis),
              pin.JointModelPZ(), pin.JointModelPrismaticUnaligned(axis)]
    for k, joint in enumerate(joints):
        model.addJoint(k, joint, pin.SE3.Identity(), f"joint{k}")
    tree = kinematic_tree(model)
    np.testing.assert_array_equal(tree.kind, [REVOLUTE] * 3 + [PRISMATIC] * 2)
    np.testing.assert_allclose(tree.axis, [[0, 1, 0], axis, axis, [0, 0, 1], axis])


@pytest.mark.parametrize("joint", [pin.JointModelSpherical(), pin.JointModelPlanar()])
def test_a_joint_of_several_degrees_of_freedom_is_refused(joint):
    model = pin.Model()
    model.addJoint(0, pin.JointModelRX(), pin.SE3.Identity(), "shoulder")
    model.addJoint(1, joint, pin.SE3.Identity(), "wrist")
    with pytest.raises(ModelError, match="several degrees of freedom"):
        kinematic_tree(model)
