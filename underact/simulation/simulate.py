"""Closed-loop simulation: fixed-step RK4 with a zero-order-hold controller."""

from __future__ import annotations

import numpy as np

from .._kernels.integrators import all_finite
from .._kernels.programs import loop_is_compiled, plant_is_the_model, run
from ..exceptions import InputError, SimulationError
from ..model.integration import RK4Stepper
from ..model.system import System, check_system
from .checks import check_controller, check_steps
from .compiled import MODE_NAMES, compiled_program
from .trajectory import Trajectory

#: The progress bar's label, and its label while numba compiles the loop.
SIMULATING, COMPILING = "simulate", "compile (first use; cached)"
#: Most steps of one call into the compiled loop (a few tenths of a second):
#: Ctrl-C is heard only between calls, and a 10 s run at 1 ms is still one
#: (a batch's call holds as many runs as fit, at least one).
STEPS_PER_CALL = 100_000

__all__ = ["simulate"]


def simulate(
    system: System,
    controller,
    q0,
    v0,
    duration: float = 10.0,
    dt: float = 1e-3,
    control_dt: float | None = None,
    substeps: int = 1,
    progress: bool = False,
    method: str = "auto",
) -> Trajectory:
    """Integrate ``M qdd + h + phi = S^T tau`` under ``tau = controller(t, q, v)``.

    The controller is sampled every ``control_dt`` (default ``dt``) and its
    torque held constant in between (zero-order hold); each ``dt`` is split
    into ``substeps`` classical RK4 steps. The trajectory has one row per
    ``dt``, from t = 0 to ``duration``; ``tau[k]`` is the torque applied over
    ``[t_k, t_k + dt)``.

    Parameters
    ----------
    system
        The plant.
    controller
        Any callable ``(t, q, v) -> tau`` (active torques); ``reset()`` is
        called first when it has one, and its ``mode`` attribute, when
        present, is recorded.
    q0, v0
        Initial state: positions (n,) (rad, or m for a prismatic joint) and
        velocities (n,) (rad/s, or m/s), in model order.
    duration
        Simulated time (s), a whole number of steps ``dt`` (1 to 1e8 of
        them); the trajectory ends at t = ``duration``.
    dt
        Sampling step (s), > 0: one trajectory row per ``dt``.
    control_dt
        Controller sampling period (s), a whole multiple of ``dt`` (default
        None: ``dt``). The torque is held constant between samples.
    substeps
        RK4 steps per ``dt`` (a positive integer, default 1): each of length
        ``dt / substeps``, with the torque held.
    progress
        Show a progress bar (tqdm) for long runs.
    method
        ``"auto"`` (default): the compiled closed loop
        (:mod:`underact.simulation.compiled`) for a built-in controller on a
        plain System, the Python loop otherwise; ``"compiled"`` (or
        :class:`InputError`); ``"python"``. Both give the same trajectory
        (to rounding) and leave the controller in the same state.

    Returns
    -------
    Trajectory
        ``round(duration / dt) + 1`` samples: t, q, v, the applied tau, the
        controller's ``mode`` (``""`` without one) and whether the
        controller's ``saturation_count`` rose at the control call whose
        torque the sample holds.

    Raises
    ------
    SimulationError
        The state or the torque became non-finite; the message gives the time.
    InputError
        Bad initial state, step sizes or controller output shape.
    """
    q, v = check_system(system).check_state(q0, v0)
    q, v = q.copy(), v.copy()
    check_controller(controller, system)
    dt, control_every, substeps = check_steps(duration, dt, control_dt, substeps)
    period = getattr(controller, "control_period", None)  # a wrapper that predicts over its own step
    if period is not None and abs(period - control_every * dt) > 1e-9 * period:
        raise InputError(f"controller {type(controller).__name__} predicts with a model stepped every {period:g} s, "
                         f"but it would be called every {control_every * dt:g} s: give control_dt = {period:g}")
    steps = int(round(float(duration) / dt))
    if hasattr(controller, "reset"):
        controller.reset()
    program = compiled_program(controller, system, method)
    loop = _python_loop if program is None else _compiled_loop
    return loop(system, controller, program, q, v, dt, steps, control_every, substeps, progress)


