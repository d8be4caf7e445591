"""Reproduce Section 3 of the paper: Figures 4-9 for the Acrobot of Table 1.

:func:`reproduce` writes ``fig4.png`` ... ``fig9.png`` and ``summary.json``
into a folder (``underact paper --out DIR``). The paper does not give the
arctan amplitude alpha, the outer-loop gains, the LQR weights, the switching
rule or the initial states of Figures 7 and 9; :class:`PaperSettings` holds
our choices, each with its reason, and the summary records them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from .._files import FIGURE_SUFFIXES, output_path, write_json
from ..analysis import (
    CollocatedZeroDynamics,
    NonCollocatedZeroDynamics,
    PhasePortrait,
    find_equilibria,
    integrate,
    phase_portrait,
)
from ..control import LQR, ArctanReference, CollocatedPFL, ConstantReference, NonCollocatedPFL, Supervisor, swing_up
from ..control.swing_up import passive_at_base
from ..exceptions import InputError
from ..model import models
from ..model.system import System, load
from ..simulation.metrics import evaluate_swing_up
from ..simulation.simulate import simulate
from ..simulation.trajectory import Trajectory
from ..viz.plots import plot_time_history, save_figure
from ..viz.zero_dynamics import (
    plot_phase_portrait,
    plot_reference,
    plot_response_comparison,
    plot_zero_dynamics_response,
)

__all__ = ["PaperSettings", "reproduce", "summary_text"]

#: Table 1's gravity.
GRAVITY = 9.8


@dataclass(frozen=True)
class PaperSettings:
    """What the paper leaves open, and how long to run.

    Attributes
    ----------
    alpha
        Amplitude of the arctan law (53), rad. With alpha = 1 the zero
        dynamics (54) from q1(0) = -1.35 first cross q1 = 0 (mod 2 pi) at
        11.9 s and back at 13.3 s: the "apparent jumps between 10 and 14
        seconds" of Figure 5.
    kp, kd
        Collocated realizable outer loop (55): natural frequency 10 rad/s,
        damping ratio 0.7 (1/s^2, 1/s). Moderate: torques stay below ~15 N m
        during the swing.
    gain_levels
        (kp, kd) pairs of Figure 6, natural frequency 5, 10 and 20 rad/s at
        damping 0.7, to show the paper's claim that larger gains bring the
        response closer to the ideal one.
    noncollocated_kp, noncollocated_kd
        Non-collocated outer loop (56): 4 rad/s, damping 0.7.
    lqr_q, lqr_r
        LQR weights, diagonal: identity (unit weights on angles, rates and
        torque, in the spirit of the paper's reference [15]).
    switch_error
        Switch to LQR when x^T S x falls below its value at
        ``switch_error`` rad off upright in each joint, at rest.
    fig5_q1, fig6_q1, fig7_q1, fig9_q1
        Initial shoulder angles (rad) at rest, q2 = 0. Figures 5 and 6 are
        the paper's; Figure 7 starts where Figure 5 does (the law (53) cannot
        leave exact hanging rest, where q1dot = 0 keeps q2d = 0). Figure 9
        starts 0.01 rad right of hanging: from exactly -pi/2 the error
        q1d - q1 = pi is a tie that the wrap to [-pi, pi) sends clockwise,
        to -3 pi/2; the offset gives the mirror image, rising to +pi/2.
    fig5_duration, fig6_duration, fig7_duration, fig9_duration
        Simulated seconds.
    portrait_angles, portrait_speeds, portrait_duration
        Figure 8: starts on a grid of elbow angles over [-pi, pi) times the
        listed elbow rates (rad/s), each integrated this long both ways.
    dt
        Step of the closed-loop simulations (s).
    use_recipe
        Figures 7 and 9 first try ``underact.swing_up``'s defaults and fall
        back to :func:`explicit_swing_up` (the paper's laws with the gains
        above) when those do not balance; False always runs the paper's laws.
    """

    alpha: float = 1.0
    kp: float = 100.0
    kd: float = 14.0
    gain_levels: tuple[tuple[float, float], ...] = ((25.0, 7.0), (100.0, 14.0), (400.0, 28.0))
    noncollocated_kp: float = 16.0
    noncollocated_kd: float = 5.6
    lqr_q: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    lqr_r: tuple[float, ...] = (1.0,)
    switch_error: float = 0.2
    fig5_q1: float = -1.35
    fig6_q1: float = -1.1
    fig7_q1: float = -1.35
    fig9_q1: float = -np.pi / 2 + 0.01
    fig5_duration: float = 15.0
    fig6_duration: float = 10.0
    fig7_duration: float = 20.0
    fig9_duration: float = 8.0
    portrait_angles: int = 10
    portrait_speeds: tuple[float, ...] = (-6.0, -4.0, -2.0, 0.0, 2.0, 4.0, 6.0)
    portrait_duration: float = 4.0
    dt: float = 1e-3
    use_recipe: bool = True

    @classmethod
    def quick(cls) -> PaperSettings:
        """Shorter runs and a coarser portrait grid (seconds, for tests).

        Returns
        -------
        PaperSettings
            The defaults with a 6 s Figure 6 and a 4 x 3 portrait of 2.5 s runs.
        """
        return replace(cls(), fig6_duration=6.0, portrait_angles=4,
                       portrait_speeds=(-4.0, 0.0, 4.0), portrait_duration=2.5)


def reproduce(out_dir: str | Path, quick: bool = False, settings: PaperSettings | None = None,
              urdf: str | Path | None = None, fmt: str = "png") -> dict:
    """Write Figures 4-9 and ``summary.json`` into ``out_dir``; return the summary.

    Parameters
    ----------
    out_dir
        Folder for the figures (created if missing).
    quick
        Use :meth:`PaperSettings.quick` (ignored when ``settings`` is given).
    settings
        Our choices for what the paper leaves open.
    urdf
        The Acrobot model: a URDF file or a bundled model's name (default:
        the bundled ``acrobot``, Table 1), loaded with g = 9.8.
    fmt
        Figure format: ``"png"``, ``"svg"`` or ``"pdf"``.

    Returns
    -------
    dict
        The summary written to ``summary.json``: the system, the settings
        and, per figure, what was measured and the file name.

    Raises
    ------
    InputError
        The model is not an Acrobot (two links, the passive joint at the
        base), the folder cannot be created, or a bad ``fmt`` (each before
        anything is written).
    """
    settings = settings or (PaperSettings.quick() if quick else PaperSettings())
    system = load(models.resolve(urdf) if urdf else models.path("acrobot"), gravity=GRAVITY)
    if (system.n, system.n_passive) != (2, 1) or not passive_at_base(system):
        raise InputError(f"{system.source}: the paper's Section 3 is about the Acrobot, a two-link robot whose "
                         f"passive joint is at the base; this system has n = {system.n}, passive "
                         f"{list(system.passive_joints)}")
    out = Path(out_dir)
    for name in FIGURES:  # a bad format or a file that cannot be written: now, not after the figures
        output_path(out / f"{name}.{fmt}", FIGURE_SUFFIXES, creates_folders=True)
    output_path(out / "summary.json", (".json",), creates_folders=True)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(f"cannot create the output folder {out}: {err.strerror or err}") from None
    summary = {
        "system": repr(system),
        "settings": asdict(settings),
        "settings_note": "alpha, kp, kd, the LQR weights, the switching rule and the initial states "
                         "of Figures 7 and 9 are not given in the paper: they are our choices "
                         "(see underact.apps.paper.PaperSettings)",
        "figures": {},
    }
    # every figure made before any is written, so a failure leaves the folder's old set whole
    made = {name: make(system, settings) for name, make in FIGURES.items()}
    for name, (fig, info) in made.items():
        info["file"] = save_figure(fig, out / f"{name}.{fmt}").name
        summary["figures"][name] = info
    write_json(out / "summary.json", summary, indent=2)
    return summary


# -- the figures ---------------------------------------------------------


def figure4(system: System, settings: PaperSettings):
    """The arctan reference (53)."""
    reference = ArctanReference(system, alpha=settings.alpha)
    fig = plot_reference(reference, system, asymptotes=(-settings.alpha, settings.alpha),
                         title=f"Fig. 4: arctan reference (53), q2d = 2α/π atan(q1dot), α = {settings.alpha:g} rad")
    return fig, {"what": "arctan reference (53)", "alpha_rad": settings.alpha}


def figure5(system: System, settings: PaperSettings):
    """The collocated zero dynamics (54) from q1(0) = -1.35, and their phase plane."""
    import matplotlib.pyplot as plt

    zd = CollocatedZeroDynamics(system, ArctanReference(system, alpha=settings.alpha))
    x0 = zd.from_robot_state(0.0, [settings.fig5_q1, 0.0], [0.0, 0.0])
    response = integrate(zd, x0, settings.fig5_duration, samples=int(settings.fig5_duration * 200) + 1)
    equilibria = find_equilibria(zd)
    portrait = PhasePortrait(zd, [response], [], equilibria)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    plot_zero_dynamics_response(response, components=[0], wrap_lower=0.0, ax=left,
                                title=f"Fig. 5: zero dynamics (54), q1(0) = {settings.fig5_q1:g} (mod 2π)")
    plot_phase_portrait(portrait, axes=(0, 1), wrap_lower=0.0, ax=right,
                        title="portion of the phase portrait (projection on q1, q1dot)")
    jumps = _wrap_times(response.t, response.x[:, 0])
    return fig, {
        "what": "zero dynamics (54) of the collocated loop with (53)",
        "initial_state": x0.tolist(),
        "state": list(zd.state_names),
        "equilibria": [eq.as_dict() for eq in equilibria],
        "hanging_equilibrium_unstable": _stability_at(equilibria, -np.pi / 2) == "unstable",
        "wrap_times_s": jumps,
        "paper": "equilibrium q1 = -pi/2 unstable; apparent jumps (mod 2 pi) between 10 and 14 s",
    }


def figure6(system: System, settings: PaperSettings):
    """Actual link-1 response under the realizable loop (55) beside the ideal (54)."""
    reference = ArctanReference(system, alpha=settings.alpha)
    zd = CollocatedZeroDynamics(system, reference)
    q0, v0 = np.array([settings.fig6_q1, 0.0]), np.zeros(2)
    steps = int(round(settings.fig6_duration / settings.dt))
    ideal = integrate(zd, zd.from_robot_state(0.0, q0, v0), steps * settings.dt, samples=steps + 1)
    actual, levels = {}, []
    for kp, kd in settings.gain_levels:
        controller = CollocatedPFL(system, reference, kp=kp, kd=kd, outer_loop="realizable")
        trajectory = simulate(system, controller, q0, v0, duration=settings.fig6_duration, dt=settings.dt)
        error = np.abs(trajectory.q[:, system.passive_index[0]] - ideal.x[:, 0])
        actual[f"actual, kp = {kp:g}, kd = {kd:g}"] = trajectory
        levels.append({"kp": kp, "kd": kd, "max_error_rad": float(error.max()),
                       "rms_error_rad": float(np.sqrt(np.mean(error**2))),
                       "peak_torque_Nm": float(trajectory.peak_torque[0])})
    fig = plot_response_comparison(
        ideal, actual, title=f"Fig. 6: link 1 under the realizable loop (55), q1(0) = {settings.fig6_q1:g}")
    errors = [level["max_error_rad"] for level in levels]
    return fig, {
        "what": "actual response of link 1 with (55) vs the ideal zero dynamics (54)",
        "gain_levels": levels,
        "error_decreases_with_gain": bool(np.all(np.diff(errors) < 0)),
        "paper": "as kp and kd grow, the response approaches the ideal one",
    }


def figure7(system: System, settings: PaperSettings):
    """Collocated swing-up and LQR balance."""
    return _swing_up_figure(system, settings, "collocated", [settings.fig7_q1, 0.0],
                            settings.fig7_duration, "Fig. 7: swing-up and balance, collocated control")


def figure8(system: System, settings: PaperSettings):
    """Phase portrait of the non-collocated zero dynamics (57)."""
    zd = NonCollocatedZeroDynamics(system, ConstantReference(np.pi / 2))
    equilibria = find_equilibria(zd)
    angles = np.linspace(-np.pi, np.pi, settings.portrait_angles, endpoint=False)
    starts = [(a, w) for a in angles for w in settings.portrait_speeds]
    speed = 1.6 * max(abs(w) for w in settings.portrait_speeds)
    portrait = phase_portrait(zd, starts, settings.portrait_duration, bound=1.5 * speed,
                              equilibria=equilibria)
    fig = plot_phase_portrait(portrait, ylim=(-speed, speed),
                              title="Fig. 8: phase portrait of the zero dynamics (57), q1d = π/2")
    return fig, {
        "what": "zero dynamics (57) of the non-collocated loop, q1d = pi/2",
        "state": list(zd.state_names),
        "equilibria": [eq.as_dict() for eq in equilibria],
        "paper": "saddle at (0, 0), center at (pi, 0)",
    }


def figure9(system: System, settings: PaperSettings):
    """Non-collocated swing-up and LQR balance."""
    return _swing_up_figure(system, settings, "noncollocated", [settings.fig9_q1, 0.0],
                            settings.fig9_duration, "Fig. 9: swing-up and balance, non-collocated control")


FIGURES: dict[str, Callable] = {
    "fig4": figure4, "fig5": figure5, "fig6": figure6,
    "fig7": figure7, "fig8": figure8, "fig9": figure9,
}


# -- swing-up runs -------------------------------------------------------


def _swing_up_figure(system: System, settings: PaperSettings, method: str, q0, duration: float,
                     title: str):
    """Run ``underact.swing_up``'s defaults (with ``settings.use_recipe``);
    when they do not balance, the explicit Supervisor of
    :func:`explicit_swing_up` (and say which ran)."""
    q0, v0 = np.asarray(q0, dtype=float), np.zeros(system.n)
    run = lambda controller: simulate(system, controller, q0, v0,  # noqa: E731
                                      duration=duration, dt=settings.dt)
    recipe_balanced = None
    if settings.use_recipe:
        controller = swing_up(system, method)
        trajectory = run(controller)
        recipe_balanced = evaluate_swing_up(system, trajectory).success
    used = "underact.swing_up defaults"
    if not recipe_balanced:
        controller = explicit_swing_up(system, method, settings)
        trajectory = run(controller)
        used = f"explicit Supervisor ({_explicit_text(method, settings)})"
    info = _swing_up_info(system, trajectory, controller)
    info.update(what=f"{method} swing-up and LQR balance", controller=used,
                initial_state=q0.tolist(), recipe_balanced=recipe_balanced)
    fig = plot_time_history(trajectory, system, title=f"{title}\n{used}")
    return fig, info


def explicit_swing_up(system: System, method: str, settings: PaperSettings) -> Supervisor:
    """The paper's laws with our gains: (11) + (55) on the arctan reference
    (53), or (35) + (56) towards q1d = pi/2, switching to LQR balance."""
    balance = LQR(system, Q=np.diag(settings.lqr_q), R=np.diag(settings.lqr_r))
    if method == "collocated":
        swing = CollocatedPFL(system, ArctanReference(system, alpha=settings.alpha),
                              kp=settings.kp, kd=settings.kd, outer_loop="realizable")
    else:
        swing = NonCollocatedPFL(system, ConstantReference(np.pi / 2), kp=settings.noncollocated_kp,
                                 kd=settings.noncollocated_kd, outer_loop="realizable")
    probe = np.r_[np.full(system.n, settings.switch_error), np.zeros(system.n)]
    return Supervisor(swing, balance, threshold=float(probe @ balance.S @ probe))


def _explicit_text(method: str, settings: PaperSettings) -> str:
    if method == "collocated":
        return f"(11)+(55) with (53): alpha={settings.alpha:g}, kp={settings.kp:g}, kd={settings.kd:g}; LQR"
    return f"(35)+(56): kp={settings.noncollocated_kp:g}, kd={settings.noncollocated_kd:g}; LQR"


def _swing_up_info(system: System, trajectory: Trajectory, controller: Supervisor) -> dict:
    goal = controller.balance.goal
    result = evaluate_swing_up(system, trajectory, goal=goal)
    return {
        "balanced": result.success,
        "switch_time_s": result.swing_up_time,
        "swing_up_time_s": _settling_time(system, trajectory, goal),
        "peak_torque_Nm": float(result.peak_torque[0]),
        "final_error_rad": result.final_error,
    }


def _settling_time(system: System, trajectory: Trajectory, goal: np.ndarray,
                   tolerance: float = 0.05) -> float | None:
    """First time after which every joint stays within ``tolerance`` rad of ``goal``."""
    error = np.max(np.abs(system.wrap(trajectory.q - goal)), axis=1)
    outside = np.flatnonzero(error >= tolerance)
    if outside.size == 0:
        return float(trajectory.t[0])
    return float(trajectory.t[outside[-1] + 1]) if outside[-1] + 1 < len(trajectory.t) else None


def _wrap_times(t: np.ndarray, angle: np.ndarray) -> list[float]:
    """Times at which ``angle`` modulo 2 pi in [0, 2 pi) jumps (crosses 2 pi k)."""
    turns = np.floor(angle / (2 * np.pi))
    return [round(float(t[i + 1]), 3) for i in np.flatnonzero(np.diff(turns) != 0)]


def _stability_at(equilibria, angle: float) -> str | None:
    for eq in equilibria:
        if abs(np.angle(np.exp(1j * (eq.state[0] - angle)))) < 1e-6:
            return eq.stability
    return None


# -- text ----------------------------------------------------------------


def summary_text(summary: dict) -> str:
    """A few lines per figure: what was checked against the paper's text.

    Parameters
    ----------
    summary
        The summary returned by :func:`reproduce` (or read back from its
        ``summary.json``).

    Returns
    -------
    str
        The settings, the equilibria of the zero dynamics (54) and (57), the
        errors of Figure 6 and the swing-ups of Figures 7 and 9, one line
        each, and the figure files.
    """
    figs = summary["figures"]
    lines = [f"system: {summary['system']}", summary["settings_note"]]
    s = summary["settings"]
    lines.append(f"  alpha = {s['alpha']:g} rad, (55) kp = {s['kp']:g}, kd = {s['kd']:g}; "
                 f"(56) kp = {s['noncollocated_kp']:g}, kd = {s['noncollocated_kd']:g}; "
                 f"LQR Q = diag{tuple(s['lqr_q'])}, R = {tuple(s['lqr_r'])}")
    f5 = figs["fig5"]
    lines.append(f"fig5: zero dynamics (54) equilibria: {_equilibria_text(f5['equilibria'])}; "
                 f"q1 wraps (mod 2 pi) at {f5['wrap_times_s']} s")
    f6 = figs["fig6"]
    errors = ", ".join(f"kp={g['kp']:g}: {g['max_error_rad']:.3g}" for g in f6["gain_levels"])
    lines.append(f"fig6: max |q1 - q1_ideal| [rad]: {errors} "
                 f"({'decreasing' if f6['error_decreases_with_gain'] else 'NOT decreasing'} with the gains)")
    lines.append(f"fig8: zero dynamics (57) equilibria: {_equilibria_text(figs['fig8']['equilibria'])}")
    for name in ("fig7", "fig9"):
        f = figs[name]
        lines.append(f"{name}: {f['what']} with {f['controller']}: "
                     f"{'balanced' if f['balanced'] else 'NOT balanced'}, switch at {_seconds(f['switch_time_s'])}, "
                     f"settled at {_seconds(f['swing_up_time_s'])}, peak |tau| = {f['peak_torque_Nm']:.3g} N m")
    lines.append("figures: " + ", ".join(f["file"] for f in figs.values()))
    return "\n".join(lines)


def _equilibria_text(equilibria: list[dict]) -> str:
    return "; ".join(
        f"{np.round(e['state'], 4).tolist()} {e['kind']}"
        + (" (linearization inconclusive)" if e["linearization_inconclusive"] else "")
        for e in equilibria
    )


def _seconds(value: float | None) -> str:
    return "never" if value is None else f"{value:.2f} s"
