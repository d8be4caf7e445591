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
zero dynamics (eq. 54): q2d_dot contains q1ddot and q2d_ddot the jerk, so
the state is (q1, q1dot, q1ddot) and (27), linear in the jerk, is solved for
it. The derivatives of the reference are analytic for
:class:`~underact.ArctanReference` and central finite differences otherwise
(see :class:`CollocatedZeroDynamics`).

Equilibria are found by root finding from a grid of starts
(:func:`find_equilibria`), linearized by central differences
(:func:`jacobian`) and classified from their eigenvalues (:func:`classify`);
when eigenvalues lie on the imaginary axis the linearization cannot decide
stability (the remark after Theorem 1), and the classification says so.
:func:`phase_portrait` integrates a grid of initial states with
``scipy.integrate.solve_ivp``, plus the separatrices of every saddle.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from scipy.integrate import solve_ivp
from scipy.optimize import root

from .controllers.outer_loop import check_reference
from .controllers.references import ArctanReference, ConstantReference, Reference
from .coupling import require_coupling
from .exceptions import InputError, SimulationError
from .system import System, wrap_angles
from .validation import finite_number, finite_vector, nonnegative_number, positive_integer, positive_number

__all__ = [
    "ZeroDynamics",
    "CollocatedZeroDynamics",
    "NonCollocatedZeroDynamics",
    "ZeroDynamicsResponse",
    "integrate",
    "jacobian",
    "classify",
    "Equilibrium",
    "find_equilibria",
    "PhasePortrait",
    "phase_portrait",
    "wrap_angles",
]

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
        """The vector field xdot at time ``t`` and state ``x`` (solve_ivp's signature)."""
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
        """The robot's ``(q, v)`` on the manifold at zero-dynamics state ``x``."""

    @abstractmethod
    def from_robot_state(self, t: float, q, v) -> np.ndarray:
        """The zero-dynamics state of a robot state lying on the manifold."""

    def wrap(self, x, lower: float = -np.pi) -> np.ndarray:
        """``x`` (one state or rows of states) with its angles wrapped to
        ``[lower, lower + 2 pi)``."""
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
    (53)), the state is ``(q1, q1dot, q1ddot)``: along the motion
    ``q2d_dot = f_t + f_q q1dot + f_v q1ddot`` and
    ``q2d_ddot = a0 + f_v q1dddot``, where ``a0`` collects the terms free of
    the jerk. Eq. (27) then reads
    ``(M12 f_v) q1dddot = -(M11 q1ddot + M12 a0 + h1 + phi1)``, linear in the
    jerk (eq. 54 for the Acrobot), and is solved for it; ``M12 f_v`` must be
    invertible (l x l). For :class:`~underact.ArctanReference` the derivatives
    are analytic; for any other feedback reference they are central finite
    differences of the reference along the curve
    ``(t + s, q1 + s q1dot + s^2/2 q1ddot, q1dot + s q1ddot)`` (step 1e-4 s,
    error ~1e-8) and in q1dot (step 1e-5, error ~1e-10). A feedback reference
    may read t and the passive state only: the active state is q2d itself.

    Parameters
    ----------
    system
        The plant.
    reference
        Reference of the active joints, size m.

    Raises
    ------
    InputError
        The reference has the wrong size, reads the active joints' state, or
        its q1dot-dependence cannot be solved for the jerk.

    Examples
    --------
    >>> import underact as ua
    >>> from underact.zero_dynamics import CollocatedZeroDynamics
    >>> acrobot = ua.load("urdf/acrobot.urdf", gravity=9.8)
    >>> zd = CollocatedZeroDynamics(acrobot, ua.ArctanReference(acrobot, alpha=1.0))
    >>> zd.state_names
    ('shoulder', 'shoulder_dot', 'shoulder_ddot')
    """

    _output_role = "active"
    _loop = "collocated"

    def __init__(self, system: System, reference: Reference) -> None:
        reference = check_reference(reference, system.n_active, np.zeros(system.n_active), "active")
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
        """``q = (q1, q2d)``, ``v = (q1dot, q2d_dot)``."""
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
        ``q2d_dot = 0`` starts with q1ddot = 0."""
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
    q1d = pi/2 it is eq. (57).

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
    >>> from underact.zero_dynamics import NonCollocatedZeroDynamics
    >>> acrobot = ua.load("urdf/acrobot.urdf", gravity=9.8)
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
        reference = check_reference(reference, system.n_passive, None, "passive")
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
        """``q = (q1d, q2)``, ``v = (q1d_dot, q2dot)``."""
        x = self._state(x)
        m = self.system.n_active
        qd, qd_dot, _ = self._time_reference(float(t))
        self._assemble(qd, qd_dot, x[:m], x[m:2 * m])
        return self._q.copy(), self._v.copy()

    def from_robot_state(self, t, q, v):
        """``(q2, q2dot)``."""
        q, v = self.system.check_state(q, v)
        return np.r_[q[self._a], v[self._a]]


