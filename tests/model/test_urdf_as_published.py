"""URDF files as others publish them (or half-write them): what urdfdom
would load as a different robot, silently, is refused naming the file and
the element; what it loads right loads unchanged."""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import underact as ua
from support import URDF
from underact.model.resources import example_robot_data_share, example_robot_data_urdf
from underact.model.urdf import UrdfDocument, build_model, read_urdf

#: The Acrobot: passive shoulder, the elbow driven through a <transmission>.
ACROBOT = (URDF / "acrobot.urdf").read_text()
LINK2_INERTIA = 'ixx="0.01" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"'
LINK2_MASS = '<mass value="1.0"/>\n      <inertia ixx="0.01" ixy="0" ixz="0" iyy="1.0"'
ELBOW = '<joint name="elbow" type="continuous">'
LIMITED_ELBOW = ELBOW.replace("continuous", "revolute") + '<limit lower="-1" upper="1" effort="{}" velocity="1"/>'
XACRO = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


def link2_mass(value):
    return LINK2_MASS.replace('value="1.0"', f'value="{value}"')


def written(tmp_path, text, name="published.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def edited(tmp_path, old, new, name="published.urdf"):
    assert ACROBOT.count(old) >= 1
    return written(tmp_path, ACROBOT.replace(old, new, 1), name)


def load_quietly(path, **kwargs):
    """ua.load with every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return ua.load(path, **kwargs)


def same_dynamics(system, reference):
    assert (system.passive_joints, system.active_joints) == (reference.passive_joints, reference.active_joints)
    for q in ([0.0, 0.0], [0.3, -1.2]):
        np.testing.assert_allclose(system.mass_matrix(np.array(q)), reference.mass_matrix(np.array(q)), atol=1e-12)


# -- an <inertial> urdfdom would drop ----------------------------------------------


@pytest.mark.parametrize("old, new, message", [
    (LINK2_INERTIA, 'ixx="0.01" iyy="1.0" izz="1.0"', r"link 'link2': <inertia> lacks ixy, ixz, iyz \(all of"),
    (LINK2_INERTIA, 'ixx="0.01" ixy="0" ixz="0" iyy="1.0" izz="1.0"', r"link 'link2': <inertia> lacks iyz \("),
    ('<inertia ' + LINK2_INERTIA + '/>', '', r"link 'link2': its <inertial> has no <inertia>"),
    (LINK2_MASS, LINK2_MASS.replace('<mass value="1.0"/>', ''), r"link 'link2': its <inertial> has no <mass value"),
    (LINK2_MASS, LINK2_MASS.replace('<mass value="1.0"/>', '<mass/>'), r"link 'link2': its <inertial> has no <mass"),
    ('<link name="link2">', '<link name="link2"><inertial><mass value="100"/>'
     '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>',
     r"link 'link2' has 2 <inertial> elements; urdfdom would use the first only"),
    (LINK2_MASS, '<mass value="100"/>' + LINK2_MASS, r"link 'link2': its <inertial> has 2 <mass> elements"),
])
def test_an_inertial_urdfdom_would_drop_is_refused_naming_link_and_what_is_wrong(tmp_path, capfd, old, new, message):
    path = edited(tmp_path, old, new)
    with pytest.raises(ua.ModelError, match=message) as err:
        ua.load(path)
    assert str(path) in str(err.value)
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("old, new, message", [
    (LINK2_INERTIA, LINK2_INERTIA.replace('iyy="1.0"', 'iyy="1_0"'),
     r"link 'link2': <inertia iyy=\.\.\.> must be 1 number, got '1_0' \(urdfdom reads only ASCII decimals"),
    (LINK2_MASS, link2_mass("\u0661"), "link 'link2': <mass value=...> must be 1 number, got '\u0661'"),
    (LINK2_MASS, link2_mass("1.0 "), r"link 'link2': <mass value=\.\.\.> must be 1 number, got '1\.0 '"),
    ('<origin xyz="0.5 0 0" rpy="0 0 0"/>\n      ' + LINK2_MASS,
     '<origin xyz="0.5_0 0 0" rpy="0 0 0"/>\n      ' + LINK2_MASS,
     r"link 'link2': <origin xyz=\.\.\.> must be 3 numbers, got '0\.5_0 0 0'"),
    (ELBOW, LIMITED_ELBOW.format("1_0"), r"joint 'elbow': <limit effort=\.\.\.> must be 1 number, got '1_0'"),
    (ELBOW, LIMITED_ELBOW.format("inf"), r"joint 'elbow': <limit effort=\.\.\.> must be finite, got 'inf'"),
])
def test_numbers_are_read_as_urdfdom_reads_them(tmp_path, capfd, old, new, message):
    """float() takes "1_0", Arabic-Indic digits and a trailing space; urdfdom
    does not, and would load link2 with no mass or no rotational inertia."""
    path = edited(tmp_path, old, new)
    with pytest.raises(ua.ModelError, match=message) as err:
        ua.load(path)
    assert str(path) in str(err.value)
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize("value", [" 1.5", "+1.5", "1.5e0", "15E-1", "1.50"])
def test_what_urdfdom_reads_loads_with_its_value(tmp_path, value):
    path = edited(tmp_path, LINK2_MASS, link2_mass(value))
    system = load_quietly(path)
    assert system.model.inertias[2].mass == 1.5
    np.testing.assert_allclose(np.diag(system.model.inertias[2].inertia), [0.01, 1.0, 1.0])


def test_an_error_urdfdom_reports_on_a_model_it_builds_is_raised(tmp_path):
    """The safety net under read_urdf's checks: a document they did not see."""
    text = ACROBOT.replace(LINK2_INERTIA, 'ixx="0.01" iyy="1.0" izz="1.0"', 1)
    document = UrdfDocument(tmp_path / "unchecked.urdf", ET.fromstring(text), text)
    with pytest.raises(ua.ModelError, match=r"unchecked\.urdf: urdfdom reported an error and built a model without "
                                            r"what it could not read: .*missing ixy attribute.*Link \[link2\]"):
        build_model(document)
    assert build_model(read_urdf(URDF / "acrobot.urdf")).nv == 2


@pytest.mark.parametrize("visual, said", [
    ('<visual><geometry><box size="1 1 1"/></geometry><material name="red"><color rgba="255 0 0 1"/></material>'
     '</visual>', "malformed color rgba values"),  # 0-255 colours, as some exporters write them
    ("<visual><geometry/></visual>", "Geometry tag contains no child element"),
])
def test_an_error_urdfdom_reports_on_what_is_only_drawn_is_a_warning(tmp_path, visual, said):
    """A colour or a shape urdfdom cannot read leaves the dynamics as the file gives them: the file
    loads, with a warning naming it, instead of being refused."""
    path = edited(tmp_path, '<link name="link1">', f'<link name="link1">{visual}')
    with pytest.warns(ua.UnderactWarning, match=rf"published\.urdf: urdfdom could not read .*{said}"):
        system = ua.load(path)
    same_dynamics(system, load_quietly(URDF / "acrobot.urdf"))


def test_the_published_models_build_with_nothing_from_urdfdom(capfd):
    paths = [ua.models.path(name) for name in ua.models.names()] + [example_robot_data_urdf("double_pendulum")]
    for path in paths:
        build_model(read_urdf(path))
    assert capfd.readouterr().err == ""


# -- names Pinocchio has taken -------------------------------------------------------


@pytest.mark.parametrize("kind, old, new", [
    ("joint", '<joint name="shoulder"', '<joint name="universe"'),
    ("link", '<link name="base"/>', '<link name="universe"/>'),
])
def test_the_name_universe_is_refused(tmp_path, kind, old, new):
    text = ACROBOT.replace(old, new, 1).replace('<parent link="base"/>', '<parent link="universe"/>', kind == "link")
    path = written(tmp_path, text.replace(ELBOW, LIMITED_ELBOW.format(7)))
    with pytest.raises(ua.ModelError, match=f"{kind} 'universe': Pinocchio names its root joint and frame "
                                            "'universe'.*rename it") as err:
        ua.load(path)
    assert str(path) in str(err.value)


def test_a_joint_not_named_universe_keeps_its_effort_limit(tmp_path):
    """What the refusal protects: getJointId('universe') is Pinocchio's root."""
    path = edited(tmp_path, ELBOW, LIMITED_ELBOW.format(7))
    assert load_quietly(path).effort_limit().tolist() == [7.0]


# -- xacro files ---------------------------------------------------------------------

MACRO = f"""<?xml version="1.0"?>
<robot name="r" {XACRO}>
  <xacro:macro name="rod" params="name">
    <link name="${{name}}"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial></link>
  </xacro:macro>
  <link name="base"/>
  <xacro:rod name="link1"/>
  <xacro:rod name="link2"/>
  <link name="link1b"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial></link>
  <link name="link2b"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/></inertial></link>
  <joint name="shoulder" type="continuous"><parent link="base"/><child link="link1b"/><axis xyz="0 -1 0"/></joint>
  <joint name="elbow" type="continuous"><parent link="link1b"/><child link="link2b"/>
    <origin xyz="1 0 0"/><axis xyz="0 -1 0"/></joint>
  <transmission name="t"><joint name="elbow"/></transmission>
</robot>
"""


@pytest.mark.parametrize("text, found", [
    (MACRO, r"element <xacro:macro>"),
    (ACROBOT.replace('<robot name="acrobot">', f'<robot name="acrobot" {XACRO}>').replace(
        '<origin xyz="1.0 0 0" rpy="0 0 0"/>', '<origin xyz="${l1} 0 0" rpy="0 0 0"/>'),
     r"a \$\{\.\.\.\} expression in <origin>"),
])
def test_a_xacro_file_is_refused_with_how_to_expand_it(tmp_path, text, found):
    path = written(tmp_path, text, "robot.urdf.xacro")
    with pytest.raises(ua.ModelError, match=rf"robot\.urdf\.xacro is a xacro file \({found}\), not a URDF: expand it "
                                            r"into a URDF first, e\.g\. `xacro robot\.urdf\.xacro > robot\.urdf`"):
        ua.load(path)


def test_an_undeclared_xacro_prefix_gets_the_same_hint(tmp_path):
    path = written(tmp_path, MACRO.replace(f" {XACRO}", ""), "robot.xacro")
    with pytest.raises(ua.ModelError, match=r"malformed URDF .*robot\.xacro: unbound prefix.*it looks like a xacro "
                                            r"file: expand it into a URDF first, e\.g\. `xacro robot\.xacro > "
                                            r"robot\.urdf`"):
        ua.load(path)


def test_an_expanded_file_that_keeps_the_xacro_namespace_loads(tmp_path):
    """xacro's output keeps xmlns:xacro on <robot>; only its use is refused."""
    path = written(tmp_path, ACROBOT.replace('<robot name="acrobot">', f'<robot name="acrobot" {XACRO}>'))
    same_dynamics(load_quietly(path), load_quietly(URDF / "acrobot.urdf"))


# -- mimic joints and <joint>s that are not the robot's --------------------------------


def test_a_mimic_on_a_fixed_joint_loads(tmp_path):
    """A fixed joint has no degree of freedom to couple: Pinocchio merges
    its child, mass and all."""
    tip = ('<link name="tip"><inertial><mass value="0.5"/>'
           '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
           '<joint name="tip_joint" type="fixed"><mimic joint="elbow"/><parent link="link2"/><child link="tip"/>'
           '<origin xyz="1 0 0"/></joint></robot>')
    system = load_quietly(edited(tmp_path, "</robot>", tip))
    assert (system.n, system.passive_joints, system.active_joints) == (2, ("shoulder",), ("elbow",))
    assert system.model.inertias[2].mass == pytest.approx(1.5)


def test_a_mimic_on_a_movable_joint_is_still_refused(tmp_path):
    path = edited(tmp_path, '<axis xyz="0 -1 0"/>\n  </joint>\n\n  <transmission',
                  '<axis xyz="0 -1 0"/><mimic joint="shoulder"/>\n  </joint>\n\n  <transmission')
    with pytest.raises(ua.ModelError, match=r"published\.urdf: joint 'elbow' is a mimic joint"):
        ua.load(path)


@pytest.mark.parametrize("block", [
    '<gazebo><joint name="shoulder"><mimic joint="elbow"/></joint></gazebo>',
    '<gazebo><joint name="to_world" type="fixed"><parent link="world"/><child link="base"/></joint></gazebo>',
])
def test_a_joint_nested_in_a_gazebo_block_changes_nothing(tmp_path, block):
    """Only <robot>'s own <joint>s are joints: not a mimic joint, and no
    implicit world link (urdfdom would find two roots)."""
    path = edited(tmp_path, "</robot>", block + "</robot>")
    system = load_quietly(path)
    same_dynamics(system, load_quietly(URDF / "acrobot.urdf"))
    assert "world" not in [frame.name for frame in system.model.frames]


def test_the_talos_arm_of_example_robot_data_loads():
    """Its gripper fingers are fixed joints with <mimic>."""
    path = example_robot_data_share() / "example-robot-data/robots/talos_data/robots/talos_left_arm.urdf"
    if not path.is_file():
        pytest.skip(f"example-robot-data has no {path.name}")
    system = load_quietly(path, passive=["arm_left_7_joint"], package_dirs=[example_robot_data_share()])
    assert system.n == 7 and system.passive_joints == ("arm_left_7_joint",)
    assert "gripper_left_joint" in system.active_joints


# -- inertias no body has ------------------------------------------------------------


def test_an_inertia_breaking_the_triangle_inequality_is_warned_about(tmp_path):
    path = edited(tmp_path, LINK2_INERTIA, 'ixx="0.01" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="0.01"')
    with pytest.warns(ua.UnderactWarning) as record:
        system = ua.load(path)
    messages = [str(warning.message) for warning in record if issubclass(warning.category, ua.UnderactWarning)]
    assert len(messages) == 1
    assert str(path) in messages[0] and "link 'link2' has an inertia tensor that breaks the triangle inequality" \
        in messages[0] and "[0.01, 0.01, 1.0] kg m^2" in messages[0]
    assert np.all(np.linalg.eigvalsh(system.mass_matrix(np.array([0.3, -1.0]))) > 0)  # used as written


@pytest.mark.parametrize("tensor", [
    'ixx="0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"',  # a thin rod: an equality
    'ixx="0.333" ixy="0" ixz="0" iyy="0.333" iyz="0" izz="0.667"',  # a square plate, rounded
])
def test_an_equality_as_published_is_not_warned_about(tmp_path, tensor):
    load_quietly(edited(tmp_path, LINK2_INERTIA, tensor))


# -- paths ---------------------------------------------------------------------------


def test_a_directory_is_named_as_one(tmp_path):
    with pytest.raises(ua.ModelError, match="is a folder, not a URDF file") as err:
        ua.load(tmp_path)
    assert str(tmp_path) in str(err.value)


def test_an_empty_path_says_no_path_was_given():
    with pytest.raises(ua.ModelError, match=r"^no URDF path given \(an empty string\)$"):
        ua.load("")


def test_a_bare_name_that_is_no_file_points_to_the_bundled_models(tmp_path, monkeypatch):
    """The command line takes a bundled model's name; ua.load wants its file, and says how."""
    monkeypatch.chdir(tmp_path)  # no file called acrobot here
    with pytest.raises(ua.ModelError, match=r"URDF file not found: acrobot \(a bundled model\? "
                                            r"ua\.models\.path\('acrobot'\) gives its file\)"):
        ua.load("acrobot")
    with pytest.raises(ua.ModelError, match=r"URDF file not found: missing\.urdf$"):
        ua.load("missing.urdf")
