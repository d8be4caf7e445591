"""The built-in controllers as compiled programs, and the compiled closed loop.

A *program* is a controller's constants and state as a named tuple of
arrays (one type per kind of controller or reference, below); the readable
controller classes build theirs (``Controller.compiled``). :func:`control`
evaluates a program at one state: it is one overloaded function whose
implementation numba picks from the program's type at compile time, so a
Supervisor of a collocated law on an energy-shaping reference compiles into
one function with no dispatch at run time. The dynamics terms come from the
rigid-body kernels of the controller's own model.

:func:`run` integrates a whole closed loop (the controller at each control
step with a zero-order hold, RK4 with substeps, the recording) in one
compiled call; :func:`run_batch` runs many, in threads. A state
array of each program has one row per run: row ``i`` is run ``i``'s
saturation count and peak demand, a Supervisor's mode, switch times and
carried torque, and so on, so the Python objects can take them back after
a run.

Mode codes: 0 swing-up, 1 balance.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import NamedTuple

import numba
import numpy as np
from numba.extending import overload

from .collocated import collocated_law
from .dynamics import _OPTIONS, BODIES, mass_and_bias
from .energy import energy_torque
from .integrators import all_finite
from .lqr import lqr_cost, lqr_torque, tracking_torque
from .noncollocated import noncollocated_law
from .planar import PlanarBody
from .references import arctan_position, energy_shaping_position, interpolate
from .rigid_body import RigidBody, new_workspace
from .saturation import saturate, scale
from .stepping import accelerations_from_terms, rk4_steps
from .two_link import TwoLinkBody

__all__ = ["LQRProgram", "TVLQRProgram", "CollocatedProgram", "NonCollocatedProgram", "EnergyProgram",
           "SupervisorProgram", "ConstantRef", "ArctanRef", "EnergyShapingRef", "HomoclinicRef", "PlanRef",
           "SWITCH_TIMES", "control", "make_work", "loop_is_compiled", "plant_is_the_model", "run", "run_batch"]

#: The controller's model in a program: spatial, planar or two-link (see dynamics).
Body = RigidBody | PlanarBody | TwoLinkBody

#: Switch times a Supervisor keeps per run.
SWITCH_TIMES = 256
SWING_UP, BALANCE = 0, 1

# The loop runs with the dynamics' options, without numba's reference
# counting (``_nrt=False``): every field read of a program or work tuple
# would otherwise count up and down each of its arrays, which cost more than
# the dynamics. It also guarantees at compile time that nothing in the loop
# allocates; the buffers come from the allocating entries (make_work, _run
# and _run_rows).
_ALLOCATING = {**_OPTIONS, "_nrt": True}


# -- the programs -------------------------------------------------------------
# State rows: [saturation count, peak demand (m), ...kind-specific].


class LQRProgram(NamedTuple):
    """LQR: goal (n,), tau_eq (m,), K (m, 2n), S (2n, 2n), wrap (n,) bool,
    limit (m,) (inf: none), state (rows, 1 + m)."""

    goal: np.ndarray
    tau_eq: np.ndarray
    K: np.ndarray
    S: np.ndarray
    wrap: np.ndarray
    limit: np.ndarray
    state: np.ndarray


class TVLQRProgram(NamedTuple):
    """TVLQR: step (s), the plan's q_ref, v_ref (K, n) and tau_ref (K, m),
    gains (K - 1, m, 2n), wrap, limit, the balance LQR; state (rows, 2 + m):
    ..., balancing."""

    step: float
    q_ref: np.ndarray
    v_ref: np.ndarray
    tau_ref: np.ndarray
    gains: np.ndarray
    wrap: np.ndarray
    limit: np.ndarray
    state: np.ndarray
    balance: LQRProgram


class ConstantRef(NamedTuple):
    """A set point (k,)."""

    position: np.ndarray


class ArctanRef(NamedTuple):
    """The arctan law (53): passive indices, driver (m, l), gain, scaled alpha (m,)."""

    passive: np.ndarray
    driver: np.ndarray
    gain: float
    scaled_alpha: np.ndarray


class EnergyShapingRef(NamedTuple):
    """The energy-shaping reference: the constants of
    :func:`~underact._kernels.references.energy_shaping_position` and the
    configuration ``centred`` (n,) whose active entries are ``center``."""

    goal_energy: float
    energy_range: float
    rest: np.ndarray
    rest_norm: float
    undefined_below: float
    w0: float
    gain: float
    nudge: float
    center: np.ndarray
    scaled_alpha: np.ndarray
    centred: np.ndarray


class HomoclinicRef(NamedTuple):
    """The homoclinic set point of one passive and one active joint: the
    tables of a, mu, W over the grid of q2, the passive goal, w0, gain,
    nudge, depth, sign and scaled alpha."""

    grid: np.ndarray
    a: np.ndarray
    mu: np.ndarray
    W: np.ndarray
    passive_goal: float
    w0: float
    gain: float
    nudge: float
    depth: float
    sign: float
    scaled_alpha: float


class PlanRef(NamedTuple):
    """A plan's output joints: times (K,), positions, velocities and accelerations (K, k)."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


