"""Loading URDFs and the passive/active annotation convention (design.md),
with every refusal checked for its error type and the culprit it names."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import underact as ua
from support import URDF
from underact.model.resources import example_robot_data_share, example_robot_data_urdf

ERD_SHARE = example_robot_data_share()
DOUBLE_PENDULUM = example_robot_data_urdf("double_pendulum")

LINK = """
  <link name="{name}"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>"""


def two_link_urdf(tmp_path, joint_type="continuous", extra="", name="test.urdf", first_type=None) -> Path:
    limit = '<limit lower="-3" upper="3" effort="10" velocity="10"/>'
    first = first_type or joint_type
    text = f"""<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>{LINK.format(name="a")}{LINK.format(name="b")}
  <joint name="j1" type="{first}"><parent link="base"/><child link="a"/>
    <axis xyz="0 -1 0"/>{limit}</joint>
  <joint name="j2" type="{joint_type}"><parent link="a"/><child link="b"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/>{limit}</joint>
  {extra}
</robot>"""
    path = tmp_path / name
    path.write_text(text)
    return path


TRANSMISSION_J2 = """<transmission name="t"><type>transmission_interface/SimpleTransmission</type>
  <joint name="j2"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  <actuator name="m"/></transmission>"""


def test_acrobot_partition_from_transmission(acrobot):
    assert acrobot.passive_joints == ("shoulder",) and acrobot.active_joints == ("elbow",)
    assert acrobot.passive_index.tolist() == [0] and acrobot.active_index.tolist() == [1]
    assert (acrobot.n, acrobot.n_passive, acrobot.n_active) == (2, 1, 1)
    assert "passive=['shoulder']" in repr(acrobot)


def test_pendubot_partition_from_transmission(pendubot):
    assert pendubot.passive_joints == ("elbow",) and pendubot.active_joints == ("shoulder",)
    assert pendubot.passive_index.tolist() == [1] and pendubot.active_index.tolist() == [0]


def test_ros2_control_effort_interface_marks_active(tmp_path):
    block = """<ros2_control name="hw" type="system">
      <joint name="j1"><command_interface name="position"/></joint>
      <joint name="j2"><command_interface name="effort"/><state_interface name="position"/></joint>
    </ros2_control>"""
    system = ua.load(two_link_urdf(tmp_path, extra=block))
    assert system.active_joints == ("j2",) and system.passive_joints == ("j1",)


def test_drake_style_transmission(tmp_path):
    block = '<transmission type="SimpleTransmission" name="t"><actuator name="m"/><joint name="j1"/></transmission>'
    system = ua.load(two_link_urdf(tmp_path, extra=block))
    assert system.active_joints == ("j1",)


def test_overrides_win_over_file(acrobot):
    swapped = ua.load(URDF / "acrobot.urdf", passive=["elbow"])
    assert swapped.active_joints == ("shoulder",)
    same = ua.load(URDF / "acrobot.urdf", active=["shoulder"], passive=["elbow"])
    assert same.passive_joints == ("elbow",)


def test_double_pendulum_needs_passive_and_matches_aba():
    with pytest.raises(ua.AnnotationError, match="no active joint") as err:
        ua.load(DOUBLE_PENDULUM)
    assert "double_pendulum.urdf" in str(err.value) and "passive=" in str(err.value)
    system = ua.load(DOUBLE_PENDULUM, passive=["joint1"], package_dirs=[ERD_SHARE])
    assert system.active_joints == ("joint2",)
    np.testing.assert_allclose(system.damping, [0.05, 0.05])
    model = pin.buildModelFromUrdf(str(DOUBLE_PENDULUM))
    data = model.createData()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q, v, tau = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 1)
        expected = pin.aba(model, data, q, v, np.array([0.0, tau[0]]) - 0.05 * v)
        np.testing.assert_allclose(system.forward_dynamics(q, v, tau), expected, atol=1e-9)


def test_continuous_joints_are_angles(acrobot):
    assert acrobot.model.nq == 4 and acrobot.n == 2
    assert [j.kind for j in acrobot.joints] == ["continuous", "continuous"]
    q = np.array([0.7, -2.0])
    np.testing.assert_allclose(acrobot.from_pinocchio_configuration(acrobot.to_pinocchio(q)), q)


def test_revolute_limits_and_prismatic(tmp_path):
    system = ua.load(two_link_urdf(tmp_path, joint_type="prismatic", first_type="revolute", extra=TRANSMISSION_J2))
    assert [j.kind for j in system.joints] == ["revolute", "prismatic"]
    assert system.joints[0].lower == -3 and system.joints[0].upper == 3
    assert system.is_angle.tolist() == [True, False]


def test_from_pinocchio():
    model = pin.buildModelFromUrdf(str(URDF / "acrobot.urdf"))
    system = ua.System.from_pinocchio(model, passive=["shoulder"])
    assert system.active_joints == ("elbow",) and system.gravity == pytest.approx(9.81)
    with pytest.raises(ua.AnnotationError, match="passive="):
        ua.System.from_pinocchio(model)


def test_limits_that_leave_no_range_are_refused_and_none_is_unbounded(tmp_path):
    """URDF's 0..0 means no limits were given; equal nonzero or inverted
    limits (set on a Pinocchio model) lock the joint: refused, named."""
    model = pin.buildModelFromUrdf(str(two_link_urdf(tmp_path, joint_type="revolute", first_type="revolute")))
    for lower, upper, unbounded in ((0.0, 0.0, True), (1.0, 1.0, False), (1.0, -1.0, False)):
        model.lowerPositionLimit[1], model.upperPositionLimit[1] = lower, upper
        if unbounded:
            joint = ua.System.from_pinocchio(model, passive=["j1"]).joints[1]
            assert (joint.lower, joint.upper) == (-np.inf, np.inf)
            continue
        with pytest.raises(ua.ModelError, match=rf"joint 'j2' has position limits {lower:g} \.\. {upper:g}, no range"):
            ua.System.from_pinocchio(model, passive=["j1"])


# -- refusals -----------------------------------------------------------------


def test_missing_file(tmp_path):
    path = tmp_path / "nowhere.urdf"
    with pytest.raises(ua.ModelError, match="not found") as err:
        ua.load(path)
    assert str(path) in str(err.value)


def test_malformed_xml(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ua.ModelError, match="malformed") as err:
        ua.load(path)
    assert "broken.urdf" in str(err.value)


def test_not_a_robot(tmp_path):
    path = tmp_path / "other.urdf"
    path.write_text("<sdf/>")
    with pytest.raises(ua.ModelError, match="<sdf>"):
        ua.load(path)


@pytest.mark.parametrize("override", ["passive", "active"])
def test_unknown_joint_name(override):
    with pytest.raises(ua.AnnotationError) as err:
        ua.load(URDF / "acrobot.urdf", **{override: ["knee"]})
    message = str(err.value)
    assert "'knee'" in message and "acrobot.urdf" in message and f"{override}=" in message


def test_transmission_naming_a_missing_joint(tmp_path):
    extra = TRANSMISSION_J2.replace('name="j2"', 'name="wrist"')
    with pytest.raises(ua.AnnotationError, match="'wrist'.*transmission"):
        ua.load(two_link_urdf(tmp_path, extra=extra))


def test_fixed_joint_is_not_movable(tmp_path):
    path = two_link_urdf(tmp_path, extra=TRANSMISSION_J2, first_type="fixed")
    with pytest.raises(ua.AnnotationError, match="'j1'.*not a movable joint"):
        ua.load(path, passive=["j1"])


def test_no_passive_joint():
    with pytest.raises(ua.AnnotationError, match="no passive joint") as err:
        ua.load(URDF / "acrobot.urdf", active=["shoulder", "elbow"])
    assert "fully actuated" in str(err.value)


def test_no_active_joint():
    with pytest.raises(ua.AnnotationError, match="no active joint"):
        ua.load(URDF / "acrobot.urdf", passive=["shoulder", "elbow"])


def test_passive_and_active_disagree():
    with pytest.raises(ua.AnnotationError, match="disagree.*'elbow'"):
        ua.load(URDF / "acrobot.urdf", passive=["shoulder", "elbow"], active=["elbow"])
    with pytest.raises(ua.AnnotationError, match="disagree.*neither"):
        ua.load(URDF / "acrobot.urdf", passive=[], active=[])


@pytest.mark.parametrize("joint_type", ["floating", "planar"])
def test_unsupported_joint_type(tmp_path, joint_type):
    path = two_link_urdf(tmp_path, extra=TRANSMISSION_J2, first_type=joint_type)
    with pytest.raises(ua.ModelError) as err:
        ua.load(path)
    message = str(err.value)
    assert "'j1'" in message and "unsupported" in message and "test.urdf" in message


def test_bad_gravity():
    with pytest.raises(ua.InputError, match="gravity"):
        ua.load(URDF / "acrobot.urdf", gravity=-1)


def test_bad_state_shapes(acrobot):
    with pytest.raises(ua.InputError, match=r"q has shape \(3,\), expected \(2,\)"):
        acrobot.dynamics([0, 0, 0], [0, 0])
    with pytest.raises(ua.InputError, match="tau has shape.*'elbow'"):
        acrobot.forward_dynamics([0, 0], [0, 0], [1.0, 2.0])
    with pytest.raises(ua.InputError, match="not finite"):
        acrobot.energy([np.nan, 0], [0, 0])


def test_system_survives_pickling(acrobot, rng):
    """Process pools and Dask ship Systems by pickle: the copy computes the same dynamics."""
    import pickle

    copy = pickle.loads(pickle.dumps(acrobot))
    for _ in range(5):
        q, v, tau = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-1, 1, 1)
        np.testing.assert_allclose(copy.forward_dynamics(q, v, tau), acrobot.forward_dynamics(q, v, tau), atol=1e-12)
        np.testing.assert_allclose(copy.dynamics(q, v).M, acrobot.dynamics(q, v).M, atol=1e-12)
    assert copy.passive_joints == acrobot.passive_joints and copy.gravity == acrobot.gravity


def test_mimic_joint_is_refused(tmp_path):
    extra = TRANSMISSION_J2
    path = two_link_urdf(tmp_path, extra=extra)
    joint = '<origin xyz="1 0 0"/><axis xyz="0 -1 0"/>'
    path.write_text(path.read_text().replace(joint, joint + '<mimic joint="j1" multiplier="2"/>'))
    with pytest.raises(ua.ModelError, match="'j2' is a mimic joint") as err:
        ua.load(path)
    assert "test.urdf" in str(err.value)


def test_missing_velocity_and_complex_state_are_refused(acrobot):
    with pytest.raises(ua.InputError, match="v must be a vector of 2 real numbers"):
        acrobot.dynamics([0.0, 0.0], None)
    with pytest.raises(ua.InputError, match="q must be a vector of 2 real numbers"):
        acrobot.potential_energy(np.array([1j, 0.0]))


def test_override_ignores_a_stale_transmission(tmp_path):
    path = two_link_urdf(tmp_path, extra=TRANSMISSION_J2.replace('name="j2"', 'name="wrist"'))
    assert ua.load(path, passive=["j1"]).active_joints == ("j2",)
    with pytest.raises(ua.ModelError, match="str or Path"):
        ua.load(None)


@pytest.mark.parametrize("edit, message", [
    (('<mass value="1.0"/>', '<mass value="-1.0"/>'), r"link 'link1': <mass value=...> must not be negative"),
    (('<mass value="1.0"/>\n      <inertia ixx="0.01" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"/>',
      '<mass value="0.0"/>\n      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'),
     r"M\(q\) is singular or indefinite at every configuration tried: joint\(s\) \['elbow'\] move no mass "
     r"or inertia \(link\(s\) \['link2'\]\)"),
    # its square (a singular value's, an energy) would overflow: a bare OverflowError from the coupling check
    (('<mass value="1.0"/>', '<mass value="1e300"/>'),
     r"M\(q\) has entries of 2.5e\+299 \(kg, m\): too large .* SI units"),
])
def test_physically_impossible_inertias_are_refused(tmp_path, edit, message):
    """An indefinite or singular M would give silently wrong dynamics."""
    text = (URDF / "acrobot.urdf").read_text()
    edited = text.replace(*edit, 1)
    assert edited != text
    path = tmp_path / "bad_inertia.urdf"
    path.write_text(edited)
    with pytest.raises(ua.ModelError, match=message):
        ua.load(path)


def test_wrong_kinds_of_load_argument_are_refused(tmp_path, acrobot):
    with pytest.raises(ua.AnnotationError, match="passive= must be a joint name or a list of them, got 5"):
        ua.load(URDF / "acrobot.urdf", passive=5)
    with pytest.raises(ua.ModelError, match="package_dirs must be a folder or a list of folders"):
        ua.load(URDF / "acrobot.urdf", package_dirs=5)
    with pytest.raises(ua.ModelError, match="from_pinocchio needs a pinocchio.Model"):
        ua.System.from_pinocchio("acrobot", passive=["shoulder"])
    fixed = tmp_path / "fixed.urdf"
    fixed.write_text('<robot name="r"><link name="a"/><link name="b"/>'
                     '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(ua.ModelError, match="fixed.urdf: the model has no movable joints"):
        ua.load(fixed)


def test_overflowing_dynamics_are_an_error_not_nan(acrobot):
    with pytest.raises(ua.SimulationError, match="accelerations are not finite at q = \\[0.0, 0.0\\]"):
        acrobot.forward_dynamics([0.0, 0.0], [1e200, 1e200], [0.0])


@pytest.mark.parametrize("tensor", [
    # a rod along x at 60 degrees in the plane, rounded to 3 digits: its
    # near-zero principal inertia becomes -3.9e-5 (files like this exist)
    'ixx="0.0208" ixy="-0.0361" ixz="0" iyy="0.0625" iyz="0" izz="0.0833"',
    'ixx="0.01" ixy="0" ixz="0" iyy="-0.2" iyz="0" izz="0.2"',  # plainly wrong, M still definite
])
def test_an_impossible_but_computable_inertia_loads_with_a_warning(tmp_path, tensor):
    text = (URDF / "acrobot.urdf").read_text().replace(
        'ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"', tensor, 1)
    path = tmp_path / "rounded.urdf"
    path.write_text(text)
    with pytest.warns(ua.UnderactWarning, match=r"link 'link1' has an inertia tensor that is not positive semi"):
        system = ua.load(path)
    assert np.all(np.linalg.eigvalsh(system.dynamics([0.3, -1.0], [0.0, 0.0]).M) > 0)


SPHERICAL_PENDULUM = """<?xml version="1.0"?>
<robot name="spherical">
  <link name="base"/>
  <link name="yoke"><inertial><mass value="0.0"/>
    <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="bob"><inertial><origin xyz="0 0 -1"/><mass value="1.0"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0"/></inertial></link>
  <joint name="yaw" type="continuous"><parent link="base"/><child link="yoke"/><axis xyz="0 0 1"/></joint>
  <joint name="pitch" type="continuous"><parent link="yoke"/><child link="bob"/><axis xyz="0 1 0"/></joint>
  <transmission name="t"><type>transmission_interface/SimpleTransmission</type>
    <joint name="pitch"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="m"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
