"""LQR balance at an equilibrium, from the linearization of the dynamics."""

from __future__ import annotations

import numpy as np
from scipy.linalg import LinAlgError, solve_continuous_are, solve_discrete_are

from .._checks import positive_number
from .._kernels.lqr import LQRLaw
from .._kernels.programs import LQRProgram
from ..exceptions import InputError
from ..model.scales import natural_frequency, torque_scale
from ..model.system import System
from .base import Controller, FixedDesign, angle_flags, checked_states

__all__ = ["LQR"]


class LQR(FixedDesign, Controller):
    """``tau = tau_eq - K (x - x_eq)``, the LQR of the linearization at an equilibrium.

    Continuous time (default): S solves the algebraic Riccati equation of
    ``(A, B) = system.linearize(q_eq, 0, tau_eq)`` and ``K = R^-1 B^T S``.
    With a control step ``dt``: the design is on the RK4 step map with the
    torque held, ``(A, B) = system.linearize_step(q_eq, 0, tau_eq, dt)``,
    whose discrete Riccati equation (with ``Q dt`` and ``R dt`` a step) S
    solves, and ``K = (R dt + B^T S B)^-1 B^T S A``; a time-varying LQR
    along a plan ends in this S. The angular entries of ``q - q_eq`` are
    wrapped to [-pi, pi), so the controller balances every copy of the
    equilibrium modulo 2 pi.

    Parameters
    ----------
    system
        The system.
    goal
        The equilibrium configuration (default: the upright one). It must be
        an equilibrium of the underactuated system: the passive gravity
        torque phi1(goal) must vanish.
    Q, R
        State and input weights, Q (2n, 2n) symmetric positive semidefinite
        on x = (q, v), R (m, m) symmetric positive definite (a scalar for
        m = 1). Defaults are dimensionless in the system's own scales, so
        they suit a small and a large robot alike:
        ``Q = diag(10 I, I / w0^2)``, ``R = I / (M g L)^2``
        (:mod:`underact.model.scales`).
    torque_limit
        Saturation per active joint (N m, or N for a prismatic joint), a
        scalar or one per active joint (None: unlimited).
    dt
        The control step (s) for a discrete-time design (None: continuous).

    Attributes
    ----------
    goal : numpy.ndarray
        The equilibrium q_eq (n,).
    tau_eq : numpy.ndarray
        The active torques phi2(goal) (m,) that hold it (N m).
    A, B : numpy.ndarray
        The linearization (2n, 2n) and (2n, m) at the goal.
    S : numpy.ndarray
        The Riccati solution (2n, 2n): ``(x - x_eq)^T S (x - x_eq)`` is the
        cost-to-go.
    K : numpy.ndarray
        The gain (m, 2n).

    Raises
    ------
    InputError
        The goal is not an equilibrium (phi1(goal) != 0), the weights have
        the wrong shape or are not symmetric semidefinite (Q) / definite
        (R), or the Riccati equation has no stabilizing solution.
    """

    mode = "balance"
    _fixed = ("goal", "tau_eq", "Q", "R", "dt", "A", "B", "S", "K")

    def __init__(self, system: System, goal=None, Q=None, R=None, torque_limit=None, dt: float | None = None) -> None:
        super().__init__(system, torque_limit)
        n, m = system.n, system.n_active
        goal = system.upright_configuration() if goal is None else system.check_state(goal)[0]
        self.goal = goal
        d = system.dynamics(goal, np.zeros(n))
        scale = max(1.0, float(np.max(np.abs(d.phi))))
        if np.max(np.abs(d.phi1)) > 1e-8 * scale:
            raise InputError(
                f"{system.source}: goal q = {goal.tolist()} is not an equilibrium: the passive "
                f"gravity torque phi1 = {d.phi1.tolist()} is not zero, and no active torque "
                "can hold it"
            )
        self.tau_eq = d.phi2.copy()
        w0, tau_s = natural_frequency(system), torque_scale(system)
        Q = np.diag(np.r_[np.full(n, 10.0), np.full(n, 1.0 / w0**2)]) if Q is None else _matrix(Q, "Q")
        R = np.eye(m) / tau_s**2 if R is None else np.atleast_2d(_matrix(R, "R"))
        if Q.shape != (2 * n, 2 * n) or R.shape != (m, m):
            raise InputError(f"Q must be {2*n}x{2*n} and R {m}x{m}, got {Q.shape} and {R.shape}")
        _check_weight(Q, "Q", definite=False)
        _check_weight(R, "R", definite=True)
        self.Q, self.R = Q, R
        self.dt = None if dt is None else positive_number(dt, "dt")
        try:
            if self.dt is None:
                self.A, self.B = system.linearize(goal, np.zeros(n), self.tau_eq)
                self.S = solve_continuous_are(self.A, self.B, Q, R)
                self.K = np.linalg.solve(R, self.B.T @ self.S)
            else:
                self.A, self.B = system.linearize_step(goal, np.zeros(n), self.tau_eq, self.dt)
                self.S = solve_discrete_are(self.A, self.B, Q * self.dt, R * self.dt)
                self.K = np.linalg.solve(R * self.dt + self.B.T @ self.S @ self.B, self.B.T @ self.S @ self.A)
        except (LinAlgError, ValueError) as err:
            raise InputError(
                f"{system.source}: no LQR at q = {goal.tolist()}: the Riccati equation has no "
                f"stabilizing solution ({err}); is the linearization stabilizable?"
            ) from None
        self._law = LQRLaw(goal, self.tau_eq, self.K, self.S, angle_flags(system, np.arange(n)))

    def cost_to_go(self, q, v) -> float | np.ndarray:
        """(x - x_eq)^T S (x - x_eq), the LQR value function (angles wrapped),
        for one state or a stack (one cost per state).

        Parameters
        ----------
        q, v
            One state (n,) or stacked states (N, n).

        Returns
        -------
        float or numpy.ndarray
            The cost, or one per state.
        """
        return self.value(*checked_states(self.system, q, v))

    def value(self, q: np.ndarray, v: np.ndarray) -> float | np.ndarray:
        """:meth:`cost_to_go` of checked float states, unchecked (the Supervisor's hot path).

        Parameters
        ----------
        q
            Joint positions (n,), or a stack (N, n), as float arrays (rad,
            or m).
        v
            Joint velocities of the same shape (rad/s, or m/s).

        Returns
        -------
        float or numpy.ndarray
            ``(x - x_eq)^T S (x - x_eq)``, angles wrapped, or one per state
            (N,).
        """
        return self._law.cost(q, v)

    def closed_loop_eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A - B K: all in the open left half plane (continuous
        time), or inside the unit circle (with ``dt``).

        Returns
        -------
        numpy.ndarray
            The 2n eigenvalues, complex (1/s; dimensionless with ``dt``).
        """
        return np.linalg.eigvals(self.A - self.B @ self.K)

    def compute(self, t, q, v):
        return self.law(t, q, v)

    def batch_torques(self, t, Q, V, dynamics, balancing):
        return self.saturate(self.law(t, Q, V))

    def law(self, t, q, v):
        """tau_eq - K (x - x_eq) for one checked state or a stack (needs no dynamics terms).

        Parameters
        ----------
        t
            Time (s); unused (the law is time-invariant).
        q
            Joint positions (n,), or a stack (N, n), as float arrays (rad,
            or m); angle errors are wrapped to [-pi, pi).
        v
            Joint velocities of the same shape (rad/s, or m/s).

        Returns
        -------
        numpy.ndarray
            Active torques (m,), or (N, m), in N m, before saturation.
        """
        return self._law.torque(q, v)

    def _program(self, rows: int = 1) -> LQRProgram:
        return LQRProgram(self.goal, self.tau_eq, np.ascontiguousarray(self.K), np.ascontiguousarray(self.S),
                          angle_flags(self.system, np.arange(self.system.n)), self._limit(), self._state_rows(rows))

    def __repr__(self) -> str:
        step = "" if self.dt is None else f", dt={self.dt:g}"
        return f"LQR(goal={np.round(self.goal, 6).tolist()}{step}{self._limit_repr()})"


def _matrix(value, label: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{label} must be a matrix of numbers, got {value!r}") from None


def _check_weight(W: np.ndarray, label: str, definite: bool) -> None:
    """LQR weights must be symmetric, Q positive semidefinite, R definite:
    otherwise S can be indefinite and x^T S x no longer measures distance."""
    if not (np.all(np.isfinite(W)) and np.allclose(W, W.T)):
        raise InputError(f"{label} must be finite and symmetric, got {W.tolist()}")
    smallest = np.linalg.eigvalsh(W).min()
    if smallest < (1e-300 if definite else -1e-12 * max(1.0, np.abs(W).max())):
        kind = "positive definite" if definite else "positive semidefinite"
        raise InputError(f"{label} must be {kind}, but has eigenvalue {smallest:.3g}")
