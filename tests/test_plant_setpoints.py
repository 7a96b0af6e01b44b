"""The bundled plant takes velocity setpoints from its MAVLink endpoints, and drops non-finite ones."""

import socket
import time

import numpy as np
import pytest

from sim_plant.server import VehicleServer
from swarm.assembly import assemble
from swarm.mavlink_udp import VELOCITY_ONLY_MASK, MavlinkUdp
from swarm.runtime.ports import free_ports
from swarm.scenario import load_scenario

from conftest import SCENARIOS


@pytest.mark.timeout(30)
def test_a_nan_setpoint_is_counted_and_never_integrated():
    asm = assemble(load_scenario(SCENARIOS / "rates" / "ring_50hz.toml"))
    ports = free_ports(socket.SOCK_DGRAM, len(asm.ids))
    server = VehicleServer(asm, ports)
    sender = MavlinkUdp(255, 190, peer=("127.0.0.1", ports[0]))
    try:
        for vx in (float("nan"), 1.5, float("inf")):  # the last finite one of vehicle 1 is the one that counts
            sender.send(sender.mav.set_position_target_local_ned_encode(
                40, 1, 1, 1, VELOCITY_ONLY_MASK, 0.0, 0.0, 0.0, vx, -0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        time.sleep(0.1)
        got = server._setpoints(1.0)
        assert set(got) == {asm.ids[0]}
        stamp, u = got[asm.ids[0]]
        assert stamp == 40 and np.array_equal(u, [1.5, -0.5])
        assert server.truth()["bad_setpoints"] == 2
    finally:
        sender.close()
        server.close()