class CollocatedProgram(NamedTuple):
    """Collocated PFL (11): the controller's model, passive and active
    indices, outer-loop kp, kd (m,), wrap, tracking, limit, state
    (rows, 1 + m), reference."""

    body: Body
    passive: np.ndarray
    active: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    wrap: np.ndarray
    tracking: bool
    limit: np.ndarray
    state: np.ndarray
    reference: object


class NonCollocatedProgram(NamedTuple):
    """Non-collocated PFL (35): as :class:`CollocatedProgram` with the
    passive outer loop, the damping floor tol^2, the posture (3, m) with its
    wrap and use flag; state (rows, 3 + m): ..., near-singular calls, the
    time of the first."""

    body: Body
    passive: np.ndarray
    active: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    wrap: np.ndarray
    tracking: bool
    tol2: float
    posture: np.ndarray
    posture_wrap: np.ndarray
    use_posture: bool
    limit: np.ndarray
    state: np.ndarray
    reference: object


class EnergyProgram(NamedTuple):
    """EnergyPFL: the model, indices, the settings (8,) of
    :func:`~underact._kernels.energy.energy_torque`, kick direction, wrap,
    the goal's active joints, limit, state (rows, 2 + m): ..., last energy
    deficit; the stroke reference (a ConstantRef for none)."""

    body: Body
    passive: np.ndarray
    active: np.ndarray
    settings: np.ndarray
    kick_direction: np.ndarray
    wrap: np.ndarray
    goal_active: np.ndarray
    limit: np.ndarray
    state: np.ndarray
    stroke: object
    strokes: bool


class SupervisorProgram(NamedTuple):
    """The Supervisor: its swing-up and balance programs, thresholds,
    earliest switch, carry hand-over and its decay; state (rows, 3 + 2m +
    :data:`SWITCH_TIMES`): mode, time of the last switch, switches, carried
    offset (m), last torque (m), switch times."""

    swing: object
    balance: LQRProgram
    threshold: float
    exit_threshold: float
    earliest: float
    carry: bool
    decay: float
    state: np.ndarray


class Work(NamedTuple):
    """Buffers of one evaluation of a program of an n-joint model;
    ``has_terms`` (1,) becomes 1 when a law puts M and the bias at its
    (q, v) into ``M`` and ``bias`` (the closed loop clears it)."""

    ws: object
    M: np.ndarray
    bias: np.ndarray
    Mc: np.ndarray
    phic: np.ndarray
    qc: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    r: np.ndarray
    A: np.ndarray
    q1dd: np.ndarray
    v1: np.ndarray
    v2: np.ndarray
    y: np.ndarray
    w: np.ndarray
    X: np.ndarray
    M22bar: np.ndarray
    D: np.ndarray
    momentum: np.ndarray
    u: np.ndarray
    psi: np.ndarray
    ratio: np.ndarray
    dx: np.ndarray
    other: np.ndarray
    rest: np.ndarray
    has_terms: np.ndarray


