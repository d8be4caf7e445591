"""The swing-up recipe: ready swing-up and balance controllers with
scale-aware defaults."""

from __future__ import annotations

import warnings

import numpy as np

from .._checks import finite_number, positive_number
from ..exceptions import InputError, TorqueLimitError, UnderactWarning
from ..model.scales import natural_frequency, torque_scale
from ..model.system import System, check_system
from ..planning import SwingUpPlan, plan_swing_up
from .base import Controller, as_gain, as_torque_limit
from .collocated import CollocatedPFL
from .energy_pfl import EnergyPFL, coast_dissipation, coast_torque
from .lqr import LQR
from .noncollocated import NonCollocatedPFL
from .recovery import Recovery
from .references import EnergyShapingReference, HomoclinicReference, PlanReference
from .supervisor import Supervisor
from .tvlqr import TVLQR

__all__ = ["swing_up", "METHODS"]

METHODS = ("collocated", "noncollocated", "energy", "optimized")
#: How the optimized method follows its plan: time-varying LQR on the full
#: state, collocated PFL (11) with the tracking outer loop (15) on the plan's
#: active joints, or non-collocated PFL (35) with the tracking outer loop
#: (38) on its passive joints (where the coupling (30) holds).
TRACKERS = ("tvlqr", "pfl", "noncollocated")
#: The swing-ups a lost plan can be given up for (``recovery=``): those that need no plan.
FALLBACKS = ("collocated", "noncollocated", "energy")

# Default gains, in the system's own scales (w0 = sqrt(g / L), M g L), so one
# set serves the paper's 1 m Acrobot and Pendubot and a 20 cm, 0.5 kg one.
# Chosen from sweeps of all three from hanging rest (exact, and 0.05-0.1 rad
# off): each default sits inside a region that swings up and balances in
# 6-13 s (collocated) or 1-7 s (non-collocated); see tests/test_swingup.py.

#: Collocated stroke amplitude (rad): each stroke at the end of a swing
#: gains energy in proportion to it. Below ~1.1 the paper's Acrobot needs
#: more than 13 s; at 1.5 the Pendubot's link 1 tips so far off the vertical
#: that its last strokes overshoot the goal energy.
COLLOCATED_ALPHA = 1.25
#: Gain on the energy deficit: large enough that the strokes are full
#: (bang-bang) until the last ~10 % of the energy, small enough that near the
#: goal one stroke does not add more than what is missing (at 30 the
#: Pendubot overshoots and spins over the top).
COLLOCATED_ENERGY_GAIN = 12.0
#: Outer loop (55) as a damped oscillator at 2.5 w0 (zeta 0.8): fast beside
#: the swing (about w0), so a stroke is over before the swing turns back,
#: and slow enough not to ring.
COLLOCATED_BANDWIDTH, COLLOCATED_DAMPING = 2.5, 0.8
#: The constants above are the passive-base (Acrobot-like) set. With the
#: passive joint above an actuated base (Pendubot-like), another set in the
#: same units (alpha rad, energy_gain, bandwidth w0, damping ratio, reach
#: rad): smaller strokes, half the energy gain, a stiffer loop (3.5 w0).
#: Chosen from a grid of 144 sets run on the paper's Pendubot under 20 to
#: 60 N m and no limit (20 s, dt 1 and 2 ms): it balances from hanging rest
#: in 13-16 s under every limit from 20 N m (about the 19.6 N m that holds
#: link 1 level; 15 N m fails) to none, and 9 of 10 one-gain +-10 % changes
#: still do at 20 N m. The passive-base set balanced it only at 30 and
#: 52-60 N m and without a limit; it stays for the Acrobots and the gymnast,
#: which the active-base set does not swing up.
COLLOCATED_GAINS = {
    "passive-base": dict(alpha=COLLOCATED_ALPHA, energy_gain=COLLOCATED_ENERGY_GAIN,
                         bandwidth=COLLOCATED_BANDWIDTH, damping=COLLOCATED_DAMPING, reach=1.5),
    "active-base": dict(alpha=1.0, energy_gain=6.0, bandwidth=3.5, damping=0.8, reach=1.0),
}
#: Non-collocated: largest move of the passive set point (rad) and gain on
#: the zero-dynamics energy deficit (HomoclinicReference).
NONCOLLOCATED_ALPHA, NONCOLLOCATED_ENERGY_GAIN = 0.6, 1.0
#: Outer loop (56) at 1.8 w0 (zeta 0.7): link 1 rises in about half a
#: natural period and lands the zero dynamics (57) on their homoclinic orbit
#: in one shot. That matters under a torque limit: riding the orbit with
#: link 1 held up takes up to 21.5 N m on the RealAIGym Acrobot (15.4 N m on
#: the paper's), so under 6 N m the steering saturates and cannot correct a
#: miss. At 1.0 w0 (energy gain 3) the rise missed and the elbow kept
#: turning over under 6 N m; at 1.8 w0 it swings up in 0.93-0.99 s from rest
#: and from five starts 0.01-0.05 rad off, and +-10 % on alpha, energy gain
#: or bandwidth keep it. The damping ratio is a narrow ridge under 6 N m:
#: 0.68-0.72 swings up, 0.63 and 0.77 do not.
NONCOLLOCATED_BANDWIDTH, NONCOLLOCATED_DAMPING = 1.8, 0.7

