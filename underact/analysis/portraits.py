"""Phase portraits of the zero dynamics: trajectories from a grid of
starts, plus the separatrices (stable and unstable manifolds) of every saddle."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._checks import positive_number
from .equilibria import Equilibrium, find_equilibria
from .response import ZeroDynamicsResponse, integrate
from .zero_dynamics import ZeroDynamics

__all__ = ["PhasePortrait", "phase_portrait"]



@dataclass(frozen=True)
class PhasePortrait:
    """Trajectories of the zero dynamics, the separatrices of its saddles and its equilibria.

    Attributes
    ----------
    zero_dynamics : ZeroDynamics
        The zero dynamics drawn.
    trajectories : list of ZeroDynamicsResponse
        A forward (and, with ``backward``, a backward) solution from each
        initial state.
    separatrices : list of ZeroDynamicsResponse
        The stable and unstable manifolds of the saddles.
    equilibria : list of Equilibrium
        The equilibria, classified.
    """

    zero_dynamics: ZeroDynamics = field(repr=False)
    trajectories: list[ZeroDynamicsResponse]
    separatrices: list[ZeroDynamicsResponse]
    equilibria: list[Equilibrium]

    def __repr__(self) -> str:
        kinds = ", ".join(dict.fromkeys(e.kind for e in self.equilibria)) or "none"
        return (f"PhasePortrait({len(self.trajectories)} trajectories, {len(self.separatrices)} separatrices, "
                f"{len(self.equilibria)} equilibria ({kinds}))")


def phase_portrait(
    zero_dynamics: ZeroDynamics,
    initial_states: Sequence,
    duration: float,
    backward: bool = True,
    bound: float | None = None,
    equilibria: list[Equilibrium] | None = None,
    separatrices: bool = True,
    separatrix_duration: float | None = None,
    samples: int = 400,
) -> PhasePortrait:
    """Integrate the zero dynamics from each of ``initial_states``.

    Each start is integrated for ``duration`` seconds forward, and backward
    too when ``backward`` (so the curve through it is drawn whole). For
    every saddle (with ``separatrices``), the one-dimensional stable and
    unstable manifolds of its real eigenvalues are traced from ``1e-5``
    along each eigenvector, both ways, for ``separatrix_duration`` (default
    ``duration``) plus the time ``ln(1e5) / |lambda|`` to leave the saddle:
    the separatrices of the portrait. ``bound`` stops a curve leaving the
    window (see :func:`integrate`). Angles are left unwrapped; plot them on
    the cylinder with :meth:`ZeroDynamicsResponse.wrapped`.

    Parameters
    ----------
    zero_dynamics
        The vector field, eq. (27) or (50).
    initial_states
        Starts, one state (dimension,) or rows (k, dimension).
    duration
        Integration time of each start, each way (s), > 0.
    backward
        Integrate backward from each start too.
    bound
        Largest |x_i| of the non-angle entries before a curve stops (None:
        no bound).
    equilibria
        The equilibria, when already known (default: :func:`find_equilibria`
        at t = 0).
    separatrices
        Trace the stable and unstable manifolds of every saddle.
    separatrix_duration
        Integration time of each separatrix beyond leaving its saddle (s;
        default ``duration``).
    samples
        Output times per trajectory (four times as many per separatrix).

    Returns
    -------
    PhasePortrait
        The trajectories, separatrices and equilibria.

    Raises
    ------
    InputError
        A non-positive ``duration``, or a start of the wrong size.
    SimulationError
        An integration fails.
    """
    zd = zero_dynamics
    duration = positive_number(duration, "duration")
    equilibria = find_equilibria(zd) if equilibria is None else equilibria
    spans = [duration, -duration] if backward else [duration]
    trajectories = [integrate(zd, x0, span, samples=samples, bound=bound)
                    for x0 in np.atleast_2d(np.asarray(initial_states, dtype=float)) for span in spans]
    separatrix_duration = duration if separatrix_duration is None else separatrix_duration
    manifolds = [
        curve
        for eq in equilibria if separatrices and "saddle" in eq.kind
        for curve in _separatrices(zd, eq, separatrix_duration, bound, samples)
    ]
    return PhasePortrait(zd, trajectories, manifolds, equilibria)


def _separatrices(zd, eq: Equilibrium, duration, bound, samples) -> list[ZeroDynamicsResponse]:
    values, vectors = np.linalg.eig(eq.jacobian)
    curves = []
    for lam, vec in zip(values, vectors.T):
        if abs(lam.imag) > 1e-9 or abs(lam.real) < 1e-9:
            continue
        unstable = lam.real > 0
        direction = np.real(vec) / np.linalg.norm(np.real(vec))
        kind = "unstable manifold" if unstable else "stable manifold"
        # time to grow from the 1e-5 offset to order one, plus the portrait's duration
        span = duration + np.log(1e5) / abs(lam.real)
        span = span if unstable else -span
        for sign in (1.0, -1.0):
            curves.append(integrate(zd, eq.state + sign * 1e-5 * direction, span,
                                    samples=4 * samples, bound=bound, kind=kind))
    return curves