@numba.njit(**_ALLOCATING)
def make_work(n):
    """The :class:`Work` of an n-joint model."""
    return Work(new_workspace(n), np.zeros((n, n)), np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n),
                np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n),
                np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n + 1, n)), np.zeros((n, n)), np.zeros((n, n)),
                np.zeros(n), np.zeros(n), np.zeros(n), np.zeros((n, n)), np.zeros(2 * n), np.zeros(n), np.zeros(n),
                np.zeros(1))


# -- shared pieces ------------------------------------------------------------


@numba.njit(inline="always", **_OPTIONS)
def _saturate(limit, state, row, tau, along_direction=False):
    """Clip each entry to the limit, or scale the whole torque along its own
    direction into it (see saturation.scale_into_box), keeping the peak
    demand and the count in the state row; whether it changed the torque."""
    peak = state[row, 1:1 + tau.size]
    changed = scale(tau, limit, peak) if along_direction else saturate(tau, limit, peak)
    if changed:
        state[row, 0] += 1.0
    return changed


@numba.njit(inline="always", **_OPTIONS)
def _terms(body, q, v, work):
    """M and the bias h + phi (damping included) of the controller's model at (q, v) into work;
    returns the potential energy at q."""
    potential = mass_and_bias(body, q, v, work.ws, work.M, work.bias)
    for i in range(v.size):
        work.bias[i] += body.damping[i] * v[i]
    work.has_terms[0] = 1.0
    return potential


@numba.njit(inline="always", **_OPTIONS)
def _centred_terms(body, q, ref, passive, work):
    """M and phi at q with the active joints at the reference's centre, into work.Mc, work.phic."""
    for i in range(q.size):
        work.qc[i] = ref.centred[i]
    for i in range(passive.size):
        work.qc[passive[i]] = q[passive[i]]
    mass_and_bias(body, work.qc, work.ws.zeros, work.ws, work.Mc, work.phic)


# -- references ---------------------------------------------------------------


def reference(ref, body, passive, active, t, q, v, potential, work, size):
    """Stub of the references' compiled evaluation: position, velocity and
    acceleration of the output into work.position/velocity/acceleration."""


# Inlined into each law: the call passed the reference, the model and the
# work buffers member by member, about 0.6 us a control step on the
# Acrobot, as long as the rest of the recipe's law; inlined, a 10 s recipe
# swing-up took 8.9 ms instead of 15.5 (two-link kernels, 2026-12-25), and
# its first compile a few seconds more.
@overload(reference, inline="always", jit_options=_OPTIONS)
def _reference(ref, body, passive, active, t, q, v, potential, work, size):
    kind = getattr(ref, "instance_class", None)
    if kind is ConstantRef:
        def constant(ref, body, passive, active, t, q, v, potential, work, size):
            for i in range(size):
                work.position[i] = ref.position[i]
                work.velocity[i] = 0.0
                work.acceleration[i] = 0.0
        return constant
    if kind is ArctanRef:
        def arctan(ref, body, passive, active, t, q, v, potential, work, size):
            arctan_position(v, ref.passive, ref.driver, ref.gain, ref.scaled_alpha, work.position[:size])
            for i in range(size):
                work.velocity[i] = 0.0
                work.acceleration[i] = 0.0
        return arctan
    if kind is EnergyShapingRef:
        def energy_shaping(ref, body, passive, active, t, q, v, potential, work, size):
            l, m = passive.size, active.size
            _centred_terms(body, q, ref, passive, work)
            energy_shaping_position(v, work.M, potential, work.Mc, work.phic, passive, active, ref.goal_energy,
                                    ref.energy_range, ref.rest, ref.rest_norm, ref.undefined_below, ref.w0, ref.gain,
                                    ref.nudge, ref.center, ref.scaled_alpha, work.A[:l, :l], work.momentum[:l],
                                    work.u[:l], work.psi[:l], work.ratio[:m, :l], work.position[:size])
            for i in range(size):
                work.velocity[i] = 0.0
                work.acceleration[i] = 0.0
        return energy_shaping
    if kind is HomoclinicRef:
        def homoclinic(ref, body, passive, active, t, q, v, potential, work, size):
            p, a = passive[0], active[0]
            momentum = work.M[p, p] * v[p] + work.M[p, a] * v[a]
            grid = ref.grid
            x = grid[0] + (q[a] - grid[0]) % (2.0 * np.pi)
            coupling = interpolate(x, grid, ref.a)
            energy = 0.5 * interpolate(x, grid, ref.mu) * (momentum / coupling) ** 2 + interpolate(x, grid, ref.W)
            drive = momentum / work.M[p, p] / ref.w0 + ref.nudge
            offset = ref.sign * ref.scaled_alpha * np.arctan(ref.gain * (-energy / ref.depth) * drive)
            work.position[0] = ref.passive_goal + offset
            work.velocity[0] = 0.0
            work.acceleration[0] = 0.0
        return homoclinic
    if kind is PlanRef:
        def plan(ref, body, passive, active, t, q, v, potential, work, size):
            for i in range(size):
                after = t > ref.t[-1]
                work.position[i] = interpolate(t, ref.t, ref.position[:, i])
                work.velocity[i] = 0.0 if after else interpolate(t, ref.t, ref.velocity[:, i])
                work.acceleration[i] = 0.0 if after else interpolate(t, ref.t, ref.acceleration[:, i])
        return plan
    return None


