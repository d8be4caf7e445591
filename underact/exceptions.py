"""Exceptions raised by underact.

Every error derives from :class:`UnderactError`, so callers can catch the whole
family with one clause; each subclass names one kind of problem, and each
message names the culprit (file, joint, configuration or time).
"""

from __future__ import annotations

__all__ = [
    "UnderactError",
    "ModelError",
    "AnnotationError",
    "InputError",
    "CouplingError",
    "SimulationError",
    "TorqueLimitError",
    "UnderactWarning",
    "MeshWarning",
]


class UnderactError(Exception):
    """Base class of every error raised by underact."""


class ModelError(UnderactError):
    """A URDF or Pinocchio model cannot be used: missing or malformed file,
    unsupported joint type, mimic joint."""


class AnnotationError(UnderactError):
    """The passive/active partition is invalid: unknown joint name, no passive
    or no active joint, ``passive`` and ``active`` disagreeing."""


class InputError(UnderactError, ValueError):
    """An argument has the wrong shape, sign or value (a state of the wrong
    length, a negative gain, a non-finite number)."""


class CouplingError(UnderactError):
    """Strong inertial coupling, eq. (30), fails: rank M12(q) < l somewhere,
    or ``l > m``."""


class SimulationError(UnderactError):
    """A closed-loop simulation cannot go on (non-finite state or torque),
    or a controller's law overflowed at a finite state (non-finite torque)."""


class TorqueLimitError(UnderactError):
    """A task cannot be done within the given torque limit."""


class UnderactWarning(UserWarning):
    """Warnings about degraded but defined behaviour (e.g. a damped
    pseudo-inverse near a coupling singularity)."""


class MeshWarning(UnderactWarning):
    """A URDF visual's mesh is missing or lies outside the URDF's folder and
    the package folders (it is not read); the link is drawn as a rod."""
