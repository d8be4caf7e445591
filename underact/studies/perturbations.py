"""What differs between a controller's model and the plant it runs: the
effects of the robustness battery (:mod:`underact.studies.battery`).

An :class:`Effect` is one kind of difference, sized in physical units;
a :class:`Perturbation` is one effect at one size, applied to a nominal
system and its controller. Model effects edit a copy of the Pinocchio model
(mass, centre of mass, inertia, armature); friction lives in the simulated
:class:`Plant`; signal effects wrap the controller (velocity and torque
noise, actuator lag, measurement delay, torque pulses). The nominal system
and its controller are never changed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..control.wrapper import ControllerWrapper
from ..exceptions import InputError
from ..model.scales import natural_frequency, torque_scale
from ..model.system import System
from .specs import SystemSpec

__all__ = [
    "EFFECTS",
    "CATEGORIES",
    "Effect",
    "find_effect",
    "Plant",
    "Perturbation",
    "VelocityNoise",
    "TorqueNoise",
    "TorqueResponse",
    "ActuatorLag",
    "MeasurementDelay",
    "TorquePulses",
    "GaussianPushes",
]

@dataclass(frozen=True)
class Effect:
    """One kind of difference between model and plant.

    Sizes are physical (``unit``); ``zero`` is the size with no effect.
    Default sizes are ``fractions`` of a system scale, so they fit a small
    robot and a large one alike: ``scale`` is one of ``"one"``, ``"torque"``
    (M g L, N m), ``"time"`` (1/w0, s), ``"rate"`` (w0, rad/s),
    ``"damping"`` (M g L / w0) or ``"inertia"`` (M g L / w0^2).
    """

    name: str
    category: str
    unit: str
    zero: float
    scale: str
    fractions: tuple[float, ...]
    per_link: bool = False
    stochastic: bool = False

    def default_sizes(self, system: System) -> tuple[float, ...]:
        unit = _scales(system)[self.scale]
        return tuple(float(f * unit) for f in self.fractions)

    def check_sizes(self, sizes: Sequence[float]) -> tuple[float, ...]:
        """The sizes as floats; raises :class:`InputError` for a wrong sign."""
        try:
            arr = np.atleast_1d(np.asarray(sizes, dtype=float))
        except (TypeError, ValueError):
            raise InputError(f"sizes of effect {self.name!r} must be a non-empty list of numbers, "
                             f"got {sizes!r}") from None
        if arr.ndim != 1 or arr.size == 0 or not np.all(np.isfinite(arr)):
            raise InputError(f"sizes of effect {self.name!r} must be a non-empty list of numbers, got {sizes!r}")
        if self.zero == 1.0 and np.any(arr <= 0):
            raise InputError(f"effect {self.name!r} scales the model: its factors must be positive, "
                             f"got {arr.tolist()}")
        if self.zero == 0.0 and np.any(arr < 0):
            raise InputError(f"effect {self.name!r} has sizes in {self.unit} that must be >= 0 "
                             f"(0 = no effect), got {arr.tolist()}")
        return tuple(arr.tolist())


def _scales(system: System) -> dict[str, float]:
    w0, tau = natural_frequency(system), torque_scale(system)
    return {"one": 1.0, "torque": tau, "time": 1.0 / w0, "rate": w0, "damping": tau / w0,
            "inertia": tau / w0**2}


_FACTORS = (0.75, 0.875, 1.125, 1.25)

EFFECTS: dict[str, Effect] = {e.name: e for e in (
    Effect("mass", "model", "x", 1.0, "one", _FACTORS, per_link=True),
    Effect("com", "model", "x", 1.0, "one", _FACTORS, per_link=True),
    Effect("inertia", "model", "x", 1.0, "one", _FACTORS, per_link=True),
    Effect("viscous", "friction", "N m s/rad", 0.0, "damping", (0.005, 0.01, 0.02, 0.04)),
    Effect("coulomb", "friction", "N m", 0.0, "torque", (0.0025, 0.005, 0.01, 0.02)),
    Effect("armature", "motor", "kg m^2", 0.0, "inertia", (0.025, 0.05, 0.1, 0.2)),
    Effect("velocity_noise", "noise", "rad/s", 0.0, "rate", (0.005, 0.01, 0.02, 0.04), stochastic=True),
    Effect("torque_noise", "noise", "N m", 0.0, "torque", (0.005, 0.01, 0.02, 0.04), stochastic=True),
    Effect("lag", "lag", "s", 0.0, "time", (0.01, 0.02, 0.05, 0.1)),
    Effect("delay", "delay", "s", 0.0, "time", (0.01, 0.02, 0.04, 0.08)),
    Effect("pulses", "disturbance", "N m", 0.0, "torque", (0.05, 0.1, 0.2, 0.4), stochastic=True),
)}
"""Every effect of the battery, by name."""

CATEGORIES: dict[str, tuple[str, ...]] = {
    category: tuple(name for name, effect in EFFECTS.items() if effect.category == category)
    for category in dict.fromkeys(effect.category for effect in EFFECTS.values())
}
"""Effect names by category, in the order of :data:`EFFECTS`."""


class Plant(System):
    """The simulated plant: a :class:`System` whose forward dynamics add
    joint friction and an external generalized force.

    ``viscous`` (N m s/rad) and ``coulomb`` (N m) act on every joint;
    Coulomb friction is smoothed as ``coulomb * tanh(v / coulomb_velocity)``
    so the fixed-step integrator stays accurate. ``external`` (n,) is a
    generalized force written by :class:`TorquePulses`. Only
    :meth:`accelerations` (and so :meth:`forward_dynamics`) includes them:
    they are what the controller does not know.
    """

    def __init__(self, model: pin.Model, viscous: float = 0.0, coulomb: float = 0.0,
                 coulomb_velocity: float = 1.0, **system) -> None:
        super().__init__(model, **system)
        self.viscous = np.full(self.n, float(viscous))
        self.coulomb = np.full(self.n, float(coulomb))
        self.coulomb_velocity = float(coulomb_velocity)
        self.external = np.zeros(self.n)

    def accelerations(self, q_pin: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        full = -(self.damping + self.viscous) * v
        full -= self.coulomb * np.tanh(v / self.coulomb_velocity)
        full += self.external
        full[self.blocks.q2] += tau
        return pin.aba(self.model, self.data, q_pin, v, full)


# -- signal wrappers ----------------------------------------------------------


class _Seeded(ControllerWrapper):
    """A wrapper that draws Gaussian noise, restarted from its seed on reset."""

    def __init__(self, inner, sigma: float, seed: np.random.SeedSequence) -> None:
        super().__init__(inner)
        self.sigma = float(sigma)
        self.seed = seed
        self.restart()

    def restart(self) -> None:
        self.rng = np.random.default_rng(self.seed)


class VelocityNoise(_Seeded):
    """The controller measures ``v + N(0, sigma^2)`` at every control sample."""

    def __call__(self, t, q, v):
        return self.inner(t, q, v + self.sigma * self.rng.standard_normal(len(v)))


class TorqueNoise(_Seeded):
    """The plant receives the commanded torque plus ``N(0, sigma^2)``,
    clipped to ``limit`` (m,) when one is given (the actuator's own limit,
    as in RealAIGym's protocol: noise first, then the clip)."""

    def __init__(self, inner, sigma: float, seed: np.random.SeedSequence, limit=None) -> None:
        super().__init__(inner, sigma, seed)
        self.limit = None if limit is None else np.asarray(limit, dtype=float)

    def __call__(self, t, q, v):
        tau = np.asarray(self.inner(t, q, v), dtype=float)
        tau = tau + self.sigma * self.rng.standard_normal(tau.shape)
        return tau if self.limit is None else np.clip(tau, -self.limit, self.limit)


class TorqueResponse(ControllerWrapper):
    """An actuator that moves a fraction ``gain`` of the way from the torque
    it applied last to the command at each control step (RealAIGym's torque
    response): ``applied = last + gain (command - last)``, ``last`` = 0 at
    the start, clipped to ``limit`` (m,) when given. ``gain`` < 1 lags, > 1
    overshoots; unlike :class:`ActuatorLag` the response is per control
    step, not per second."""

    def __init__(self, inner, gain: float, limit=None) -> None:
        super().__init__(inner)
        self.gain = float(gain)
        self.limit = None if limit is None else np.asarray(limit, dtype=float)
        self.restart()

    def restart(self) -> None:
        self.applied: np.ndarray | None = None

    def __call__(self, t, q, v):
        command = np.asarray(self.inner(t, q, v), dtype=float)
        last = np.zeros_like(command) if self.applied is None else self.applied
        applied = last + self.gain * (command - last)
        self.applied = applied if self.limit is None else np.clip(applied, -self.limit, self.limit)
        return self.applied.copy()


class ActuatorLag(ControllerWrapper):
    """First-order actuator: the applied torque follows the command with time
    constant ``time_constant``, starting from zero (exact at each control
    sample for a command held since the previous one)."""

    def __init__(self, inner, time_constant: float) -> None:
        super().__init__(inner)
        self.time_constant = float(time_constant)
        self.restart()

    def restart(self) -> None:
        self.applied: np.ndarray | None = None
        self.last_t = 0.0

    def __call__(self, t, q, v):
        command = np.asarray(self.inner(t, q, v), dtype=float)
        if self.applied is None:
            self.applied = np.zeros_like(command)
        elapsed = t - self.last_t
        keep = np.exp(-elapsed / self.time_constant) if self.time_constant > 0 else 0.0
        self.applied = keep * self.applied + (1.0 - keep) * command
        self.last_t = t
        return self.applied.copy()


class MeasurementDelay(ControllerWrapper):
    """The controller sees the state of ``delay`` seconds ago (the initial
    state until then)."""

    def __init__(self, inner, delay: float) -> None:
        super().__init__(inner)
        self.delay = float(delay)
        self.restart()

    def restart(self) -> None:
        self.buffer: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.start = 0

    def __call__(self, t, q, v):
        self.buffer.append((t, q.copy(), v.copy()))
        while self.start + 1 < len(self.buffer) and self.buffer[self.start + 1][0] <= t - self.delay + 1e-12:
            self.start += 1
        del self.buffer[:self.start]
        self.start = 0
        _, q_seen, v_seen = self.buffer[0]
        return self.inner(t, q_seen, v_seen)


class TorquePulses(ControllerWrapper):
    """Rectangular generalized-force pulses on the plant's joints: pulse i acts
    from ``times[i]`` for ``width`` seconds with force ``forces[i]`` (n,)."""

    def __init__(self, inner, plant: Plant, times: np.ndarray, forces: np.ndarray, width: float) -> None:
        super().__init__(inner)
        self.plant = plant
        self.times = np.asarray(times, dtype=float)
        self.forces = np.asarray(forces, dtype=float).reshape(len(self.times), plant.n)
        self.width = float(width)

    def restart(self) -> None:
        self.plant.external[:] = 0.0

    def __call__(self, t, q, v):
        active = (self.times <= t) & (t < self.times + self.width)
        self.plant.external[:] = self.forces[active].sum(axis=0)
        return self.inner(t, q, v)


class GaussianPushes(ControllerWrapper):
    """Gaussian torque pulses added to the active joints' torque after
    everything else (RealAIGym's pushes: they may exceed the limit): joint i
    of the active ones gets ``sum_k a_ik exp(-(t - mu_ik)^2 / (2 s_ik^2))``.

    Parameters
    ----------
    inner
        The controller.
    centres, widths, amplitudes
        (m, k) arrays: each active joint's pulse centres (s), widths (s)
        and amplitudes (N m).
    """

    def __init__(self, inner, centres, widths, amplitudes) -> None:
        super().__init__(inner)
        self.centres, self.widths, self.amplitudes = (np.atleast_2d(np.asarray(x, dtype=float))
                                                      for x in (centres, widths, amplitudes))

    def push(self, t: float) -> np.ndarray:
        """The pulses' torque (m,) at time ``t``."""
        return np.sum(self.amplitudes * np.exp(-(t - self.centres) ** 2 / (2.0 * self.widths**2)), axis=1)

    def __call__(self, t, q, v):
        return np.asarray(self.inner(t, q, v), dtype=float) + self.push(t)


@dataclass(frozen=True)
class Perturbation:
    """One effect at one size, applied to a nominal system and its controller.

    ``link`` is the joint id (1-based, Pinocchio's) of the link a ``mass``,
    ``com`` or ``inertia`` factor applies to. ``pulses`` come ``pulse_count``
    at a time, each ``pulse_width`` seconds long (default 0.1 / w0), at
    uniform random times before the final hold window, with a random sign
    per joint.

    Attributes
    ----------
    effect : str
        A name of :data:`EFFECTS` (``"mass"``, ``"viscous"``, ``"delay"``, ...).
    size : float
        The effect's size in its unit (``EFFECTS[effect].unit``): a factor
        (> 0) for ``mass``, ``com`` and ``inertia``, else >= 0 with 0 for no
        effect (N m s/rad, N m, kg m^2, rad/s, s...).
    link : int or None
        The Pinocchio joint id (1-based) of the link a ``mass``, ``com`` or
        ``inertia`` factor applies to; required for those, ignored for the
        others.
    pulse_width : float or None
        Length of each torque pulse (s; None: 0.1 / w0).
    pulse_count : int
        Number of torque pulses of a ``pulses`` effect per run.

    Raises
    ------
    InputError
        An unknown effect, a size of the wrong sign, or no ``link`` for a
        per-link effect.
    """

    effect: str
    size: float
    link: int | None = None
    pulse_width: float | None = None
    pulse_count: int = 3

    def __post_init__(self) -> None:
        effect = find_effect(self.effect)
        effect.check_sizes([self.size])
        if effect.per_link and self.link is None:
            raise InputError(f"effect {self.effect!r} needs the link (joint id) it applies to")

    def apply(self, spec: SystemSpec, system: System, controller, seed: np.random.SeedSequence,
              horizon: float) -> tuple[Plant, object]:
        """(plant, controller as the plant sees it) for ``system`` (built from
        ``spec``); the system and its controller are left untouched. Pulses
        fall in [0, horizon).

        Parameters
        ----------
        spec
            The :class:`SystemSpec` of ``system``: the plant is built from it,
            on a copy of the model with the effect's edit.
        system
            The nominal system (read, not changed).
        controller
            The controller built on ``system`` (wrapped, not changed, by a
            signal effect).
        seed
            Seed of the effect's random draws (noise, pulse times and signs).
        horizon
            Seconds over which pulses may start: the run's duration minus
            the criterion's hold window.

        Returns
        -------
        plant : System
            The simulated plant: the edited model; a :class:`Plant` with
            the friction of a ``viscous`` or ``coulomb`` effect (Coulomb
            smoothed over 0.01 w0 rad/s) or the external force of pulses.
        controller
            ``controller`` itself, or wrapped by a signal effect (noise, lag,
            delay, pulses).
        """
        model = system.model.copy()
        _MODEL_EDITS.get(self.effect, _no_edit)(model, self.size, self.link, system)
        if self.effect in ("viscous", "coulomb", "pulses"):
            friction = {"viscous": 0.0, "coulomb": 0.0, "coulomb_velocity": 0.01 * natural_frequency(system)}
            if self.effect != "pulses":
                friction[self.effect] = self.size
            plant = spec.build(Plant, model=model, **friction)
        else:  # a plain System: the compiled loop can run it
            plant = spec.build(System, model=model)
        return plant, self._wrap(controller, plant, system, seed, horizon)

    def _wrap(self, controller, plant: Plant, system: System, seed, horizon: float):
        if self.effect == "velocity_noise":
            return VelocityNoise(controller, self.size, seed)
        if self.effect == "torque_noise":
            return TorqueNoise(controller, self.size, seed)
        if self.effect == "lag":
            return ActuatorLag(controller, self.size)
        if self.effect == "delay":
            return MeasurementDelay(controller, self.size)
        if self.effect == "pulses":
            rng = np.random.default_rng(seed)
            times = rng.uniform(0.0, max(horizon, 0.0), self.pulse_count)
            forces = self.size * rng.choice([-1.0, 1.0], (self.pulse_count, plant.n))
            width = self.pulse_width or 0.1 / natural_frequency(system)
            return TorquePulses(controller, plant, times, forces, width)
        return controller


def find_effect(name: str) -> Effect:
    """The effect called ``name``, or :class:`InputError` listing the known ones."""
    if name not in EFFECTS:
        raise InputError(f"unknown effect {name!r}; known effects: {', '.join(EFFECTS)}")
    return EFFECTS[name]


def _scale_mass(model: pin.Model, factor: float, link: int, system: System) -> None:
    body = model.inertias[link]
    model.inertias[link] = pin.Inertia(body.mass * factor, body.lever, body.inertia)


def _scale_com(model: pin.Model, factor: float, link: int, system: System) -> None:
    body = model.inertias[link]
    model.inertias[link] = pin.Inertia(body.mass, body.lever * factor, body.inertia)


def _scale_inertia(model: pin.Model, factor: float, link: int, system: System) -> None:
    body = model.inertias[link]
    model.inertias[link] = pin.Inertia(body.mass, body.lever, body.inertia * factor)


def _add_armature(model: pin.Model, inertia: float, link: int | None, system: System) -> None:
    # the motors drive the active joints only
    armature = np.array(model.armature, dtype=float)
    armature[system.active_index] += inertia
    model.armature = armature


def _no_edit(model: pin.Model, size: float, link: int | None, system: System) -> None:
    """Effects outside the model (friction, signals) leave it as it is."""


_MODEL_EDITS = {"mass": _scale_mass, "com": _scale_com, "inertia": _scale_inertia,
                "armature": _add_armature}
