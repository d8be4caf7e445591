"""Which joints are active: the URDF annotation convention.

A movable joint is *active* when a ``<transmission>`` names it (the ROS and
Drake convention) or when a ``<ros2_control>`` block gives it an ``effort``
command interface. Every other movable joint is *passive*. Pinocchio ignores
both kinds of block, so they are read here from the XML.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from ..exceptions import AnnotationError

__all__ = ["declared_active_joints", "resolve_partition"]


def declared_active_joints(robot: ET.Element) -> list[str]:
    """Joint names the URDF marks active, in order of first mention.

    A joint counts when a ``<transmission>`` names it (ROS 1 ``<joint
    name=...>`` child or Drake's form alike), or when a ``<ros2_control>``
    block lists it with ``<command_interface name="effort"/>``.
    """
    names: list[str] = []
    for transmission in robot.iter("transmission"):
        for joint in transmission.iter("joint"):
            name = joint.get("name")
            if name and name not in names:
                names.append(name)
    for block in robot.iter("ros2_control"):
        for joint in block.iter("joint"):
            name = joint.get("name")
            efforts = [c for c in joint.iter("command_interface") if c.get("name") == "effort"]
            if name and efforts and name not in names:
                names.append(name)
    return names


def resolve_partition(
    movable: Sequence[str],
    source: str,
    declared_active: Sequence[str] = (),
    passive: Sequence[str] | None = None,
    active: Sequence[str] | None = None,
) -> tuple[list[str], list[str]]:
    """Split movable joints into (passive, active) names, in model order.

    Overrides win over the file: ``passive=`` lists the passive joints (all
    others active), ``active=`` the active ones (all others passive). When
    both are given they must describe the same partition.

    Raises
    ------
    AnnotationError
        Naming ``source`` and the joint: a name that is not a movable joint
        (in an override or in a transmission), no passive joint, no active
        joint, or ``passive`` and ``active`` disagreeing.
    """
    movable = list(movable)
    if passive is None and active is None:  # an override makes the file's marks irrelevant
        _check_names(declared_active, movable, source, "a <transmission>/<ros2_control> block")
    if passive is not None:
        passive = _as_names(passive, "passive")
        _check_names(passive, movable, source, "passive=")
    if active is not None:
        active = _as_names(active, "active")
        _check_names(active, movable, source, "active=")

    if passive is not None:
        active_set = set(movable) - set(passive)
        if active is not None and set(active) != active_set:
            overlap = sorted(set(active) & set(passive))
            missing = sorted(set(movable) - set(active) - set(passive))
            detail = (
                f"{overlap} listed as both passive and active"
                if overlap
                else f"{missing} listed as neither passive nor active"
            )
            raise AnnotationError(f"{source}: passive= and active= disagree: {detail}")
    elif active is not None:
        active_set = set(active)
    else:
        active_set = set(declared_active)

    passive_names = [j for j in movable if j not in active_set]
    active_names = [j for j in movable if j in active_set]
    if not active_names:
        hint = (
            "" if passive is not None or active is not None
            else " (it has no <transmission> or effort <ros2_control> joint; "
            "pass passive=[...] or active=[...])"
        )
        raise AnnotationError(f"{source}: no active joint among {movable}{hint}")
    if not passive_names:
        raise AnnotationError(
            f"{source}: no passive joint: every movable joint {movable} is active, "
            "so the system is fully actuated, not underactuated"
        )
    return passive_names, active_names


def _as_names(names: Sequence[str], label: str) -> list[str]:
    if isinstance(names, str):
        return [names]
    try:
        names = list(names)
    except TypeError:
        raise AnnotationError(f"{label}= must be a joint name or a list of them, got {names!r}") from None
    for name in names:
        if not isinstance(name, str):
            raise AnnotationError(f"{label}= must list joint names (str), got {name!r}")
    return names


def _check_names(names: Sequence[str], movable: list[str], source: str, where: str) -> None:
    for name in names:
        if name not in movable:
            raise AnnotationError(
                f"{source}: joint {name!r} named in {where} is not a movable joint "
                f"of the model (movable joints: {movable})"
            )
