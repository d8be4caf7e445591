"""Physical checks of a model's inertias, before anything is computed with them."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin

from ..exceptions import ModelError, UnderactWarning
from .joints import link_name

__all__ = ["check_inertias"]

#: How far (relative to the largest principal inertia) the largest may exceed
#: the sum of the other two before it is warned about: published files round
#: the equalities of flat plates, and a square plate's 1/3, 1/3, 2/3 written
#: 0.333, 0.333, 0.667 exceeds by 0.15 %; no mass distribution is off by 1 %.
TRIANGLE_TOLERANCE = 1e-2

#: Largest mass-matrix entry computed with (kg m^2, or kg): far beyond any
#: robot, and its square still a float.
HUGE = 1e100


def check_inertias(model: pin.Model, data: pin.Data, source: str) -> None:
    """Refuse what leaves the dynamics undefined, naming the link: a negative
    or non-finite mass, or an M(q) that is not positive definite (a joint
    that moves no inertia, say). A link inertia tensor that is not positive
    semi-definite, or whose principal inertias break the triangle
    inequality (each at most the sum of the other two: no mass distribution
    has them), is physically impossible but computable: warned about (a
    slender link's near-zero principal inertia rounded below zero, often)."""
    for j in range(1, model.njoints):
        body = model.inertias[j]
        link = link_name(model, j)
        rotational = np.asarray(body.inertia)
        if not (np.isfinite(body.mass) and np.all(np.isfinite(rotational))):
            raise ModelError(f"{source}: link {link!r} has a non-finite mass or inertia")
        if body.mass < 0:
            raise ModelError(f"{source}: link {link!r} has mass {body.mass:g} kg; masses must be >= 0")
        principal = np.linalg.eigvalsh(rotational)
        flaw = _impossibility(principal)
        if flaw:
            warnings.warn(f"{source}: link {link!r} has an inertia tensor that {flaw} (principal inertias "
                          f"{np.round(principal, 6).tolist()} kg m^2): physically impossible, used as written",
                          UnderactWarning, stacklevel=4)
    _check_mass_matrix(model, data, source)


def _impossibility(principal: np.ndarray) -> str:
    """What makes ascending principal inertias impossible, or ""."""
    if principal[0] < -1e-12 * max(1.0, abs(principal[-1])):
        return "is not positive semi-definite"
    # the largest is the one that can exceed the others' sum; 1e-12 kg m^2
    # as above, for the near-zero inertias of massless links
    if principal[2] - principal[0] - principal[1] > TRIANGLE_TOLERANCE * principal[2] + 1e-12:
        return ("breaks the triangle inequality (its largest principal inertia exceeds the sum of the other "
                "two)")
    return ""


def _check_mass_matrix(model: pin.Model, data: pin.Data, source: str) -> None:
    """M may be singular at special configurations (a spherical pendulum's
    yaw at q = 0); it must be regular somewhere: q = 0 and three more."""
    offsets = np.random.default_rng(0).uniform(-1.0, 1.0, (4, model.nv)) * [[0.0], [1.0], [2.0], [3.0]]
    masses = [pin.crba(model, data, pin.integrate(model, pin.neutral(model), offset)) for offset in offsets]
    largest = max(float(np.max(np.abs(M))) for M in masses)
    if not largest < HUGE:  # squared (a singular value's square, an energy) it would overflow
        raise ModelError(f"{source}: the mass matrix M(q) has entries of {largest:.3g} (kg, m): too large to compute "
                         "with; are the masses, inertias and lengths in SI units?")

    def negligible(value: float, M: np.ndarray) -> bool:
        return value <= 1e-12 * max(1.0, float(np.max(np.diag(M))))

    if not all(negligible(np.linalg.eigvalsh(M)[0], M) for M in masses):
        return
    still = [model.names[j] for j in range(1, model.njoints)
             if all(negligible(M[model.idx_vs[j], model.idx_vs[j]], M) for M in masses)]
    which = (f": joint(s) {still} move no mass or inertia (link(s) "
             f"{[link_name(model, model.getJointId(name)) for name in still]})" if still else "")
    raise ModelError(f"{source}: the mass matrix M(q) is singular or indefinite at every configuration "
                     f"tried{which}; check the links' masses and inertias")
