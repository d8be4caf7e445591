"""Swing-up trajectories by direct multiple shooting (CasADi + IPOPT).

:func:`plan_swing_up` transcribes "from the start state to rest at the goal"
into a nonlinear program over the states at shooting nodes and the active
torques, and IPOPT solves it. Between nodes the dynamics (the URDF's, from
:mod:`underact.planning.symbolic`) are integrated by RK4 steps of ``dt``
with the torque held over each step, as a digital controller running at
``dt`` holds it and as :func:`underact.simulate` integrates: the plan is
exactly what a simulation of its torques computes. The held torques follow
the straight line between the node torques (a first-order-hold profile),
which keeps the torque smooth. Passive torques are exactly zero (they are
not variables); active ones stay within the limit.

The cost (:class:`PlanWeights`) weighs the torque, its rate, the joint
velocities and the mechanical work, plus the horizon when it is searched.
The defaults are matched to the RealAIGym v2 score (each weight is the
score's sensitivity to its term at the solution, iterated to a fixed point
on the C.1 acrobot and pendubot) and expressed in the system's natural
units, so they carry to a robot of another size; docs/planning.md says how.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass, fields
from typing import NamedTuple

import numpy as np

from .._checks import finite_vector, positive_number, thread_count
from .._progress import progress_bar
from ..exceptions import InputError, TorqueLimitError
from ..model.scales import natural_frequency, torque_scale
from ..model.system import System, check_system
from .jit import METHODS, cache_folder, jit_options
from .plan import SwingUpPlan
from .symbolic import SymbolicDynamics, symbolic_dynamics

__all__ = ["PlanWeights", "plan_swing_up"]

#: Horizons tried when none is given, in natural periods 2 pi / w0, shortest
#: first: the first that solves and the next one (warm-started from it), and
#: the cheaper of the two is the plan. On the RealAIGym robots the score is
#: flat from 1.2 to 1.9 periods and falls below (docs/planning.md); a plain
#: initial guess over a long horizon can land in a poor local minimum, which
#: the warm start from a shorter one avoids.
HORIZONS = (1.45, 1.75, 2.1, 2.5, 3.0, 3.6, 4.3, 5.2, 6.2)
#: IPOPT iterations: from the plain guess, and warm-started.
COLD_ITERATIONS, WARM_ITERATIONS = 150, 100


class Unsolved(NamedTuple):
    """An IPOPT run that gave no plan, which the searches read as a failed
    :class:`SwingUpPlan`."""

    status: str
    success: bool = False


@dataclass(frozen=True)
class PlanWeights:
    """Weights of the swing-up cost, dimensionless in the system's natural
    units (w0 = sqrt(g / L) and M g L, :mod:`underact.model.scales`).

    With ``tau`` in M g L, time in 1/w0 and velocities in w0, the cost is
    ``torque * int |tau|^2 + torque_rate * int |dtau/dt|^2 + velocity *
    int |v|^2 + energy * sum |dq . tau|``.

    Attributes
    ----------
    torque
        On the torque integral.
    torque_rate
        On the integral of the torque rate (the node profile's slope).
    velocity
        On the joint velocities' integral.
    energy
        On the absolute mechanical work of the active joints.
    """

    torque: float = 1.0
    torque_rate: float = 0.29
    velocity: float = 0.089
    energy: float = 0.42

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"plan weight {f.name} must be finite and >= 0, got {value}")


#: Smoothing of |x| in the work term, sqrt(x^2 + eps^2) - eps, in J per step over M g L.
_WORK_SMOOTHING = 1e-4


def plan_swing_up(system: System, torque_limit=None, duration: float | None = None, dt: float = 0.002,
                  node_dt: float = 0.01, weights: PlanWeights | None = None, q0=None, v0=None,
                  goal=None, dynamics: SymbolicDynamics | None = None, threads: int | None = None,
                  method: str = "interpreted", progress: bool | None = False) -> SwingUpPlan:
    """Plan a swing-up from ``(q0, v0)`` to rest at ``goal`` within the torque limit.

    Parameters
    ----------
    system
        The robot.
    torque_limit
        Bound on |tau| per active joint (N m, or N for a prismatic joint), one value or one each
        (default: the URDF's effort limits, when positive).
    duration
        Horizon (s), rounded to whole nodes; None searches :data:`HORIZONS`
        (in natural periods).
    dt
        Integration step with the torque held (s): the controller's step.
    node_dt
        Spacing of the shooting nodes (s), a multiple of ``dt``.
    weights
        Cost weights (default :class:`PlanWeights`).
    q0, v0
        Start state (default: hanging at rest).
    goal
        Goal configuration, reached at rest (default: the upright one).
    dynamics
        The system's :class:`SymbolicDynamics`, to reuse one built already.
    threads
        Threads that evaluate the shooting intervals (and their derivatives)
        for IPOPT, in parallel; None (default) uses every core. The plan
        does not depend on it.
    method
        How they are evaluated: ``"interpreted"`` (default) by CasADi's
        virtual machine, or ``"compiled"`` to C by the system's compiler
        (:mod:`underact.planning.jit`): about five times faster, the same
        plan to rounding, after a compile of about half a minute the first
        time for a robot, ``dt`` and ``node_dt``, which is cached.
    progress
        Show a bar of the IPOPT solves (tqdm), each horizon's with its
        outcome: a search of a long chain takes minutes. None shows it
        when stderr is a terminal.

    Returns
    -------
    SwingUpPlan

    Raises
    ------
    TorqueLimitError
        No horizon tried has a swing-up within the limit, or the limit
        cannot even hold the goal.
    InputError
        Bad arguments, naming them; for ``method="compiled"``, no C
        compiler, or a failed compile.
    """
    import casadi  # noqa: F401  (a dependency; imported here so 'import underact' stays light)

    check_system(system)
    limit = _limit(system, torque_limit)
    weights = PlanWeights() if weights is None else weights
    if not isinstance(weights, PlanWeights):
        raise InputError(f"weights must be a PlanWeights, got {weights!r}")
    if dynamics is not None and not isinstance(dynamics, SymbolicDynamics):
        raise InputError(f"dynamics must be the SymbolicDynamics of symbolic_dynamics(system), got {dynamics!r}")
    dt, node_dt = positive_number(dt, "dt"), positive_number(node_dt, "node_dt")
    substeps = int(round(node_dt / dt))
    if substeps < 1 or abs(substeps * dt - node_dt) > 1e-9 * node_dt:
        raise InputError(f"node_dt = {node_dt} must be a whole multiple of dt = {dt}")
    threads = thread_count(threads)
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    if progress not in (True, False, None):
        raise InputError(f"progress must be True, False or None (on a terminal), got {progress!r}")
    q0 = system.hanging_configuration() if q0 is None else finite_vector(q0, system.n, "q0")
    v0 = np.zeros(system.n) if v0 is None else finite_vector(v0, system.n, "v0")
    goal = system.upright_configuration() if goal is None else finite_vector(goal, system.n, "goal")
    dynamics = symbolic_dynamics(system) if dynamics is None else dynamics
    problem = _Problem(system, dynamics, limit, dt, substeps, weights, np.r_[q0, v0], goal, threads, method)
    duration = None if duration is None else positive_number(duration, "duration")
    # a search solves each horizon until one does, and then the next, warm-started: a count, not a total
    with progress_bar(1 if duration else None, 0, progress, "planning (IPOPT)", "solve") as bar:
        problem.bar = bar
        if duration is None:
            return problem.search(2 * np.pi / natural_frequency(system))
        plan = problem.solve(duration, None)
    if not plan.success:
        raise TorqueLimitError(f"{system.source}: no swing-up in {duration:g} s within |tau| <= "
                               f"{limit.tolist()} {system.effort_unit()} found (IPOPT: {plan.status})")
    return plan


def _compile_error(system: System, err: RuntimeError) -> InputError:
    """CasADi's failure to compile the interval of ``system``, said plainly."""
    detail = str(err).strip().splitlines()[-1] if str(err).strip() else repr(err)
    return InputError(f"{system.source}: compiling the shooting interval to C failed ({detail}); "
                      f"use method='interpreted', or empty the compile cache {cache_folder()} if it is damaged")


def _limit(system: System, torque_limit) -> np.ndarray:
    if torque_limit is None:
        effort = system.effort_limit()
        if effort is None:
            raise InputError(f"{system.source}: give torque_limit= (the URDF gives no effort limit, positive and "
                             f"finite, for every active joint {list(system.active_joints)})")
        return effort
    limit = np.broadcast_to(np.asarray(torque_limit, dtype=float), (system.n_active,)).copy()
    if not np.all(np.isfinite(limit) & (limit > 0)):
        raise InputError(f"torque_limit must be positive, got {torque_limit!r}")
    return limit


class _Problem:
    """One swing-up problem, solved at one horizon or over a search."""

    def __init__(self, system: System, dynamics: SymbolicDynamics, limit: np.ndarray, dt: float, substeps: int,
                 weights: PlanWeights, x0: np.ndarray, goal: np.ndarray, threads: int, method: str) -> None:
        self.system, self.dynamics, self.limit, self.dt, self.substeps = system, dynamics, limit, dt, substeps
        self.threads = threads
        # the compiled functions' sources and libraries, removed with the problem
        self._build = tempfile.TemporaryDirectory(prefix="underact-plan-") if method == "compiled" else None
        # CasADi keeps the interval's derivative functions while a solver
        # uses them: holding the solvers lets the next horizon reuse them
        # (compiled, loading them again took 0.6-0.7 s of a 1.4 s search)
        self._solvers: list = []
        self.bar = progress_bar(0, 0, False, "", "")  # plan_swing_up's, while it solves
        self.x0, self.x_goal = x0, np.r_[goal, np.zeros(system.n)]
        phi = np.asarray(dynamics.gravity(goal)).ravel()
        if np.max(np.abs(phi[system.passive_index])) > 1e-8 * max(1.0, np.max(np.abs(phi))):
            raise InputError(f"{system.source}: goal {goal.tolist()} is not an equilibrium of the passive joints")
        self.u_goal = phi[system.active_index]
        if np.any(np.abs(self.u_goal) > limit):
            raise TorqueLimitError(f"{system.source}: holding the goal needs |tau| = {np.abs(self.u_goal).tolist()} "
                                   f"{system.effort_unit()}, above the limit {limit.tolist()}")
        w0, tau_s = natural_frequency(system), torque_scale(system)
        # natural-unit weights back to SI: int tau^2 dt = (tau_s^2 / w0) int (tau/tau_s)^2 d(w0 t), etc.
        self.si = {"torque": weights.torque * w0 / tau_s**2, "torque_rate": weights.torque_rate / (tau_s**2 * w0),
                   "velocity": weights.velocity / w0, "energy": weights.energy / tau_s}
        self.work_smoothing = _WORK_SMOOTHING * tau_s
        self._node = self._node_function()

    def _node_function(self):
        """(x, u_a, u_b) -> (x after one node, [int |tau|^2, int |v|^2, sum |work|])."""
        import casadi as ca

        system, h, n = self.system, self.dt, self.system.n
        x, ua, ub = ca.SX.sym("x", 2 * n), ca.SX.sym("ua", system.n_active), ca.SX.sym("ub", system.n_active)
        selection = np.zeros((n, system.n_active))
        selection[system.active_index, np.arange(system.n_active)] = 1.0
        S = ca.DM(selection)

        def f(state, tau):
            return ca.vertcat(state[n:], self.dynamics.forward(state[:n], state[n:], tau))

        xk, c_tau, c_v, c_work = x, 0, 0, 0
        eps = self.work_smoothing
        for s in range(self.substeps):
            tau = S @ (ua + (s / self.substeps) * (ub - ua))
            k1 = f(xk, tau)
            k2 = f(xk + h / 2 * k1, tau)
            k3 = f(xk + h / 2 * k2, tau)
            k4 = f(xk + h * k3, tau)
            x_next = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            c_tau += h * ca.sumsqr(tau)
            c_v += h * ca.sumsqr(xk[n:])
            work = (x_next[:n] - xk[:n]) * tau
            c_work += ca.sum1(ca.sqrt(work**2 + eps**2) - eps)
            xk = x_next
        options = {} if self._build is None else jit_options(self._build.name, cache_folder())
        try:
            return ca.Function("node", [x, ua, ub], [xk, ca.vertcat(c_tau, c_v, c_work)], options)
        except RuntimeError as err:
            raise _compile_error(system, err) from None

    def solve(self, duration: float, warm: SwingUpPlan | None) -> SwingUpPlan | Unsolved:
        """The plan over ``duration`` (rounded to whole nodes), warm-started
        from ``warm``; :class:`Unsolved` when IPOPT's values are not finite
        (no plan can hold them)."""
        iterations = COLD_ITERATIONS if warm is None else WARM_ITERATIONS
        import casadi as ca

        system, n, m = self.system, self.system.n, self.system.n_active
        node_dt = self.dt * self.substeps
        N = max(1, int(round(duration / node_dt)))
        X, U = ca.MX.sym("X", 2 * n, N + 1), ca.MX.sym("U", m, N + 1)
        X_next, C = self._node.map(N, "thread", self.threads)(X[:, :N], U[:, :N], U[:, 1:])
        costs = {"torque": ca.sum2(C[0, :]), "velocity": ca.sum2(C[1, :]), "energy": ca.sum2(C[2, :]),
                 "torque_rate": ca.sumsqr(ca.diff(U, 1, 1)) / node_dt}
        objective = sum(self.si[name] * term for name, term in costs.items())
        variables = ca.veccat(X, U)
        try:  # the derivatives of a compiled interval are compiled here
            solver = ca.nlpsol("swing_up", "ipopt", {"x": variables, "f": objective,
                                                     "g": ca.vec(X_next - X[:, 1:])},
                               {"ipopt": {"print_level": 0, "max_iter": iterations, "tol": 1e-8,
                                          "acceptable_tol": 1e-6, "sb": "yes"}, "print_time": False})
        except RuntimeError as err:
            if self._build is None:
                raise
            raise _compile_error(system, err) from None
        self._solvers.append(solver)
        lower_x, upper_x = np.full((2 * n, N + 1), -np.inf), np.full((2 * n, N + 1), np.inf)
        lower_x[:, 0] = upper_x[:, 0] = self.x0
        lower_x[:, N] = upper_x[:, N] = self.x_goal
        lower_u, upper_u = np.tile(-self.limit[:, None], (1, N + 1)), np.tile(self.limit[:, None], (1, N + 1))
        lower_u[:, N] = upper_u[:, N] = self.u_goal  # it ends holding the goal
        X_guess, U_guess = self._guess(N, node_dt, warm)
        start = time.perf_counter()
        solution = solver(x0=np.r_[X_guess.ravel(order="F"), U_guess.ravel(order="F")],
                          lbx=np.r_[lower_x.ravel(order="F"), lower_u.ravel(order="F")],
                          ubx=np.r_[upper_x.ravel(order="F"), upper_u.ravel(order="F")], lbg=0.0, ubg=0.0)
        solve_time = time.perf_counter() - start
        stats = solver.stats()
        self.bar.set_postfix_str(f"{N * node_dt:.2f} s horizon: {stats['return_status']}")
        self.bar.update(1)
        w = np.asarray(solution["x"]).ravel()
        X_opt = w[:2 * n * (N + 1)].reshape((2 * n, N + 1), order="F")
        U_opt = w[2 * n * (N + 1):].reshape((m, N + 1), order="F")
        t, q, v, tau = self._samples(X_opt, U_opt)
        cost = float(solution["f"])
        if not (np.isfinite(cost) and all(np.isfinite(part).all() for part in (q, v, tau))):
            return Unsolved(f"{stats['return_status']}, with values that are not finite")
        values = ca.Function("costs", [variables], list(costs.values()))(w)
        return SwingUpPlan(t, q, v, tau, system.joint_names, system.active_joints, self.dt, node_dt,
                           bool(stats["success"]), str(stats["return_status"]), cost,
                           {name: float(value) for name, value in zip(costs, values)}, int(stats["iter_count"]),
                           solve_time)

    def _guess(self, N: int, node_dt: float, warm: SwingUpPlan | None) -> tuple[np.ndarray, np.ndarray]:
        """Node states and torques to start from: ``warm`` stretched onto the
        horizon, or every coordinate ramped from the start to the goal with a
        small sinusoidal torque."""
        n, T = self.system.n, N * node_dt
        nodes = np.arange(N + 1) * node_dt
        if warm is not None:
            s = nodes / T * warm.duration
            q = np.column_stack([np.interp(s, warm.t, column) for column in warm.q.T])
            v = np.column_stack([np.interp(s, warm.t, column) for column in warm.v.T]) * (warm.duration / T)
            u = np.column_stack([np.interp(s, warm.t, column) for column in warm.tau.T])
            return np.column_stack([q, v]).T, u.T
        ramp = nodes / T
        q = self.x0[:n] + np.outer(ramp, self.x_goal[:n] - self.x0[:n])
        v = np.tile((self.x_goal[:n] - self.x0[:n]) / T, (N + 1, 1))
        u = self.u_goal[:, None] + 0.1 * self.limit[:, None] * np.sin(2 * np.pi * ramp[None, :])
        return np.column_stack([q, v]).T, u

    def _samples(self, X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, ...]:
        """The plan at every step, integrated from each node (so the node
        samples are the solver's node states); the last torque holds the goal."""
        import casadi as ca

        system, h, N, substeps = self.system, self.dt, X.shape[1] - 1, self.substeps
        n = system.n
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", n)

        def f(z):
            return ca.vertcat(z[n:], self.dynamics.forward(z[:n], z[n:], u))

        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        step = ca.Function("rk4", [x, u], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)]).map(N)
        # step s of every interval at once: states (substeps, 2n, N), torques (substeps, m, N)
        states, torques = np.empty((substeps, 2 * n, N)), np.empty((substeps, system.n_active, N))
        full = np.zeros((n, N))
        xk = X[:, :N]
        for s in range(substeps):
            torques[s] = U[:, :N] + (s / substeps) * (U[:, 1:] - U[:, :N])
            full[system.active_index] = torques[s]
            states[s] = xk
            xk = np.asarray(step(xk, full))
        # interval by interval, step by step, then the last node
        states = np.vstack([states.transpose(2, 0, 1).reshape(N * substeps, 2 * n), X[:, N]])
        torques = np.vstack([torques.transpose(2, 0, 1).reshape(N * substeps, -1), self.u_goal])
        return np.arange(len(states)) * h, states[:, :n], states[:, n:], torques

    def search(self, period: float) -> SwingUpPlan:
        """The first of :data:`HORIZONS` (periods) that solves, or the next
        one warm-started from it when that costs less."""
        status = ""
        for shorter, longer in zip(HORIZONS, (*HORIZONS[1:], None)):
            plan = self.solve(shorter * period, None)
            if plan.success:
                if longer is None:
                    return plan
                other = self.solve(longer * period, plan)
                return other if other.success and other.cost < plan.cost else plan
            status = plan.status
        raise TorqueLimitError(f"{self.system.source}: no swing-up within |tau| <= {self.limit.tolist()} "
                               f"{self.system.effort_unit()} "
                               f"in up to {HORIZONS[-1] * period:.3g} s (IPOPT: {status})")