</robot>
"""


def test_a_mass_matrix_singular_at_one_configuration_only_loads(tmp_path):
    """The bob hangs on the yaw axis at q = 0, so M is singular there, and
    regular once it swings out: a valid model (it loaded before the checks)."""
    path = tmp_path / "spherical.urdf"
    path.write_text(SPHERICAL_PENDULUM)
    system = ua.load(path)
    assert np.linalg.eigvalsh(system.dynamics([0.0, 0.0], [0.0, 0.0]).M)[0] < 1e-9
    assert np.linalg.eigvalsh(system.dynamics([0.0, 0.5], [0.0, 0.0]).M)[0] > 0.2


# -- third-party URDFs as they are published ----------------------------------

#: A double pendulum written as dfki's RealAIGym files are: a fixed joint from a
#: ``world`` link the file never defines (Drake's implicit world), meshes at
#: relative paths, a massless fixed link, <dynamics friction>, and an old-style
#: transmission with a ``type`` attribute and no hardwareInterface.
PUBLISHED = """<robot name="published">
  <joint name="base_weld" type="fixed"><parent link="world"/><child link="base_link"/></joint>
  <link name="base_link">
    <inertial><origin xyz="-0.02 0 -0.02" rpy="0 0 0"/><mass value="1.08"/>
      <inertia ixx="0.005" ixy="0" ixz="-0.0004" iyy="0.0018" iyz="0" izz="0.005"/></inertial>
    <visual><geometry><mesh filename="./meshes/base_link.obj"/></geometry></visual>
  </link>
  <link name="Link1">
    <inertial><origin xyz="0 0 -0.2"/><mass value="0.52"/>
      <inertia ixx="0.011" ixy="0.0" ixz="0.0" iyy="0.011" iyz="0.0" izz="0.011"/></inertial>
    <visual><geometry><mesh filename="./meshes/Link1.obj"/></geometry></visual>
  </link>
  <joint name="Joint1" type="revolute">
    <origin xyz="0.0342 0 0" rpy="0 0 0"/><parent link="base_link"/><child link="Link1"/><axis xyz="1 0 0"/>
    <limit lower="-3.1415926" upper="3.1415926" effort="10.0" velocity="20"/>
    <dynamics damping="0.001" friction="0.16"/>
  </joint>
  <link name="Link2">
    <inertial><origin xyz="0 0 0.2557"/><mass value="0.63"/>
      <inertia ixx="0.01" ixy="0.0" ixz="0.0" iyy="0.01" iyz="0.0" izz="0.01"/></inertial>
    <visual><geometry><mesh filename="./meshes/Link2.obj"/></geometry></visual>
  </link>
  <joint name="Joint2" type="revolute">
    <origin xyz="0.0522 0 -0.2" rpy="-3.1416 0 0"/><parent link="Link1"/><child link="Link2"/><axis xyz="1 0 0"/>
    <limit lower="-3.1415926" upper="3.1415926" effort="10.0" velocity="20"/>
    <dynamics damping="0.001" friction="0.12"/>
  </joint>
  <link name="Weight">
    <inertial><origin xyz="0.01 0 0"/><mass value="0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/></inertial>
  </link>
  <joint name="Weight" type="fixed"><origin xyz="0.0 0 0.0" rpy="0 0 0"/><parent link="Link2"/>
    <child link="Weight"/><axis xyz="0 0 0"/></joint>
  <transmission type="SimpleTransmission" name="elbow_trans">
    <actuator name="Joint2"/><joint name="Joint2"/><mechanicalReduction>1</mechanicalReduction>
  </transmission>
