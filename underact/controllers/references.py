"""Reference signals for the outer loops of the PFL controllers.

A reference returns, for the output joints of its controller (the active
joints for :class:`~underact.CollocatedPFL`, the passive ones for
:class:`~underact.NonCollocatedPFL`), the desired position, velocity and
acceleration at ``(t, q, v)``. References that are feedback functions of the
state, such as the arctan law (53), have no known derivatives
(``has_derivatives = False``): they are used with the realizable outer
loops (55)/(56), which need positions only.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..dynamics import BatchDynamics
from ..exceptions import InputError
from ..system import System, check_system
from ..validation import finite_array, finite_number, finite_vector
from .base import as_gain, checked_states
from .kernels import (arctan_position, arctan_positions, energy_shaping_position, energy_shaping_positions,
                      gravity_ratio, locked_velocity)
from .scaling import natural_frequency

__all__ = [
    "Reference",
    "ConstantReference",
    "TimeReference",
    "ArctanReference",
    "EnergyShapingReference",
    "HomoclinicReference",
]


class Reference(ABC):
    """Desired output ``(position, velocity, acceleration)`` at ``(t, q, v)``."""

    #: Length of the output the reference is for.
    size: int
    #: Whether velocity and acceleration are the true derivatives (needed by
    #: the tracking outer loops (15) and (38)).
    has_derivatives: bool = True

    @abstractmethod
    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The desired position, velocity and acceleration of the output."""

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The same as the call, given the mass matrix at ``q`` that the
        controller has already computed (one (n, n) or a stack (N, n, n)).

        The controllers' compiled laws read ``size`` entries without bounds
        checks, so this default checks what the call returns: three float
        arrays of ``size`` entries (or one row per state of a stack), else
        :class:`InputError`. underact's references of the state (constant,
        arctan, energy shaping, homoclinic) override it, skipping the check
        and, where they need M, reusing the controller's.
        """
        output = self(t, q, v)
        try:
            parts = tuple(np.asarray(value, dtype=float) for value in output)
        except (TypeError, ValueError):
            parts = ()
        if len(parts) != 3:
            raise InputError(f"reference {self!r} must return (position, velocity, acceleration) as "
                             f"numbers, got {output!r}")
        shapes = ((self.size,), q.shape[:-1] + (self.size,))
        for label, part in zip(("position", "velocity", "acceleration"), parts):
            if part.shape not in shapes:
                raise InputError(f"reference {self!r} returned a {label} of shape {part.shape} at t = {t:g}, "
                                 f"expected {' or '.join(map(str, dict.fromkeys(shapes)))}")
        return parts

    def reset(self) -> None:
        """Forget internal state (none by default)."""


class ConstantReference(Reference):
    """A set point: the position is constant, velocity and acceleration zero.

    With a constant reference, (15) reduces to (55) and (38) to (56).
    """

    def __init__(self, position) -> None:
        self.position = finite_vector(position, None, "ConstantReference's position")
        self.size = self.position.size
        self._zeros = np.zeros(self.size)

    def __call__(self, t, q, v):
        return self.position, self._zeros, self._zeros

    def evaluate(self, t, q, v, M):  # the controller's entry, one frame
        return self.position, self._zeros, self._zeros

    def __repr__(self) -> str:
        return f"ConstantReference({self.position.tolist()})"


class TimeReference(Reference):
    """A trajectory of time: ``function(t) -> (position, velocity, acceleration)``."""

    def __init__(self, function: Callable[[float], tuple], size: int) -> None:
        self.function = function
        self.size = size

    def __call__(self, t, q, v):
        output = self.function(t)
        try:
            position, velocity, acceleration = (np.atleast_1d(np.asarray(x, dtype=float)) for x in output)
        except (TypeError, ValueError):
            raise InputError(f"TimeReference's function {self.function!r} must return (position, velocity, "
                             f"acceleration) at t = {t:g}, got {output!r}") from None
        return position, velocity, acceleration

    def __repr__(self) -> str:
        return f"TimeReference({self.function!r}, size={self.size})"


def _driver_matrix(system: System, driver) -> np.ndarray:
    m, l = system.n_active, system.n_passive
    if driver is None:
        return np.ones((m, l))
    return finite_array(driver, (m, l), "driver (m, l)")


class ArctanReference(Reference):
    """The swing-up reference of eq. (53): ``q2d = 2 alpha / pi * atan(q1dot)``.

    For n-link systems, each active joint i gets its own amplitude
    ``alpha[i]`` and is driven by ``driver @ q1dot`` (default: the sum of the
    passive velocities), times ``gain`` (1/s: 1 gives the paper's law).
    As a feedback function of the state it has no known derivatives: use it
    with the realizable outer loop (55).
    """

    has_derivatives = False

    def __init__(self, system: System, alpha, gain: float = 1.0, driver=None) -> None:
        self.system = check_system(system)
        self.alpha = as_gain(alpha, system.n_active, "alpha")
        self.gain = finite_number(gain, "gain")
        self.driver = _driver_matrix(system, driver)
        self.size = system.n_active
        self._zeros = np.zeros(self.size)
        self._scaled_alpha = 2.0 / np.pi * self.alpha
        self._constants = (system.passive_index, self.driver, self.gain, self._scaled_alpha)

    def __call__(self, t, q, v):
        return self.evaluate(t, *checked_states(self.system, q, v), None)

    def evaluate(self, t, q, v, M):
        # the controller's entry (M is not needed): one Python frame, not two
        if v.ndim == 1:
            position = np.empty(self.size)
            arctan_position(v, *self._constants, position)
        else:
            position = np.empty((len(v), self.size))
            arctan_positions(v, *self._constants, position)
        return position, self._zeros, self._zeros

    def __repr__(self) -> str:
        return f"ArctanReference(alpha={self.alpha.tolist()}, gain={self.gain:g})"


def _rows(function, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``function(q, v)`` for one state (n,), or row by row for a stack (N, n)."""
    if q.ndim == 1:
        return function(q, v)
    return np.array([function(qi, vi) for qi, vi in zip(q, v)])


def _passive_rest(system: System, active: np.ndarray) -> np.ndarray:
    """The configuration of lowest potential energy with the active joints
    held at ``active``: where the passive joints hang (several starts)."""
    from scipy.optimize import minimize

    p, a = system.passive_index, system.active_index
    model, data = system.model, system.data
    q = np.zeros(system.n)
    q[a] = active

    def potential(x):
        q[p] = x
        qp = system.to_pinocchio(q)
        gravity = pin.computeGeneralizedGravity(model, data, qp)[p]
        return pin.computePotentialEnergy(model, data, qp), gravity

    lower, upper = system.sampling_bounds()
    starts = np.random.default_rng(0).uniform(lower[p], upper[p], (6, len(p)))
    best = min((minimize(potential, start, jac=True) for start in starts), key=lambda r: r.fun)
    q[p] = best.x
    return q.copy()


class EnergyShapingReference(Reference):
    """The arctan law (53) for the active joints, gated by the energy still
    missing and phased by the passive momentum (collocated swing-up).

    ``q2d = center + 2 alpha / pi * atan(gain * e * (D(q) u / w0 + nudge))``

    * ``u = q1dot + M11^-1 M12 q2dot = M11^-1 p1`` is the *locked velocity*:
      the passive velocity left if the active joints stopped dead. By eq. (1)
      ``d/dt (M11 q1dot + M12 q2dot)`` holds no ``q2dd``, so u, unlike q1dot,
      does not jump when the active joints stroke. On q1dot, the arctan of
      (53) fights its own reaction (a fast stroke of q2 kicks q1dot back
      through M12, eq. 12) and pumps slowly; on u it switches cleanly at the
      ends of each swing.
    * ``e = (E_goal - E_lock) / (E_goal - E_low)`` is the energy still
      missing: ``E_lock = 1/2 p1^T M11^-1 p1 + V(q)`` is the energy of the
      passive joints with the active ones locked (the actuator adds or
      removes the rest, ``1/2 q2dot^T M22bar q2dot``, at will) and ``E_low``
      the potential of the passive joints hanging below ``center``. Far below
      the goal the law pumps like (53); as ``e -> 0`` the reference returns
      to ``center`` and the system coasts up the homoclinic orbit of the
      goal; above the goal energy (``e < 0``) it brakes.
    * ``D(q)`` (m x l) is the pumping direction, from gravity with the active
      joints at ``center``: ``-phi2bar psi^T / |psi|^2`` with
      ``psi = M11^-1 phi1`` and ``phi2bar`` of eq. (8), scaled to unit norm
      where the passive joints hang. Gravity turns the locked velocity at
      ``du/dt ~ -psi``, so moving the reference with ``D u`` moves the active
      joints along ``phi2bar``, the torque that holds them against gravity:
      positive work on the passive joints. For the Acrobot D = +1 throughout
      (the sign of (53)); for the Pendubot D = -1 while link 2 hangs below
      its pivot, and it changes sign, smoothly, as link 2 crosses the
      horizontal, past which pushing the pivot sideways acts the other way.
    * ``nudge`` is the kick a law that needs one gives itself: at exact rest
      u = 0 and a law of the state alone would never move. It offsets the
      drive by a constant, small beside ``D u / w0`` once the system swings.

    Parameters
    ----------
    system
        The system.
    alpha
        Stroke amplitude of the active joints (rad), a scalar or one per
        active joint.
    goal
        The goal configuration: its potential energy is the target.
    gain
        Dimensionless gain on ``e D u / w0``, with ``w0 = sqrt(g / L)``.
    center
        Posture the active joints stroke about (default: the goal's).
    nudge
        Constant added to the drive (dimensionless, as ``D u / w0``).

    Notes
    -----
    As a feedback function of the state, the reference has no known
    derivatives: use it with the realizable outer loop (55).
    """

    has_derivatives = False

    def __init__(
        self,
        system: System,
        alpha,
        goal: np.ndarray,
        gain: float = 12.0,
        center=None,
        nudge: float = 0.05,
    ) -> None:
        self.system = check_system(system)
        self.alpha = as_gain(alpha, system.n_active, "alpha")
        self.gain = finite_number(gain, "gain")
        self.nudge = finite_number(nudge, "nudge")
        goal, _ = system.check_state(goal)
        self.goal = goal
        self.center = goal[system.active_index].copy() if center is None else finite_vector(
            center, system.n_active, "center")
        self.w0 = natural_frequency(system)
        self.goal_energy = system.potential_energy(goal)
        self.pumping_configuration = _passive_rest(system, self.center)
        self.energy_range = self.goal_energy - system.potential_energy(self.pumping_configuration)
        if not self.energy_range > 1e-9 * max(1.0, abs(self.goal_energy)):
            raise InputError(
                f"{system.source}: the goal's potential energy is not above that of the passive "
                f"joints hanging at center = {self.center.tolist()}, so there is no energy to pump"
            )
        self._centred = self.goal.copy()  # q with the active joints at center
        self._centred[system.active_index] = self.center
        self._rest = self._rest_ratio()
        self._rest_norm = float(np.linalg.norm(self._rest))
        self._rest = self._rest / self._rest_norm
        self.size = system.n_active
        self._zeros = np.zeros(self.size)
        self._scaled_alpha = 2.0 / np.pi * self.alpha
        self._constants = (system.passive_index, system.active_index, self.goal_energy, self.energy_range,
                           self._rest, self._rest_norm, self._undefined_below, self.w0, self.gain,
                           self.nudge, self.center, self._scaled_alpha)
        self._single_work = self._work()
        self._batch: BatchDynamics | None = None  # built on the first batched call

    @property
    def _undefined_below(self) -> float:
        """|psi|^2 below which the gravity ratio counts as 0/0."""
        return 1e-12 * self.w0**4

    def _work(self) -> tuple[np.ndarray, ...]:
        """Work buffers of the kernels: A (l, l), momentum, u, psi (l,), D (m, l)."""
        l, m = self.system.n_passive, self.system.n_active
        return np.empty((l, l)), np.empty(l), np.empty(l), np.empty(l), np.empty((m, l))

    def _centred_terms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M and phi at ``q`` with the active joints at ``center``."""
        system = self.system
        self._centred[system.blocks.p] = q[system.blocks.p]
        qp = system.to_pinocchio(self._centred)
        return (pin.crba(system.model, system.data, qp),
                pin.computeGeneralizedGravity(system.model, system.data, qp))

    def _locked(self, q: np.ndarray, v: np.ndarray, work: tuple) -> tuple[np.ndarray, float]:
        """Locked velocity u = M11^-1 p1 and locked energy E_lock at one state."""
        system = self.system
        qp = system.to_pinocchio(q)
        A, momentum, u = work[:3]
        kinetic = locked_velocity(pin.crba(system.model, system.data, qp), v, system.passive_index, A, momentum, u)
        return u, kinetic + pin.computePotentialEnergy(system.model, system.data, qp)

    def energy_deficit(self, q: np.ndarray, v: np.ndarray) -> float | np.ndarray:
        """(E_goal - E_lock) / (E_goal - E_low): 1 with the passive joints
        hanging still below ``center``, 0 at the goal energy."""
        work = self._work()
        q, v = checked_states(self.system, q, v)
        locked = _rows(lambda qi, vi: np.float64(self._locked(qi, vi, work)[1]), q, v)
        return (self.goal_energy - locked) / self.energy_range

    def pumping_direction(self, q: np.ndarray) -> np.ndarray:
        """D(q) (m x l), from gravity with the active joints at ``center``:
        ``-phi2bar psi^T / |psi|^2`` with ``psi = M11^-1 phi1``, scaled to
        unit norm at the pumping configuration (the passive joints hanging).

        Near that configuration phi1 and phi2bar vanish together and D tends
        to its value there; elsewhere D varies smoothly (through zero, for
        the Pendubot, where link 2 crosses the horizontal).
        """
        direction = self._gravity_ratio(self.system.check_state(q)[0])
        return self._rest if direction is None else direction / self._rest_norm

    def _gravity_ratio(self, q: np.ndarray) -> np.ndarray | None:
        """-phi2bar psi^T / |psi|^2 at ``q`` with the active joints at
        ``center``; None where psi vanishes (the ratio is then 0/0)."""
        A, _, _, psi, ratio = self._work()
        size = gravity_ratio(*self._centred_terms(q), self.system.passive_index, self.system.active_index,
                             A, psi, ratio)
        return None if size < self._undefined_below else ratio

    def _rest_ratio(self) -> np.ndarray:
        """The gravity ratio just off the pumping configuration, where it is 0/0."""
        total = np.zeros((self.system.n_active, self.system.n_passive))
        for j in self.system.passive_index:
            q = self.pumping_configuration.copy()
            q[j] += 1e-4
            ratio = self._gravity_ratio(q)
            total += 0.0 if ratio is None else ratio
        if not np.linalg.norm(total) > 0:
            raise InputError(f"{self.system.source}: the active joints have no gravitational "
                             "coupling to the passive ones at center; nothing to pump with")
        return total

    def _position(self, q: np.ndarray, v: np.ndarray, M: np.ndarray | None) -> np.ndarray:
        """q2d at one state (M, the mass matrix at q, is computed when not given)."""
        system = self.system
        qp = system.to_pinocchio(q)
        if M is None:
            M = pin.crba(system.model, system.data, qp)
        potential = pin.computePotentialEnergy(system.model, system.data, qp)
        position = np.empty(self.size)
        energy_shaping_position(v, M, potential, *self._centred_terms(q), *self._constants,
                                *self._single_work, position)
        return position

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_batch"] = None  # a ModelPool does not pickle; rebuilt on demand
        return state

    def _positions(self, Q: np.ndarray, V: np.ndarray, M: np.ndarray | None) -> np.ndarray:
        """q2d at a stack of states (N, n): the same kernel as :meth:`_position`,
        with M (when not given) and phi from batched RNEA."""
        system, ix = self.system, self.system.blocks
        if self._batch is None:
            self._batch = BatchDynamics(system)
        batch = self._batch
        Qp = batch.configurations(Q)
        if M is None:
            M = batch.mass_matrices(Q, Qp)
        # Pinocchio has no batched potential energy: one call per state
        potential = np.array([pin.computePotentialEnergy(system.model, system.data, qp) for qp in Qp])
        centred = Q.copy()
        centred[ix.a] = self.center
        Qc = batch.configurations(centred)
        position = np.empty((len(Q), self.size))
        energy_shaping_positions(V, M, potential, *batch.mass_matrices_and_gravity(centred, Qc),
                                 *self._constants, position)
        return position

    def __call__(self, t, q, v):
        return self.evaluate(t, *checked_states(self.system, q, v), None)

    def evaluate(self, t, q, v, M):
        if q.ndim == 2:
            return self._positions(q, v, M), self._zeros, self._zeros
        return self._position(q, v, M), self._zeros, self._zeros

    def __repr__(self) -> str:
        return (f"EnergyShapingReference(alpha={self.alpha.tolist()}, gain={self.gain:g}, "
                f"center={self.center.tolist()}, nudge={self.nudge:g})")


class HomoclinicReference(Reference):
    """A passive-joint set point that steers the zero dynamics (50) onto the
    homoclinic orbit of the goal (non-collocated swing-up).

    With the passive joint held at its goal value q1*, the active joint moves
    by the zero dynamics (50); for the Acrobot that is eq. (57), with a saddle
    at the goal (q2 = 0) and a center at q2 = pi. Only the saddle's homoclinic
    orbit leads to the goal, so holding q1* with (56) alone (section 3.3)
    balances only for lucky gains: the rise of link 1 leaves the zero
    dynamics at an arbitrary energy, and q2 then spins, or swings around the
    center, for good. This reference moves the set point to correct that
    energy:

    ``q1d = q1* + s * 2 alpha / pi * atan(gain * e * (u / w0 + nudge))``

    * (50) reads ``a(q2) q2dd + b(q2) q2dot^2 + c(q2) = 0`` (``a = M12``,
      ``b`` from h1, ``c = phi1``, all at q1 = q1*) and conserves
      ``H = 1/2 mu (p1 / a)^2 + W(q2)`` with ``mu = exp(int 2 b / a)`` and
      ``W = int mu c / a`` (for the Acrobot ``mu = a^2``: ``H = 1/2 p1^2 + W``
      with ``p1 = M11 q1dot + M12 q2dot`` the passive momentum). ``e`` is
      ``(H* - H) / (H* - min W)``, 0 on the homoclinic orbit (``H* = W`` at
      the goal).
    * ``u = p1 / M11`` is the passive locked velocity, as in
      :class:`EnergyShapingReference`. Off the set point, gravity changes H
      at ``-p1 (dphi1/dq1) (q1 - q1*) - c M11 q1dot`` (Acrobot), and a set
      point moved along ``e u`` makes both terms drive H towards H* when
      ``s = sign(-dphi1/dq1)`` at the goal (+1 at an inverted one).
    * ``nudge``, as in :class:`EnergyShapingReference`, moves the law off a
      rest where the passive joint already sits at q1* (the Pendubot hanging
      straight, whose elbow is at its goal). That is not enough to swing the
      Pendubot up: it stalls near hanging, which is why
      :func:`underact.swing_up` refuses the non-collocated method when the
      passive joint is not at the base. From the Acrobot's hanging rest the
      rise of link 1 alone sets the zero dynamics going.

    Parameters
    ----------
    system
        The system: one passive and one active joint (only then is (50) one
        second-order equation with a conserved H).
    alpha
        Largest offset of the set point from q1* (rad).
    goal
        The goal configuration (a saddle of the zero dynamics).
    gain
        Dimensionless gain on ``e u / w0``, with ``w0 = sqrt(g / L)``.
    nudge
        Constant added to the drive ``u / w0``.
    samples
        Grid points over one turn of q2 for ``a``, ``mu`` and ``W``.

    Notes
    -----
    A feedback function of the state with no known derivatives: use it with
    the realizable outer loop (56).
    """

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

        system, ix = self.system, self.system.blocks
        centre = float(self.goal[system.active_index][0])
        grid = np.linspace(centre - np.pi, centre + np.pi, samples)
        a, b, c = np.empty(samples), np.empty(samples), np.empty(samples)
        q, unit, zero = self.goal.copy(), np.zeros(system.n), np.zeros(system.n)
        unit[system.active_index] = 1.0
        for k, x in enumerate(grid):
            q[system.active_index] = x
            qp = system.to_pinocchio(q).copy()
            gravity = pin.computeGeneralizedGravity(system.model, system.data, qp)
            a[k] = pin.crba(system.model, system.data, qp)[ix.pa][0, 0]
            b[k] = (pin.rnea(system.model, system.data, qp, unit, zero) - gravity)[ix.p][0]
            c[k] = gravity[ix.p][0]
        middle = samples // 2
        log_mu = cumulative_trapezoid(2.0 * b / a, grid, initial=0.0)
        mu = np.exp(log_mu - log_mu[middle])
        W = cumulative_trapezoid(mu * c / a, grid, initial=0.0)
        return grid, a, mu, W - W[middle]

    def _inversion_sign(self) -> float:
        """sign(-dphi1/dq1) at the goal: +1 when gravity tips the passive joint away."""
        system, ix = self.system, self.system.blocks
        step = np.zeros(system.n)
        step[system.passive_index] = 1e-6
        up, down = (pin.computeGeneralizedGravity(system.model, system.data,
                                                  system.to_pinocchio(self.goal + d))[ix.p][0]
                    for d in (step, -step))
        return 1.0 if up < down else -1.0

    def zero_dynamics_energy(self, q: np.ndarray, v: np.ndarray) -> float | np.ndarray:
        """H of (50) at (q, v), 0 on the goal's homoclinic orbit."""
        return _rows(lambda qi, vi: np.float64(self._energy_and_velocity(qi, vi)[0]), q, v)

    def _energy_and_velocity(self, q: np.ndarray, v: np.ndarray,
                             M: np.ndarray | None = None) -> tuple[float, float]:
        """H and the locked velocity u at one state (q2 wrapped onto the grid);
        M, the mass matrix at q, is computed when not given."""
        system, ix = self.system, self.system.blocks
        if M is None:
            M = pin.crba(system.model, system.data, system.to_pinocchio(q))
        momentum = float(M[ix.pp][0] @ v[ix.p] + M[ix.pa][0] @ v[ix.a])
        grid = self._grid
        x = grid[0] + np.remainder(q[system.active_index][0] - grid[0], 2.0 * np.pi)
        a, mu, W = (np.interp(x, grid, table) for table in (self._a, self._mu, self._W))
        return 0.5 * mu * (momentum / a) ** 2 + W, momentum / M[ix.pp][0, 0]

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

    def __repr__(self) -> str:
        return f"HomoclinicReference(alpha={self.alpha:g}, gain={self.gain:g}, nudge={self.nudge:g})"
