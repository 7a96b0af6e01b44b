"""The Foxglove layout of the view (``deploy/foxglove/swarm_layout.json``): the 3-D scene beside
plots of every agent's series, made with ``foxglove.layouts``.

``python -m swarm.view.layout > deploy/foxglove/swarm_layout.json`` writes it; a test checks that
the file is what this makes and that every topic in it is one a recording has.
"""

from __future__ import annotations

import json
import sys

import foxglove.layouts as fl

from swarm.view.channels import SCENE_TOPIC, WORLD_TOPIC, agent_topic

AGENTS = 16  # the plots have series for agents 1..AGENTS (an agent a scenario does not have plots nothing)
PLOTS = (("h_obstacle", "h to the nearest obstacle (< 0: collision)"), ("formation_error", "formation error (m)"),
         ("theta_norm", "||theta||"), ("u_norm", "||u||"), ("missed_ticks", "missed ticks"))


def layout() -> fl.Layout:
    """The 3-D scene (top-down on the world frame) on the left, one plot per series on the right."""
    scene = fl.ThreeDeePanel(title="swarm", config=fl.ThreeDeeConfig(
        follow_tf="world", fixed_frame="world",
        camera_state=fl.ThreeDeeCameraState(distance=60.0, perspective=False, phi=0.0, target=(0.0, 0.0, 0.0)),
        topics={topic: fl.BaseRendererSceneUpdateTopicSettings(visible=True) for topic in (WORLD_TOPIC, SCENE_TOPIC)}))
    plots = [fl.SplitItem(content=fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=f"{agent_topic(i)}.{field}", label=f"agent {i}", timestamp_method="receiveTime")
               for i in range(1, AGENTS + 1)], show_legend=True, legend_display="top")))
             for field, title in PLOTS]
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=scene),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="column", items=plots))]))


def layout_json() -> str:
    """The layout file's text."""
    return json.dumps(json.loads(layout().to_json()), indent=1) + "\n"


if __name__ == "__main__":
    sys.stdout.write(layout_json())
