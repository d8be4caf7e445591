"""Figures of the zero dynamics: the swing-up reference (the paper's
Figure 4), responses (Figure 5), phase portraits (Figures 5 and 8) and the
actual response beside the ideal one (Figure 6)."""

from __future__ import annotations

import numpy as np

from ..exceptions import InputError
from .plots import new_axes, plt

__all__ = ["plot_reference", "plot_zero_dynamics_response", "plot_phase_portrait", "plot_response_comparison"]


_PORTRAIT_STYLE = {
    "trajectory": dict(color="#4a6fa5", lw=0.8, alpha=0.8),
    "stable manifold": dict(color="#2a9d4b", lw=2.4),
    # dashed, drawn over the stable ones: where they coincide (a homoclinic
    # orbit, as in a conservative system) both stay visible
    "unstable manifold": dict(color="#d1495b", lw=1.6, ls="--"),
}
_EQUILIBRIUM_MARKERS = {"saddle": "X", "center": "o", "stable": "o", "unstable": "s"}
#: One colour per equilibrium, so the legend tells apart two of one kind.
_EQUILIBRIUM_COLORS = ["k", "#e07b00", "#7b2d8b", "#1f77b4"]


def _unit_text(unit: str) -> str:
    return unit.replace("^2", "$^2$")


def _state_label(zero_dynamics, i: int) -> str:
    return f"{zero_dynamics.state_names[i]} [{_unit_text(zero_dynamics.state_units[i])}]"


def _break_at_wraps(*columns: np.ndarray, angles: tuple[bool, ...]) -> list[np.ndarray]:
    """Insert NaN where a wrapped angle jumps by more than pi, so a curve on
    the cylinder is not drawn straight across the plot."""
    jumps = np.zeros(len(columns[0]) - 1, dtype=bool)
    for column, angle in zip(columns, angles):
        if angle:
            jumps |= np.abs(np.diff(column)) > np.pi
    cuts = np.flatnonzero(jumps) + 1
    return [np.insert(np.asarray(c, dtype=float), cuts, np.nan) for c in columns]


def plot_reference(reference, system, velocities=None, joint: int = 0, asymptotes=(),
                   ax=None, title: str | None = None):
    """A feedback reference of the active joints against one passive velocity,
    like the paper's Figure 4 for the arctan law (53).

    The reference is evaluated at hanging rest with passive joint ``joint``
    (an index into ``system.passive_joints``) moving at each of
    ``velocities`` (default -10..10 rad/s); ``asymptotes`` are drawn as
    dashed lines (e.g. ``(-alpha, alpha)``). Returns the ``Figure``.

    Parameters
    ----------
    reference
        A :class:`~underact.Reference` of the active joints (its position
        output is drawn, one curve per active joint).
    system
        The system it is for.
    velocities
        Passive joint velocities to evaluate at (rad/s; default 401 points
        over -10..10).
    joint
        Index into ``system.passive_joints`` of the joint that moves.
    asymptotes
        Levels (rad) to draw as dashed horizontal lines.
    ax
        Axes to draw into (default: a new 6 x 4 in figure).
    title
        Title (default: the reference's repr).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.

    Raises
    ------
    InputError
        ``joint`` is not an index of a passive joint.
    """
    fig, ax = new_axes(ax, (6, 4))
    velocities = np.linspace(-10, 10, 401) if velocities is None else np.asarray(velocities, float)
    q = system.hanging_configuration()
    if not (isinstance(joint, (int, np.integer)) and 0 <= joint < system.n_passive):
        raise InputError(f"joint must index the passive joints {list(system.passive_joints)} "
                         f"(0..{system.n_passive - 1}), got {joint!r}")
    column = system.passive_index[joint]
    values = []
    for speed in velocities:
        v = np.zeros(system.n)
        v[column] = speed
        values.append(np.array(reference(0.0, q, v)[0], dtype=float))
    values = np.array(values)
    for i, name in enumerate(system.active_joints):
        ax.plot(velocities, values[:, i], lw=2, label=f"{name} reference")
    for level in asymptotes:
        ax.axhline(level, color="0.4", ls="--", lw=0.9)
    if len(asymptotes):
        ax.plot([], [], color="0.4", ls="--", lw=0.9, label="asymptotes")
    ax.axhline(0.0, color="0.7", lw=0.6)
    ax.axvline(0.0, color="0.7", lw=0.6)
    ax.set_xlabel(f"{system.passive_joints[joint]} velocity [rad/s]")
    ax.set_ylabel("reference angle [rad]")
    ax.set_title(title or f"reference {reference!r}")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize="small")
    return fig