# -- the laws -----------------------------------------------------------------


def control(program, row, t, q, v, work, tau):
    """Stub of the compiled controllers: the saturated torque of ``program``
    at (t, q, v) into ``tau`` (m,), with run ``row``'s state updated;
    returns (mode code, whether the torque was clipped)."""


def inlined_control(program, row, t, q, v, work, tau):
    """Stub: :func:`control` inlined into its caller (the closed loop)."""


# A call between compiled functions passes each array of its tuples as its
# own ~9 scalars: the loop's call of a Supervisor's program with the work
# buffers (about 90 arrays) cost more than the law's arithmetic. So the loop
# inlines its program; the programs' own calls of each other stay calls,
# since inlining them too (all of a Supervisor's law in the loop) ran a 10 s
# swing-up about 15 % faster but doubled the first compile (36 to 70 s).
def _control(program, row, t, q, v, work, tau):
    kind = getattr(program, "instance_class", None)
    return {LQRProgram: _lqr, TVLQRProgram: _tvlqr, CollocatedProgram: _collocated,
            NonCollocatedProgram: _noncollocated, EnergyProgram: _energy, SupervisorProgram: _supervisor}.get(kind)


overload(control, jit_options=_OPTIONS)(_control)
overload(inlined_control, inline="always", jit_options=_OPTIONS)(_control)


def _lqr(program, row, t, q, v, work, tau):
    lqr_torque(q, v, program.goal, program.tau_eq, program.K, program.wrap, work.dx, tau)
    return BALANCE, _saturate(program.limit, program.state, row, tau)


def _tvlqr(program, row, t, q, v, work, tau):
    k = int(min(max(np.floor(t / program.step + 1e-9), 0.0), program.q_ref.shape[0] - 1.0))
    if k >= program.gains.shape[0]:
        program.state[row, 1 + tau.size] = 1.0
        lqr_torque(q, v, program.balance.goal, program.balance.tau_eq, program.balance.K, program.wrap, work.dx, tau)
        mode = BALANCE
    else:
        program.state[row, 1 + tau.size] = 0.0
        tracking_torque(q, v, program.q_ref[k], program.v_ref[k], program.tau_ref[k], program.gains[k],
                        program.wrap, work.dx, tau)
        mode = SWING_UP
    return mode, _saturate(program.limit, program.state, row, tau)


