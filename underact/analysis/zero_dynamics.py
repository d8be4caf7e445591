"""Zero dynamics of the partially linearized closed loops, eqs. (27) and (50).

Collocated PFL (11) with the output ``q2 - q2d`` makes the surface z = 0 an
attractive integral manifold (eqs. 22-23). On it q2 = q2d, q2dot = q2d_dot,
q2ddot = q2d_ddot, and the passive joints obey the first block of the
dynamics, eq. (20) with z = 0::

    M11 q1ddot + M12 q2d_ddot + h1 + phi1 = 0        (eq. 27)

Non-collocated PFL (35) with the output ``q1 - q1d`` makes eta = 0 the
manifold; on it q1 = q1d and the active joints obey eq. (43)/(49) with
eta = 0::

    q2ddot = -M12^+ (M11 q1d_ddot + h1 + phi1)       (eq. 50)

Both are evaluated from the :class:`~underact.System`'s Pinocchio terms (CRBA
for M, RNEA for h + phi, the URDF's joint damping in h), never from
hand-written formulas, so they hold for any URDF.

A reference that is a feedback function of the state, such as the swing-up
law (53) ``q2d = 2 alpha/pi atan(q1dot)``, raises the order of the collocated
zero dynamics (eq. 54): the state is (q1, q1dot, q1ddot) and (27), linear in
the jerk, is solved for it (see :class:`CollocatedZeroDynamics`). Derivations:
docs/derivations.md, sections 3 ("Zero dynamics (27) and (50)") and 4
("Collocated zero dynamics of a feedback reference").

Their solutions (:mod:`underact.analysis.response`), equilibria
(:mod:`underact.analysis.equilibria`) and phase portraits
(:mod:`underact.analysis.portraits`) have modules of their own.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import pinocchio as pin

from ..control.outer_loop import check_reference
from ..control.references import ArctanReference, ConstantReference, Reference
from ..exceptions import InputError
from ..model.coordinates import wrap_angles
from ..model.coupling import require_coupling
from ..model.system import System

__all__ = ["ZeroDynamics", "CollocatedZeroDynamics", "NonCollocatedZeroDynamics"]

_SUFFIXES = ("", "_dot", "_ddot")
#: Finite-difference steps for the derivatives of a feedback reference: about
#: eps^(1/4) for a second derivative and eps^(1/3) for a first one, the steps
#: that balance truncation against round-off (errors ~1e-8 and ~1e-10).
_STEP_SECOND = 1e-4
_STEP_FIRST = 1e-5


class ZeroDynamics(ABC):
    """The zero dynamics ``xdot = f(t, x)`` of one closed loop, as a callable.

    Attributes
    ----------
    system : System
        The plant.
    reference : Reference
        The reference of the linearized output.
    joints : tuple of str
        The internal joints, whose motion the zero dynamics describe
        (passive for the collocated loop, active for the non-collocated one).
    internal_index : numpy.ndarray
        Their indices into the robot's ``q``/``v``.
    order : int
        Time derivatives per internal joint in the state: 2, or 3 for a
        feedback reference (eq. 54).
    state_names, state_units : tuple of str
        One per state entry, e.g. ``("shoulder", "shoulder_dot")`` and
        ``("rad", "rad/s")``.
    angles : numpy.ndarray of bool
        Which state entries are angles (revolute or continuous joint
        positions), to be read modulo 2 pi.

    Parameters
    ----------
    system
        The plant.
    reference
        The (checked) reference of the linearized output.
    internal
        Indices into ``q``/``v`` of the internal joints: the passive ones
        for the collocated loop, the active ones for the non-collocated one.
    """

    order: int

    def __init__(self, system: System, reference: Reference, internal: np.ndarray) -> None:
        self.system = system
        self.reference = reference
        self.internal_index = np.asarray(internal, dtype=np.intp)
        self.joints = tuple(system.joint_names[i] for i in self.internal_index)
        self._q = np.empty(system.n)
        self._v = np.empty(system.n)
        p, a = system.passive_index, system.active_index
        self._p, self._a = p, a
        self._pp, self._pa = np.ix_(p, p), np.ix_(p, a)

    def _init_state_layout(self, order: int) -> None:
        self.order = order
        units = [("rad" if self.system.is_angle[i] else "m") for i in self.internal_index]
        self.state_names = tuple(f"{name}{s}" for s in _SUFFIXES[:order] for name in self.joints)
        self.state_units = tuple(
            u + ("" if k == 0 else "/s" if k == 1 else "/s^2") for k in range(order) for u in units
        )
        k = len(self.joints)
        self.angles = np.zeros(order * k, dtype=bool)
        self.angles[:k] = self.system.is_angle[self.internal_index]

    @property
    def dimension(self) -> int:
        """Size of the zero-dynamics state."""
        return len(self.state_names)

    def __call__(self, t: float, x) -> np.ndarray:
        """The vector field xdot at time ``t`` and state ``x`` (solve_ivp's signature).

        Parameters
        ----------
        t
            Time (s).
        x
            The zero-dynamics state (``dimension``,), ordered as
            ``state_names`` (units ``state_units``).

        Returns
        -------
        numpy.ndarray
            xdot (``dimension``,).

        Raises
        ------
        InputError
            ``x`` is not ``dimension`` numbers, or the reference returns a
            wrong shape or a non-finite value on the manifold.
        """
        return self._field(float(t), self._state(x))

    def _state(self, x) -> np.ndarray:
        """``x`` as a float array of the state's size, or :class:`InputError`."""
        try:
            x = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"zero-dynamics state must be numbers {list(self.state_names)}, got {x!r}") from None
        if x.shape != (self.dimension,):
            raise InputError(
                f"zero-dynamics state has shape {x.shape}, expected ({self.dimension},) "
                f"= {list(self.state_names)}"
            )
        return x

    @abstractmethod
    def _field(self, t: float, x: np.ndarray) -> np.ndarray:
        """The vector field on a checked state."""

    @abstractmethod
    def robot_state(self, t: float, x) -> tuple[np.ndarray, np.ndarray]:
        """The robot's ``(q, v)`` on the manifold at zero-dynamics state ``x``.

        Parameters
        ----------
        t
            Time (s), at which the reference is evaluated.
        x
            The zero-dynamics state (``dimension``,).

        Returns
        -------
        q, v : numpy.ndarray
            Joint positions and velocities (n,), new arrays.
        """

    @abstractmethod
    def from_robot_state(self, t: float, q, v) -> np.ndarray:
        """The zero-dynamics state of a robot state lying on the manifold.

        Parameters
        ----------
        t
            Time (s).
        q, v
            Joint positions and velocities (n,) (rad, rad/s).

        Returns
        -------
        numpy.ndarray
            The zero-dynamics state (``dimension``,).
        """

    def wrap(self, x, lower: float = -np.pi) -> np.ndarray:
        """``x`` (one state or rows of states) with its angles wrapped to
        ``[lower, lower + 2 pi)``.

        Parameters
        ----------
        x
            One state (``dimension``,) or rows of states (N, ``dimension``).
        lower
            Lower end of the window of the angles (rad, default -pi).

        Returns
        -------
        numpy.ndarray
            ``x`` with the entries flagged in ``angles`` wrapped; the others
            unchanged.
        """
        return wrap_angles(x, self.angles, lower)

    def _assemble(self, q1, v1, q2, v2) -> None:
        """The robot state ``(self._q, self._v)`` from its passive and active parts."""
        self._q[self._p], self._q[self._a] = q1, q2
        self._v[self._p], self._v[self._a] = v1, v2

    def _terms(self) -> tuple[np.ndarray, np.ndarray]:
        """M and h + phi at the assembled ``(self._q, self._v)``."""
        system = self.system
        qp = system.to_pinocchio(self._q)
        M = pin.crba(system.model, system.data, qp)
        return M, system.bias(qp, self._v)

    def _time_reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of a reference of time only.

        The robot state is passed as NaN: a reference that reads it gives a
        non-finite output, which is refused.
        """
        nan = np.full(self.system.n, np.nan)
        out = self.reference(t, nan, nan)
        return tuple(self._checked(value, t) for value in out)

    def _checked(self, value, t: float) -> np.ndarray:
        value = np.atleast_1d(np.asarray(value, dtype=float))
        size = self.reference.size
        if value.shape != (size,):
            raise InputError(
                f"reference {self.reference!r} returned shape {value.shape} at t = {t:g}, "
                f"expected ({size},), one per {self._output_role} joint"
            )
        if not np.all(np.isfinite(value)):
            raise InputError(
                f"reference {self.reference!r} is not defined on the zero-dynamics manifold: "
                f"it returned {value.tolist()} at t = {t:g} with the {self._output_role} joints' "
                f"state unknown. The {self._loop} zero dynamics need a reference of "
                f"{self._allowed_arguments} only"
            )
        return value

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.system!r}, {self.reference!r}, "
                f"state={list(self.state_names)})")


class CollocatedZeroDynamics(ZeroDynamics):
    """Zero dynamics (27) of collocated PFL (11): the passive joints on z = 0.

    With a reference of time (``reference.has_derivatives``, e.g.
    :class:`~underact.ConstantReference`), the state is ``(q1, q1dot)`` and
    ``q1ddot = -M11^-1 (M12 q2d_ddot + h1 + phi1)`` evaluated at
    ``q = (q1, q2d)``, ``v = (q1dot, q2d_dot)``: eq. (20) with z = 0.

    With a feedback reference ``q2d = f(t, q1, q1dot)`` (e.g. the arctan law
    (53)), the state is ``(q1, q1dot, q1ddot)`` and (27) is solved for the
    jerk, ``(M12 f_v) q1dddot = -(M11 q1ddot + M12 a0 + h1 + phi1)`` with
    ``f_v = df/dq1dot`` (``M12 f_v``, l x l, must be invertible) and ``a0`` the
    jerk-free part of q2d_ddot: eq. (54) for the Acrobot. The derivatives of f are analytic for
    :class:`~underact.ArctanReference`, central finite differences otherwise;
    f may read t and the passive state only. Derivation: docs/derivations.md,
    section 4 ("Collocated zero dynamics of a feedback reference").

    Parameters
    ----------
    system
        The plant.
    reference
        Reference of the active joints, size m: of time (with derivatives)
        or a feedback function of t, q1 and q1dot (None: hold them at 0).

    Raises
    ------
    InputError
        The reference has the wrong size, reads the active joints' state, or
        its q1dot-dependence cannot be solved for the jerk.

    Examples
    --------
    >>> import underact as ua
    >>> from underact.analysis import CollocatedZeroDynamics
    >>> acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)
    >>> zd = CollocatedZeroDynamics(acrobot, ua.ArctanReference(acrobot, alpha=1.0))
    >>> zd.state_names
    ('shoulder', 'shoulder_dot', 'shoulder_ddot')
    """

    _output_role = "active"
    _loop = "collocated"

    def __init__(self, system: System, reference: Reference) -> None:
        reference = check_reference(reference, system, system.n_active, np.zeros(system.n_active), "active")
        super().__init__(system, reference, system.passive_index)
        self._feedback = not reference.has_derivatives
        self._allowed_arguments = "t, q1 and q1dot" if self._feedback else "time"
        self._init_state_layout(3 if self._feedback else 2)
        self._check_solvable()

    def _check_solvable(self) -> None:
        """Evaluate once at hanging rest, so a bad reference fails here, by name."""
        q1 = self.system.hanging_configuration()[self._p]
        x = np.r_[q1, np.zeros(self.dimension - q1.size)]
        try:
            self._field(0.0, x)
        except np.linalg.LinAlgError:
            raise InputError(
                f"reference {self.reference!r}: M12 dq2d/dq1dot is singular at hanging rest, so "
                "the zero dynamics (27) cannot be solved for the jerk (eq. 54); does the "
                "reference depend on q1dot?"
            ) from None

    # -- the two vector fields ------------------------------------------

    def _field(self, t, x):
        return self._feedback_field(t, x) if self._feedback else self._tracking_field(t, x)

    def _tracking_field(self, t: float, x: np.ndarray) -> np.ndarray:
        l = self.system.n_passive
        q1, v1 = x[:l], x[l:]
        qd, qd_dot, qd_ddot = self._time_reference(t)
        self._assemble(q1, v1, qd, qd_dot)
        M, b = self._terms()
        q1dd = -np.linalg.solve(M[self._pp], M[self._pa] @ qd_ddot + b[self._p])
        return np.r_[v1, q1dd]

    def _feedback_field(self, t: float, x: np.ndarray) -> np.ndarray:
        l = self.system.n_passive
        q1, v1, a1 = x[:l], x[l:2 * l], x[2 * l:]
        qd, qd_dot, a0, gain = self._along(t, q1, v1, a1)
        self._assemble(q1, v1, qd, qd_dot)
        M, b = self._terms()
        M12 = M[self._pa]
        jerk = np.linalg.solve(M12 @ gain, -(M[self._pp] @ a1 + M12 @ a0 + b[self._p]))
        return np.r_[v1, a1, jerk]

    # -- the feedback reference and its derivatives along the motion ----

    def _position(self, t: float, q1: np.ndarray, v1: np.ndarray) -> np.ndarray:
        """q2d = f(t, q1, q1dot), the active state passed as NaN."""
        q = np.full(self.system.n, np.nan)
        v = np.full(self.system.n, np.nan)
        q[self._p], v[self._p] = q1, v1
        return self._checked(self.reference(t, q, v)[0], t)

    def _along(self, t, q1, v1, a1):
        """q2d, q2d_dot, q2d_ddot at zero jerk (a0), and d q2d_ddot / d jerk = f_v."""
        if isinstance(self.reference, ArctanReference):
            return self._arctan_along(q1, v1, a1)
        f = lambda s: self._position(t + s, q1 + s * v1 + 0.5 * s * s * a1, v1 + s * a1)  # noqa: E731
        h = _STEP_SECOND
        f0, fp, fm = f(0.0), f(h), f(-h)
        qd_dot = (fp - fm) / (2 * h)
        a0 = (fp - 2 * f0 + fm) / (h * h)
        gain = np.empty((self.system.n_active, self.system.n_passive))
        for j in range(self.system.n_passive):
            dv = np.zeros_like(v1)
            dv[j] = _STEP_FIRST
            gain[:, j] = (self._position(t, q1, v1 + dv) - self._position(t, q1, v1 - dv)) / (2 * _STEP_FIRST)
        return f0, qd_dot, a0, gain

    def _arctan_along(self, q1, v1, a1):
        """Analytic derivatives of (53), ``c atan(g u)`` with ``u = driver q1dot``,
        ``c = 2 alpha / pi``: u's derivatives are ``driver q1ddot`` and ``driver q1dddot``."""
        ref = self.reference
        c = 2.0 / np.pi * ref.alpha
        g = ref.gain
        u, du = ref.driver @ v1, ref.driver @ a1
        s = 1.0 / (1.0 + (g * u) ** 2)
        qd = c * np.arctan(g * u)
        qd_dot = c * g * s * du
        a0 = -2.0 * c * g**3 * u * s**2 * du**2
        gain = (c * g * s)[:, None] * ref.driver
        return qd, qd_dot, a0, gain

    # -- robot state on the manifold ------------------------------------

    def robot_state(self, t, x):
        """``q = (q1, q2d)``, ``v = (q1dot, q2d_dot)``.

        Parameters
        ----------
        t
            Time (s), at which the reference is evaluated.
        x
            The zero-dynamics state (``dimension``,): ``(q1, q1dot)``, or
            ``(q1, q1dot, q1ddot)`` for a feedback reference.

        Returns
        -------
        q, v : numpy.ndarray
            Joint positions and velocities (n,) on the manifold z = 0, new
            arrays.
        """
        x = self._state(x)
        l = self.system.n_passive
        q1, v1 = x[:l], x[l:2 * l]
        if self._feedback:
            qd, qd_dot, _, _ = self._along(float(t), q1, v1, x[2 * l:3 * l])
        else:
            qd, qd_dot, _ = self._time_reference(float(t))
        self._assemble(q1, v1, qd, qd_dot)
        return self._q.copy(), self._v.copy()

    def from_robot_state(self, t, q, v):
        """``(q1, q1dot)``, or ``(q1, q1dot, q1ddot)`` for a feedback reference,
        with q1ddot the acceleration that makes ``q2d_dot`` equal the robot's
        q2dot (least squares when m > l). A robot at rest with
        ``q2d_dot = 0`` starts with q1ddot = 0.

        Parameters
        ----------
        t
            Time (s).
        q, v
            Joint positions and velocities (n,) (rad, rad/s); only their
            passive entries and, for a feedback reference, the active
            velocities are read.

        Returns
        -------
        numpy.ndarray
            The zero-dynamics state (``dimension``,).

        Raises
        ------
        InputError
            ``q`` or ``v`` is not n finite numbers.
        """
        q, v = self.system.check_state(q, v)
        q1, v1 = q[self._p], v[self._p]
        if not self._feedback:
            return np.r_[q1, v1]
        _, drift, _, gain = self._along(float(t), q1, v1, np.zeros_like(v1))
        a1 = np.linalg.lstsq(gain, v[self._a] - drift, rcond=None)[0]
        return np.r_[q1, v1, a1]


