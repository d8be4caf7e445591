"""Configurations of extreme potential energy: where a system hangs, where it is upright."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from .system import System

__all__ = ["potential_extremum", "passive_rest"]


def potential_extremum(system: System, sign: float) -> np.ndarray:
    """The configuration of least (``sign`` +1) or greatest (-1) potential
    energy: L-BFGS-B from eight starts, then Newton steps on phi(q) = 0;
    angles wrapped to [-pi, pi)."""
    from scipy.optimize import minimize

    lower, upper = system.sampling_bounds()
    rng = np.random.default_rng(0)
    best, best_value = None, np.inf
    bounds = [(None, None) if j.kind == "continuous" or not np.isfinite(j.lower) else (j.lower, j.upper)
              for j in system.joints]

    def objective(q):
        qp = system.to_pinocchio(q)
        value = sign * pin.computePotentialEnergy(system.model, system.data, qp)
        grad = sign * pin.computeGeneralizedGravity(system.model, system.data, qp)
        return value, grad

    for _ in range(8):
        res = minimize(objective, rng.uniform(lower, upper), jac=True, method="L-BFGS-B", bounds=bounds)
        if res.fun < best_value - 1e-12:
            best, best_value = res.x, res.fun
    best = _polish(system, best)
    best = np.where(system.is_angle, system.wrap(best), best)
    best[np.abs(best) < 1e-9] = 0.0
    return best


def _polish(system: System, q: np.ndarray) -> np.ndarray:
    """Newton steps on the gravity torque phi(q) = 0 (a few digits more than
    the optimizer gives)."""
    for _ in range(20):
        qp = system.to_pinocchio(q)
        phi = pin.computeGeneralizedGravity(system.model, system.data, qp)
        if np.max(np.abs(phi)) < 1e-13:
            break
        jac = pin.computeGeneralizedGravityDerivatives(system.model, system.data, qp)
        q = q - np.linalg.lstsq(jac, phi, rcond=None)[0]
    return q


def passive_rest(system: System, active: np.ndarray) -> np.ndarray:
    """The configuration of lowest potential energy with the active joints
    held at ``active``: where the passive joints hang (several starts)."""
    from scipy.optimize import minimize

    p = system.passive_index
    q = np.zeros(system.n)
    q[system.active_index] = active

    def potential(x):
        q[p] = x
        qp = system.to_pinocchio(q)
        gravity = pin.computeGeneralizedGravity(system.model, system.data, qp)[p]
        return pin.computePotentialEnergy(system.model, system.data, qp), gravity

    lower, upper = system.sampling_bounds()
    starts = np.random.default_rng(0).uniform(lower[p], upper[p], (6, len(p)))
    best = min((minimize(potential, start, jac=True) for start in starts), key=lambda r: r.fun)
    q[p] = best.x
    return q.copy()
