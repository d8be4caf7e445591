"""The swing-up references of the active joints, compiled: the arctan law
(53) and its energy-shaping variant, with the locked velocity and the
gravity ratio they are built from."""

from __future__ import annotations

import numpy as np

from ._jit import inlined, kernel
from .linalg import solve_passive_block

__all__ = ["ArctanLaw", "EnergyShapingLaw", "locked_velocity_of", "gravity_ratio_of", "interpolate"]


@inlined
def interpolate(x, xs, ys):
    """``numpy.interp(x, xs, ys)`` for one x (xs increasing; ys may be a
    strided column), by the same formula, without allocating."""
    last = xs.size - 1
    if x <= xs[0]:
        return ys[0]
    if x >= xs[last]:
        return ys[last]
    low, high = 0, last
    while high - low > 1:  # xs[low] <= x < xs[high]
        middle = (low + high) // 2
        if xs[middle] <= x:
            low = middle
        else:
            high = middle
    slope = (ys[high] - ys[low]) / (xs[high] - xs[low])
    return slope * (x - xs[low]) + ys[low]


@inlined
def arctan_position(v, passive, driver, gain, scaled_alpha, out):
    """The swing-up reference (53), ``q2d = 2 alpha / pi * atan(gain * driver q1dot)``."""
    for i in range(out.size):
        drive = 0.0
        for j in range(passive.size):
            drive += driver[i, j] * v[passive[j]]
        out[i] = scaled_alpha[i] * np.arctan(gain * drive)


@kernel
def _arctan_rows(V, passive, driver, gain, scaled_alpha, out):
    """:func:`arctan_position` for each row of stacked velocities."""
    for k in range(V.shape[0]):
        arctan_position(V[k], passive, driver, gain, scaled_alpha, out[k])


@inlined
def locked_velocity(M, v, passive, A, momentum, u):
    """The passive momentum ``p1 = M11 q1dot + M12 q2dot`` into ``momentum``
    and the locked velocity ``u = M11^-1 p1`` into ``u``; returns the locked
    kinetic energy ``1/2 p1^T u``. ``A`` (l, l) is a work buffer."""
    l = passive.size
    for i in range(l):
        s = 0.0
        for j in range(v.size):
            s += M[passive[i], j] * v[j]
        momentum[i] = s
        u[i] = s
    solve_passive_block(M, passive, A, u)
    kinetic = 0.0
    for i in range(l):
        kinetic += 0.5 * momentum[i] * u[i]
    return kinetic


@inlined
def gravity_ratio(M, phi, passive, active, A, psi, ratio):
    """``ratio = -phi2bar psi^T / |psi|^2`` (m, l) with ``psi = M11^-1 phi1``
    and ``phi2bar = phi2 - M21 psi`` (eq. 8); returns ``|psi|^2`` (the ratio
    is 0/0 where it vanishes, and left unset at exactly 0)."""
    l, m = passive.size, active.size
    for i in range(l):
        psi[i] = phi[passive[i]]
    solve_passive_block(M, passive, A, psi)
    size = 0.0
    for i in range(l):
        size += psi[i] * psi[i]
    if size > 0.0:
        for i in range(m):
            phi2bar = phi[active[i]]
            for j in range(l):
                phi2bar -= M[active[i], passive[j]] * psi[j]
            for j in range(l):
                ratio[i, j] = -phi2bar * psi[j] / size
    return size


@inlined
def energy_shaping_position(v, M, potential, M_centred, phi_centred, passive, active, goal_energy,
                            energy_range, rest, rest_norm, undefined_below, w0, gain, nudge, center,
                            scaled_alpha, A, momentum, u, psi, D, out):
    """The energy-shaping swing-up reference,
    ``q2d = center + scaled_alpha * atan(gain * e * (D u / w0 + nudge))``.

    ``e = (goal_energy - E_lock) / energy_range`` with ``E_lock`` the locked
    energy (:func:`locked_velocity` plus ``potential``); the pumping
    direction D is the :func:`gravity_ratio` of ``M_centred`` and
    ``phi_centred`` (the active joints at ``center``) over ``rest_norm``,
    or ``rest`` where ``|psi|^2 < undefined_below``. ``A``, ``momentum``,
    ``u``, ``psi`` and ``D`` are work buffers.
    """
    kinetic = locked_velocity(M, v, passive, A, momentum, u)
    deficit = (goal_energy - kinetic - potential) / energy_range
    size = gravity_ratio(M_centred, phi_centred, passive, active, A, psi, D)
    for i in range(active.size):
        drive = nudge
        for j in range(passive.size):
            direction = rest[i, j] if size < undefined_below else D[i, j] / rest_norm
            drive += direction * u[j] / w0
        out[i] = center[i] + scaled_alpha[i] * np.arctan(gain * deficit * drive)