#: PFL tracking of a plan: the outer loop (15) at 6 w0, well above the
#: plan's own motion (about w0), damping as the collocated swing-up's.
TRACKING_BANDWIDTH = 6.0

#: Energy method (EnergyPFL: collocated PFL (11) with the passivity outer loop of
#: Xin & Kaneda / Fantoni, Lozano & Spong), in w0 units: rho (margin of the
#: energy gain, kmax = rho / max M22bar), spring (w0^2), damping, pump (w0),
#: kick (w0^2), band (fraction of E_goal - E_rest), alpha (rad) and
#: energy_gain of the stroke reference (53), reach (rad) of the LQR entry.
#: Two sets, by where the passive joint sits: at the base (Acrobot-like: the
#: elbow must swing the whole chain; it pumps with a negative damping early
#: on, and strokes near the goal energy) or above it (Pendubot-like: the
#: actuated base lifts the chain; near-linear feedback, no pump, no stroke).
#: Tuned by Nelder-Mead on the mean RealAIGym v2 score (design C.1, 6 N m)
#: over exact rest and five starts 0.01-0.05 rad off, the first set also
#: required to balance the paper's Acrobot (20 N m), the small Acrobot
#: (6 N m) and the gymnast (300 N m).
ENERGY_GAINS = {
    "passive-base": dict(rho=0.396, spring=1.404, damping=0.622, pump=1.913, kick=1.432, band=0.873,
                         alpha=0.388, energy_gain=36.5, margin=0.0, reach=1.296),
    "active-base": dict(rho=0.831, spring=0.196, damping=0.554, pump=0.0, kick=0.209, band=12.9,
                        alpha=0.0, energy_gain=13.8, margin=0.0, reach=1.474),
}
#: The energy method ends coasting up the goal's homoclinic orbit; it refuses a
#: system whose passive joints' damping would take more than this fraction of
#: the rise's energy on that coast (the actuator cannot put it back there: the
#: active joints are held). A heuristic bound: above it the coast falls back.
MAX_COAST_DISSIPATION = 0.5

#: Torque weight of the balance LQR, in units of 1 / (M g L)^2 (LQR's own
#: default is 1): ten times dearer torque cuts the gains 2.6x (K = -319 for
#: -827 N m/rad on the paper's Acrobot), and the states LQR recovers from
#: when it takes over a fast swing reach further.
BALANCE_R = 10.0

