"""The energy-shaping swing-up reference of the active joints (collocated swing-up)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..._checks import finite_number, finite_vector
from ..._kernels.programs import EnergyShapingRef
from ..._kernels.references import EnergyShapingLaw, gravity_ratio_of, locked_velocity_of
from ...exceptions import InputError
from ...model.batch import BatchDynamics
from ...model.scales import natural_frequency
from ...model.system import System, check_system
from ..base import as_gain, checked_states
from .base import Reference, rows_of

__all__ = ["EnergyShapingReference"]


class EnergyShapingReference(Reference):
    """The arctan law (53) for the active joints, gated by the energy still
    missing and phased by the passive momentum (collocated swing-up):

    ``q2d = center + 2 alpha / pi * atan(gain * e * (D(q) u / w0 + nudge))``

    with ``u = M11^-1 p1`` the locked velocity (``p1 = M11 q1dot + M12 q2dot``),
    ``e`` the energy still missing (:meth:`energy_deficit`: 1 with the passive
    joints hanging still, 0 at the goal energy, negative above it, where the
    law brakes) and ``D(q)``
    (m, l) the pumping direction from gravity (:meth:`pumping_direction`);
    ``nudge`` starts the law from exact rest, where u = 0. Derivation:
    docs/derivations.md, section 5 ("Energy-shaping reference").

    Parameters
    ----------
    system
        The system (any l and m; the active joints need gravitational
        coupling to the passive ones).
    alpha
        Stroke amplitude of the active joints about ``center`` (rad), a
        non-negative scalar or one per active joint (m,).
    goal
        The goal configuration (n,) (rad, or m): its potential energy is the
        target E_goal.
    gain
        Dimensionless gain on ``e D u / w0``, with ``w0 = sqrt(g / L)``.
    center
        Posture (m,) the active joints stroke about (rad, or m; default: the
        goal's).
    nudge
        Constant added to the drive (dimensionless, as ``D u / w0``).

    Attributes
    ----------
    goal_energy : float
        E_goal, the potential energy of ``goal`` (J).
    pumping_configuration : numpy.ndarray
        Where the passive joints hang with the active ones at ``center`` (n,).
    energy_range : float
        E_goal - E_low, E_low the potential energy there (J).
    w0 : float
        The natural frequency sqrt(g / L) (rad/s).

    Raises
    ------
    InputError
        ``goal`` is not n finite numbers, ``alpha``, ``gain``, ``center`` or
        ``nudge`` malformed, the goal's potential energy is not above that of
        the pumping configuration (no energy to pump), or the active joints
        have no gravitational coupling to the passive ones at ``center``.

    Notes
    -----
    As a feedback function of the state, the reference has no known
    derivatives: use it with the realizable outer loop (55).
    """

    output = "active"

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
        self._law = EnergyShapingLaw(system.passive_index, system.active_index, self.goal_energy,
                                     self.energy_range, self._rest, self._rest_norm, self._undefined_below, self.w0,
                                     self.gain, self.nudge, self.center, 2.0 / np.pi * self.alpha)
        self._batch: BatchDynamics | None = None  # built on the first batched call

    @property
    def _undefined_below(self) -> float:
        """|psi|^2 below which the gravity ratio counts as 0/0."""
        return 1e-12 * self.w0**4

    def _centred_terms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """M and phi at ``q`` with the active joints at ``center``."""
        system = self.system
        self._centred[system.blocks.q1] = q[system.blocks.q1]
        qp = system.to_pinocchio(self._centred)
        return (pin.crba(system.model, system.data, qp),
                pin.computeGeneralizedGravity(system.model, system.data, qp))

    def _locked(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
        """Locked velocity u = M11^-1 p1 and locked energy E_lock at one state."""
        system = self.system
        qp = system.to_pinocchio(q)
        u, kinetic = locked_velocity_of(pin.crba(system.model, system.data, qp), v, system.passive_index)
        return u, kinetic + pin.computePotentialEnergy(system.model, system.data, qp)

    def energy_deficit(self, q: np.ndarray, v: np.ndarray) -> float | np.ndarray:
        """(E_goal - E_lock) / (E_goal - E_low): 1 with the passive joints
        hanging still below ``center``, 0 at the goal energy.

        ``E_lock = 1/2 p1^T M11^-1 p1 + V(q)`` is the energy of the passive
        joints with the active ones locked (docs/derivations.md, section 5).

        Parameters
        ----------
        q
            Joint positions (n,), or a stack (N, n) (rad, or m).
        v
            Joint velocities of the same shape (rad/s, or m/s).

        Returns
        -------
        float or numpy.ndarray
            The dimensionless deficit e, or one per state (N,).

        Raises
        ------
        InputError
            ``q`` and ``v`` are not (n,) or (N, n) arrays of one shape.
        """
        q, v = checked_states(self.system, q, v)
        locked = rows_of(lambda qi, vi: np.float64(self._locked(qi, vi)[1]), q, v)
        return (self.goal_energy - locked) / self.energy_range

    def pumping_direction(self, q: np.ndarray) -> np.ndarray:
        """D(q) (m x l), from gravity with the active joints at ``center``:
        ``-phi2bar psi^T / |psi|^2`` with ``psi = M11^-1 phi1``, scaled to
        unit norm at the pumping configuration (the passive joints hanging).

        Near that configuration phi1 and phi2bar vanish together and D tends
        to its value there; elsewhere D varies smoothly (through zero, for
        the Pendubot, where link 2 crosses the horizontal).

        Parameters
        ----------
        q
            One configuration (n,) (rad, or m); only its passive entries are
            read (the active joints are taken at ``center``).

        Returns
        -------
        numpy.ndarray
            D (m, l), dimensionless.

        Raises
        ------
        InputError
            ``q`` is not n finite numbers.
        """
        direction = self._gravity_ratio(self.system.check_state(q)[0])
        return self._rest if direction is None else direction / self._rest_norm

    def _gravity_ratio(self, q: np.ndarray) -> np.ndarray | None:
        """-phi2bar psi^T / |psi|^2 at ``q`` with the active joints at
        ``center``; None where psi vanishes (the ratio is then 0/0)."""
        ratio, size = gravity_ratio_of(*self._centred_terms(q), self.system.passive_index,
                                       self.system.active_index)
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
        return self._law.position(v, M, potential, *self._centred_terms(q))

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_batch"] = None  # a ModelPool does not pickle; rebuilt on demand
        return state

    def _positions(self, Q: np.ndarray, V: np.ndarray, M: np.ndarray | None) -> np.ndarray:
        """q2d at a stack of states (N, n): the same kernel as :meth:`_position`,
        with M (when not given) and phi from batched RNEA."""
        system = self.system
        if self._batch is None:
            self._batch = BatchDynamics(system)
        batch = self._batch
        Qp = batch.configurations(Q)
        if M is None:
            M = batch.mass_matrices(Q, Qp)
        # Pinocchio has no batched potential energy: one call per state
        potential = np.array([pin.computePotentialEnergy(system.model, system.data, qp) for qp in Qp])
        centred = Q.copy()
        centred[system.blocks.q2] = self.center
        Qc = batch.configurations(centred)
        return self._law.positions(V, M, potential, *batch.mass_matrices_and_gravity(centred, Qc))

    def __call__(self, t, q, v):
        return self.evaluate(t, *checked_states(self.system, q, v), None)

    def evaluate(self, t, q, v, M):
        if q.ndim == 2:
            return self._positions(q, v, M), self._zeros, self._zeros
        return self._position(q, v, M), self._zeros, self._zeros

    def _program(self) -> EnergyShapingRef:
        return EnergyShapingRef(self.goal_energy, self.energy_range, np.ascontiguousarray(self._rest),
                                self._rest_norm, self._undefined_below, self.w0, self.gain, self.nudge,
                                self.center.copy(), 2.0 / np.pi * self.alpha, self._centred.copy())

    def __repr__(self) -> str:
        return (f"EnergyShapingReference(alpha={self.alpha.tolist()}, gain={self.gain:g}, "
                f"center={self.center.tolist()}, nudge={self.nudge:g})")


def _passive_rest(system: System, active: np.ndarray) -> np.ndarray:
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
