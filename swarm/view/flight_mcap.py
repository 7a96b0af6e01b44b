"""The view channels of a simulated flight in an MCAP file (``swarm sim --mcap``), so that a
simulation and a networked run look alike in a viewer."""

from __future__ import annotations

from pathlib import Path

from swarm.assembly import Assembly
from swarm.mcap_out import McapOut
from swarm.sim.timeseries import TimeSeries
from swarm.view.frame import frames_of_series
from swarm.view.scene import SceneBuilder
from swarm.view.wire_view import schema_of, view_stride


def write_flight_mcap(asm: Assembly, series: TimeSeries, path: Path) -> None:
    """Write the ticks of ``series`` as the view channels, at the rate a networked run's recording
    has them (:func:`swarm.view.wire_view.view_stride`; log and publish times: the flight clock)."""
    builder = SceneBuilder(asm)
    with path.open("wb") as f:
        out = McapOut(f)
        period = asm.scenario.control_period
        for frame in frames_of_series(series, period, view_stride(1.0 / period)):
            ns = int(frame.t * 1e9)
            for topic, data in builder.messages(frame):
                out.log(topic, schema_of(topic), data, ns, ns)
        out.finish()
