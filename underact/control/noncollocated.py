"""Non-collocated partial feedback linearization, eqs. (31)-(38) and (56)."""

from __future__ import annotations

import warnings

import numpy as np

from .._checks import finite_vector, nonnegative_number
from .._kernels.noncollocated import NonCollocatedLaw
from .._kernels.programs import NonCollocatedProgram
from ..exceptions import CouplingError, InputError, UnderactWarning
from ..model.coupling import require_coupling
from ..model.system import System
from .base import FixedDesign, ModelBasedController, angle_flags, as_gain, stacked
from .outer_loop import OuterLoop, check_reference
from .references import Reference

__all__ = ["NonCollocatedPFL"]


class NonCollocatedPFL(FixedDesign, ModelBasedController):
    """Linearize the passive joints through the pseudo-inverse of M12.

    With strong inertial coupling (30), ``v2 = -M12^+ (M11 v1 + h1 + phi1)``
    (eq. 32, ``M12^+ = M12^T (M12 M12^T)^-1``, eq. 31) makes the passive
    accelerations equal ``v1`` (eq. 33); the torque is then eq. (35),
    ``tau = M21tilde v1 + h2tilde + phi2tilde``, computed here as
    ``M21 v1 + M22 v2 + h2 + phi2`` (equal, since M12 M12^+ = I; derivation:
    docs/derivations.md, section 2 ("Non-collocated PFL")).

    When m > l the minimum-norm v2 leaves the (m - l)-dimensional null space
    of M12 free; ``posture`` adds ``(I - M12^+ M12) w`` with
    ``w = posture_kp (posture - q2) - posture_kd q2dot``, which holds the
    active joints near a posture without disturbing q1dd = v1.

    Near-singular M12 at run time: when sigma_min(M12) falls below
    ``singular_tol``, the pseudo-inverse is damped,
    ``M12^T (M12 M12^T + singular_tol^2 I)^-1``, so the torque stays bounded
    (q1dd then only approximates v1); ``singular_count`` counts such calls
    and a :class:`UnderactWarning` is issued once. With
    ``on_singular="raise"`` a :class:`CouplingError` is raised instead.

    Parameters
    ----------
    system
        The system; must have l <= m and pass :func:`inertial_coupling`
        (skip the check with ``check_coupling=False``).
    reference
        Desired passive positions q1d, size l (a :class:`Reference`);
        default: a :class:`ConstantReference` at the upright
        configuration's passive positions (pi/2 for the Acrobot, Section
        3.3).
    kp, kd
        Outer-loop gains of (38)/(56) (1/s^2, 1/s), non-negative scalars or
        one per passive joint (l,).
    outer_loop
        ``"tracking"`` (38), ``"realizable"`` (56) or ``"auto"`` (tracking
        when the reference has derivatives).
    posture
        Active joint positions (m,) (rad, or m) to hold in the null space
        of M12 when m > l; None (default) for no posture term (v2 is then
        the minimum-norm choice of eq. 32). With m = l the null space is
        empty and the term vanishes.
    posture_kp, posture_kd
        Gains of the posture acceleration
        ``w = posture_kp (posture - q2) - posture_kd q2dot`` (1/s^2, 1/s),
        non-negative scalars or one per active joint (m,); angle errors are
        wrapped to [-pi, pi). Used only with ``posture``.
    singular_tol
        sigma_min(M12) below which the pseudo-inverse (31) is damped, in the
        units of M12 (kg m^2 for revolute joints), non-negative. Default:
        0.1 times the smallest sigma_min(M12) found by the coupling check,
        or 1e-6 with ``check_coupling=False``; 0 never damps.
    on_singular
        What to do when sigma_min(M12) < ``singular_tol`` at run time:
        ``"damp"`` (default; damped pseudo-inverse, counted in
        ``singular_count``, with a :class:`UnderactWarning` at the first
        since construction or :meth:`reset`) or ``"raise"``
        (:class:`CouplingError`).
    torque_limit
        Saturation per active joint (N m, or N for a prismatic joint), a
        scalar or one per active joint (None: unlimited).
    check_coupling
        Run :func:`~underact.model.coupling.require_coupling` on ``system``
        at construction (default True): a search of the configuration space
        for rank loss of M12, eq. (30). False skips it (e.g. for timing, or
        when the check has already been done).

    Attributes
    ----------
    coupling : CouplingReport or None
        The coupling check's report (None with ``check_coupling=False``).
    singular_count : int
        Calls (or states of a batched call) that used the damped
        pseudo-inverse since the last :meth:`reset`.

    Raises
    ------
    CouplingError
        l > m, or strong inertial coupling (30) fails the check; at run time,
        with ``on_singular="raise"``, a near-singular M12.
    InputError
        ``on_singular`` is neither ``"damp"`` nor ``"raise"``, a negative
        ``singular_tol``, a ``posture`` that is not m finite numbers, bad
        gains, reference or outer loop (as for :class:`CollocatedPFL`).
    """

    mode = "swing-up"
    _fixed = ("reference", "outer_loop", "kp", "kd", "posture")

    def __init__(self, system: System, reference: Reference | None = None, kp=50.0, kd=10.0,
                 outer_loop: str = "auto", posture=None, posture_kp=10.0, posture_kd=5.0,
                 singular_tol: float | None = None, on_singular: str = "damp",
                 torque_limit=None, check_coupling: bool = True) -> None:
        super().__init__(system, torque_limit)
        l, m = system.n_passive, system.n_active
        if l > m:
            raise CouplingError(
                f"{system.source}: non-collocated PFL needs l <= m (strong inertial coupling, "
                f"eq. 30), but l = {l} passive joints {list(system.passive_joints)} exceed "
                f"m = {m} active joints {list(system.active_joints)}"
            )
        self.coupling = require_coupling(system) if check_coupling else None
        if on_singular not in ("damp", "raise"):
            raise InputError(f"on_singular must be 'damp' or 'raise', got {on_singular!r}")
        self.on_singular = on_singular
        if singular_tol is None:
            singular_tol = 0.1 * self.coupling.min_singular_value if self.coupling else 1e-6
        self.singular_tol = nonnegative_number(singular_tol, "singular_tol")
        # the upright search costs a few optimizer runs: only without a reference
        default = system.upright_configuration()[system.passive_index] if reference is None else None
        self.reference = check_reference(reference, system, l, default, "passive")
        outer = OuterLoop(system, "passive", self.reference, kp, kd, outer_loop)
        self.outer_loop, self.kp, self.kd = outer.loop, outer.kp, outer.kd
        self._outer = outer
        if posture is not None:
            posture = finite_vector(posture, m, f"posture (active joints {list(system.active_joints)})")
        self.posture = posture
        self.posture_kp = as_gain(posture_kp, m, "posture_kp")
        self.posture_kd = as_gain(posture_kd, m, "posture_kd")
        self._tol2 = self.singular_tol ** 2
        self._law = NonCollocatedLaw(system.passive_index, system.active_index, outer.kp, outer.kd, outer.wrap,
                                     outer.tracking, self._tol2, posture, self.posture_kp, self.posture_kd,
                                     angle_flags(system, system.active_index))
        self.singular_count = 0

    @property
    def last_v1(self) -> np.ndarray:
        """The commanded passive accelerations v1 of the last call ((N, l) after a batched call)."""
        return self._law.last_commanded()

    def _near_singular(self, t: float, q: np.ndarray, smallest: float, count: int) -> None:
        if self.on_singular == "raise":
            raise CouplingError(
                f"{self.system.source}: M12 is near-singular at t = {t:.4f}, q = {q.tolist()} "
                f"(sigma_min = {np.sqrt(max(smallest, 0.0)):.3g} < {self.singular_tol:.3g})"
            )
        if self.singular_count == 0:
            warn_near_singular(t, q, stacklevel=7)
        self.singular_count += count

    def law(self, t, q, v, M, bias):
        ref_q, ref_v, ref_a = self.reference.evaluate(t, q, v, M)
        if q.ndim == 1:
            tau, smallest = self._law.torque(q, v, M, bias, ref_q, ref_v, ref_a)
            if smallest < self._tol2:
                self._near_singular(t, q, smallest, 1)
            return tau
        tau, smallest = self._law.torques(q, v, M, bias, *stacked(len(q), ref_q, ref_v, ref_a))
        singular = smallest < self._tol2
        if np.any(singular):
            self._near_singular(t, q[np.flatnonzero(singular)[0]], float(np.min(smallest)),
                                int(np.count_nonzero(singular)))
        return tau

    def _program(self, rows: int = 1) -> NonCollocatedProgram | None:
        """The compiled program (see :meth:`Controller.program`); None with
        ``on_singular="raise"``, which the compiled loop cannot raise."""
        reference = self.reference.program()
        if reference is None or self.on_singular == "raise":
            return None
        system, outer, m = self.system, self._outer, self.system.n_active
        posture = np.vstack([np.zeros(m) if self.posture is None else self.posture, self.posture_kp,
                             self.posture_kd])
        # state: ..., near-singular calls, the time of the first
        return NonCollocatedProgram(system.compiled_body(), system.passive_index, system.active_index, outer.kp,
                                    outer.kd, outer.wrap, outer.tracking, self._tol2, posture,
                                    angle_flags(system, system.active_index), self.posture is not None,
                                    self._limit(), self._state_rows(rows, 2), reference)

    def absorb(self, program, row: int = 0) -> None:
        super().absorb(program, row)
        m = self.system.n_active
        count, first = int(program.state[row, 1 + m]), float(program.state[row, 2 + m])
        if count:
            if self.singular_count == 0:
                warnings.warn(f"M12 near-singular from t = {first:.4f} on ({count} calls): using a damped "
                              "pseudo-inverse (q1dd only approximates v1)", UnderactWarning, stacklevel=4)
            self.singular_count += count

    def reset(self) -> None:
        super().reset()
        self.singular_count = 0
        self.reference.reset()

    def __repr__(self) -> str:
        posture = "" if self.posture is None else f", posture={np.round(self.posture, 6).tolist()}"
        return (f"NonCollocatedPFL({self.reference!r}, kp={self.kp.tolist()}, kd={self.kd.tolist()}, "
                f"outer_loop={self.outer_loop!r}{posture}, singular_tol={self.singular_tol:g}, "
                f"on_singular={self.on_singular!r}{self._limit_repr()})")


def warn_near_singular(t: float, q: np.ndarray, stacklevel: int) -> None:
    """The warning of the first near-singular call since a reset, at time ``t`` and state ``q``."""
    warnings.warn(f"M12 near-singular at t = {t:.4f}, q = {q.tolist()}: using a damped pseudo-inverse "
                  "(q1dd only approximates v1)", UnderactWarning, stacklevel=stacklevel)
