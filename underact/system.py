"""The underactuated system: a Pinocchio model with a passive/active partition.

:func:`load` reads a URDF (see :mod:`underact.annotations` for how joints are
marked active) and :meth:`System.from_pinocchio` wraps a model built in code.
A :class:`System` exposes the partitioned dynamics of the paper, eqs. (1)-(3),
in minimal coordinates: one angle or displacement per degree of freedom, in
the model's joint order. Continuous joints, which Pinocchio stores as a
(cos, sin) pair, are plain angles here.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
from numba.core.errors import TypingError

from .annotations import declared_active_joints, read_urdf, resolve_partition
from .dynamics import BlockIndex, PartitionedDynamics, interleave_cos_sin
from .exceptions import InputError, ModelError, SimulationError, UnderactWarning

__all__ = ["System", "JointInfo", "load", "check_system", "wrap_angles", "link_name"]

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_CONTINUOUS = {
    "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}

#: check_state's marker for "no velocity asked for" (None is refused as a velocity).
_NO_VELOCITY = object()


@dataclass(frozen=True)
class JointInfo:
    """One degree of freedom of a :class:`System`.

    ``lower``/``upper`` are the URDF position limits (``-inf``/``inf`` for a
    continuous joint, or when the URDF gives an empty range such as 0..0).
    """

    name: str
    kind: str  # "revolute", "continuous" or "prismatic"
    passive: bool
    lower: float
    upper: float
    damping: float

    @property
    def is_angle(self) -> bool:
        """True for revolute and continuous joints (coordinates in radians)."""
        return self.kind != "prismatic"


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
        All other movable joints get the other role.
    package_dirs
        Folders in which ``package://`` mesh paths are resolved (only the
        visual model needs them).
    gravity
        Magnitude of gravity in m/s^2, along -z. A URDF cannot say it; the
        paper uses 9.8, Pinocchio's default is 9.81.

    Raises
    ------
    ModelError
        Missing or malformed file, unsupported joint type.
    AnnotationError
        Invalid passive/active partition (see :func:`resolve_partition`).

    Examples
    --------
    >>> import underact as ua
    >>> acrobot = ua.load("urdf/acrobot.urdf", gravity=9.8)
    >>> acrobot.passive_joints, acrobot.active_joints
    (('shoulder',), ('elbow',))
    """
    if not isinstance(path, (str, Path)):
        raise ModelError(f"the URDF path must be a str or Path, got {path!r}")
    path = Path(path)
    robot = read_urdf(path)
    _refuse_mimic_joints(robot, path)
    package_dirs = _folders(package_dirs)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as err:
        raise ModelError(f"Pinocchio cannot build a model from {path}: {err}") from None
    system = System(
        model,
        passive=passive,
        active=active,
        declared_active=declared_active_joints(robot),
        gravity=gravity,
        source=str(path),
    )
    system.urdf_path = path
    system.package_dirs = [str(p) for p in (package_dirs or [])]
    return system


