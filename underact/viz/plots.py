"""Figures of closed-loop runs: time histories in the style of the paper's
Figures 7 and 9, and saving figures. Built on matplotlib's object API with
the Agg backend, so they work on a machine without a display."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from .._checks import positive_number  # noqa: E402
from .._files import FIGURE_SUFFIXES, atomic_write, output_path  # noqa: E402
from ..exceptions import InputError  # noqa: E402
from ..model.joints import units  # noqa: E402
from ..model.system import check_system  # noqa: E402
from ..simulation.trajectory import Trajectory  # noqa: E402

__all__ = ["plot_time_history", "save_figure", "new_axes", "FIGURE_SUFFIXES"]

#: The formats :func:`save_figure` writes, by suffix.

_MODE_COLORS = {"swing-up": "#fde7c8", "balance": "#d4ecd4"}


def plot_time_history(trajectory: Trajectory, system=None, title: str | None = None):
    """Joint angles, velocities, torques and controller mode against time.

    Angles are unwrapped as simulated; spans in each controller mode are
    shaded (swing-up orange, balance green), and switch times marked.
    Returns the matplotlib ``Figure``.

    Parameters
    ----------
    trajectory
        The :class:`~underact.Trajectory` to plot.
    system
        Its system (optional): when given, each joint's label says passive or
        active, and passive joints are dashed.
    title
        Title of the top panel (default ``"closed-loop response"``).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels: angles (rad), velocities (rad/s), torques (N m);
        positions in m, velocities in m/s and forces in N for the
        prismatic joints of a given ``system``.

    Raises
    ------
    InputError
        ``trajectory`` is not a Trajectory, or ``system`` is neither None
        nor a System.
    """
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"plot_time_history needs a Trajectory, got {trajectory!r}")
    if system is not None:
        check_system(system)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True, constrained_layout=True)
    t = trajectory.t
    passive = set(system.passive_joints) if system is not None else set()
    color = {name: f"C{i}" for i, name in enumerate(trajectory.joint_names)}  # a joint's colour in every panel
    for i, name in enumerate(trajectory.joint_names):
        style = "--" if name in passive else "-"
        label = f"{name} ({'passive' if name in passive else 'active'})" if system else name
        axes[0].plot(t, trajectory.q[:, i], style, color=color[name], label=label)
        axes[1].plot(t, trajectory.v[:, i], style, color=color[name], label=label)
    for i, name in enumerate(trajectory.active_joints):  # unnamed torques (tau0, ...): colours of their own
        axes[2].plot(t, trajectory.tau[:, i], color=color.get(name, f"C{len(color) + i}"), label=name)
    joints = system.joints if system is not None else ()
    position, effort = units(joints, "rad", "m"), system.effort_unit() if system is not None else "N m"
    axes[0].set_ylabel(f"{'angle' if position == 'rad' else 'position'} [{position}]")
    axes[1].set_ylabel(f"velocity [{units(joints, 'rad/s', 'm/s')}]")
    axes[2].set_ylabel(f"{'torque' if effort == 'N m' else 'force' if effort == 'N' else 'torque or force'} [{effort}]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        shaded = _shade_modes(ax, trajectory)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize="small")
    if shaded:  # what the shading means, once
        axes[2].legend(handles=[*axes[2].get_legend_handles_labels()[0],
                                *(Patch(color=_MODE_COLORS[mode], alpha=0.6, label=mode) for mode in shaded)],
                       loc="upper right", fontsize="small")
    axes[0].set_title(title or "closed-loop response")
    return fig


def _shade_modes(ax, trajectory: Trajectory) -> list[str]:
    """Shade each span of a mode with a colour; the modes shaded, in order."""
    modes = trajectory.mode
    if len(modes) == 0:
        return []
    changes = np.flatnonzero(modes[1:] != modes[:-1]) + 1
    starts = np.r_[0, changes]
    ends = np.r_[changes, len(modes) - 1]
    for start, end in zip(starts, ends):
        color = _MODE_COLORS.get(str(modes[start]))
        if color:
            ax.axvspan(trajectory.t[start], trajectory.t[end], color=color, alpha=0.6, lw=0)
    for c in changes:
        ax.axvline(trajectory.t[c], color="0.4", lw=0.8, ls=":")
    return [mode for mode in dict.fromkeys(map(str, modes)) if mode in _MODE_COLORS]


def save_figure(fig, path: str | Path, dpi: int = 150) -> Path:
    """Save ``fig`` (format from the suffix: .png, .svg, .pdf) and close it.

    Parameters
    ----------
    fig
        A matplotlib ``Figure``.
    path
        The file; its suffix (.png, .svg or .pdf) sets the format.
    dpi
        Resolution in dots per inch, positive (default 150), or
        ``"figure"`` for the figure's own.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputError
        Not a Figure, an unsupported suffix or a bad dpi (the figure is left
        open), or a file that cannot be written (the figure is closed).
    """
    if not isinstance(fig, Figure):
        raise InputError(f"save_figure needs a matplotlib Figure, got {fig!r}")
    try:
        path = output_path(path, FIGURE_SUFFIXES)
        if dpi != "figure":  # matplotlib's "the figure's own dpi"
            dpi = positive_number(dpi, "dpi")
        with atomic_write(path, binary=True) as handle:
            fig.savefig(handle, format=path.suffix.lower().lstrip("."), dpi=dpi)
    except OSError as err:
        raise InputError(f"cannot write figure {path}: {err.strerror or err}") from None
    finally:
        plt.close(fig)
    return path


def new_axes(ax, figsize):
    """``ax`` and its figure, or a new figure of ``figsize`` with one axes.

    Parameters
    ----------
    ax
        Matplotlib axes to draw into, or None for a new figure.
    figsize
        (width, height) in inches of the new figure (unused with ``ax``).

    Returns
    -------
    fig, ax
        The figure and the axes.
    """
    if ax is not None:
        return ax.figure, ax
    fig, ax = plt.subplots(figsize=figsize, constrained_layout=True)
    return fig, ax