@kernel
def _energy_shaping_rows(V, M, potential, M_centred, phi_centred, passive, active, goal_energy,
                             energy_range, rest, rest_norm, undefined_below, w0, gain, nudge, center,
                             scaled_alpha, out):
    """:func:`energy_shaping_position` for each row of stacked states."""
    l, m = passive.size, active.size
    A, momentum, u, psi, D = np.empty((l, l)), np.empty(l), np.empty(l), np.empty(l), np.empty((m, l))
    for k in range(V.shape[0]):
        energy_shaping_position(V[k], M[k], potential[k], M_centred[k], phi_centred[k], passive, active,
                                goal_energy, energy_range, rest, rest_norm, undefined_below, w0, gain,
                                nudge, center, scaled_alpha, A, momentum, u, psi, D, out[k])



@kernel
def _arctan_one(v, passive, driver, gain, scaled_alpha, out):
    """:func:`arctan_position` as an entry from Python."""
    arctan_position(v, passive, driver, gain, scaled_alpha, out)


@kernel
def _energy_shaping_one(v, M, potential, M_centred, phi_centred, passive, active, goal_energy, energy_range,
                        rest, rest_norm, undefined_below, w0, gain, nudge, center, scaled_alpha, work, out):
    """:func:`energy_shaping_position` with its buffers in one array."""
    l, m = passive.size, active.size
    energy_shaping_position(v, M, potential, M_centred, phi_centred, passive, active, goal_energy,
                            energy_range, rest, rest_norm, undefined_below, w0, gain, nudge, center,
                            scaled_alpha, work[:l * l].reshape((l, l)), work[l * l:l * l + l],
                            work[l * l + l:l * l + 2 * l], work[l * l + 2 * l:l * l + 3 * l],
                            work[l * l + 3 * l:].reshape((m, l)), out)


@kernel
def _locked_velocity(M, v, passive, u):
    """:func:`locked_velocity` with its own buffers."""
    l = passive.size
    return locked_velocity(M, v, passive, np.empty((l, l)), np.empty(l), u)


@kernel
def _gravity_ratio(M, phi, passive, active, ratio):
    """:func:`gravity_ratio` with its own buffers."""
    l = passive.size
    return gravity_ratio(M, phi, passive, active, np.empty((l, l)), np.empty(l), ratio)


def locked_velocity_of(M: np.ndarray, v: np.ndarray, passive: np.ndarray) -> tuple[np.ndarray, float]:
    """The locked velocity ``u = M11^-1 p1`` (l,) and the locked kinetic energy ``1/2 p1^T u``."""
    u = np.empty(passive.size)
    kinetic = _locked_velocity(M, v, passive, u)
    return u, kinetic


def gravity_ratio_of(M: np.ndarray, phi: np.ndarray, passive: np.ndarray,
                     active: np.ndarray) -> tuple[np.ndarray, float]:
    """``-phi2bar psi^T / |psi|^2`` (m, l) and ``|psi|^2`` (see :func:`gravity_ratio`)."""
    ratio = np.zeros((active.size, passive.size))
    size = _gravity_ratio(M, phi, passive, active, ratio)
    return ratio, size


class ArctanLaw:
    """The compiled arctan reference (53) of one controller.

    Parameters
    ----------
    passive
        Passive joint indices.
    driver
        (m, l) weights of the passive velocities driving each active joint.
    gain
        Gain on the drive (s, per rad: the arctan's argument is dimensionless).
    scaled_alpha
        ``2 alpha / pi`` per active joint.
    """

    def __init__(self, passive: np.ndarray, driver: np.ndarray, gain: float, scaled_alpha: np.ndarray) -> None:
        self._constants = (passive, driver, gain, scaled_alpha)
        self._m = scaled_alpha.size

    def positions(self, v: np.ndarray) -> np.ndarray:
        """The reference (m,) at one velocity (n,), or (N, m) at stacked ones."""
        if v.ndim == 1:
            out = np.empty(self._m)
            _arctan_one(v, *self._constants, out)
        else:
            out = np.empty((len(v), self._m))
            _arctan_rows(v, *self._constants, out)
        return out


class EnergyShapingLaw:
    """The compiled energy-shaping reference of one controller; the
    constants are those of :func:`energy_shaping_position`, in its order
    from ``passive`` to ``scaled_alpha``."""

    def __init__(self, passive: np.ndarray, active: np.ndarray, goal_energy: float, energy_range: float,
                 rest: np.ndarray, rest_norm: float, undefined_below: float, w0: float, gain: float,
                 nudge: float, center: np.ndarray, scaled_alpha: np.ndarray) -> None:
        self._constants = (passive, active, goal_energy, energy_range, rest, rest_norm, undefined_below, w0,
                           gain, nudge, center, scaled_alpha)
        l, m = passive.size, active.size
        self._work = np.zeros(l * l + 3 * l + m * l)
        self._m = m

    def position(self, v, M, potential, M_centred, phi_centred) -> np.ndarray:
        """The reference (m,) at one checked state."""
        out = np.empty(self._m)
        _energy_shaping_one(v, M, potential, M_centred, phi_centred, *self._constants, self._work, out)
        return out

    def positions(self, V, M, potential, M_centred, phi_centred) -> np.ndarray:
        """The reference (N, m) at checked stacked states."""
        out = np.empty((len(V), self._m))
        _energy_shaping_rows(V, M, potential, M_centred, phi_centred, *self._constants, out)
        return out
