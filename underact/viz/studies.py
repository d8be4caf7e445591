"""Figures of the studies: the robustness battery's success curves and the
images of basin maps and gain sweeps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..studies.battery import BatteryResult
from ..studies.perturbations import EFFECTS
from ..studies.sweeps import SweepMap
from .plots import plt, save_figure

__all__ = ["plot_battery", "plot_map"]


def plot_battery(result: BatteryResult, path: str | Path | None = None):
    """Success fraction against the size of each effect, one panel per effect,
    the nominal run marked at the no-effect size. Returns the Figure (and
    writes it when ``path`` is given).

    Parameters
    ----------
    result
        The :class:`~underact.studies.battery.BatteryResult` to draw.
    path
        A .png, .svg or .pdf file to write (and close the figure); None
        (default) only returns it.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (closed when written to ``path``).
    """
    curves = result.effect_success()
    columns = min(4, max(1, len(curves)))  # no empty panels for a short battery
    rows = -(-len(curves) // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.6 * rows), squeeze=False,
                             constrained_layout=True)
    nominal = 1.0 if result.nominal["success"] else 0.0
    for ax, (effect, points) in zip(axes.flat, curves.items()):
        sizes, fractions = zip(*sorted([(EFFECTS[effect].zero, nominal), *points]))
        ax.plot(sizes, fractions, "o-", color="#1f77b4", label="perturbed runs")
        ax.plot([EFFECTS[effect].zero], [nominal], "s", color="#2ca02c", label="nominal run")
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{effect} ({EFFECTS[effect].category})", fontsize="medium")
        unit = result.units[effect]
        ax.set_xlabel("factor on the nominal value" if unit == "x" else f"size [{unit}]")
        ax.grid(True, alpha=0.3)
    axes.flat[0].legend(fontsize="small", loc="best")
    for ax in axes.flat[len(curves):]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("success")
    fig.suptitle(f"{result.system}, {result.controller['method']}: overall score {result.score:.0%}")
    if path is not None:
        save_figure(fig, path)
    return fig


def _edges(centers: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges halfway between grid points (in log for a log axis)."""
    values = np.log(centers) if log else np.asarray(centers, dtype=float)
    if len(values) == 1:
        edges = values + np.array([-0.5, 0.5])
    else:
        middle = 0.5 * (values[1:] + values[:-1])
        edges = np.r_[2 * values[0] - middle[0], middle, 2 * values[-1] - middle[-1]]
    return np.exp(edges) if log else edges


def plot_map(sweep: SweepMap, path: str | Path | None = None):
    """Two images side by side: the success fraction and the mean swing-up
    time (blank where nothing succeeded). Returns the Figure (and writes it
    when ``path`` is given).

    Parameters
    ----------
    sweep
        The :class:`~underact.studies.sweeps.SweepMap` of a basin or a gain
        sweep.
    path
        A .png, .svg or .pdf file to write (and close the figure); None
        (default) only returns it.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (closed when written to ``path``).
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
    panels = ((sweep.success, "success", "RdYlGn", (0.0, 1.0)),
              (np.ma.masked_invalid(sweep.time), "swing-up time [s]", "viridis", (None, None)))
    x_edges, y_edges = _edges(sweep.x, sweep.log_x), _edges(sweep.y, sweep.log_y)
    for ax, (values, label, cmap, (low, high)) in zip(axes, panels):
        mesh = ax.pcolormesh(x_edges, y_edges, values, cmap=cmap, vmin=low, vmax=high)
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_xlabel(sweep.x_label)
        ax.set_ylabel(sweep.y_label)
        ax.set_xscale("log" if sweep.log_x else "linear")
        ax.set_yscale("log" if sweep.log_y else "linear")
        if not sweep.y_label:  # a one-row sweep: the y axis means nothing
            ax.set_yticks([])
    fig.suptitle(sweep.title)
    if path is not None:
        save_figure(fig, path)
    return fig
