"""Argument checks of the simulators, shared by the single and batched loops."""

from __future__ import annotations

import numpy as np

from .._checks import finite_number
from ..exceptions import InputError
from ..model.system import System, check_same_joints

__all__ = ["MAX_STEPS", "check_steps", "check_controller"]

#: The most steps a run may take (its recording alone would be gigabytes past it).
MAX_STEPS = 1e8


def check_steps(duration, dt, control_dt, substeps) -> tuple[float, int, int]:
    """(dt, control steps per sample, substeps) from the simulators'
    arguments, or :class:`InputError` naming the bad one."""
    duration, dt = finite_number(duration, "duration"), finite_number(dt, "dt")
    for value, label in ((duration, "duration"), (dt, "dt")):
        if not value > 0:
            raise InputError(f"{label} must be positive, got {value}")
    steps = duration / dt
    if steps < 1 - 1e-9 or steps > MAX_STEPS or abs(steps - round(steps)) > 1e-6 * steps:
        raise InputError(f"duration = {duration} s must be a whole number (1 to {int(MAX_STEPS):,}) of steps "
                         f"dt = {dt} s")
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise InputError(f"substeps must be a positive integer, got {substeps!r}")
    if control_dt is None:
        return dt, 1, int(substeps)
    ratio = finite_number(control_dt, "control_dt") / dt
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
        raise InputError(f"control_dt = {control_dt} must be a positive multiple of dt = {dt}")
    return dt, int(round(ratio)), int(substeps)


def check_controller(controller, system: System) -> None:
    """A callable, and, when it carries a System, one with the plant's joints
    and the same ones active (it may be a different model of the same robot,
    as in robustness tests)."""
    if not callable(controller):
        raise InputError(f"controller must be callable as controller(t, q, v), got {controller!r}")
    model = getattr(controller, "system", None)
    if isinstance(model, System):
        check_same_joints(model, system, f"controller {type(controller).__name__}")