</robot>"""


def test_a_published_urdf_with_an_implicit_world_loads_as_drake_reads_it(tmp_path, rng, capfd):
    published = tmp_path / "published.urdf"
    published.write_text(PUBLISHED)
    explicit = tmp_path / "explicit.urdf"
    explicit.write_text(PUBLISHED.replace('<robot name="published">', '<robot name="published"><link name="world"/>'))
    system = ua.load(published, gravity=9.81)
    assert system.passive_joints == ("Joint1",) and system.active_joints == ("Joint2",)
    assert [joint.friction for joint in system.joints] == [0.16, 0.12]
    assert [joint.damping for joint in system.joints] == [0.001, 0.001]
    assert capfd.readouterr().err == ""  # urdfdom's complaints never reach the user
    reference = ua.load(explicit, gravity=9.81)
    for q, v in zip(rng.uniform(-3, 3, (5, 2)), rng.uniform(-3, 3, (5, 2))):
        ours, theirs = system.dynamics(q, v), reference.dynamics(q, v)
        for term in ("M", "h", "phi"):
            np.testing.assert_array_equal(getattr(ours, term), getattr(theirs, term))


def test_relative_mesh_paths_resolve_against_the_urdf_folder(tmp_path):
    from underact.model.urdf import read_urdf, resolve_meshes

    (tmp_path / "robot" / "meshes").mkdir(parents=True)
    for name in ("base_link", "Link1"):
        (tmp_path / "robot" / "meshes" / f"{name}.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    path = tmp_path / "robot" / "published.urdf"
    path.write_text(PUBLISHED)
    report = resolve_meshes(read_urdf(path), [])
    assert report.missing == (("Link2", str(tmp_path / "robot" / "meshes" / "Link2.obj")),)
    assert str(tmp_path / "robot" / "meshes" / "Link1.obj") in report.text and report.outside == ()


def test_urdfdom_errors_are_ours_naming_the_file(tmp_path, capfd):
    broken = tmp_path / "cyclic.urdf"
    broken.write_text(PUBLISHED.replace('<parent link="Link1"/><child link="Link2"/>',
                                        '<parent link="Link1"/><child link="base_link"/>'))
    with pytest.raises(ua.ModelError, match="cyclic.urdf"):
        ua.load(broken)
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("name", ["cartpole", "../acrobot", "../../../../etc/hostname", "", 3])
def test_a_bundled_model_is_found_by_its_name_only(name):
    """models.path takes a name of the bundle, never a path out of it."""
    with pytest.raises(ua.ModelError, match=f"no bundled model {name!r}; bundled: acrobot, gymnast"):
        ua.models.path(name)
    assert ua.models.path("acrobot").parent == ua.models.path("gymnast").parent


def test_without_gravity_no_configuration_is_upright(tmp_path, capsys):
    """Every configuration is an equilibrium at g = 0: the search would
    return wherever it started, so it refuses, and `info` says so."""
    from underact.apps.cli import main

    weightless = ua.load(URDF / "acrobot.urdf", gravity=0.0)
    for find in (weightless.upright_configuration, weightless.hanging_configuration):
        with pytest.raises(ua.ModelError, match="without gravity no configuration is upright or hanging"):
            find()
    assert main(["info", str(URDF / "acrobot.urdf"), "--gravity", "0"]) == 0
    assert "upright configuration: none (" in capsys.readouterr().out
    # the natural scales, which LQR and planning take, fall back to 1 m and 1 m/s^2 as before
    from underact.model.scales import characteristic_length, torque_scale

    assert characteristic_length(weightless) == 1.0
    assert torque_scale(weightless) == pytest.approx(sum(inertia.mass for inertia in weightless.model.inertias[1:]))
