"""The swing-up reference of eq. (53): ``q2d = 2 alpha / pi * atan(q1dot)``."""

from __future__ import annotations

import numpy as np

from ..._checks import finite_array, finite_number
from ..._kernels.programs import ArctanRef
from ..._kernels.references import ArctanLaw
from ...model.system import System, check_system
from ..base import as_gain, checked_states
from .base import Reference

__all__ = ["ArctanReference"]


def _driver_matrix(system: System, driver) -> np.ndarray:
    m, l = system.n_active, system.n_passive
    if driver is None:
        return np.ones((m, l))
    return finite_array(driver, (m, l), "driver (m, l)")


class ArctanReference(Reference):
    """The swing-up reference of eq. (53): ``q2d = 2 alpha / pi * atan(q1dot)``.

    For n-link systems, each active joint i gets its own amplitude
    ``alpha[i]`` and is driven by ``driver @ q1dot`` (default: the sum of the
    passive velocities), times ``gain`` (in s: 1 gives the paper's law):
    ``q2d = 2 alpha / pi * atan(gain * driver q1dot)``.
    As a feedback function of the state it has no known derivatives: use it
    with the realizable outer loop (55).

    Parameters
    ----------
    system
        The system; the reference has one entry per active joint (m).
    alpha
        Stroke amplitude (rad): q2d stays within ``(-alpha, alpha)``; a
        non-negative scalar, or one per active joint (m,).
    gain
        Gain on the drive ``driver q1dot`` (s/rad, so that the arctan's
        argument is dimensionless; 1 gives the paper's eq. 53).
    driver
        Weights (m, l) of the passive velocities driving each active joint
        (default: all ones, the sum of the passive velocities).

    Raises
    ------
    InputError
        ``alpha`` negative or of the wrong shape, ``gain`` not finite, or
        ``driver`` not a finite (m, l) array.
    """

    output = "active"

    has_derivatives = False

    def __init__(self, system: System, alpha, gain: float = 1.0, driver=None) -> None:
        self.system = check_system(system)
        self.alpha = as_gain(alpha, system.n_active, "alpha")
        self.gain = finite_number(gain, "gain")
        self.driver = _driver_matrix(system, driver)
        self.size = system.n_active
        self._zeros = np.zeros(self.size)
        self._law = ArctanLaw(system.passive_index, self.driver, self.gain, 2.0 / np.pi * self.alpha)

    def __call__(self, t, q, v):
        return self.evaluate(t, *checked_states(self.system, q, v), None)

    def evaluate(self, t, q, v, M):
        # the controller's entry (M is not needed): one Python frame, not two
        return self._law.positions(v), self._zeros, self._zeros

    def _program(self) -> ArctanRef:
        return ArctanRef(self.system.passive_index, np.ascontiguousarray(self.driver), self.gain,
                         2.0 / np.pi * self.alpha)

    def __repr__(self) -> str:
        return f"ArctanReference(alpha={self.alpha.tolist()}, gain={self.gain:g})"


