"""Controllers and closed-loop simulation for N states at once.

The dynamics come from :class:`~underact.model.batch.BatchDynamics`
(Pinocchio's ModelPool); each controller's ``batch_torques`` runs its
compiled law over the rows: the same code as the single-state call. States
are stacked as rows: ``Q`` and ``V`` are (N, n), torques (N, m).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import finite_number, positive_integer, thread_count
from .._kernels.programs import loop_is_compiled, run_batch
from .._progress import progress_bar
from ..control.base import Controller
from ..control.supervisor import Supervisor
from ..exceptions import InputError, SimulationError
from ..model.batch import BatchDynamics, check_batch_states
from ..model.system import System, check_same_joints, check_system
from .checks import check_controller, check_steps
from .compiled import compiled_program
from .simulate import COMPILING, SIMULATING, STEPS_PER_CALL

__all__ = ["BatchTrajectory", "control_batch", "simulate_batch", "rk4_batch_step"]


def control_batch(controller: Controller, t: float, Q: np.ndarray, V: np.ndarray,
                  dynamics: BatchDynamics, balancing: np.ndarray | None = None) -> np.ndarray:
    """Saturated torques (N, m) of ``controller`` at N states.

    Supports :class:`ModelBasedController` laws (the PFL controllers),
    :class:`LQR`, and a :class:`Supervisor` of those, whose per-state mode is
    ``balancing`` (a boolean array, updated in place; all False when None).

    Parameters
    ----------
    controller
        An underact :class:`Controller` with a batched law.
    t
        Time (s), the same for every state.
    Q, V
        Positions and velocities (N, n) (rad, rad/s), finite.
    dynamics
        The :class:`~underact.model.batch.BatchDynamics` of the controller's
        system (or of another model with the same joints active), which
        supplies M and h + phi.
    balancing
        A Supervisor's per-state mode (N,) (True: balancing), updated in
        place; None starts every state in swing-up.

    Returns
    -------
    numpy.ndarray
        Saturated torques (N, m) (N m).

    Raises
    ------
    InputError
        ``Q``/``V`` are not finite (N, n) arrays for the controller's
        system, the dynamics' system has other joints or other active ones,
        or the controller has no batched law.
    SimulationError
        The law overflowed at a (finite) state: the message names the first.
    """
    _require_controller(controller)
    t = finite_number(t, "t")
    Q, V = dynamics.check_states(Q, V)
    check_same_joints(controller.system, dynamics.system, f"controller {type(controller).__name__}")
    if balancing is None:
        balancing = np.zeros(len(Q), dtype=bool)
    elif not (isinstance(balancing, np.ndarray) and balancing.dtype == bool and balancing.shape == (len(Q),)):
        raise InputError(f"balancing must be a bool array of one mode per state ({len(Q)},), updated in place; "
                         f"got {balancing!r:.80}")
    tau = controller.batch_torques(t, Q, V, dynamics, balancing)
    overflowed = np.flatnonzero(~np.isfinite(tau).all(axis=1))
    if overflowed.size:
        i = overflowed[0]
        raise SimulationError(f"{type(controller).__name__} returned a non-finite torque {tau[i].tolist()} for "
                              f"state {i} (q = {Q[i].tolist()}, v = {V[i].tolist()}) at t = {t:.6g} s "
                              f"({overflowed.size} of {len(Q)} states)")
    return tau


def _require_controller(controller) -> None:
    if not isinstance(controller, Controller):
        raise InputError(f"batched evaluation needs an underact Controller (CollocatedPFL, NonCollocatedPFL, "
                         f"LQR or Supervisor), got {controller!r}")


@dataclass
class BatchTrajectory:
    """N closed-loop runs sampled together: ``t`` (T,), ``q``/``v`` (T, N, n),
    ``tau`` (T, N, m), ``balancing`` (T, N) for a Supervisor (else all False).

    Attributes
    ----------
    t : numpy.ndarray
        Sample times (T,) (s).
    q, v : numpy.ndarray
        Positions and velocities (T, N, n) (rad, rad/s), run k in column k.
    tau : numpy.ndarray
        Torques (T, N, m) applied from each sample on (N m).
    balancing : numpy.ndarray
        Whether each run is balancing at each sample (T, N), bool.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    balancing: np.ndarray

    def __repr__(self) -> str:
        T, N, n = self.q.shape
        return f"BatchTrajectory({N} runs x {T} samples, t = {self.t[0]:g}..{self.t[-1]:g} s, n = {n})"

    def final_states(self) -> tuple[np.ndarray, np.ndarray]:
        return self.q[-1], self.v[-1]


