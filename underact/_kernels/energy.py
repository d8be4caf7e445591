"""The passivity-based energy outer loop of collocated PFL (EnergyPFL), compiled."""

from __future__ import annotations

import numpy as np

from ._jit import inlined, kernel
from .linalg import cholesky_in_place, cholesky_solve_in_place

__all__ = ["EnergyLaw"]


@inlined
def reduced_terms(M, bias, passive, active, A, X, M22bar, w):
    """The collocated terms of eq. (8): ``M22bar = M22 - M21 M11^-1 M12``
    into ``M22bar`` (m, m) and ``w = h2bar + phi2bar = b2 - M21 M11^-1 b1``
    into ``w`` (m,). ``A`` (l, l) and ``X`` (m + 1, l) are work buffers
    (``X[j]`` holds ``M11^-1 M12[:, j]``, its last row ``M11^-1 b1``)."""
    l, m = passive.size, active.size
    for i in range(l):
        for j in range(i + 1):
            A[i, j] = M[passive[i], passive[j]]
    cholesky_in_place(A)
    for j in range(m + 1):
        for i in range(l):
            X[j, i] = M[passive[i], active[j]] if j < m else bias[passive[i]]
        cholesky_solve_in_place(A, X[j])
    for i in range(m):
        s = bias[active[i]]
        for k in range(l):
            s -= M[active[i], passive[k]] * X[m, k]
        w[i] = s
        for j in range(m):
            s = M[active[i], active[j]]
            for k in range(l):
                s -= M[active[i], passive[k]] * X[j, k]
            M22bar[i, j] = s


@inlined
def energy_torque(q, v, M, bias, potential, settings, rest, kick_direction, wrap, passive, active,
                  A, X, M22bar, w, D, v2, tau):
    """Collocated PFL (11) with the passivity-based outer loop of EnergyPFL.

    ``settings`` = (goal energy, energy range, k, kp, kv, pump, kick, band).
    With ``Et = E - E_goal``, ``e = clip(-Et / range, 0, 1)`` and
    ``phi = k tanh(Et / (band range))``:
    ``(I + phi M22bar) v2 = -(kv - pump e^2) q2dot - kp sin(q2 - rest) - phi w``,
    plus ``kick e^4`` along ``kick_direction``; ``tau = M22bar v2 + w``.
    ``A``, ``X``, ``M22bar``, ``w``, ``D`` (m, m) and ``v2`` are work
    buffers. Returns the energy deficit e.
    """
    m = active.size
    reduced_terms(M, bias, passive, active, A, X, M22bar, w)
    kinetic = 0.0
    for i in range(v.size):
        s = 0.0
        for j in range(v.size):
            s += M[i, j] * v[j]
        kinetic += 0.5 * v[i] * s
    goal_energy, energy_range, gain, kp, kv, pump, kick, band = (settings[0], settings[1], settings[2],
                                                                 settings[3], settings[4], settings[5],
                                                                 settings[6], settings[7])
    excess = kinetic + potential - goal_energy
    phi = gain * np.tanh(excess / (band * energy_range))
    deficit = min(max(-excess / energy_range, 0.0), 1.0)
    damping = kv - pump * deficit * deficit
    nudge = kick * deficit ** 4
    for i in range(m):
        j = active[i]
        error = q[j] - rest[i]
        spring = np.sin(error) if wrap[i] else error
        v2[i] = -damping * v[j] - kp * spring - phi * w[i]
        for k in range(m):
            D[i, k] = phi * M22bar[i, k] + (1.0 if i == k else 0.0)
    cholesky_in_place(D)
    cholesky_solve_in_place(D, v2)
    for i in range(m):
        v2[i] += nudge * kick_direction[i]
    for i in range(m):
        s = w[i]
        for k in range(m):
            s += M22bar[i, k] * v2[k]
        tau[i] = s
    return deficit


@kernel
def _torque_one(q, v, M, bias, potential, settings, rest, kick_direction, wrap, passive, active, work, tau):
    """:func:`energy_torque` with its buffers in one array (v2 first)."""
    l, m = passive.size, active.size
    o = m
    A = work[o:o + l * l].reshape((l, l))
    o += l * l
    X = work[o:o + (m + 1) * l].reshape((m + 1, l))
    o += (m + 1) * l
    M22bar = work[o:o + m * m].reshape((m, m))
    o += m * m
    w = work[o:o + m]
    o += m
    D = work[o:o + m * m].reshape((m, m))
    return energy_torque(q, v, M, bias, potential, settings, rest, kick_direction, wrap, passive, active,
                         A, X, M22bar, w, D, work[:m], tau)


class EnergyLaw:
    """The compiled energy outer loop and collocated torque of one controller.

    Parameters
    ----------
    settings
        (goal energy (J), energy range (J), gain k, kp (1/s^2), kv (1/s),
        pump (1/s), kick (1/s^2), band) as a float array (8,).
    kick_direction
        The first move's direction of the active joints (m,).
    wrap
        Which active joints are angles.
    passive, active
        Joint indices of q1 and q2.
    """

    def __init__(self, settings: np.ndarray, kick_direction: np.ndarray, wrap: np.ndarray, passive: np.ndarray,
                 active: np.ndarray) -> None:
        l, m = passive.size, active.size
        self._constants = (settings, kick_direction, wrap, passive, active)
        self._work = np.zeros(m + l * l + (m + 1) * l + 2 * m * m + m)
        self._m = m

    def torque(self, q, v, M, bias, potential: float, rest: np.ndarray) -> tuple[np.ndarray, float]:
        """Torques (m,) at one checked state with the spring at ``rest``,
        and the energy deficit e in [0, 1]."""
        tau = np.empty(self._m)
        settings, kick_direction, wrap, passive, active = self._constants
        deficit = _torque_one(q, v, M, bias, potential, settings, rest, kick_direction, wrap, passive, active,
                              self._work, tau)
        return tau, deficit

    def last_commanded(self) -> np.ndarray:
        """A copy of the last call's commanded active accelerations v2."""
        return self._work[:self._m].copy()