#: Balance takes over on the largest LQR level set within this many radians
#: of the goal in every joint (see _default_threshold). LQR run from the
#: states of the default swing-ups recovers from all of them inside this
#: set, for the three robots above.
REACH = 1.5

#: Balance gives up, and swing-up resumes, when x^T S x exceeds this many
#: times the entry threshold: LQR's own recoveries from the edge of the set
#: transiently climb well past 4x (the Supervisor's default).
EXIT_RATIO = 25.0

#: A Recovery gives a plan up when the tracker's cost-to-go about it exceeds
#: this many times the entry threshold: along a plan the cost-to-go of a
#: state the tracker still brings back is larger than in balance. On the
#: RealAIGym pendubot's model category (torque weight 60), 10x, 25x and 60x
#: kept 75.2, 77.1 and 78.1 % of the runs (docs/robustness.md).
RECOVERY_RATIO = 60.0

#: A given plan whose :meth:`~underact.planning.SwingUpPlan.mismatch` with the
#: system exceeds this (about a 1 % error in its dynamics) is warned about:
#: it was made for another model. A gravity of 9.81 against 9.8 gives 6e-4.
PLAN_MISMATCH = 0.01


def swing_up(
    system: System,
    method: str = "collocated",
    torque_limit=None,
    goal=None,
    plan=None,
    tracking: str = "tvlqr",
    handover: str = "carry",
    recovery: str | None = None,
    **gains,
) -> Controller:
    """A swing-up controller that hands over to LQR balance at ``goal``.

    ``collocated``: :class:`CollocatedPFL` (11) with the realizable outer
    loop (55) on an :class:`EnergyShapingReference` (the arctan law (53),
    gated by the missing energy). ``noncollocated``:
    :class:`NonCollocatedPFL` (35) with the realizable outer loop (56) on a
    :class:`HomoclinicReference` (the goal, moved to put the zero dynamics
    (57) on the homoclinic orbit of their saddle). Either runs inside a
    :class:`Supervisor` that switches to :class:`LQR` when ``x^T S x`` falls
    below its threshold. ``optimized``: a swing-up planned by trajectory
    optimization (:func:`underact.planning.plan_swing_up`) and tracked by
    :class:`TVLQR` (``tracking="tvlqr"``, the default: its feedback acts on
    every joint, the passive ones included) or by collocated PFL (11) with
    the tracking outer loop (15) on the plan's active joints
    (``tracking="pfl"``) or by non-collocated PFL (35) with the tracking
    outer loop (38) on its passive joints (``tracking="noncollocated"``,
    where the coupling (30) holds), handing over to a discrete LQR at the
    plan's end. With ``recovery`` (TVLQR tracking only) a :class:`Recovery`
    gives the plan up when the tracker's cost-to-go about it exceeds
    ``exit_threshold`` (default :data:`RECOVERY_RATIO` times the entry
    threshold; along the plan or in the balance after it) and
    runs the swing-up of that method, with its defaults, from wherever the
    robot is.
    ``energy``: :class:`EnergyPFL`, collocated PFL (11) whose outer loop
    makes ``Phi(E - E_goal) + 1/2 |q2dot|^2 + kp sum(1 - cos(q2 - q2*))``
    decay (Xin & Kaneda 2007; Fantoni, Lozano & Spong 2000): the passive
    joints coast up the goal's homoclinic orbit with the active ones at the
    goal (docs/swing_up.md).

    Gains are expressed in the system's natural frequency ``w0 = sqrt(g/L)``
    and torque scale ``M g L``, so the defaults fit a 20 cm robot and a 1 m
    one alike (the module constants say why each value). Override any of
    ``alpha``, ``kp``, ``kd``, ``energy_gain``, ``nudge``, ``threshold``,
    ``exit_threshold``, ``Q``, ``R``, or ``torque_weight`` (R in units of
    1 / (M g L)^2, default :data:`BALANCE_R`).

    Parameters
    ----------
    system
        The system (starting from hanging rest is the intended use).
    method
        ``"collocated"``, ``"noncollocated"``, ``"energy"`` or
        ``"optimized"`` (above).
    torque_limit
        Saturation per active joint (N m), respected by both phases (a limit
        slows the pumping and shrinks the region LQR recovers from: if the
        hand-over fails, balance gives up past ``exit_threshold`` and the
        swing-up tries again). Default: the URDF's effort limits
        (:meth:`~underact.System.effort_limit`) when the file gives one for
        every active joint, else none.
    goal
        Balance configuration (default: ``system.upright_configuration()``).
    plan
        For ``optimized``: a :class:`~underact.planning.SwingUpPlan`, or the
        ``.npz`` file of one saved by :meth:`~underact.planning.SwingUpPlan.save`
        (default: plan now, from hanging rest). A given plan made for other
        dynamics (its :meth:`~underact.planning.SwingUpPlan.mismatch` with
        ``system`` above :data:`PLAN_MISMATCH`) is warned about.
    tracking
        For ``optimized``: ``"tvlqr"``, ``"pfl"`` or ``"noncollocated"``.
    handover
        How balance takes over from a Supervisor's swing-up: ``"carry"``
        (default: the last swing-up torque decays into the balance law, so
        the torque is continuous) or ``"switch"`` (a hard switch).
    recovery
        For ``optimized`` with ``"tvlqr"``: the method (``"collocated"``,
        ``"noncollocated"`` or ``"energy"``) of the swing-up that takes
        over once the plan is lost (default None: the plan is never given
        up).
    **gains
        Overrides of the defaults (see above).

    Returns
    -------
    Controller
        A :class:`Supervisor`, or for ``optimized`` with ``"tvlqr"`` a
        :class:`TVLQR` (which hands over to its LQR itself), or with
        ``recovery`` a :class:`Recovery`.

    Raises
    ------
    TorqueLimitError
        When the limit is below the torque needed to hold the goal, or no
        swing-up within it was found (``optimized``).
    CouplingError
        ``tracking="noncollocated"`` on a system without strong inertial
        coupling (30).

    Examples
    --------
    >>> import underact as ua
    >>> acrobot = ua.load(ua.models.path("acrobot"), gravity=9.8)
    >>> ctrl = ua.swing_up(acrobot)
    >>> traj = ua.simulate(acrobot, ctrl, acrobot.hanging_configuration(), [0.0, 0.0], duration=20.0)
    """
    check_system(system)
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    if tracking not in TRACKERS:
        raise InputError(f"tracking must be one of {TRACKERS}, got {tracking!r}")
    limit = as_torque_limit(system.effort_limit() if torque_limit is None else torque_limit, system)
    if recovery is not None and (method != "optimized" or tracking != "tvlqr"):
        raise InputError(f"recovery= is for method='optimized' with tracking='tvlqr', not method={method!r}"
                         + (f" with tracking={tracking!r}" if method == "optimized" else ""))
    if recovery is not None and recovery not in FALLBACKS:
        raise InputError(f"recovery must be one of {FALLBACKS}, got {recovery!r}")
    if method == "optimized":
        # the fallback first: a robot it refuses is refused before the seconds of planning
        fallback = None if recovery is None else swing_up(system, recovery, torque_limit=limit, goal=goal)
        controller = _optimized(system, goal, limit, plan, tracking, gains)
        return controller if fallback is None else _recovering(controller, fallback, gains)
    if method == "energy":
        known = {*ENERGY_GAINS["passive-base"], "kick_direction", "threshold", "exit_threshold", "Q", "R",
                 "torque_weight", "decay"}
    else:
        known = {"alpha", "kp", "kd", "energy_gain", "nudge", "threshold", "exit_threshold", "Q", "R",
                 "torque_weight", "decay"}
    unknown = set(gains) - known
    if unknown:
        raise InputError(f"unknown swing-up gains {sorted(unknown)}; known: {sorted(known)}")
    for name in ("energy_gain", "nudge"):  # named here: the references call them gain and nudge
        if name in gains:
            finite_number(gains[name], name)
    balance = LQR(system, goal=goal, Q=gains.get("Q"), R=_balance_R(system, gains), torque_limit=limit)
    if limit is not None and np.any(np.abs(balance.tau_eq) > limit):
        raise TorqueLimitError(
            f"{system.source}: holding the goal needs |tau| = {np.abs(balance.tau_eq).tolist()} "
            f"{system.effort_unit()}, above the limit {limit.tolist()}; no swing-up can balance there"
        )
    w0 = natural_frequency(system)
    if method == "collocated":
        _check_coast_damping(system, balance.goal, method)
        swing = _collocated(system, balance.goal, w0, limit, gains)
    elif method == "noncollocated":
        swing = _noncollocated(system, balance.goal, w0, limit, gains)
    else:
        swing = _energy(system, balance.goal, limit, gains)
    reach = {"energy": _energy_defaults(system)["reach"],
             "collocated": _collocated_defaults(system)["reach"]}.get(method, REACH)
    if "reach" in gains:  # a gain of the energy method only (the others refuse it above)
        reach = positive_number(gains["reach"], "reach")
    threshold = _threshold(gains, balance, reach)
    exit_threshold = gains.get("exit_threshold", EXIT_RATIO * threshold)
    return Supervisor(swing, balance, threshold=threshold, exit_threshold=exit_threshold, handover=handover,
                      decay=gains.get("decay"))  # None: the Supervisor's HANDOVER_DECAY / w0


