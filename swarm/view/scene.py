"""The messages of the view channels (:mod:`swarm.view.channels`) for a scenario and its frames."""

from __future__ import annotations

import json
from typing import Sequence

import numpy as np
from foxglove.messages import (Color, CubePrimitive, CylinderPrimitive, LinePrimitive, LinePrimitiveLineType, Point3,
                               Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp,
                               Vector3)

from swarm.assembly import Assembly
from swarm.control.barriers import Circles, Ellipses, HalfPlanes
from swarm.view.channels import FRAME_ID, SCENE_TOPIC, WORLD_EVERY_S, WORLD_TOPIC, agent_topic
from swarm.view.frame import STATUS_NAMES, ViewFrame

PALETTE = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74),
           (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))
OBSTACLE, TUBE, EDGE = Color(r=0.3, g=0.3, b=0.3, a=0.9), Color(r=0.3, g=0.3, b=0.3, a=0.25), Color(r=0.6, g=0.6, b=0.6, a=1)
HEIGHT = 2.0  # m: the drawn height of a 2-D obstacle
WALL = 40.0  # m: the drawn width and depth of a half-plane
MARK = 0.3  # m: the size of a reference or target mark
NO_RADIUS = 0.5  # m: a vehicle's sphere where the scenario has no pair barrier
UPRIGHT = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)


def point(p: np.ndarray) -> tuple[float, float, float]:
    """A state's position in the scene, (x, y, z) in m (a 2-D state in the plane z = 0)."""
    v = [float(c) for c in p[:3]] + [0.0] * (3 - min(3, len(p)))
    return v[0], v[1], v[2]


def points(p: np.ndarray) -> list[list[float]]:
    """The scene positions [x, y, z] (m) of states p, shape (N, n)."""
    out = np.zeros((len(p), 3))
    out[:, :min(3, p.shape[1])] = p[:, :3]
    return out.tolist()


def _pose(state: np.ndarray, yaw: float = 0.0) -> Pose:
    """At a state's position (:func:`point`), turned by ``yaw`` (rad) about the vertical."""
    return _pose_at(point(state), yaw)


def _pose_at(position: Sequence[float], yaw: float = 0.0) -> Pose:
    """At a scene position (x, y, z) in m, turned by ``yaw`` (rad) about the vertical."""
    x, y, z = (float(v) for v in position)
    if yaw == 0.0:
        return Pose(position=Vector3(x=x, y=y, z=z), orientation=UPRIGHT)
    q = Quaternion(x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2)))
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=q)


def _color(rgb: tuple[float, float, float], a: float = 1.0) -> Color:
    return Color(r=rgb[0], g=rgb[1], b=rgb[2], a=a)