# -- integration ---------------------------------------------------------


@dataclass(frozen=True)
class ZeroDynamicsResponse:
    """A solution of the zero dynamics: ``t`` (N,), ``x`` (N, dimension).

    ``kind`` is ``"trajectory"``, ``"stable manifold"`` or
    ``"unstable manifold"`` (separatrices of a saddle).
    """

    t: np.ndarray
    x: np.ndarray
    zero_dynamics: ZeroDynamics = field(repr=False)
    kind: str = "trajectory"

    def wrapped(self, lower: float = -np.pi) -> np.ndarray:
        """``x`` with its angles wrapped to ``[lower, lower + 2 pi)``."""
        return self.zero_dynamics.wrap(self.x, lower)


def integrate(
    zero_dynamics: ZeroDynamics,
    x0,
    t_final: float,
    t0: float = 0.0,
    samples: int | None = None,
    bound: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-11,
    kind: str = "trajectory",
) -> ZeroDynamicsResponse:
    """Solve ``xdot = zero_dynamics(t, x)`` from ``x(t0) = x0`` to ``t_final``.

    ``t_final < t0`` integrates backward in time. ``samples`` evenly spaced
    output times (default: the solver's own steps). With ``bound``, the
    integration stops early when a non-angle entry of x exceeds it in
    magnitude (the trajectory leaves the window of a phase portrait, or
    escapes). Uses ``solve_ivp`` with LSODA, which switches to a stiff
    method where the jerk equation (54) stiffens (large q1dot flattens the
    arctan and shrinks its jerk coefficient).

    Raises
    ------
    SimulationError
        The solver fails (the message names the time and state reached).
    """
    t0, t_final = finite_number(t0, "t0"), finite_number(t_final, "t_final")
    x0 = finite_vector(x0, zero_dynamics.dimension, f"x0 = {list(zero_dynamics.state_names)}")
    zero_dynamics(t0, x0)  # the reference's output checked, with a clear error
    t_eval = None if samples is None else np.linspace(t0, t_final, positive_integer(samples, "samples"))
    events = None
    if bound is not None and bound != np.inf:  # inf: no bound
        bound = positive_number(bound, "bound")
        free = ~zero_dynamics.angles

        def leaves(t, x):
            return bound - np.max(np.abs(x[free]))

        leaves.terminal = True
        events = leaves
    sol = solve_ivp(zero_dynamics, (t0, t_final), x0, method="LSODA", t_eval=t_eval,
                    rtol=rtol, atol=atol, events=events)
    if sol.status < 0:
        where = sol.y[:, -1].tolist() if sol.y.size else x0.tolist()
        raise SimulationError(
            f"integrating {zero_dynamics!r} failed near t = {sol.t[-1] if sol.t.size else t0:g}, "
            f"x = {where}: {sol.message}"
        )
    return ZeroDynamicsResponse(sol.t, sol.y.T, zero_dynamics, kind)


# -- equilibria ----------------------------------------------------------


def jacobian(zero_dynamics: ZeroDynamics, x, t: float = 0.0, step: float = 1e-6) -> np.ndarray:
    """d f / d x at ``x`` by central differences (step ``step`` times
    max(1, |x_i|); error ~1e-9 relative for the smooth fields here)."""
    x = np.asarray(x, dtype=float)
    d = x.size
    J = np.empty((d, d))
    for i in range(d):
        h = step * max(1.0, abs(x[i]))
        e = np.zeros(d)
        e[i] = h
        J[:, i] = (zero_dynamics(t, x + e) - zero_dynamics(t, x - e)) / (2 * h)
    return J