def _collocated(program, row, t, q, v, work, tau):
    body, passive, active = program.body, program.passive, program.active
    l, m = passive.size, active.size
    potential = _terms(body, q, v, work)
    reference(program.reference, body, passive, active, t, q, v, potential, work, m)
    collocated_law(q, v, work.M, work.bias, work.position, work.velocity, work.acceleration, program.kp,
                   program.kd, program.wrap, program.tracking, passive, active, work.r, work.A[:l, :l],
                   work.q1dd[:l], work.v2[:m], tau)
    return SWING_UP, _saturate(program.limit, program.state, row, tau)


def _noncollocated(program, row, t, q, v, work, tau):
    body, passive, active = program.body, program.passive, program.active
    l, m = passive.size, active.size
    _terms(body, q, v, work)
    reference(program.reference, body, passive, active, t, q, v, 0.0, work, l)
    posture = program.posture
    smallest = noncollocated_law(q, v, work.M, work.bias, work.position, work.velocity, work.acceleration,
                                 program.kp, program.kd, program.wrap, program.tracking, passive, active,
                                 program.tol2, posture[0], posture[1], posture[2], program.posture_wrap,
                                 program.use_posture, work.A[:l, :l], work.y[:l], work.w[:m], work.v1[:l],
                                 work.v2[:m], tau)
    if smallest < program.tol2:
        if program.state[row, 1 + m] == 0.0:
            program.state[row, 2 + m] = t
        program.state[row, 1 + m] += 1.0
    return SWING_UP, _saturate(program.limit, program.state, row, tau)


def _energy(program, row, t, q, v, work, tau):
    body, passive, active = program.body, program.passive, program.active
    l, m = passive.size, active.size
    potential = _terms(body, q, v, work)
    deficit = program.state[row, 1 + m]
    onset = (1.0 - deficit) ** 2
    for i in range(m):
        work.rest[i] = program.goal_active[i]
    if program.strokes and onset > 0.0:
        reference(program.stroke, body, passive, active, t, q, v, potential, work, m)
        for i in range(m):
            work.rest[i] = program.goal_active[i] + onset * (work.position[i] - program.goal_active[i])
    program.state[row, 1 + m] = energy_torque(q, v, work.M, work.bias, potential, program.settings, work.rest[:m],
                                              program.kick_direction, program.wrap, passive, active,
                                              work.A[:l, :l], work.X[:m + 1, :l], work.M22bar[:m, :m], work.w[:m],
                                              work.D[:m, :m], work.v2[:m], tau)
    return SWING_UP, _saturate(program.limit, program.state, row, tau, True)


def _supervisor(program, row, t, q, v, work, tau):
    state, m = program.state, tau.size
    balancing = state[row, 0] == 1.0
    switched = False
    if t >= program.earliest:
        cost = lqr_cost(q, v, program.balance.goal, program.balance.S, program.balance.wrap, work.dx)
        following = cost <= program.exit_threshold if balancing else cost < program.threshold
        if following != balancing:
            balancing = following
            switched = True
            state[row, 0] = 1.0 if balancing else 0.0
            count = int(state[row, 2])
            if count < SWITCH_TIMES:
                state[row, 3 + 2 * m + count] = t
            state[row, 2] = count + 1.0
    if balancing:
        mode, clipped = control(program.balance, row, t, q, v, work, tau)
    else:
        mode, clipped = control(program.swing, row, t, q, v, work, tau)
    limit = program.balance.limit if balancing else program.swing.limit
    if program.carry:
        offset, last = state[row, 3:3 + m], state[row, 3 + m:3 + 2 * m]
        if switched and t > 0:
            for i in range(m):
                offset[i] = last[i] - tau[i]
            state[row, 1] = t
        decay = np.exp(-(t - state[row, 1]) / program.decay)
        for i in range(m):
            if offset[i] != 0.0:
                value = tau[i] + offset[i] * decay
                tau[i] = min(max(value, -limit[i]), limit[i])
            last[i] = tau[i]
    return BALANCE if balancing else SWING_UP, clipped


# -- the closed loop ----------------------------------------------------------


