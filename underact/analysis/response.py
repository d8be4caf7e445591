"""Solutions of the zero dynamics: integration with ``scipy.integrate.solve_ivp``."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from .._checks import finite_number, finite_vector, positive_integer, positive_number
from ..exceptions import SimulationError
from .zero_dynamics import ZeroDynamics

__all__ = ["ZeroDynamicsResponse", "integrate"]



@dataclass(frozen=True)
class ZeroDynamicsResponse:
    """A solution of the zero dynamics: ``t`` (N,), ``x`` (N, dimension).

    ``kind`` is ``"trajectory"``, ``"stable manifold"`` or
    ``"unstable manifold"`` (separatrices of a saddle).
    """

    t: np.ndarray
    x: np.ndarray
    zero_dynamics: ZeroDynamics = field(repr=False)
    kind: str = "trajectory"

    def wrapped(self, lower: float = -np.pi) -> np.ndarray:
        """``x`` with its angles wrapped to ``[lower, lower + 2 pi)``."""
        return self.zero_dynamics.wrap(self.x, lower)


def integrate(
    zero_dynamics: ZeroDynamics,
    x0,
    t_final: float,
    t0: float = 0.0,
    samples: int | None = None,
    bound: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    kind: str = "trajectory",
) -> ZeroDynamicsResponse:
    """Solve ``xdot = zero_dynamics(t, x)`` from ``x(t0) = x0`` to ``t_final``.

    ``t_final < t0`` integrates backward in time. ``samples`` evenly spaced
    output times (default: the solver's own steps). With ``bound``, the
    integration stops early when a non-angle entry of x exceeds it in
    magnitude (the trajectory leaves the window of a phase portrait, or
    escapes). Uses ``solve_ivp`` with LSODA, which switches to a stiff
    method where the jerk equation (54) stiffens (large q1dot flattens the
    arctan and shrinks its jerk coefficient).

    Raises
    ------
    SimulationError
        The solver fails (the message names the time and state reached).
    """
    t0, t_final = finite_number(t0, "t0"), finite_number(t_final, "t_final")
    x0 = finite_vector(x0, zero_dynamics.dimension, f"x0 = {list(zero_dynamics.state_names)}")
    zero_dynamics(t0, x0)  # the reference's output checked, with a clear error
    t_eval = None if samples is None else np.linspace(t0, t_final, positive_integer(samples, "samples"))
    events = None
    if bound is not None and bound != np.inf:  # inf: no bound
        bound = positive_number(bound, "bound")
        free = ~zero_dynamics.angles

        def leaves(t, x):
            return bound - np.max(np.abs(x[free]))

        leaves.terminal = True
        events = leaves
    sol = solve_ivp(zero_dynamics, (t0, t_final), x0, method="LSODA", t_eval=t_eval,
                    rtol=rtol, atol=atol, events=events)
    if sol.status < 0:
        where = sol.y[:, -1].tolist() if sol.y.size else x0.tolist()
        raise SimulationError(
            f"integrating {zero_dynamics!r} failed near t = {sol.t[-1] if sol.t.size else t0:g}, "
            f"x = {where}: {sol.message}"
        )
    return ZeroDynamicsResponse(sol.t, sol.y.T, zero_dynamics, kind)
