"""Constants the tests share (importable from any test folder: ``pythonpath`` in pyproject.toml)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "urdf"
PACKAGE = ROOT / "underact"

#: Table 1 of the paper.
TABLE1 = dict(m1=1.0, m2=1.0, l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, I1=0.2, I2=1.0, g=9.8)

#: The small Acrobot: two uniform rods of 0.5 kg, 0.2 m and 0.3 m long.
SMALL = dict(lengths=(0.2, 0.3), masses=(0.5, 0.5))


#: A cart on a rail (prismatic, within +-2 m) carrying a passive pole (continuous).
CART_POLE = """<?xml version="1.0"?>
<robot name="cartpole">
  <link name="world"/>
  <link name="cart">
    <inertial><mass value="1.0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="pole">
    <inertial><origin xyz="0 0 0.5"/><mass value="0.1"/>
      <inertia ixx="0.0083" iyy="0.0083" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="slider" type="prismatic">
    <parent link="world"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="20" velocity="10"/>
  </joint>
  <joint name="pole_joint" type="continuous">
    <parent link="cart"/><child link="pole"/><axis xyz="0 1 0"/>
  </joint>
</robot>
"""


#: A Furuta (rotary) pendulum: an active arm about the vertical, 0.2 m and
#: 0.3 kg, carrying a passive 0.3 m, 0.1 kg pendulum about the arm's axis.
FURUTA = """<?xml version="1.0"?>
<robot name="furuta">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.3"/>
      <inertia ixx="1e-4" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="pendulum">
    <inertial><origin xyz="0 0 -0.15"/><mass value="0.1"/>
      <inertia ixx="7.5e-4" iyy="7.5e-4" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="arm_joint" type="continuous">
    <parent link="base"/><child link="arm"/><axis xyz="0 0 1"/>
  </joint>
  <joint name="pendulum_joint" type="continuous">
    <parent link="arm"/><child link="pendulum"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <transmission name="arm_transmission"><type>transmission_interface/SimpleTransmission</type>
    <joint name="arm_joint"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
    <actuator name="arm_motor"><mechanicalReduction>1</mechanicalReduction></actuator>
  </transmission>
</robot>
"""


def small_acrobot_urdf(path, lengths=SMALL["lengths"], masses=SMALL["masses"]):
    """urdf/acrobot.urdf with rod links of the given lengths and masses:
    COM at mid-link, inertia m l^2 / 12 about it, elbow at the end of link 1."""
    tree = ET.parse(URDF / "acrobot.urdf")
    robot = tree.getroot()
    links = {link.get("name"): link for link in robot.findall("link")}
    for name, length, mass in zip(("link1", "link2"), lengths, masses):
        inertial = links[name].find("inertial")
        inertial.find("origin").set("xyz", f"{length / 2} 0 0")
        inertial.find("mass").set("value", str(mass))
        rod = mass * length**2 / 12
        inertial.find("inertia").attrib.update(ixx="1e-6", iyy=str(rod), izz=str(rod))
        visual = links[name].find("visual")
        visual.find("origin").set("xyz", f"{length / 2} 0 0")
        visual.find("geometry/cylinder").attrib.update(radius="0.01", length=str(length))
    elbow = next(joint for joint in robot.findall("joint") if joint.get("name") == "elbow")
    elbow.find("origin").set("xyz", f"{lengths[0]} 0 0")
    tree.write(path)
    return path


def limited_elbow_acrobot_urdf(path, limit=0.3):
    """urdf/acrobot.urdf with its elbow a revolute joint limited to
    [-limit, limit] rad (effort 20 N m)."""
    elbow = ET.parse(URDF / "acrobot.urdf")
    joint = next(joint for joint in elbow.getroot().findall("joint") if joint.get("name") == "elbow")
    joint.set("type", "revolute")
    ET.SubElement(joint, "limit", lower=str(-limit), upper=str(limit), effort="20", velocity="5")
    elbow.write(path)
    return path


def module_name(path: Path) -> str:
    """The dotted name of the checkout's module (or package) at ``path``."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    """Every module and package of the checkout's underact, by dotted name."""
    return {module_name(path): path for path in PACKAGE.rglob("*.py")}
