"""The view of a flight: frames put together from state messages, the scene's geometry against the
scenario's obstacles, the series' fields, the layout file, and `swarm scene`."""

import json
import subprocess
import sys

import numpy as np
import pytest
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from swarm.assembly import assemble
from swarm.scenario import load_scenario
from swarm.view.channels import SCENE_SCHEMA, SERIES_FIELDS, SERIES_SCHEMA
from swarm.view.frame import ViewFrame
from swarm.view.layout import layout_json
from swarm.view.scene import SceneBuilder
from swarm.view.tick_frames import WAIT_TICKS, FrameAssembler
from swarm.view.wire_view import view_stride
from swarm.wire import StateMsg

from conftest import SCENARIOS

ROOT = SCENARIOS.parent.parent


def state(i: int, k: int, x: float) -> StateMsg:
    p = np.array([x, -x])
    return StateMsg(i, k, 0.02 * k, p, p + 1, np.zeros(2), np.ones(2), np.full(4, 2.0), 1)


def decode_scene(data: bytes):
    s = Schema(id=1, name=SCENE_SCHEMA.name, encoding=SCENE_SCHEMA.encoding, data=SCENE_SCHEMA.data)
    return DecoderFactory().decoder_for("protobuf", s)(data)


@pytest.mark.timeout(30)
def test_a_frame_comes_once_every_agent_is_in_or_once_the_swarm_is_past_it():
    frames = FrameAssembler((1, 2, 3), 2, 2, np.zeros((3, 2)))
    assert frames.add_state(state(1, 0, 1.0)) == [] and frames.add_state(state(2, 0, 2.0)) == []
    [f0] = frames.add_state(state(3, 0, 3.0))
    assert f0.k == 0 and np.array_equal(f0.x[:, 0], [1.0, 2.0, 3.0]) and f0.theta_norm[0] == pytest.approx(4.0)
    assert frames.add_state(state(1, 1, 1.5)) == [] and frames.add_state(state(2, 1, 2.5)) == []  # agent 3's tick 1 lost
    done = frames.add_state(state(1, 1 + WAIT_TICKS, 1.7))  # the swarm is past tick 1: it is shown without agent 3's
    assert [f.k for f in done] == [1] and np.array_equal(done[0].x[:, 0], [1.5, 2.5, 3.0])  # agent 3 where it last was
    assert frames.add_state(state(3, 1, 9.0)) == []  # too late: tick 1 is shown
    assert frames.add_state(state(7, 5, 0.0)) == []  # not an agent of the scenario
    assert view_stride(20) == view_stride(100) == 1 and view_stride(1000) == 10 and view_stride(150) == 2