def classify(eigenvalues, tol: float = 1e-6) -> tuple[str, str, bool]:
    """Type of an equilibrium from the eigenvalues of its linearization.

    Eigenvalues with ``|Re| <= tol * max(1, max |lambda|)`` count as on the
    imaginary axis. Returns ``(kind, stability, hyperbolic)``:

    - hyperbolic: ``"stable node"``/``"stable focus"`` (asymptotically
      stable), ``"unstable node"``/``"unstable focus"`` or
      ``"saddle"``/``"saddle-focus"`` (unstable); "focus" when some
      eigenvalues are complex;
    - non-hyperbolic with an eigenvalue in the right half plane: still
      unstable (Lyapunov's indirect method), kind ``"non-hyperbolic saddle"``;
    - otherwise the linearization is inconclusive (the remark after
      Theorem 1): ``"center"`` when every eigenvalue is nonzero and purely
      imaginary, ``"non-hyperbolic"`` else; stability ``"inconclusive"``.
    """
    try:
        lam = np.asarray(eigenvalues, dtype=complex).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"eigenvalues must be numbers, got {eigenvalues!r}") from None
    if lam.size == 0 or not np.all(np.isfinite(lam)):
        raise InputError(f"eigenvalues must be a non-empty list of finite numbers, got {eigenvalues!r}")
    tol = nonnegative_number(tol, "tol") * max(1.0, float(np.max(np.abs(lam))))
    positive = int(np.sum(lam.real > tol))
    negative = int(np.sum(lam.real < -tol))
    complex_pair = bool(np.any(np.abs(lam.imag) > tol))
    hyperbolic = positive + negative == lam.size
    if hyperbolic:
        shape = "focus" if complex_pair else "node"
        if positive == 0:
            return f"stable {shape}", "asymptotically stable", True
        if negative == 0:
            return f"unstable {shape}", "unstable", True
        return ("saddle-focus" if complex_pair else "saddle"), "unstable", True
    if positive:
        return "non-hyperbolic saddle", "unstable", False
    on_axis = np.abs(lam.real) <= tol
    if np.all(on_axis) and np.all(np.abs(lam.imag) > tol):
        return "center", "inconclusive", False
    return "non-hyperbolic", "inconclusive", False


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium of the zero dynamics and its linearization.

    Attributes
    ----------
    state : numpy.ndarray
        The equilibrium, angles wrapped to (-pi, pi].
    jacobian : numpy.ndarray
        d f / d x there.
    eigenvalues : numpy.ndarray
        Eigenvalues of the Jacobian, sorted by real part.
    kind, stability : str
        From :func:`classify`.
    hyperbolic : bool
        No eigenvalue on the imaginary axis.
    """

    state: np.ndarray
    jacobian: np.ndarray = field(repr=False)
    eigenvalues: np.ndarray
    kind: str
    stability: str
    hyperbolic: bool

    @property
    def inconclusive(self) -> bool:
        """True when the linearization cannot decide stability (Theorem 1's
        remark: eigenvalues on the imaginary axis, none to their right)."""
        return self.stability == "inconclusive"

    @property
    def label(self) -> str:
        """The kind, with "(linearization inconclusive)" when it is."""
        return self.kind + (" (linearization inconclusive)" if self.inconclusive else "")

    def as_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "state": self.state.tolist(),
            "kind": self.kind,
            "stability": self.stability,
            "linearization_inconclusive": self.inconclusive,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
        }

    def __str__(self) -> str:
        lam = ", ".join(f"{z.real:+.4g}{z.imag:+.4g}j" for z in self.eigenvalues)
        return f"{np.round(self.state, 6).tolist()}: {self.label}, {self.stability}; eigenvalues {lam}"


def _wrap_half_open_above(x: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi], so the hanging or inverted equilibria read +pi, as in the paper."""
    out = np.array(x, dtype=float)
    out[angles] = np.pi - (np.pi - out[angles]) % (2 * np.pi)
    return out


def find_equilibria(
    zero_dynamics: ZeroDynamics,
    t: float = 0.0,
    starts: int = 12,
    tol: float = 1e-9,
) -> list[Equilibrium]:
    """Equilibria of the zero dynamics (frozen at time ``t``), linearized and classified.

    Root finding (MINPACK's hybrid method, :func:`scipy.optimize.root`) from
    a grid of ``starts`` values per internal joint position (angles over
    [-pi, pi), prismatic joints over their sampling range), with every
    derivative entry zero: at an equilibrium they are zero anyway, since the
    state holds positions and their derivatives. Roots are deduplicated
    modulo 2 pi in the angles and sorted.

    Returns
    -------
    list of Equilibrium
    """
    zd = zero_dynamics
    starts = positive_integer(starts, "starts")
    t = finite_number(t, "t")
    k = len(zd.joints)
    lower, upper = zd.system.sampling_bounds()
    axes = []
    for joint in zd.internal_index:
        if zd.system.is_angle[joint]:
            axes.append(np.linspace(-np.pi, np.pi, starts, endpoint=False))
        else:
            axes.append(np.linspace(lower[joint], upper[joint], starts))
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)
    found: list[np.ndarray] = []
    for position in grid:
        x0 = np.r_[position, np.zeros(zd.dimension - k)]
        sol = root(lambda x: zd(t, x), x0, jac=lambda x: jacobian(zd, x, t), method="hybr",
                   options={"xtol": 1e-13})
        if not np.all(np.isfinite(sol.x)) or np.max(np.abs(zd(t, sol.x))) > tol * _field_scale(zd, t, x0):
            continue
        x = _wrap_half_open_above(sol.x, zd.angles)
        x[np.abs(x) < 1e-10] = 0.0
        if not any(np.max(np.abs(wrap_angles(x - y, zd.angles))) < 1e-6 for y in found):
            found.append(x)
    found.sort(key=lambda x: tuple(np.round(x, 9)))
    return [_equilibrium(zd, x, t) for x in found]


