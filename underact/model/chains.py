"""Planar n-link chains built in code: the Acrobot, the gymnast and any other.

Every chain follows the modelling convention of the bundled ``acrobot.urdf``: link i
lies along its local x axis and turns about -y, so q = 0 has every link
horizontal along +x, q1 = -pi/2 hangs down and q1 = +pi/2 with the other
angles zero is upright; joint i > 1 sits at the tip of link i - 1 and its
angle is relative to that link. Active joints are marked by a
``<transmission>``, so :func:`planar_chain_urdf` gives a file that
:func:`underact.load` (or Drake, or ros2_control) reads with the same
partition, and :func:`planar_chain` gives the :class:`~underact.System`
directly, without a file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from xml.sax.saxutils import escape

import numpy as np
import pinocchio as pin

from ..exceptions import InputError
from .annotations import declared_active_joints
from .system import System

__all__ = ["planar_chain_urdf", "planar_chain", "acrobot", "gymnast", "gymnast_parameters"]

_COLORS = ("0.20 0.45 0.80", "0.90 0.50 0.15", "0.30 0.65 0.35", "0.75 0.25 0.30",
           "0.55 0.40 0.70", "0.55 0.35 0.25", "0.85 0.45 0.65", "0.45 0.45 0.45")


def planar_chain_urdf(
    masses: Sequence[float],
    lengths: Sequence[float],
    com: Sequence[float] | None = None,
    inertias: Sequence[float] | None = None,
    passive: int | Sequence[int] = 0,
    damping: float | Sequence[float] = 0.0,
    joint_names: Sequence[str] | None = None,
    name: str = "planar_chain",
) -> str:
    """The URDF text of a planar serial chain of n links.

    Parameters
    ----------
    masses
        Link masses m_i in kg, all positive; their number is n.
    lengths
        Link lengths l_i in m (joint-to-joint; the last one sets only the
        visual), all positive.
    com
        Distance lc_i of each link's centre of mass from its own joint, along
        the link, in m (default: the middle, l_i / 2).
    inertias
        Moment of inertia I_i about the centre of mass, about the joint axis,
        in kg m^2, all positive (default: a thin rod, m_i l_i^2 / 12).
    passive
        Index (0-based) of the passive joint, or several; every other joint
        is active and gets a ``<transmission>``.
    damping
        Viscous damping in N m s/rad, one value for all joints or one per
        joint, non-negative (written as ``<dynamics damping=...>``).
    joint_names
        Names of the n joints (default ``joint1`` ... ``jointn``).
    name
        The robot's name.

    Returns
    -------
    str
        The URDF document.

    Raises
    ------
    InputError
        Mismatched lengths, non-positive masses, lengths or inertias,
        negative damping, an unknown or repeated passive index, no passive or
        no active joint, repeated joint names.

    Examples
    --------
    >>> from underact.model.chains import planar_chain_urdf
    >>> text = planar_chain_urdf([1.0, 1.0, 1.0], [1.0, 1.0, 1.0], passive=[0])
    >>> text.count("<transmission")
    2
    """
    masses = _positive(masses, None, "masses")
    n = masses.size
    if n < 2:
        raise InputError(f"a chain needs at least 2 links (one passive, one active), got {n}")
    lengths = _positive(lengths, n, "lengths")
    com = 0.5 * lengths if com is None else _vector(com, n, "com")
    inertias = masses * lengths**2 / 12.0 if inertias is None else _positive(inertias, n, "inertias")
    damping = _non_negative(damping, n, "damping")
    passive_set = _passive_indices(passive, n)
    names = _joint_names(joint_names, n)
    radius = 0.04 * float(np.max(lengths))

    parts = [f'<?xml version="1.0"?>\n<robot name="{_xml_name(name, "robot name")}">\n  <link name="base"/>\n']
    for i in range(n):
        parent = "base" if i == 0 else f"link{i}"
        offset = 0.0 if i == 0 else lengths[i - 1]
        parts.append(_link_xml(i, masses[i], lengths[i], com[i], inertias[i], radius))
        parts.append(_joint_xml(names[i], parent, f"link{i + 1}", offset, damping[i]))
    parts.extend(_transmission_xml(names[i]) for i in range(n) if i not in passive_set)
    parts.append("</robot>\n")
    return "".join(parts)


def planar_chain(
    masses: Sequence[float],
    lengths: Sequence[float],
    com: Sequence[float] | None = None,
    inertias: Sequence[float] | None = None,
    passive: int | Sequence[int] = 0,
    damping: float | Sequence[float] = 0.0,
    joint_names: Sequence[str] | None = None,
    name: str = "planar_chain",
    gravity: float = 9.81,
) -> System:
    """The :class:`~underact.System` of :func:`planar_chain_urdf`.

    The Pinocchio model is built from the URDF text in memory, and the
    partition is read from its transmissions, so the system is the one
    :func:`underact.load` would give for the text saved to a file. Arguments
    as in :func:`planar_chain_urdf`, plus ``gravity`` (m/s^2 along -z).
    Playback draws the links of a system loaded from a file only: for that,
    write :func:`planar_chain_urdf` to a file and :func:`underact.load` it.

    Parameters
    ----------
    masses
        Link masses m_i in kg, all positive; their number is n (at least 2).
    lengths
        Link lengths l_i in m (joint-to-joint), all positive.
    com
        Distance lc_i of each link's centre of mass from its own joint,
        along the link, in m (default: l_i / 2).
    inertias
        Moment of inertia I_i of each link about its centre of mass, about
        the joint axis, in kg m^2, all positive (default: a thin rod,
        m_i l_i^2 / 12).
    passive
        Index (0-based) of the passive joint, or several; every other joint
        is active.
    damping
        Viscous joint damping in N m s/rad, one value for all joints or one
        per joint, non-negative.
    joint_names
        Names of the n joints (default ``joint1`` ... ``jointn``).
    name
        The robot's name (the model's, and in messages).
    gravity
        Magnitude of gravity in m/s^2, along -z (default 9.81).

    Returns
    -------
    System
        The chain, with no ``urdf_path`` (it has no file).

    Raises
    ------
    InputError
        As for :func:`planar_chain_urdf`, or a negative or non-finite
        gravity.

    Examples
    --------
    >>> from underact.model.chains import planar_chain
    >>> chain = planar_chain([1.0] * 4, [0.5] * 4, passive=[0, 2])
    >>> chain.passive_joints, chain.active_joints
    (('joint1', 'joint3'), ('joint2', 'joint4'))
    """
    text = planar_chain_urdf(masses, lengths, com, inertias, passive, damping, joint_names, name)
    model = pin.buildModelFromXML(text)
    return System(model, declared_active=declared_active_joints(ET.fromstring(text)),
                  gravity=gravity, source=f"<planar chain {name!r}>")


def acrobot(
    m1: float = 1.0, m2: float = 1.0, l1: float = 1.0, l2: float = 1.0,
    lc1: float = 0.5, lc2: float = 0.5, I1: float = 0.2, I2: float = 1.0,
    passive: int = 0, damping: float | Sequence[float] = 0.0, gravity: float = 9.8,
) -> System:
    """The two-link chain of the paper's eqs. (51)-(52), Table 1 by default.

    ``passive=0`` (passive shoulder) is the Acrobot; ``passive=1`` (passive
    elbow) the Pendubot. Joints are named ``shoulder`` and ``elbow`` as in
    the bundled ``acrobot.urdf``. Strong inertial coupling (30) of the Acrobot holds
    iff ``I2 > m2 lc2 (l1 - lc2)`` (Section 3.3).

    Parameters
    ----------
    m1, m2
        Link masses (kg); Table 1: 1, 1.
    l1, l2
        Link lengths (m); Table 1: 1, 1 (l2 sets only the visual).
    lc1, lc2
        Distance of each link's centre of mass from its joint (m); Table 1:
        0.5, 0.5.
    I1, I2
        Moments of inertia about the centres of mass (kg m^2); Table 1: 0.2,
        1.0.
    passive
        0 for the Acrobot (passive shoulder), 1 for the Pendubot (passive
        elbow).
    damping
        Viscous joint damping (N m s/rad), one for both joints or one per
        joint (default 0, as in the paper).
    gravity
        Magnitude of gravity in m/s^2 (default 9.8, Table 1).

    Returns
    -------
    System
        The robot, named ``"acrobot"`` (passive=0) or ``"pendubot"``.

    Raises
    ------
    InputError
        Non-positive masses, lengths or inertias, negative damping, a passive
        index other than 0 or 1.
    """
    return planar_chain([m1, m2], [l1, l2], com=[lc1, lc2], inertias=[I1, I2], passive=passive,
                        damping=damping, joint_names=("shoulder", "elbow"),
                        name="acrobot" if passive == 0 else "pendubot", gravity=gravity)


#: Dempster's body segment parameters as adapted by Winter, "Biomechanics and
#: Motor Control of Human Movement" (4th ed., 2009), Table 4.1, for the three
#: segments of the gymnast: mass fraction of the whole body (one limb), centre
#: of mass from the proximal landmark and radius of gyration about it, both as
#: fractions of the segment length. Proximal landmarks: shoulder (total arm,
#: glenohumeral joint to ulnar styloid), greater trochanter (trunk-head-neck,
#: to the glenohumeral joint; total leg, to the medial malleolus).
_WINTER = {
    "arm": (0.050, 0.530, 0.368),
    "trunk_head_neck": (0.578, 0.660, 0.503),
    "leg": (0.161, 0.447, 0.326),
}
#: Segment lengths as fractions of stature (Drillis and Contini, in Winter's
#: Fig. 4.1): upper arm + forearm, half the hand (the bar sits in the palm),
#: shoulder height minus hip height, hip height minus ankle height.
_ARM, _HALF_HAND, _TRUNK, _LEG = 0.186 + 0.146, 0.108 / 2, 0.818 - 0.530, 0.530 - 0.039


def gymnast_parameters(height: float = 1.70, mass: float = 65.0) -> dict[str, np.ndarray]:
    """Link masses, lengths, COM offsets and inertias of a three-link gymnast.

    Link 1 is both arms, from the bar to the shoulders; link 2 trunk, head and
    neck, from the shoulders to the hips; link 3 both legs, from the hips to
    the ankles (feet included in the mass). Values scale Winter's
    anthropometric table (see ``_WINTER``) to the given stature (m) and body
    mass (kg). Each COM offset is measured from the link's own joint (the
    bar for the arms, the shoulder for the trunk), whatever end the table
    measures from.

    Parameters
    ----------
    height
        Stature (m), positive (default 1.70).
    mass
        Body mass (kg), positive (default 65).

    Returns
    -------
    dict
        ``masses`` (kg), ``lengths`` (m), ``com`` (m) and ``inertias``
        (kg m^2 about each COM), each (3,), for :func:`planar_chain`.

    Raises
    ------
    InputError
        A height or mass that is not positive and finite.
    """
    if not (np.isfinite(height) and height > 0 and np.isfinite(mass) and mass > 0):
        raise InputError(f"height and mass must be positive, got {height} m and {mass} kg")
    arm, trunk, leg = _ARM * height, _TRUNK * height, _LEG * height
    lengths = np.array([arm + _HALF_HAND * height, trunk, leg])
    (f_arm, c_arm, k_arm), (f_trunk, c_trunk, k_trunk) = _WINTER["arm"], _WINTER["trunk_head_neck"]
    f_leg, c_leg, k_leg = _WINTER["leg"]
    masses = mass * np.array([2 * f_arm, f_trunk, 2 * f_leg])
    # Winter measures the arm's COM from the shoulder and the trunk's from the hip.
    com = np.array([lengths[0] - c_arm * arm, (1 - c_trunk) * trunk, c_leg * leg])
    inertias = masses * np.array([k_arm * arm, k_trunk * trunk, k_leg * leg]) ** 2
    return dict(masses=masses, lengths=lengths, com=com, inertias=inertias)


def gymnast(height: float = 1.70, mass: float = 65.0, gravity: float = 9.81) -> System:
    """The three-link gymnast on the bar (passive hands, active shoulder and
    hip) of :func:`gymnast_parameters`; the defaults give ``urdf/gymnast.urdf``.

    Parameters
    ----------
    height
        Stature (m), positive (default 1.70).
    mass
        Body mass (kg), positive (default 65).
    gravity
        Magnitude of gravity in m/s^2 (default 9.81).

    Returns
    -------
    System
        The gymnast, joints ``hands`` (passive), ``shoulder`` and ``hip``.

    Raises
    ------
    InputError
        A height or mass that is not positive and finite, or a bad gravity.
    """
    return planar_chain(**gymnast_parameters(height, mass), passive=0,
                        joint_names=("hands", "shoulder", "hip"), name="gymnast", gravity=gravity)


# -- validation ------------------------------------------------------------


def _vector(values, n: int | None, label: str) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise InputError(f"{label} must be a sequence of numbers, got {values!r}") from None
    if arr.ndim != 1:
        raise InputError(f"{label} must be one-dimensional, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise InputError(f"{label} has {arr.size} entries but masses has {n}: one per link")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{label} = {arr.tolist()} is not finite")
    return arr


def _positive(values, n: int | None, label: str) -> np.ndarray:
    arr = _vector(values, n, label)
    if np.any(arr <= 0):
        bad = np.flatnonzero(arr <= 0).tolist()
        raise InputError(f"{label} must be positive, got {arr.tolist()} (links {bad})")
    return arr


def _non_negative(values, n: int, label: str) -> np.ndarray:
    """One value per link, or one for all."""
    arr = _vector(values, None, label)
    arr = _vector(np.full(n, arr[0]) if arr.size == 1 else arr, n, label)
    if np.any(arr < 0):
        raise InputError(f"{label} must be non-negative, got {arr.tolist()}")
    return arr


def _passive_indices(passive, n: int) -> set[int]:
    indices = [passive] if np.ndim(passive) == 0 else list(passive)
    for index in indices:
        if not isinstance(index, (int, np.integer)) or isinstance(index, bool):
            raise InputError(f"passive must list joint indices (int), got {index!r}")
        if not 0 <= index < n:
            raise InputError(f"passive index {index} is not a joint of this {n}-link chain (0..{n - 1})")
    if len(set(indices)) != len(indices):
        raise InputError(f"passive lists a joint twice: {indices}")
    if not indices:
        raise InputError("passive is empty: an underactuated chain needs a passive joint")
    if len(indices) == n:
        raise InputError(f"passive lists all {n} joints: an underactuated chain needs an active joint")
    return set(int(i) for i in indices)


def _joint_names(names, n: int) -> list[str]:
    if names is None:
        return [f"joint{i + 1}" for i in range(n)]
    names = [names] if isinstance(names, str) else list(names)
    if len(names) != n:
        raise InputError(f"joint_names has {len(names)} names but the chain has {n} joints")
    if len(set(names)) != n:
        raise InputError(f"joint_names must be distinct, got {names}")
    return [_xml_name(name, "joint name") for name in names]


def _xml_name(name, label: str) -> str:
    """A non-empty name, escaped for an XML attribute (so a quote or an
    ampersand in it is part of the name, not of the document)."""
    if not isinstance(name, str) or not name:
        raise InputError(f"a {label} must be a non-empty string, got {name!r}")
    return escape(name, {'"': "&quot;"})


# -- URDF fragments --------------------------------------------------------


def _num(x: float) -> str:
    """Shortest text that reads back as exactly the same double."""
    return repr(float(x))


def _link_xml(i: int, mass: float, length: float, com: float, inertia: float, radius: float) -> str:
    # Only iyy (about the joint axis) enters planar dynamics; izz = iyy and
    # ixx <= iyy keep the tensor physical (triangle inequality) for other tools.
    ixx = min(0.5 * mass * radius**2, inertia)
    return (
        f'  <link name="link{i + 1}">\n'
        f"    <inertial>\n"
        f'      <origin xyz="{_num(com)} 0 0" rpy="0 0 0"/>\n'
        f'      <mass value="{_num(mass)}"/>\n'
        f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(inertia)}" iyz="0" izz="{_num(inertia)}"/>\n'
        f"    </inertial>\n"
        f"    <visual>\n"
        f'      <origin xyz="{_num(0.5 * length)} 0 0" rpy="0 1.5707963267948966 0"/>\n'
        f'      <geometry><cylinder radius="{_num(radius)}" length="{_num(length)}"/></geometry>\n'
        f'      <material name="link{i + 1}_color"><color rgba="{_COLORS[i % len(_COLORS)]} 1"/></material>\n'
        f"    </visual>\n"
        f"  </link>\n"
    )


def _joint_xml(name: str, parent: str, child: str, offset: float, damping: float) -> str:
    return (
        f'  <joint name="{name}" type="continuous">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        f'    <origin xyz="{_num(offset)} 0 0" rpy="0 0 0"/>\n'
        f'    <axis xyz="0 -1 0"/>\n'
        f'    <dynamics damping="{_num(damping)}" friction="0"/>\n'
        f"  </joint>\n"
    )


def _transmission_xml(joint: str) -> str:
    return (
        f'  <transmission name="{joint}_transmission">\n'
        f"    <type>transmission_interface/SimpleTransmission</type>\n"
        f'    <joint name="{joint}">\n'
        f"      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>\n"
        f"    </joint>\n"
        f'    <actuator name="{joint}_motor"><mechanicalReduction>1</mechanicalReduction></actuator>\n'
        f"  </transmission>\n"
    )