@pytest.mark.timeout(30)
def test_the_scene_draws_each_obstacle_its_tube_and_each_vehicle_where_the_scenario_has_them():
    asm = assemble(load_scenario(SCENARIOS / "copter_4.toml"))
    builder = SceneBuilder(asm)
    tube, radius = asm.scenario.filter.tube, asm.scenario.interagent.safety_radius
    world = decode_scene(builder.world(0.0))
    circles = asm.barriers.groups[0]
    obstacles = [e for e in world.entities if e.id.startswith("obstacle/")]
    assert len(obstacles) == len(circles)
    for entity, c, r in zip(obstacles, circles.centers, circles.radii):
        body, grown = entity.cylinders
        assert (body.pose.position.x, body.pose.position.y) == (c[0], c[1])
        assert body.size.x == pytest.approx(2 * r) and grown.size.x == pytest.approx(2 * (r + tube)) and grown.color.a < 1
    targets = {e.id: (e.cubes[0].pose.position.x, e.cubes[0].pose.position.y) for e in world.entities if e.id.startswith("target/")}
    assert targets == {f"target/{i}": tuple(t) for i, t in zip(asm.ids, asm.targets)}
    x = asm.x0 + 0.5
    frame = ViewFrame(3, 0.15, x, x + 0.1, np.zeros((4, asm.scenario.m)), np.zeros(4), np.ones(4, dtype=int), np.arange(4))
    scene = decode_scene(builder.scene(frame))
    vehicles = {e.id: e for e in scene.entities if e.id.startswith("vehicle/")}
    for a, i in enumerate(asm.ids):
        sphere = vehicles[f"vehicle/{i}"].spheres[0]
        assert (sphere.pose.position.x, sphere.pose.position.y) == tuple(x[a]) and sphere.size.x == radius
        assert vehicles[f"vehicle/{i}"].texts[0].text == str(i)
    [graph] = [e for e in scene.entities if e.id == "graph"]
    assert len(graph.lines[0].points) == 2 * len(asm.graph.edges)
    for topic, data in builder.series(frame):
        doc = json.loads(data)
        assert set(doc) == set(SERIES_FIELDS) and doc["filter_status"] == "solved"
        a = asm.ids.index(int(topic.rsplit("/", 1)[-1]))
        assert doc["formation_error"] == pytest.approx(float(np.linalg.norm(x[a] - asm.targets[a])))
        assert doc["h_obstacle"] == pytest.approx(float(asm.barriers.value(x[a]).min())) and doc["missed_ticks"] == a
    assert set(json.loads(SERIES_SCHEMA.data)["properties"]) == set(SERIES_FIELDS)


@pytest.mark.timeout(30)
def test_a_wall_is_drawn_on_its_unsafe_side_and_its_tube_on_the_safe_side():
    asm = assemble(load_scenario(SCENARIOS / "paper" / "line_adaptive_filter.toml",
                                 ["filter.tube=0.5", 'obstacles=[{shape="halfplane", normal=[0.0, 1.0], offset=-30.0}]']))
    [wall] = decode_scene(SceneBuilder(asm).world(0.0)).entities[:1]
    body, band = wall.cubes
    assert body.pose.position.y < -30.0 and band.pose.position.y == pytest.approx(-30.0 + 0.25) and band.size.x == 0.5


@pytest.mark.timeout(30)
def test_the_layout_file_is_what_the_code_makes_and_names_only_view_topics():
    text = (ROOT / "deploy" / "foxglove" / "swarm_layout.json").read_text()
    assert text == layout_json()
    values = [p["value"] for panel in json.loads(text)["content"]["items"][1]["content"]["items"]
              for p in panel["content"]["config"]["paths"]]
    assert values and all(v.startswith("/view/agent/") and v.split(".", 1)[1] in SERIES_FIELDS for v in values)


@pytest.mark.timeout(120)
def test_swarm_scene_draws_a_simulations_recording_and_refuses_a_file_without_a_scene(tmp_path):
    def swarm(*args):
        return subprocess.run([sys.executable, "-m", "swarm.cli", *args], capture_output=True, text=True, timeout=100)

    sim = swarm("sim", str(SCENARIOS / "rates" / "ring_50hz.toml"), "--set", "simulation.duration=1", "--mcap",
                "--no-plots", "--quiet", "--out", str(tmp_path))
    assert sim.returncode == 0, sim.stderr
    done = swarm("scene", str(tmp_path), "--at", "0.5")
    assert done.returncode == 0 and "the scene at t = 0.50 s" in done.stdout, done.stderr
    assert (tmp_path / "scene.png").read_bytes()[:4] == b"\x89PNG"
    (tmp_path / "empty.mcap").write_bytes((tmp_path / "recording.mcap").read_bytes()[:8])
    for args, says in (((str(tmp_path / "empty.mcap"),), "no scene"), ((str(tmp_path / "nothing"),), "no such recording"),
                       ((str(tmp_path), "--at", "-1"), "no scene at or before t = -1 s")):
        proc = swarm("scene", *args)
        assert proc.returncode == 2 and says in proc.stderr and "Traceback" not in proc.stderr, proc.stderr