def simulate_batch(system: System, controller: Controller, Q0, V0, duration: float = 10.0,
                   dt: float = 1e-3, record_every: int = 10, threads: int | None = None,
                   method: str = "auto", progress: bool = False) -> BatchTrajectory:
    """Simulate N closed loops at once (same system and controller, one row of
    ``Q0``/``V0`` each), with the same RK4 and zero-order hold as
    :func:`underact.simulate` (control every ``dt``).

    Samples are kept every ``record_every`` steps (and at the end) to bound
    memory: 1,000 runs of 10 s at dt = 1 ms would need 640 MB otherwise for
    the three-link gymnast (n = 3, m = 2), 400 MB for the Acrobot.

    Parameters
    ----------
    system
        The plant, also the system the dynamics terms are computed for.
    controller
        An underact :class:`Controller` with a batched law (CollocatedPFL,
        NonCollocatedPFL, LQR, or a Supervisor of those); it is reset
        first.
    Q0, V0
        Initial states, one run per row (N, n) (rad, rad/s).
    duration
        Simulated time (s), a whole number of steps ``dt``.
    dt
        Integration and control step (s).
    record_every
        Keep one sample every this many steps (a positive integer), plus
        the last.
    threads
        Threads (default: every core): of the compiled loop, parallel over
        runs, or of Pinocchio's batched calls in the Python loop.
    method
        ``"auto"`` (default): the compiled closed loop
        (:mod:`underact.simulation.compiled`), each run in one compiled
        call, in parallel, when the controller has a program (every
        built-in controller, EnergyPFL and TVLQR included) and the plant is
        a plain System; else the Python loop over the stacked states.
        ``"compiled"`` (or :class:`InputError`) or ``"python"``. The
        compiled loop takes the runs in calls of at most
        :data:`~underact.simulation.simulate.STEPS_PER_CALL` steps (at
        least one run each), so Ctrl-C stops it within a few tenths of a
        second (a run longer than that is one call): the calls under way
        finish, and KeyboardInterrupt goes on.
    progress
        Show a progress bar (tqdm) of the runs done (compiled loop) or of
        the steps (Python loop).

    Returns
    -------
    BatchTrajectory
        The kept samples of every run.

    Raises
    ------
    SimulationError
        A run became non-finite; the message names the run index and time.
    InputError
        Bad states, steps, ``record_every`` or ``threads``, or a controller
        without a batched law or for another system size.
    """
    check_controller(controller, check_system(system))
    _require_controller(controller)
    threads = thread_count(threads)
    Q, V = check_batch_states(system, Q0, V0)
    Q, V = Q.copy(), V.copy()
    dt = check_steps(duration, dt, None, 1)[0]
    steps = int(round(float(duration) / dt))
    record_every = positive_integer(record_every, "record_every")
    controller.reset()
    kept = np.array(sorted(set(range(0, steps + 1, record_every)) | {steps}))
    program = compiled_program(controller, system, method, len(Q))
    if program is None:
        return _python_batch(system, controller, Q, V, dt, steps, kept, threads, progress)
    return _compiled_batch(system, controller, program, Q, V, dt, steps, record_every, kept, threads, progress)