def _compiled_loop(system, controller, program, q, v, dt, steps, control_every, substeps, progress):
    """The whole run in compiled code, in calls of at most :data:`STEPS_PER_CALL` steps (a hundredth of the
    run with a progress bar), each starting at a control step."""
    n, m = system.n, system.n_active
    out_q, out_v, out_tau = np.empty((steps + 1, n)), np.empty((steps + 1, n)), np.empty((steps + 1, m))
    out_mode, saturated = np.zeros(steps + 1, dtype=np.int8), np.zeros(steps + 1, dtype=bool)
    tau = np.zeros(m)
    plant, active = system.compiled_body(), system.active_index
    own_terms = plant_is_the_model(plant, program)  # once, not per call of a run split by the progress bar
    bar = _progress_bar(steps, progress)
    chunk = control_every * max(1, min(STEPS_PER_CALL, steps if bar is None else steps // 100) // control_every)
    if bar is not None and not loop_is_compiled(plant, active, program):
        bar.set_description(COMPILING)  # else a first run sits at 0 % for a minute
    first = 0
    while first < steps:  # at least one step (check_steps)
        count = min(chunk, steps - first)
        failed_at, torque = run(plant, active, program, own_terms, q, v, tau, dt, first, count, first + count == steps,
                                control_every, substeps, out_q, out_v, out_tau, out_mode, saturated)
        if failed_at >= 0:
            controller.absorb(program)
            _close(bar)
            if torque:
                raise _torque_error(tau, failed_at * dt, q, v)
            last = failed_at - 1
            raise _state_error(failed_at * dt, last * dt, out_q[last], out_v[last], out_tau[last], control_every * dt,
                               dt / substeps)
        first += count
        if bar is not None:
            bar.set_description(SIMULATING, refresh=False)
            bar.update(count)
    _close(bar)
    controller.absorb(program)
    return Trajectory(np.arange(steps + 1) * dt, out_q, out_v, out_tau, MODE_NAMES[out_mode], system.joint_names,
                      system.active_joints, saturated)


def _python_loop(system, controller, program, q, v, dt, steps, control_every, substeps, progress):
    """The run with the controller called from Python at every control step."""
    n, m = system.n, system.n_active
    t_out = np.arange(steps + 1) * dt
    q_out = np.empty((steps + 1, n))
    v_out = np.empty((steps + 1, n))
    tau_out = np.empty((steps + 1, m))
    mode_out = []
    saturated = np.zeros(steps + 1, dtype=bool)
    h = dt / substeps
    tau = np.zeros(m)
    stepper = RK4Stepper(system)
    bar = _progress_bar(steps, progress)
    for k in range(steps + 1):
        t = k * dt
        q_out[k], v_out[k] = q, v
        # the controller sees the plant's state read-only: a law that edits its
        # arguments gets an error instead of moving the plant
        q.flags.writeable = v.flags.writeable = False
        if k % control_every == 0:
            before = getattr(controller, "saturation_count", 0)
            tau = _control(controller, t, q, v, m)
            saturated_now = getattr(controller, "saturation_count", 0) != before
            mode = getattr(controller, "mode", "")
        tau_out[k] = tau
        mode_out.append(mode)
        saturated[k] = saturated_now
        if k == steps:
            break
        q, v, finite = stepper.step(q, v, tau, h, substeps)
        if not finite:
            _close(bar)
            raise _state_error(t + dt, t, q_out[k], v_out[k], tau, control_every * dt, h)
        if bar is not None:
            bar.update(1)
    _close(bar)
    return Trajectory(t_out, q_out, v_out, tau_out, np.array(mode_out), system.joint_names,
                      system.active_joints, saturated)


def _control(controller, t: float, q: np.ndarray, v: np.ndarray, m: int) -> np.ndarray:
    output = controller(t, q, v)
    try:
        if output is None:
            raise TypeError("it returned None")
        tau = np.asarray(output, dtype=float).reshape(-1)
    except (TypeError, ValueError) as err:
        raise InputError(f"controller {controller!r} did not return torques at t = {t:.6g} s: {err}") from err
    if tau.shape != (m,):
        raise InputError(f"controller {controller!r} returned {tau.shape[0]} torques, expected {m}")
    if not all_finite(tau):
        raise _torque_error(tau, t, q, v)
    return tau


def _torque_error(tau, t: float, q, v) -> SimulationError:
    return SimulationError(f"the controller returned a non-finite torque {tau.tolist()} at t = {t:.6g} s "
                           f"(q = {q.tolist()}, v = {v.tolist()})")


def _state_error(t: float, last: float, q, v, tau, hold: float, step: float) -> SimulationError:
    return SimulationError(f"the state became non-finite at t = {t:.6g} s (last finite state at t = {last:.6g} s: "
                           f"q = {q.tolist()}, v = {v.tolist()}, tau = {tau.tolist()}); a run also diverges so when "
                           "a step is too long for its fastest motion (a light link, a high-gain law): if the "
                           f"controller is sound, try a shorter control period (the torque is held {hold:g} s) or "
                           f"RK4 step ({step:g} s)")


def _close(bar) -> None:
    if bar is not None:
        bar.close()


def _progress_bar(steps: int, enabled: bool):
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=steps, unit="step", desc=SIMULATING, leave=False)