def plot_zero_dynamics_response(response, components=None, wrap_lower: float | None = None,
                                ax=None, title: str | None = None):
    """Components of a zero-dynamics solution against time (Figure 5, left).

    ``components`` are state indices (default: the positions). With
    ``wrap_lower`` the angles are plotted modulo 2 pi in
    ``[wrap_lower, wrap_lower + 2 pi)``, with breaks at the jumps.

    Parameters
    ----------
    response
        A :class:`~underact.analysis.ZeroDynamicsResponse`.
    components
        Indices into the zero-dynamics state to plot (default: the
        positions, the first ``len(zero_dynamics.joints)`` entries).
    wrap_lower
        Lower end (rad) of the window the angles are wrapped to; None
        (default) plots them unwrapped.
    ax
        Axes to draw into (default: a new 7 x 4 in figure).
    title
        Title (default ``"response of the zero dynamics"``).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = new_axes(ax, (7, 4))
    zd = response.zero_dynamics
    components = range(len(zd.joints)) if components is None else components
    x = response.x if wrap_lower is None else response.wrapped(wrap_lower)
    labels = []
    for i in components:
        angle = wrap_lower is not None and bool(zd.angles[i])
        t, y = _break_at_wraps(response.t, x[:, i], angles=(False, angle))
        labels.append(_state_label(zd, i) + (" mod 2π" if angle else ""))
        ax.plot(t, y, lw=1.6, label=labels[-1])
    if wrap_lower is not None:
        ax.set_ylim(wrap_lower - 0.1, wrap_lower + 2 * np.pi + 0.1)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(labels[0] if len(labels) == 1 else "zero-dynamics state")
    ax.set_title(title or "response of the zero dynamics")
    ax.grid(True, alpha=0.3)
    if len(labels) > 1:
        ax.legend(loc="best", fontsize="small")
    return fig


def plot_phase_portrait(portrait, axes=(0, 1), wrap_lower: float = -np.pi, ax=None,
                        title: str | None = None, xlim=None, ylim=None):
    """Phase portrait of the zero dynamics on the cylinder (Figures 5 and 8).

    Plots state entries ``axes`` of every trajectory (thin, with an arrow
    for the direction of time) and separatrix (stable manifolds green,
    unstable red), angles wrapped to ``[wrap_lower, wrap_lower + 2 pi)``,
    and marks each equilibrium (and its copies in the window) with its
    classification. A higher-dimensional state is projected on ``axes``.

    Parameters
    ----------
    portrait
        A :class:`~underact.analysis.PhasePortrait`.
    axes
        The two state indices (i, j) on the horizontal and vertical axes
        (default (0, 1): a position and its velocity).
    wrap_lower
        Lower end (rad) of the window the angles are wrapped to (default -pi).
    ax
        Axes to draw into (default: a new 7 x 5 in figure).
    title
        Title (default ``"phase portrait of the zero dynamics"``).
    xlim, ylim
        Axis limits (default: the wrap window for an angle on the horizontal
        axis, else matplotlib's).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    fig, ax = new_axes(ax, (7, 5))
    zd = portrait.zero_dynamics
    i, j = axes
    angles = (bool(zd.angles[i]), bool(zd.angles[j]))
    separatrices = sorted(portrait.separatrices, key=lambda c: c.kind != "stable manifold")
    for curve in [*portrait.trajectories, *separatrices]:
        x = curve.wrapped(wrap_lower)
        forward = curve.t[-1] >= curve.t[0]
        xs, ys = _break_at_wraps(x[:, i], x[:, j], angles=angles)
        ax.plot(xs, ys, **_PORTRAIT_STYLE[curve.kind])
        if curve.kind == "trajectory" and forward and len(x) > 2:
            _arrow(ax, x[:, i], x[:, j], angles)
    for kind in ("stable manifold", "unstable manifold"):
        if any(c.kind == kind for c in portrait.separatrices):
            ax.plot([], [], label=kind, **_PORTRAIT_STYLE[kind])
    for eq, color in zip(portrait.equilibria, _EQUILIBRIUM_COLORS * len(portrait.equilibria)):
        _mark_equilibrium(ax, eq, i, j, angles, wrap_lower, color)
    ax.set_xlim(xlim if xlim is not None else ((wrap_lower, wrap_lower + 2 * np.pi) if angles[0] else None))
    if ylim is not None:
        ax.set_ylim(ylim)
    ax.set_xlabel(_state_label(zd, i))
    ax.set_ylabel(_state_label(zd, j))
    ax.set_title(title or "phase portrait of the zero dynamics")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize="small")
    return fig