def _optimized(system: System, goal, limit, plan, tracking: str, gains: dict) -> Controller:
    """Plan (or load) a swing-up, track it, balance at its end."""
    unknown = set(gains) - {"kp", "kd", "threshold", "exit_threshold", "Q", "R", "torque_weight"}
    if unknown:
        raise InputError(f"unknown gains {sorted(unknown)} for the optimized swing-up")
    given = plan is not None
    if not given:
        plan = plan_swing_up(system, torque_limit=limit, goal=goal)
    elif not isinstance(plan, SwingUpPlan):
        plan = SwingUpPlan.load(plan)
    tracker = TVLQR(system, plan, Q=gains.get("Q"), R=_balance_R(system, gains), torque_limit=limit)
    if given:  # (after the tracker has checked the plan's joints)
        _check_given_plan(system, plan, limit)
    if tracking == "tvlqr":
        return tracker
    bandwidth = TRACKING_BANDWIDTH * natural_frequency(system)
    law, output = (CollocatedPFL, "active") if tracking == "pfl" else (NonCollocatedPFL, "passive")
    follower = law(system, PlanReference(system, plan, output), kp=gains.get("kp", bandwidth**2),
                   kd=gains.get("kd", 2 * COLLOCATED_DAMPING * bandwidth), outer_loop="tracking",
                   torque_limit=limit)
    threshold = _threshold(gains, tracker.balance, REACH)
    return Supervisor(follower, tracker.balance, threshold=threshold,
                      exit_threshold=gains.get("exit_threshold", EXIT_RATIO * threshold), earliest=plan.duration)


