"""Picklable descriptions of what a study runs: the system and the controller.

A live :class:`~underact.System` does not survive pickling as is (its
coordinate buffers are views, which pickle as copies), and a controller is
built for one system; so work items carry a :class:`SystemSpec` (the
Pinocchio model pickles exactly) and a :class:`ControllerSpec` (the
arguments of :func:`~underact.swing_up`), and workers rebuild both.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..control.swing_up import METHODS, swing_up
from ..exceptions import InputError
from ..model.system import System
from .journal import jsonable

__all__ = ["SystemSpec", "ControllerSpec", "controller_spec", "check_starts"]


@dataclass(frozen=True)
class SystemSpec:
    """A picklable description of a :class:`System` that rebuilds it exactly.

    A live System does not survive pickling (its coordinate buffers are
    views, which pickle as copies), so work items carry this instead: the
    Pinocchio model pickles exactly, and :meth:`build` reruns the
    constructor in the worker. The upright and hanging configurations travel
    along: finding them again costs more than a short simulation. Build one
    with :meth:`of`.

    Attributes
    ----------
    model : pinocchio.Model
        A copy of the system's Pinocchio model.
    passive : tuple of str
        The passive joint names.
    gravity : float
        Magnitude of gravity (m/s^2).
    source : str
        What the system came from, for messages.
    upright, hanging : tuple of float
        The system's upright and hanging configurations (n entries each).
    urdf_path : str or None
        The URDF file, when the system was loaded from one.
    package_dirs : tuple of str
        Folders for ``package://`` mesh paths.
    """

    model: pin.Model
    passive: tuple[str, ...]
    gravity: float
    source: str
    upright: tuple[float, ...]
    hanging: tuple[float, ...]
    urdf_path: str | None = None
    package_dirs: tuple[str, ...] = ()

    @classmethod
    def of(cls, system: System) -> SystemSpec:
        """The spec of ``system`` (its current model, partition and gravity).

        Parameters
        ----------
        system
            The system to describe (its upright and hanging configurations
            are found now, if not yet known).

        Returns
        -------
        SystemSpec
            The spec, whose :meth:`build` gives an equal system.
        """
        return cls(system.model.copy(), tuple(system.passive_joints), system.gravity, system.source,
                   tuple(system.upright_configuration().tolist()),
                   tuple(system.hanging_configuration().tolist()),
                   None if system.urdf_path is None else str(system.urdf_path),
                   tuple(system.package_dirs))

    def build(self, cls: type[System] = System, model: pin.Model | None = None, **extra) -> System:
        """A new ``cls`` instance on ``model`` (default: this spec's model).

        Parameters
        ----------
        cls
            The class to build: :class:`System` or a subclass, such as the
            robustness battery's :class:`~underact.studies.perturbations.Plant`.
        model
            Another Pinocchio model with the same joints (e.g. a perturbed
            copy); default None: this spec's model. With another model the
            upright and hanging configurations are searched for again.
        **extra
            Further keyword arguments of ``cls`` (a Plant's friction).

        Returns
        -------
        System
            The new system, with ``urdf_path`` and ``package_dirs`` set.
        """
        same = model is None  # the same model: the same equilibria
        system = cls(self.model if same else model, passive=list(self.passive), gravity=self.gravity,
                     source=self.source, upright=np.array(self.upright) if same else None,
                     hanging=np.array(self.hanging) if same else None, **extra)
        system.urdf_path = None if self.urdf_path is None else Path(self.urdf_path)
        system.package_dirs = list(self.package_dirs)
        return system

    def describe(self) -> dict:
        """Source, partition, gravity and a digest of the model (for journals).

        Returns
        -------
        dict
            JSON-ready ``source``, ``passive``, ``gravity`` and ``model``
            (16 hex digits of the pickled model's SHA-256).
        """
        digest = hashlib.sha256(pickle.dumps(self.model)).hexdigest()[:16]
        return {"source": self.source, "passive": list(self.passive), "gravity": self.gravity,
                "model": digest}


#: Gains that :meth:`ControllerSpec.defaults` reads back from a built controller:
#: name -> attribute path from the :class:`~underact.Supervisor`.
_GAIN_PATHS = {
    "alpha": ("swing_up", "reference", "alpha"),
    "energy_gain": ("swing_up", "reference", "gain"),
    "kp": ("swing_up", "kp"),
    "kd": ("swing_up", "kd"),
    "threshold": ("threshold",),
    "R": ("balance", "R"),
}
#: The energy method's: its EnergyPFL keeps the spring and damping gains of
#: swing_up as kp and kv, and has no kd.
_ENERGY_GAIN_PATHS = {**{name: path for name, path in _GAIN_PATHS.items() if name not in ("kp", "kd")},
                      "spring": ("swing_up", "kp"), "damping": ("swing_up", "kv")}


@dataclass(frozen=True)
class ControllerSpec:
    """A picklable :func:`~underact.swing_up`: ``ControllerSpec(...)(system)`` builds the controller.

    Any picklable callable ``system -> controller`` can stand in for one
    wherever a study takes a controller.

    Attributes
    ----------
    method : str
        ``"collocated"`` or ``"noncollocated"``.
    torque_limit : float, tuple of float or None
        Saturation per active joint (N m), or None.
    gains : Mapping
        Keyword gains of :func:`~underact.swing_up` (``alpha``, ``kp``,
        ``kd``, ``energy_gain``, ``nudge``, ``threshold``,
        ``exit_threshold``, ``Q``, ``R``); the others take its defaults.
    goal : tuple of float or None
        The balance configuration (n entries; None: upright).
    """

    method: str = "collocated"
    torque_limit: float | tuple[float, ...] | None = None
    gains: Mapping = field(default_factory=dict)
    goal: tuple[float, ...] | None = None

    def __call__(self, system: System):
        """The controller: :func:`~underact.swing_up` with this spec's arguments.

        Parameters
        ----------
        system
            The system to build the controller for.

        Returns
        -------
        Supervisor
            The swing-up and balance controller.
        """
        return swing_up(system, method=self.method, torque_limit=self.torque_limit, goal=self.goal,
                        **self.gains)

    def defaults(self, system: System) -> dict[str, np.ndarray]:
        """Every gain in effect for ``system`` (explicit or the swing-up's default),
        read back from the built controller, so they follow the defaults of
        :mod:`underact.control.swing_up` whatever those are.

        Parameters
        ----------
        system
            The system the controller is built for.

        Returns
        -------
        dict of str to numpy.ndarray
            ``alpha``, ``energy_gain``, ``kp``, ``kd`` (the energy method's
            ``spring`` and ``damping`` instead), ``threshold`` and ``R``, each
            present when the controller has it: every one a gain of
            :func:`~underact.swing_up` for the method.
        """
        controller = self(system)
        gains = {}
        for name, path in (_ENERGY_GAIN_PATHS if self.method == "energy" else _GAIN_PATHS).items():
            value = controller
            for attribute in path:
                value = getattr(value, attribute, None)
            if value is not None:
                gains[name] = np.array(value, dtype=float)
        return gains

    def scaled(self, defaults: Mapping[str, np.ndarray], factors: Mapping[str, float]) -> ControllerSpec:
        """This spec with each named gain set to its value in ``defaults``
        (from :meth:`defaults`) times its factor.

        Parameters
        ----------
        defaults
            Gains in effect, from :meth:`defaults`.
        factors
            Multiplier per gain name (dimensionless); unnamed gains keep
            this spec's value.

        Returns
        -------
        ControllerSpec
            A new spec (this one is unchanged).

        Raises
        ------
        InputError
            A factor names a gain not in ``defaults``.
        """
        unknown = set(factors) - set(defaults)
        if unknown:
            raise InputError(f"{sorted(unknown)} are not gains of the {self.method} swing-up "
                             f"(it has {sorted(defaults)})")
        gains = dict(self.gains)
        gains.update({name: np.asarray(defaults[name]) * factor for name, factor in factors.items()})
        return ControllerSpec(self.method, self.torque_limit, gains, self.goal)

    def describe(self, system: System) -> dict:
        """Method, limit, goal and every gain in effect on ``system`` (so a
        journal notices when the swing-up's defaults have changed).

        Parameters
        ----------
        system
            The system the controller is built for.

        Returns
        -------
        dict
            JSON-ready ``method``, ``torque_limit``, ``goal`` and ``gains``.
        """
        return {"method": self.method, "torque_limit": self.torque_limit, "goal": self.goal,
                "gains": jsonable(self.defaults(system))}


def check_starts(system: System, starts) -> np.ndarray:
    """Initial states as an array (k, 2n) of rows (q, v); None gives hanging at rest."""
    if starts is None:
        return np.r_[system.hanging_configuration(), np.zeros(system.n)][None]
    arr = np.atleast_2d(np.asarray(starts, dtype=float))
    if arr.shape[1:] != (2 * system.n,) or not np.all(np.isfinite(arr)):
        raise InputError(f"starts must be states (k, {2 * system.n}) of finite numbers, got shape {arr.shape}")
    return arr


def controller_spec(system: System, method: str, torque_limit, gains: Mapping | None) -> ControllerSpec:
    """A :class:`ControllerSpec`, built once here so bad gains or limits fail before any work starts."""
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    limit = torque_limit if torque_limit is None or np.isscalar(torque_limit) else tuple(np.ravel(torque_limit))
    spec = ControllerSpec(method, limit, dict(gains or {}))
    spec(system)
    return spec
