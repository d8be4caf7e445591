"""RealAIGym's double pendulum plant (``plant.py``), compiled: the forward
dynamics of a planar two-link chain from its parameters, with the motor
inertia of a geared elbow motor riding on link 1 and smooth Coulomb
friction (see :class:`underact.studies.realaigym.DoublePendulumPlant`)."""

from __future__ import annotations

import numpy as np

from ._jit import kernel

__all__ = ["double_pendulum_kernel", "double_pendulum_accelerations"]


@kernel
def double_pendulum_kernel(p, c1, s1, c2, s2, v, tau, out):
    """The accelerations into ``out`` (2,) from the parameters, cos and sin of
    both angles, the velocities and both joints' torques (callable from
    compiled code)."""
    m1, m2, l1, r1, r2, I1, I2, g, Ir, gr, b1, b2, cf1, cf2 = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7],
                                                                  p[8], p[9], p[10], p[11], p[12], p[13])
    s12 = s1 * c2 + c1 * s2
    h = m2 * l1 * r2
    M11 = I1 + I2 + m2 * l1 * l1 + 2.0 * h * c2 + (gr * gr + 1.0) * Ir
    M12 = I2 + h * c2 - gr * Ir
    M22 = I2 + gr * gr * Ir
    f1 = (-m1 * g * r1 * s1 - m2 * g * (l1 * s1 + r2 * s12) + tau[0]
          + 2.0 * h * s2 * v[1] * v[0] + h * s2 * v[1] * v[1] - b1 * v[0] - cf1 * np.arctan(100.0 * v[0]))
    f2 = -m2 * g * r2 * s12 + tau[1] - h * s2 * v[0] * v[0] - b2 * v[1] - cf2 * np.arctan(100.0 * v[1])
    det = M11 * M22 - M12 * M12
    out[0] = (M22 * f1 - M12 * f2) / det
    out[1] = (M11 * f2 - M12 * f1) / det


def double_pendulum_accelerations(parameters: np.ndarray, cos_sin: np.ndarray, v: np.ndarray,
                                  tau: np.ndarray) -> np.ndarray:
    """``q'' = M^-1 (G + tau - C q' - F)`` of RealAIGym's plant.

    Parameters
    ----------
    parameters
        (m1, m2, l1, r1, r2, I1, I2, g, Ir, gr, b1, b2, cf1, cf2) as floats (14,).
    cos_sin
        (cos q1, sin q1, cos q2, sin q2) (4,).
    v
        Joint velocities (2,) (rad/s).
    tau
        Torques on both joints (2,) (N m), zero on the passive one.

    Returns
    -------
    numpy.ndarray
        The accelerations (2,) (rad/s^2).
    """
    out = np.empty(2)
    double_pendulum_kernel(parameters, cos_sin[0], cos_sin[1], cos_sin[2], cos_sin[3], v, tau, out)
    return out
