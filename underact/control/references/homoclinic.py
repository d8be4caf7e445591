"""The passive-joint set point that steers the zero dynamics onto the goal's
homoclinic orbit (non-collocated swing-up)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..._checks import finite_number
from ..._kernels.programs import HomoclinicRef
from ...exceptions import InputError
from ...model.scales import natural_frequency
from ...model.system import System, check_system
from ..base import checked_states
from .base import Reference, rows_of

__all__ = ["HomoclinicReference"]


class HomoclinicReference(Reference):
    """A passive-joint set point that steers the zero dynamics (50) onto the
    homoclinic orbit of the goal (non-collocated swing-up):

    ``q1d = q1* + s * 2 alpha / pi * atan(gain * e * (u / w0 + nudge))``

    with q1* the goal's passive position, ``e = (H* - H) / (H* - min W)`` the
    deficit of the conserved energy H of (50) (:meth:`zero_dynamics_energy`;
    0 on the homoclinic orbit), ``u = p1 / M11`` the passive locked velocity
    and ``s = sign(-dphi1/dq1)`` at the goal. Holding q1* with (56) alone
    balances only for lucky gains; this moves the set point to correct the
    energy. Derivation: docs/derivations.md, section 6 ("Homoclinic reference").

    Parameters
    ----------
    system
        The system: one passive joint and one active joint that is an angle
        (only then is (50) one second-order equation with a conserved H).
    alpha
        Largest offset of the set point from q1* (rad).
    goal
        The goal configuration (n,) (a saddle of the zero dynamics).
    gain
        Dimensionless gain on ``e u / w0``, with ``w0 = sqrt(g / L)``.
    nudge
        Constant added to the drive ``u / w0`` (dimensionless): it moves the
        law off a rest where the passive joint already sits at q1*.
    samples
        Grid points over one turn of q2 for ``a``, ``mu`` and ``W``.

    Attributes
    ----------
    depth : float
        H* - min W, the energy range e is scaled by (H* = 0 at the goal).
    sign : float
        s, +1 or -1.
    w0 : float
        The natural frequency sqrt(g / L) (rad/s).

    Raises
    ------
    InputError
        Not one passive joint and one active angle, malformed ``alpha``,
        ``gain``, ``nudge`` or ``goal``, or a goal that is not a saddle of
        (50) (H has no lower level to steer from).

    Notes
    -----
    A feedback function of the state with no known derivatives: use it with
    the realizable outer loop (56). The nudge does not swing the Pendubot up
    (it stalls near hanging), which is why :func:`underact.swing_up` refuses
    the non-collocated method when the passive joint is not at the base.
    """

    output = "passive"

    has_derivatives = False

    def __init__(self, system: System, alpha: float, goal: np.ndarray, gain: float = 3.0,
                 nudge: float = 0.05, samples: int = 721) -> None:
        check_system(system)
        if system.n_passive != 1 or system.n_active != 1 or not system.is_angle[system.active_index[0]]:
            raise InputError(
                f"{system.source}: HomoclinicReference needs one passive joint and one active "
                f"angle (got {system.n_passive} passive, {system.n_active} active): only then are "
                "the zero dynamics (50) one equation on a circle with a conserved energy"
            )
        self.system = system
        self.alpha = finite_number(alpha, "alpha")
        self.gain = finite_number(gain, "gain")
        self.nudge = finite_number(nudge, "nudge")
        goal, _ = system.check_state(goal)
        self.goal = goal
        self.w0 = natural_frequency(system)
        self._grid, self._a, self._mu, self._W = self._tables(samples)
        self.depth = -float(self._W.min())  # H* = W(q2*) = 0
        if not self.depth > 0:
            raise InputError(f"{system.source}: the goal is not a saddle of the zero dynamics (50): "
                             "H has no lower level to steer from")
        self.sign = self._inversion_sign()
        self.size = 1
        self._zeros = np.zeros(1)
        self._scaled_alpha = 2.0 / np.pi * self.alpha

    def _tables(self, samples: int) -> tuple[np.ndarray, ...]:
        """a, mu and W of (50) on a grid of q2 over one turn centred on the goal."""
        from scipy.integrate import cumulative_trapezoid

        system, blocks = self.system, self.system.blocks
        centre = float(self.goal[system.active_index][0])
        grid = np.linspace(centre - np.pi, centre + np.pi, samples)
        a, b, c = np.empty(samples), np.empty(samples), np.empty(samples)
        q, unit, zero = self.goal.copy(), np.zeros(system.n), np.zeros(system.n)
        unit[system.active_index] = 1.0
        for k, x in enumerate(grid):
            q[system.active_index] = x
            qp = system.to_pinocchio(q).copy()
            gravity = pin.computeGeneralizedGravity(system.model, system.data, qp)
            a[k] = pin.crba(system.model, system.data, qp)[blocks.M12][0, 0]
            b[k] = (pin.rnea(system.model, system.data, qp, unit, zero) - gravity)[blocks.q1][0]
            c[k] = gravity[blocks.q1][0]
        middle = samples // 2
        log_mu = cumulative_trapezoid(2.0 * b / a, grid, initial=0.0)
        mu = np.exp(log_mu - log_mu[middle])
        W = cumulative_trapezoid(mu * c / a, grid, initial=0.0)
        return grid, a, mu, W - W[middle]

    def _inversion_sign(self) -> float:
        """sign(-dphi1/dq1) at the goal: +1 when gravity tips the passive joint away."""
        system, blocks = self.system, self.system.blocks
        step = np.zeros(system.n)
        step[system.passive_index] = 1e-6
        up, down = (pin.computeGeneralizedGravity(system.model, system.data,
                                                  system.to_pinocchio(self.goal + d))[blocks.q1][0]
                    for d in (step, -step))
        return 1.0 if up < down else -1.0

    def zero_dynamics_energy(self, q: np.ndarray, v: np.ndarray) -> float | np.ndarray:
        """H of (50) at (q, v), 0 on the goal's homoclinic orbit.

        ``H = 1/2 mu (p1 / a)^2 + W(q2)`` with ``p1 = M11 q1dot + M12 q2dot``
        and a, mu, W tabulated at q1 = q1* (docs/derivations.md, section 6).

        Parameters
        ----------
        q
            Joint positions (n,), or a stack (N, n), as float arrays (rad);
            q2 is read modulo 2 pi. Not checked.
        v
            Joint velocities of the same shape (rad/s).

        Returns
        -------
        float or numpy.ndarray
            H in 1/s^2 (mu is normalized to 1 at the goal), or one per
            state (N,).
        """
        return rows_of(lambda qi, vi: np.float64(self._energy_and_velocity(qi, vi)[0]), q, v)

    def _energy_and_velocity(self, q: np.ndarray, v: np.ndarray,
                             M: np.ndarray | None = None) -> tuple[float, float]:
        """H and the locked velocity u at one state (q2 wrapped onto the grid);
        M, the mass matrix at q, is computed when not given."""
        system, blocks = self.system, self.system.blocks
        if M is None:
            M = pin.crba(system.model, system.data, system.to_pinocchio(q))
        momentum = float(M[blocks.M11][0] @ v[blocks.q1] + M[blocks.M12][0] @ v[blocks.q2])
        grid = self._grid
        x = grid[0] + np.remainder(q[system.active_index][0] - grid[0], 2.0 * np.pi)
        a, mu, W = (np.interp(x, grid, table) for table in (self._a, self._mu, self._W))
        return 0.5 * mu * (momentum / a) ** 2 + W, momentum / M[blocks.M11][0, 0]

    def _position(self, q: np.ndarray, v: np.ndarray, M: np.ndarray | None) -> np.ndarray:
        """q1d at one state."""
        energy, u = self._energy_and_velocity(q, v, M)
        deficit = -energy / self.depth
        drive = u / self.w0 + self.nudge
        offset = self.sign * self._scaled_alpha * np.arctan(self.gain * deficit * drive)
        return self.goal[self.system.passive_index] + offset

    def __call__(self, t, q, v):
        return self.evaluate(t, *checked_states(self.system, q, v), None)

    def evaluate(self, t, q, v, M):
        # the controller's M: no second CRBA per control step
        if q.ndim == 1:
            return self._position(q, v, M), self._zeros, self._zeros
        rows = zip(q, v, [None] * len(q) if M is None else M)
        return np.array([self._position(*row) for row in rows]), self._zeros, self._zeros

    def _program(self) -> HomoclinicRef:
        return HomoclinicRef(self._grid, self._a, self._mu, self._W, float(self.goal[self.system.passive_index][0]),
                             self.w0, self.gain, self.nudge, self.depth, self.sign, self._scaled_alpha)

    def __repr__(self) -> str:
        return f"HomoclinicReference(alpha={self.alpha:g}, gain={self.gain:g}, nudge={self.nudge:g})"
