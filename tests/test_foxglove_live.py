"""The live view over Foxglove's WebSocket protocol, as the Foxglove app reads it: a client connects
to `swarm monitor --foxglove` (and to `swarm run --foxglove`) during a wall-clock run, subscribes
to the scene, and gets one update per control tick with every vehicle in it."""

import asyncio
import base64
import json
import socket
import time

import pytest
import websockets
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from swarm.runtime.ports import free_ports

from conftest import SCENARIOS, finish, start_run, wait_for_line, wait_started

RING_50HZ = SCENARIOS / "rates" / "ring_50hz.toml"
RATE = 50.0  # Hz: the scenario's control rate
WINDOW_S = 4.0  # s of wall clock over which the updates are counted
VEHICLES = {"vehicle/1", "vehicle/2", "vehicle/3", "vehicle/4"}


async def scene_updates(port: int, window: float) -> tuple[list[int], list[set[str]], float]:
    """Subscribe to /view/scene on ws://127.0.0.1:port; the log times (ns) and vehicle entities of
    every update within ``window`` s of the first, and the wall time that took (s)."""
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"],
                                  open_timeout=30, max_size=None) as ws:
        decode = None
        times: list[int] = []
        seen: list[set[str]] = []
        first = None
        while first is None or time.monotonic() - first < window:
            frame = await asyncio.wait_for(ws.recv(), timeout=60)
            if isinstance(frame, str):
                doc = json.loads(frame)
                for ch in doc.get("channels", []) if doc.get("op") == "advertise" else []:
                    if ch["topic"] == "/view/scene" and decode is None:
                        schema = Schema(id=1, name=ch["schemaName"], encoding=ch["schemaEncoding"],
                                        data=base64.b64decode(ch["schema"]))
                        decode = DecoderFactory().decoder_for("protobuf", schema)
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ch["id"]}]}))
                continue
            assert frame[0] == 0x01 and int.from_bytes(frame[1:5], "little") == 7  # message data, our subscription
            first = first or time.monotonic()
            times.append(int.from_bytes(frame[5:13], "little"))
            seen.append({e.id for e in decode(frame[13:]).entities if e.id.startswith("vehicle/")})
        return times, seen, time.monotonic() - first


def assert_at_the_control_rate(times: list[int], seen: list[set[str]], wall: float) -> None:
    assert times == sorted(times) and len(set(times)) == len(times)  # in order, each tick once
    span = (times[-1] - times[0]) / 1e9
    assert (len(times) - 1) / span == pytest.approx(RATE, rel=0.10)  # one update per tick of the flight
    assert len(times) / wall > 0.5 * RATE  # and they keep coming (wall clock: a generous bound, the host may be slow)
    assert all(vehicles == VEHICLES for vehicles in seen)


@pytest.mark.timeout(300)
def test_foxglove_clients_of_the_monitor_and_of_the_run_get_every_tick_with_every_vehicle(tmp_path, nodes):
    run_port, monitor_port = free_ports(socket.SOCK_STREAM, 2)
    proc = start_run(RING_50HZ, tmp_path / "run", "--clock", "wallclock", "--set", "simulation.duration=40", "--quiet",
                     "--foxglove", str(run_port))
    try:
        router, _ = wait_started(proc)
        monitor = nodes("monitor", "--swarm", "rates_ring_50hz", "--connect", router, "--foxglove", str(monitor_port),
                        "--scenario", str(RING_50HZ), "--seconds", "60")
        wait_for_line(tmp_path / "monitor-0.log", f"foxglove: ws://127.0.0.1:{monitor_port}", 60, monitor)
        for port in (monitor_port, run_port):
            assert_at_the_control_rate(*asyncio.run(scene_updates(port, WINDOW_S)))
    finally:
        proc.terminate()
        finish(proc, 60)