class System:
    """An underactuated mechanical system, eqs. (1)-(2) of the paper.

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
    damping : numpy.ndarray
        Viscous joint damping from the URDF (N m s/rad), applied in ``h``.
    """

    def __init__(
        self,
        model: pin.Model,
        passive: Sequence[str] | None = None,
        active: Sequence[str] | None = None,
        declared_active: Sequence[str] = (),
        gravity: float = 9.81,
        source: str = "<pinocchio model>",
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
        kinds = _joint_kinds(self.model, source)
        _check_inertias(self.model, self.data, source)
        names = [self.model.names[j] for j in range(1, self.model.njoints)]
        passive_names, active_names = resolve_partition(
            names, source, declared_active, passive, active
        )
        self.passive_joints = tuple(passive_names)
        self.active_joints = tuple(active_names)
        self.joint_names = tuple(names)
        self.n = self.model.nv
        self.n_passive = len(passive_names)
        self.n_active = len(active_names)
        self.passive_index = np.array([names.index(j) for j in passive_names], dtype=np.intp)
        self.active_index = np.array([names.index(j) for j in active_names], dtype=np.intp)
        self.blocks = BlockIndex.from_indices(self.passive_index, self.active_index)
        self.damping = np.array(self.model.damping, dtype=float)
        self._damped = bool(np.any(self.damping != 0))
        self.joints = tuple(
            _joint_info(self.model, j, kinds[j - 1], names[j - 1] in passive_names)
            for j in range(1, self.model.njoints)
        )
        self.is_angle = np.array([info.is_angle for info in self.joints])
        self._init_coordinates(kinds)
        self._selection = np.zeros((self.n, self.n_active))
        self._selection[self.active_index, np.arange(self.n_active)] = 1.0
        self._tau_full = np.zeros(self.n)
        self._upright: np.ndarray | None = None
        self._hanging: np.ndarray | None = None

    @classmethod
    def from_pinocchio(
        cls,
        model: pin.Model,
        passive: Sequence[str] | None = None,
        active: Sequence[str] | None = None,
        gravity: float | None = None,
    ) -> System:
        """Wrap a Pinocchio model built in code.

        One of ``passive``/``active`` is required (a model carries no
        transmissions). ``gravity`` defaults to the model's own |g|.
        """
        if not isinstance(model, pin.Model):
            raise ModelError(f"from_pinocchio needs a pinocchio.Model, got {model!r}")
        if passive is None and active is None:
            from .exceptions import AnnotationError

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

    def _init_coordinates(self, kinds: list[str]) -> None:
        plain_v, plain_q, cont_v, cos_q = [], [], [], []
        for j in range(1, self.model.njoints):
            iv, iq = self.model.idx_vs[j], self.model.idx_qs[j]
            if kinds[j - 1] == "continuous":
                cont_v.append(iv)
                cos_q.append(iq)
            else:
                plain_v.append(iv)
                plain_q.append(iq)
        self._plain_v = np.array(plain_v, dtype=np.intp)
        self._plain_q = np.array(plain_q, dtype=np.intp)
        self._cont_v = np.array(cont_v, dtype=np.intp)
        self._cos_q = np.array(cos_q, dtype=np.intp)
        self._sin_q = self._cos_q + 1
        self._has_continuous = bool(cont_v)
        self._q_pin = np.zeros(self.model.nq)
        # Every joint continuous (acrobot, gymnast): Pinocchio's q is
        # (cos q0, sin q0, cos q1, ...), written by one kernel with no index arrays.
        self._all_continuous = len(cont_v) == self.n

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (size ``model.nq``) of the angles ``q``.

        Continuous joints become (cos, sin) pairs. Without continuous joints
        ``q`` itself is returned; otherwise an internal buffer, valid until
        the next call (copy it to keep it). Anything but a float array of n
        entries goes through :meth:`check_state` first (on the hot path,
        where q always is one, the all-continuous case checks nothing more
        than its kernel does).
        """
        buf = self._q_pin
        if self._all_continuous:
            if not isinstance(q, np.ndarray):  # a list would recompile the kernel at every call
                q = self.check_state(q)[0]
            try:
                interleave_cos_sin(q, buf)
            except (TypingError, InputError):  # an array of another dtype, or the wrong size
                interleave_cos_sin(self.check_state(q)[0], buf)
            return buf
        if not isinstance(q, np.ndarray) or q.shape != (self.n,) or q.dtype != float:
            q = self.check_state(q)[0]
        if not self._has_continuous:
            return q
        return self._mixed_configuration(q, buf)

    def _mixed_configuration(self, q: np.ndarray, out: np.ndarray) -> np.ndarray:
        """``out`` (..., nq) = the Pinocchio configuration of ``q`` (..., n)
        for a mix of continuous and other joints: the one state of
        :meth:`to_pinocchio` and the stacks of the batched dynamics alike."""
        out[..., self._plain_q] = q[..., self._plain_v]
        angles = q[..., self._cont_v]
        out[..., self._cos_q] = np.cos(angles)
        out[..., self._sin_q] = np.sin(angles)
        return out

    def from_pinocchio_configuration(self, q_pin: np.ndarray) -> np.ndarray:
        """Minimal coordinates (size n) of a Pinocchio configuration."""
        q_pin = self._check_vector(q_pin, self.model.nq, "q_pin", " (Pinocchio's configuration, cos/sin pairs)")
        q = np.empty(self.n)
        q[self._plain_v] = q_pin[self._plain_q]
        q[self._cont_v] = np.arctan2(q_pin[self._sin_q], q_pin[self._cos_q])
        return q

    def wrap(self, dq: np.ndarray) -> np.ndarray:
        """Wrap the angular entries of a configuration difference (n,), or
        of rows of them (..., n), to [-pi, pi)."""
        if np.shape(dq)[-1:] != (self.n,):
            raise InputError(f"a configuration difference must have {self.n} entries per row "
                             f"{list(self.joint_names)}, got shape {np.shape(dq)}")
        return wrap_angles(dq, self.is_angle)

    # -- validation ------------------------------------------------------

    def check_state(self, q, v=_NO_VELOCITY) -> tuple[np.ndarray, np.ndarray | None]:
        """Return ``q`` (and ``v``, when passed) as float arrays of length n.

        Raises
        ------
        InputError
            Wrong length, a complex or non-finite entry, or ``v=None``, naming
            the argument.
        """
        q = self._check_vector(q, self.n, "q")
        if v is _NO_VELOCITY:
            return q, None
        return q, self._check_vector(v, self.n, "v")

    def check_torque(self, tau) -> np.ndarray:
        """Return ``tau`` (active torques, ordered as ``active_joints``)."""
        return self._check_vector(tau, self.n_active, "tau", f" (one per active joint {list(self.active_joints)})")

    def _check_vector(self, x, size: int, label: str, hint: str = "") -> np.ndarray:
        if x is None or np.iscomplexobj(x):
            raise InputError(f"{label} must be a vector of {size} real numbers, got {x!r}")
        try:
            arr = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{label} must be a vector of {size} numbers, got {x!r}") from None
        if arr.ndim == 0 and size == 1:
            arr = arr.reshape(1)
        if arr.shape != (size,):
            raise InputError(
                f"{label} has shape {arr.shape}, expected ({size},) for {self.source}{hint}"
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{label} = {arr} is not finite")
        return arr

    # -- dynamics --------------------------------------------------------

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), eq. (3): symmetric positive definite, armature included."""
        q, _ = self.check_state(q)
        return pin.crba(self.model, self.data, self.to_pinocchio(q))

    def dynamics(self, q, v) -> PartitionedDynamics:
        """The partitioned terms of eqs. (1)-(2) at ``(q, v)``.

        ``h`` holds Coriolis, centrifugal and viscous damping terms,
        ``phi`` gravity; blocks follow ``passive_index``/``active_index``.
        """
        q, v = self.check_state(q, v)
        qp = self.to_pinocchio(q)
        M = pin.crba(self.model, self.data, qp)
        phi = pin.computeGeneralizedGravity(self.model, self.data, qp)
        h = pin.nonLinearEffects(self.model, self.data, qp, v) - phi + self.damping * v
        return PartitionedDynamics(M, h, phi, self.blocks)

    def bias(self, q_pin: np.ndarray, v: np.ndarray) -> np.ndarray:
        """h + phi at a Pinocchio configuration, unchecked (hot path)."""
        b = pin.nonLinearEffects(self.model, self.data, q_pin, v)
        if self._damped:
            b += self.damping * v
        return b

    def full_torque(self, tau: np.ndarray) -> np.ndarray:
        """Generalized force S^T tau with the active torques in place."""
        full = np.zeros(self.n)
        full[self.active_index] = tau
        return full

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Accelerations qdd from eqs. (1)-(2), with ``tau`` the active torques.

        Computed by Pinocchio's ABA with the URDF's viscous damping
        subtracted from the generalized force (ABA itself ignores it).
        """
        q, v = self.check_state(q, v)
        tau = self.check_torque(tau)
        qdd = self.accelerations(self.to_pinocchio(q), v, tau)
        if not np.all(np.isfinite(qdd)):  # overflow, e.g. |v| ~ 1e200
            raise SimulationError(f"{self.source}: the accelerations are not finite at q = {q.tolist()}, "
                                  f"v = {v.tolist()}, tau = {tau.tolist()}: {qdd.tolist()}")
        return qdd

    def accelerations(self, q_pin: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Unchecked forward dynamics at a Pinocchio configuration (hot path)."""
        full = self._tau_full
        if self._damped:
            np.multiply(self.damping, v, out=full)
            np.negative(full, out=full)
            full[self.blocks.a] += tau
        else:
            full[self.blocks.a] = tau  # the passive entries stay zero
        return pin.aba(self.model, self.data, q_pin, v, full)

    def linearize(self, q, v, tau) -> tuple[np.ndarray, np.ndarray]:
        """Continuous-time linearization xdot = A dx + B dtau at ``(q, v, tau)``.

        With x = (q, v): A = [[0, I], [d qdd/dq, d qdd/dv]], B = [[0], [M^-1 S^T]],
        from Pinocchio's ABA derivatives (damping included in d qdd/dv).
        """
        q, v = self.check_state(q, v)
        tau = self.check_torque(tau)
        full = self.full_torque(tau) - self.damping * v
        ddq_dq, ddq_dv, minv = pin.computeABADerivatives(
            self.model, self.data, self.to_pinocchio(q), v, full
        )
        minv = np.array(minv)
        n = self.n
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = ddq_dq
        A[n:, n:] = ddq_dv - minv * self.damping  # d/dv of M^-1 (-D v)
        B = np.zeros((2 * n, self.n_active))
        B[n:, :] = minv[:, self.active_index]
        return A, B

    # -- energy ----------------------------------------------------------

    def kinetic_energy(self, q, v) -> float:
        """T = 1/2 v^T M(q) v."""
        q, v = self.check_state(q, v)
        return float(pin.computeKineticEnergy(self.model, self.data, self.to_pinocchio(q), v))

    def potential_energy(self, q) -> float:
        """Gravitational potential energy V(q), zero at the world origin."""
        q, _ = self.check_state(q)
        return float(pin.computePotentialEnergy(self.model, self.data, self.to_pinocchio(q)))

    def energy(self, q, v) -> float:
        """Total mechanical energy T + V."""
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    # -- special configurations ----------------------------------------

    def upright_configuration(self) -> np.ndarray:
        """The configuration of highest potential energy (every link up).

        Found by maximizing V(q) from several starts; angles wrapped to
        [-pi, pi). For the paper's Acrobot: (pi/2, 0).
        """
        if self._upright is None:
            self._upright = self._potential_extremum(sign=-1.0)
        return self._upright.copy()

    def hanging_configuration(self) -> np.ndarray:
        """The configuration of lowest potential energy (at rest, hanging)."""
        if self._hanging is None:
            self._hanging = self._potential_extremum(sign=+1.0)
        return self._hanging.copy()

    def _potential_extremum(self, sign: float) -> np.ndarray:
        from scipy.optimize import minimize

        lower, upper = self.sampling_bounds()
        rng = np.random.default_rng(0)
        best, best_value = None, np.inf
        bounds = [
            (None, None) if j.kind == "continuous" or not np.isfinite(j.lower) else (j.lower, j.upper)
            for j in self.joints
        ]

        def objective(q):
            qp = self.to_pinocchio(q)
            value = sign * pin.computePotentialEnergy(self.model, self.data, qp)
            grad = sign * pin.computeGeneralizedGravity(self.model, self.data, qp)
            return value, grad

        for _ in range(8):
            start = rng.uniform(lower, upper)
            res = minimize(objective, start, jac=True, method="L-BFGS-B", bounds=bounds)
            if res.fun < best_value - 1e-12:
                best, best_value = res.x, res.fun
        best = self._polish_equilibrium(best)
        best = np.where(self.is_angle, self.wrap(best), best)
        best[np.abs(best) < 1e-9] = 0.0
        return best

    def _polish_equilibrium(self, q: np.ndarray) -> np.ndarray:
        """Newton steps on the gravity torque phi(q) = 0 (a few digits more
        than the optimizer gives)."""
        for _ in range(20):
            qp = self.to_pinocchio(q)
            phi = pin.computeGeneralizedGravity(self.model, self.data, qp)
            if np.max(np.abs(phi)) < 1e-13:
                break
            jac = pin.computeGeneralizedGravityDerivatives(self.model, self.data, qp)
            step = np.linalg.lstsq(jac, phi, rcond=None)[0]
            q = q - step
        return q

    def sampling_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Ranges to sample each coordinate over: the URDF limits, or
        [-pi, pi) for angles without a usable range, [-1, 1] m otherwise."""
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

    def __repr__(self) -> str:
        return (
            f"System({Path(self.source).name if self.urdf_path else self.source!s}, "
            f"n={self.n}, passive={list(self.passive_joints)}, "
            f"active={list(self.active_joints)}, gravity={self.gravity:g})"
        )


def _refuse_mimic_joints(robot, path: Path) -> None:
    # Pinocchio's URDF parser ignores <mimic>: the joint would become an
    # independent degree of freedom, silently dropping the coupling.
    for joint in robot.iter("joint"):
        if joint.find("mimic") is not None:
            raise ModelError(
                f"{path}: joint {joint.get('name')!r} is a mimic joint; underact refuses mimic "
                "joints (Pinocchio would treat it as an independent degree of freedom)"
            )


def _folders(package_dirs) -> list | None:
    """``package_dirs`` as a list of folders: one path, or an iterable of them."""
    if package_dirs is None or isinstance(package_dirs, (str, os.PathLike)):
        return None if package_dirs is None else [package_dirs]
    folders = list(package_dirs) if hasattr(package_dirs, "__iter__") else None
    if folders is None or not all(isinstance(p, (str, os.PathLike)) for p in folders):
        raise ModelError(f"package_dirs must be a folder or a list of folders, got {package_dirs!r}")
    return folders


def _check_gravity(gravity: float, source: str) -> float:
    try:
        g = float(gravity)
    except (TypeError, ValueError):
        raise InputError(f"{source}: gravity must be a number in m/s^2, got {gravity!r}") from None
    if not np.isfinite(g) or g < 0:
        raise InputError(f"{source}: gravity must be finite and >= 0 (magnitude along -z), got {g}")
    return g


def _check_inertias(model: pin.Model, data: pin.Data, source: str) -> None:
    """Refuse what leaves the dynamics undefined, naming the link: a negative
    or non-finite mass, or an M(q) that is not positive definite (a joint
    that moves no inertia, say). A link inertia tensor that is not positive
    semi-definite is physically impossible but computable: warned about (a
    slender link's near-zero principal inertia rounded below zero, often)."""
    for j in range(1, model.njoints):
        body = model.inertias[j]
        link = link_name(model, j)
        rotational = np.asarray(body.inertia)
        if not (np.isfinite(body.mass) and np.all(np.isfinite(rotational))):
            raise ModelError(f"{source}: link {link!r} has a non-finite mass or inertia")
        if body.mass < 0:
            raise ModelError(f"{source}: link {link!r} has mass {body.mass:g} kg; masses must be >= 0")
        principal = np.linalg.eigvalsh(rotational)
        if principal[0] < -1e-12 * max(1.0, abs(principal[-1])):
            warnings.warn(f"{source}: link {link!r} has an inertia tensor that is not positive semi-definite "
                          f"(principal inertias {np.round(principal, 6).tolist()} kg m^2): physically "
                          "impossible, used as written", UnderactWarning, stacklevel=4)
    # M may be singular at special configurations (a spherical pendulum's
    # yaw at q = 0); it must be regular somewhere: q = 0 and three more
    masses = [pin.crba(model, data, pin.integrate(model, pin.neutral(model), offset))
              for offset in np.random.default_rng(0).uniform(-1.0, 1.0, (4, model.nv)) * [[0.0], [1.0], [2.0], [3.0]]]
    if all(np.linalg.eigvalsh(M)[0] <= 1e-12 * max(1.0, float(np.max(np.diag(M)))) for M in masses):
        still = [model.names[j] for j in range(1, model.njoints)
                 if all(M[model.idx_vs[j], model.idx_vs[j]] <= 1e-12 * max(1.0, float(np.max(np.diag(M))))
                        for M in masses)]
        which = (f": joint(s) {still} move no mass or inertia (link(s) "
                 f"{[link_name(model, model.getJointId(name)) for name in still]})" if still else "")
        raise ModelError(f"{source}: the mass matrix M(q) is singular or indefinite at every configuration "
                         f"tried{which}; check the links' masses and inertias")


def link_name(model: pin.Model, joint: int) -> str:
    """The URDF link that ``joint`` (a Pinocchio joint id) moves: its first
    body frame, or the joint's own name when it has none."""
    return next((f.name for f in model.frames if f.parentJoint == joint and f.type == pin.FrameType.BODY),
                model.names[joint])


def _joint_kinds(model: pin.Model, source: str) -> list[str]:
    kinds = []
    for j in range(1, model.njoints):
        short = model.joints[j].shortname()
        if short in _REVOLUTE:
            kinds.append("revolute")
        elif short in _CONTINUOUS:
            kinds.append("continuous")
        elif short in _PRISMATIC:
            kinds.append("prismatic")
        else:
            kind = short.removeprefix("JointModel")
            raise ModelError(
                f"{source}: joint {model.names[j]!r} has unsupported type {kind}; "
                "underact supports revolute, continuous and prismatic joints "
                "(floating, planar, spherical and mimic joints are refused)"
            )
    return kinds


def _joint_info(model: pin.Model, j: int, kind: str, passive: bool) -> JointInfo:
    iq, iv = model.idx_qs[j], model.idx_vs[j]
    lower, upper = -np.inf, np.inf
    if kind != "continuous":
        lo, up = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if np.isfinite(lo) and np.isfinite(up) and up > lo and max(abs(lo), abs(up)) < 1e10:
            lower, upper = lo, up
    return JointInfo(model.names[j], kind, passive, lower, upper, float(model.damping[iv]))


def wrap_angles(x, angles: np.ndarray, lower: float = -np.pi) -> np.ndarray:
    """Copy of ``x`` (one state or rows of states) with the columns flagged
    in ``angles`` wrapped to ``[lower, lower + 2 pi)``."""
    out = np.array(x, dtype=float)
    out[..., angles] = (out[..., angles] - lower) % (2 * np.pi) + lower
    return out


def check_system(system, label: str = "system") -> System:
    """``system`` itself when it is a :class:`System`, else :class:`InputError`
    (a URDF path passed where a loaded system belongs, say)."""
    if not isinstance(system, System):
        hint = " (load it first: underact.load(path))" if isinstance(system, (str, Path)) else ""
        raise InputError(f"{label} must be an underact System{hint}, got {system!r}")
    return system
