"""The underactuated system: a Pinocchio model with a passive/active partition.

:func:`load` reads a URDF (see :mod:`underact.model.annotations` for how
joints are marked active) and :meth:`System.from_pinocchio` wraps a model
built in code. A :class:`System` exposes the partitioned dynamics of the
paper, eqs. (1)-(3), in minimal coordinates: one angle or displacement per
degree of freedom, in the model's joint order. Continuous joints, which
Pinocchio stores as a (cos, sin) pair, are plain angles here
(:mod:`underact.model.coordinates`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._checks import check_vector, positive_number, real_array
from .._kernels.planar import PlanarBody, planar_body
from .._kernels.rigid_body import RigidBody, rigid_body
from .._kernels.two_link import TwoLinkBody, two_link_body
from ..exceptions import AnnotationError, InputError, ModelError, SimulationError
from .annotations import declared_active_joints, resolve_partition
from .coordinates import Coordinates, wrap_angles
from .discrete import rk4_step_jacobians
from .dynamics import Blocks, PartitionedDynamics
from .equilibria import gravity_free, potential_extremum
from .inertias import check_inertias
from .joints import joint_info, joint_kinds, units
from .resources import default_package_dirs
from .tree import kinematic_tree
from .urdf import build_model, read_urdf

__all__ = ["System", "load", "check_system", "check_same_joints"]

#: check_state's marker for "no velocity asked for" (None is refused as a velocity).
_NO_VELOCITY = object()


def load(
    path: str | Path,
    passive: Sequence[str] | None = None,
    active: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] | None = None,
    gravity: float = 9.81,
) -> System:
    """Load a URDF as an underactuated :class:`System`.

    Parameters
    ----------
    path
        The URDF file.
    passive, active
        Override the file's annotation: the passive (or active) joint names.
        All other movable joints get the other role. The order given does
        not matter: ``active_joints`` (and so the torque vector) follow the
        model's joint order, as ``passive_joints`` do.
    package_dirs
        Folders in which ``package://`` mesh paths are resolved (only the
        visual model needs them); example-robot-data's folder is always
        searched too.
    gravity
        Magnitude of gravity in m/s^2, along -z. A URDF cannot say it; the
        paper uses 9.8, Pinocchio's default is 9.81.

    Returns
    -------
    System
        The system, with ``urdf_path`` and ``package_dirs`` set.

    Raises
    ------
    ModelError
        Missing or malformed file, unsupported joint type.
    AnnotationError
        Invalid passive/active partition (see
        :func:`~underact.model.annotations.resolve_partition`).

    Examples
    --------
    >>> import underact as ua
    >>> acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)
    >>> acrobot.passive_joints, acrobot.active_joints
    (('shoulder',), ('elbow',))
    """
    if not isinstance(path, (str, os.PathLike)):
        raise ModelError(f"the URDF path must be a str or Path, got {path!r}")
    document = read_urdf(path)
    folders = _folders(package_dirs)
    system = System(build_model(document), passive=passive, active=active,
                    declared_active=declared_active_joints(document.robot), gravity=gravity,
                    source=str(document.path))
    system.urdf_path = document.path
    system.package_dirs = [*map(str, folders), *(str(p) for p in default_package_dirs() if p not in folders)]
    return system


class System:
    """An underactuated mechanical system, eqs. (1)-(2) of the paper.

    Parameters
    ----------
    model
        The Pinocchio model (copied; its gravity is set from ``gravity``).
    passive, active
        The passive (or active) joint names, overriding ``declared_active``.
    declared_active
        The joints the model's file marks active.
    gravity
        Magnitude of gravity in m/s^2, along -z.
    source
        What the model came from, for messages (a file name).
    upright, hanging
        The configurations of highest and lowest potential energy, when
        already known (they are searched for otherwise, on first use).

    Attributes
    ----------
    model : pinocchio.Model
        The Pinocchio model (gravity set to ``-gravity`` along z).
    n, n_passive, n_active : int
        Degrees of freedom n, passive l and active m (n = l + m).
    joints : tuple of JointInfo
        Every degree of freedom, in model order.
    passive_joints, active_joints : tuple of str
        Joint names of q1 (passive) and q2 (active), in model order.
    passive_index, active_index : numpy.ndarray
        Indices of q1 and q2 into ``q``/``v``.
    blocks : Blocks
        Indexers of q1, q2 and the blocks M11 ... M22.
    damping : numpy.ndarray
        Viscous joint damping from the URDF (N m s/rad), applied in ``h``.
    coordinates : Coordinates
        The map to and from Pinocchio's configurations.
    """

    def __init__(
        self,
        model: pin.Model,
        passive: Sequence[str] | None = None,
        active: Sequence[str] | None = None,
        declared_active: Sequence[str] = (),
        gravity: float = 9.81,
        source: str = "<pinocchio model>",
        upright: np.ndarray | None = None,
        hanging: np.ndarray | None = None,
    ) -> None:
        self.source = source
        self.urdf_path: Path | None = None
        self.package_dirs: list[str] = []
        self.model = model.copy()
        self.gravity = _check_gravity(gravity, source)
        self.model.gravity.linear = np.array([0.0, 0.0, -self.gravity])
        self.data = self.model.createData()

        if self.model.nv == 0:
            raise ModelError(f"{source}: the model has no movable joints (revolute, continuous or prismatic)")
        kinds = joint_kinds(self.model, source)
        check_inertias(self.model, self.data, source)
        _check_gravity_fits(self.model, self.data, self.gravity, source)
        names = [self.model.names[j] for j in range(1, self.model.njoints)]
        passive_names, active_names = resolve_partition(names, source, declared_active, passive, active)
        self.passive_joints = tuple(passive_names)
        self.active_joints = tuple(active_names)
        self.joint_names = tuple(names)
        self.n = self.model.nv
        self.n_passive = len(passive_names)
        self.n_active = len(active_names)
        self.passive_index = np.array([names.index(j) for j in passive_names], dtype=np.intp)
        self.active_index = np.array([names.index(j) for j in active_names], dtype=np.intp)
        self.blocks = Blocks.from_indices(self.passive_index, self.active_index)
        self.damping = np.array(self.model.damping, dtype=float)
        self.damped = bool(np.any(self.damping != 0))
        self.joints = tuple(joint_info(self.model, j, kinds[j - 1], names[j - 1] in passive_names, source)
                            for j in range(1, self.model.njoints))
        self.is_angle = np.array([info.is_angle for info in self.joints])
        self.coordinates = Coordinates(self.model, [kind == "continuous" for kind in kinds])
        self._tau_full = np.zeros(self.n)
        self._upright = None if upright is None else self.check_state(upright)[0]
        self._hanging = None if hanging is None else self.check_state(hanging)[0]
        self._gravity_free = None

    @classmethod
    def from_pinocchio(
        cls,
        model: pin.Model,
        passive: Sequence[str] | None = None,
        active: Sequence[str] | None = None,
        gravity: float | None = None,
    ) -> System:
        """Wrap a Pinocchio model built in code.

        Parameters
        ----------
        model
            The Pinocchio model.
        passive, active
            The passive (or active) joint names; one of them is required (a
            model carries no transmissions).
        gravity
            Magnitude of gravity in m/s^2 (default: the model's own |g|).

        Returns
        -------
        System
        """
        if not isinstance(model, pin.Model):
            raise ModelError(f"from_pinocchio needs a pinocchio.Model, got {model!r}")
        if passive is None and active is None:
            raise AnnotationError(
                f"model {model.name!r}: pass passive=[...] or active=[...]; "
                "a Pinocchio model carries no transmissions"
            )
        g = float(np.linalg.norm(model.gravity.linear)) if gravity is None else gravity
        return cls(model, passive=passive, active=active, gravity=g,
                   source=f"<pinocchio model {model.name!r}>")

    # -- pickling (process pools, Dask) ----------------------------------

    def __getstate__(self) -> dict:
        # Pinocchio's Data is a workspace: rebuilt on the other side.
        state = self.__dict__.copy()
        del state["data"]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self.data = self.model.createData()

    # -- coordinates -----------------------------------------------------

    def to_pinocchio(self, q) -> np.ndarray:
        """Pinocchio configuration (size ``model.nq``) of the coordinates ``q``.

        Continuous joints become (cos, sin) pairs. Without continuous joints
        ``q`` itself is returned; otherwise an internal buffer, valid until
        the next call (copy it to keep it). Anything but a float array of n
        entries goes through :meth:`check_state` first.

        Parameters
        ----------
        q
            Joint positions (n,) in minimal coordinates, in model order (rad, or
            m for a prismatic joint).

        Returns
        -------
        numpy.ndarray
            The configuration (``model.nq``,): ``q`` itself, or a buffer that the
            next call overwrites.

        Raises
        ------
        InputError
            ``q``, when it is not already a float array of n entries, is not
            n finite real numbers (such an array is used as it is, NaN
            included: this runs inside the solvers' loops).
        """
        if not (isinstance(q, np.ndarray) and q.dtype == float and q.shape == (self.n,)):
            q = self.check_state(q)[0]
        return self.coordinates.to_pinocchio(q)

    def from_pinocchio_configuration(self, q_pin) -> np.ndarray:
        """Minimal coordinates (size n) of a Pinocchio configuration.

        Parameters
        ----------
        q_pin
            A Pinocchio configuration (``model.nq``,), continuous joints as
            (cos, sin) pairs.

        Returns
        -------
        numpy.ndarray
            Joint positions (n,), a new array (rad, or m); a continuous joint's
            angle is ``atan2(sin, cos)``, in [-pi, pi].

        Raises
        ------
        InputError
            ``q_pin`` is not ``model.nq`` finite real numbers.
        """
        return self.coordinates.from_pinocchio(q_pin)

    def wrap(self, dq) -> np.ndarray:
        """Wrap the angular entries of a configuration difference (n,), or
        of rows of them (..., n), to [-pi, pi).

        Parameters
        ----------
        dq
            A configuration difference such as ``q - goal`` (n,), or rows of them
            (..., n) (rad, or m for a prismatic joint).

        Returns
        -------
        numpy.ndarray
            A copy of ``dq`` with the entries of revolute and continuous joints
            (``is_angle``) wrapped to [-pi, pi); displacements unchanged.

        Raises
        ------
        InputError
            The last axis of ``dq`` does not have n entries.
        """
        if np.shape(dq)[-1:] != (self.n,):
            raise InputError(f"a configuration difference must have {self.n} entries per row "
                             f"{list(self.joint_names)}, got shape {np.shape(dq)}")
        return wrap_angles(dq, self.is_angle)

    # -- validation ------------------------------------------------------

    def check_state(self, q, v=_NO_VELOCITY) -> tuple[np.ndarray, np.ndarray | None]:
        """Return ``q`` (and ``v``, when passed) as float arrays of length n.

        Parameters
        ----------
        q
            Joint positions, n real numbers (a scalar when n = 1), in model order
            (rad, or m for a prismatic joint).
        v
            Joint velocities, n real numbers (rad/s, or m/s); leave it out to
            check ``q`` alone (None is refused, not taken as "no velocity").

        Returns
        -------
        q : numpy.ndarray
            ``q`` as a float array (n,).
        v : numpy.ndarray or None
            ``v`` as a float array (n,), or None when it was not passed.

        Raises
        ------
        InputError
            Wrong length, a complex or non-finite entry, or ``v=None``, naming
            the argument.
        """
        where = f" for {self.source}"
        q = check_vector(q, self.n, "q", where)
        if v is _NO_VELOCITY:
            return q, None
        return q, check_vector(v, self.n, "v", where)

    def check_torque(self, tau) -> np.ndarray:
        """Return ``tau`` (active torques, ordered as ``active_joints``).

        Parameters
        ----------
        tau
            Active torques, m real numbers (a scalar when m = 1), in N m (N for a
            prismatic joint), ordered as ``active_joints``.

        Returns
        -------
        numpy.ndarray
            ``tau`` as a float array (m,).

        Raises
        ------
        InputError
            Not m finite real numbers.
        """
        return check_vector(tau, self.n_active, "tau",
                            f" for {self.source} (one per active joint {list(self.active_joints)})")

    # -- dynamics --------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), eq. (3): symmetric positive definite, armature included.

        Parameters
        ----------
        q
            Joint positions (n,) (rad, or m).

        Returns
        -------
        numpy.ndarray
            The mass matrix (n, n), by Pinocchio's CRBA (kg m^2 for revolute
            joints, kg for prismatic ones).

        Raises
        ------
        InputError
            ``q`` is not n finite real numbers.
        """
        q, _ = self.check_state(q)
        return pin.crba(self.model, self.data, self.to_pinocchio(q))

    def dynamics(self, q, v) -> PartitionedDynamics:
        """The partitioned terms of eqs. (1)-(2) at ``(q, v)``.

        ``h`` holds Coriolis, centrifugal and viscous damping terms,
        ``phi`` gravity; blocks follow ``passive_index``/``active_index``.

        Parameters
        ----------
        q
            Joint positions (n,) (rad, or m).
        v
            Joint velocities (n,) (rad/s, or m/s).

        Returns
        -------
        PartitionedDynamics
            M (n, n), h (n,) and phi (n,) (N m), with the blocks M11 ... M22,
            h1, h2, phi1, phi2 and the derived terms of eqs. (8), (31) and (35).

        Raises
        ------
        InputError
            ``q`` or ``v`` is not n finite real numbers.
        """
        q, v = self.check_state(q, v)
        qp = self.to_pinocchio(q)
        M = pin.crba(self.model, self.data, qp)
        phi = pin.computeGeneralizedGravity(self.model, self.data, qp)
        h = pin.nonLinearEffects(self.model, self.data, qp, v) - phi + self.damping * v
        return PartitionedDynamics(M, h, phi, self.blocks)

    def bias(self, q_pin: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h + phi at a Pinocchio configuration, unchecked (hot path).

        Parameters
        ----------
        q_pin
            A Pinocchio configuration (``model.nq``,), e.g. from
            :meth:`to_pinocchio`.
        v
            Joint velocities (n,), a float array (rad/s, or m/s).

        Returns
        -------
        numpy.ndarray
            ``h + phi`` (n,) (N m): Pinocchio's nonlinear effects (Coriolis,
            centrifugal and gravity terms) plus the viscous damping ``D v``.
        """
        b = pin.nonLinearEffects(self.model, self.data, q_pin, v)
        if self.damped:
            b += self.damping * v
        return b

    def full_torque(self, tau: np.ndarray) -> np.ndarray:
        """Generalized force S^T tau with the active torques in place.

        Parameters
        ----------
        tau
            Active torques (m,) (N m), ordered as ``active_joints``.

        Returns
        -------
        numpy.ndarray
            The generalized force (n,), a new array: ``tau`` at the active
            joints, zero at the passive ones.
        """
        full = np.zeros(self.n)
        full[self.active_index] = tau
        return full

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Accelerations qdd from eqs. (1)-(2), with ``tau`` the active torques.

        Computed by Pinocchio's ABA with the URDF's viscous damping
        subtracted from the generalized force (ABA itself ignores it).

        Parameters
        ----------
        q
            Joint positions (n,) (rad, or m).
        v
            Joint velocities (n,) (rad/s, or m/s).
        tau
            Active torques (m,) (N m, or N), ordered as ``active_joints``.

        Returns
        -------
        numpy.ndarray
            The accelerations qdd (n,) (rad/s^2, or m/s^2).

        Raises
        ------
        InputError
            ``q``, ``v`` or ``tau`` malformed (wrong length, non-finite).
        SimulationError
            The accelerations are not finite (overflow, e.g. |v| ~ 1e200).
        """
        q, v = self.check_state(q, v)
        tau = self.check_torque(tau)
        qdd = self.accelerations(self.to_pinocchio(q), v, tau)
        if not np.all(np.isfinite(qdd)):  # overflow, e.g. |v| ~ 1e200
            raise SimulationError(f"{self.source}: the accelerations are not finite at q = {q.tolist()}, "
                                  f"v = {v.tolist()}, tau = {tau.tolist()}: {qdd.tolist()}")
        return qdd

    def accelerations(self, q_pin: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Unchecked forward dynamics at a Pinocchio configuration (hot path).

        The simulators call it at every integration stage; :meth:`forward_dynamics`
        is the checked entry. Viscous damping is subtracted from the
        generalized force, as there.

        Parameters
        ----------
        q_pin
            A Pinocchio configuration (``model.nq``,), e.g. from
            :meth:`to_pinocchio`.
        v
            Joint velocities (n,), a float array (rad/s, or m/s).
        tau
            Active torques (m,), a float array (N m, or N).

        Returns
        -------
        numpy.ndarray
            The accelerations qdd (n,), by Pinocchio's ABA.
        """
        full = self._tau_full
        if self.damped:
            np.multiply(self.damping, v, out=full)
            np.negative(full, out=full)
            full[self.blocks.q2] += tau
        else:
            full[self.blocks.q2] = tau  # the passive entries stay zero
        return pin.aba(self.model, self.data, q_pin, v, full)

    def effort_unit(self) -> str:
        """The unit of the active joints' efforts.

        Returns
        -------
        str
            ``"N m"`` (torques of revolute joints), ``"N"`` (forces of
            prismatic ones), or ``"N m or N"`` for both kinds.
        """
        return units([self.joints[i] for i in self.active_index], "N m", "N")

    def effort_limit(self) -> np.ndarray | None:
        """The URDF's effort limits of the active joints, when every one is
        given: positive and finite (example-robot-data writes 0, and a file
        without ``<limit effort>`` gives infinity: both mean "not given").

        Returns
        -------
        numpy.ndarray or None
            The limits (m,) (N m, or N), ordered as ``active_joints``, or None.
        """
        model = self.model
        effort = np.array([model.effortLimit[model.idx_vs[model.getJointId(name)]] for name in self.active_joints])
        return effort if np.all(np.isfinite(effort) & (effort > 0)) else None

    def rigid_body(self) -> RigidBody:
        """The model's arrays for the compiled rigid-body kernels (the closed
        loop of :func:`~underact.simulate`), read from the Pinocchio model
        now, so they follow any edit of ``model``.

        Returns
        -------
        RigidBody
            Parents, joint kinds, axes and placements, inertias, armature,
            damping and gravity as contiguous arrays
            (:class:`~underact.model.tree.KinematicTree`).
        """
        return rigid_body(kinematic_tree(self.model))

    def compiled_body(self) -> RigidBody | PlanarBody | TwoLinkBody:
        """The model as the compiled kernels run it: its closed form
        (:class:`~underact._kernels.two_link.TwoLinkBody`) for a planar
        chain of two revolute joints, as the Acrobot and the Pendubot are;
        its planar reduction (:class:`~underact._kernels.planar.PlanarBody`,
        the same dynamics in 3-vectors, about a quarter of the arithmetic)
        when every joint moves in one plane, as the gymnast's do;
        :meth:`rigid_body` otherwise. Read from the Pinocchio model now.

        Returns
        -------
        RigidBody, PlanarBody or TwoLinkBody
        """
        body = self.rigid_body()
        planar = planar_body(body)
        if planar is None:
            return body
        return two_link_body(planar) or planar

    def compiled_dynamics(self) -> NamedTuple | None:
        """The plant of the compiled RK4 step
        (:class:`~underact.model.integration.RK4Stepper`): the model's
        :meth:`compiled_body`, read now; None when a subclass has forward
        dynamics of its own (it overrides :meth:`accelerations` and not this
        method) or the model has a joint the compiled kernels do not support,
        so the step takes :meth:`accelerations` from Python.

        Returns
        -------
        NamedTuple or None
            A plant of :mod:`underact._kernels.stepping`, or None.
        """
        if type(self).accelerations is not System.accelerations:
            return None
        try:
            return self.compiled_body()
        except ModelError:
            return None

    def linearize(self, q, v, tau) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time linearization xdot = A dx + B dtau at ``(q, v, tau)``.

        With x = (q, v): A = [[0, I], [d qdd/dq, d qdd/dv]], B = [[0], [M^-1 S^T]],
        from Pinocchio's ABA derivatives (damping included in d qdd/dv).

        Parameters
        ----------
        q
            Joint positions (n,) of the operating point (rad, or m).
        v
            Joint velocities (n,) (rad/s, or m/s); zeros at an equilibrium.
        tau
            Active torques (m,) (N m, or N), e.g. ``phi2`` at an equilibrium.

        Returns
        -------
        A : numpy.ndarray
            The state matrix (2n, 2n).
        B : numpy.ndarray
            The input matrix (2n, m).

        Raises
        ------
        InputError
            ``q``, ``v`` or ``tau`` malformed (wrong length, non-finite).
        """
        q, v = self.check_state(q, v)
        tau = self.check_torque(tau)
        full = self.full_torque(tau) - self.damping * v
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(self.model, self.data, self.to_pinocchio(q), v, full)
        minv = np.array(minv)
        n = self.n
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = ddq_dq
        A[n:, n:] = ddq_dv - minv * self.damping  # d/dv of M^-1 (-D v)
        B = np.zeros((2 * n, self.n_active))
        B[n:, :] = minv[:, self.active_index]
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):  # overflow, e.g. |v| ~ 1e200
            raise SimulationError(f"{self.source}: the linearization is not finite at q = {q.tolist()}, "
                                  f"v = {v.tolist()}, tau = {tau.tolist()}")
        return A, B

    def linearize_step(self, q, v, tau, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """The linearization ``dx_next = A dx + B dtau`` of one RK4 step of
        ``dt`` with the active torques held: the dynamics a digital
        controller at that step sees (exact Jacobians, damping included).

        Parameters
        ----------
        q, v
            The state (n,).
        tau
            Active torques (m,), held over the step (N m).
        dt
            The step (s).

        Returns
        -------
        A : numpy.ndarray
            (2n, 2n), with x = (q, v).
        B : numpy.ndarray
            (2n, m).
        """
        q, v = self.check_state(q, v)
        _, A, B = rk4_step_jacobians(self.model, self.data, self.coordinates.to_pinocchio, self.damping, q, v,
                                     self.full_torque(self.check_torque(tau)), positive_number(dt, "dt"))
        return A, B[:, self.active_index]

    # -- energy ----------------------------------------------------------

    def kinetic_energy(self, q, v) -> float:
        """T = 1/2 v^T M(q) v.

        Parameters
        ----------
        q
            Joint positions (n,) (rad, or m).
        v
            Joint velocities (n,) (rad/s, or m/s).

        Returns
        -------
        float
            The kinetic energy (J).

        Raises
        ------
        InputError
            ``q`` or ``v`` is not n finite real numbers.
        """
        q, v = self.check_state(q, v)
        energy = float(pin.computeKineticEnergy(self.model, self.data, self.to_pinocchio(q), v))
        if not np.isfinite(energy):  # overflow, e.g. |v| ~ 1e200
            raise SimulationError(f"{self.source}: the kinetic energy is not finite at q = {q.tolist()}, "
                                  f"v = {v.tolist()}")
        return energy

    def potential_energy(self, q) -> float:
        """Gravitational potential energy V(q), zero at the world origin.

        Parameters
        ----------
        q
            Joint positions (n,) (rad, or m).

        Returns
        -------
        float
            V(q) (J).

        Raises
        ------
        InputError
            ``q`` is not n finite real numbers.
        """
        q, _ = self.check_state(q)
        return float(pin.computePotentialEnergy(self.model, self.data, self.to_pinocchio(q)))

    def energy(self, q, v) -> float:
        """Total mechanical energy T + V.

        Parameters
        ----------
        q
            Joint positions (n,) (rad, or m).
        v
            Joint velocities (n,) (rad/s, or m/s).

        Returns
        -------
        float
            T + V (J).

        Raises
        ------
        InputError
            ``q`` or ``v`` is not n finite real numbers.
        """
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    # -- special configurations ----------------------------------------

    def upright_configuration(self) -> np.ndarray:
        """The configuration of highest potential energy (every link up).

        Found by maximizing V(q) from several starts, within the joints'
        position limits; angles wrapped to [-pi, pi). For the paper's
        Acrobot: (pi/2, 0).

        Returns
        -------
        numpy.ndarray
            q (n,) (rad, or m for a prismatic joint), a copy.

        Raises
        ------
        ModelError
            Gravity is zero or does no work along any joint, so no
            configuration is singled out; or the potential energy has no
            maximum (a prismatic joint along gravity without limits).
        """
        if self._upright is None:
            self._upright = self._potential_extremum(sign=-1.0)
        return self._upright.copy()

    def hanging_configuration(self) -> np.ndarray:
        """The configuration of lowest potential energy (at rest, hanging).

        Returns
        -------
        numpy.ndarray
            q (n,) (rad, or m for a prismatic joint), a copy; found as
            :meth:`upright_configuration` is.
        """
        if self._hanging is None:
            self._hanging = self._potential_extremum(sign=+1.0)
        return self._hanging.copy()

    def gravity_free_joints(self) -> tuple[str, ...]:
        """The joints gravity does no work along: the potential energy does
        not depend on them (a cart's horizontal rail, a Furuta pendulum's
        vertical arm axis; every joint without gravity). Upright and hanging
        put them at 0 (or the limit nearest it), since any value is an
        equilibrium.

        Returns
        -------
        tuple of str
            Joint names, in model order.
        """
        return tuple(name for name, free in zip(self.joint_names, self._gravity_free_mask()) if free)

    def _gravity_free_mask(self) -> np.ndarray:
        """:meth:`gravity_free_joints` as a mask over the coordinates, found once."""
        if self._gravity_free is None:
            self._gravity_free = gravity_free(self.model, self.data, self.coordinates, self.sampling_bounds(),
                                              self.is_angle)
        return self._gravity_free

    def _potential_extremum(self, sign: float) -> np.ndarray:
        if not np.any(self.model.gravity.linear):
            raise ModelError(f"{self.source}: without gravity no configuration is upright or hanging (every one "
                             "is an equilibrium); give the goal and the start yourself, or load it with gravity")
        free = self._gravity_free_mask()
        if free.all():
            raise ModelError(f"{self.source}: gravity does no work along any joint (every axis is along it), so no "
                             "configuration is upright or hanging (every one is an equilibrium); give the goal and "
                             "the start yourself")
        try:
            return potential_extremum(self.model, self.data, self.coordinates, self.sampling_bounds(),
                                      self.search_bounds(), self.is_angle, sign, free)
        except ModelError as err:
            raise ModelError(f"{self.source}: {err}") from None

    def search_bounds(self) -> list[tuple[float | None, float | None]]:
        """Bounds of a local search over configurations (as
        ``scipy.optimize.minimize`` takes them): the URDF limits, and no
        bound for a continuous joint or one without finite limits, so a
        minimum at an angle of +-pi is not on the edge of the search.

        Returns
        -------
        list of (float or None, float or None)
            (lower, upper) per coordinate (rad, or m).
        """
        return [(None, None) if j.kind == "continuous" or not np.isfinite(j.lower) else (j.lower, j.upper)
                for j in self.joints]

    def sampling_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Ranges to sample each coordinate over: the URDF limits, or
        [-pi, pi) for angles without a usable range, [-1, 1] m otherwise.

        Returns
        -------
        lower, upper : numpy.ndarray
            Bounds (n,) (rad, or m).
        """
        lower = np.empty(self.n)
        upper = np.empty(self.n)
        for i, joint in enumerate(self.joints):
            if np.isfinite(joint.lower) and np.isfinite(joint.upper):
                lower[i], upper[i] = joint.lower, joint.upper
            elif joint.is_angle:
                lower[i], upper[i] = -np.pi, np.pi
            else:
                lower[i], upper[i] = -1.0, 1.0
        return lower, upper

    def outside_position_limits(self, q) -> np.ndarray:
        """Which coordinates of the states ``q`` lie outside the URDF's
        position limits [lower, upper] (continuous joints have none). The
        simulation has no joint stops, so a run can go where the robot
        cannot; the swing-up metrics and the studies' criterion count such
        a run as failed.

        Parameters
        ----------
        q
            Joint positions (..., n) (rad, or m), in model order.

        Returns
        -------
        numpy.ndarray
            Bool, the shape of ``q``: True where a coordinate is below its
            lower or above its upper limit by more than rounding (1e-9
            relative); a sample on a limit is within it.

        Raises
        ------
        InputError
            ``q`` is not real numbers, n to a state.
        """
        q = real_array(q, f"{self.source}: states")
        if q.ndim == 0 or q.shape[-1] != self.n:
            raise InputError(f"{self.source}: states must be (..., {self.n}) arrays, got shape {q.shape}")
        lower = np.array([joint.lower for joint in self.joints])
        upper = np.array([joint.upper for joint in self.joints])
        slack = 1e-9 * (1.0 + np.maximum(np.abs(lower), np.abs(upper)))
        return (q < lower - slack) | (q > upper + slack)

    def __repr__(self) -> str:
        return (
            f"System({Path(self.source).name if self.urdf_path else self.source!s}, "
            f"n={self.n}, passive={list(self.passive_joints)}, "
            f"active={list(self.active_joints)}, gravity={self.gravity:g})"
        )


def _folders(package_dirs) -> list[Path]:
    """``package_dirs`` as a list of absolute folders (Pinocchio looks a
    relative one up from its own working folder): one path, or an iterable
    of them, each an existing folder."""
    if package_dirs is None:
        return []
    if isinstance(package_dirs, (str, os.PathLike)):
        package_dirs = [package_dirs]
    folders = list(package_dirs) if hasattr(package_dirs, "__iter__") else None
    if folders is None or not all(isinstance(p, (str, os.PathLike)) for p in folders):
        raise ModelError(f"package_dirs must be a folder or a list of folders, got {package_dirs!r}")
    for folder in folders:
        if not Path(folder).is_dir():
            raise ModelError(f"package folder {str(folder)!r} "
                             f"{'is not a folder' if Path(folder).exists() else 'does not exist'}")
    return [Path(folder).absolute() for folder in folders]


def _check_gravity(gravity: float, source: str) -> float:
    try:
        g = float(gravity)
    except (TypeError, ValueError):
        raise InputError(f"{source}: gravity must be a number in m/s^2, got {gravity!r}") from None
    if not np.isfinite(g) or g < 0:
        raise InputError(f"{source}: gravity must be finite and >= 0 (magnitude along -z), got {g}")
    return g


def _check_gravity_fits(model: pin.Model, data: pin.Data, gravity: float, source: str) -> None:
    """:class:`ModelError` when the gravity torques and the potential energy
    overflow (at the neutral configuration) at this gravity."""
    q = pin.neutral(model)
    phi = pin.computeGeneralizedGravity(model, data, q)
    if not (np.all(np.isfinite(phi)) and np.isfinite(pin.computePotentialEnergy(model, data, q))):
        raise ModelError(f"{source}: gravity {gravity:g} m/s^2 overflows the potential energy and the gravity "
                         "torques (not finite at the neutral configuration)")


def check_system(system, label: str = "system") -> System:
    """``system`` itself when it is a :class:`System`, else :class:`InputError`
    (a URDF path passed where a loaded system belongs, say)."""
    if not isinstance(system, System):
        hint = " (load it first: underact.load(path))" if isinstance(system, (str, Path)) else ""
        raise InputError(f"{label} must be an underact System{hint}, got {system!r}")
    return system


def check_same_joints(model: System, system: System, what: str) -> None:
    """:class:`InputError` unless ``model`` (the one ``what`` was built for)
    splits its joints as ``system`` does: as many, with the active ones at
    the same indices. The two may be different models of one robot (a
    robustness study's plant), but a torque ordered as one's active joints
    must drive the same joints of the other."""
    if model.n != system.n or not np.array_equal(model.active_index, system.active_index):
        raise InputError(f"{what} was built for {model.source} (n = {model.n}, active joints "
                         f"{list(model.active_joints)} at {model.active_index.tolist()}), but {system.source} has "
                         f"n = {system.n}, active joints {list(system.active_joints)} at "
                         f"{system.active_index.tolist()}")
