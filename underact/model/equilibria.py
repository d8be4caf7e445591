"""Configurations of extreme potential energy: where a system hangs, where it is upright."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError
from .coordinates import Coordinates, wrap_angles

__all__ = ["potential_extremum", "gravity_free"]

#: A joint's gravity force (or torque) below this fraction of the weight it
#: carries (at its lever) counts as none: a URDF's rounded rotation
#: (rpy="0 1.5708 0") tilts a level rail by 3.7e-6 rad, and asking for an
#: exact zero left such a rail to roll off to 1e24 m.
NO_WORK = 1e-5


def gravity_free(model: pin.Model, data: pin.Data, coordinates: Coordinates, starts: tuple[np.ndarray, np.ndarray],
                 angles: np.ndarray) -> np.ndarray:
    """Which coordinates gravity does no work along (n,) bool, at eight
    configurations drawn in ``starts`` (lower, upper): a gravity force
    below :data:`NO_WORK` of the weight the joint carries (a prismatic one,
    ``angles`` False), a gravity torque below that of the weight at its
    centre of mass's distance (a revolute one). A cart's level rail, a
    Furuta pendulum's vertical arm axis, a wheel turning about its centre of
    mass, every joint at g = 0: a joint gravity acts on has no gravity
    torque only on a set of measure zero. None is flagged when gravity
    overflows, which the search then names."""
    rng = np.random.default_rng(1)
    g = np.linalg.norm(model.gravity.linear)
    phi, scale = [], []
    for _ in range(8):
        q = coordinates.to_pinocchio(rng.uniform(*starts))
        phi.append(pin.computeGeneralizedGravity(model, data, q))
        pin.centerOfMass(model, data, q, True)  # each joint's subtree: data.mass, data.com in the joint's frame
        scale.append([data.mass[j] * g * (np.linalg.norm(data.com[j]) if angles[model.idx_vs[j]] else 1.0)
                      for j in range(1, model.njoints)])
    phi, scale = np.abs(phi), np.max(scale, axis=0)
    if not np.all(np.isfinite(phi)):
        return np.zeros(phi.shape[1], dtype=bool)
    return np.all(phi <= NO_WORK * scale + 1e-12 * max(1.0, scale.max(initial=0.0)), axis=0)


def potential_extremum(model: pin.Model, data: pin.Data, coordinates: Coordinates,
                       starts: tuple[np.ndarray, np.ndarray], limits: list[tuple[float | None, float | None]],
                       angles: np.ndarray, sign: float, free: np.ndarray) -> np.ndarray:
    """The configuration of least (``sign`` +1) or greatest (-1) potential
    energy: L-BFGS-B from eight starts drawn in ``starts`` (lower, upper),
    within ``limits`` (per coordinate, None for unbounded), then Newton
    steps on phi(q) = 0 over the coordinates off their limits (see
    :func:`_polish`); the coordinates flagged in ``angles`` wrapped to
    [-pi, pi). The potential does not depend on the coordinates flagged
    ``free`` (:func:`gravity_free`), so any value is an extremum: they are
    held at 0, or at the limit nearest it. ``data`` is the model's
    workspace (a long chain's costs hundreds of MB: one is reused).

    Raises :class:`ModelError` when no start has a finite potential energy
    (an overflowing gravity, say), or when the energy has no extremum: it
    falls without bound along a prismatic joint without limits."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(0)
    best, best_value = None, np.inf
    limits, starts = _held(limits, starts, free)

    def objective(q):
        qp = coordinates.to_pinocchio(q)
        value = sign * pin.computePotentialEnergy(model, data, qp)
        grad = sign * pin.computeGeneralizedGravity(model, data, qp)
        return value, grad

    for _ in range(8):
        res = minimize(objective, rng.uniform(*starts), jac=True, method="L-BFGS-B", bounds=limits)
        if res.fun < best_value - 1e-12:
            best, best_value = res.x, res.fun
    if best is None:
        raise ModelError(f"the potential energy is not finite anywhere tried (|g| = "
                         f"{np.max(np.abs(model.gravity.linear)):g} m/s^2 overflows it)")
    best = wrap_angles(_polish(model, data, coordinates, best, limits), angles)
    _check_bounded(model, data, coordinates, best, limits, angles, sign)
    best[np.abs(best) < 1e-9] = 0.0
    return best


def _held(limits: list[tuple[float | None, float | None]], starts: tuple[np.ndarray, np.ndarray],
          free: np.ndarray) -> tuple[list, tuple[np.ndarray, np.ndarray]]:
    """The search's bounds and start ranges with each ``free`` coordinate
    held at 0, or at the limit nearest it."""
    limits, (lower, upper) = list(limits), (starts[0].copy(), starts[1].copy())
    for i in np.flatnonzero(free):
        low, high = limits[i]
        rest = min(max(0.0, -np.inf if low is None else low), np.inf if high is None else high)
        limits[i], lower[i], upper[i] = (rest, rest), rest, rest
    return limits, (lower, upper)


def _check_bounded(model: pin.Model, data: pin.Data, coordinates: Coordinates, q: np.ndarray,
                   limits: list[tuple[float | None, float | None]], angles: np.ndarray, sign: float) -> None:
    """:class:`ModelError` naming a prismatic joint without limits whose
    gravity force has not vanished at the search's end: along it the
    energy has no extremum (a vertical rail), and the search ran off."""
    phi = pin.computeGeneralizedGravity(model, data, coordinates.to_pinocchio(q))
    weight = sum(inertia.mass for inertia in model.inertias[1:]) * np.linalg.norm(model.gravity.linear)
    force = NO_WORK * max(1.0, weight)
    for i, ((lower, upper), angle) in enumerate(zip(limits, angles)):
        if not angle and lower is None and upper is None and not abs(phi[i]) <= force:
            raise ModelError(f"the potential energy has no {'maximum' if sign < 0 else 'minimum'}: it keeps "
                             f"{'rising' if sign < 0 else 'falling'} along prismatic joint {model.names[i + 1]!r}, "
                             "which gravity acts on and which has no position limits; give it limits")


def _polish(model: pin.Model, data: pin.Data, coordinates: Coordinates, q: np.ndarray,
            limits: list[tuple[float | None, float | None]]) -> np.ndarray:
    """Newton steps on the gravity torque phi(q) = 0 (a few digits more than
    the optimizer gives) over the coordinates off their limits: at a limit
    the extremum is the limit's, where phi need not vanish (a prismatic
    joint pushed to its stop), and a step there ran off to 1e13 m. The
    steps are kept only if they stay within the limits and shrink phi."""
    free = np.array([not _at_limit(x, *bounds) for x, bounds in zip(q, limits)])
    if not free.any():
        return q

    def gravity(q):
        return pin.computeGeneralizedGravity(model, data, coordinates.to_pinocchio(q))[free]

    start, polished = gravity(q), q.copy()
    for _ in range(20):
        phi = gravity(polished)
        if np.max(np.abs(phi)) < 1e-13:
            break
        jac = pin.computeGeneralizedGravityDerivatives(model, data, coordinates.to_pinocchio(polished))
        polished[free] -= np.linalg.lstsq(jac[np.ix_(free, free)], phi, rcond=None)[0]
    within = all(_inside(x, *bounds) for x, bounds in zip(polished, limits))
    if within and np.max(np.abs(gravity(polished))) <= np.max(np.abs(start)):
        return polished
    return q


def _at_limit(x: float, lower: float | None, upper: float | None) -> bool:
    return any(bound is not None and abs(x - bound) <= 1e-9 * (1.0 + abs(bound)) for bound in (lower, upper))


def _inside(x: float, lower: float | None, upper: float | None) -> bool:
    return (lower is None or x >= lower) and (upper is None or x <= upper)