@numba.njit(**_ALLOCATING)
def _run(plant, plant_active, program, own_terms, row, q, v, tau, dt, first, steps, last, control_every, substeps,
         record_every, out_q, out_v, out_tau, out_mode, out_saturated):
    """:func:`_loop` with its buffers."""
    n = q.size
    stages = np.zeros((5, n))  # the generalized force, then a1..a4
    return _loop(plant, plant_active, program, own_terms, row, q, v, tau, dt, first, steps, last, control_every,
                 substeps, record_every, out_q, out_v, out_tau, out_mode, out_saturated, make_work(n),
                 new_workspace(n), stages, np.zeros((6, n)), np.zeros((n, n)))


@numba.njit(**_OPTIONS)
def _loop(plant, plant_active, program, own_terms, row, q, v, tau, dt, first, steps, last, control_every, substeps,
          record_every, out_q, out_v, out_tau, out_mode, out_saturated, work, ws, stages, states, factor):
    """Steps ``first`` to ``first + steps`` of one closed loop, from (q, v)
    (updated in place); the end step's control and sample only when ``last``.
    With ``own_terms`` (the program's models are the plant's), a step that
    starts where the law has just computed M and the bias takes its first
    RK4 stage from them instead of ABA. Returns (-1, False), or the step at
    which the torque (True) or the state (False) stopped being finite."""
    h = dt / substeps
    mode, clipped = SWING_UP, False
    for k in range(first, first + steps + 1):
        end = k == first + steps
        if end and not last:
            break
        first_known = False
        if k % control_every == 0:
            work.has_terms[0] = 0.0
            mode, clipped = inlined_control(program, row, k * dt, q, v, work, tau)
            if not all_finite(tau):
                return k, True
            first_known = own_terms and work.has_terms[0] == 1.0
        if k % record_every == 0 or end:
            j = out_q.shape[0] - 1 if end else k // record_every
            for i in range(q.size):
                out_q[j, i] = q[i]
                out_v[j, i] = v[i]
            for i in range(tau.size):
                out_tau[j, i] = tau[i]
            out_mode[j] = mode
            out_saturated[j] = clipped
        if end:
            break
        if first_known:
            accelerations_from_terms(work.M, work.bias, plant_active, tau, factor, stages[1])
        if not rk4_steps(plant, plant_active, q, v, tau, h, substeps, stages, states, ws, first_known):
            return k + 1, False
    return -1, False


def _models(program):
    """The models (a body of dynamics.BODIES) in a program, its nested programs' included."""
    for value in program:
        if isinstance(value, tuple(BODIES)):
            yield value
        elif isinstance(value, tuple):
            yield from _models(value)


def plant_is_the_model(plant, program) -> bool:
    """Whether every model the program computes dynamics terms on is the
    plant itself (the same kind, equal arrays), so that the M and bias a
    law computes at a control step are the plant's own, and the loop can
    take that step's first RK4 stage from them.

    Parameters
    ----------
    plant, program
        As :func:`run` takes them.

    Returns
    -------
    bool
        True also for a program with no model (LQR, TVLQR), whose laws
        compute no terms.
    """
    return all(type(model) is type(plant) and all(np.array_equal(a, b) for a, b in zip(model, plant))
               for model in _models(program))


def loop_is_compiled(plant, plant_active, program, batch: bool = False) -> bool:
    """Whether this process has :func:`run` (or, for ``batch``, the loop of
    :func:`run_batch`) compiled for the types of this plant and program; if
    not, the next run compiles it (about a minute) or loads it from numba's
    cache on disk.

    Parameters
    ----------
    plant, plant_active, program
        As :func:`run` takes them.
    batch
        Ask about :func:`run_batch`'s loop, a compiled function of its own.

    Returns
    -------
    bool
    """
    kinds = tuple(numba.typeof(value) for value in (plant, plant_active, program))
    return any(signature[:3] == kinds for signature in (_run_rows if batch else _run).overloads)


