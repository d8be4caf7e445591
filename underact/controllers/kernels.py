"""Compiled kernels of the control laws, one state at a time (numba).

On a 2-link robot a numpy operation costs 0.3-0.8 us whatever its size,
about as much as a whole Pinocchio CRBA, and a control law written in numpy
needs fifteen of them. These kernels run the same equations in compiled
loops instead: one call per control step, reading M and b (from Pinocchio)
and writing into buffers the controller allocated at construction.

Each law has a per-state kernel and a batched one, named in the plural
(``collocated_control`` and ``collocated_controls``, ``lqr_torque`` and
``lqr_torques``), that loops the per-state kernel over the rows of stacked
states, so the single-state and batched paths run the same code. Index
arguments (``passive``, ``active``, ``output``) are integer arrays of joint
indices in minimal coordinates; ``wrap`` flags the entries that are angles,
whose errors are wrapped to [-pi, pi).

The kernels index without bounds checks and check no shapes: the
controllers, references and :func:`underact.batch.control_batch` check
their inputs before calling them, and so must any other caller.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "wrap_angle",
    "outer_loop_command",
    "collocated_torque",
    "collocated_control",
    "collocated_work",
    "collocated_control_packed",
    "collocated_controls",
    "noncollocated_torque",
    "noncollocated_control",
    "noncollocated_work",
    "noncollocated_control_packed",
    "noncollocated_controls",
    "lqr_torque",
    "lqr_torques",
    "lqr_cost",
    "lqr_costs",
    "arctan_position",
    "arctan_positions",
    "locked_velocity",
    "gravity_ratio",
    "energy_shaping_position",
    "energy_shaping_positions",
    "saturate",
]

TWO_PI = 2.0 * np.pi

# Compiled on first use for the argument types, cached on disk. The "numpy"
# error model makes a division by zero give inf or nan (which the callers'
# finiteness checks report) instead of raising, which lets LLVM optimize
# the loops: twice as fast on the batched laws. ``inlined`` kernels are
# also inlined into the kernels that call them (the batched loops), where
# a call per state would cost more than the law.
kernel = njit(cache=True, error_model="numpy")
inlined = njit(cache=True, error_model="numpy", inline="always")


@inlined
def wrap_angle(x: float) -> float:
    """x wrapped to [-pi, pi) (floored modulo, as numpy's ``remainder``)."""
    return (x + np.pi) % TWO_PI - np.pi


@inlined
def outer_loop_command(q, v, ref_q, ref_v, ref_a, kp, kd, output, wrap, tracking, out):
    """Commanded acceleration of the output joints into ``out``.

    ``tracking``: ``qdd_d + kd (qd_d - qd) + kp (q_d - q)``, eqs. (15)/(38);
    otherwise the realizable ``kp (q_d - q) - kd qd``, eqs. (55)/(56).
    """
    for i in range(output.size):
        j = output[i]
        error = ref_q[i] - q[j]
        if wrap[i]:
            error = wrap_angle(error)
        command = kp[i] * error - kd[i] * v[j]
        if tracking:
            command += ref_a[i] + kd[i] * ref_v[i]
        out[i] = command


@inlined
def _cholesky_in_place(A):
    """Lower Cholesky factor of the SPD matrix A, overwriting its lower triangle."""
    k = A.shape[0]
    for j in range(k):
        s = A[j, j]
        for p in range(j):
            s -= A[j, p] * A[j, p]
        A[j, j] = np.sqrt(s)
        for i in range(j + 1, k):
            s = A[i, j]
            for p in range(j):
                s -= A[i, p] * A[j, p]
            A[i, j] = s / A[j, j]


@inlined
def _cholesky_solve_in_place(L, x):
    """x <- A^-1 x with L the factor from :func:`_cholesky_in_place`."""
    k = L.shape[0]
    for i in range(k):
        s = x[i]
        for p in range(i):
            s -= L[i, p] * x[p]
        x[i] = s / L[i, i]
    for i in range(k - 1, -1, -1):
        s = x[i]
        for p in range(i + 1, k):
            s -= L[p, i] * x[p]
        x[i] = s / L[i, i]


@inlined
def _solve_passive_block(M, passive, A, x):
    """x <- M11^-1 x, with ``A`` (l, l) a work buffer for the factor of M11."""
    for i in range(passive.size):
        for j in range(i + 1):
            A[i, j] = M[passive[i], passive[j]]
    _cholesky_in_place(A)
    _cholesky_solve_in_place(A, x)


@inlined
def collocated_torque(M, b, v2, passive, active, r, A, q1dd, tau):
    """Collocated PFL torque, eq. (11), for the active accelerations ``v2``.

    ``tau = M22bar v2 + h2bar + phi2bar`` computed as ``r2 + M21 q1dd`` with
    ``r = M [0; v2] + b`` and ``q1dd = -M11^-1 r1`` (eq. 7): one l x l
    Cholesky solve. ``r`` (n,), ``A`` (l, l) and ``q1dd`` (l,) are work
    buffers; ``q1dd`` holds the passive accelerations afterwards.
    """
    l, m = passive.size, active.size
    for i in range(b.size):
        s = b[i]
        for j in range(m):
            s += M[i, active[j]] * v2[j]
        r[i] = s
    for i in range(l):
        q1dd[i] = -r[passive[i]]
    _solve_passive_block(M, passive, A, q1dd)
    for i in range(m):
        s = r[active[i]]
        for j in range(l):
            s += M[active[i], passive[j]] * q1dd[j]
        tau[i] = s


@inlined
def collocated_control(q, v, M, b, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
                       r, A, q1dd, v2, tau):
    """The outer loop on the active joints into ``v2``, then :func:`collocated_torque`."""
    outer_loop_command(q, v, ref_q, ref_v, ref_a, kp, kd, active, wrap, tracking, v2)
    collocated_torque(M, b, v2, passive, active, r, A, q1dd, tau)


@kernel
def collocated_work(n, l, m):
    """The packed work buffer of :func:`collocated_control_packed`: v2 (m), r (n), q1dd (l), A (l, l)."""
    return np.empty(m + n + l + l * l)


@kernel
def collocated_control_packed(q, v, M, b, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
                              work, tau):
    """:func:`collocated_control` with its buffers in one array from
    :func:`collocated_work` (v2 in its first m entries afterwards): the
    entry from Python, where numba checks every argument, about 60 ns each."""
    n, l, m = b.size, passive.size, active.size
    collocated_control(q, v, M, b, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
                       work[m:m + n], work[m + n + l:].reshape((l, l)), work[m + n:m + n + l], work[:m], tau)


@kernel
def collocated_controls(Q, V, M, B, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
                        V2, tau):
    """:func:`collocated_control` for each row of stacked states."""
    l = passive.size
    r, A, q1dd = np.empty(Q.shape[1]), np.empty((l, l)), np.empty(l)
    for k in range(Q.shape[0]):
        collocated_control(Q[k], V[k], M[k], B[k], ref_q[k], ref_v[k], ref_a[k], kp, kd, wrap,
                           tracking, passive, active, r, A, q1dd, V2[k], tau[k])


@inlined
def noncollocated_torque(M, b, v1, passive, active, tol2, posture_accel, use_posture,
                         gram, y, v2, tau):
    """Non-collocated PFL torque, eqs. (31)-(35), for the passive accelerations ``v1``.

    ``v2 = -M12^+ (M11 v1 + h1 + phi1)`` with ``M12^+ = M12^T G^-1`` and
    ``G = M12 M12^T`` (eq. 31), plus, when ``use_posture``, the null-space
    term ``(I - M12^+ M12) w`` with ``w = posture_accel``; then
    ``tau = M21 v1 + M22 v2 + h2 + phi2``. When the smallest eigenvalue of G
    is below ``tol2`` the pseudo-inverse is damped, ``G + tol2 I``. Returns
    that smallest eigenvalue. ``gram`` (l, l) and ``y`` (l,) are work
    buffers; ``v2`` (m,) holds the active accelerations afterwards.
    """
    l, m = passive.size, active.size
    for i in range(l):
        for j in range(i + 1):
            s = 0.0
            for k in range(m):
                s += M[passive[i], active[k]] * M[passive[j], active[k]]
            gram[i, j] = s
            gram[j, i] = s
    smallest = gram[0, 0] if l == 1 else np.linalg.eigvalsh(gram)[0]
    if smallest < tol2:
        for i in range(l):
            gram[i, i] += tol2
    _cholesky_in_place(gram)
    for i in range(l):
        s = b[passive[i]]
        for j in range(l):
            s += M[passive[i], passive[j]] * v1[j]
        y[i] = s
    _cholesky_solve_in_place(gram, y)
    for k in range(m):
        s = 0.0
        for i in range(l):
            s -= M[passive[i], active[k]] * y[i]
        v2[k] = s
    if use_posture:
        for i in range(l):  # y <- G^-1 M12 w
            s = 0.0
            for k in range(m):
                s += M[passive[i], active[k]] * posture_accel[k]
            y[i] = s
        _cholesky_solve_in_place(gram, y)
        for k in range(m):
            s = posture_accel[k]
            for i in range(l):
                s -= M[passive[i], active[k]] * y[i]
            v2[k] += s
    for i in range(m):
        s = b[active[i]]
        for j in range(l):
            s += M[active[i], passive[j]] * v1[j]
        for j in range(m):
            s += M[active[i], active[j]] * v2[j]
        tau[i] = s
    return smallest


@inlined
def noncollocated_control(q, v, M, b, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
                          tol2, posture, posture_wrap, use_posture, gram, y, w, v1, v2, tau):
    """The outer loop on the passive joints into ``v1``, the posture
    acceleration ``w = posture_kp (posture - q2) - posture_kd q2dot`` (when
    ``use_posture``; ``posture`` (3, m) holds the posture, posture_kp and
    posture_kd), then :func:`noncollocated_torque`; returns its smallest
    eigenvalue of M12 M12^T."""
    outer_loop_command(q, v, ref_q, ref_v, ref_a, kp, kd, passive, wrap, tracking, v1)
    if use_posture:  # the realizable law reads no reference derivatives: pass the posture for them
        outer_loop_command(q, v, posture[0], posture[0], posture[0], posture[1], posture[2], active,
                           posture_wrap, False, w)
    return noncollocated_torque(M, b, v1, passive, active, tol2, w, use_posture, gram, y, v2, tau)


@kernel
def noncollocated_work(l, m):
    """The packed work buffer of :func:`noncollocated_control_packed`: v1 (l), v2 (m), w (m), y (l), G (l, l)."""
    return np.empty(l + 2 * m + l + l * l)


@kernel
def noncollocated_control_packed(q, v, M, b, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive,
                                 active, tol2, posture, posture_wrap, use_posture, work, tau):
    """:func:`noncollocated_control` with its buffers in one array from
    :func:`noncollocated_work` (v1 in its first l entries afterwards)."""
    l, m = passive.size, active.size
    return noncollocated_control(
        q, v, M, b, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active, tol2, posture,
        posture_wrap, use_posture, work[2 * l + 2 * m:].reshape((l, l)),
        work[l + 2 * m:2 * l + 2 * m], work[l + m:l + 2 * m], work[:l], work[l:l + m], tau)


@kernel
def noncollocated_controls(Q, V, M, B, ref_q, ref_v, ref_a, kp, kd, wrap, tracking, passive, active,
                           tol2, posture, posture_wrap, use_posture, V1, smallest, tau):
    """:func:`noncollocated_control` for each row of stacked states;
    ``smallest`` receives each state's smallest eigenvalue of M12 M12^T."""
    l, m = passive.size, active.size
    gram, y, w, v2 = np.empty((l, l)), np.empty(l), np.empty(m), np.empty(m)
    for k in range(Q.shape[0]):
        smallest[k] = noncollocated_control(
            Q[k], V[k], M[k], B[k], ref_q[k], ref_v[k], ref_a[k], kp, kd, wrap, tracking, passive,
            active, tol2, posture, posture_wrap, use_posture, gram, y, w, V1[k], v2, tau[k])


@inlined
def _state_error(q, v, goal, wrap, dx):
    """dx <- (q - q_eq, v) with the angle errors wrapped."""
    n = q.size
    for j in range(n):
        error = q[j] - goal[j]
        dx[j] = wrap_angle(error) if wrap[j] else error
        dx[n + j] = v[j]


@inlined
def lqr_torque(q, v, goal, tau_eq, K, wrap, dx, tau):
    """``tau = tau_eq - K (x - x_eq)`` with the angle errors wrapped; K is
    (m, 2n), ``dx`` (2n,) a work buffer."""
    _state_error(q, v, goal, wrap, dx)
    for i in range(tau.size):
        s = tau_eq[i]
        for j in range(dx.size):
            s -= K[i, j] * dx[j]
        tau[i] = s


@kernel
def lqr_torques(Q, V, goal, tau_eq, K, wrap, tau):
    """:func:`lqr_torque` for each row of stacked states."""
    dx = np.empty(2 * Q.shape[1])
    for k in range(Q.shape[0]):
        lqr_torque(Q[k], V[k], goal, tau_eq, K, wrap, dx, tau[k])


@inlined
def lqr_cost(q, v, goal, S, wrap, dx):
    """The cost-to-go ``(x - x_eq)^T S (x - x_eq)``; ``dx`` (2n,) is a work buffer."""
    _state_error(q, v, goal, wrap, dx)
    cost = 0.0
    for i in range(dx.size):
        s = 0.0
        for j in range(dx.size):
            s += S[i, j] * dx[j]
        cost += dx[i] * s
    return cost


@kernel
def lqr_costs(Q, V, goal, S, wrap, cost):
    """:func:`lqr_cost` for each row of stacked states."""
    dx = np.empty(2 * Q.shape[1])
    for k in range(Q.shape[0]):
        cost[k] = lqr_cost(Q[k], V[k], goal, S, wrap, dx)


@inlined
def arctan_position(v, passive, driver, gain, scaled_alpha, out):
    """The swing-up reference (53), ``q2d = 2 alpha / pi * atan(gain * driver q1dot)``."""
    for i in range(out.size):
        drive = 0.0
        for j in range(passive.size):
            drive += driver[i, j] * v[passive[j]]
        out[i] = scaled_alpha[i] * np.arctan(gain * drive)


@kernel
def arctan_positions(V, passive, driver, gain, scaled_alpha, out):
    """:func:`arctan_position` for each row of stacked velocities."""
    for k in range(V.shape[0]):
        arctan_position(V[k], passive, driver, gain, scaled_alpha, out[k])


@inlined
def locked_velocity(M, v, passive, A, momentum, u):
    """The passive momentum ``p1 = M11 q1dot + M12 q2dot`` into ``momentum``
    and the locked velocity ``u = M11^-1 p1`` into ``u``; returns the locked
    kinetic energy ``1/2 p1^T u``. ``A`` (l, l) is a work buffer."""
    l = passive.size
    for i in range(l):
        s = 0.0
        for j in range(v.size):
            s += M[passive[i], j] * v[j]
        momentum[i] = s
        u[i] = s
    _solve_passive_block(M, passive, A, u)
    kinetic = 0.0
    for i in range(l):
        kinetic += 0.5 * momentum[i] * u[i]
    return kinetic


@inlined
def gravity_ratio(M, phi, passive, active, A, psi, ratio):
    """``ratio = -phi2bar psi^T / |psi|^2`` (m, l) with ``psi = M11^-1 phi1``
    and ``phi2bar = phi2 - M21 psi`` (eq. 8); returns ``|psi|^2`` (the ratio
    is 0/0 where it vanishes, and left unset at exactly 0)."""
    l, m = passive.size, active.size
    for i in range(l):
        psi[i] = phi[passive[i]]
    _solve_passive_block(M, passive, A, psi)
    size = 0.0
    for i in range(l):
        size += psi[i] * psi[i]
    if size > 0.0:
        for i in range(m):
            phi2bar = phi[active[i]]
            for j in range(l):
                phi2bar -= M[active[i], passive[j]] * psi[j]
            for j in range(l):
                ratio[i, j] = -phi2bar * psi[j] / size
    return size


@inlined
def energy_shaping_position(v, M, potential, M_centred, phi_centred, passive, active, goal_energy,
                            energy_range, rest, rest_norm, undefined_below, w0, gain, nudge, center,
                            scaled_alpha, A, momentum, u, psi, D, out):
    """The energy-shaping swing-up reference,
    ``q2d = center + scaled_alpha * atan(gain * e * (D u / w0 + nudge))``.

    ``e = (goal_energy - E_lock) / energy_range`` with ``E_lock`` the locked
    energy (:func:`locked_velocity` plus ``potential``); the pumping
    direction D is the :func:`gravity_ratio` of ``M_centred`` and
    ``phi_centred`` (the active joints at ``center``) over ``rest_norm``,
    or ``rest`` where ``|psi|^2 < undefined_below``. ``A``, ``momentum``,
    ``u``, ``psi`` and ``D`` are work buffers.
    """
    kinetic = locked_velocity(M, v, passive, A, momentum, u)
    deficit = (goal_energy - kinetic - potential) / energy_range
    size = gravity_ratio(M_centred, phi_centred, passive, active, A, psi, D)
    for i in range(active.size):
        drive = nudge
        for j in range(passive.size):
            direction = rest[i, j] if size < undefined_below else D[i, j] / rest_norm
            drive += direction * u[j] / w0
        out[i] = center[i] + scaled_alpha[i] * np.arctan(gain * deficit * drive)


@kernel
def energy_shaping_positions(V, M, potential, M_centred, phi_centred, passive, active, goal_energy,
                             energy_range, rest, rest_norm, undefined_below, w0, gain, nudge, center,
                             scaled_alpha, out):
    """:func:`energy_shaping_position` for each row of stacked states."""
    l, m = passive.size, active.size
    A, momentum, u, psi, D = np.empty((l, l)), np.empty(l), np.empty(l), np.empty(l), np.empty((m, l))
    for k in range(V.shape[0]):
        energy_shaping_position(V[k], M[k], potential[k], M_centred[k], phi_centred[k], passive, active,
                                goal_energy, energy_range, rest, rest_norm, undefined_below, w0, gain,
                                nudge, center, scaled_alpha, A, momentum, u, psi, D, out[k])


@inlined
def saturate(tau, limit, peak):
    """Clip ``tau`` to ``[-limit, limit]`` in place, raise ``peak`` to the
    largest demand seen; returns whether any entry was clipped."""
    clipped = False
    for i in range(tau.size):
        magnitude = abs(tau[i])
        if magnitude > peak[i]:
            peak[i] = magnitude
        if magnitude > limit[i]:
            tau[i] = limit[i] if tau[i] > 0 else -limit[i]
            clipped = True
    return clipped