def _arrow(ax, x: np.ndarray, y: np.ndarray, angles) -> None:
    """An arrowhead a third of the way along a curve, pointing forward in time."""
    k = len(x) // 3
    step = np.array([x[k + 1] - x[k], y[k + 1] - y[k]])
    if any(a and abs(d) > np.pi for a, d in zip(angles, step)) or not np.all(np.isfinite(step)):
        return
    ax.annotate("", xy=(x[k + 1], y[k + 1]), xytext=(x[k], y[k]),
                arrowprops=dict(arrowstyle="-|>", color=_PORTRAIT_STYLE["trajectory"]["color"], lw=0.8))


def _mark_equilibrium(ax, eq, i: int, j: int, angles, wrap_lower: float, color: str) -> None:
    point = np.array([eq.state[i], eq.state[j]], dtype=float)
    for k, angle in enumerate(angles):
        if angle:
            point[k] = (point[k] - wrap_lower) % (2 * np.pi) + wrap_lower
    key = "saddle" if "saddle" in eq.kind else "center" if eq.kind == "center" else (
        "stable" if eq.stability == "asymptotically stable" else "unstable")
    copies = [point]
    if angles[0] and np.isclose(point[0], wrap_lower):
        copies.append(point + [2 * np.pi, 0.0])  # the same point on the cylinder's right edge
    label = f"{eq.label} at ({', '.join(map(_angle_text, eq.state))})"
    for n, (x, y) in enumerate(copies):
        ax.plot(x, y, _EQUILIBRIUM_MARKERS[key], ms=10, mew=1.5, mec=color if key == "center" else "k",
                mfc="w" if key == "center" else color, zorder=5, label=None if n else label)


def _angle_text(value: float) -> str:
    """``value`` as a multiple of pi/2 when it is one (how the paper writes
    equilibria), else to 3 significant digits."""
    halves = value / (np.pi / 2)
    k = int(round(halves))
    if abs(halves - k) > 1e-6:
        return f"{value:.3g}"
    names = {0: "0", 1: "π/2", -1: "-π/2", 2: "π", -2: "-π"}
    return names.get(k, f"{k / 2:g}π")


def plot_response_comparison(ideal, actual, joint: int = 0, title: str | None = None):
    """Actual response of an internal joint beside the ideal zero dynamics (Figure 6).

    ``ideal`` is a zero-dynamics solution; ``actual`` maps a label (e.g. the
    outer-loop gains) to a :class:`Trajectory` of the closed loop; the ideal
    response is interpolated at each trajectory's times (held at its end
    values outside its time span). Top: the joint angle; bottom: actual minus ideal.

    Parameters
    ----------
    ideal
        A :class:`~underact.analysis.ZeroDynamicsResponse`.
    actual
        Mapping of a legend label to a :class:`~underact.Trajectory` of the
        same robot.
    joint
        Index of the internal joint in ``ideal.zero_dynamics.joints``
        (default 0).
    title
        Title (default: names the joint).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    zd = ideal.zero_dynamics
    name = zd.joints[joint]
    column = list(zd.system.joint_names).index(name)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True,
                                      gridspec_kw={"height_ratios": [2, 1]})
    top.plot(ideal.t, ideal.x[:, joint], "k--", lw=2.2, label="ideal zero dynamics")
    for label, trajectory in actual.items():
        top.plot(trajectory.t, trajectory.q[:, column], lw=1.3, label=label)
        reference = np.interp(trajectory.t, ideal.t, ideal.x[:, joint])
        bottom.plot(trajectory.t, trajectory.q[:, column] - reference, lw=1.1, label=label)
    unit = _unit_text(zd.state_units[joint])
    top.set_ylabel(f"{name} [{unit}]")
    bottom.set_ylabel(f"actual - ideal [{unit}]")
    bottom.set_xlabel("time [s]")
    top.set_title(title or f"actual response of {name} and the ideal zero dynamics")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    return fig
