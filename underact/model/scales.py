"""Characteristic scales of a system, so default gains follow its size.

A 20 cm, 0.5 kg acrobot and the paper's 1 m, 1 kg one differ in time scale
sqrt(L/g) and torque scale m g L; gains expressed in these units work for
both without retuning.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .system import System

__all__ = ["characteristic_length", "natural_frequency", "torque_scale"]


def characteristic_length(system: System) -> float:
    """Height of the centre of mass above the base at the upright
    configuration minus at the hanging one, halved (m): the COM radius
    (1 when gravity does no work, which singles out neither)."""
    if not _gravity_works(system):
        return 1.0
    up = system.upright_configuration()
    down = system.hanging_configuration()
    model, data = system.model, system.data
    top = pin.centerOfMass(model, data, system.to_pinocchio(up))[2]
    bottom = pin.centerOfMass(model, data, system.to_pinocchio(down))[2]
    length = 0.5 * abs(top - bottom)
    return length if length > 1e-9 else 1.0


def natural_frequency(system: System) -> float:
    """w0 = sqrt(g / L) in rad/s (1 when gravity does no work)."""
    if not _gravity_works(system):
        return 1.0
    return float(np.sqrt(system.gravity / characteristic_length(system)))


def torque_scale(system: System) -> float:
    """M g L in N m: the gravity torque of the moving bodies at their COM
    radius (links welded to the world, Pinocchio's ``inertias[0]``, never
    move, and Pinocchio's centre of mass leaves them out too)."""
    mass = sum(inertia.mass for inertia in system.model.inertias[1:])
    g = system.gravity if _gravity_works(system) else 1.0
    return float(mass * g * characteristic_length(system))


def _gravity_works(system: System) -> bool:
    """Whether gravity does work along some joint (it is not zero, nor every
    axis along it), so the upright and hanging configurations exist."""
    return system.gravity > 0 and len(system.gravity_free_joints()) < system.n
