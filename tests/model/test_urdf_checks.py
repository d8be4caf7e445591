"""URDF numbers and structure that urdfdom accepts silently, or refuses with
its own words, are refused here naming the link or joint and the attribute."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import underact as ua
from support import URDF

ACROBOT = (URDF / "acrobot.urdf").read_text()
ELBOW = '<joint name="elbow" type="continuous">'


def edited(tmp_path, old, new, count=1):
    text = ACROBOT.replace(old, new, count)
    assert text != ACROBOT
    path = tmp_path / "edited.urdf"
    path.write_text(text)
    return path


@pytest.mark.parametrize("old, new, message", [
    ('<mass value="1.0"/>', '<mass value="1,5"/>', r"link 'link1': <mass value=\.\.\.> must be 1 number, got '1,5'"),
    ('ixx="0.01"', 'ixx="nan"', r"link 'link1': <inertia ixx=\.\.\.> must be finite, got 'nan'"),
    ('ixx="0.01"', 'ixx="a"', r"link 'link1': <inertia ixx=\.\.\.> must be 1 number, got 'a'"),
    ('<origin xyz="1.0 0 0" rpy="0 0 0"/>', '<origin xyz="1.0 0" rpy="0 0 0"/>',
     r"joint 'elbow': <origin xyz=\.\.\.> must be 3 numbers"),
    (ELBOW, ELBOW.replace("continuous", "revolute") + '<limit lower="1" upper="-1" effort="1" velocity="1"/>',
     r"joint 'elbow': <limit lower=1 upper=-1> is an empty range"),
    (ELBOW, ELBOW.replace("continuous", "revolute") + '<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>',
     r"edited\.urdf: joint 'elbow' has position limits 0\.5 \.\. 0\.5, no range to move in \(a locked joint\)"),
    (ELBOW, ELBOW + '<dynamics damping="-5"/>', r"joint 'elbow': <dynamics damping=\.\.\.> must not be negative"),
    ('<axis xyz="0 -1 0"/>\n  </joint>\n\n  <joint name="elbow"',
     '<axis xyz="0 0 0"/>\n  </joint>\n\n  <joint name="elbow"', "joint 'shoulder' has a zero-length axis"),
    ('<parent link="link1"/>', '<parent link="link9"/>', "joint 'elbow' names parent link 'link9', which the file"),
    ('<parent link="base"/>\n    <child link="link1"/>', '<parent link="link2"/>\n    <child link="link1"/>',
     r"the joints form a cycle: link 'link1' is its own ancestor"),
    ('name="elbow" type', 'name="shoulder" type', "joint name 'shoulder' appears twice"),
])
def test_what_urdfdom_would_drop_or_garble_is_refused_by_name(tmp_path, capfd, old, new, message):
    path = edited(tmp_path, old, new)
    with pytest.raises(ua.ModelError, match=message):
        ua.load(path)
    assert capfd.readouterr().err == ""  # nothing from urdfdom on the terminal


def test_pinocchio_alone_loads_a_decimal_comma_as_a_massless_link(tmp_path, capfd):
    """The defect the check above closes: urdfdom drops the <inertial>."""
    text = ACROBOT.replace('<mass value="1.0"/>', '<mass value="1,5"/>', 1)
    model = pin.buildModelFromXML(text)
    assert model.inertias[1].mass == 0.0
    capfd.readouterr()


@pytest.mark.parametrize("gravity", ["1e308", "1.7e308"])
def test_an_overflowing_gravity_is_named(capsys, gravity):
    from underact.apps.cli import main

    assert main(["info", "acrobot", "--gravity", gravity]) == 1
    err = capsys.readouterr().err
    assert f"gravity {float(gravity):g} m/s^2 overflows the potential energy" in err and "got None" not in err


def test_a_huge_urdf_is_refused_before_it_is_parsed(tmp_path, monkeypatch):
    path = tmp_path / "huge.urdf"
    path.write_text(ACROBOT.replace("<robot", "<!--" + "x" * 4096 + "-->\n<robot", 1))
    monkeypatch.setenv("UNDERACT_MAX_FILE_BYTES", "4000")
    with pytest.raises(ua.ModelError, match=r"huge\.urdf is \d+ bytes, over the 4000-byte limit.*UNDERACT_MAX"):
        ua.load(path)


def test_a_300_link_chain_loads():
    """A long chain loads in seconds (time and memory: the benchmark)."""
    chain = ua.models.planar_chain([1.0] * 300, [0.1] * 300, passive=[0])
    assert chain.n == 300 and np.isfinite(chain.mass_matrix(np.zeros(300))).all()
