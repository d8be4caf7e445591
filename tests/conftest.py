"""Shared fixtures: the bundled models and the paper's Table 1."""

from __future__ import annotations

import numpy as np
import pytest

import underact as ua
from support import URDF


@pytest.fixture(scope="session")
def acrobot() -> ua.System:
    """urdf/acrobot.urdf with the paper's g = 9.8."""
    return ua.load(URDF / "acrobot.urdf", gravity=9.8)


@pytest.fixture(scope="session")
def pendubot() -> ua.System:
    """urdf/pendubot.urdf with g = 9.8."""
    return ua.load(URDF / "pendubot.urdf", gravity=9.8)


@pytest.fixture(scope="session")
def realaigym_acrobot() -> ua.System:
    """RealAIGym's acrobot (design C.1 model 1.0), bundled."""
    return ua.load(ua.models.path("realaigym_acrobot"))


@pytest.fixture
def weak_acrobot(tmp_path) -> ua.System:
    """The Acrobot with I2 = 0.2 < m2 lc2 (l1 - lc2) = 0.25: strong inertial
    coupling (30) fails, m12 = 0.45 + 0.5 cos q2 vanishing."""
    text = (URDF / "acrobot.urdf").read_text()
    weak = text.replace('iyy="1.0" iyz="0" izz="1.0"', 'iyy="0.2" iyz="0" izz="0.2"')
    assert weak != text
    path = tmp_path / "weak_acrobot.urdf"
    path.write_text(weak)
    return ua.load(path, gravity=9.8)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def gymnast() -> ua.System:
    """urdf/gymnast.urdf (g = 9.81): passive hands on the bar, active shoulder and hip."""
    return ua.load(URDF / "gymnast.urdf")