def run(plant, plant_active, program, own_terms, q, v, tau, dt, first, steps, last, control_every, substeps, out_q,
        out_v, out_tau, out_mode, out_saturated) -> tuple[int, bool]:
    """Steps ``first`` to ``first + steps`` of one closed loop in one
    compiled call (run row 0 of the program's state); a long run is several
    calls, each starting at a control step.

    Parameters
    ----------
    plant
        The simulated model (a plant of :mod:`~underact._kernels.stepping`).
    plant_active
        Its active joints (m,) int.
    program
        The controller's program.
    own_terms
        :func:`plant_is_the_model` of the plant and program, found once
        for all the calls of a run.
    q, v
        The state (n,) at step ``first``, updated in place.
    tau
        The torque buffer (m,): the last torque afterwards.
    dt
        The step (s).
    first, steps
        The first step and how many to take.
    last
        Whether ``first + steps`` is the run's end: only then is the
        controller called and the state recorded there (it is the next
        call's first step otherwise).
    control_every, substeps
        Steps per control update, RK4 substeps per step.
    out_q, out_v, out_tau, out_mode, out_saturated
        The recording of the whole run, one row per step.

    Returns
    -------
    step : int
        -1, or the step at which the torque or the state stopped being finite.
    torque : bool
        Whether it was the torque (computed at that step; q, v are the state
        there), rather than the state reached at that step.
    """
    return _run(plant, plant_active, program, own_terms, 0, q, v, tau, dt, first, steps, last, control_every,
                substeps, 1, out_q, out_v, out_tau, out_mode, out_saturated)


@numba.njit(nogil=True, **_ALLOCATING)
def _run_rows(plant, plant_active, program, own_terms, start, stop, Q, V, dt, steps, record_every, out_q, out_v,
              out_tau, out_mode, out_saturated, failures):
    """Runs ``start`` to ``stop`` of a batch, one after the other (one thread's share)."""
    tau = np.zeros(plant_active.size)
    for i in range(start, stop):
        failures[i] = _run(plant, plant_active, program, own_terms, i, Q[i], V[i], tau, dt, 0, steps, True, 1, 1,
                           record_every, out_q[:, i], out_v[:, i], out_tau[:, i], out_mode[:, i],
                           out_saturated[:, i])[0]


def run_batch(plant, plant_active, program, Q, V, dt, steps, record_every, out_q, out_v, out_tau, out_mode,
              out_saturated, failures, threads: int, steps_per_call: int, done) -> None:
    """N whole closed loops, the arguments of :func:`run` stacked: ``Q``,
    ``V`` (N, n), updated in place; outputs (T, N, ...) with a sample every
    ``record_every`` steps and at the end; control at every step, no
    substeps. Run ``i`` uses row ``i`` of the program's state; ``failures``
    (N,) receives each run's failing step (-1: none).

    The runs go to ``threads`` threads in blocks of whole runs, each block
    one compiled call that releases the GIL (numba's parallel loops cannot
    take a program, a tuple of arrays): at most ``steps_per_call`` steps a
    block (at least one run), and a block for each thread at least. Between
    blocks Python hears Ctrl-C: the blocks under way finish, the rest are
    dropped, and KeyboardInterrupt goes on. ``done(runs)`` is called after
    each block (a progress bar's ``update``). No runs: nothing to do."""
    if len(Q) == 0:
        return
    runs_per_call = max(1, min(steps_per_call // steps, -(-len(Q) // threads)))
    starts = range(0, len(Q), runs_per_call)
    blocks = [(start, min(start + runs_per_call, len(Q))) for start in starts]
    own_terms = plant_is_the_model(plant, program)

    def block(start: int, stop: int) -> int:
        _run_rows(plant, plant_active, program, own_terms, start, stop, Q, V, dt, steps, record_every, out_q, out_v,
                  out_tau, out_mode, out_saturated, failures)
        return stop - start

    if threads == 1 or len(blocks) == 1:
        for start, stop in blocks:
            done(block(start, stop))
        return
    pool = ThreadPoolExecutor(min(threads, len(blocks)))
    try:
        for future in as_completed([pool.submit(block, start, stop) for start, stop in blocks]):
            done(future.result())
    finally:  # on Ctrl-C (or a block's error), drop the blocks not yet started
        pool.shutdown(wait=True, cancel_futures=True)