def _field_scale(zd: ZeroDynamics, t: float, x0: np.ndarray) -> float:
    """Typical size of the field, so the root tolerance is relative."""
    return max(1.0, float(np.max(np.abs(zd(t, x0)))))


def _equilibrium(zd: ZeroDynamics, x: np.ndarray, t: float) -> Equilibrium:
    J = jacobian(zd, x, t)
    lam = np.linalg.eigvals(J)
    lam = lam[np.lexsort((lam.imag, lam.real))]
    kind, stability, hyperbolic = classify(lam)
    return Equilibrium(x, J, lam, kind, stability, hyperbolic)


# -- phase portraits -----------------------------------------------------


@dataclass(frozen=True)
class PhasePortrait:
    """Trajectories of the zero dynamics, the separatrices of its saddles and its equilibria."""

    zero_dynamics: ZeroDynamics = field(repr=False)
    trajectories: list[ZeroDynamicsResponse]
    separatrices: list[ZeroDynamicsResponse]
    equilibria: list[Equilibrium]


def phase_portrait(
    zero_dynamics: ZeroDynamics,
    initial_states: Sequence,
    duration: float,
    backward: bool = True,
    bound: float | None = None,
    equilibria: list[Equilibrium] | None = None,
    separatrices: bool = True,
    separatrix_duration: float | None = None,
    samples: int = 400,
) -> PhasePortrait:
    """Integrate the zero dynamics from each of ``initial_states``.

    Each start is integrated for ``duration`` seconds forward, and backward
    too when ``backward`` (so the curve through it is drawn whole). For
    every saddle (with ``separatrices``), the one-dimensional stable and
    unstable manifolds of its real eigenvalues are traced from ``1e-5``
    along each eigenvector, both ways, for ``separatrix_duration`` (default
    ``duration``) plus the time ``ln(1e5) / |lambda|`` to leave the saddle:
    the separatrices of the portrait. ``bound`` stops a curve leaving the
    window (see :func:`integrate`). Angles are left unwrapped; plot them on
    the cylinder with :meth:`ZeroDynamicsResponse.wrapped`.
    """
    zd = zero_dynamics
    duration = positive_number(duration, "duration")
    equilibria = find_equilibria(zd) if equilibria is None else equilibria
    spans = [duration, -duration] if backward else [duration]
    trajectories = [integrate(zd, x0, span, samples=samples, bound=bound)
                    for x0 in np.atleast_2d(np.asarray(initial_states, dtype=float)) for span in spans]
    separatrix_duration = duration if separatrix_duration is None else separatrix_duration
    manifolds = [
        curve
        for eq in equilibria if separatrices and "saddle" in eq.kind
        for curve in _separatrices(zd, eq, separatrix_duration, bound, samples)
    ]
    return PhasePortrait(zd, trajectories, manifolds, equilibria)


def _separatrices(zd, eq: Equilibrium, duration, bound, samples) -> list[ZeroDynamicsResponse]:
    values, vectors = np.linalg.eig(eq.jacobian)
    curves = []
    for lam, vec in zip(values, vectors.T):
        if abs(lam.imag) > 1e-9 or abs(lam.real) < 1e-9:
            continue
        unstable = lam.real > 0
        direction = np.real(vec) / np.linalg.norm(np.real(vec))
        kind = "unstable manifold" if unstable else "stable manifold"
        # time to grow from the 1e-5 offset to order one, plus the portrait's duration
        span = duration + np.log(1e5) / abs(lam.real)
        span = span if unstable else -span
        for sign in (1.0, -1.0):
            curves.append(integrate(zd, eq.state + sign * 1e-5 * direction, span,
                                    samples=4 * samples, bound=bound, kind=kind))
    return curves
