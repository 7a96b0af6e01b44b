"""PNG plots of a run: trajectories with obstacles and targets, h(t) per agent, formation error."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle as CirclePatch  # noqa: E402
from matplotlib.patches import Ellipse as EllipsePatch  # noqa: E402

from swarm.control.barriers import BarrierField, Circles, Ellipses, HalfPlanes  # noqa: E402
from swarm.sim.timeseries import TimeSeries  # noqa: E402


def _draw_obstacles(ax: plt.Axes, field: BarrierField, span: float) -> None:
    for group in field.groups:
        if isinstance(group, Circles):
            for c, r in zip(group.centers, group.radii):
                ax.add_patch(CirclePatch(tuple(c[:2]), r, color="0.3", alpha=0.6))
        elif isinstance(group, Ellipses):
            for c, a, rot in zip(group.centers, group.semi_axes, group.rotations):
                angle = float(np.degrees(np.arctan2(rot[1, 0], rot[0, 0])))
                ax.add_patch(EllipsePatch(tuple(c[:2]), 2 * a[0], 2 * a[1], angle=angle, color="0.3", alpha=0.6))
        elif isinstance(group, HalfPlanes):
            for nrm, off in zip(group.normals, group.offsets):
                base = nrm[:2] * off
                along = np.array([-nrm[1], nrm[0]]) * span
                ax.plot([base[0] - along[0], base[0] + along[0]], [base[1] - along[1], base[1] + along[1]], color="0.3")


def plot_trajectories(series: TimeSeries, field: BarrierField, edges: list[tuple[int, int]], path: Path, title: str) -> None:
    """Plant paths (solid), reference paths (dashed), starts (o), targets (x), final graph."""
    fig, ax = plt.subplots(figsize=(7, 6))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    index = {int(i): a for a, i in enumerate(series.ids)}
    for a, i in enumerate(series.ids):
        col = colors[a % len(colors)]
        ax.plot(series.x[:, a, 0], series.x[:, a, 1], color=col, label=f"agent {i}")
        ax.plot(series.z[:, a, 0], series.z[:, a, 1], color=col, ls="--", lw=0.8)
        ax.plot(*series.x[0, a, :2], "o", color=col)
        ax.plot(*series.targets[a, :2], "x", color=col, ms=10, mew=2)
    drawn = [(i, j) for i, j in edges if i in index and j in index]
    for k, (i, j) in enumerate(drawn):
        p, q = series.x[-1, index[i], :2], series.x[-1, index[j], :2]
        ax.plot([p[0], q[0]], [p[1], q[1]], color="0.6", lw=0.6, zorder=0, label="graph edge (at the end)" if k == 0 else None)
    span = float(np.ptp(series.x[..., :2])) + 1.0
    ax.margins(0.08)
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    _draw_obstacles(ax, field, span)
    if any(isinstance(group, HalfPlanes) for group in field.groups):  # a half-plane's boundary must not widen the view
        ax.set_xlim(xlim)
        ax.set_ylim(ylim)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x_1 (m)")
    ax.set_ylabel("x_2 (m)")
    ax.set_title(title + "\nsolid: plant x, dashed: reference z, o: start, x: target")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _finish_time_plot(fig: plt.Figure, ax: plt.Axes, path: Path, title: str, ylabel: str) -> None:
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_barriers(series: TimeSeries, path: Path, title: str) -> None:
    """min over obstacles of h(x_i(t)) for each agent; below zero is a collision."""
    fig, ax = plt.subplots(figsize=(7, 4))
    if series.h.shape[-1]:
        for a, i in enumerate(series.ids):
            ax.plot(series.t, series.h[:, a, :].min(axis=1), label=f"agent {i}")
        ax.set_yscale("symlog", linthresh=0.1)
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no obstacles in this scenario", transform=ax.transAxes, ha="center", va="center")
    ax.axhline(0.0, color="k", lw=1)
    _finish_time_plot(fig, ax, path, title, "min_l h_l(x_i) (m², or m in distance form)")


PAPER_LAW_NOTE = "the paper's law settles at its reference model's equilibrium, not at x* (docs/paper.md)"


def plot_formation_error(series: TimeSeries, path: Path, title: str, law: str = "default") -> None:
    """max_i ||x_i - x*_i|| over time, log scale; with the paper's law, a note that it plateaus."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.semilogy(series.t, np.maximum(series.formation_error(), 1e-6))
    if law == "paper":
        ax.text(0.98, 0.95, PAPER_LAW_NOTE, transform=ax.transAxes, ha="right", va="top", fontsize=8)
    _finish_time_plot(fig, ax, path, title, "max_i ||x_i - x*_i|| (m)")


def plot_run(series: TimeSeries, field: BarrierField, edges: list[tuple[int, int]], out_dir: Path, title: str,
             law: str = "default") -> list[Path]:
    """All three plots into ``out_dir``; returns their paths."""
    paths = [out_dir / "trajectories.png", out_dir / "barrier.png", out_dir / "formation_error.png"]
    plot_trajectories(series, field, edges, paths[0], title)
    plot_barriers(series, paths[1], title)
    plot_formation_error(series, paths[2], title, law)
    return paths