def _check_given_plan(system: System, plan: SwingUpPlan, limit) -> None:
    """Refuse a given plan whose torques exceed the limit; warn when its
    solve failed or it was made for other dynamics than the system's (its
    tracker then fights the plan's own torques)."""
    if limit is not None and np.any(plan.peak_torque > limit * (1 + 1e-6)):  # IPOPT relaxes bounds by 1e-8
        raise TorqueLimitError(f"the plan needs |tau| up to {np.round(plan.peak_torque, 3).tolist()} "
                               f"{system.effort_unit()}, above the limit {limit.tolist()}: plan again under it")
    if not plan.success:
        warnings.warn(f"the plan's solve did not succeed ({plan.status}): it may not reach the goal, or "
                      "not within the limit", UnderactWarning, stacklevel=4)
    mismatch = plan.mismatch(system)
    if mismatch > PLAN_MISMATCH:
        warnings.warn(f"the plan does not fit {system.source}: its torques move this robot off the plan by "
                      f"{100 * mismatch:.3g} % of the plan's own velocity change per step (it was made for other "
                      "masses, lengths or gravity?); plan again with plan_swing_up(system)", UnderactWarning,
                      stacklevel=4)


def _balance_R(system: System, gains: dict) -> np.ndarray:
    """The balance LQR's torque weight: ``R``, or ``torque_weight`` / (M g L)^2."""
    if "R" in gains and "torque_weight" in gains:
        raise InputError("give R or torque_weight, not both")
    if "R" in gains:
        return gains["R"]
    weight = positive_number(gains.get("torque_weight", BALANCE_R), "torque_weight")
    return weight * np.eye(system.n_active) / torque_scale(system) ** 2