def _stamp(t: float) -> Timestamp:
    ns = int(round(t * 1e9))
    return Timestamp(sec=ns // 10**9, nsec=ns % 10**9)


class SceneBuilder:
    """Builds the encoded messages of every view channel for one scenario.

    Parameters
    ----------
    asm : Assembly
        The scenario the frames are of (its obstacles, tube, targets, graph and pair safety radius).
    """

    def __init__(self, asm: Assembly):
        s = asm.scenario
        self.asm, self.ids = asm, asm.ids
        self.index = {i: a for a, i in enumerate(asm.ids)}
        pairs = s.interagent
        self.diameter = pairs.safety_radius if pairs is not None and pairs.enabled else 2 * NO_RADIUS
        self.tube = s.filter.tube
        self._next_world = 0.0  # flight time (s) of the next world message

    def messages(self, frame: ViewFrame) -> list[tuple[str, bytes]]:
        """``(topic, encoded message)`` of every view channel for ``frame``: the world when it is due
        (:data:`WORLD_EVERY_S`), the scene and each agent's series."""
        out = []
        if frame.t >= self._next_world:
            out.append((WORLD_TOPIC, self.world(frame.t)))
            self._next_world = frame.t + WORLD_EVERY_S
        out.append((SCENE_TOPIC, self.scene(frame)))
        out.extend(self.series(frame))
        return out

    def world(self, t: float) -> bytes:
        """The obstacles with their tubes and the targets (a SceneUpdate)."""
        entities = []
        for g, group in enumerate(self.asm.barriers.groups):
            for k in range(len(group)):
                entities.append(self._obstacle(f"obstacle/{g}.{k}", group, k, t))
        for a, i in enumerate(self.ids):
            rgb = PALETTE[a % len(PALETTE)]
            entities.append(SceneEntity(timestamp=_stamp(t), frame_id=FRAME_ID, id=f"target/{i}", cubes=[
                CubePrimitive(pose=_pose(self.asm.targets[a]), size=Vector3(x=MARK, y=MARK, z=MARK), color=_color(rgb))]))
        return SceneUpdate(entities=entities).encode()

    def _obstacle(self, entity: str, group, k: int, t: float) -> SceneEntity:
        kind = {"timestamp": _stamp(t), "frame_id": FRAME_ID, "id": entity}
        if isinstance(group, Circles):
            c, r = group.centers[k], float(group.radii[k])
            return SceneEntity(**kind, **self._round(c, np.array([r, r, r]), 0.0))
        if isinstance(group, Ellipses):
            c, a, rot = group.centers[k], np.asarray(group.semi_axes[k], dtype=float), group.rotations[k]
            yaw = float(np.arctan2(rot[1, 0], rot[0, 0])) if len(c) >= 2 else 0.0
            return SceneEntity(**kind, **self._round(c, np.concatenate([a, [a[-1]] * 3])[:3], yaw))
        if isinstance(group, HalfPlanes):
            normal, offset = np.asarray(group.normals[k], dtype=float), float(group.offsets[k])
            yaw = float(np.arctan2(normal[1], normal[0])) if len(normal) >= 2 else 0.0
            cubes = [CubePrimitive(pose=_pose(normal * (offset - WALL / 4), yaw), size=Vector3(x=WALL / 2, y=WALL, z=HEIGHT),
                                   color=OBSTACLE)]  # the side h < 0
            if self.tube > 0:  # the band 0 <= h < tube
                cubes.append(CubePrimitive(pose=_pose(normal * (offset + self.tube / 2), yaw), color=TUBE,
                                           size=Vector3(x=self.tube, y=WALL, z=HEIGHT)))
            return SceneEntity(**kind, cubes=cubes)
        raise TypeError(f"no drawing for {type(group).__name__}")

    def _round(self, c: np.ndarray, semi: np.ndarray, yaw: float) -> dict:
        """A round obstacle and its tube: cylinders in 2-D, ellipsoids in 3-D."""
        three = len(c) >= 3
        shapes = []
        for grow, color in ((0.0, OBSTACLE), (self.tube, TUBE))[: 2 if self.tube > 0 else 1]:
            size = Vector3(x=2 * (semi[0] + grow), y=2 * (semi[1] + grow), z=2 * (semi[2] + grow) if three else HEIGHT)
            shape = SpherePrimitive if three else CylinderPrimitive
            extra = {} if three else {"bottom_scale": 1.0, "top_scale": 1.0}
            shapes.append(shape(pose=_pose(c, yaw), size=size, color=color, **extra))
        return {"spheres" if three else "cylinders": shapes}

    def scene(self, frame: ViewFrame) -> bytes:
        """Each vehicle with its id, its reference state and the graph's edges at ``frame`` (a SceneUpdate)."""
        stamp, d = _stamp(frame.t), self.diameter
        xs, zs = points(frame.x), points(frame.z)
        ball, mark = Vector3(x=d, y=d, z=d), Vector3(x=MARK, y=MARK, z=MARK)
        entities = []
        for a, i in enumerate(self.ids):
            rgb = PALETTE[a % len(PALETTE)]
            x, y, z = xs[a]
            entities.append(SceneEntity(
                timestamp=stamp, frame_id=FRAME_ID, id=f"vehicle/{i}",
                spheres=[SpherePrimitive(pose=_pose_at(xs[a]), size=ball, color=_color(rgb, 0.6))],
                texts=[TextPrimitive(pose=_pose_at([x, y, z + d]), billboard=True, font_size=14.0, scale_invariant=True,
                                     color=_color(rgb), text=str(i))]))
            entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME_ID, id=f"reference/{i}",
                                        spheres=[SpherePrimitive(pose=_pose_at(zs[a]), size=mark, color=_color(rgb, 0.9))]))
        ends = [xs[self.index[e]] for edge in self.asm.graph.edges for e in edge]
        entities.append(SceneEntity(timestamp=stamp, frame_id=FRAME_ID, id="graph", lines=[
            LinePrimitive(type=LinePrimitiveLineType.LineList, thickness=2.0, scale_invariant=True,
                          points=[Point3(x=x, y=y, z=z) for x, y, z in ends], color=EDGE)]))
        return SceneUpdate(entities=entities).encode()

    def series(self, frame: ViewFrame) -> list[tuple[str, bytes]]:
        """``(topic, JSON)`` of each agent's series at ``frame``."""
        h = self.asm.barriers.value(frame.x).min(axis=1).tolist() if len(self.asm.barriers) else None
        error = np.linalg.norm(frame.x - self.asm.targets, axis=1).tolist()
        u, u_norm = frame.u.tolist(), np.linalg.norm(frame.u, axis=1).tolist()
        theta, status, missed = frame.theta_norm.tolist(), frame.status.tolist(), frame.missed.tolist()
        out = []
        for a, i in enumerate(self.ids):
            doc = {"t": frame.t, "k": frame.k, "h_obstacle": None if h is None else h[a], "formation_error": error[a],
                   "theta_norm": theta[a], "u": u[a], "u_norm": u_norm[a],
                   "filter_status": STATUS_NAMES.get(status[a], "unknown"), "missed_ticks": missed[a]}
            out.append((agent_topic(i), json.dumps(doc).encode()))
        return out
