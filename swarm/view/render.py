"""A picture of the scene in a recording (``swarm scene``): the view channels of an MCAP file
(:mod:`swarm.view.channels`) drawn from above with matplotlib, as a viewer shows them at one
instant, with each vehicle's path up to it.

Only what the scene messages hold is drawn (their spheres, cylinders, cubes, lines and texts,
projected on the x-y plane): the picture is of the recording, not of the scenario.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Ellipse, Rectangle  # noqa: E402
from matplotlib.transforms import Affine2D  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

from swarm.recording import read_messages  # noqa: E402
from swarm.view.channels import SCENE_TOPIC, WORLD_TOPIC  # noqa: E402


class SceneError(ValueError):
    """A file without the view channels at the time asked for."""


def _rgba(color: Any) -> tuple[float, float, float, float]:
    return color.r, color.g, color.b, color.a


def _yaw(pose: Any) -> float:
    """The turn (degrees) about the vertical of a pose that turns only about it."""
    return math.degrees(2 * math.atan2(pose.orientation.z, pose.orientation.w))


def read_scene(path: Path, at: float | None) -> tuple[Any, Any, dict[str, list[tuple[float, float]]], float]:
    """The newest world and scene messages at flight time ``at`` (s; None: the last), every
    vehicle's path up to then, and the scene's time (s). The recording may still be being written.

    Raises
    ------
    SceneError
        ``path`` has no scene at or before ``at``.
    swarm.recording.RecordingError
        ``path`` is not an MCAP file.
    """
    world = scene = None
    paths: dict[str, list[tuple[float, float]]] = {}
    t_scene = 0.0
    decoders: dict[int, Any] = {}
    end = None if at is None else int(round(at * 1e9))
    for channel, schema, message in read_messages(path):
        if channel.topic not in (WORLD_TOPIC, SCENE_TOPIC) or schema is None or (end is not None and message.log_time > end):
            continue
        if channel.id not in decoders:
            decoders[channel.id] = DecoderFactory().decoder_for(channel.message_encoding, schema)
        decoded = decoders[channel.id](message.data)
        if channel.topic == WORLD_TOPIC:
            world = decoded
            continue
        scene, t_scene = decoded, message.log_time / 1e9
        for entity in decoded.entities:
            if entity.id.startswith("vehicle/"):
                p = entity.spheres[0].pose.position
                paths.setdefault(entity.id, []).append((p.x, p.y))
    if scene is None or world is None:
        raise SceneError(f"{path}: no scene" + ("" if at is None else f" at or before t = {at:g} s") +
                         " (a recording of a run with its agents' states, or of swarm sim --mcap)")
    return world, scene, paths, t_scene


def _draw(ax: plt.Axes, update: Any, walls: bool) -> None:
    """What ``update`` holds but walls, or (``walls``) only its walls (the boxes of its obstacles)."""
    for entity in update.entities:
        if walls != (entity.id.startswith("obstacle/") and bool(entity.cubes)):
            continue
        for c in entity.cylinders:
            ax.add_patch(Ellipse((c.pose.position.x, c.pose.position.y), c.size.x, c.size.y, angle=_yaw(c.pose),
                                 color=_rgba(c.color), lw=0))
        for s in entity.spheres:
            ax.add_patch(Ellipse((s.pose.position.x, s.pose.position.y), s.size.x, s.size.y, color=_rgba(s.color), lw=0,
                                 zorder=3))
        for b in entity.cubes:
            x, y = b.pose.position.x, b.pose.position.y
            box = Rectangle((x - b.size.x / 2, y - b.size.y / 2), b.size.x, b.size.y, color=_rgba(b.color), lw=0, zorder=2)
            box.set_transform(Affine2D().rotate_deg_around(x, y, _yaw(b.pose)) + ax.transData)
            ax.add_patch(box)
        for line in entity.lines:
            for a, b in zip(line.points[::2], line.points[1::2]):
                ax.plot([a.x, b.x], [a.y, b.y], color=_rgba(line.color), lw=0.8, zorder=1)
        for text in entity.texts:
            ax.annotate(text.text, (text.pose.position.x, text.pose.position.y), xytext=(6, 6), textcoords="offset points",
                        color=_rgba(text.color), fontsize=10, weight="bold", zorder=4)


def render_scene(path: Path, out: Path, at: float | None = None, title: str = "") -> float:
    """Draw the scene of the recording ``path`` at flight time ``at`` into the PNG ``out``; its time (s)."""
    world, scene, paths, t = read_scene(path, at)
    fig, ax = plt.subplots(figsize=(7, 6))
    for trail in paths.values():
        xs, ys = zip(*trail)
        ax.plot(xs, ys, color="0.55", lw=0.8, zorder=1)
    _draw(ax, world, walls=False)
    _draw(ax, scene, walls=False)
    ax.margins(0.1)
    ax.set_aspect("equal", adjustable="datalim")
    ax.autoscale_view()
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    _draw(ax, world, walls=True)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(xlim)  # what is not a wall sets the view: a wall's drawn extent must not widen it
    ax.set_ylim(ylim)
    ax.set_xlabel("x_1 (m)")
    ax.set_ylabel("x_2 (m)")
    ax.set_title(f"{title}  t = {t:.2f} s".strip() + "\nvehicles (spheres of the pair safety radius), references "
                 "(dots), targets (squares),\ngraph edges, obstacles and their tubes; grey: the paths so far", fontsize=9)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return t