def _recovering(tracker: TVLQR, fallback: Controller, gains: dict) -> Recovery:
    """The tracker, given up for ``fallback`` once its plan is lost."""
    threshold = _threshold(gains, tracker.balance, REACH)
    return Recovery(tracker, fallback, gains.get("exit_threshold", RECOVERY_RATIO * threshold))


def _collocated_defaults(system: System) -> dict:
    return COLLOCATED_GAINS["passive-base" if passive_at_base(system) else "active-base"]


def _collocated(system, goal, w0, limit, gains) -> CollocatedPFL:
    defaults = _collocated_defaults(system)
    reference = EnergyShapingReference(
        system, alpha=gains.get("alpha", defaults["alpha"]), goal=goal,
        gain=gains.get("energy_gain", defaults["energy_gain"]), nudge=gains.get("nudge", 0.05))
    bandwidth = defaults["bandwidth"] * w0
    kp = gains.get("kp", bandwidth**2)
    kd = gains.get("kd", 2 * defaults["damping"] * bandwidth)
    return CollocatedPFL(system, reference, kp=kp, kd=kd, outer_loop="realizable", torque_limit=limit)


def _noncollocated(system, goal, w0, limit, gains) -> NonCollocatedPFL:
    _require_passive_base(system)
    reference = HomoclinicReference(system, alpha=gains.get("alpha", NONCOLLOCATED_ALPHA), goal=goal,
                                    gain=gains.get("energy_gain", NONCOLLOCATED_ENERGY_GAIN),
                                    nudge=gains.get("nudge", 0.05))
    bandwidth = NONCOLLOCATED_BANDWIDTH * w0
    kp = gains.get("kp", bandwidth**2)
    kd = gains.get("kd", 2 * NONCOLLOCATED_DAMPING * bandwidth)
    return NonCollocatedPFL(system, reference, kp=kp, kd=kd, outer_loop="realizable",
                            torque_limit=limit)


def passive_at_base(system: System) -> bool:
    """Whether every passive joint hangs from the world (Acrobot-like).

    Parameters
    ----------
    system
        The system.

    Returns
    -------
    bool
    """
    model = system.model
    return all(model.parents[model.getJointId(name)] == 0 for name in system.passive_joints)


def _energy_defaults(system: System) -> dict:
    return ENERGY_GAINS["passive-base" if passive_at_base(system) else "active-base"]


def _energy(system: System, goal, limit, gains) -> EnergyPFL:
    """The energy method's swing-up, refused when its end state is out of reach."""
    settings = {key: gains.get(key, value) for key, value in _energy_defaults(system).items()}
    if system.n_passive == 1:
        _check_coast(system, goal, limit)
    reference = None
    alpha = as_gain(settings["alpha"], system.n_active, "alpha")  # a scalar, or one per active joint as tune saves it
    if np.any(alpha > 0):
        reference = EnergyShapingReference(system, alpha=alpha, goal=goal,
                                           gain=settings["energy_gain"], nudge=0.0)
    return EnergyPFL(system, goal=goal, reference=reference, rho=settings["rho"], kp=settings["spring"],
                     kv=settings["damping"], pump=settings["pump"], kick=settings["kick"], margin=settings["margin"],
                     band=settings["band"], kick_direction=gains.get("kick_direction", 1.0), torque_limit=limit)


