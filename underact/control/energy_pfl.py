"""Collocated PFL (11) with a passivity-based energy outer loop (swing-up),
and the two checks of its end state: the torque and the damping loss of
the final coast."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .._checks import finite_number, finite_vector
from .._kernels.energy import EnergyLaw
from .._kernels.programs import ConstantRef, EnergyProgram
from .._kernels.saturation import scale_into_box
from ..exceptions import InputError
from ..model.scales import natural_frequency
from ..model.system import System, check_system
from .base import Controller, angle_flags
from .outer_loop import check_reference

__all__ = ["EnergyPFL", "coast_torque", "coast_dissipation"]


class EnergyPFL(Controller):
    """Collocated PFL whose outer loop pumps the total energy to the goal's.

    The torque is eq. (11), ``tau = M22bar v2 + h2bar + phi2bar``, so the
    active joints obey ``q2dd = v2`` (eq. 13); ``v2`` is chosen so that

    ``V = Phi(Et) + 1/2 |q2dot|^2 + kp sum(1 - cos(q2 - q2*))``

    (``Et = E - E_goal``, E the total energy, Phi convex with
    ``Phi' = phi``) decays. Since ``dE/dt = q2dot^T tau`` (no damping),
    ``dV/dt = q2dot^T (phi(Et) tau + v2 + kp sin(q2 - q2*))``, and with
    ``tau`` of (11) the choice

    ``(I + phi M22bar) v2 = -kv q2dot - kp sin(q2 - q2*) - phi (h2bar + phi2bar)``

    gives ``dV/dt = -kv |q2dot|^2``. The energy feedback is
    ``phi = kmax tanh(x / band) / tanh(1 / band)``, ``x = Et / (E_goal -
    E_rest)`` (-1 at rest, where ``phi = -kmax``): for a wide band it is the
    linear ``kE Et`` of the papers below; a narrow one keeps the full gain
    until the last few per cent of the energy, where the linear law's decay
    stalls. This is the energy-based law of Xin and
    Kaneda (2007) for the Acrobot and of Fantoni, Lozano and Spong (2000)
    for the Pendubot, written as the outer loop of (11) for any number of
    active joints, with the periodic spring ``1 - cos`` instead of their
    quadratic one (so a link that turns over is not wound back). Its
    invariant set is the homoclinic orbit of the goal with the active joints
    at ``q2*``: the passive joints coast up to it, where LQR takes over.

    Far below the goal the law may also *pump* the active joints:
    ``kv`` is replaced by ``kv - pump e^2`` with ``e = clip(-Et / (E_goal -
    E_rest), 0, 1)`` the missing fraction of the energy, a negative damping
    that fades as the energy arrives (V then grows while ``e`` is large; the
    law is the passivity one once ``e^2 < kv / pump``). At rest (``e = 1``,
    every term zero) a law of the state would never move: ``kick e^4`` is
    added to ``v2`` along ``kick_direction``, fading in the same way.

    ``kmax = rho / max M22bar`` (largest eigenvalue over sampled
    configurations), so ``I + phi M22bar`` stays positive definite
    (``rho < 1``) for every energy above the hanging rest's.

    Saturation: with ``c = phi + 1 / M22bar`` (one active joint),
    ``dV/dt = c q2dot (tau - tau0)``, ``tau0 = (w / M22bar - kp sin) / c``;
    any torque between ``tau0`` and the law's keeps ``dV/dt <= 0``, so a
    clip does not break the decay where ``|tau0| <= limit``, which bounds
    ``kp`` and ``rho`` by the limit (see :func:`underact.swing_up`). With
    several active joints the demand is scaled along its own direction into
    the limits (the sign of each joint's power is kept).

    The spring's rest position ``q2*`` is the output of ``reference``
    (default: the goal's active joints). With an
    :class:`~underact.controllers.references.EnergyShapingReference` it
    strokes about the goal in phase with the passive locked velocity,
    gated by the missing locked energy, the arctan law (53): that pumps
    the swing that V alone leaves nearly unpumped, the rigid-body swing
    just below the goal energy with the active joints at rest (there
    ``dE/dt = q2dot^T tau`` is nearly zero, and the decay of V stalls).
    The stroke returns to the goal as the locked energy reaches the goal's,
    so the invariant set is unchanged; it fades in as ``(1 - e)^2`` (e of
    the previous call), so it does not act far below the goal, where V's
    own pumping is faster.

    Parameters
    ----------
    system
        The system (revolute or prismatic active joints; the spring is
        linear on a prismatic one).
    goal
        The goal configuration (default: the upright one).
    reference
        Rest position of the spring (a Reference of the active joints;
        default: the goal's, constant).
    rho
        Margin of the energy gain, in (0, 1).
    band
        Width of the energy feedback's linear range, as a fraction of
        ``E_goal - E_rest``.
    kp, kv, pump, kick
        Spring (1/s^2), damping and pumping (1/s) and kick (1/s^2) of the
        outer loop: scalars in units of ``w0^2``, ``w0``, ``w0`` and
        ``w0^2`` (``w0 = sqrt(g / L)``, :func:`natural_frequency`).
    kick_direction
        Sign (or unit vector) of the first move of the active joints.
    margin
        The energy aimed at, above the goal's, as a fraction of
        ``E_goal - E_rest``: on the homoclinic orbit itself the passive
        joints only approach the goal as t -> infinity, and an energy a
        hair short of it makes the chain fall back, where V decays slowly;
        a small excess carries it over the top, through LQR's basin.
    torque_limit
        Saturation per active joint.
    samples
        Configurations sampled for max M22bar.
    """

    mode = "swing-up"

    def __init__(self, system: System, goal=None, reference=None, rho: float = 0.8, kp: float = 0.5, kv: float = 0.5,
                 pump: float = 0.5, kick: float = 0.5, kick_direction=1.0, margin: float = 0.0,
                 band: float = 1.0,
                 torque_limit=None, samples: int = 256) -> None:
        super().__init__(system, torque_limit)
        m = system.n_active
        goal = system.upright_configuration() if goal is None else system.check_state(goal)[0]
        self.goal = goal
        self.rho = finite_number(rho, "rho")
        if not 0.0 < self.rho < 1.0:
            raise InputError(f"rho must lie in (0, 1) so that I + kE Et M22bar stays positive definite, got {rho}")
        self.w0 = natural_frequency(system)
        self.kp, self.kv, self.pump, self.kick = (finite_number(x, name) for x, name in
                                                  ((kp, "kp"), (kv, "kv"), (pump, "pump"), (kick, "kick")))
        for value, name in ((self.kp, "kp"), (self.kv, "kv"), (self.pump, "pump")):
            if value < 0:
                raise InputError(f"{name} must be non-negative, got {value}")
        direction = np.broadcast_to(finite_vector(np.atleast_1d(kick_direction), None, "kick_direction"),
                                    (m,)).astype(float)
        norm = np.linalg.norm(direction)
        self.kick_direction = direction / norm if norm > 0 else direction
        self.goal_energy = system.potential_energy(goal)
        self.rest_energy = system.potential_energy(system.hanging_configuration())
        self.energy_range = self.goal_energy - self.rest_energy
        if not self.energy_range > 1e-9 * max(1.0, abs(self.goal_energy)):
            raise InputError(f"{system.source}: the goal's potential energy is not above the hanging rest's; "
                             "there is no energy to pump")
        self.max_M22bar = self._max_reduced_inertia(samples)
        self.band = finite_number(band, "band")
        if not self.band > 0:
            raise InputError(f"band must be positive, got {band}")
        self.kmax = self.rho / self.max_M22bar
        w0 = self.w0
        self.margin = finite_number(margin, "margin")
        self._settings = np.array([self.goal_energy + self.margin * self.energy_range, self.energy_range,
                                   self.kmax / np.tanh(1.0 / self.band), self.kp * w0**2,
                                   self.kv * w0, self.pump * w0, self.kick * w0**2, self.band])
        self._goal = np.ascontiguousarray(goal[system.active_index])
        self.reference = check_reference(reference, system, m, self._goal.copy(), "active")
        self._rest = self._goal.copy()  # the spring's rest position, updated per call
        self._constant = reference is None
        self._law = EnergyLaw(self._settings, self.kick_direction, angle_flags(system, system.active_index),
                              system.passive_index, system.active_index)
        #: The missing fraction of the energy at the last call (1 at rest, 0 at the goal).
        self.last_deficit = 1.0

    def _max_reduced_inertia(self, samples: int) -> float:
        """Largest eigenvalue of M22bar over sampled configurations (and the goal and rest)."""
        system = self.system
        p, a = system.passive_index, system.active_index
        lower, upper = system.sampling_bounds()
        rng = np.random.default_rng(0)
        configurations = [self.goal, system.hanging_configuration(), *rng.uniform(lower, upper, (samples, system.n))]
        if system.n == 2:  # M depends on the elbow only: a grid covers it
            configurations += [np.array([0.0, x]) for x in np.linspace(-np.pi, np.pi, 181)]
        largest = 0.0
        for q in configurations:
            M = system.mass_matrix(q)
            reduced = M[np.ix_(a, a)] - M[np.ix_(a, p)] @ np.linalg.solve(M[np.ix_(p, p)], M[np.ix_(p, a)])
            largest = max(largest, float(np.linalg.eigvalsh(reduced)[-1]))
        # a grid covers a 2-link chain; random samples may miss the largest: a margin
        return largest if system.n == 2 else 1.05 * largest

    def compute(self, t, q, v):
        system = self.system
        qp = system.to_pinocchio(q)  # a buffer the reference's own calls overwrite: use it first
        M = pin.crba(system.model, system.data, qp)
        potential = pin.computePotentialEnergy(system.model, system.data, qp)
        bias = system.bias(qp, v)
        # the stroke fades in as the energy arrives: (1 - e)^2, e of the last call
        onset = (1.0 - self.last_deficit) ** 2
        if onset > 0.0 and not self._constant:
            self._rest[:] = self._goal + onset * (self.reference.evaluate(t, q, v, M)[0] - self._goal)
        tau, self.last_deficit = self._law.torque(q, v, M, bias, potential, self._rest)
        return tau

    def _control(self, t, q, v):
        tau = self.compute(t, q, v)
        if self.torque_limit is not None and scale_into_box(tau, self.torque_limit, self.peak_demand):
            self.saturation_count += 1
        return tau

    def _program(self, rows: int = 1) -> EnergyProgram | None:
        stroke = ConstantRef(self._goal) if self._constant else self.reference.program()
        if stroke is None:
            return None
        system = self.system
        state = self._state_rows(rows, 1)  # ..., the energy deficit of the last call
        state[:, -1] = 1.0
        return EnergyProgram(system.compiled_body(), system.passive_index, system.active_index, self._settings,
                             self.kick_direction, angle_flags(system, system.active_index), self._goal,
                             self._limit(), state, stroke, not self._constant)

    def absorb(self, program, row: int = 0) -> None:
        super().absorb(program, row)
        self.last_deficit = float(program.state[row, -1])

    def reset(self) -> None:
        super().reset()
        self.reference.reset()
        self.last_deficit = 1.0
        self._rest[:] = self._goal

    @property
    def last_v2(self) -> np.ndarray:
        """The commanded active accelerations v2 of the last call."""
        return self._law.last_commanded()

    def __repr__(self) -> str:
        return (f"EnergyPFL({self.reference!r}, rho={self.rho:g}, kp={self.kp:g}, kv={self.kv:g}, pump={self.pump:g}, "
                f"kick={self.kick:g}, margin={self.margin:g}, band={self.band:g}{self._limit_repr()})")


def coast_torque(system: System, goal=None, samples: int = 361) -> np.ndarray:
    """Largest |tau| (per active joint) that holds the active joints at the
    goal while the passive joint coasts the goal's homoclinic orbit: the
    chain locked at the goal's active posture, swinging with the goal's
    energy, from one side of the goal round to the other (one passive joint).

    Along that orbit ``q2dot = q2dd = 0``, the passive joint moves with
    ``1/2 M11 q1dot^2 + V = E_goal`` and ``q1dd = -(h1 + phi1) / M11``, and
    eq. (2) gives ``tau = M21 q1dd + h2 + phi2``. It is the end state the
    energy method drives to, so a limit below it cannot work there.

    Parameters
    ----------
    system
        The system (one passive joint).
    goal
        The goal configuration (default: the upright one).
    samples
        Passive angles sampled over one turn.

    Returns
    -------
    numpy.ndarray
        The torque (m,) (N m).
    """
    check_system(system)
    if system.n_passive != 1:
        raise InputError(f"{system.source}: coast_torque needs one passive joint, got {system.n_passive}")
    goal = system.upright_configuration() if goal is None else system.check_state(goal)[0]
    p, a = system.passive_index, system.active_index
    goal_energy = system.potential_energy(goal)
    worst = np.zeros(system.n_active)
    q, v = goal.copy(), np.zeros(system.n)
    for angle in goal[p][0] + np.linspace(-np.pi, np.pi, samples)[1:-1]:
        q[p] = angle
        M = system.mass_matrix(q)
        M11 = M[p[0], p[0]]
        kinetic = goal_energy - system.potential_energy(q)
        if kinetic < 0:  # not on the orbit (a lower goal than a hump on the way)
            continue
        v[p] = np.sqrt(2.0 * kinetic / M11)
        d = system.dynamics(q, v)
        b = d.h + d.phi
        torque = M[np.ix_(a, p)][:, 0] * (-b[p[0]] / M11) + b[a]
        worst = np.maximum(worst, np.abs(torque))
    return worst


def coast_dissipation(system: System, goal=None, samples: int = 361) -> float:
    """Energy (J) the passive joint's viscous damping takes on the rise of the
    goal's homoclinic orbit, from the bottom of the coast to the goal, with
    the active joints held at the goal's posture: ``b1 int q1dot dq1``, with
    ``q1dot`` from ``1/2 M11 q1dot^2 + V = E_goal`` (one passive joint;
    the loss itself slows the coast, so this overestimates it a little).

    Parameters
    ----------
    system
        The system (one passive joint).
    goal
        The goal configuration (default: the upright one).
    samples
        Passive angles sampled over the half turn.

    Returns
    -------
    float
        The energy lost (J).
    """
    check_system(system)
    if system.n_passive != 1:
        raise InputError(f"{system.source}: coast_dissipation needs one passive joint, got {system.n_passive}")
    goal = system.upright_configuration() if goal is None else system.check_state(goal)[0]
    p = system.passive_index
    damping = float(system.damping[p[0]])
    goal_energy = system.potential_energy(goal)
    angles = goal[p][0] + np.linspace(-np.pi, 0.0, samples)
    speed = np.zeros(samples)
    q = goal.copy()
    for k, angle in enumerate(angles):
        q[p] = angle
        kinetic = goal_energy - system.potential_energy(q)
        speed[k] = np.sqrt(2.0 * max(kinetic, 0.0) / system.mass_matrix(q)[p[0], p[0]])
    return damping * float(np.sum(0.5 * (speed[1:] + speed[:-1]) * np.diff(angles)))