def _compiled_batch(system, controller, program, Q, V, dt, steps, record_every, kept, threads,
                    progress) -> BatchTrajectory:
    """The runs in compiled calls of a few tenths of a second each, in parallel."""
    shape = (len(kept), len(Q))
    out_q, out_v = np.empty(shape + (system.n,)), np.empty(shape + (system.n,))
    out_tau, out_mode = np.empty(shape + (system.n_active,)), np.zeros(shape, dtype=np.int8)
    saturated, failures = np.zeros(shape, dtype=bool), np.full(len(Q), -1, dtype=np.int64)
    plant, active = system.compiled_body(), system.active_index
    with progress_bar(len(Q), 0, progress, SIMULATING, unit="run") as bar:
        if not loop_is_compiled(plant, active, program, batch=True):
            bar.set_description(COMPILING)  # else a first batch sits at 0 % for a minute

        def done(runs: int) -> None:
            bar.set_description(SIMULATING, refresh=False)
            bar.update(runs)

        run_batch(plant, active, program, Q, V, dt, steps, record_every, out_q, out_v, out_tau, out_mode,
                  saturated, failures, threads, STEPS_PER_CALL, done)
    failed = np.flatnonzero(failures >= 0)
    if failed.size:
        raise SimulationError(f"run {int(failed[0])} became non-finite at t = {failures[failed[0]] * dt:.6g} s")
    # as in the Python loop, only a Supervisor reports its runs' modes
    balancing = (out_mode == 1) if isinstance(controller, Supervisor) else np.zeros(shape, dtype=bool)
    return BatchTrajectory(kept * dt, out_q, out_v, out_tau, balancing)


def _python_batch(system, controller, Q, V, dt, steps, kept, threads, progress) -> BatchTrajectory:
    """The stacked states stepped together, the controller's batched law called from Python."""
    dynamics = BatchDynamics(system, threads)
    with progress_bar(steps, 0, progress, SIMULATING, unit="step") as bar:
        return _python_steps(controller, dynamics, Q, V, dt, steps, kept, bar)


def _python_steps(controller, dynamics, Q, V, dt, steps, kept, bar) -> BatchTrajectory:
    balancing = np.zeros(len(Q), dtype=bool)
    out_q, out_v, out_tau, out_b = [], [], [], []
    for k in range(steps + 1):
        tau = controller.batch_torques(k * dt, Q, V, dynamics, balancing)
        if k == kept[len(out_q)]:
            out_q.append(Q.copy()), out_v.append(V.copy()), out_tau.append(tau), out_b.append(balancing.copy())
        if k == steps:
            break
        Q, V = rk4_batch_step(dynamics, Q, V, tau, dt)
        bar.update()
        bad = ~(np.all(np.isfinite(Q), axis=1) & np.all(np.isfinite(V), axis=1))
        if np.any(bad):
            raise SimulationError(f"run {int(np.flatnonzero(bad)[0])} became non-finite at t = {(k + 1) * dt:.6g} s")
    return BatchTrajectory(kept * dt, np.array(out_q), np.array(out_v), np.array(out_tau), np.array(out_b))


def rk4_batch_step(dynamics: BatchDynamics, Q, V, tau, h):
    """One classical RK4 step of every row of (Q, V) under torques ``tau``.

    Parameters
    ----------
    dynamics
        The :class:`~underact.model.batch.BatchDynamics` whose
        ``accelerations`` give qdd (damping included).
    Q, V
        Stacked states (N, n) (rad, rad/s).
    tau
        Active torques (N, m), held over the step (N m).
    h
        Step length (s).

    Returns
    -------
    Q_next, V_next : numpy.ndarray
        The states after ``h``, new arrays (N, n).
    """
    acc = dynamics.accelerations
    A1 = acc(Q, V, tau)
    Q2, V2 = Q + 0.5 * h * V, V + 0.5 * h * A1
    A2 = acc(Q2, V2, tau)
    Q3, V3 = Q + 0.5 * h * V2, V + 0.5 * h * A2
    A3 = acc(Q3, V3, tau)
    Q4, V4 = Q + h * V3, V + h * A3
    A4 = acc(Q4, V4, tau)
    return (Q + h / 6.0 * (V + 2.0 * V2 + 2.0 * V3 + V4),
            V + h / 6.0 * (A1 + 2.0 * A2 + 2.0 * A3 + A4))
