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

    Attributes
    ----------
    t : numpy.ndarray
        Times (N,) (s), decreasing for a backward solution.
    x : numpy.ndarray
        States (N, dimension), ordered as ``zero_dynamics.state_names``;
        angles unwrapped.
    zero_dynamics : ZeroDynamics
        The zero dynamics solved.
    kind : str
        What the curve is, for plotting.
    """

    t: np.ndarray
    x: np.ndarray
    zero_dynamics: ZeroDynamics = field(repr=False)
    kind: str = "trajectory"

    def __repr__(self) -> str:
        return (f"ZeroDynamicsResponse({self.kind}, {len(self.t)} samples, t = {self.t[0]:g}..{self.t[-1]:g} s, "
                f"state={list(self.zero_dynamics.state_names)})")

    def wrapped(self, lower: float = -np.pi) -> np.ndarray:
        """``x`` with its angles wrapped to ``[lower, lower + 2 pi)``.

        Parameters
        ----------
        lower
            Lower end of the window (rad, default -pi).

        Returns
        -------
        numpy.ndarray
            A copy of ``x`` (N, dimension) with the angle entries wrapped.
        """
        return self.zero_dynamics.wrap(self.x, lower)


def _defined(zero_dynamics: ZeroDynamics):
    """The vector field, raising :class:`SimulationError` where the state
    has escaped so far that the field is no longer defined (an overflow, or
    a singular solve: the reference's gain on q1dot vanishes as it grows)."""
    def field(t, x):
        try:
            with np.errstate(over="raise", invalid="raise"):
                xdot = zero_dynamics(t, x)
        except (np.linalg.LinAlgError, FloatingPointError) as err:
            xdot, reason = None, str(err)
        if xdot is None or not np.all(np.isfinite(xdot)):
            raise SimulationError(
                f"the zero dynamics {zero_dynamics!r} are not defined near t = {t:g} s, x = "
                f"{np.asarray(x).tolist()} ({reason if xdot is None else 'a non-finite derivative'}): the state "
                "escapes there; pass bound= to stop a curve that leaves a region")
        return xdot

    return field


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

    Parameters
    ----------
    zero_dynamics
        The vector field, eq. (27) or (50).
    x0
        Initial state (dimension,), ordered as ``zero_dynamics.state_names``.
    t_final
        End time (s); below ``t0`` to integrate backward.
    t0
        Start time (s).
    samples
        Number of evenly spaced output times from ``t0`` to ``t_final``
        (default None: the solver's own steps).
    bound
        Largest |x_i| of the non-angle entries (in their units, rad/s...)
        before the integration stops (default None, or inf: no bound).
    rtol, atol
        Relative and absolute tolerances of LSODA.
    kind
        Label of the curve (``"trajectory"``, ``"stable manifold"`` or
        ``"unstable manifold"``), copied to the result.

    Returns
    -------
    ZeroDynamicsResponse
        The solution, ending early where it leaves ``bound``.

    Raises
    ------
    SimulationError
        The solver fails (the message names the time and state reached).
    InputError
        ``x0`` is not ``dimension`` finite numbers, a non-finite time, a bad
        ``samples`` or ``bound``, or a reference the zero dynamics refuse.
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
    sol = solve_ivp(_defined(zero_dynamics), (t0, t_final), x0, method="LSODA", t_eval=t_eval,
                    rtol=rtol, atol=atol, events=events)
    if sol.status < 0:
        where = sol.y[:, -1].tolist() if sol.y.size else x0.tolist()
        raise SimulationError(
            f"integrating {zero_dynamics!r} failed near t = {sol.t[-1] if sol.t.size else t0:g}, "
            f"x = {where}: {sol.message}"
        )
    return ZeroDynamicsResponse(sol.t, sol.y.T, zero_dynamics, kind)