class NonCollocatedZeroDynamics(ZeroDynamics):
    """Zero dynamics (50) of non-collocated PFL (35): the active joints on eta = 0.

    The state is ``(q2, q2dot)`` and ``q2ddot = -M12^+ (M11 q1d_ddot + h1 + phi1)``
    at ``q = (q1d, q2)``, ``v = (q1d_dot, q2dot)``, with
    ``M12^+ = M12^T (M12 M12^T)^-1`` (eq. 31): eq. (49) with eta = 0. This is
    the minimum-norm choice (32) of the paper; when m > l a posture term in
    the null space of M12 (``NonCollocatedPFL(posture=...)``) changes the
    null-space motion and is not modelled here. For the Acrobot with
    q1d = pi/2 it is eq. (57). (Derivation: docs/derivations.md, section 3.)

    Parameters
    ----------
    system
        The plant; it must be strongly inertially coupled, eq. (30).
    reference
        Reference of time of the passive joints, size l (default: hold the
        upright configuration's passive angles).

    Raises
    ------
    CouplingError
        Strong inertial coupling (30) fails, so the output q1 cannot be
        linearized and M12^+ is undefined somewhere.
    InputError
        The reference has the wrong size or is a feedback function of the state.

    Examples
    --------
    >>> import numpy as np, underact as ua
    >>> from underact.analysis import NonCollocatedZeroDynamics
    >>> acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)
    >>> zd = NonCollocatedZeroDynamics(acrobot, ua.ConstantReference(np.pi / 2))
    >>> zd.state_names
    ('elbow', 'elbow_dot')
    """

    _output_role = "passive"
    _loop = "non-collocated"
    _allowed_arguments = "time"

    def __init__(self, system: System, reference: Reference | None = None) -> None:
        require_coupling(system)
        if reference is None:
            reference = ConstantReference(system.upright_configuration()[system.passive_index])
        reference = check_reference(reference, system, system.n_passive, None, "passive")
        if not reference.has_derivatives:
            raise InputError(
                f"reference {reference!r} is a feedback function of the state; the non-collocated "
                "zero dynamics (50) need a reference of time with its derivatives (eq. 38)"
            )
        super().__init__(system, reference, system.active_index)
        self._init_state_layout(2)
        self._time_reference(0.0)

    def _field(self, t, x):
        m = self.system.n_active
        q2, v2 = x[:m], x[m:]
        qd, qd_dot, qd_ddot = self._time_reference(t)
        self._assemble(qd, qd_dot, q2, v2)
        M, b = self._terms()
        M12 = M[self._pa]
        q2dd = -M12.T @ np.linalg.solve(M12 @ M12.T, M[self._pp] @ qd_ddot + b[self._p])
        return np.r_[v2, q2dd]

    def robot_state(self, t, x):
        """``q = (q1d, q2)``, ``v = (q1d_dot, q2dot)``.

        Parameters
        ----------
        t
            Time (s), at which the reference is evaluated.
        x
            The zero-dynamics state ``(q2, q2dot)`` (2 m,).

        Returns
        -------
        q, v : numpy.ndarray
            Joint positions and velocities (n,) on the manifold eta = 0, new
            arrays.
        """
        x = self._state(x)
        m = self.system.n_active
        qd, qd_dot, _ = self._time_reference(float(t))
        self._assemble(qd, qd_dot, x[:m], x[m:2 * m])
        return self._q.copy(), self._v.copy()

    def from_robot_state(self, t, q, v):
        """``(q2, q2dot)``.

        Parameters
        ----------
        t
            Time (s); unused (the state is read off the robot's directly).
        q, v
            Joint positions and velocities (n,) (rad, rad/s); only the
            active entries are read.

        Returns
        -------
        numpy.ndarray
            ``(q2, q2dot)`` (2 m,).

        Raises
        ------
        InputError
            ``q`` or ``v`` is not n finite numbers.
        """
        q, v = self.system.check_state(q, v)
        return np.r_[q[self._a], v[self._a]]
