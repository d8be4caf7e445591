"""Which loop runs a simulation: the compiled closed loop, or Python's.

A built-in controller on a plain :class:`~underact.System` has a program
(:meth:`~underact.control.base.Controller.program`) that
:mod:`underact._kernels.programs` runs whole in compiled code, with the
plant's dynamics from the rigid-body kernels of its own model. Anything
else (a user's controller, a reference of time given as a Python function,
a plant with friction or pushes, a controller seen through a noise wrapper)
runs in the Python loop, which calls it at every control step.
"""

from __future__ import annotations

import numpy as np

from ..control.base import Controller
from ..exceptions import InputError
from ..model.system import System

__all__ = ["METHODS", "MODE_NAMES", "compiled_program"]

#: The ``method`` values of the simulators.
METHODS = ("auto", "compiled", "python")

#: The controller modes of the compiled loop's codes (0 and 1).
MODE_NAMES = np.array(["swing-up", "balance"])


def compiled_program(controller, system: System, method: str, rows: int = 1):
    """The program the compiled loop runs for ``controller`` on ``system``,
    or None for the Python loop.

    Parameters
    ----------
    controller
        The controller.
    system
        The plant.
    method
        ``"auto"`` (compiled when the controller and plant allow it),
        ``"compiled"`` (or :class:`InputError`) or ``"python"``.
    rows
        Runs the program holds state for.

    Returns
    -------
    NamedTuple or None
        The program.

    Raises
    ------
    InputError
        An unknown ``method``, or ``"compiled"`` for a controller or plant
        that has no compiled form.
    """
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    if method == "python":
        return None
    # a subclass of System (a Plant with friction) has dynamics of its own
    program = controller.program(rows) if isinstance(controller, Controller) and type(system) is System else None
    if program is None and method == "compiled":
        raise InputError(
            f"no compiled loop for {controller!r} on {type(system).__name__} {system.source}: it runs the "
            "built-in controllers and references on a plain System; use method='auto' or 'python'"
        )
    return program