def _check_coast(system: System, goal: np.ndarray, limit) -> None:
    """Refuse, before any simulation, a limit that cannot hold the final
    coast, and passive damping that eats the coast's rise."""
    if limit is not None:
        needed = coast_torque(system, goal)
        if np.any(needed > limit):
            raise TorqueLimitError(
                f"{system.source}: the energy method ends on the goal's homoclinic orbit with the active joints "
                f"held at the goal, which takes |tau| up to {np.round(needed, 3).tolist()} {system.effort_unit()}, "
                f"above the limit {limit.tolist()}; it needs at least that much")
    _check_coast_damping(system, goal, "energy")


def _check_coast_damping(system: System, goal: np.ndarray, method: str) -> None:
    """Refuse passive damping that eats the final coast's rise: the energy
    method and the collocated one (whose strokes stop as the locked energy
    reaches the goal's) both end coasting up with the active joints held."""
    if system.n_passive != 1 or not np.any(system.damping[system.passive_index] > 0):
        return
    lost = coast_dissipation(system, goal)
    rise = system.potential_energy(goal) - system.potential_energy(system.hanging_configuration())
    if lost > MAX_COAST_DISSIPATION * rise:
        raise InputError(
            f"{system.source}: the {method} method ends coasting up the goal's homoclinic orbit with the active "
            f"joints held, but the passive joints' damping {system.damping[system.passive_index].tolist()} "
            f"N m s/rad takes {lost:.3g} J of the {rise:.3g} J rise there ({100 * lost / rise:.0f} %, more than "
            f"{100 * MAX_COAST_DISSIPATION:.0f} %); it would need a law that keeps pumping during the rise. "
            "method='optimized' does not coast (its plan lands on the upright; tracking='pfl' follows it with "
            "collocated PFL)")


def _require_passive_base(system: System) -> None:
    """The non-collocated recipe drives the passive base joint up, as in the
    paper's Section 3.3, and lets the zero dynamics (57) swing the rest. With
    a passive joint higher up the chain (the Pendubot's elbow) the passive
    set point is already met at hanging rest, and the law stalls there."""
    model = system.model
    joint_ids = [model.getJointId(name) for name in system.passive_joints]
    if any(model.parents[j] != 0 for j in joint_ids):
        raise InputError(
            f"{system.source}: the non-collocated swing-up recipe needs the passive joint at the base "
            f"(Acrobot-like); {list(system.passive_joints)} is not, and from hanging rest its set "
            "point is already met, so the law would stall. Use method='collocated'."
        )


def _threshold(gains: dict, balance: LQR, reach: float) -> float:
    """The given ``threshold`` gain (checked: the exit threshold is a multiple
    of it), else :func:`_default_threshold`."""
    return positive_number(gains["threshold"], "threshold") if "threshold" in gains else \
        _default_threshold(balance, reach)


def _default_threshold(balance: LQR, reach: float) -> float:
    """The largest level set x^T S x < c on which every joint stays within
    ``reach`` rad of the goal: c = reach^2 / max_i (S^-1)_ii over the joints.

    A level set of the LQR cost is an ellipsoid, long along the directions
    the linearization calls cheap (its stable manifold), so a threshold set
    by a probe state can admit states a radian and more off the goal in
    another direction, where the linearization is wrong and LQR throws the
    robot about. Bounding the joints instead keeps the hand-over local.
    """
    n = balance.system.n
    spread = np.diag(np.linalg.inv(balance.S))[:n]
    return float(reach**2 / np.max(spread))
